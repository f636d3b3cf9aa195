//! The cloth's rest shape as the solver sees it: edges with their rest lengths, bending hinges
//! with their rest angles, lumped masses and the per-constraint compliances derived from the
//! material (see [`crate::material`]), plus the geodesic distances along the edges. (The
//! combinatorial checks a garment mesh must pass are [`crate::garment::topology`].)
//!
//! With ρ the areal density, α_s the material's stretch and α_b its bending compliance, and
//! A_f the rest area of face f:
//! - vertex mass `m_v = Σ_{f ∋ v} ρ A_f / 3` (lumped: a third of each face to each corner);
//! - edge (i, j) of rest length `l`: stretch compliance `α_s · l² / A_e` with
//!   `A_e = Σ_{f ∋ (i, j)} A_f / 3`, so that the stretch energy is that of a membrane whatever
//!   the mesh resolution;
//! - hinge over edge (i, j) between faces 1 and 2: the rest dihedral angle ([`dihedral`]) and
//!   bending compliance `α_b · (A₁ + A₂) / (3 l²)`.

use crate::error::{Error, Result};
use crate::material::Material;
use glam::DVec3;

/// Rest data of a triangle mesh, everything the solver needs besides positions.
#[derive(Clone, Debug)]
pub struct RestShape {
    /// Unique edges `[i, j]` with `i < j`, sorted.
    pub edges: Vec<[u32; 2]>,
    pub edge_rest: Vec<f64>,
    /// XPBD stretch compliance of each edge, m/N.
    pub edge_compliance: Vec<f64>,
    /// Hinges `[x0, x1, x2, x3]`: the shared edge (x0, x1) and the opposite vertices.
    pub hinges: Vec<[u32; 4]>,
    /// Rest dihedral angle of each hinge, rad, in (−π, π].
    pub hinge_rest: Vec<f64>,
    /// XPBD bending compliance of each hinge, 1/(N·m).
    pub hinge_compliance: Vec<f64>,
    /// Lumped vertex masses, kg.
    pub mass: Vec<f64>,
    /// Adjacency (CSR) over edges: neighbours of vertex v are `adj[adj_start[v]..adj_start[v+1]]`.
    pub adj_start: Vec<u32>,
    pub adj: Vec<(u32, f64)>,
}

pub fn v3(p: [f32; 3]) -> DVec3 {
    DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

/// Signed dihedral angle of hinge (x0, x1 | x2, x3), 0 when flat, and its gradient.
///
/// With `e = x1 − x0`, `nA = e × (x2 − x0)`, `nB = (x3 − x0) × e`, the angle is
/// `atan2((nA × nB)·ê, nA·nB)`. Its gradient (Bridson et al. 2003) is `−n̂A/hA` at x2 and
/// `−n̂B/hB` at x3 (h = the opposite vertex's distance to the edge line); x0 and x1 get the
/// lever-rule split of those so the gradient is invariant to rigid motions.
#[inline]
pub fn dihedral(x: [DVec3; 4]) -> Option<(f64, [DVec3; 4])> {
    let e = x[1] - x[0];
    let el2 = e.length_squared();
    if el2 < 1e-24 {
        return None;
    }
    let el = el2.sqrt();
    let na = e.cross(x[2] - x[0]);
    let nb = (x[3] - x[0]).cross(e);
    let la2 = na.length_squared();
    let lb2 = nb.length_squared();
    if la2 < 1e-30 || lb2 < 1e-30 {
        return None;
    }
    let theta = (na.cross(nb).dot(e) / el).atan2(na.dot(nb));
    // −n̂A/hA = −nA·el/|nA|² since |nA| = el·hA.
    let g2 = -na * (el / la2);
    let g3 = -nb * (el / lb2);
    let u2 = (x[2] - x[0]).dot(e) / el2;
    let u3 = (x[3] - x[0]).dot(e) / el2;
    let g1 = -(g2 * u2 + g3 * u3);
    let g0 = -(g2 * (1.0 - u2) + g3 * (1.0 - u3));
    Some((theta, [g0, g1, g2, g3]))
}

/// Wraps an angle difference into (−π, π].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let mut a = a % tau;
    if a > std::f64::consts::PI {
        a -= tau;
    } else if a <= -std::f64::consts::PI {
        a += tau;
    }
    a
}

