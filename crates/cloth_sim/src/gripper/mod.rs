//! The gripper that holds the garment, read from a URDF (urdf-rs → parry3d shapes).
//!
//! Frames. Every link is placed by forward kinematics with all joints at q = 0, expressed in
//! the frame of the *tool link*. The tool frame follows the ROS convention: its origin is the
//! pinch point between the jaws and its +z axis is the approach direction (wrist → fingertips).
//! In the drape the gripper holds the garment from above: the tool origin sits at the world
//! origin (where the held grasp point label's vertex hangs) with the approach direction
//! pointing down, i.e. `world_from_tool` is a half turn about x (tool z → world −z, the jaws
//! still close along world x). A [`ToolPose`] may tilt the approach direction off the
//! vertical (a robot rarely grasps straight from above) and turns the whole gripper about world
//! z: `world_from_tool = Rz(yaw) · R(a, tilt) · Rx(π)`, with `a` the horizontal tilt axis at
//! `tilt_axis` from world x (the jaws' closing axis before the yaw). The hold point stays at
//! the origin.
//!
//! Collision shapes (URDF `<collision>`) become parry3d shapes: box → cuboid, cylinder →
//! cylinder (URDF's axis is z, parry's is y, hence a quarter turn), sphere → ball, capsule →
//! capsule, mesh (`.obj`, `.stl`) → the convex hull of its vertices (robust inside tests).
//! Visual geometry (URDF `<visual>`) is tessellated into triangle meshes for the renderer.
//!
//! Mesh paths: `package://pkg/rest` resolves to `ROOT/pkg/rest` (or `ROOT/rest` when ROOT is
//! the package directory itself), `file:///abs` to `/abs`, and a relative path to ROOT or,
//! without a root, to the URDF's directory. Anything that does not resolve is an
//! [`Error::Urdf`] naming the URI and the path tried.
//!
//! nalgebra does the kinematics (f64); the one conversion to parry3d's glam types is
//! `to_parry_pose`.
//!
//! Layout: the type and its pose here, the URDF's links, joints and geometry in `urdf`, mesh
//! files (OBJ through [`crate::obj`], STL) and the primitives' tessellation in `mesh`.

mod mesh;
mod urdf;

use crate::error::{Error, Result};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::math::{Pose, Vector};
use parry3d::shape::SharedShape;
use std::path::Path;

/// The default gripper's URDF (primitives only), shipped in `assets/`.
pub(crate) const DEFAULT_URDF: &str = include_str!("../../assets/two_finger_gripper.urdf");
/// The default gripper's tool link.
pub(crate) const DEFAULT_TOOL_LINK: &str = "tool0";
/// Default jaw radius, m: cloth within this rest distance of the grasp point is held.
pub const DEFAULT_JAW_RADIUS: f64 = 0.02;
/// Default jaw depth, m: 0, only the jaw radius holds. (Clamping the cloth between the pads
/// up to 80 mm, the default fingers' length, helped some holds and hurt others in the tests;
/// see BENCHMARKS.md.)
pub const DEFAULT_JAW_DEPTH: f64 = 0.0;

/// A triangle mesh: vertices (m) and counter-clockwise triangles.
pub type TriangleMesh = (Vec<[f32; 3]>, Vec<[u32; 3]>);

/// One collision shape, posed in the tool frame.
#[derive(Clone)]
pub struct Collider {
    pub tool_from_shape: Isometry3<f64>,
    pub shape: SharedShape,
}

/// A gripper: collision shapes and visual meshes in its tool frame, and the jaw radius.
#[derive(Clone)]
pub struct Gripper {
    name: String,
    colliders: Vec<Collider>,
    /// Visual triangle meshes in the tool frame.
    visuals: Vec<TriangleMesh>,
    jaw_radius: f64,
    jaw_depth: f64,
}

impl std::fmt::Debug for Gripper {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Gripper")
            .field("name", &self.name)
            .field("colliders", &self.colliders.len())
            .field("visuals", &self.visuals.len())
            .field("jaw_radius", &self.jaw_radius)
            .finish()
    }
}

/// The single conversion point between nalgebra (kinematics) and parry3d's glam types.
pub(crate) fn to_parry_pose(iso: &Isometry3<f64>) -> Pose {
    let iso32: Isometry3<f32> = nalgebra::convert(*iso);
    let (t, q): (glam::Vec3, glam::Quat) = iso32.into();
    Pose::from_parts(t, q)
}

/// How the holding gripper is turned (module docs): all angles in radians, `Default` = straight
/// down with the jaws closing along world x.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ToolPose {
    /// Turn about world z.
    pub yaw: f64,
    /// Angle of the approach direction from the vertical.
    pub tilt: f64,
    /// Direction of the horizontal axis the approach tilts about, from world x (before the
    /// yaw): 0 leans the gripper in the garment's plane, π/2 towards one of its layers.
    pub tilt_axis: f64,
}

impl ToolPose {
    /// Straight down, turned by `yaw` about world z.
    pub fn yawed(yaw: f64) -> ToolPose {
        ToolPose {
            yaw,
            ..ToolPose::default()
        }
    }

