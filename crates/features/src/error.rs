//! Typed errors: every variant names the offending field or pixel and its value.

/// Errors of the dense SIFT stage. No public function panics on bad input; it returns one of
/// these instead.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A configuration value is out of its domain, e.g. `step = 0 must be ≥ 1`.
    #[error("{field} = {value} must be {requirement}")]
    InvalidParameter {
        field: String,
        value: String,
        requirement: String,
    },
    /// The pixel buffer does not hold `width · height` values.
    #[error("{what} holds {len} values but the image is {width} × {height} = {expected}")]
    SizeMismatch {
        what: &'static str,
        len: usize,
        width: usize,
        height: usize,
        expected: usize,
    },
    /// The image has no pixels.
    #[error("image is {width} × {height}; both sides must be ≥ 1")]
    EmptyImage { width: usize, height: usize },
    /// The image (or its bounds) cannot hold a single descriptor.
    #[error(
        "image region {width} × {height} is too small: a descriptor with bin_size = {bin_size} \
         spans {needed} × {needed} pixels"
    )]
    TooSmall {
        width: usize,
        height: usize,
        bin_size: usize,
        needed: usize,
    },
    /// An intensity is NaN or infinite.
    #[error("{what} pixel (x = {x}, y = {y}) is {value}; values must be finite")]
    NonFinite {
        what: &'static str,
        x: usize,
        y: usize,
        value: f32,
    },
    /// `bounds` do not describe a non-empty rectangle inside the image.
    #[error(
        "bounds = {bounds:?} (min_x, min_y, max_x, max_y) must satisfy min ≤ max inside the {width} × {height} image"
    )]
    InvalidBounds {
        bounds: [usize; 4],
        width: usize,
        height: usize,
    },
    /// The mask selects no pixel with a usable depth reading.
    #[error(
        "the object mask selects no pixel with a finite, positive depth ({masked} masked pixels)"
    )]
    EmptyObject { masked: usize },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// [`Error::InvalidParameter`] of `field` at `value`; `requirement` reads like "≥ 1" (the
    /// message puts "must be" before it); the project's one bad-input constructor, with
    /// `cloth_sim::Error::invalid`'s name and argument order.
    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl ToString,
        requirement: impl Into<String>,
    ) -> Self {
        Error::InvalidParameter {
            field: field.into(),
            value: value.to_string(),
            requirement: requirement.into(),
        }
    }
}
