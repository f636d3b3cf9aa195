//! Triangulation of one panel at a target edge length `h`.
//!
//! The boundary is given already sampled (segments ≤ h, so seams can be welded vertex by
//! vertex). The interior is filled with an equilateral lattice of spacing h (rows h·√3/2
//! apart, anchored at the panel origin so that coincident front and back panels mesh
//! identically); lattice points closer than 0.55·h to the boundary are dropped, so none lies
//! in a boundary segment's diametral disk (radius ≤ h/2). Where the outline's corners are not
//! sharp (all template corners are ≥ 70°) no other boundary point does either, so every
//! boundary segment is a Gabriel edge and hence an edge of the Delaunay triangulation of all
//! points (Bowyer–Watson, below); triangles outside a non-convex outline are discarded by
//! their centroid. What is left is a conforming triangulation of the panel whose triangles
//! are equilateral in the interior and Delaunay (max–min angle) in the band along the
//! boundary. [`mesh_polygon`] verifies the result (every boundary segment an edge, every point
//! used, a disk: V − E + F = 1, no inverted triangle) and errors rather than return a broken
//! panel.

use super::panel::{boundary_distance, inside};

const NONE: usize = usize::MAX;

/// A meshed panel: points (the boundary loop first, in order: as many as the polygon given),
/// counter-clockwise triangles.
#[derive(Clone, Debug)]
pub struct PanelMesh {
    pub points: Vec<[f64; 2]>,
    pub triangles: Vec<[usize; 3]>,
}

