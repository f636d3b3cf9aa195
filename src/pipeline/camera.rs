//! The depth camera of a frame: pinhole intrinsics from a ROS `sensor_msgs/msg/CameraInfo`, a
//! ROS `camera_calibration` YAML file, a CameraInfo-like JSON file, or `fx,fy,cx,cy` given by
//! hand — and what is assumed for a frame that comes with none.
//!
//! Everything that turns pixels into metres uses the frame's own intrinsics: the garment's
//! metric extent (a feature of the model and a check of [`super::range`]), the segmentation's
//! 3-D geometry ([`super::segment`]) and the back-projection of the answer ([`super::locate`]).
//! A frame without intrinsics is taken to come from a Kinect v1 (525 px at 640 px wide, scaled
//! to the frame's width, principal point at the centre), and the answer says so.

use crate::error::{Result, input_err};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Pinhole intrinsics of one frame, pixels. The ray through pixel `(u, v)` (pixel centres at
/// integers) has camera-frame direction `((u − cx)/fx, (v − cy)/fy, 1)`: the convention of
/// `sensor_msgs/CameraInfo`'s `K` and of the renderer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pinhole {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

/// Smallest accepted frame side: a crop must hold dense SIFT descriptors.
pub const MIN_SIDE: usize = 32;

/// The focal length assumed for a frame of `width` pixels whose intrinsics are unknown: a
/// Kinect's (525 px at 640 px wide), scaled to the width.
pub fn default_focal_px(width: usize) -> f64 {
    525.0 * width as f64 / 640.0
}

/// The largest focal length accepted, pixels (a 16 384-pixel-wide frame at a 1° field of view).
const MAX_FOCAL_PX: f64 = 1.0e6;

impl Pinhole {
    /// What is assumed for a `width × height` frame without intrinsics: a Kinect v1's focal
    /// length (525 px at 640 px wide) scaled to the width, the principal point at the centre.
    pub fn assumed(width: usize, height: usize) -> Self {
        let f = default_focal_px(width);
        Self {
            fx: f,
            fy: f,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
        }
    }

    /// Checks the focal lengths (finite, in `(0, 10⁶]` px) and the principal point (finite,
    /// within one frame's size of the image) for a `width × height` frame; `source` names where
    /// the intrinsics came from.
    pub fn validate(&self, source: &str, width: usize, height: usize) -> Result<()> {
        for (name, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !(v.is_finite() && v > 0.0 && v <= MAX_FOCAL_PX) {
                return Err(input_err(
                    source,
                    format!(
                        "intrinsics {name} = {v}: a focal length must lie in (0, {MAX_FOCAL_PX}] pixels"
                    ),
                ));
            }
        }
        for (name, v, side) in [("cx", self.cx, width), ("cy", self.cy, height)] {
            let side = side as f64;
            if !(v.is_finite() && v >= -side && v <= 2.0 * side) {
                return Err(input_err(
                    source,
                    format!(
                        "intrinsics {name} = {v}: the principal point must lie within [{}, {}] for a frame {side} pixels across",
                        -side,
                        2.0 * side
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Camera-frame point (metres) of pixel `(u, v)` at axial depth `z`.
    pub fn back_project(&self, u: f64, v: f64, z: f64) -> [f64; 3] {
        [(u - self.cx) / self.fx * z, (v - self.cy) / self.fy * z, z]
    }

    /// Pixel `(u, v)` of a camera-frame point (`None` behind the camera).
    pub fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        (p[2] > 0.0).then(|| {
            [
                self.fx * p[0] / p[2] + self.cx,
                self.fy * p[1] / p[2] + self.cy,
            ]
        })
    }

    /// The intrinsics the renderer takes for a `width × height` image.
    pub fn for_render(&self, width: u32, height: u32) -> depth_render::Intrinsics {
        depth_render::Intrinsics {
            width,
            height,
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
        }
    }
}

impl From<&depth_render::Intrinsics> for Pinhole {
    fn from(i: &depth_render::Intrinsics) -> Self {
        Self {
            fx: i.fx,
            fy: i.fy,
            cx: i.cx,
            cy: i.cy,
        }
    }
}

/// The depth cameras `--camera` names, with their image size and intrinsics (principal point at
/// the centre): a Kinect v1 (640 × 480, 525 px), a RealSense D435 (848 × 480, 87° horizontal
/// field of view) and an Azure Kinect in its narrow mode (640 × 576, 75° × 65°).
pub const CAMERAS: [(&str, u32, u32, f64); 3] = [
    ("kinect", 640, 480, 525.0),
    // 424 / tan(43.5°)
    ("d435", 848, 480, 446.79),
    // 320 / tan(37.5°)
    ("azure-nfov", 640, 576, 417.03),
];

/// A camera `--camera` takes: a name of [`CAMERAS`] or `W,H,FX,FY,CX,CY`.
pub fn parse_camera(s: &str) -> Result<depth_render::Intrinsics> {
    let bad = |why: String| input_err("--camera", why);
    if let Some(&(_, w, h, f)) = CAMERAS.iter().find(|c| c.0 == s) {
        return Ok(depth_render::Intrinsics {
            width: w,
            height: h,
            fx: f,
            fy: f,
            cx: (w as f64 - 1.0) / 2.0,
            cy: (h as f64 - 1.0) / 2.0,
        });
    }
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    let names: Vec<&str> = CAMERAS.iter().map(|c| c.0).collect();
    let [w, h, fx, fy, cx, cy] = v[..] else {
        return Err(bad(format!(
            "{s:?} is neither a camera ({}) nor W,H,FX,FY,CX,CY",
            names.join(", ")
        )));
    };
    let side = |n: &str, x: &str| {
        x.parse::<u32>()
            .ok()
            .filter(|&v| (MIN_SIDE as u32..=crate::limits::MAX_SIDE as u32).contains(&v))
            .ok_or_else(|| {
                bad(format!(
                    "{n} = {x:?} must be an integer in [{}, {}]",
                    MIN_SIDE,
                    crate::limits::MAX_SIDE
                ))
            })
    };
    let (w, h) = (side("W", w)?, side("H", h)?);
    let p = parse_intrinsics(&[fx, fy, cx, cy].join(","))?;
    p.validate("--camera", w as usize, h as usize)?;
    Ok(p.for_render(w, h))
}

/// Intrinsics with the image size they were calibrated for, when the source names one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    pub pinhole: Pinhole,
    pub size: Option<(usize, usize)>,
}

impl Calibration {
    /// Checks these intrinsics against a `width × height` frame from `frame_source`.
    pub fn check_frame(&self, source: &str, frame_source: &str, w: usize, h: usize) -> Result<()> {
        if let Some((cw, ch)) = self.size
            && (cw, ch) != (w, h)
        {
            return Err(input_err(
                frame_source,
                format!(
                    "the frame is {w} × {h} pixels but the intrinsics of {source} are for {cw} × {ch}"
                ),
            ));
        }
        self.pinhole.validate(source, w, h)
    }
}

/// Parses `fx,fy,cx,cy` (pixels), as `--intrinsics` takes them.
pub fn parse_intrinsics(s: &str) -> Result<Pinhole> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let bad = |why: String| input_err("--intrinsics", why);
    let [fx, fy, cx, cy] = parts[..] else {
        return Err(bad(format!(
            "{s:?} has {} comma-separated values; expected four: fx,fy,cx,cy (pixels)",
            parts.len()
        )));
    };
    let num = |name: &str, v: &str| {
        v.parse::<f64>()
            .map_err(|_| bad(format!("{name} = {v:?} is not a number")))
    };
    Ok(Pinhole {
        fx: num("fx", fx)?,
        fy: num("fy", fy)?,
        cx: num("cx", cx)?,
        cy: num("cy", cy)?,
    })
}

/// The size of the largest calibration file read.
const MAX_CALIBRATION_BYTES: u64 = 1 << 16;

/// Reads a calibration file: a ROS `camera_calibration` YAML (`image_width`, `image_height`,
/// `camera_matrix: {rows: 3, cols: 3, data: [...]}`), or JSON in that layout or CameraInfo's
/// (`width`, `height`, `k` — also `K` — a row-major 3 × 3 matrix), or plain `fx`, `fy`, `cx`,
/// `cy` keys.
pub fn read_calibration(path: &Path) -> Result<Calibration> {
    let bytes = crate::dataset::integrity::read_regular(path, MAX_CALIBRATION_BYTES)?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|_| input_err(path, "a calibration file must be UTF-8 text"))?;
    if text.trim_start().starts_with('{') {
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| input_err(path, format!("not valid JSON: {e}")))?;
        calibration_from_json(&v).map_err(|why| input_err(path, why))
    } else {
        calibration_from_yaml(text).map_err(|why| input_err(path, why))
    }
}

/// The camera matrix `[fx 0 cx; 0 fy cy; 0 0 1]` (row-major) as intrinsics.
fn from_k(k: &[f64]) -> std::result::Result<Pinhole, String> {
    if k.len() != 9 {
        return Err(format!(
            "the camera matrix has {} entries; a 3 × 3 matrix has 9",
            k.len()
        ));
    }
    if k[8] != 1.0 {
        return Err(format!(
            "camera matrix entry [2][2] = {}; a pinhole camera matrix has 1",
            k[8]
        ));
    }
    Ok(Pinhole {
        fx: k[0],
        fy: k[4],
        cx: k[2],
        cy: k[5],
    })
}

fn calibration_from_json(v: &serde_json::Value) -> std::result::Result<Calibration, String> {
    let num = |v: Option<&serde_json::Value>, name: &str| -> std::result::Result<f64, String> {
        v.and_then(|x| x.as_f64())
            .ok_or_else(|| format!("field {name:?} is missing or not a number"))
    };
    let size = |w: &str, h: &str| -> std::result::Result<Option<(usize, usize)>, String> {
        match (v.get(w), v.get(h)) {
            (None, None) => Ok(None),
            (a, b) => {
                let side = |x: Option<&serde_json::Value>, n: &str| {
                    x.and_then(|x| x.as_u64())
                        .filter(|&s| s >= 1 && s as usize <= crate::limits::MAX_SIDE)
                        .map(|s| s as usize)
                        .ok_or_else(|| {
                            format!(
                                "field {n:?} must be an integer in [1, {}]",
                                crate::limits::MAX_SIDE
                            )
                        })
                };
                Ok(Some((side(a, w)?, side(b, h)?)))
            }
        }
    };
    let matrix = |m: &serde_json::Value, name: &str| -> std::result::Result<Pinhole, String> {
        let a = m
            .as_array()
            .filter(|a| a.len() <= 16)
            .ok_or_else(|| format!("field {name:?} must be an array of 9 numbers"))?;
        let k: Vec<f64> = a
            .iter()
            .map(|x| x.as_f64())
            .collect::<Option<_>>()
            .ok_or_else(|| format!("field {name:?} must hold numbers only"))?;
        from_k(&k).map_err(|e| format!("field {name:?}: {e}"))
    };
    if let Some(k) = v.get("k").or_else(|| v.get("K")) {
        return Ok(Calibration {
            pinhole: matrix(k, "k")?,
            size: size("width", "height")?,
        });
    }
    if let Some(cm) = v.get("camera_matrix") {
        let data = cm
            .get("data")
            .ok_or("field \"camera_matrix\" has no \"data\"")?;
        return Ok(Calibration {
            pinhole: matrix(data, "camera_matrix.data")?,
            size: size("image_width", "image_height")?,
        });
    }
    if v.get("fx").is_some() {
        return Ok(Calibration {
            pinhole: Pinhole {
                fx: num(v.get("fx"), "fx")?,
                fy: num(v.get("fy"), "fy")?,
                cx: num(v.get("cx"), "cx")?,
                cy: num(v.get("cy"), "cy")?,
            },
            size: size("width", "height")?,
        });
    }
    Err("no intrinsics found: expected \"k\" (CameraInfo), \"camera_matrix\" (camera_calibration) or \"fx\", \"fy\", \"cx\", \"cy\"".into())
}

/// The keys of a ROS `camera_calibration` YAML file that drape reads; the file's other keys
/// (distortion, rectification, projection) are skipped. The file is the flat two-level
/// mapping `camera_calibration` writes, with flow (`[a, b]`) or block (`- a`) sequences.
fn calibration_from_yaml(text: &str) -> std::result::Result<Calibration, String> {
    let mut width = None;
    let mut height = None;
    let mut data: Option<Vec<f64>> = None;
    let mut section = String::new();
    let lines: Vec<&str> = text.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        let raw = lines[i].split('#').next().unwrap_or("");
        i += 1;
        if raw.trim().is_empty() {
            continue;
        }
        let indented = raw.starts_with([' ', '\t']);
        let Some((key, value)) = raw.trim().split_once(':') else {
            continue;
        };
        let (key, value) = (key.trim(), value.trim());
        if !indented {
            section = key.to_string();
        }
        let int = |v: &str, k: &str| {
            v.parse::<usize>()
                .ok()
                .filter(|&s| (1..=crate::limits::MAX_SIDE).contains(&s))
                .ok_or_else(|| {
                    format!(
                        "{k}: {v:?} must be an integer in [1, {}]",
                        crate::limits::MAX_SIDE
                    )
                })
        };
        match (indented, section.as_str(), key) {
            (false, _, "image_width") => width = Some(int(value, key)?),
            (false, _, "image_height") => height = Some(int(value, key)?),
            (true, "camera_matrix", "data") => {
                // A flow sequence may run over several lines; a block one follows as `- x`.
                let mut s = value.to_string();
                if s.starts_with('[') {
                    while !s.contains(']') && i < lines.len() && s.len() < 4096 {
                        s.push_str(lines[i].trim());
                        i += 1;
                    }
                    s = s
                        .trim_start_matches('[')
                        .split(']')
                        .next()
                        .unwrap_or("")
                        .into();
                } else if s.is_empty() {
                    let mut items = Vec::new();
                    while i < lines.len()
                        && lines[i].trim_start().starts_with('-')
                        && items.len() < 16
                    {
                        items.push(lines[i].trim_start()[1..].trim().to_string());
                        i += 1;
                    }
                    s = items.join(",");
                }
                let k: Vec<f64> = s
                    .split(',')
                    .map(str::trim)
                    .filter(|x| !x.is_empty())
                    .take(16)
                    .map(|x| {
                        x.parse::<f64>()
                            .map_err(|_| format!("camera_matrix.data: {x:?} is not a number"))
                    })
                    .collect::<std::result::Result<_, _>>()?;
                data = Some(k);
            }
            _ => {}
        }
    }
    let k = data.ok_or(
        "no camera_matrix.data found (a ROS camera_calibration YAML file has image_width, \
         image_height and camera_matrix: {rows: 3, cols: 3, data: [...]})",
    )?;
    Ok(Calibration {
        pinhole: from_k(&k).map_err(|e| format!("camera_matrix.data: {e}"))?,
        size: width.zip(height),
    })
}

/// The CameraInfo message as intrinsics: its `K` and its image size.
pub fn from_camera_info(
    info: &crate::dataset::ros2::CameraInfo,
) -> std::result::Result<Calibration, String> {
    Ok(Calibration {
        pinhole: from_k(&info.k).map_err(|e| format!("CameraInfo k: {e}"))?,
        size: (info.width > 0 && info.height > 0)
            .then_some((info.width as usize, info.height as usize)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intrinsics_from_every_format() {
        let want = Pinhole {
            fx: 430.5,
            fy: 431.0,
            cx: 423.25,
            cy: 239.75,
        };
        assert_eq!(parse_intrinsics("430.5, 431,423.25,239.75").unwrap(), want);
        assert!(parse_intrinsics("1,2,3").is_err());
        assert!(parse_intrinsics("1,2,3,x").is_err());
        let yaml = "image_width: 848\nimage_height: 480\ncamera_name: d435\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [430.5, 0, 423.25,\n    0, 431.0, 239.75, 0, 0, 1]\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0, 0, 0, 0, 0]\n";
        let c = calibration_from_yaml(yaml).unwrap();
        assert_eq!((c.pinhole, c.size), (want, Some((848, 480))));
        let block = "image_width: 848\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  data:\n    - 430.5\n    - 0\n    - 423.25\n    - 0\n    - 431\n    - 239.75\n    - 0\n    - 0\n    - 1\n";
        assert_eq!(calibration_from_yaml(block).unwrap().pinhole, want);
        let json: serde_json::Value = serde_json::from_str(
            r#"{"width": 848, "height": 480, "k": [430.5, 0, 423.25, 0, 431.0, 239.75, 0, 0, 1]}"#,
        )
        .unwrap();
        let c = calibration_from_json(&json).unwrap();
        assert_eq!((c.pinhole, c.size), (want, Some((848, 480))));
        let json: serde_json::Value =
            serde_json::from_str(r#"{"fx": 430.5, "fy": 431, "cx": 423.25, "cy": 239.75}"#)
                .unwrap();
        assert_eq!(calibration_from_json(&json).unwrap().pinhole, want);
        // A matrix that is not a pinhole camera's, a missing matrix, a wrong frame size.
        let json: serde_json::Value =
            serde_json::from_str(r#"{"k": [1, 0, 1, 0, 1, 1, 0, 0, 2]}"#).unwrap();
        assert!(calibration_from_json(&json).unwrap_err().contains("[2][2]"));
        assert!(calibration_from_yaml("image_width: 848\n").is_err());
        let c = calibration_from_yaml(yaml).unwrap();
        let e = c.check_frame("d435.yaml", "f.npy", 640, 480).unwrap_err();
        assert!(e.to_string().contains("848 × 480"), "{e}");
        assert!(c.check_frame("d435.yaml", "f.npy", 848, 480).is_ok());
        let bad = Pinhole { fx: -1.0, ..want };
        assert!(
            bad.validate("x", 848, 480)
                .unwrap_err()
                .to_string()
                .contains("fx")
        );
    }

    #[test]
    fn cameras_by_name_and_by_numbers() {
        let d = parse_camera("d435").unwrap();
        assert_eq!((d.width, d.height), (848, 480));
        // 87° horizontal field of view.
        let hfov = 2.0 * (424.0 / d.fx).atan();
        assert!((hfov.to_degrees() - 87.0).abs() < 0.01);
        let a = parse_camera("azure-nfov").unwrap();
        assert!((2.0 * (320.0 / a.fx).atan().to_degrees() - 75.0).abs() < 0.01);
        let c = parse_camera("320,240,262.5,262.5,159.5,119.5").unwrap();
        assert_eq!((c.width, c.fx), (320, 262.5));
        assert!(parse_camera("realsense").is_err());
        assert!(parse_camera("8,240,262.5,262.5,159.5,119.5").is_err());
        assert!(parse_camera("320,240,-1,262.5,159.5,119.5").is_err());
    }

    #[test]
    fn projection_inverts_back_projection() {
        let p = Pinhole {
            fx: 430.0,
            fy: 432.0,
            cx: 420.0,
            cy: 241.0,
        };
        let q = p.back_project(100.0, 300.0, 1.7);
        let uv = p.project(q).unwrap();
        assert!((uv[0] - 100.0).abs() < 1e-9 && (uv[1] - 300.0).abs() < 1e-9);
        assert!(p.project([0.0, 0.0, -1.0]).is_none());
    }
}
