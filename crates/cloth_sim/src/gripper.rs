//! The gripper that holds the garment, read from a URDF (urdf-rs → parry3d shapes).
//!
//! Frames. Every link is placed by forward kinematics with all joints at q = 0, expressed in
//! the frame of the *tool link*. The tool frame follows the ROS convention: its origin is the
//! pinch point between the jaws and its +z axis is the approach direction (wrist → fingertips).
//! In the drape the gripper holds the garment from above: the tool origin sits at the world
//! origin (where the held grasp point label's vertex hangs) with the approach direction
//! pointing down, i.e. `world_from_tool` is a half turn about x (tool z → world −z, the jaws
//! still close along world x). An optional yaw turns the whole gripper about world z.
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
//! [`to_parry_pose`].

use crate::error::{Error, Result};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::math::{Pose, Vector};
use parry3d::shape::SharedShape;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The default gripper's URDF (primitives only), shipped in `assets/`.
pub const DEFAULT_URDF: &str = include_str!("../assets/two_finger_gripper.urdf");
/// The default gripper's tool link.
pub const DEFAULT_TOOL_LINK: &str = "tool0";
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
pub fn to_parry_pose(iso: &Isometry3<f64>) -> Pose {
    let iso32: Isometry3<f32> = nalgebra::convert(*iso);
    let (t, q): (glam::Vec3, glam::Quat) = iso32.into();
    Pose::from_parts(t, q)
}

/// Where the tool frame sits in the world when holding: origin at the world origin, approach
/// direction down, turned by `yaw` (rad) about world z.
pub fn world_from_tool(yaw: f64) -> Isometry3<f64> {
    let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    let flip = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    Isometry3::from_parts(Translation3::identity(), turn * flip)
}

