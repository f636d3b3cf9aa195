//! Where, in the camera's frame, the garment is held: the answer a robot acts on.
//!
//! **Method.** A garment hangs from its grasp point, so the grasp point is where the gripper
//! holds it. When the gripper's position is known (a TF frame or `--gripper-xyz`), that is the
//! answer. Otherwise it is the top of the segmented object: the median of its camera-frame
//! points within `TOP_BAND_M` of its highest along "up" (the image's −y, a camera held about
//! level). A gripper in view touches the garment and is segmented with it, so that answer is
//! the gripper's top, up to the gripper's height above the hold (measured: 14 cm for the
//! default two-finger gripper); a mask given with the frame holds the garment alone. The
//! pixel is the point's projection. The answer carries the input message's frame id and time
//! stamp.

use super::input::DepthImage;
use serde::Serialize;

/// How far below the garment's highest point its top still reaches, metres: the jaws pinch a
/// fold a few centimetres long.
const TOP_BAND_M: f64 = 0.02;
/// The camera-frame points of a frame's mask with valid depth.
pub fn mask_points(f: &DepthImage, mask: &[u8]) -> Vec<[f64; 3]> {
    let (cam, _) = f.pinhole();
    (0..f.width * f.height)
        .filter(|&i| mask.get(i).is_some_and(|&m| m != 0))
        .filter(|&i| f.depth[i].is_finite() && f.depth[i] > 0.0)
        .map(|i| {
            cam.back_project(
                (i % f.width) as f64,
                (i / f.width) as f64,
                f.depth[i] as f64,
            )
        })
        .collect()
}

fn median3(pts: &[[f64; 3]]) -> [f64; 3] {
    [0, 1, 2].map(|k| {
        let mut v: Vec<f64> = pts.iter().map(|p| p[k]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    })
}

/// A point of the observed frame, in pixels and in the camera frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Located {
    /// Pixel `(u, v)` (pixel centres at integers).
    pub pixel: [f64; 2],
    /// Camera-frame coordinates, metres (x right, y down, z forward: the optical frame).
    pub camera_xyz: [f64; 3],
    /// The frame id of the input message (the camera's optical frame), when it has one.
    pub frame_id: Option<String>,
    /// The input message's time stamp, nanoseconds since the epoch.
    pub stamp_ns: Option<i64>,
    /// How the point was found.
    pub method: String,
    /// The TF frame asked for (`--target-frame`) and the point in it, metres.
    pub target_frame: Option<String>,
    pub target_xyz: Option<[f64; 3]>,
}

impl Located {
    /// The point `xyz` (camera frame) of frame `f` at `pixel`, found by `method`: with the
    /// frame's message id and time stamp, and in the frame's TF target frame when it has one.
    pub fn at(f: &DepthImage, pixel: [f64; 2], xyz: [f64; 3], method: String) -> Self {
        let (frame_id, stamp_ns) = match &f.stamp {
            Some(s) => (Some(s.frame_id.clone()), Some(s.stamp_ns)),
            None => (None, None),
        };
        let (target_frame, target_xyz) = match f.tf.as_ref().and_then(|t| t.target.as_ref()) {
            Some((name, r)) => (Some(name.clone()), Some(r.apply(xyz))),
            None => (None, None),
        };
        Located {
            pixel,
            camera_xyz: xyz,
            frame_id,
            stamp_ns,
            method,
            target_frame,
            target_xyz,
        }
    }
}

/// The grasp point of a frame whose garment mask is `mask`; `None` when the mask has no valid
/// depth.
pub fn grasp_point(f: &DepthImage, mask: &[u8]) -> Option<Located> {
    let (cam, _) = f.pinhole();
    if let Some(g) = f.gripper {
        let method = "the gripper's position, given".to_string();
        return Some(Located::at(f, cam.project(g)?, g, method));
    }
    let pts = mask_points(f, mask);
    // Up is −y: the highest point has the least y.
    let top = pts.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    if !top.is_finite() {
        return None;
    }
    let band: Vec<[f64; 3]> = pts
        .into_iter()
        .filter(|p| p[1] <= top + TOP_BAND_M)
        .collect();
    let xyz = median3(&band);
    let method = format!(
        "the top of the segmented object (the gripper's top when the gripper is in view): the median of its points within {} cm of its highest",
        TOP_BAND_M * 100.0
    );
    Some(Located::at(f, cam.project(xyz)?, xyz, method))
}
