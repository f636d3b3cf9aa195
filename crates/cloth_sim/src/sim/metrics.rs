//! Measurements on a draped mesh: edge strain, centre of mass, energy, self-intersections.

use super::rest_shape::{RestShape, dihedral, v3, wrap_angle};
use glam::DVec3;

pub use super::collision::{
    count_self_intersections, self_intersecting_pairs, triangles_intersect,
};

/// Edge strain ε = l/L − 1 over the edges (`rest` holds the rest lengths L):
/// (largest stretch max ε, mean |ε|, largest compression max −ε).
///
/// Stretch is what a hanging garment's weight does to the fabric and what the realism bound
/// limits; compression is where the cloth bunches (near the jaws, in folds) and buckles at a
/// scale the mesh does not resolve, so it is reported separately.
pub fn edge_strain(vertices: &[[f32; 3]], edges: &[[u32; 2]], rest: &[f64]) -> (f64, f64, f64) {
    let mut max = 0.0f64;
    let mut min = 0.0f64;
    let mut sum = 0.0;
    for (e, &l0) in edges.iter().zip(rest) {
        let l = (v3(vertices[e[1] as usize]) - v3(vertices[e[0] as usize])).length();
        let s = l / l0 - 1.0;
        max = max.max(s);
        min = min.min(s);
        sum += s.abs();
    }
    (
        max,
        if edges.is_empty() {
            0.0
        } else {
            sum / edges.len() as f64
        },
        -min,
    )
}

/// [`edge_strain`] of `draped` against the rest mesh `rest` (same faces).
pub fn strain_against(
    rest: &[[f32; 3]],
    draped: &[[f32; 3]],
    faces: &[[u32; 3]],
) -> (f64, f64, f64) {
    let mut edges: Vec<[u32; 2]> = faces
        .iter()
        .flat_map(|f| (0..3).map(move |k| [f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3])]))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let l0: Vec<f64> = edges
        .iter()
        .map(|e| (v3(rest[e[1] as usize]) - v3(rest[e[0] as usize])).length())
        .collect();
    edge_strain(draped, &edges, &l0)
}

/// Centre of mass of a cloth of uniform areal density (lumped vertex masses from areas).
pub fn center_of_mass(vertices: &[[f32; 3]], faces: &[[u32; 3]], rest: &[[f32; 3]]) -> [f64; 3] {
    let mut m = vec![0.0; vertices.len()];
    for f in faces {
        let [a, b, c] = f.map(|i| v3(rest[i as usize]));
        let area = 0.5 * (b - a).cross(c - a).length();
        for &i in f {
            m[i as usize] += area / 3.0;
        }
    }
    let total: f64 = m.iter().sum();
    let c = vertices
        .iter()
        .zip(&m)
        .map(|(p, &mi)| v3(*p) * mi)
        .sum::<DVec3>()
        / total;
    [c.x, c.y, c.z]
}

/// Mechanical energy of the free vertices (held vertices, w = 0, do no work).
pub fn energy(
    topo: &RestShape,
    x: &[DVec3],
    v: &[DVec3],
    w: &[f64],
    gravity: f64,
) -> super::Energy {
    let mut kinetic = 0.0;
    let mut grav = 0.0;
    for i in 0..x.len() {
        if w[i] > 0.0 {
            let m = topo.mass[i];
            kinetic += 0.5 * m * v[i].length_squared();
            grav += m * gravity * x[i].z;
        }
    }
    let mut elastic = 0.0;
    for (k, e) in topo.edges.iter().enumerate() {
        let a = topo.edge_compliance[k];
        if a > 0.0 {
            let c = (x[e[1] as usize] - x[e[0] as usize]).length() - topo.edge_rest[k];
            elastic += 0.5 * c * c / a;
        }
    }
    for (k, h) in topo.hinges.iter().enumerate() {
        let a = topo.hinge_compliance[k];
        if a > 0.0
            && let Some((t, _)) = dihedral(h.map(|i| x[i as usize]))
        {
            let c = wrap_angle(t - topo.hinge_rest[k]);
            elastic += 0.5 * c * c / a;
        }
    }
    super::Energy {
        kinetic,
        gravitational: grav,
        elastic,
    }
}

/// Intersecting triangle pairs that are not neighbours one ring apart (no vertex of one shares
/// an edge with a vertex of the other).
///
/// Tolerance, documented: at a seam the two layers meet in a crease as sharp as the mesh
/// allows, and triangles on either side of it, one ring apart, can graze each other there.
/// That is a crease artefact of the discretisation, not one layer passing through another,
/// which always involves triangles far apart on the mesh; those are what this counts.
pub fn nonlocal_self_intersections(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> Vec<(u32, u32)> {
    let mut nb: Vec<Vec<u32>> = vec![Vec::new(); vertices.len()];
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            nb[a as usize].push(b);
            nb[b as usize].push(a);
        }
    }
    self_intersecting_pairs(vertices, faces)
        .into_iter()
        .filter(|&(a, b)| {
            let (fa, fb) = (faces[a as usize], faces[b as usize]);
            !fa.iter()
                .any(|&u| fb.iter().any(|v| nb[u as usize].contains(v)))
        })
        .collect()
}