fn urdf_err(path: &Path, message: impl Into<String>) -> Error {
    Error::Urdf {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn pose_of(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    )
}

impl Gripper {
    /// drape's default two-finger gripper (assets/two_finger_gripper.urdf).
    pub fn default_two_finger() -> Gripper {
        let robot = urdf_rs::read_from_string(DEFAULT_URDF).expect("shipped URDF parses");
        Self::from_robot(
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
        let robot = urdf_rs::read_from_string(&text).map_err(|e| urdf_err(path, e.to_string()))?;
        let dir = path.parent().map(Path::to_path_buf);
        Self::from_robot(&robot, tool_link, path, dir.as_deref(), package_root)
    }

    fn from_robot(
        robot: &urdf_rs::Robot,
        tool_link: &str,
        path: &Path,
        urdf_dir: Option<&Path>,
        package_root: Option<&Path>,
    ) -> Result<Gripper> {
        if robot.links.is_empty() {
            return Err(urdf_err(path, "robot has no links"));
        }
        let names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        if !names.contains(&tool_link) {
            return Err(urdf_err(
                path,
                format!(
                    "tool link {tool_link:?} not found (links: {})",
                    names.join(", ")
                ),
            ));
        }
        // parent_of[child] = (parent, parent_from_child at q = 0)
        let mut parent_of: HashMap<&str, (&str, Isometry3<f64>)> = HashMap::new();
        for j in &robot.joints {
            let (p, c) = (j.parent.link.as_str(), j.child.link.as_str());
            for l in [p, c] {
                if !names.contains(&l) {
                    return Err(urdf_err(
                        path,
                        format!("joint {:?} names unknown link {l:?}", j.name),
                    ));
                }
            }
            if parent_of.insert(c, (p, pose_of(&j.origin))).is_some() {
                return Err(urdf_err(path, format!("link {c:?} has two parent joints")));
            }
        }
        let root_from = |link: &str| -> Result<Isometry3<f64>> {
            let mut iso = Isometry3::identity();
            let mut cur = link;
            for _ in 0..=robot.links.len() {
                match parent_of.get(cur) {
                    None => return Ok(iso),
                    Some((p, t)) => {
                        iso = t * iso;
                        cur = p;
                    }
                }
            }
            Err(urdf_err(
                path,
                format!("kinematic loop through link {link:?}"),
            ))
        };
        let root_from_tool = root_from(tool_link)?;
        // All links must hang off the tool link's tree.
        let tool_root = {
            let mut cur = tool_link;
            while let Some((p, _)) = parent_of.get(cur) {
                cur = p;
            }
            cur
        };
        let tool_from_root = root_from_tool.inverse();
        let mut colliders = Vec::new();
        let mut visuals = Vec::new();
        for link in &robot.links {
            let mut r = link.name.as_str();
            while let Some((p, _)) = parent_of.get(r) {
                r = p;
            }
            if r != tool_root {
                return Err(urdf_err(
                    path,
                    format!("link {:?} is not connected to the tool link", link.name),
                ));
            }
            let tool_from_link = tool_from_root * root_from(&link.name)?;
            for c in &link.collision {
                let geo = Geometry::load(&c.geometry, path, urdf_dir, package_root)?;
                let (shape, shape_from_geo) = geo.parry_shape(path)?;
                colliders.push(Collider {
                    tool_from_shape: tool_from_link * pose_of(&c.origin) * shape_from_geo,
                    shape,
                });
            }
            for v in &link.visual {
                let geo = Geometry::load(&v.geometry, path, urdf_dir, package_root)?;
                let iso = tool_from_link * pose_of(&v.origin);
                let (vs, fs) = geo.triangles();
                let vs = vs
                    .iter()
                    .map(|p| {
                        let q = iso * Point3::new(p[0], p[1], p[2]);
                        [q.x as f32, q.y as f32, q.z as f32]
                    })
                    .collect();
                visuals.push((vs, fs));
            }
        }
        Ok(Gripper {
            name: robot.name.clone(),
            colliders,
            visuals,
            jaw_radius: DEFAULT_JAW_RADIUS,
            jaw_depth: DEFAULT_JAW_DEPTH,
        })
    }

    /// Sets the jaw radius (m): cloth within this rest distance of the grasp point is held.
    pub fn with_jaw_radius(mut self, radius: f64) -> Result<Gripper> {
        if !radius.is_finite() || !(0.0..=0.5).contains(&radius) {
            return Err(Error::Config {
                field: "jaw_radius",
                value: radius.to_string(),
                message: "must lie in [0, 0.5] m".into(),
            });
        }
        self.jaw_radius = radius;
        Ok(self)
    }

    /// Sets the jaw depth (m): in the hanging start, cloth between the pads — within the jaw
    /// radius of the vertical mid-plane of the jaws and up to this height above the pinch
    /// point — is clamped too, as a parallel gripper clamps everything between its pads.
    pub fn with_jaw_depth(mut self, depth: f64) -> Result<Gripper> {
        if !depth.is_finite() || !(0.0..=0.5).contains(&depth) {
            return Err(Error::Config {
                field: "jaw_depth",
                value: depth.to_string(),
                message: "must lie in [0, 0.5] m".into(),
            });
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
        self.visual_meshes_at(0.0)
    }

    /// Visual meshes in the world frame with the gripper turned by `yaw` (rad) about z.
    pub fn visual_meshes_at(&self, yaw: f64) -> Vec<TriangleMesh> {
        let w = world_from_tool(yaw);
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
    /// shapes with the gripper turned by `yaw` (rad): 0 when none is inside. Cloth pressed
    /// into the jaws may sink in by up to about the cloth's gap to the surfaces; deeper means
    /// it passed into a finger.
    pub fn penetration(&self, vertices: &[[f32; 3]], yaw: f64) -> f64 {
        let colliders = self.world_colliders(yaw);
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

    /// Collision shapes posed in the world (parry poses), with the gripper turned by `yaw`.
    pub(crate) fn world_colliders(&self, yaw: f64) -> Vec<(Pose, SharedShape)> {
        let w = world_from_tool(yaw);
        self.colliders
            .iter()
            .map(|c| (to_parry_pose(&(w * c.tool_from_shape)), c.shape.clone()))
            .collect()
    }
}

/// A URDF geometry with its mesh (if any) loaded.
enum Geometry {
    Box([f64; 3]),
    Cylinder { radius: f64, length: f64 },
    Capsule { radius: f64, length: f64 },
    Sphere(f64),
    Mesh(Vec<[f64; 3]>, Vec<[u32; 3]>),
}

/// Resolves a URDF mesh filename.
pub fn resolve_mesh_path(
    uri: &str,
    urdf_path: &Path,
    urdf_dir: Option<&Path>,
    package_root: Option<&Path>,
) -> Result<PathBuf> {
    let tried: Vec<PathBuf> = if let Some(rest) = uri.strip_prefix("package://") {
        let Some(root) = package_root else {
            return Err(urdf_err(
                urdf_path,
                format!("mesh {uri:?} uses package:// but no package root was given"),
            ));
        };
        let mut c = vec![root.join(rest)];
        if let Some((_, inner)) = rest.split_once('/') {
            c.push(root.join(inner));
        }
        c
    } else if let Some(abs) = uri.strip_prefix("file://") {
        vec![PathBuf::from(abs)]
    } else {
        let p = PathBuf::from(uri);
        if p.is_absolute() {
            vec![p]
        } else {
            match package_root.or(urdf_dir) {
                Some(root) => vec![root.join(&p)],
                None => vec![p],
            }
        }
    };
    tried.iter().find(|p| p.is_file()).cloned().ok_or_else(|| {
        let list: Vec<String> = tried.iter().map(|p| p.display().to_string()).collect();
        urdf_err(
            urdf_path,
            format!("mesh {uri:?} not found (tried {})", list.join(", ")),
        )
    })
}

impl Geometry {
    fn load(
        g: &urdf_rs::Geometry,
        urdf_path: &Path,
        urdf_dir: Option<&Path>,
        package_root: Option<&Path>,
    ) -> Result<Geometry> {
        let positive = |what: &str, v: f64| -> Result<f64> {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(urdf_err(
                    urdf_path,
                    format!("{what} = {v} must be positive"),
                ))
            }
        };
        Ok(match g {
            urdf_rs::Geometry::Box { size } => Geometry::Box([
                positive("box size x", size.0[0])?,
                positive("box size y", size.0[1])?,
                positive("box size z", size.0[2])?,
            ]),
            urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
                radius: positive("cylinder radius", *radius)?,
                length: positive("cylinder length", *length)?,
            },
            urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
                radius: positive("capsule radius", *radius)?,
                length: positive("capsule length", *length)?,
            },
            urdf_rs::Geometry::Sphere { radius } => {
                Geometry::Sphere(positive("sphere radius", *radius)?)
            }
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let file = resolve_mesh_path(filename, urdf_path, urdf_dir, package_root)?;
                let s = scale.map(|s| s.0).unwrap_or([1.0; 3]);
                let (mut vs, fs) = read_mesh(&file)?;
                for v in &mut vs {
                    for k in 0..3 {
                        v[k] *= s[k];
                    }
                }
                if vs.len() < 4 || fs.is_empty() {
                    return Err(urdf_err(
                        &file,
                        "mesh has fewer than 4 vertices or no faces",
                    ));
                }
                Geometry::Mesh(vs, fs)
            }
        })
    }

    /// The parry shape and the pose of the shape within the URDF geometry frame.
    fn parry_shape(&self, path: &Path) -> Result<(SharedShape, Isometry3<f64>)> {
        let id = Isometry3::identity();
        // parry's cylinder and capsule axis is y; URDF's is z.
        let y_to_z = Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2);
        Ok(match self {
            Geometry::Box(s) => (
                SharedShape::cuboid(s[0] as f32 / 2.0, s[1] as f32 / 2.0, s[2] as f32 / 2.0),
                id,
            ),
            Geometry::Cylinder { radius, length } => (
                SharedShape::cylinder(*length as f32 / 2.0, *radius as f32),
                y_to_z,
            ),
            Geometry::Capsule { radius, length } => (
                SharedShape::capsule_z(*length as f32 / 2.0, *radius as f32),
                id,
            ),
            Geometry::Sphere(r) => (SharedShape::ball(*r as f32), id),
            Geometry::Mesh(vs, _) => {
                let pts: Vec<Vector> = vs
                    .iter()
                    .map(|v| Vector::new(v[0] as f32, v[1] as f32, v[2] as f32))
                    .collect();
                let hull = SharedShape::convex_hull(&pts).ok_or_else(|| {
                    urdf_err(path, "collision mesh is degenerate (no convex hull)")
                })?;
                (hull, id)
            }
        })
    }

    /// Tessellation of the geometry (in its own frame) for rendering.
    fn triangles(&self) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        match self {
            Geometry::Box(s) => {
                let h = [s[0] / 2.0, s[1] / 2.0, s[2] / 2.0];
                let mut vs = Vec::with_capacity(8);
                for i in 0..8 {
                    let sg = |b: usize| if i >> b & 1 == 1 { 1.0 } else { -1.0 };
                    vs.push([sg(0) * h[0], sg(1) * h[1], sg(2) * h[2]]);
                }
                // Corner index bits: x = 1, y = 2, z = 4; outward counter-clockwise quads.
                let quads = [
                    [0, 2, 3, 1], // -z
                    [4, 5, 7, 6], // +z
                    [0, 1, 5, 4], // -y
                    [2, 6, 7, 3], // +y
                    [0, 4, 6, 2], // -x
                    [1, 3, 7, 5], // +x
                ];
                let mut fs = Vec::new();
                for q in quads {
                    fs.push([q[0], q[1], q[2]]);
                    fs.push([q[0], q[2], q[3]]);
                }
                (vs, fs)
            }
            Geometry::Cylinder { radius, length } => {
                lathe(&[[*radius, -length / 2.0], [*radius, length / 2.0]])
            }
            Geometry::Sphere(r) => {
                let prof: Vec<[f64; 2]> = (1..12)
                    .map(|i| {
                        let a = std::f64::consts::PI * (i as f64 / 12.0 - 0.5);
                        [r * a.cos(), r * a.sin()]
                    })
                    .collect();
                lathe_closed(&prof, -r, *r)
            }
            Geometry::Capsule { radius, length } => {
                let h = length / 2.0;
                let mut prof = Vec::new();
                for i in 1..=6 {
                    let a = std::f64::consts::FRAC_PI_2 * (i as f64 / 6.0 - 1.0);
                    prof.push([radius * a.cos(), -h + radius * a.sin()]);
                }
                for i in 0..6 {
                    let a = std::f64::consts::FRAC_PI_2 * (i as f64 / 6.0);
                    prof.push([radius * a.cos(), h + radius * a.sin()]);
                }
                lathe_closed(&prof, -h - radius, h + radius)
            }
            Geometry::Mesh(vs, fs) => (vs.clone(), fs.clone()),
        }
    }
}

