//! Sewing-pattern panels: 2-D polygons (metres) whose edges are sewn to each other along seams.
//!
//! A panel is a closed counter-clockwise loop of named edges; every edge is a polyline from
//! one corner to the next, sampled densely from lines and quadratic Béziers so that curved
//! necklines and sleeve caps keep their shape at any mesh resolution. A [`Seam`] joins two
//! edges of the same length: their mesh vertices are welded pairwise. Edges that take part in
//! no seam are the garment's openings (neck, hem, waist, cuffs, leg openings).
//!
//! Panel coordinates of the built-in templates are the flat layout itself: x across the
//! garment (0 on its centre line, x > 0 on the right as laid flat, front up), y upwards from
//! the hem, metres. Front and back panels share their outline where they are sewn together,
//! so a seam's two edges coincide in the plane.

/// Which layer of the flat-laid garment a panel belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layer {
    /// The upper layer (z > 0), outward normal +z.
    Front,
    /// The lower layer (z < 0), outward normal −z.
    Back,
    /// A single sheet at z = 0 (the towel).
    Single,
}

impl Layer {
    /// Sign of the layer's z offset from the seam plane.
    pub fn z_sign(self) -> f64 {
        match self {
            Layer::Front => 1.0,
            Layer::Back => -1.0,
            Layer::Single => 0.0,
        }
    }
}

/// One edge of a panel: a polyline from a corner to the next corner (counter-clockwise).
#[derive(Clone, Debug)]
pub struct Edge {
    pub name: &'static str,
    /// Dense polyline, first point = this corner, last point = next corner.
    pub path: Vec<[f64; 2]>,
}

/// A sewing-pattern panel.
#[derive(Clone, Debug)]
pub struct Panel {
    pub name: String,
    pub layer: Layer,
    /// Counter-clockwise loop of edges; edge i ends where edge i+1 starts.
    pub edges: Vec<Edge>,
}