impl RestShape {
    /// The rest shape of a triangle mesh in `material`: checks the mesh (finite vertices,
    /// faces of three distinct in-range vertices with area, no unused vertex), then the
    /// masses, the edges and hinges, and the edge adjacency (the module header's formulas).
    pub fn new(
        vertices: &[[f32; 3]],
        faces: &[[u32; 3]],
        material: &Material,
    ) -> Result<RestShape> {
        let n = vertices.len();
        if n < 3 || faces.is_empty() {
            return Err(Error::Mesh(format!(
                "{n} vertices and {} faces: need a triangle mesh",
                faces.len()
            )));
        }
        if let Some((i, p)) = vertices
            .iter()
            .enumerate()
            .find(|(_, p)| p.iter().any(|c| !c.is_finite()))
        {
            return Err(Error::Mesh(format!("vertex {i} = {p:?} is not finite")));
        }
        let x: Vec<DVec3> = vertices.iter().map(|&p| v3(p)).collect();
        let (area, mass) = areas_and_masses(&x, faces, material)?;
        let constraints = edges_and_hinges(&x, faces, &area, material);
        let (adj_start, adj) = adjacency(n, &constraints.edges, &constraints.edge_rest);
        let Constraints {
            edges,
            edge_rest,
            edge_compliance,
            hinges,
            hinge_rest,
            hinge_compliance,
        } = constraints;
        Ok(RestShape {
            edges,
            edge_rest,
            edge_compliance,
            hinges,
            hinge_rest,
            hinge_compliance,
            mass,
            adj_start,
            adj,
        })
    }

    /// Reorders the edges by increasing `key` of their nearer vertex (ties: index order).
    /// Gauss–Seidel then sweeps from the hold outwards, which is what lets one substep carry
    /// the weight of the whole garment up to the gripper (a sweep towards the hold would
    /// propagate the correction one edge per substep and let the garment sag).
    pub fn order_edges_by(&mut self, key: &[f64]) {
        let mut idx: Vec<usize> = (0..self.edges.len()).collect();
        let k = |e: &[u32; 2]| key[e[0] as usize].min(key[e[1] as usize]);
        idx.sort_by(|&a, &b| {
            k(&self.edges[a])
                .total_cmp(&k(&self.edges[b]))
                .then(a.cmp(&b))
        });
        self.edges = idx.iter().map(|&i| self.edges[i]).collect();
        self.edge_rest = idx.iter().map(|&i| self.edge_rest[i]).collect();
        self.edge_compliance = idx.iter().map(|&i| self.edge_compliance[i]).collect();
    }

    pub fn neighbours(&self, v: usize) -> &[(u32, f64)] {
        &self.adj[self.adj_start[v] as usize..self.adj_start[v + 1] as usize]
    }

    /// Multi-source Dijkstra over rest edge lengths: distance to and index of the nearest
    /// source. Ties break on vertex index, so the result is deterministic.
    pub fn dijkstra(&self, sources: &[u32]) -> (Vec<f64>, Vec<u32>) {
        use std::cmp::Ordering;
        #[derive(PartialEq)]
        struct Item(f64, u32);
        impl Eq for Item {}
        impl PartialOrd for Item {
            fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
                Some(self.cmp(o))
            }
        }
        impl Ord for Item {
            fn cmp(&self, o: &Self) -> Ordering {
                o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
            }
        }
        let n = self.mass.len();
        let mut dist = vec![f64::INFINITY; n];
        let mut src = vec![u32::MAX; n];
        let mut heap = std::collections::BinaryHeap::new();
        for &s in sources {
            dist[s as usize] = 0.0;
            src[s as usize] = s;
            heap.push(Item(0.0, s));
        }
        while let Some(Item(d, v)) = heap.pop() {
            if d > dist[v as usize] {
                continue;
            }
            for &(u, l) in self.neighbours(v as usize) {
                let nd = d + l;
                if nd < dist[u as usize] {
                    dist[u as usize] = nd;
                    src[u as usize] = src[v as usize];
                    heap.push(Item(nd, u));
                }
            }
        }
        (dist, src)
    }
}

/// Every face's area and the lumped vertex masses (a third of each face's mass to each of its
/// corners); errors on a face that is out of range, repeats a vertex or has no area, and on a
/// vertex in no face.
fn areas_and_masses(
    x: &[DVec3],
    faces: &[[u32; 3]],
    material: &Material,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let n = x.len();
    let mut mass = vec![0.0; n];
    let mut area = Vec::with_capacity(faces.len());
    for (fi, f) in faces.iter().enumerate() {
        if f.iter().any(|&i| i as usize >= n) {
            return Err(Error::Mesh(format!(
                "face {fi} = {f:?} indexes past {n} vertices"
            )));
        }
        if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
            return Err(Error::Mesh(format!("face {fi} = {f:?} repeats a vertex")));
        }
        let a = 0.5
            * (x[f[1] as usize] - x[f[0] as usize])
                .cross(x[f[2] as usize] - x[f[0] as usize])
                .length();
        if a < 1e-12 {
            return Err(Error::Mesh(format!(
                "face {fi} = {f:?} has zero area ({a:e} m²)"
            )));
        }
        area.push(a);
        for &i in f {
            mass[i as usize] += material.density * a / 3.0;
        }
    }
    if let Some(i) = mass.iter().position(|&m| m <= 0.0) {
        return Err(Error::Mesh(format!("vertex {i} belongs to no face")));
    }
    Ok((area, mass))
}

