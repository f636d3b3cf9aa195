//! # The dataset wing: what drape simulates and stores
//!
//! A dataset is a directory of MCAP shards, one per drape (a garment grasped at one point and
//! photographed from every view), and a manifest. This wing makes and reads them; the pipeline
//! wing ([`crate::pipeline`]) learns from them and never reaches back into how they are made.
//!
//! - [`generate`]: the batch job behind `drape generate` — plan, make each shard, finish.
//! - [`variation`]: what varies from drape to drape (grasp point, start, garment, cloth, capture)
//!   and the truth each shard records.
//! - [`surface`]: a garment's flat surface: geodesic distances, symmetries, grasp sites.
//! - [`shard`]: one shard's file (ROS 2 messages in MCAP), written atomically, read checked.
//! - [`manifest`]: the manifest and a [`Dataset`] read through it.
//! - [`integrity`]: every shard's CRCs checked when read; SHA-256s in the manifest.
//! - [`lock`]: one writer per dataset directory.
//! - [`ros2`]: CDR encoding of the ROS 2 messages in a shard.
//! - [`preview`]: a shard's views as one contact sheet.

pub mod generate;
pub mod integrity;
pub mod lock;
pub mod manifest;
pub mod preview;
pub mod ros2;
pub mod shard;
pub mod surface;
pub mod variation;

pub use manifest::{
    Dataset, DrapeRecord, MANIFEST, MANIFEST_FORMAT, Manifest, ManifestShard, read_manifest,
};
pub use shard::{
    Pinhole, Shard, ShardMeta, TOPIC_DEPTH, TOPIC_INFO, TOPIC_MASK, TOPIC_POSE, ViewRecord,
    read_shard, read_shard_checked, removing_on_error, shard_meta, write_atomic, write_shard,
};
