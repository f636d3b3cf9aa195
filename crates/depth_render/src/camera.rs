//! Pinhole intrinsics, camera poses, the 90-camera dome (section III-B, Table I) and the
//! rotating-garment capture (section V-B).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Pinhole intrinsics of the depth camera. Pixel centres sit at integer `(u, v)`: the ray through
/// pixel `(u, v)` has camera-frame direction `((u − cx)/fx, (v − cy)/fy, 1)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
}

impl Default for Intrinsics {
    /// Kinect v1 registered depth (the sensor of section V-B): 640 × 480, f = 525 px, principal
    /// point at the image centre.
    fn default() -> Self {
        Intrinsics {
            width: 640,
            height: 480,
            fx: 525.0,
            fy: 525.0,
            cx: 319.5,
            cy: 239.5,
        }
    }
}

impl Intrinsics {
    /// Checks that the image is non-empty and the focal lengths positive and finite.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 {
            return Err(Error::invalid(
                "intrinsics.width",
                self.width,
                "must be ≥ 1",
            ));
        }
        if self.height == 0 {
            return Err(Error::invalid(
                "intrinsics.height",
                self.height,
                "must be ≥ 1",
            ));
        }
        for (name, v) in [("intrinsics.fx", self.fx), ("intrinsics.fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(name, v, "must be finite and > 0"));
            }
        }
        for (name, v) in [("intrinsics.cx", self.cx), ("intrinsics.cy", self.cy)] {
            if !v.is_finite() {
                return Err(Error::invalid(name, v, "must be finite"));
            }
        }
        Ok(())
    }

    /// Half of the smaller field of view, radians (the cone that must contain the object).
    pub fn min_half_fov(&self) -> f64 {
        let hx = (self.cx + 0.5).min(self.width as f64 - 0.5 - self.cx) / self.fx;
        let hy = (self.cy + 0.5).min(self.height as f64 - 0.5 - self.cy) / self.fy;
        hx.min(hy).max(0.0).atan()
    }
}

/// One camera of a capture: its pose and where it sits on the dome.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct View {
    /// `world_from_camera` in the ROS optical frame (x right, y down, z forward): a row-major
    /// rotation `R` (columns are the camera axes in world coordinates) and the camera centre `t`
    /// in metres; world point `p` has camera coordinates `Rᵀ (p − t)`.
    pub world_from_camera: ([[f64; 3]; 3], [f64; 3]),
    /// Height group of Table I: 1..=5 top to bottom on the dome, 0 for the rotation capture.
    pub height_group: u8,
    /// Azimuth of the camera about the vertical axis through the target, degrees in [0, 360).
    pub azimuth_deg: f64,
    /// Elevation of the camera above the target as seen from the target, degrees.
    pub elevation_deg: f64,
}

impl View {
    /// Camera centre in world coordinates, metres.
    pub fn position(&self) -> [f64; 3] {
        self.world_from_camera.1
    }

    /// `(Rᵀ, −Rᵀ t)`: the camera-from-world transform as a row-major 3 × 4 matrix.
    pub(crate) fn camera_from_world(&self) -> [[f64; 4]; 3] {
        let (r, t) = self.world_from_camera;
        let mut m = [[0.0; 4]; 3];
        for i in 0..3 {
            // Row i of Rᵀ is column i of R.
            for j in 0..3 {
                m[i][j] = r[j][i];
            }
            m[i][3] = -(r[0][i] * t[0] + r[1][i] * t[1] + r[2][i] * t[2]);
        }
        m
    }

    /// Checks that the rotation is orthonormal with determinant +1 and the translation finite.
    pub(crate) fn validate(&self, index: usize) -> Result<()> {
        let (r, t) = self.world_from_camera;
        if r.iter().flatten().chain(t.iter()).any(|v| !v.is_finite()) {
            return Err(Error::InvalidPose {
                view: index,
                problem: format!("= {:?} has non-finite entries", self.world_from_camera),
            });
        }
        let mut err: f64 = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..3).map(|k| r[k][i] * r[k][j]).sum();
                err = err.max((dot - if i == j { 1.0 } else { 0.0 }).abs());
            }
        }
        let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
            - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
            + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
        if err > 1e-6 || (det - 1.0).abs() > 1e-6 {
            return Err(Error::InvalidPose {
                view: index,
                problem: format!(
                    "rotation is not a proper rotation (max |RᵀR − I| = {err:.3e}, det = {det:.6})"
                ),
            });
        }
        Ok(())
    }
}

