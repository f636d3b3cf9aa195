//! # drape — recognising a hanging garment's category and grasp point from depth images
//!
//! The composition of the paper's pipeline (Li, Chen, Allen, *Recognition of Deformable Object
//! Category and Pose*, Fig. 2): garment templates are draped at each grasp point label
//! ([`cloth_sim`]), photographed by the 90-camera dome ([`depth_render`]), and stored as MCAP
//! datasets ([`dataset`]); dense SIFT ([`features`]), sparse codes over a learned codebook
//! ([`sparse_code`]) and the two-layer SVM classifier ([`classifier`]) then learn category and
//! pose from them.
//!
//! Two wings and what they share:
//! - [`dataset`]: what drape simulates and stores — generation, variation, the garment surface,
//!   MCAP shards and the manifest, integrity, the dataset lock, ROS 2 messages, previews.
//! - [`pipeline`]: what it learns and answers — inputs, segmentation, views, training,
//!   selection, evaluation and its report, recognition, results in ROS 2, the demo. The
//!   pipeline reads datasets; the dataset wing never reaches into the pipeline.
//! - [`limits`]: bounds on every size that reaches an allocation (constants only).
//! - [`config_check`]: the checks several configurations share, against those bounds.
//! - [`error`]: the error type; [`progress`]: long work reports its progress to a callback.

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