const SEGMENTS: u32 = 24;

/// Surface of revolution about z of a profile of (radius, z) points, with flat caps.
fn lathe(profile: &[[f64; 2]]) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let (zb, zt) = (profile[0][1], profile[profile.len() - 1][1]);
    let mut vs = vec![[0.0, 0.0, zb], [0.0, 0.0, zt]];
    let rings = profile.len() as u32;
    for p in profile {
        for s in 0..SEGMENTS {
            let a = std::f64::consts::TAU * s as f64 / SEGMENTS as f64;
            vs.push([p[0] * a.cos(), p[0] * a.sin(), p[1]]);
        }
    }
    let at = |r: u32, s: u32| 2 + r * SEGMENTS + s % SEGMENTS;
    let mut fs = Vec::new();
    for s in 0..SEGMENTS {
        fs.push([0, at(0, s + 1), at(0, s)]);
        fs.push([1, at(rings - 1, s), at(rings - 1, s + 1)]);
        for r in 0..rings - 1 {
            fs.push([at(r, s), at(r, s + 1), at(r + 1, s + 1)]);
            fs.push([at(r, s), at(r + 1, s + 1), at(r + 1, s)]);
        }
    }
    (vs, fs)
}

/// Like [`lathe`] but the caps are poles at `zb` and `zt` (spheres, capsules).
fn lathe_closed(profile: &[[f64; 2]], zb: f64, zt: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let (mut vs, fs) = lathe(profile);
    vs[0][2] = zb;
    vs[1][2] = zt;
    (vs, fs)
}

