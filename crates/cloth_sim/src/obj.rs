//! Wavefront OBJ triangle meshes: the crate's one OBJ reader, for garment meshes
//! ([`crate::garment::io`]) and the gripper's URDF meshes ([`crate::gripper`]), and the
//! writer of the garments' and drapes' meshes. The reader is strict: an unknown statement, a
//! malformed number or index, or a file without faces is an [`Error::Obj`] naming the file and
//! the line.

use crate::error::{Error, Result};
use std::path::Path;
use std::str::FromStr;

/// A coordinate type the reader parses into (garments keep f32, the gripper's meshes f64),
/// each parsed straight from the text.
pub trait Coordinate: FromStr + Copy + Default {
    fn is_finite(self) -> bool;
}

impl Coordinate for f32 {
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
}

impl Coordinate for f64 {
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
}

/// A triangle mesh as plain arrays: vertex positions and triangles (indices into them).
pub type Mesh<T = f32> = (Vec<[T; 3]>, Vec<[u32; 3]>);

/// Parses OBJ text into vertices and triangles (polygons fanned from their first vertex);
/// `path` only names the source in errors.
pub fn parse<T: Coordinate>(text: &str, path: &Path) -> Result<Mesh<T>> {
    let err = |line: usize, message: String| Error::Obj {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut vertices: Vec<[T; 3]> = Vec::new();
    let mut faces: Vec<(usize, [u32; 3])> = Vec::new();
    for (ln, raw) in text.lines().enumerate() {
        let line = ln + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let mut parts = content.split_whitespace();
        let key = parts.next().unwrap_or("");
        let args: Vec<&str> = parts.collect();
        match key {
            "v" => {
                if !(args.len() == 3 || args.len() == 4 || args.len() == 6) {
                    return Err(err(
                        line,
                        format!("`v` needs 3 coordinates (got {}: {content:?})", args.len()),
                    ));
                }
                let mut p = [T::default(); 3];
                for k in 0..3 {
                    let x: T = args[k].parse().map_err(|_| {
                        err(line, format!("coordinate {:?} is not a number", args[k]))
                    })?;
                    if !x.is_finite() {
                        return Err(err(line, format!("coordinate {:?} is not finite", args[k])));
                    }
                    p[k] = x;
                }
                vertices.push(p);
            }
            "f" => {
                if args.len() < 3 {
                    return Err(err(
                        line,
                        format!("a face needs at least 3 vertices (got {})", args.len()),
                    ));
                }
                let mut idx = Vec::with_capacity(args.len());
                for a in &args {
                    let first = a.split('/').next().unwrap_or("");
                    let i: i64 = first
                        .parse()
                        .map_err(|_| err(line, format!("face vertex {a:?} is not an index")))?;
                    let n = vertices.len() as i64;
                    let v = if i > 0 {
                        i - 1
                    } else if i < 0 {
                        n + i
                    } else {
                        return Err(err(line, "face index 0 (OBJ indices start at 1)".into()));
                    };
                    if v < 0 || v > u32::MAX as i64 {
                        return Err(err(
                            line,
                            format!("face index {i} refers to no vertex ({n} defined so far)"),
                        ));
                    }
                    idx.push(v as u32);
                }
                for k in 1..idx.len() - 1 {
                    faces.push((line, [idx[0], idx[k], idx[k + 1]]));
                }
            }
            "vt" | "vn" | "vp" | "g" | "o" | "s" | "usemtl" | "mtllib" | "l" | "p" => {}
            other => return Err(err(line, format!("unknown OBJ statement {other:?}"))),
        }
    }
    let n = vertices.len();
    for &(line, f) in &faces {
        if let Some(&v) = f.iter().find(|&&v| v as usize >= n) {
            return Err(err(
                line,
                format!(
                    "face index {} is out of range (the file has {n} vertices)",
                    v + 1
                ),
            ));
        }
    }
    if faces.is_empty() {
        return Err(err(
            text.lines().count(),
            format!("no faces ({n} vertices): not a mesh"),
        ));
    }
    Ok((vertices, faces.into_iter().map(|(_, f)| f).collect()))
}

/// The `v` and `f` statements of a mesh (f32 coordinates written to round-trip exactly; 1-based
/// indices).
pub fn write(
    out: &mut dyn std::io::Write,
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
) -> std::io::Result<()> {
    for v in vertices {
        writeln!(out, "v {} {} {}", v[0], v[1], v[2])?;
    }
    for f in faces {
        writeln!(out, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1)?;
    }
    Ok(())
}