/// The stretch and bending constraints of a [`RestShape`], before the adjacency.
struct Constraints {
    edges: Vec<[u32; 2]>,
    edge_rest: Vec<f64>,
    edge_compliance: Vec<f64>,
    hinges: Vec<[u32; 4]>,
    hinge_rest: Vec<f64>,
    hinge_compliance: Vec<f64>,
}

/// The unique edges, from the faces' half-edges sorted by (i, j, face, opposite vertex) so
/// that the order is deterministic, each with its rest length and stretch compliance
/// `α_s · l² / A_e`; every interior edge between two distinct opposite vertices whose
/// dihedral angle is defined is also a hinge, with its rest angle and bending compliance
/// `α_b · (A₁ + A₂) / (3 l²)`.
fn edges_and_hinges(
    x: &[DVec3],
    faces: &[[u32; 3]],
    area: &[f64],
    material: &Material,
) -> Constraints {
    let mut half: Vec<(u32, u32, u32, u32)> = Vec::with_capacity(faces.len() * 3);
    for (fi, f) in faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b, o) = (f[k], f[(k + 1) % 3], f[(k + 2) % 3]);
            half.push((a.min(b), a.max(b), fi as u32, o));
        }
    }
    half.sort_unstable();
    let mut c = Constraints {
        edges: Vec::new(),
        edge_rest: Vec::new(),
        edge_compliance: Vec::new(),
        hinges: Vec::new(),
        hinge_rest: Vec::new(),
        hinge_compliance: Vec::new(),
    };
    let mut k = 0;
    while k < half.len() {
        let mut m = k;
        while m < half.len() && half[m].0 == half[k].0 && half[m].1 == half[k].1 {
            m += 1;
        }
        let (i, j) = (half[k].0, half[k].1);
        let l = (x[j as usize] - x[i as usize]).length();
        let a_e: f64 = half[k..m].iter().map(|h| area[h.2 as usize] / 3.0).sum();
        c.edges.push([i, j]);
        c.edge_rest.push(l);
        c.edge_compliance
            .push(material.stretch_compliance * l * l / a_e);
        if m - k == 2 {
            let h = [i, j, half[k].3, half[k + 1].3];
            if h[2] != h[3] {
                let p = h.map(|v| x[v as usize]);
                if let Some((theta, _)) = dihedral(p) {
                    let a2 = area[half[k].2 as usize] + area[half[k + 1].2 as usize];
                    c.hinges.push(h);
                    c.hinge_rest.push(theta);
                    c.hinge_compliance
                        .push(material.bend_compliance * a2 / (3.0 * l * l));
                }
            }
        }
        k = m;
    }
    c
}

/// The edges as a CSR adjacency with rest lengths: `(adj_start, adj)` as in [`RestShape`].
fn adjacency(n: usize, edges: &[[u32; 2]], edge_rest: &[f64]) -> (Vec<u32>, Vec<(u32, f64)>) {
    let mut deg = vec![0u32; n + 1];
    for e in edges {
        deg[e[0] as usize + 1] += 1;
        deg[e[1] as usize + 1] += 1;
    }
    for v in 0..n {
        deg[v + 1] += deg[v];
    }
    let adj_start = deg.clone();
    let mut fill = deg;
    let mut adj = vec![(0u32, 0.0); edges.len() * 2];
    for (e, &l) in edges.iter().zip(edge_rest) {
        for (a, b) in [(e[0], e[1]), (e[1], e[0])] {
            adj[fill[a as usize] as usize] = (b, l);
            fill[a as usize] += 1;
        }
    }
    (adj_start, adj)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dihedral_gradient_matches_finite_differences() {
        let x = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.1, 0.0),
            DVec3::new(0.3, 0.9, 0.2),
            DVec3::new(0.6, -0.8, 0.5),
        ];
        let (t, g) = dihedral(x).unwrap();
        assert!(t.abs() > 0.1);
        let h = 1e-6;
        for v in 0..4 {
            for c in 0..3 {
                let mut xp = x;
                let mut xm = x;
                xp[v][c] += h;
                xm[v][c] -= h;
                let fd = (dihedral(xp).unwrap().0 - dihedral(xm).unwrap().0) / (2.0 * h);
                assert!(
                    (fd - g[v][c]).abs() < 1e-6,
                    "v{v} c{c}: fd {fd} vs {}",
                    g[v][c]
                );
            }
        }
        // A tight fold (angle near π) is well defined and keeps its sign.
        let fold = [
            x[0],
            x[1],
            DVec3::new(0.5, 1.0, 0.001),
            DVec3::new(0.5, 1.0, -0.001),
        ];
        let (t, _) = dihedral(fold).unwrap();
        assert!(t.abs() > 3.1, "{t}");
    }
}