/// Meshes the counter-clockwise polygon `boundary` (already sampled) at edge length `h`.
/// Errors name what failed (a bug in a pattern, not a user error, when it happens).
pub fn mesh_polygon(boundary: &[[f64; 2]], h: f64) -> Result<PanelMesh, String> {
    let mut points = boundary.to_vec();
    let n_boundary = points.len();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in boundary {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let row = h * 3f64.sqrt() / 2.0;
    let (j0, j1) = ((lo[1] / row).floor() as i64, (hi[1] / row).ceil() as i64);
    for j in j0..=j1 {
        let y = j as f64 * row;
        let shift = if j.rem_euclid(2) == 1 { 0.5 } else { 0.0 };
        let (i0, i1) = (
            (lo[0] / h).floor() as i64 - 1,
            (hi[0] / h).ceil() as i64 + 1,
        );
        for i in i0..=i1 {
            let p = [(i as f64 + shift) * h, y];
            if inside(boundary, p) && boundary_distance(boundary, p) >= 0.55 * h {
                points.push(p);
            }
        }
    }
    let all = delaunay(&points);
    let mut triangles = Vec::with_capacity(all.len());
    for t in all {
        let c = centroid(&points, t);
        if inside(boundary, c) {
            triangles.push(t);
        }
    }
    check(&points, n_boundary, &triangles)?;
    Ok(PanelMesh { points, triangles })
}

fn centroid(p: &[[f64; 2]], t: [usize; 3]) -> [f64; 2] {
    [
        (p[t[0]][0] + p[t[1]][0] + p[t[2]][0]) / 3.0,
        (p[t[0]][1] + p[t[1]][1] + p[t[2]][1]) / 3.0,
    ]
}

/// The panel mesh must be a disk: every boundary segment an edge, every point used,
/// V − E + F = 1, no sliver.
fn check(points: &[[f64; 2]], n_boundary: usize, tris: &[[usize; 3]]) -> Result<(), String> {
    use std::collections::HashSet;
    let mut directed = HashSet::new();
    let mut used = vec![false; points.len()];
    for t in tris {
        if orient(points[t[0]], points[t[1]], points[t[2]]) <= 0.0 {
            return Err(format!("degenerate triangle {t:?}"));
        }
        for k in 0..3 {
            directed.insert((t[k], t[(k + 1) % 3]));
            used[t[k]] = true;
        }
    }
    for i in 0..n_boundary {
        let j = (i + 1) % n_boundary;
        if !directed.contains(&(i, j)) {
            return Err(format!(
                "boundary segment {i}–{j} at {:?} is missing",
                points[i]
            ));
        }
    }
    if let Some(i) = used.iter().position(|u| !u) {
        return Err(format!("point {i} at {:?} is in no triangle", points[i]));
    }
    let mut undirected = HashSet::new();
    for &(a, b) in &directed {
        undirected.insert((a.min(b), a.max(b)));
    }
    let euler = points.len() as i64 - undirected.len() as i64 + tris.len() as i64;
    if euler != 1 {
        return Err(format!(
            "panel mesh is not a disk (Euler characteristic {euler})"
        ));
    }
    Ok(())
}

/// Twice the signed area of abc (> 0 when counter-clockwise).
pub fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// > 0 when d lies inside the circumcircle of the counter-clockwise triangle abc.
fn incircle(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> f64 {
    let (adx, ady) = (a[0] - d[0], a[1] - d[1]);
    let (bdx, bdy) = (b[0] - d[0], b[1] - d[1]);
    let (cdx, cdy) = (c[0] - d[0], c[1] - d[1]);
    let (al, bl, cl) = (
        adx * adx + ady * ady,
        bdx * bdx + bdy * bdy,
        cdx * cdx + cdy * cdy,
    );
    adx * (bdy * cl - bl * cdy) - ady * (bdx * cl - bl * cdx) + al * (bdx * cdy - bdy * cdx)
}

/// Delaunay triangulation (Bowyer–Watson with triangle adjacency and walking point location),
/// counter-clockwise triangles over the input indices.
///
/// Bowyer–Watson inserts the points one at a time into a triangulation that starts as one
/// super triangle holding them all: the triangles whose circumcircle contains the new point
/// p are no longer Delaunay; they form a star-shaped cavity around p, which is replaced by
/// the fan of triangles joining p to the cavity's rim edges. At the end the triangles that
/// touch a super-triangle corner are dropped.
pub fn delaunay(input: &[[f64; 2]]) -> Vec<[usize; 3]> {
    let n = input.len();
    let mut tri = Triangulation::around(input);
    let mut last = 0usize;
    for (pi, &p) in input.iter().enumerate() {
        let t = tri.locate(p, last);
        // Stamps unique to this insertion mark the cavity's triangles.
        tri.grow_cavity(t, p, pi + 1);
        last = tri.fill_cavity(pi);
    }
    let Triangulation { verts, alive, .. } = tri;
    (0..verts.len())
        .filter(|&t| alive[t] && verts[t].iter().all(|&v| v < n))
        .map(|t| verts[t])
        .collect()
}

/// Bowyer–Watson's working triangulation: triangle `t` has corners `verts[t]`
/// (counter-clockwise) and across the edge opposite corner `k`, `(verts[t][k+1],
/// verts[t][k+2])`, the neighbour `nbrs[t][k]` (`NONE` on the super triangle's hull). Dead
/// triangles' slots are reused from `free`.
struct Triangulation {
    /// The input points, then the super triangle's three corners.
    pts: Vec<[f64; 2]>,
    verts: Vec<[usize; 3]>,
    nbrs: Vec<[usize; 3]>,
    alive: Vec<bool>,
    /// The last insertion that put the triangle in its cavity.
    stamp: Vec<usize>,
    free: Vec<usize>,
    /// The current insertion's cavity and its rim edges (a, b, the triangle outside).
    cavity: Vec<usize>,
    rim: Vec<(usize, usize, usize)>,
    /// The triangles of the current insertion's fan.
    created: Vec<usize>,
}

impl Triangulation {
    /// One super triangle around the bounding box's centre, its size 20 × the box's, so that
    /// every point lies well inside it.
    fn around(input: &[[f64; 2]]) -> Self {
        let n = input.len();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in input {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
        let r = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9) * 20.0;
        let mut pts = input.to_vec();
        pts.push([c[0] - 2.0 * r, c[1] - r]);
        pts.push([c[0] + 2.0 * r, c[1] - r]);
        pts.push([c[0], c[1] + 2.0 * r]);
        Triangulation {
            pts,
            verts: vec![[n, n + 1, n + 2]],
            nbrs: vec![[NONE; 3]],
            alive: vec![true],
            stamp: vec![0],
            free: Vec::new(),
            cavity: Vec::new(),
            rim: Vec::new(),
            created: Vec::new(),
        }
    }

    /// The triangle containing `p`: a walk from `start` across every edge `p` lies outside
    /// of, with a fallback when the walk cycles.
    fn locate(&self, p: [f64; 2], start: usize) -> usize {
        let (pts, verts, nbrs) = (&self.pts, &self.verts, &self.nbrs);
        let mut t = start;
        let mut steps = 0usize;
        'walk: loop {
            steps += 1;
            if steps > 4 * verts.len() + 16 {
                // Fallback: the walk cycled, which rounding in the orientation tests can make it
                // do for a point on (or within rounding of) an edge. Take the triangle the
                // point is least outside of: it contains the point up to rounding (every point
                // lies inside the super triangle, so some triangle contains it exactly).
                return (0..verts.len())
                    .filter(|&t| self.alive[t])
                    .map(|t| {
                        let inside = (0..3)
                            .map(|k| {
                                orient(pts[verts[t][(k + 1) % 3]], pts[verts[t][(k + 2) % 3]], p)
                            })
                            .fold(f64::INFINITY, f64::min);
                        (inside, t)
                    })
                    .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)))
                    .map(|(_, t)| t)
                    .unwrap_or(start);
            }
            for k in 0..3 {
                let (a, b) = (verts[t][(k + 1) % 3], verts[t][(k + 2) % 3]);
                if orient(pts[a], pts[b], p) < 0.0 && nbrs[t][k] != NONE {
                    t = nbrs[t][k];
                    continue 'walk;
                }
            }
            return t;
        }
    }

    /// Cavity: the triangles whose circumcircle contains `p`, grown breadth-first from the
    /// containing one `t` (they are connected); each edge to a triangle outside is a rim edge.
    fn grow_cavity(&mut self, t: usize, p: [f64; 2], mark: usize) {
        self.cavity.clear();
        self.rim.clear();
        self.cavity.push(t);
        self.stamp[t] = mark;
        let mut head = 0;
        while head < self.cavity.len() {
            let ct = self.cavity[head];
            head += 1;
            for k in 0..3 {
                let nb = self.nbrs[ct][k];
                if nb != NONE && self.stamp[nb] != mark {
                    let v = self.verts[nb];
                    if incircle(self.pts[v[0]], self.pts[v[1]], self.pts[v[2]], p) > 0.0 {
                        self.stamp[nb] = mark;
                        self.cavity.push(nb);
                        continue;
                    }
                }
                // Not in the cavity (the incircle test is deterministic, so a neighbour
                // rejected once is never added later): a rim edge.
                if nb == NONE || self.stamp[nb] != mark {
                    let v = self.verts[ct];
                    self.rim.push((v[(k + 1) % 3], v[(k + 2) % 3], nb));
                }
            }
        }
    }

    /// Replaces the cavity by the fan joining point `pi` to its rim edges, linked to the
    /// triangles outside and to each other; returns the fan's first triangle (where the next
    /// walk starts).
    fn fill_cavity(&mut self, pi: usize) -> usize {
        for &ct in &self.cavity {
            self.alive[ct] = false;
            self.free.push(ct);
        }
        self.created.clear();
        for &(a, b, outside) in &self.rim {
            let id = if let Some(id) = self.free.pop() {
                id
            } else {
                self.verts.push([0; 3]);
                self.nbrs.push([NONE; 3]);
                self.alive.push(false);
                self.stamp.push(0);
                self.verts.len() - 1
            };
            self.verts[id] = [a, b, pi];
            self.nbrs[id] = [NONE, NONE, outside];
            self.alive[id] = true;
            self.stamp[id] = 0;
            if outside != NONE {
                for k in 0..3 {
                    let o = self.verts[outside];
                    let (x, y) = (o[(k + 1) % 3], o[(k + 2) % 3]);
                    if x == b && y == a {
                        self.nbrs[outside][k] = id;
                    }
                }
            }
            self.created.push(id);
        }
        // Link the fan around p: triangle (a, b, p) meets (b, c, p) across (b, p) and
        // (z, a, p) across (p, a).
        for &id in &self.created {
            let [a, b, _] = self.verts[id];
            for &other in &self.created {
                let [oa, ob, _] = self.verts[other];
                if oa == b {
                    self.nbrs[id][0] = other;
                }
                if ob == a {
                    self.nbrs[id][1] = other;
                }
            }
        }
        *self.created.first().expect("cavity has a rim")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delaunay_of_a_square_grid_has_two_triangles_per_cell() {
        let mut pts = Vec::new();
        for j in 0..5 {
            for i in 0..7 {
                // Tiny shear to avoid the grid's cocircular quadruples.
                pts.push([i as f64 + 0.01 * j as f64, j as f64 + 0.013 * i as f64]);
            }
        }
        let t = delaunay(&pts);
        assert_eq!(t.len(), 2 * 6 * 4);
        for tri in &t {
            assert!(orient(pts[tri[0]], pts[tri[1]], pts[tri[2]]) > 0.0);
            // Empty circumcircle.
            for (i, &p) in pts.iter().enumerate() {
                if !tri.contains(&i) {
                    assert!(incircle(pts[tri[0]], pts[tri[1]], pts[tri[2]], p) <= 1e-9);
                }
            }
        }
    }

    #[test]
    fn an_l_shaped_panel_meshes_as_a_disk_with_the_right_area() {
        let outline = [
            [0.0, 0.0],
            [0.3, 0.0],
            [0.3, 0.1],
            [0.1, 0.1],
            [0.1, 0.3],
            [0.0, 0.3],
        ];
        let h = 0.015;
        let mut boundary = Vec::new();
        for i in 0..outline.len() {
            let (a, b): ([f64; 2], [f64; 2]) = (outline[i], outline[(i + 1) % outline.len()]);
            let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let n = (l / h).ceil() as usize;
            for k in 0..n {
                let t = k as f64 / n as f64;
                boundary.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        let m = mesh_polygon(&boundary, h).unwrap();
        let area: f64 = m
            .triangles
            .iter()
            .map(|t| 0.5 * orient(m.points[t[0]], m.points[t[1]], m.points[t[2]]))
            .sum();
        assert!((area - 0.05).abs() < 1e-12, "area {area}");
    }
}