/// Pose of a camera at `eye` looking at `target`, image "up" towards world +z (so image rows run
/// downwards in the world), in the ROS optical frame. Fails when the viewing direction is
/// vertical (the image roll is then undefined) or `eye == target`.
pub fn look_at(eye: [f64; 3], target: [f64; 3]) -> Result<([[f64; 3]; 3], [f64; 3])> {
    let f = sub(target, eye);
    let n = norm(f);
    if !(n > 1e-9) {
        return Err(Error::invalid(
            "eye",
            format!("{eye:?} (target {target:?})"),
            "must differ from the target",
        ));
    }
    let f = scale(f, 1.0 / n);
    let right = cross(f, [0.0, 0.0, 1.0]);
    let rn = norm(right);
    if rn < 1e-9 {
        return Err(Error::invalid(
            "eye",
            format!("{eye:?} (target {target:?})"),
            "must not be straight above or below the target (image roll undefined)",
        ));
    }
    let right = scale(right, 1.0 / rn);
    let down = cross(f, right);
    // Columns of R are the camera axes (x right, y down, z forward) in world coordinates.
    let r = [
        [right[0], down[0], f[0]],
        [right[1], down[1], f[1]],
        [right[2], down[2], f[2]],
    ];
    Ok((r, eye))
}

/// The camera dome of section III-B: rings of cameras at fixed elevations around the target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DomeConfig {
    /// Distance of every camera from the target, metres.
    pub radius_m: f64,
    /// Elevation of each ring above the target (height groups 1, 2, …, top to bottom), degrees.
    pub ring_elevations_deg: Vec<f64>,
    /// Number of cameras per ring, evenly spread in azimuth.
    pub ring_cameras: Vec<u32>,
    /// Azimuth of the first camera of every ring, degrees.
    pub azimuth_offset_deg: f64,
}

impl Default for DomeConfig {
    /// 90 cameras in rings of 9 / 18 / 36 / 18 / 9 (Table I) at ±60°, ±30°, 0° elevation, 1.5 m
    /// from the target. 1.5 m keeps a 0.9 m-tall garment (bounding sphere radius ≤ 0.55 m) inside
    /// the Kinect's 49° vertical field of view ([`min_dome_radius`] gives 1.33 m) and inside its
    /// working range (0.5–4.5 m).
    fn default() -> Self {
        DomeConfig {
            radius_m: 1.5,
            ring_elevations_deg: vec![60.0, 30.0, 0.0, -30.0, -60.0],
            ring_cameras: vec![9, 18, 36, 18, 9],
            azimuth_offset_deg: 0.0,
        }
    }
}

/// Smallest camera distance at which a sphere of `bounding_radius_m` around the target fits in
/// the image of every camera looking at the target.
pub fn min_dome_radius(bounding_radius_m: f64, intr: &Intrinsics) -> f64 {
    bounding_radius_m / intr.min_half_fov().sin()
}