    /// The tilt alone, `R(a, tilt)`; the identity without a tilt.
    pub fn tilt_rotation(&self) -> UnitQuaternion<f64> {
        if self.tilt == 0.0 {
            return UnitQuaternion::identity();
        }
        let (s, c) = self.tilt_axis.sin_cos();
        let axis = nalgebra::Unit::new_normalize(Vector3::new(c, s, 0.0));
        UnitQuaternion::from_axis_angle(&axis, self.tilt)
    }
}

/// Where the tool frame sits in the world when holding: origin at the world origin, approach
/// direction down, tilted and turned as `pose` says.
pub(crate) fn world_from_tool(pose: &ToolPose) -> Isometry3<f64> {
    let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), pose.yaw);
    let flip = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    // Without a tilt the product is the one the drapes were made with before there was one.
    let r = if pose.tilt == 0.0 {
        turn * flip
    } else {
        turn * pose.tilt_rotation() * flip
    };
    Isometry3::from_parts(Translation3::identity(), r)
}
impl Gripper {
    /// drape's default two-finger gripper (assets/two_finger_gripper.urdf).
    pub fn default_two_finger() -> Gripper {
        let robot = urdf_rs::read_from_string(DEFAULT_URDF).expect("shipped URDF parses");
        urdf::from_robot(
            &robot,
            DEFAULT_TOOL_LINK,
            Path::new("assets/two_finger_gripper.urdf"),
            None,
            None,
        )
        .expect("shipped URDF is valid")
    }

