//! A gripper from a URDF: forward kinematics at q = 0 into the tool frame, `<collision>`
//! geometry to parry3d shapes, `<visual>` geometry to triangle meshes, mesh paths resolved
//! (module docs of [`super`]).

use super::mesh::{self, Mesh};
use super::{Collider, DEFAULT_JAW_DEPTH, DEFAULT_JAW_RADIUS, Gripper};
use crate::error::{Error, Result};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::math::Vector;
use parry3d::shape::SharedShape;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn pose_of(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    )
}

/// Each link's parent joint: `parent_of[child] = (parent, parent_from_child at q = 0)`.
type Parents<'a> = HashMap<&'a str, (&'a str, Isometry3<f64>)>;

/// The gripper of a parsed URDF (see [`Gripper::from_urdf`]).
pub(super) fn from_robot(
    robot: &urdf_rs::Robot,
    tool_link: &str,
    path: &Path,
    urdf_dir: Option<&Path>,
    package_root: Option<&Path>,
) -> Result<Gripper> {
    if robot.links.is_empty() {
        return Err(Error::urdf(path, "robot has no links"));
    }
    let names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    if !names.contains(&tool_link) {
        return Err(Error::urdf(
            path,
            format!(
                "tool link {tool_link:?} not found (links: {})",
                names.join(", ")
            ),
        ));
    }
    let parent_of = parents(robot, &names, path)?;
    let (tool_root, root_from_tool) = to_root(&parent_of, tool_link, names.len(), path)?;
    let tool_from_root = root_from_tool.inverse();
    let mut colliders = Vec::new();
    let mut visuals = Vec::new();
    for link in &robot.links {
        // All links must hang off the tool link's tree.
        let (root, root_from_link) = to_root(&parent_of, &link.name, names.len(), path)?;
        if root != tool_root {
            return Err(Error::urdf(
                path,
                format!("link {:?} is not connected to the tool link", link.name),
            ));
        }
        let tool_from_link = tool_from_root * root_from_link;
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

/// The joints as each child link's parent, checked: every joint names known links, and no
/// link has two parent joints.
fn parents<'a>(robot: &'a urdf_rs::Robot, names: &[&str], path: &Path) -> Result<Parents<'a>> {
    let mut parent_of = Parents::new();
    for j in &robot.joints {
        let (p, c) = (j.parent.link.as_str(), j.child.link.as_str());
        for l in [p, c] {
            if !names.contains(&l) {
                return Err(Error::urdf(
                    path,
                    format!("joint {:?} names unknown link {l:?}", j.name),
                ));
            }
        }
        if parent_of.insert(c, (p, pose_of(&j.origin))).is_some() {
            return Err(Error::urdf(
                path,
                format!("link {c:?} has two parent joints"),
            ));
        }
    }
    Ok(parent_of)
}

/// The root of `link`'s tree and the root-from-link pose at q = 0, walking up at most
/// `n_links` joints: a longer walk goes round a kinematic loop.
fn to_root<'a>(
    parent_of: &Parents<'a>,
    link: &'a str,
    n_links: usize,
    path: &Path,
) -> Result<(&'a str, Isometry3<f64>)> {
    let mut iso = Isometry3::identity();
    let mut cur = link;
    for _ in 0..=n_links {
        match parent_of.get(cur) {
            None => return Ok((cur, iso)),
            Some((p, t)) => {
                iso = t * iso;
                cur = p;
            }
        }
    }
    Err(Error::urdf(
        path,
        format!("kinematic loop through link {link:?}"),
    ))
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
fn resolve_mesh_path(
    uri: &str,
    urdf_path: &Path,
    urdf_dir: Option<&Path>,
    package_root: Option<&Path>,
) -> Result<PathBuf> {
    let tried: Vec<PathBuf> = if let Some(rest) = uri.strip_prefix("package://") {
        let Some(root) = package_root else {
            return Err(Error::urdf(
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
        Error::urdf(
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
                Err(Error::urdf(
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
                let (mut vs, fs) = mesh::read(&file)?;
                for v in &mut vs {
                    for k in 0..3 {
                        v[k] *= s[k];
                    }
                }
                if vs.len() < 4 || fs.is_empty() {
                    return Err(Error::urdf(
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
                    Error::urdf(path, "collision mesh is degenerate (no convex hull)")
                })?;
                (hull, id)
            }
        })
    }

    /// Tessellation of the geometry (in its own frame) for rendering.
    fn triangles(&self) -> Mesh {
        match self {
            Geometry::Box(s) => mesh::cuboid(*s),
            Geometry::Cylinder { radius, length } => mesh::cylinder(*radius, *length),
            Geometry::Sphere(r) => mesh::sphere(*r),
            Geometry::Capsule { radius, length } => mesh::capsule(*radius, *length),
            Geometry::Mesh(vs, fs) => (vs.clone(), fs.clone()),
        }
    }
}
