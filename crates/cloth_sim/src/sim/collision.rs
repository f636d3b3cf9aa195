//! Self-collision (vertex–triangle proximity with remembered sides) and the self-intersection
//! count used by the tests.
//!
//! Once per step a spatial hash of the vertices finds every (vertex, triangle) pair closer
//! than the query radius `thickness + margin`, where the margin bounds how far the pair can
//! approach within the step (speeds are capped so that it does). Each pair remembers on which
//! side of the triangle the vertex was at the start of the step; every substep then projects
//! the hard inequality "vertex stays `thickness` away on that side" (Bridson et al. 2002's
//! proximity test, as a position-based constraint). A vertex can therefore not tunnel through a
//! layer even when it moves farther than the thickness in one step.

use glam::DVec3;
use parry3d::math::Vector;

/// Dense hash grid over points (Teschner et al. 2003), built by counting sort so iteration
/// order (and hence the solver) is deterministic.
pub struct HashGrid {
    cell: f64,
    start: Vec<u32>,
    entries: Vec<u32>,
    mask: usize,
}

#[inline]
fn cell_hash(i: i64, j: i64, k: i64) -> usize {
    let h = (i.wrapping_mul(92_837_111))
        ^ (j.wrapping_mul(689_287_499))
        ^ (k.wrapping_mul(283_923_481));
    h.unsigned_abs() as usize
}

impl HashGrid {
    pub fn new(cell: f64) -> Self {
        Self {
            cell,
            start: Vec::new(),
            entries: Vec::new(),
            mask: 0,
        }
    }

    #[inline]
    pub fn coord(&self, x: f64) -> i64 {
        (x / self.cell).floor() as i64
    }

    pub fn build(&mut self, points: &[DVec3]) {
        let size = (2 * points.len()).next_power_of_two().max(16);
        self.mask = size - 1;
        self.start.clear();
        self.start.resize(size + 1, 0);
        self.entries.resize(points.len(), 0);
        let key =
            |p: &DVec3| cell_hash(self.coord(p.x), self.coord(p.y), self.coord(p.z)) & self.mask;
        let keys: Vec<usize> = points.iter().map(key).collect();
        for &k in &keys {
            self.start[k + 1] += 1;
        }
        for i in 0..size {
            self.start[i + 1] += self.start[i];
        }
        let mut fill = self.start.clone();
        for (i, &k) in keys.iter().enumerate() {
            self.entries[fill[k] as usize] = i as u32;
            fill[k] += 1;
        }
    }

    /// Points in the hash bucket of cell (i, j, k) (may include points of other cells).
    #[inline]
    pub fn bucket(&self, i: i64, j: i64, k: i64) -> &[u32] {
        let h = cell_hash(i, j, k) & self.mask;
        &self.entries[self.start[h] as usize..self.start[h + 1] as usize]
    }
}

/// Closest point on triangle (a, b, c) to p: barycentric weights and whether the closest
/// point lies strictly inside the face (Ericson, Real-Time Collision Detection §5.1.5).
#[inline]
pub fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> ([f64; 3], bool) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return ([1.0, 0.0, 0.0], false);
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return ([0.0, 1.0, 0.0], false);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return ([1.0 - v, v, 0.0], false);
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return ([0.0, 0.0, 1.0], false);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return ([1.0 - w, 0.0, w], false);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return ([0.0, 1.0 - w, w], false);
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    ([1.0 - v - w, v, w], true)
}

/// A vertex–triangle proximity found at the start of a step.
#[derive(Clone, Copy, Debug)]
pub struct Pair {
    pub vertex: u32,
    pub tri: u32,
    /// +1 or −1: the side of the triangle (along its normal) the vertex started on.
    pub side: f64,
}

