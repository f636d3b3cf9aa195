//! # features — dense SIFT on depth crops (paper §IV-A)
//!
//! The paper (Li, Chen, Allen, §IV-A) applies VLFeat's dense SIFT (`vl_dsift`) to depth images
//! cropped around the hanging garment and discards the sample positions that are not on the
//! object. This crate reproduces `vl_dsift` of VLFeat 0.9.21 number for number, faster.
//!
//! ## The descriptor
//! For an image `I`, gradients are central differences (one-sided on the border),
//! `J = (∂x I, ∂y I)`, with modulus `|J|` and angle `∠J = atan2(∂y, ∂x)` (VLFeat's fast
//! approximations of both). The modulus is split linearly between the two nearest of `T = 8`
//! orientation bins `θ_t = 2πt/8`, giving planes `J̄_t`. A frame whose upper-left bin centre is
//! `T̄` (integer, `T̄ = bound_min + k·step`) has 4 × 4 spatial bins with centres
//! `T̄ + m·(i, j)`, `m` = bin size, and
//!
//! ```text
//! h(t, i, j) = Σ_x g_win(x − T) · w((x − x_ij)/m) · w((y − y_ij)/m) · J̄_t(x),
//! w(u) = max(0, 1 − |u|)   (bilinear spatial binning),
//! g_win = Gaussian of σ = window_size · m centred on the frame centre T = T̄ + 1.5·m.
//! ```
//!
//! * Gaussian mode (`fast = false`): `h` is a separable convolution of `J̄_t` by
//!   `k_i(x) = w(x/m)·g(x − x_i)` evaluated at the bin centres (replicate padding).
//! * Fast mode (`fast = true`, VLFeat's flat window): `J̄_t` is convolved by the unit-height
//!   triangle `w(x/m)` only, and bin `(i, j)` is multiplied by the mean of the Gaussian window
//!   over that bin.
//!
//! The descriptor is `h` L2-normalised, clamped at 0.2, L2-normalised again; its "norm" is the
//! mass `Σ h / (3m + 1)²` before normalisation. uint8 output is `min(512·d, 255)` truncated.
//! Bin order is VLFeat's C order `t + 8·i + 32·j`, shared by the C `vl_sift`
//! ([`transpose_descriptor`] converts to the order MATLAB's `vl_dsift`/`vl_sift` return).
//! Frame `(x, y)` is the descriptor centre, 0-based: the first is at `bound_min + 1.5·m`, then
//! every `step` while the frame fits the bounds.
//!
//! Optional `vl_phow`-style multi-scale extraction ([`MultiScale`]): per bin size `s`,
//! Gaussian pre-smoothing by σ = s/magnif, lower bounds shifted so all scales share centres,
//! low-contrast descriptors (norm below threshold) zeroed.
//!
//! ## Depth crops
//! [`depth_to_intensity`] maps metric depth within the object mask to [0, 1] (near = bright,
//! choice of [`DepthMapping`] documented there); [`DenseSift::extract_on_object`] drops frames
//! whose support is less than `min_coverage` on the mask, as the paper does;
//! [`DenseSift::extract_depth`] does both with the configured mapping and coverage.
//!
//! ## API
//! ```
//! use features::{DenseSift, DsiftConfig};
//! let (w, h) = (64, 48);
//! let image: Vec<f32> = (0..w * h).map(|i| ((i % w) as f32 * 0.1).sin() * 0.5 + 0.5).collect();
//! let sift = DenseSift::new(DsiftConfig::default())?;
//! let d = sift.extract(&image, w, h)?;
//! assert_eq!(d.descriptors.len(), d.len() * 128);
//! assert_eq!(d.frames[0][..2], [6.0, 6.0]); // 0 + 1.5 · bin_size 4
//! # Ok::<(), features::Error>(())
//! ```
//! [`DenseSift::extract_batch`] runs many images in parallel with rayon (deterministic: each image
//! is processed single-threaded, results in input order).

mod config;
mod depth;
mod descriptors;
mod dsift;
mod error;
mod extract;
mod smooth;
mod vlmath;

pub use config::{DsiftConfig, MultiScale};
pub use depth::{DepthMapping, depth_to_intensity, neighbours4};
pub use descriptors::{DescriptorSet, Descriptors, DescriptorsU8, quantize, transpose_descriptor};
pub use dsift::{DESCRIPTOR_SIZE, NUM_BIN_T, NUM_BIN_XY};
pub use error::{Error, Result};
pub use extract::{DenseSift, ImageView, MaskedImageView};
pub use smooth::smooth;