/// Two panel edges sewn together (panel name, edge name).
#[derive(Clone, Debug)]
pub struct Seam {
    pub a: (String, &'static str),
    pub b: (String, &'static str),
}

/// A grasp point label site in panel coordinates.
#[derive(Clone, Debug)]
pub struct LabelSite {
    pub panel: String,
    pub at: [f64; 2],
}

/// A complete garment pattern: panels, seams, openings and grasp point label sites.
#[derive(Clone, Debug)]
pub struct Pattern {
    pub panels: Vec<Panel>,
    pub seams: Vec<Seam>,
    /// Names of the openings, one per boundary loop the stitched garment must have.
    pub openings: Vec<&'static str>,
    /// Label sites, label id = index + 1.
    pub labels: Vec<LabelSite>,
}

/// Points per metre used to sample curves densely before resampling at the mesh resolution.
const CURVE_SAMPLES: usize = 64;

/// A straight edge.
pub(crate) fn line(name: &'static str, a: [f64; 2], b: [f64; 2]) -> Edge {
    Edge {
        name,
        path: vec![a, b],
    }
}

/// A straight polyline edge through the given corners.
pub(crate) fn polyline(name: &'static str, pts: &[[f64; 2]]) -> Edge {
    Edge {
        name,
        path: pts.to_vec(),
    }
}

/// Points of the quadratic Bézier a → (control c) → b, including both ends.
pub(crate) fn bezier(a: [f64; 2], c: [f64; 2], b: [f64; 2]) -> Vec<[f64; 2]> {
    (0..=CURVE_SAMPLES)
        .map(|i| {
            let t = i as f64 / CURVE_SAMPLES as f64;
            let (u, v, w) = ((1.0 - t) * (1.0 - t), 2.0 * t * (1.0 - t), t * t);
            [
                u * a[0] + v * c[0] + w * b[0],
                u * a[1] + v * c[1] + w * b[1],
            ]
        })
        .collect()
}

/// Joins polylines that share end points.
pub(crate) fn chain(parts: &[Vec<[f64; 2]>]) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::new();
    for p in parts {
        let skip = usize::from(!out.is_empty());
        out.extend_from_slice(&p[skip..]);
    }
    out
}

pub(crate) fn path_length(path: &[[f64; 2]]) -> f64 {
    path.windows(2).map(|w| dist2(w[0], w[1])).sum()
}

pub(crate) fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// `n + 1` points at equal arc length along the polyline (both ends included).
pub(crate) fn resample(path: &[[f64; 2]], n: usize) -> Vec<[f64; 2]> {
    let total = path_length(path);
    let mut out = Vec::with_capacity(n + 1);
    out.push(path[0]);
    let mut seg = 0;
    let mut seg_start = 0.0;
    for k in 1..n {
        let target = total * k as f64 / n as f64;
        loop {
            let l = dist2(path[seg], path[seg + 1]);
            if seg_start + l >= target || seg + 2 == path.len() {
                let t = if l > 0.0 {
                    ((target - seg_start) / l).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (p, q) = (path[seg], path[seg + 1]);
                out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
                break;
            }
            seg_start += l;
            seg += 1;
        }
    }
    out.push(*path.last().expect("non-empty path"));
    out
}

/// Point at arc-length fraction `t ∈ [0, 1]` along a polyline.
pub(crate) fn point_along(path: &[[f64; 2]], t: f64) -> [f64; 2] {
    let total = path_length(path);
    let target = total * t.clamp(0.0, 1.0);
    let mut acc = 0.0;
    for w in path.windows(2) {
        let l = dist2(w[0], w[1]);
        if acc + l >= target && l > 0.0 {
            let s = (target - acc) / l;
            return lerp(w[0], w[1], s);
        }
        acc += l;
    }
    *path.last().expect("non-empty path")
}

pub(crate) fn lerp(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
}

impl Panel {
    pub(crate) fn new(name: impl Into<String>, layer: Layer, edges: Vec<Edge>) -> Self {
        Panel {
            name: name.into(),
            layer,
            edges,
        }
    }

    /// The mirror image in the centre line x = 0, still counter-clockwise.
    pub(crate) fn mirrored(&self, name: impl Into<String>) -> Self {
        let edges = self
            .edges
            .iter()
            .rev()
            .map(|e| Edge {
                name: e.name,
                path: e.path.iter().rev().map(|p| [-p[0], p[1]]).collect(),
            })
            .collect();
        Panel {
            name: name.into(),
            layer: self.layer,
            edges,
        }
    }

    /// Same outline on another layer.
    pub(crate) fn on_layer(&self, name: impl Into<String>, layer: Layer) -> Self {
        Panel {
            name: name.into(),
            layer,
            edges: self.edges.clone(),
        }
    }

    pub(crate) fn edge_index(&self, name: &str) -> Option<usize> {
        self.edges.iter().position(|e| e.name == name)
    }

    /// The dense outline (each edge without its last point).
    pub fn outline(&self) -> Vec<[f64; 2]> {
        self.edges
            .iter()
            .flat_map(|e| e.path[..e.path.len() - 1].iter().copied())
            .collect()
    }

    /// Signed area (shoelace) of the dense outline, m²; positive when counter-clockwise.
    pub fn area(&self) -> f64 {
        polygon_area(&self.outline())
    }

    /// Applies the size grading (x and y scale factors) to every point.
    pub(crate) fn graded(&self, sx: f64, sy: f64) -> Self {
        let mut p = self.clone();
        for e in &mut p.edges {
            for q in &mut e.path {
                q[0] *= sx;
                q[1] *= sy;
            }
        }
        p
    }
}

pub(crate) fn polygon_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    0.5 * (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

/// Crossing-number point-in-polygon test.
pub fn inside(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    let n = poly.len();
    let mut c = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1])
            && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0]
        {
            c = !c;
        }
        j = i;
    }
    c
}

/// Distance from `p` to the segment ab.
pub(crate) fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist2(p, [a[0] + t * dx, a[1] + t * dy])
}

/// Distance from `p` to a closed polygon's boundary.
pub(crate) fn boundary_distance(poly: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| segment_distance(p, poly[i], poly[(i + 1) % n]))
        .fold(f64::INFINITY, f64::min)
}
