//! # classifier — from sparse codes to a garment category and a grasp point
//!
//! The last stage of the pipeline (paper Sections IV-B-2 and IV-D, Fig. 5, Algorithm 1).
//!
//! **Pooling** (eq. 4, ScSPM): an image's n descriptor codes `W' ∈ ℝ^{n×k}` at crop
//! positions in `[0,1]²` are max-pooled, `r_j = max_i |w'_ij|`, over each cell of a
//! 1×1, 2×2 and 4×4 spatial pyramid and concatenated (21·k values), then L2-normalised
//! ([`spatial_pyramid_pool`]).
//!
//! **Linear SVM** ([`LinearSvm`]): `min_w ½‖w‖² + C Σ ξ(w; x_i, y_i)` with hinge (L1) or
//! squared hinge (L2) loss, solved in the dual `min ½αᵀQ̄α − eᵀα, 0 ≤ α ≤ U` by
//! coordinate descent with random permutations and shrinking (Hsieh et al. 2008,
//! LIBLINEAR `-s 3` / `-s 1`), one-vs-rest or Crammer–Singer (`-s 4`), dense or CSR input.
//! On sparse rows the one-vs-rest problems are solved jointly: groups of classes share
//! each pass over a sample's non-zeros (class-minor weights), each class keeping its
//! own dual variables, shrinking and stopping rule.
//!
//! **RBF SVM** ([`RbfSvm`]): `K(x,z) = exp(−γ‖x−z‖²)`, dual
//! `min ½αᵀQα − eᵀα, yᵀα = 0, 0 ≤ α ≤ C` by SMO with second-order working-set
//! selection and shrinking (Fan, Chen, Lin 2005, LIBSVM) over a memory-bounded kernel
//! row cache, one-vs-one voting, optional Platt probabilities.
//!
//! **Exact QP**: both duals can also be solved by clarabel (selectable for small
//! problems, [`LinearSolver::Clarabel`], [`RbfSolver::Clarabel`]); it is the oracle the
//! tests hold SMO and dual coordinate descent to.
//!
//! **Two layers** ([`TwoLayerClassifier`]): layer 1 votes each image's RBF-SVM category
//! and accepts the winner when its share reaches the threshold (default 60 %), else the
//! grasp is undecided (regrasp); layer 2, a linear SVM per category, predicts each
//! image's grasp point label and Algorithm 1 ([`label_pruning`]) reduces them to one
//! using the category's geometry table.
//!
//! **One contract**: the SVMs and the two-layer classifier implement the estimator traits of
//! [`matrix::estimator`] ([`Supervised`], [`Decide`], [`Predict`]; the two-layer classifier
//! learns from [`GraspTargets`]), which the dictionary learner of `sparse_code` shares, so a
//! caller drives any of them through one generic path.
//!
//! Inputs are plain data: feature matrices (n × d) as a borrowed row-major
//! [`MatrixView`] (shape checked where it is made) or, for the linear SVM, CSR triples
//! ([`FeatureMatrix`]),
//! `u32` class ids, 1-based grasp point label ids and `[f64; 3]` label coordinates.
//! Outputs are `Vec`s and small structs. Trained models serialise to one versioned,
//! checksummed file (`save` / `load`). All training is deterministic for a given seed,
//! independent of the rayon thread count.

mod cache;
mod consistency;
mod crammer_singer;
mod data;
mod error;
mod estimator;
mod joint_cd;
mod linalg;
mod linear;
mod linear_config;
mod persist;
mod platt;
mod pruning;
mod pyramid;
mod qp;
mod rbf;
mod smo;
mod two_layer;

pub use data::{Csr, FeatureMatrix};
pub use error::{Error, Result};
pub use estimator::GraspTargets;
pub use linear::{LinearModel, LinearSvm};
pub use linear_config::{BinaryMachine, LinearSolver, LinearSvmConfig, Loss, Multiclass};
pub use matrix::estimator::{Decide, Estimator, Predict, Supervised};
pub use matrix::{MatrixView, ShapeError};
pub use persist::{FORMAT_VERSION, MAGIC};
pub use pruning::{PRUNED_PER_ITERATION, PruningTrace, label_pruning, label_pruning_trace};
pub use pyramid::{CodesView, PyramidConfig, spatial_pyramid_pool};
pub use rbf::{PairMachine, RbfModel, RbfSolver, RbfSvm, RbfSvmConfig};
pub use two_layer::{Decision, Layer1Features, TwoLayerClassifier, TwoLayerConfig, Vote, vote};
