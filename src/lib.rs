//! # drape — recognising a hanging garment's category and grasp point from depth images
//!
//! The composition of the paper's pipeline (Li, Chen, Allen, *Recognition of Deformable Object
//! Category and Pose*, Fig. 2): garment templates are draped at each grasp point label
//! ([`cloth_sim`]), photographed by the 90-camera dome ([`depth_render`]), and stored as MCAP
//! datasets ([`dataset`]); dense SIFT ([`features`]), sparse codes over a learned codebook
//! ([`sparse_code`]) and the two-layer SVM classifier ([`classifier`]) then learn category and
//! pose from them.
//!
//! Modules:
//! - [`ros2`]: CDR encoding of the ROS 2 messages in a shard.
//! - [`dataset`]: shards (one MCAP file per garment and grasp point label) and the manifest.
//! - [`generate`]: the batch job behind `drape generate`: drape, render, add sensor noise, write.
//! - [`variation`]: what varies from drape to drape (grasp point, start, garment, capture).
//! - [`surface`]: a garment's flat surface: geodesic distances, symmetries, grasp sites.
//! - [`integrity`]: every shard's CRCs checked when read; SHA-256s in the manifest.
//! - [`limits`]: bounds on every size that reaches an allocation.
//! - [`lock`]: one writer per dataset directory.
//! - [`progress`]: long work reports its progress to a callback (the CLI draws the bars).

pub mod config_check;
pub mod dataset;
pub mod error;
pub mod limits;
pub mod pipeline;
pub mod progress;

// The dataset wing's modules at their earlier paths (`drape::generate`, ...), for code written
// against them.
pub use dataset::{generate, integrity, lock, preview, ros2, surface, variation};

pub use error::{Error, Result};