/// Reads a mesh for URDF geometry: Wavefront OBJ or STL (binary or ASCII).
fn read_mesh(path: &Path) -> Result<(Vec<[f64; 3]>, Vec<[u32; 3]>)> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "obj" => read_obj(path, &String::from_utf8_lossy(&bytes)),
        "stl" => read_stl(path, &bytes),
        _ => Err(urdf_err(
            path,
            format!("unsupported mesh format {ext:?} (use .obj or .stl)"),
        )),
    }
}

fn read_obj(path: &Path, text: &str) -> Result<(Vec<[f64; 3]>, Vec<[u32; 3]>)> {
    let mut vs = Vec::new();
    let mut fs = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let bad = |m: &str| Error::Obj {
            path: path.to_path_buf(),
            line: n + 1,
            message: m.to_string(),
        };
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f64> = it
                    .take(3)
                    .map(|t| t.parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| bad("vertex coordinate is not a number"))?;
                if c.len() != 3 || c.iter().any(|x| !x.is_finite()) {
                    return Err(bad("vertex needs 3 finite coordinates"));
                }
                vs.push([c[0], c[1], c[2]]);
            }
            Some("f") => {
                let idx: Vec<u32> = it
                    .map(|t| {
                        let i: i64 = t
                            .split('/')
                            .next()
                            .unwrap_or("")
                            .parse()
                            .map_err(|_| bad("bad face index"))?;
                        let i = if i < 0 { vs.len() as i64 + i } else { i - 1 };
                        if i < 0 || i >= vs.len() as i64 {
                            return Err(bad("face index out of range"));
                        }
                        Ok(i as u32)
                    })
                    .collect::<Result<_>>()?;
                if idx.len() < 3 {
                    return Err(bad("face needs at least 3 vertices"));
                }
                for k in 1..idx.len() - 1 {
                    fs.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok((vs, fs))
}

fn read_stl(path: &Path, bytes: &[u8]) -> Result<(Vec<[f64; 3]>, Vec<[u32; 3]>)> {
    let mut vs = Vec::new();
    let mut fs = Vec::new();
    let binary_len = |n: usize| 84 + 50 * n;
    let is_binary = bytes.len() >= 84 && {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        binary_len(n) == bytes.len()
    };
    if is_binary {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        for t in 0..n {
            let base = 84 + 50 * t + 12;
            let mut tri = [0u32; 3];
            for (k, slot) in tri.iter_mut().enumerate() {
                let mut p = [0.0; 3];
                for (c, pc) in p.iter_mut().enumerate() {
                    let o = base + 12 * k + 4 * c;
                    *pc = f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]])
                        as f64;
                }
                *slot = vs.len() as u32;
                vs.push(p);
            }
            fs.push(tri);
        }
    } else {
        let text = String::from_utf8_lossy(bytes);
        let mut cur = Vec::new();
        for line in text.lines() {
            let mut it = line.split_whitespace();
            if it.next() == Some("vertex") {
                let c: Vec<f64> = it.filter_map(|t| t.parse().ok()).collect();
                if c.len() != 3 {
                    return Err(urdf_err(path, "ASCII STL vertex needs 3 numbers"));
                }
                cur.push(vs.len() as u32);
                vs.push([c[0], c[1], c[2]]);
                if cur.len() == 3 {
                    fs.push([cur[0], cur[1], cur[2]]);
                    cur.clear();
                }
            }
        }
    }
    if vs.iter().flatten().any(|x| !x.is_finite()) {
        return Err(urdf_err(path, "STL has non-finite coordinates"));
    }
    Ok((vs, fs))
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
        let cs = g.world_colliders(0.0);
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
        assert_eq!(g.penetration(&free, 0.0), 0.0);
        let sunk = [[0.0, 0.0, 0.0], [0.006, 0.0, 0.0], [-0.009, 0.01, 0.04]];
        assert!((g.penetration(&sunk[..2], 0.0) - 0.001).abs() < 1e-6);
        assert!((g.penetration(&sunk, 0.0) - 0.004).abs() < 1e-6);
        let turned = sunk.map(|p| [-p[1], p[0], p[2]]);
        let quarter = std::f64::consts::FRAC_PI_2;
        assert!((g.penetration(&turned, quarter) - 0.004).abs() < 1e-6);
        assert_eq!(g.penetration(&sunk[..2], quarter), 0.0);
    }
}
