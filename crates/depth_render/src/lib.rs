//! Headless depth rendering of hanging garments on the paper's 90-camera dome, with a Kinect
//! sensor model (Li, Chen, Allen, section III-B, Table I; preprocessing of section IV-A).
//!
//! # The image model
//!
//! A camera with pose `world_from_camera = (R, t)` in the ROS optical frame (x right, y down,
//! z forward) sees the world point `p` at camera coordinates `q = Rᵀ (p − t)` and at pixel
//!
//! ```text
//! u = fx · qx / qz + cx,     v = fy · qy / qz + cy
//! ```
//!
//! with pixel centres at integer `(u, v)` (Kinect v1 registered depth: 640 × 480,
//! fx = fy = 525, cx = 319.5, cy = 239.5). The depth image stores, per pixel, the camera-axis
//! distance `qz` (metres, REP 117) of the nearest surface hit by the ray through the pixel
//! centre, or `NaN` where there is no return. Because `1/qz` is affine in screen space over a
//! triangle, both backends interpolate `1/qz` with screen-space barycentrics, which is exact for
//! planar facets. The object mask is 255 where the nearest surface belongs to a mesh flagged
//! `is_object` (the garment) and 0 elsewhere (background, gripper).
//!
//! # Backends
//!
//! * [`Backend::Wgpu`]: a headless wgpu render pipeline (no window or surface). Linear depth is
//!   written as `bitcast<u32>` into an `R32Uint` colour target (the low mantissa bit carries the
//!   object flag, an error below 1.2 × 10⁻⁷ relative), with a reversed-Z `Depth32Float` buffer for
//!   the depth test; many views are rendered into the layers of one array texture per submission
//!   and read back in one copy (rows padded to 256 bytes). It runs on Vulkan (lavapipe on CPUs),
//!   GL/EGL (llvmpipe) or any hardware GPU.
//! * [`Backend::Reference`]: a pure-Rust z-buffer rasterizer (rayon over views, 4-pixel SIMD
//!   rows) with the same sampling and depth conventions; the test oracle for the wgpu path and
//!   the fallback when no adapter exists.
//! * [`Backend::Auto`]: wgpu on a hardware GPU, otherwise the reference rasterizer, which was
//!   measured faster than wgpu's software adapters on CPUs (see `BENCHMARKS.md`).
//!
//! # Cameras
//!
//! [`dome`] places 90 cameras in 5 height rings of 9 / 18 / 36 / 18 / 9 (height groups 1–5, top
//! to bottom), evenly spread in azimuth, all looking at a target point; [`rotation_capture`]
//! reproduces the real-garment capture (camera at a fixed height, garment turning about the
//! vertical axis through the grasp point). World frame: metres, z up, grasp point at the origin.
//!
//! # Sensor model and preprocessing
//!
//! [`SensorModel::Kinect`] adds the structured-light artefacts of a Kinect v1 (axial noise
//! σ(z) = 0.0012 + 0.0019 (z − 0.4)² m, lateral edge noise, 1/8-pixel disparity quantisation,
//! projector shadows, missing data at discontinuities and grazing angles), seeded.
//! [`crop_to_mask`] crops a frame to the object's bounding box plus a margin (section IV-A).
//!
//! # API
//!
//! ```no_run
//! use depth_render::*;
//! let vertices = vec![[0.0f32, 0.0, -0.2], [0.1, 0.0, -0.5], [-0.1, 0.0, -0.5]];
//! let faces = vec![[0u32, 1, 2]];
//! let garment = Mesh { vertices: &vertices, faces: &faces, is_object: true };
//! let config = RenderConfig::default();
//! let renderer = Renderer::new(&config)?;
//! let views = dome(&config.dome, [0.0, 0.0, -0.45])?;
//! let mut frames = renderer.render(&[garment], &views, &config.intrinsics)?;
//! config.sensor.apply(&mut frames[0], &config.intrinsics, 7)?;
//! let crop = crop_to_mask(&frames[0], 8);
//! // Batch after batch: reuse the frames' buffers (fresh 1.5 MB frames cost page faults).
//! renderer.render_into(&[garment], &views, &config.intrinsics, &mut frames)?;
//! # Ok::<(), depth_render::Error>(())
//! ```

// `!(x > 0.0)` is used on purpose: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod camera;
mod error;
mod frame;
mod gpu;
mod mesh;
mod reference;
mod renderer;
mod sensor;
pub mod synthetic;

pub use camera::{
    DomeConfig, Intrinsics, RotationConfig, View, dome, look_at, min_dome_radius, rotation_capture,
};
pub use error::{Error, Result};
pub use frame::{Crop, DepthFrame, crop_to_mask};
pub use mesh::Mesh;
pub use renderer::{Backend, RenderConfig, Renderer, WgpuBackends};
pub use sensor::{KinectConfig, SensorModel};
