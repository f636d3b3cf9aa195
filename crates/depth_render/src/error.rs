//! Typed errors: every variant names the offending field and value.

/// Errors of the depth renderer, sensor model and camera layouts.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scalar parameter is out of its valid range.
    #[error("{field} = {value} {requirement}")]
    InvalidParameter {
        field: String,
        value: String,
        requirement: &'static str,
    },
    /// A face refers to a vertex the mesh does not have.
    #[error(
        "meshes[{mesh}].faces[{face}] references vertex {index} but the mesh has {n_vertices} vertices"
    )]
    FaceIndexOutOfRange {
        mesh: usize,
        face: usize,
        index: u32,
        n_vertices: usize,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("meshes[{mesh}].vertices[{vertex}] = {value:?} is not finite")]
    NonFiniteVertex {
        mesh: usize,
        vertex: usize,
        value: [f32; 3],
    },
    /// A camera pose is not a rigid transform.
    #[error("views[{view}].world_from_camera {problem}")]
    InvalidPose { view: usize, problem: String },
    /// A frame's buffers do not match its declared size.
    #[error(
        "frame is {width} × {height} = {expected} pixels but has {depth_len} depth and {mask_len} mask values"
    )]
    FrameSize {
        width: usize,
        height: usize,
        expected: usize,
        depth_len: usize,
        mask_len: usize,
    },
    /// A frame and the intrinsics passed with it disagree on the image size.
    #[error("frame is {frame_width} × {frame_height} but intrinsics are {width} × {height}")]
    IntrinsicsMismatch {
        frame_width: usize,
        frame_height: usize,
        width: u32,
        height: u32,
    },
    /// wgpu could not provide an adapter (no GPU and no software driver).
    #[error("no wgpu adapter for backends {backends}: {reason}")]
    NoAdapter { backends: String, reason: String },
    /// The adapter cannot render the requested image.
    #[error("adapter {adapter} {problem}")]
    AdapterLimit { adapter: String, problem: String },
    /// Device creation, validation or read-back failed inside wgpu.
    #[error("wgpu: {0}")]
    Gpu(String),
}

impl Error {
    /// [`Error::InvalidParameter`] of `field` at `value`: the one bad-input helper of the
    /// project (cloth_sim's `Error::invalid` takes the same `(field, value, bound)`).
    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        requirement: &'static str,
    ) -> Self {
        Error::InvalidParameter {
            field: field.into(),
            value: value.to_string(),
            requirement,
        }
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, Error>;
