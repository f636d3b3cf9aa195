//! The gripper's meshes: mesh files of URDF geometry (OBJ through the crate's one reader,
//! [`crate::obj`]; STL, binary or ASCII) and the tessellation of the primitives.

use crate::error::{Error, Result};
use std::path::Path;

/// Vertices (m) and counter-clockwise triangles, in f64.
pub(super) type Mesh = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// A box of side lengths `s`, centred.
pub(super) fn cuboid(s: [f64; 3]) -> Mesh {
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

/// A cylinder about z, centred.
pub(super) fn cylinder(radius: f64, length: f64) -> Mesh {
    lathe(&[[radius, -length / 2.0], [radius, length / 2.0]])
}

/// A sphere, centred.
pub(super) fn sphere(r: f64) -> Mesh {
    let prof: Vec<[f64; 2]> = (1..12)
        .map(|i| {
            let a = std::f64::consts::PI * (i as f64 / 12.0 - 0.5);
            [r * a.cos(), r * a.sin()]
        })
        .collect();
    lathe_closed(&prof, -r, r)
}

/// A capsule about z, centred: `length` between the centres of its end caps.
pub(super) fn capsule(radius: f64, length: f64) -> Mesh {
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

const SEGMENTS: u32 = 24;

/// Surface of revolution about z of a profile of (radius, z) points, with flat caps.
fn lathe(profile: &[[f64; 2]]) -> Mesh {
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
fn lathe_closed(profile: &[[f64; 2]], zb: f64, zt: f64) -> Mesh {
    let (mut vs, fs) = lathe(profile);
    vs[0][2] = zb;
    vs[1][2] = zt;
    (vs, fs)
}

/// Reads a mesh for URDF geometry: Wavefront OBJ or STL (binary or ASCII).
pub(super) fn read(path: &Path) -> Result<Mesh> {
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
        "obj" => crate::obj::parse(&String::from_utf8_lossy(&bytes), path),
        "stl" => read_stl(path, &bytes),
        _ => Err(Error::urdf(
            path,
            format!("unsupported mesh format {ext:?} (use .obj or .stl)"),
        )),
    }
}
fn read_stl(path: &Path, bytes: &[u8]) -> Result<Mesh> {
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
                    return Err(Error::urdf(path, "ASCII STL vertex needs 3 numbers"));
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
        return Err(Error::urdf(path, "STL has non-finite coordinates"));
    }
    Ok((vs, fs))
}