/// Finds all vertex–triangle pairs within `radius` (vertex not in the triangle).
pub fn find_pairs(
    x: &[DVec3],
    faces: &[[u32; 3]],
    radius: f64,
    grid: &mut HashGrid,
    stamp: &mut Vec<u32>,
    out: &mut Vec<Pair>,
) {
    out.clear();
    grid.build(x);
    stamp.clear();
    stamp.resize(x.len(), u32::MAX);
    let r2 = radius * radius;
    for (t, f) in faces.iter().enumerate() {
        let (a, b, c) = (x[f[0] as usize], x[f[1] as usize], x[f[2] as usize]);
        let lo = a.min(b).min(c) - DVec3::splat(radius);
        let hi = a.max(b).max(c) + DVec3::splat(radius);
        let n = (b - a).cross(c - a);
        let nl = n.length();
        if nl < 1e-20 {
            continue;
        }
        let n = n / nl;
        for i in grid.coord(lo.x)..=grid.coord(hi.x) {
            for j in grid.coord(lo.y)..=grid.coord(hi.y) {
                for k in grid.coord(lo.z)..=grid.coord(hi.z) {
                    for &v in grid.bucket(i, j, k) {
                        if stamp[v as usize] == t as u32 || f.contains(&v) {
                            continue;
                        }
                        let p = x[v as usize];
                        if p.cmplt(lo).any() || p.cmpgt(hi).any() {
                            continue;
                        }
                        stamp[v as usize] = t as u32;
                        let (w, _) = closest_on_triangle(p, a, b, c);
                        let q = a * w[0] + b * w[1] + c * w[2];
                        if (p - q).length_squared() > r2 {
                            continue;
                        }
                        let s = n.dot(p - q);
                        out.push(Pair {
                            vertex: v,
                            tri: t as u32,
                            side: if s >= 0.0 { 1.0 } else { -1.0 },
                        });
                    }
                }
            }
        }
    }
}

/// Per-vertex contact thickness: the configured thickness, lowered where the rest mesh itself
/// puts a non-incident triangle closer (seams, where the two layers meet), so the rest state
/// is collision-free and the seam folds are not pried open.
pub fn rest_thickness(rest: &[DVec3], faces: &[[u32; 3]], thickness: f64) -> Vec<f64> {
    let mut grid = HashGrid::new(thickness.max(1e-4) * 2.0);
    let mut stamp = Vec::new();
    let mut pairs = Vec::new();
    find_pairs(rest, faces, thickness, &mut grid, &mut stamp, &mut pairs);
    let mut h = vec![thickness; rest.len()];
    for p in &pairs {
        let f = faces[p.tri as usize];
        let (w, _) = closest_on_triangle(
            rest[p.vertex as usize],
            rest[f[0] as usize],
            rest[f[1] as usize],
            rest[f[2] as usize],
        );
        let q =
            rest[f[0] as usize] * w[0] + rest[f[1] as usize] * w[1] + rest[f[2] as usize] * w[2];
        let d = (rest[p.vertex as usize] - q).length();
        let hv = &mut h[p.vertex as usize];
        *hv = hv.min(0.9 * d);
    }
    h
}

