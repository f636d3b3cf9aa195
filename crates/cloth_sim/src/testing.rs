//! Test fixtures (feature `testing`, off by default): simple generated cloths for tests,
//! benches and the MuJoCo comparison — a rectangular grid, a narrow strip, and a closed
//! two-layer "pillowcase" (a tube sewn shut along the bottom, open at the top) that exercises
//! self-collision between layers like a real garment.

use crate::garment::{Category, Garment, GeometryTable, GraspLabel, Size};
use crate::material::Material;

/// A `nx × ny`-vertex grid of `width × height` metres in the z = 0 plane, corner at the origin,
/// triangulated with alternating diagonals (no preferred shear direction). Vertex (i, j) is
/// index `j·nx + i`.
pub fn grid(width: f64, height: f64, nx: usize, ny: usize) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    assert!(nx >= 2 && ny >= 2);
    let mut v = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            v.push([
                (width * i as f64 / (nx - 1) as f64) as f32,
                (height * j as f64 / (ny - 1) as f64) as f32,
                0.0,
            ]);
        }
    }
    let mut f = Vec::new();
    let id = |i: usize, j: usize| (j * nx + i) as u32;
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                f.push([a, b, c]);
                f.push([a, c, d]);
            } else {
                f.push([a, b, d]);
                f.push([b, c, d]);
            }
        }
    }
    (v, f)
}

/// A closed two-layer tube: front layer at z = +gap/2, back at z = −gap/2, sewn along the
/// left, right and bottom edges (those vertices are shared, at z = 0), open at the top.
/// Faces are counter-clockwise seen from outside.
pub fn pillowcase(width: f64, height: f64, edge: f64, gap: f64) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let nx = ((width / edge).round() as usize).max(2) + 1;
    let ny = ((height / edge).round() as usize).max(2) + 1;
    let mut v: Vec<[f32; 3]> = Vec::new();
    let pos = |i: usize, j: usize, z: f64| {
        [
            (width * i as f64 / (nx - 1) as f64) as f32,
            (height * j as f64 / (ny - 1) as f64) as f32,
            z as f32,
        ]
    };
    let seam = |i: usize, j: usize| i == 0 || i == nx - 1 || j == 0;
    let mut front = vec![0u32; nx * ny];
    let mut back = vec![0u32; nx * ny];
    for j in 0..ny {
        for i in 0..nx {
            let k = j * nx + i;
            if seam(i, j) {
                front[k] = v.len() as u32;
                back[k] = front[k];
                v.push(pos(i, j, 0.0));
            } else {
                front[k] = v.len() as u32;
                v.push(pos(i, j, gap / 2.0));
                back[k] = v.len() as u32;
                v.push(pos(i, j, -gap / 2.0));
            }
        }
    }
    let mut f = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let k = |a: usize, b: usize| b * nx + a;
            let q = [k(i, j), k(i + 1, j), k(i + 1, j + 1), k(i, j + 1)];
            let alt = (i + j) % 2 == 0;
            for (layer, flip) in [(&front, false), (&back, true)] {
                let t = q.map(|x| layer[x]);
                let tris = if alt {
                    [[t[0], t[1], t[2]], [t[0], t[2], t[3]]]
                } else {
                    [[t[0], t[1], t[3]], [t[1], t[2], t[3]]]
                };
                for mut tri in tris {
                    if flip {
                        tri.swap(1, 2);
                    }
                    f.push(tri);
                }
            }
        }
    }
    (v, f)
}

/// Wraps a bare mesh as a [`Garment`] with labels at the given vertices (ids 1..) and a
/// Euclidean geometry table (geodesic column = Euclidean; fixtures only).
pub fn garment(
    name: &str,
    category: Category,
    vertices: Vec<[f32; 3]>,
    faces: Vec<[u32; 3]>,
    label_vertices: &[u32],
    material: Material,
) -> Garment {
    let labels: Vec<GraspLabel> = label_vertices
        .iter()
        .enumerate()
        .map(|(k, &v)| GraspLabel {
            id: k as u32 + 1,
            vertex: v,
            panel: None,
        })
        .collect();
    let flat: Vec<[f64; 3]> = label_vertices
        .iter()
        .map(|&v| {
            let p = vertices[v as usize];
            [p[0] as f64, p[1] as f64, p[2] as f64]
        })
        .collect();
    let m = flat.len();
    let mut euclidean_cm = vec![0.0; m * m];
    for a in 0..m {
        for b in 0..m {
            let d: f64 = (0..3)
                .map(|c| (flat[a][c] - flat[b][c]).powi(2))
                .sum::<f64>()
                .sqrt();
            euclidean_cm[a * m + b] = 100.0 * d;
        }
    }
    Garment {
        name: name.into(),
        category,
        size: Size::M,
        vertices,
        faces,
        labels,
        material,
        geometry: GeometryTable {
            flat,
            geodesic_cm: euclidean_cm.clone(),
            euclidean_cm,
        },
    }
}

/// A pillowcase garment of about `width × height` m with labels at a few places: 1 top-left
/// corner of the front opening, 2 middle of the top front edge, 3 centre of the front, 4 a
/// bottom corner, 5 the middle of the left seam.
pub fn pillowcase_garment(
    width: f64,
    height: f64,
    edge: f64,
    gap: f64,
    material: Material,
) -> Garment {
    let (v, f) = pillowcase(width, height, edge, gap);
    let nearest = |p: [f64; 3]| {
        (0..v.len() as u32)
            .min_by(|&a, &b| {
                let d = |i: u32| {
                    let q = v[i as usize];
                    (0..3).map(|c| (q[c] as f64 - p[c]).powi(2)).sum::<f64>()
                };
                d(a).total_cmp(&d(b))
            })
            .unwrap()
    };
    let z = gap / 2.0;
    let labels = [
        nearest([0.0, height, 0.0]),
        nearest([width / 2.0, height, z]),
        nearest([width / 2.0, height / 2.0, z]),
        nearest([width, 0.0, 0.0]),
        nearest([0.0, height / 2.0, 0.0]),
    ];
    garment("pillowcase", Category::Sweater, v, f, &labels, material)
}
