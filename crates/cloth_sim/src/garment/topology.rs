//! Mesh topology: the checks a garment mesh must pass before it can be draped, and its
//! boundary loops (the garment's openings).
//!
//! A valid garment is an oriented 2-manifold with boundary: every edge lies on one or two
//! triangles, two triangles sharing an edge traverse it in opposite directions, the triangles
//! around each vertex form a single fan, no triangle is degenerate, every vertex is used and
//! the mesh is one connected piece. Its boundary then splits into closed loops, one per
//! opening, and V − E + F = 2 − (number of openings) for a garment of sphere topology.

use crate::error::{Error, Result};
use std::collections::HashMap;

/// Largest and smallest plausible garment extent, metres (a mesh outside is in the wrong unit).
pub const MAX_EXTENT_M: f64 = 5.0;
pub const MIN_EXTENT_M: f64 = 0.05;

/// Undirected edge → the faces using it, with the direction each traverses it.
pub(crate) fn edge_map(faces: &[[u32; 3]]) -> HashMap<(u32, u32), Vec<(u32, bool)>> {
    let mut map: HashMap<(u32, u32), Vec<(u32, bool)>> = HashMap::with_capacity(faces.len() * 2);
    for (f, t) in faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            map.entry((a.min(b), a.max(b)))
                .or_default()
                .push((f as u32, a < b));
        }
    }
    map
}

/// Size of the axis-aligned bounding box, metres.
pub fn extent(vertices: &[[f32; 3]]) -> [f64; 3] {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k] as f64);
            hi[k] = hi[k].max(v[k] as f64);
        }
    }
    [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]]
}

fn mesh_err(msg: String) -> Error {
    Error::Mesh(msg)
}

/// Validates a garment mesh (see the module docs); errors name the face, edge or vertex.
pub fn validate(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> Result<()> {
    let n = vertices.len();
    if n < 3 || faces.is_empty() {
        return Err(mesh_err(format!(
            "{n} vertices and {} faces: a garment needs at least one triangle",
            faces.len()
        )));
    }
    if let Some(i) = vertices
        .iter()
        .position(|v| v.iter().any(|c| !c.is_finite()))
    {
        return Err(mesh_err(format!(
            "vertex {i} has a non-finite coordinate {:?}",
            vertices[i]
        )));
    }
    let e = extent(vertices);
    let size = e[0].max(e[1]).max(e[2]);
    if size > MAX_EXTENT_M {
        return Err(mesh_err(format!(
            "the mesh is {size:.3} units across: larger than {MAX_EXTENT_M} m, so it is probably in cm or mm; \
             garments must be given in metres"
        )));
    }
    if size < MIN_EXTENT_M {
        return Err(mesh_err(format!(
            "the mesh is {size:.5} units across: smaller than {MIN_EXTENT_M} m, so it is probably not in metres \
             (garments must be given in metres)"
        )));
    }
    // Zero-area tolerance relative to the garment size: (1e-6·size)².
    let min_area = (1e-6 * size).powi(2);
    for (f, t) in faces.iter().enumerate() {
        if let Some(&v) = t.iter().find(|&&v| v as usize >= n) {
            return Err(mesh_err(format!(
                "face {f} uses vertex {v}, but there are only {n} vertices"
            )));
        }
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return Err(mesh_err(format!(
                "face {f} {t:?} repeats a vertex (degenerate face)"
            )));
        }
        let area = triangle_area(vertices, *t);
        if !(area > min_area) {
            return Err(mesh_err(format!(
                "face {f} {t:?} has area {area:.3e} m² (degenerate face: its vertices are collinear)"
            )));
        }
    }
    let edges = edge_map(faces);
    let mut sorted: Vec<_> = edges.iter().collect();
    sorted.sort_by_key(|(k, _)| **k);
    for (&(a, b), users) in sorted {
        if users.len() > 2 {
            let fs: Vec<u32> = users.iter().map(|u| u.0).collect();
            return Err(mesh_err(format!(
                "edge ({a}, {b}) is shared by {} faces {fs:?}: the mesh is not edge-manifold",
                users.len()
            )));
        }
        if users.len() == 2 && users[0].1 == users[1].1 {
            return Err(mesh_err(format!(
                "faces {} and {} traverse edge ({a}, {b}) in the same direction: inconsistent orientation \
                 (or a Möbius-like surface)",
                users[0].0, users[1].0
            )));
        }
    }
    // Vertex manifoldness: the faces around a vertex, linked through their shared edges at
    // that vertex, form one fan.
    let mut around: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (f, t) in faces.iter().enumerate() {
        for &v in t {
            around[v as usize].push(f as u32);
        }
    }
    if let Some(v) = around.iter().position(|a| a.is_empty()) {
        return Err(mesh_err(format!("vertex {v} is used by no face")));
    }
    for (v, fs) in around.iter().enumerate() {
        let fans = count_fans(v as u32, fs, faces, &edges);
        if fans > 1 {
            return Err(mesh_err(format!(
                "vertex {v} is non-manifold: its {} faces form {fans} separate fans",
                fs.len()
            )));
        }
    }
    let comps = components(n, faces);
    if comps > 1 {
        return Err(mesh_err(format!(
            "the mesh has {comps} separate pieces; a garment must be one connected piece"
        )));
    }
    Ok(())
}

