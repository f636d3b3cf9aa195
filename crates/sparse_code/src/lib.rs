//! # sparse_code — Lasso coding of descriptors and online codebook learning
//!
//! Section IV-B-1 of Li, Chen & Allen ("Recognition of Deformable Object Category and Pose"):
//! every dense-SIFT descriptor `x ∈ ℝ^d` of a depth image is represented by a sparse code
//! `w ∈ ℝ^k` over a codebook `D` (k atoms, the rows of a k × d matrix), the solution of the
//! Lasso (the paper's eq. 3)
//!
//! ```text
//!     w(x) = argmin_w  ½‖x − Dᵀw‖² + λ‖w‖₁        (optionally w ≥ 0)
//! ```
//!
//! and the codebook is learned online from a large training set (Mairal et al. 2009/2010, the
//! paper's refs \[13\], \[14\]) by minimising `(1/N) Σ_i ½‖x_i − Dᵀw_i‖² + λ‖w_i‖₁` over unit-norm
//! atoms.
//!
//! **λ convention.** The ½ form above is SPAMS' `lasso(mode=2)` (`lambda1 = λ`) and
//! scikit-learn's `sparse_encode(alpha = λ)` / `MiniBatchDictionaryLearning(alpha = λ)`
//! (scikit-learn passes `α / n_features` to LassoLars, whose squared loss is divided by
//! `n_features`; the factors cancel). The paper's eq. 3 and ScSPM's feature-sign code omit
//! the ½, so their weight is `2λ` (ScSPM's γ = 0.15 ⇔ λ = 0.075). The default λ = 0.15 is the
//! issue's benchmark setting; the pipeline should pick λ by classifier validation.
//!
//! ## Modules
//! * [`lasso`] — batched coding: [`encode`], [`Encoder`], [`LassoConfig`], solvers
//!   [`Solver::ActiveSet`] (exact, default), [`Solver::Fista`] (adaptive restart) and
//!   [`Solver::Ista`]; every code comes with its certified duality gap.
//! * [`dictionary`] — [`DictionaryLearner`] (`fit`, `partial_fit`, `transform`) with
//!   [`DictConfig`]: SPAMS `trainDL`'s forgetting schedule, shuffled mini-batches, unused atoms
//!   resampled ([`ResampleRule`]) after a warm-up of 10 000 descriptors.
//! * [`codebook`] — [`Codebook`] (k × d row-major unit-norm atoms) and its versioned file format.
//! * [`codes`] — [`Codes`], the CSR result.
//! * [`synth`] — SIFT-like synthetic descriptors and raw f32 descriptor files.
//!
//! ## Data layout
//! Descriptors are `n × d` row-major `f32` data. The dictionary learner takes them as a
//! [`MatrixView`] (shape checked where it is made) in all of [`DictionaryLearner::fit`],
//! [`DictionaryLearner::partial_fit`] and [`DictionaryLearner::transform`] — the estimator
//! contract of [`matrix::estimator`], which it implements ([`Unsupervised`], [`Transform`]);
//! the lower-level coders ([`Encoder::encode`], [`encode`]), whose `d` is the codebook's, take a
//! plain slice of whole rows, checked against it. Codes are CSR rows over the k atoms.
//! Coding parallelises over blocks of descriptors with rayon; results are bit-identical for any
//! thread count. Dictionary learning is deterministic for a given seed and thread count.
//!
//! ```
//! use sparse_code::{encode, Codebook, LassoConfig};
//! let cb = Codebook::from_unnormalized(2, 2, vec![1.0, 0.0, 0.0, 1.0]).unwrap();
//! let codes = encode(&cb, &[0.9, -0.05], &LassoConfig { lambda: 0.1, ..Default::default() }).unwrap();
//! // Orthonormal D: the code is soft-thresholding of Dx.
//! assert_eq!(codes.row(0).0, &[0]);
//! assert!((codes.row(0).1[0] - 0.8).abs() < 1e-6);
//! ```

pub mod codebook;
pub mod codes;
pub mod dictionary;
pub mod error;
pub mod lasso;
pub mod synth;

pub use codebook::Codebook;
pub use codes::Codes;
pub use dictionary::{DictConfig, DictionaryLearner, ResampleRule};
pub use error::{Error, Result};
pub use lasso::{Encoder, LassoConfig, Solver, duality_gap, encode, encode_warm};
pub use matrix::estimator::{Estimator, Transform, Unsupervised};
pub use matrix::{MatrixView, ShapeError};