/// Counts pairs of triangles that share no vertex and intersect. Triangles sharing a vertex
/// or an edge always touch there and are not counted.
///
/// The test is exact in f64 (an edge of one triangle crossing the other, Möller–Trumbore):
/// parry3d 0.31's GJK triangle–triangle `intersection_test`/`distance` reported distance 0 for
/// disjoint centimetre-sized triangles 2 mm apart (its tolerances are not scaled for cloth), so
/// parry only supplies the broad phase here ([`parry3d::bounding_volume::Aabb`] overlap).
/// Coplanar overlapping pairs (measure zero for a simulated mesh) are not counted.
pub fn count_self_intersections(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> usize {
    self_intersecting_pairs(vertices, faces).len()
}

/// Segment p–q against triangle (a, b, c), boundaries included.
fn segment_hits_triangle(p: DVec3, q: DVec3, a: DVec3, b: DVec3, c: DVec3) -> bool {
    let d = q - p;
    let e1 = b - a;
    let e2 = c - a;
    let h = d.cross(e2);
    let det = e1.dot(h);
    if det.abs() < 1e-18 {
        return false;
    }
    let inv = 1.0 / det;
    let s = p - a;
    let u = s.dot(h) * inv;
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let qv = s.cross(e1);
    let v = d.dot(qv) * inv;
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    let t = e2.dot(qv) * inv;
    (0.0..=1.0).contains(&t)
}

/// Whether two triangles intersect (non-coplanar case), exact up to f64 rounding.
pub fn triangles_intersect(t1: [DVec3; 3], t2: [DVec3; 3]) -> bool {
    (0..3).any(|k| segment_hits_triangle(t1[k], t1[(k + 1) % 3], t2[0], t2[1], t2[2]))
        || (0..3).any(|k| segment_hits_triangle(t2[k], t2[(k + 1) % 3], t1[0], t1[1], t1[2]))
}

/// The intersecting triangle pairs counted by [`count_self_intersections`], `(i, j)` with i < j.
pub fn self_intersecting_pairs(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> Vec<(u32, u32)> {
    use parry3d::bounding_volume::{Aabb, BoundingVolume};
    let mut found = Vec::new();
    if faces.is_empty() {
        return found;
    }
    let x: Vec<DVec3> = vertices.iter().map(|&p| super::rest_shape::v3(p)).collect();
    let cent: Vec<DVec3> = faces
        .iter()
        .map(|f| (x[f[0] as usize] + x[f[1] as usize] + x[f[2] as usize]) / 3.0)
        .collect();
    let reach = faces
        .iter()
        .zip(&cent)
        .map(|(f, c)| {
            f.iter()
                .map(|&v| (x[v as usize] - *c).length())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    let aabb = |f: &[u32; 3]| {
        let p = |i: u32| {
            let v = vertices[i as usize];
            Vector::new(v[0], v[1], v[2])
        };
        Aabb::from_points([p(f[0]), p(f[1]), p(f[2])])
    };
    let mut grid = HashGrid::new((2.0 * reach).max(1e-6));
    grid.build(&cent);
    let mut stamp = vec![u32::MAX; faces.len()];
    for (t, f) in faces.iter().enumerate() {
        let c = cent[t];
        let r = 2.0 * reach;
        let ba = aabb(f);
        let ta = f.map(|v| x[v as usize]);
        for i in grid.coord(c.x - r)..=grid.coord(c.x + r) {
            for j in grid.coord(c.y - r)..=grid.coord(c.y + r) {
                for k in grid.coord(c.z - r)..=grid.coord(c.z + r) {
                    for &u in grid.bucket(i, j, k) {
                        let u = u as usize;
                        if u <= t || stamp[u] == t as u32 {
                            continue;
                        }
                        stamp[u] = t as u32;
                        let g = &faces[u];
                        if g.iter().any(|v| f.contains(v)) || !ba.intersects(&aabb(g)) {
                            continue;
                        }
                        if triangles_intersect(ta, g.map(|v| x[v as usize])) {
                            found.push((t as u32, u as u32));
                        }
                    }
                }
            }
        }
    }
    found
}

/// Closest points of segments p0–p1 and q0–q1: parameters (s, t) in [0, 1]
/// (Ericson, Real-Time Collision Detection §5.1.9).
#[inline]
pub fn closest_segments(p0: DVec3, p1: DVec3, q0: DVec3, q1: DVec3) -> (f64, f64) {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.length_squared();
    let e = d2.length_squared();
    let f = d2.dot(r);
    if a < 1e-24 || e < 1e-24 {
        return (0.0, 0.0);
    }
    let c = d1.dot(r);
    let b = d1.dot(d2);
    let denom = a * e - b * b;
    let mut s = if denom > 1e-24 {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s, t)
}

/// An edge–edge proximity found at the start of a step (one edge on the mesh boundary).
#[derive(Clone, Copy, Debug)]
pub struct EdgePair {
    pub a: [u32; 2],
    pub b: [u32; 2],
    /// Sign of (closest point on a − closest point on b) · (a × b) at the start of the step.
    pub side: f64,
}

/// Whether two edges along `a` and `b`, with `|a × b| = cross_len`, are too near parallel for
/// an edge–edge pair: their closest points are ill-conditioned, and the vertex–triangle pairs
/// cover them.
#[inline(always)]
pub fn near_parallel(cross_len: f64, a: DVec3, b: DVec3) -> bool {
    cross_len < 0.1 * a.length() * b.length()
}

/// Edge–edge pairs between the edges `from` (the boundary edges by default, or every edge)
/// and any edge within `radius` (sharing no vertex). Vertex–triangle proximity cannot see a
/// layer sliding around the free border of another (an edge crossing a boundary edge with no
/// vertex passing through a face); the boundary pairs do. Nor can it see two layers pass
/// through each other edge across edge inside a fold, which only pairs of every edge see
/// (`DrapeConfig::all_edge_pairs`). With `from` every edge (`once`), a pair that the search
/// finds from both of its edges is kept once, from the edge with the lower vertex pair. Uses
/// the grid as built by the last [`find_pairs`] call.
#[allow(clippy::too_many_arguments)]
pub fn find_edge_pairs(
    x: &[DVec3],
    from: &[[u32; 2]],
    once: bool,
    topo: &super::rest_shape::RestShape,
    radius: f64,
    grid: &HashGrid,
    stamp: &mut Vec<u32>,
    out: &mut Vec<EdgePair>,
) {
    out.clear();
    stamp.clear();
    stamp.resize(x.len(), u32::MAX);
    let r = DVec3::splat(radius);
    let canonical = |e: [u32; 2]| [e[0].min(e[1]), e[0].max(e[1])];
    for (k, e) in from.iter().enumerate() {
        let e_key = canonical(*e);
        let (p0, p1) = (x[e[0] as usize], x[e[1] as usize]);
        let lo = p0.min(p1) - r;
        let hi = p0.max(p1) + r;
        for i in grid.coord(lo.x)..=grid.coord(hi.x) {
            for j in grid.coord(lo.y)..=grid.coord(hi.y) {
                for kk in grid.coord(lo.z)..=grid.coord(hi.z) {
                    for &u in grid.bucket(i, j, kk) {
                        if stamp[u as usize] == k as u32 {
                            continue;
                        }
                        stamp[u as usize] = k as u32;
                        let pu = x[u as usize];
                        if pu.cmplt(lo).any() || pu.cmpgt(hi).any() || e.contains(&u) {
                            continue;
                        }
                        for &(v, _) in topo.neighbours(u as usize) {
                            // Each other edge once: from its lower endpoint, unless that one
                            // lies outside the box (then from u).
                            if e.contains(&v) {
                                continue;
                            }
                            let pv = x[v as usize];
                            let v_in = !(pv.cmplt(lo).any() || pv.cmpgt(hi).any());
                            if v_in && v < u {
                                continue;
                            }
                            // Searched from the other edge, this pair is found when an end of
                            // `e` lies in that edge's box (the rest of the test is symmetric):
                            // then it is kept from the edge with the lower vertex pair. (Cheaper
                            // than sorting the pairs to drop the duplicates: the sort was 40 %
                            // of the drape's time.)
                            if once && canonical([u, v]) < e_key {
                                let (lo_b, hi_b) = (pu.min(pv) - r, pu.max(pv) + r);
                                let in_b = |p: DVec3| !(p.cmplt(lo_b).any() || p.cmpgt(hi_b).any());
                                if in_b(p0) || in_b(p1) {
                                    continue;
                                }
                            }
                            let (s, t) = closest_segments(p0, p1, pu, pv);
                            let ca = p0 + (p1 - p0) * s;
                            let cb = pu + (pv - pu) * t;
                            let d = ca - cb;
                            if d.length_squared() > radius * radius {
                                continue;
                            }
                            let n = (p1 - p0).cross(pv - pu);
                            if near_parallel(n.length(), p1 - p0, pv - pu) {
                                continue;
                            }
                            let side = if d.dot(n) >= 0.0 { 1.0 } else { -1.0 };
                            out.push(EdgePair {
                                a: *e,
                                b: [u, v],
                                side,
                            });
                        }
                    }
                }
            }
        }
    }
}

/// Boundary edges (one adjacent face) of a mesh.
pub fn boundary_edges(faces: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut e: Vec<[u32; 2]> = faces
        .iter()
        .flat_map(|f| (0..3).map(move |k| [f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3])]))
        .collect();
    e.sort_unstable();
    let mut out = Vec::new();
    let mut i = 0;
    while i < e.len() {
        let mut j = i;
        while j < e.len() && e[j] == e[i] {
            j += 1;
        }
        if j - i == 1 {
            out.push(e[i]);
        }
        i = j;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Material;
    use crate::sim::rest_shape::RestShape;
    use crate::testing::pillowcase;

    /// With every edge in the search, `once` keeps exactly one copy of each pair the plain
    /// search finds (from either edge or both), with the same side.
    #[test]
    fn every_edge_pair_is_kept_once() {
        let (v, f) = pillowcase(0.3, 0.3, 0.015, 0.004);
        let topo = RestShape::new(&v, &f, &Material::knit()).unwrap();
        // Crumple the two layers into each other (deterministic), so that edges meet at every
        // angle and distance.
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let x: Vec<DVec3> = v
            .iter()
            .map(|p| {
                let p = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                let wave = 0.01 * (20.0 * p.x).sin() * (15.0 * p.y).cos();
                p + DVec3::new(0.004 * rnd(), 0.004 * rnd(), wave + 0.006 * rnd())
            })
            .collect();
        let radius = 0.008;
        let mut grid = HashGrid::new(2.0 * radius);
        let (mut stamp, mut vt) = (Vec::new(), Vec::new());
        find_pairs(&x, &f, radius, &mut grid, &mut stamp, &mut vt);
        // (the pair, whether it was found from its higher edge)
        let key = |p: &EdgePair| {
            let c = |e: [u32; 2]| [e[0].min(e[1]), e[0].max(e[1])];
            let (a, b) = (c(p.a), c(p.b));
            ((a.min(b), a.max(b)), a > b)
        };
        let (mut all, mut once) = (Vec::new(), Vec::new());
        find_edge_pairs(
            &x,
            &topo.edges,
            false,
            &topo,
            radius,
            &grid,
            &mut stamp,
            &mut all,
        );
        find_edge_pairs(
            &x,
            &topo.edges,
            true,
            &topo,
            radius,
            &grid,
            &mut stamp,
            &mut once,
        );
        // Found from both edges, a pair is kept from the lower one (whose closest points
        // give its side: two near-coplanar edges may give opposite signs from either end).
        let mut expected: Vec<_> = all.iter().map(|p| (key(p), p.side)).collect();
        expected.sort_by_key(|a| a.0);
        expected.dedup_by(|a, b| a.0.0 == b.0.0);
        let expected: Vec<_> = expected.into_iter().map(|(k, side)| (k.0, side)).collect();
        let mut got: Vec<_> = once.iter().map(|p| (key(p).0, p.side)).collect();
        got.sort_by_key(|a| a.0);
        let twice = all.len() - expected.len();
        assert!(
            expected.len() > 5_000 && twice > 5_000,
            "{} pairs, {twice} found twice",
            expected.len()
        );
        assert!(
            twice < expected.len(),
            "some pairs are found from one edge only"
        );
        assert_eq!(got, expected);
    }
}