/// Views of the camera dome around `target` (world metres). Height groups count rings from 1,
/// top to bottom; within a ring, cameras go counter-clockwise seen from above.
pub fn dome(cfg: &DomeConfig, target: [f64; 3]) -> Result<Vec<View>> {
    check_target(target)?;
    check_radius("dome.radius_m", cfg.radius_m)?;
    if cfg.ring_elevations_deg.len() != cfg.ring_cameras.len() {
        return Err(Error::invalid(
            "dome.ring_cameras.len()",
            cfg.ring_cameras.len(),
            "must equal dome.ring_elevations_deg.len()",
        ));
    }
    if cfg.ring_cameras.is_empty() || cfg.ring_cameras.len() > 255 {
        return Err(Error::invalid(
            "dome.ring_cameras.len()",
            cfg.ring_cameras.len(),
            "must be in 1..=255",
        ));
    }
    if !cfg.azimuth_offset_deg.is_finite() {
        return Err(Error::invalid(
            "dome.azimuth_offset_deg",
            cfg.azimuth_offset_deg,
            "must be finite",
        ));
    }
    let mut views = Vec::new();
    for (ring, (&elev, &n)) in cfg
        .ring_elevations_deg
        .iter()
        .zip(&cfg.ring_cameras)
        .enumerate()
    {
        if !(elev.is_finite() && elev.abs() < 90.0) {
            return Err(Error::invalid(
                format!("dome.ring_elevations_deg[{ring}]"),
                elev,
                "must be in (−90, 90)",
            ));
        }
        if n == 0 {
            return Err(Error::invalid(
                format!("dome.ring_cameras[{ring}]"),
                n,
                "must be ≥ 1",
            ));
        }
        for k in 0..n {
            let az = (cfg.azimuth_offset_deg + 360.0 * k as f64 / n as f64).rem_euclid(360.0);
            views.push(orbit_view(
                cfg.radius_m,
                elev,
                az,
                target,
                (ring + 1) as u8,
            )?);
        }
    }
    Ok(views)
}

/// The capture used on the real garment (section V-B): a camera at a fixed height while the
/// garment hangs from the gripper and turns about the vertical axis through the grasp point.
/// The gripper turns with the garment, so the scene seen by the camera is that of a camera
/// orbiting the still scene in the opposite sense; the views are produced that way, orbiting the
/// vertical axis through `target` (which should lie below the grasp point, e.g. `[0, 0, −0.45]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RotationConfig {
    /// Horizontal distance of the camera from the rotation axis, metres.
    pub radius_m: f64,
    /// Camera height above the target, metres (the camera looks at the target).
    pub height_m: f64,
    /// Views per full turn.
    pub views_per_turn: u32,
    /// Number of turns (the paper took 150–200 images over more than two turns).
    pub turns: u32,
    /// Azimuth of the first view, degrees.
    pub start_azimuth_deg: f64,
}

impl Default for RotationConfig {
    /// A Kinect level with the garment centre, 1.5 m away, 90 views on one turn.
    fn default() -> Self {
        RotationConfig {
            radius_m: 1.5,
            height_m: 0.0,
            views_per_turn: 90,
            turns: 1,
            start_azimuth_deg: 0.0,
        }
    }
}

/// Views of the rotating-garment capture around the vertical axis through `target`.
/// Every view has height group 0.
pub fn rotation_capture(cfg: &RotationConfig, target: [f64; 3]) -> Result<Vec<View>> {
    check_target(target)?;
    check_radius("rotation.radius_m", cfg.radius_m)?;
    if !cfg.height_m.is_finite() {
        return Err(Error::invalid(
            "rotation.height_m",
            cfg.height_m,
            "must be finite",
        ));
    }
    if cfg.views_per_turn == 0 {
        return Err(Error::invalid(
            "rotation.views_per_turn",
            cfg.views_per_turn,
            "must be ≥ 1",
        ));
    }
    if cfg.turns == 0 {
        return Err(Error::invalid("rotation.turns", cfg.turns, "must be ≥ 1"));
    }
    if !cfg.start_azimuth_deg.is_finite() {
        return Err(Error::invalid(
            "rotation.start_azimuth_deg",
            cfg.start_azimuth_deg,
            "must be finite",
        ));
    }
    let elev = cfg.height_m.atan2(cfg.radius_m).to_degrees();
    let dist = cfg.radius_m.hypot(cfg.height_m);
    let n = cfg.views_per_turn as u64 * cfg.turns as u64;
    (0..n)
        .map(|k| {
            let az = (cfg.start_azimuth_deg + 360.0 * k as f64 / cfg.views_per_turn as f64)
                .rem_euclid(360.0);
            orbit_view(dist, elev, az, target, 0)
        })
        .collect()
}

