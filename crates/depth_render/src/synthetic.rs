//! Synthetic meshes with known geometry, for tests, benchmarks and examples: a folded hanging
//! cloth (a stand-in for a draped garment), spheres, planes and boxes (a gripper stand-in), and
//! a lab around a hanging garment.

use std::f64::consts::PI;

/// An owned triangle mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OwnedMesh {
    /// Vertex positions, metres.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles.
    pub faces: Vec<[u32; 3]>,
}

impl OwnedMesh {
    /// Borrows the mesh for rendering.
    pub fn as_mesh(&self, is_object: bool) -> crate::Mesh<'_> {
        crate::Mesh {
            vertices: &self.vertices,
            faces: &self.faces,
            is_object,
        }
    }
}

fn grid_faces(nu: usize, nv: usize) -> Vec<[u32; 3]> {
    let mut faces = Vec::with_capacity(2 * (nu - 1) * (nv - 1));
    for j in 0..nv - 1 {
        for i in 0..nu - 1 {
            let a = (j * nu + i) as u32;
            let b = a + 1;
            let c = a + nu as u32;
            let d = c + 1;
            faces.push([a, c, b]);
            faces.push([b, c, d]);
        }
    }
    faces
}

/// A cloth-like sheet of `n × n` vertices hanging below the origin (the grasp point), `width`
/// wide and `length` long: a height field in the x–z plane whose folds deepen downwards, with
/// overhanging pleats and a sideways swing so that views from around the dome see
/// self-occlusions and depth discontinuities. `n = 71` gives 5,041 vertices, 9,800 triangles.
pub fn folded_cloth(n: usize, width: f64, length: f64) -> OwnedMesh {
    let n = n.max(2);
    let mut vertices = Vec::with_capacity(n * n);
    for j in 0..n {
        let t = j as f64 / (n - 1) as f64; // 0 at the grasp, 1 at the hem
        for i in 0..n {
            let s = i as f64 / (n - 1) as f64 - 0.5; // −½ … ½ across
            // The sheet narrows towards the grasp point, as cloth gathered in a gripper does.
            let spread = 0.15 + 0.85 * t.sqrt();
            let mut x = s * width * spread;
            let amp = 0.06 * t + 0.02;
            let phase = 2.0 * PI * (3.0 * s + 0.4 * t);
            // Pleats: the sheet folds back and forth in y, and x is pushed sideways so that each
            // fold overhangs its neighbour.
            let y = amp * phase.sin() + 0.05 * t * t * (2.0 * PI * s).cos();
            x += 0.6 * amp * phase.cos() * spread;
            let z = -length * t + 0.03 * (PI * s).cos() * t;
            vertices.push([x as f32, y as f32, z as f32]);
        }
    }
    OwnedMesh {
        vertices,
        faces: grid_faces(n, n),
    }
}

/// A UV sphere with `n_lat` latitude bands and `n_lon` longitude segments. Vertices lie on the
/// sphere, so the facets lie inside it by at most `r (1 − cos(π / n_lat))`.
pub fn sphere(centre: [f64; 3], radius: f64, n_lat: usize, n_lon: usize) -> OwnedMesh {
    let (n_lat, n_lon) = (n_lat.max(2), n_lon.max(3));
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    vertices.push([centre[0], centre[1], centre[2] + radius]);
    for a in 1..n_lat {
        let th = PI * a as f64 / n_lat as f64;
        for b in 0..n_lon {
            let ph = 2.0 * PI * b as f64 / n_lon as f64;
            vertices.push([
                centre[0] + radius * th.sin() * ph.cos(),
                centre[1] + radius * th.sin() * ph.sin(),
                centre[2] + radius * th.cos(),
            ]);
        }
    }
    vertices.push([centre[0], centre[1], centre[2] - radius]);
    let ring = |a: usize, b: usize| (1 + (a - 1) * n_lon + b % n_lon) as u32;
    let bottom = (vertices.len() - 1) as u32;
    for b in 0..n_lon {
        faces.push([0, ring(1, b), ring(1, b + 1)]);
        faces.push([bottom, ring(n_lat - 1, b + 1), ring(n_lat - 1, b)]);
    }
    for a in 1..n_lat - 1 {
        for b in 0..n_lon {
            faces.push([ring(a, b), ring(a + 1, b), ring(a + 1, b + 1)]);
            faces.push([ring(a, b), ring(a + 1, b + 1), ring(a, b + 1)]);
        }
    }
    OwnedMesh {
        vertices: vertices
            .into_iter()
            .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
            .collect(),
        faces,
    }
}

/// A planar `n × n`-vertex grid spanning `origin + a·e1 + b·e2` for `a, b ∈ [0, 1]`.
pub fn plane(origin: [f64; 3], e1: [f64; 3], e2: [f64; 3], n: usize) -> OwnedMesh {
    let n = n.max(2);
    let mut vertices = Vec::with_capacity(n * n);
    for j in 0..n {
        let b = j as f64 / (n - 1) as f64;
        for i in 0..n {
            let a = i as f64 / (n - 1) as f64;
            vertices.push([
                (origin[0] + a * e1[0] + b * e2[0]) as f32,
                (origin[1] + a * e1[1] + b * e2[1]) as f32,
                (origin[2] + a * e1[2] + b * e2[2]) as f32,
            ]);
        }
    }
    OwnedMesh {
        vertices,
        faces: grid_faces(n, n),
    }
}

/// An axis-aligned box (12 triangles), e.g. a stand-in for the gripper's fingers.
pub fn cuboid(centre: [f64; 3], half: [f64; 3]) -> OwnedMesh {
    let mut vertices = Vec::with_capacity(8);
    for k in 0..8 {
        let sx = if k & 1 == 0 { -1.0 } else { 1.0 };
        let sy = if k & 2 == 0 { -1.0 } else { 1.0 };
        let sz = if k & 4 == 0 { -1.0 } else { 1.0 };
        vertices.push([
            (centre[0] + sx * half[0]) as f32,
            (centre[1] + sy * half[1]) as f32,
            (centre[2] + sz * half[2]) as f32,
        ]);
    }
    let quads = [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    let faces = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    OwnedMesh { vertices, faces }
}

/// The lab around a garment held above the origin (world frame, z up): a table 1.4 × 1.2 m
/// whose top is at height `table_top` (just below the hem), the floor at −1.6 m, a wall 1.2 m
/// behind (+y) and a person-sized box 0.85 m beside it — the clutter a robot's camera sees.
pub fn lab(table_top: f64) -> Vec<OwnedMesh> {
    vec![
        cuboid([0.0, -0.2, table_top - 0.02], [0.7, 0.6, 0.02]),
        plane([-3.0, -3.0, -1.6], [6.0, 0.0, 0.0], [0.0, 6.0, 0.0], 4),
        plane([-3.0, 1.2, -2.0], [6.0, 0.0, 0.0], [0.0, 0.0, 4.0], 4),
        cuboid([0.85, -0.35, -0.7], [0.2, 0.15, 0.9]),
    ]
}