    /// Reads a user's gripper: `tool_link` names the link whose frame is the pinch point
    /// (+z = approach). `package_root` resolves `package://` and relative mesh paths.
    pub fn from_urdf(path: &Path, tool_link: &str, package_root: Option<&Path>) -> Result<Gripper> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let robot =
            urdf_rs::read_from_string(&text).map_err(|e| Error::urdf(path, e.to_string()))?;
        let dir = path.parent().map(Path::to_path_buf);
        urdf::from_robot(&robot, tool_link, path, dir.as_deref(), package_root)
    }

    /// Sets the jaw radius (m): cloth within this rest distance of the grasp point is held.
    pub fn with_jaw_radius(mut self, radius: f64) -> Result<Gripper> {
        if !radius.is_finite() || !(0.0..=0.5).contains(&radius) {
            return Err(Error::invalid(
                "jaw_radius",
                radius,
                "must lie in [0, 0.5] m",
            ));
        }
        self.jaw_radius = radius;
        Ok(self)
    }

    /// Sets the jaw depth (m): in the hanging start, cloth between the pads — within the jaw
    /// radius of the vertical mid-plane of the jaws and up to this height above the pinch
    /// point — is clamped too, as a parallel gripper clamps everything between its pads.
    pub fn with_jaw_depth(mut self, depth: f64) -> Result<Gripper> {
        if !depth.is_finite() || !(0.0..=0.5).contains(&depth) {
            return Err(Error::invalid("jaw_depth", depth, "must lie in [0, 0.5] m"));
        }
        self.jaw_depth = depth;
        Ok(self)
    }

    /// Jaw depth, m.
    pub fn jaw_depth(&self) -> f64 {
        self.jaw_depth
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// Jaw radius, m.
    pub fn jaw_radius(&self) -> f64 {
        self.jaw_radius
    }

    /// Collision shapes in the tool frame.
    pub fn colliders(&self) -> &[Collider] {
        &self.colliders
    }

    /// Visual meshes in the world frame of the hold (tool origin at the world origin,
    /// approach down, yaw 0).
    pub fn visual_meshes(&self) -> Vec<TriangleMesh> {
        self.visual_meshes_at(ToolPose::default())
    }

    /// Visual meshes in the world frame with the gripper posed as `pose` says.
    pub fn visual_meshes_at(&self, pose: ToolPose) -> Vec<TriangleMesh> {
        let w = world_from_tool(&pose);
        self.visuals
            .iter()
            .map(|(vs, fs)| {
                let vs = vs
                    .iter()
                    .map(|p| {
                        let q = w * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                        [q.x as f32, q.y as f32, q.z as f32]
                    })
                    .collect();
                (vs, fs.clone())
            })
            .collect()
    }

    /// How deep the deepest of `vertices` (world frame, m) lies inside the gripper's collision
    /// shapes with the gripper posed as `pose` says: 0 when none is inside. Cloth pressed
    /// into the jaws may sink in by up to about the cloth's gap to the surfaces; deeper means
    /// it passed into a finger.
    pub fn penetration(&self, vertices: &[[f32; 3]], pose: ToolPose) -> f64 {
        let colliders = self.world_colliders(&pose);
        let mut deepest = 0.0f64;
        for v in vertices {
            let pt = Vector::new(v[0], v[1], v[2]);
            for (pose, shape) in &colliders {
                let proj = shape.project_point(pose, pt, false);
                if proj.is_inside {
                    deepest = deepest.max((proj.point - pt).length() as f64);
                }
            }
        }
        deepest
    }

    /// Collision shapes posed in the world (parry poses), with the gripper posed as `pose`.
    pub(crate) fn world_colliders(&self, pose: &ToolPose) -> Vec<(Pose, SharedShape)> {
        let w = world_from_tool(pose);
        self.colliders
            .iter()
            .map(|c| (to_parry_pose(&(w * c.tool_from_shape)), c.shape.clone()))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_gripper_frames() {
        let g = Gripper::default_two_finger();
        assert_eq!(g.colliders().len(), 4);
        // The fingertips reach jaw_radius below the hold point in the world.
        let mut zmin = f32::INFINITY;
        let mut zmax = f32::NEG_INFINITY;
        for (vs, _) in g.visual_meshes() {
            for v in vs {
                zmin = zmin.min(v[2]);
                zmax = zmax.max(v[2]);
            }
        }
        assert!((zmin + 0.02).abs() < 1e-6, "{zmin}");
        assert!((zmax - 0.15).abs() < 1e-6, "{zmax}");
        // A point between the jaws is free, one inside a finger is inside.
        let cs = g.world_colliders(&ToolPose::default());
        let inside = |p: Vector| cs.iter().any(|(pose, s)| s.contains_point(pose, p));
        assert!(!inside(Vector::new(0.0, 0.0, 0.0)));
        assert!(inside(Vector::new(0.01, 0.0, 0.0)));
        assert!(inside(Vector::new(-0.01, 0.0, 0.05)));
        assert!(inside(Vector::new(0.0, 0.0, 0.12))); // wrist cylinder
    }

    /// The depth of the deepest point inside the shapes: the fingers span x = 5…15 mm (10 mm
    /// thick), so a point at x = 6 mm is 1 mm deep, one at x = 9 mm 4 mm deep (nearer the
    /// inner face than the outer); turned a quarter turn about z, the fingers take the third
    /// point alone.
    #[test]
    fn penetration_is_the_depth_of_the_deepest_point() {
        let g = Gripper::default_two_finger();
        let free = [[0.0, 0.0, 0.0], [0.0, 0.0, -0.3], [0.0, 0.03, 0.0]];
        let down = ToolPose::default();
        assert_eq!(g.penetration(&free, down), 0.0);
        let sunk = [[0.0, 0.0, 0.0], [0.006, 0.0, 0.0], [-0.009, 0.01, 0.04]];
        assert!((g.penetration(&sunk[..2], down) - 0.001).abs() < 1e-6);
        assert!((g.penetration(&sunk, down) - 0.004).abs() < 1e-6);
        let turned = sunk.map(|p| [-p[1], p[0], p[2]]);
        let quarter = ToolPose::yawed(std::f64::consts::FRAC_PI_2);
        assert!((g.penetration(&turned, quarter) - 0.004).abs() < 1e-6);
        assert_eq!(g.penetration(&sunk[..2], quarter), 0.0);
    }

    /// A tilt turns the gripper about the hold point: the wrist, 12 cm up the approach axis,
    /// moves to (0, −sin θ, cos θ)·12 cm for a tilt θ about x and to (sin θ, 0, cos θ)·12 cm
    /// about y; the fingertips stay at the hold; the tilt comes before the yaw.
    #[test]
    fn a_tilt_leans_the_gripper_about_the_hold_point() {
        let g = Gripper::default_two_finger();
        let inside = |pose: ToolPose, p: [f64; 3]| {
            let cs = g.world_colliders(&pose);
            let p = Vector::new(p[0] as f32, p[1] as f32, p[2] as f32);
            cs.iter().any(|(q, s)| s.contains_point(q, p))
        };
        let th = 30f64.to_radians();
        let (s, c) = th.sin_cos();
        let about_x = ToolPose {
            tilt: th,
            ..ToolPose::default()
        };
        let about_y = ToolPose {
            tilt_axis: std::f64::consts::FRAC_PI_2,
            ..about_x
        };
        assert!(inside(about_x, [0.0, -0.12 * s, 0.12 * c]));
        assert!(!inside(about_x, [0.0, 0.0, 0.12]));
        assert!(inside(about_y, [0.12 * s, 0.0, 0.12 * c]));
        assert!(!inside(about_x, [0.0, 0.0, 0.0]));
        // Yawed a quarter turn after the tilt about x, the wrist leans along +x.
        let turned = ToolPose {
            yaw: std::f64::consts::FRAC_PI_2,
            ..about_x
        };
        assert!(inside(turned, [0.12 * s, 0.0, 0.12 * c]));
        // The visual meshes follow: the top of the wrist (a 3 cm radius disc 15 cm up the
        // axis) now peaks at its rim, 15 cos θ + 3 sin θ cm (less the tessellation's sagitta).
        let zmax = g
            .visual_meshes_at(about_y)
            .iter()
            .flat_map(|(vs, _)| vs.iter().map(|v| v[2] as f64))
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((zmax - (0.15 * c + 0.03 * s)).abs() < 2e-3, "{zmax}");
        // No tilt is exactly the untilted pose.
        assert_eq!(
            world_from_tool(&ToolPose::yawed(0.7)),
            world_from_tool(&ToolPose {
                yaw: 0.7,
                tilt: 0.0,
                tilt_axis: 1.0
            })
        );
    }
}