fn orbit_view(
    dist: f64,
    elev_deg: f64,
    az_deg: f64,
    target: [f64; 3],
    height_group: u8,
) -> Result<View> {
    let (e, a) = (elev_deg.to_radians(), az_deg.to_radians());
    let eye = [
        target[0] + dist * e.cos() * a.cos(),
        target[1] + dist * e.cos() * a.sin(),
        target[2] + dist * e.sin(),
    ];
    Ok(View {
        world_from_camera: look_at(eye, target)?,
        height_group,
        azimuth_deg: az_deg,
        elevation_deg: elev_deg,
    })
}

fn check_target(target: [f64; 3]) -> Result<()> {
    if target.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid(
            "target",
            format!("{target:?}"),
            "must be finite",
        ));
    }
    Ok(())
}

fn check_radius(field: &str, r: f64) -> Result<()> {
    if !(r.is_finite() && r > 0.0) {
        return Err(Error::invalid(field, r, "must be finite and > 0"));
    }
    Ok(())
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dome_has_table_one_layout() {
        let views = dome(&DomeConfig::default(), [0.0, 0.0, -0.45]).unwrap();
        assert_eq!(views.len(), 90);
        let counts: Vec<usize> = (1..=5)
            .map(|g| views.iter().filter(|v| v.height_group == g).count())
            .collect();
        assert_eq!(counts, vec![9, 18, 36, 18, 9]);
        // Top to bottom: camera heights decrease with the group number.
        for w in views.windows(2) {
            if w[1].height_group > w[0].height_group {
                assert!(w[1].position()[2] < w[0].position()[2]);
            }
        }
        for (i, v) in views.iter().enumerate() {
            v.validate(i).unwrap();
            // The optical axis (third column of R) points at the target.
            let (r, t) = v.world_from_camera;
            let to_target = [0.0 - t[0], 0.0 - t[1], -0.45 - t[2]];
            let d = norm(to_target);
            assert!((d - 1.5).abs() < 1e-12);
            for k in 0..3 {
                assert!((r[k][2] - to_target[k] / d).abs() < 1e-12);
            }
            // Image y (down) has a negative world-z component: the garment hangs downwards.
            assert!(r[2][1] < 0.0);
        }
    }

    #[test]
    fn target_projects_to_principal_point() {
        let intr = Intrinsics::default();
        let target = [0.1, -0.2, -0.4];
        for v in rotation_capture(&RotationConfig::default(), target).unwrap() {
            let m = v.camera_from_world();
            let q: Vec<f64> = (0..3)
                .map(|i| m[i][0] * target[0] + m[i][1] * target[1] + m[i][2] * target[2] + m[i][3])
                .collect();
            let u = intr.fx * q[0] / q[2] + intr.cx;
            let vv = intr.fy * q[1] / q[2] + intr.cy;
            assert!((u - intr.cx).abs() < 1e-9 && (vv - intr.cy).abs() < 1e-9);
            assert!((q[2] - 1.5).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_layouts_are_rejected() {
        let mut cfg = DomeConfig::default();
        cfg.ring_cameras.pop();
        assert!(matches!(
            dome(&cfg, [0.0; 3]),
            Err(Error::InvalidParameter { .. })
        ));
        let cfg = DomeConfig {
            ring_elevations_deg: vec![90.0],
            ring_cameras: vec![3],
            ..DomeConfig::default()
        };
        let e = dome(&cfg, [0.0; 3]).unwrap_err().to_string();
        assert!(e.contains("dome.ring_elevations_deg[0] = 90"), "{e}");
        let cfg = RotationConfig {
            views_per_turn: 0,
            ..RotationConfig::default()
        };
        let e = rotation_capture(&cfg, [0.0; 3]).unwrap_err().to_string();
        assert_eq!(e, "rotation.views_per_turn = 0 must be ≥ 1");
        assert!(look_at([0.0, 0.0, 1.0], [0.0, 0.0, 0.0]).is_err());
    }

    #[test]
    fn default_radius_fits_largest_garment() {
        let r = min_dome_radius(0.55, &Intrinsics::default());
        assert!(r < DomeConfig::default().radius_m, "{r}");
    }
}