fn count_fans(
    v: u32,
    fs: &[u32],
    faces: &[[u32; 3]],
    edges: &HashMap<(u32, u32), Vec<(u32, bool)>>,
) -> usize {
    let mut seen: Vec<bool> = vec![false; fs.len()];
    let idx = |f: u32| fs.iter().position(|&g| g == f);
    let mut fans = 0;
    for s in 0..fs.len() {
        if seen[s] {
            continue;
        }
        fans += 1;
        let mut stack = vec![s];
        seen[s] = true;
        while let Some(i) = stack.pop() {
            let t = faces[fs[i] as usize];
            for &w in t.iter().filter(|&&w| w != v) {
                for &(g, _) in &edges[&(v.min(w), v.max(w))] {
                    if let Some(j) = idx(g)
                        && !seen[j]
                    {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
    }
    fans
}

/// Number of connected pieces (vertices linked by faces).
pub fn components(n: usize, faces: &[[u32; 3]]) -> usize {
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for t in faces {
        for k in 1..3 {
            let (a, b) = (find(&mut parent, t[0]), find(&mut parent, t[k]));
            if a != b {
                parent[a.max(b) as usize] = a.min(b);
            }
        }
    }
    let used: std::collections::HashSet<u32> = faces.iter().flatten().copied().collect();
    let roots: std::collections::HashSet<u32> =
        used.iter().map(|&v| find(&mut parent, v)).collect();
    roots.len()
}

pub fn triangle_area(v: &[[f32; 3]], t: [u32; 3]) -> f64 {
    let p = |i: u32| v[i as usize].map(|c| c as f64);
    let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let x = [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ];
    0.5 * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()
}

/// Boundary loops of a valid mesh, each a closed vertex cycle following the faces'
/// orientation, sorted by their smallest vertex.
pub fn boundary_loops(faces: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let edges = edge_map(faces);
    let mut next: HashMap<u32, u32> = HashMap::new();
    for t in faces {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if edges[&(a.min(b), a.max(b))].len() == 1 {
                next.insert(a, b);
            }
        }
    }
    let mut starts: Vec<u32> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut done = std::collections::HashSet::new();
    let mut loops = Vec::new();
    for s in starts {
        if done.contains(&s) {
            continue;
        }
        let mut lp = vec![s];
        done.insert(s);
        let mut v = next[&s];
        while v != s {
            lp.push(v);
            done.insert(v);
            match next.get(&v) {
                Some(&w) => v = w,
                None => break,
            }
            if lp.len() > next.len() {
                break;
            }
        }
        loops.push(lp);
    }
    loops
}

/// V − E + F.
pub fn euler_characteristic(n_vertices: usize, faces: &[[u32; 3]]) -> i64 {
    n_vertices as i64 - edge_map(faces).len() as i64 + faces.len() as i64
}
