//! A garment's flat surface as a regrasp travels it: geodesic distances, the garment's
//! symmetries, grasp sites over the whole garment, and the correspondence between two
//! garments of one category.
//!
//! **Distance.** A regrasp moves along the cloth, so the distance between two points of a
//! garment is the geodesic distance on its flat mesh — both layers joined along the seams as
//! sewn, since the stitched mesh is one closed surface ([`cloth_sim::garment`]) — taken by
//! Dijkstra over the mesh edges and the across-edge links of
//! [`SurfaceGraph`] (within a few per cent of the
//! exact geodesic on these meshes, its own oracle test). A point off the mesh's vertices is
//! taken at its nearest vertex.
//!
//! **Symmetry.** The templates lie with their centre line on x = 0 and the layers stacked along
//! z; a depth camera cannot tell a garment held at a point from one held at its left/right
//! mirror image (−x), nor — for a garment whose front and back panels are cut alike — at the
//! point under it on the other layer (−z); the towel is also symmetric top/bottom (−y). The
//! distance from a true grasp point to an estimate is the shortest to any of the estimate's
//! symmetric images ([`Surface::images`]), as the paper's quarter-garment labelling implies.
//! [`Extent::fold`] maps a point to its image in the folded quarter (x ≥ 0, front layer;
//! the towel's quadrant x ≥ 0, y ≥ 0), where the grasp sites lie.
//!
//! **Grasp sites.** [`Surface::sites`]: a farthest-point sample of the folded quarter's
//! vertices at a geodesic spacing — every point of the garment lies within about the spacing
//! of some site's image. Training grasps there cover the whole garment.
//!
//! **Correspondence.** Two garments of one category (other proportions, other size) are
//! matched by their flat layouts' extents: a point's coordinates normalised by its garment's
//! half-width (x / max |x|), length ((y − y_min) / (y_max − y_min); the towel: |y| / max |y|)
//! and the layers' gap. [`Extent::to_unit`] and [`Extent::from_unit`] go there and back; a
//! site defined on the template is found on any instance by them. (Proportions that change
//! the body and the limbs unequally move a point by a few per cent of the garment's length
//! under this map: the price of a correspondence that needs no panel of a foreign mesh.)

use crate::error::{Error, Result};
use cloth_sim::garment::geometry::SurfaceGraph;
use cloth_sim::{Category, Garment};
use serde::{Deserialize, Serialize};

/// Most grasp sites one garment may have (each is a training drape).
pub const MAX_SITES: usize = 2_000;
/// Smallest and largest grasp-site spacing, metres.
pub const SITE_SPACING_M: (f64, f64) = (0.02, 0.5);

/// Which layer of the flat garment a point lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Layer {
    Front,
    Back,
    /// On a seam between the layers (z = 0 of a two-layer garment).
    Seam,
    /// The towel's single sheet.
    Single,
}

impl Layer {
    pub fn name(self) -> &'static str {
        match self {
            Layer::Front => "front",
            Layer::Back => "back",
            Layer::Seam => "seam",
            Layer::Single => "single",
        }
    }
}

/// A garment's flat layout's extent and symmetry: all that the correspondence, the layer of a
/// point and the folding need (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Extent {
    pub category: Category,
    /// Largest |x|.
    pub half_width: f64,
    /// The y range (the towel: ±its largest |y|).
    pub y_range: (f64, f64),
    /// Largest |z| (half the layers' gap; 0 for a single sheet).
    pub half_gap: f64,
}

impl Extent {
    /// The extent of `g`'s flat mesh.
    pub fn of(g: &Garment) -> Result<Self> {
        if g.vertices.is_empty() {
            return Err(Error::invalid(
                "garment",
                g.name.clone(),
                "a mesh with vertices",
            ));
        }
        let (mut hw, mut lo, mut hi, mut hz) = (0.0f64, f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for v in &g.vertices {
            let p = v.map(|c| c as f64);
            hw = hw.max(p[0].abs());
            lo = lo.min(p[1]);
            hi = hi.max(p[1]);
            hz = hz.max(p[2].abs());
        }
        let y_range = if g.category == Category::Towel {
            let hy = lo.abs().max(hi.abs()).max(1e-9);
            (-hy, hy)
        } else {
            (lo, hi.max(lo + 1e-9))
        };
        Ok(Extent {
            category: g.category,
            half_width: hw.max(1e-9),
            y_range,
            half_gap: if hz > 1e-5 { hz } else { 0.0 },
        })
    }

    fn two_layer(&self) -> bool {
        self.half_gap > 0.0
    }

    /// The towel is symmetric top/bottom too.
    fn y_symmetric(&self) -> bool {
        self.category == Category::Towel
    }

    /// The layer a flat point lies on.
    pub fn layer(&self, p: [f64; 3]) -> Layer {
        if !self.two_layer() {
            Layer::Single
        } else if p[2] > 0.25 * self.half_gap {
            Layer::Front
        } else if p[2] < -0.25 * self.half_gap {
            Layer::Back
        } else {
            Layer::Seam
        }
    }

    /// The image of `p` in the folded quarter (module docs).
    pub fn fold(&self, p: [f64; 3]) -> [f64; 3] {
        let y = if self.y_symmetric() { p[1].abs() } else { p[1] };
        [p[0].abs(), y, p[2].abs()]
    }

    /// The symmetric images of `p` (itself first).
    pub fn image_points(&self, p: [f64; 3]) -> Vec<[f64; 3]> {
        let mut out = vec![p, [-p[0], p[1], p[2]]];
        if self.two_layer() {
            out.extend([[p[0], p[1], -p[2]], [-p[0], p[1], -p[2]]]);
        }
        if self.y_symmetric() {
            let n = out.len();
            for i in 0..n {
                let q = out[i];
                out.push([q[0], -q[1], q[2]]);
            }
        }
        out
    }

    fn y_span(&self) -> (f64, f64) {
        if self.y_symmetric() {
            (0.0, self.y_range.1)
        } else {
            self.y_range
        }
    }

    /// The point's coordinates relative to the garment's flat extent (module docs):
    /// `[u, v, w]`, u = x / max|x| ∈ [−1, 1], v ∈ [0, 1] along the length, w = z / max|z|.
    pub fn to_unit(&self, p: [f64; 3]) -> [f64; 3] {
        let yv = if self.y_symmetric() { p[1].abs() } else { p[1] };
        let (lo, hi) = self.y_span();
        let w = if self.two_layer() {
            (p[2] / self.half_gap).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        [p[0] / self.half_width, (yv - lo) / (hi - lo), w]
    }

    /// The flat point of this garment at relative coordinates `q` ([`Extent::to_unit`]).
    pub fn from_unit(&self, q: [f64; 3]) -> [f64; 3] {
        let (lo, hi) = self.y_span();
        [
            q[0] * self.half_width,
            lo + q[1] * (hi - lo),
            q[2] * self.half_gap,
        ]
    }

    /// `p` of this garment at the same relative place of `other` (module docs).
    pub fn map_to(&self, p: [f64; 3], other: &Extent) -> [f64; 3] {
        other.from_unit(self.to_unit(p))
    }
}

/// A garment's flat mesh with what distances and correspondences need.
pub struct Surface {
    pub extent: Extent,
    vertices: Vec<[f64; 3]>,
    graph: SurfaceGraph,
}

impl Surface {
    /// The surface of `g`'s rest (flat) mesh.
    pub fn new(g: &Garment) -> Result<Self> {
        Ok(Surface {
            extent: Extent::of(g)?,
            vertices: g.vertices.iter().map(|v| v.map(|c| c as f64)).collect(),
            graph: SurfaceGraph::new(&g.vertices, &g.faces),
        })
    }

    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }

    /// The flat position of vertex `v`.
    pub fn point(&self, v: u32) -> [f64; 3] {
        self.vertices[v as usize]
    }

    /// The layer a flat point lies on.
    pub fn layer(&self, p: [f64; 3]) -> Layer {
        self.extent.layer(p)
    }

    /// The vertices nearest each symmetric image of `p`, deduplicated (module docs).
    pub fn images(&self, p: [f64; 3]) -> Vec<u32> {
        let mut v: Vec<u32> = self
            .extent
            .image_points(p)
            .into_iter()
            .map(|q| self.nearest_vertex(q))
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// The vertex nearest `p` (3-D, so the layer decides between stacked vertices).
    pub fn nearest_vertex(&self, p: [f64; 3]) -> u32 {
        let d2 = |q: &[f64; 3]| (0..3).map(|k| (q[k] - p[k]).powi(2)).sum::<f64>();
        let mut best = (f64::INFINITY, 0u32);
        for (i, q) in self.vertices.iter().enumerate() {
            let d = d2(q);
            if d < best.0 {
                best = (d, i as u32);
            }
        }
        best.1
    }

    /// Geodesic distances (m) from vertex `source` to every vertex.
    pub fn geodesic_from(&self, source: u32) -> Vec<f64> {
        self.graph.dijkstra(source)
    }

    /// Geodesic distance, cm, from vertex `truth` to the nearest symmetric image of point
    /// `estimate` (module docs).
    pub fn geodesic_cm(&self, truth: u32, estimate: [f64; 3]) -> f64 {
        let dist = self.geodesic_from(truth);
        self.nearest_image_cm(&dist, estimate)
    }

    /// [`Surface::geodesic_cm`] with the distances from the true vertex computed already.
    pub fn nearest_image_cm(&self, dist_from_truth: &[f64], estimate: [f64; 3]) -> f64 {
        100.0
            * self
                .images(estimate)
                .into_iter()
                .map(|v| dist_from_truth[v as usize])
                .fold(f64::INFINITY, f64::min)
    }

    /// Whether vertex `v` lies in the folded quarter.
    fn in_quarter(&self, v: usize) -> bool {
        let p = self.vertices[v];
        let eps = 1e-6;
        let e = &self.extent;
        p[0] >= -eps && (!e.two_layer() || p[2] >= -eps) && (!e.y_symmetric() || p[1] >= -eps)
    }

    /// Grasp sites at geodesic spacing `spacing_m` over the folded quarter (module docs),
    /// as vertices in the order drawn: the first is the quarter's vertex farthest up the
    /// centre line's side (largest y, then smallest x), each next the quarter's vertex
    /// farthest from every site so far, until none is farther than the spacing.
    pub fn sites(&self, spacing_m: f64) -> Result<Vec<u32>> {
        if !(SITE_SPACING_M.0..=SITE_SPACING_M.1).contains(&spacing_m) {
            return Err(Error::invalid(
                "grasp site spacing",
                format!("{spacing_m} m"),
                format!("in [{}, {}] m", SITE_SPACING_M.0, SITE_SPACING_M.1),
            ));
        }
        let quarter: Vec<usize> = (0..self.vertices.len())
            .filter(|&v| self.in_quarter(v))
            .collect();
        let first = *quarter
            .iter()
            .min_by(|&&a, &&b| {
                let (p, q) = (self.vertices[a], self.vertices[b]);
                q[1].total_cmp(&p[1])
                    .then(p[0].total_cmp(&q[0]))
                    .then(a.cmp(&b))
            })
            .ok_or_else(|| {
                Error::invalid(
                    "garment",
                    format!("{:?}", self.extent.category),
                    "vertices in the folded quarter",
                )
            })?;
        let mut sites = vec![first as u32];
        let mut nearest = vec![f64::INFINITY; self.vertices.len()];
        loop {
            let d = self.geodesic_from(*sites.last().expect("one site"));
            for &v in &quarter {
                nearest[v] = nearest[v].min(d[v]);
            }
            let (far, v) = quarter
                .iter()
                .map(|&v| (nearest[v], v))
                .filter(|(d, _)| d.is_finite())
                .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)))
                .unwrap_or((0.0, first));
            if far <= spacing_m {
                return Ok(sites);
            }
            if sites.len() >= MAX_SITES {
                return Err(Error::invalid(
                    "grasp site spacing",
                    format!("{spacing_m} m"),
                    format!(
                        "coarse enough for at most {MAX_SITES} sites on {:?}",
                        self.extent.category
                    ),
                ));
            }
            sites.push(v as u32);
        }
    }
}

/// Whether a `--garments` entry names a garment file (`PATH.obj`, with its labels in
/// `PATH.labels.json` beside it, as `drape garments --export` writes them) rather than a
/// built-in template.
pub fn is_garment_file(spec: &str) -> bool {
    spec.ends_with(".obj") || spec.contains('/') || spec.contains(std::path::MAIN_SEPARATOR)
}

/// How to rebuild the garment instance a grasp was on: its `--garments` entry (a built-in
/// template or a garment file), size, mesh resolution and proportions.
#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    pub spec: String,
    pub size: cloth_sim::Size,
    pub edge_length: f32,
    pub proportions: cloth_sim::garment::templates::Proportions,
}

impl Instance {
    /// The instance's mesh: a built-in template at the size, mesh resolution and proportions,
    /// or a user's OBJ + labels file (used as it is: its proportions cannot be varied).
    pub fn garment(&self) -> Result<Garment> {
        if is_garment_file(&self.spec) {
            let stem = self.spec.strip_suffix(".obj").unwrap_or(&self.spec);
            let labels = std::path::PathBuf::from(format!("{stem}.labels.json"));
            return Ok(cloth_sim::garment::io::load(
                std::path::Path::new(&self.spec),
                &labels,
            )?);
        }
        Ok(cloth_sim::garment::build(
            &self.spec,
            &cloth_sim::garment::TemplateConfig {
                size: self.size,
                edge_length: self.edge_length,
                proportions: self.proportions,
                ..Default::default()
            },
        )?)
    }

    /// A key naming the instance (equal keys, equal meshes).
    pub fn key(&self) -> String {
        format!("{self:?}")
    }
}

/// Surfaces of garment instances, each built once.
#[derive(Default)]
pub struct SurfaceCache {
    built: std::sync::Mutex<std::collections::HashMap<String, std::sync::Arc<Surface>>>,
}

impl SurfaceCache {
    /// The surface of `instance`, built on first use.
    pub fn get(&self, instance: &Instance) -> Result<std::sync::Arc<Surface>> {
        let key = instance.key();
        if let Some(s) = self.built.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return Ok(s);
        }
        let s = std::sync::Arc::new(Surface::new(&instance.garment()?)?);
        if let Ok(mut m) = self.built.lock() {
            m.insert(key, s.clone());
        }
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jeans() -> Garment {
        cloth_sim::garment::template("jeans", cloth_sim::Size::M, 0.03).unwrap()
    }

    #[test]
    fn a_point_and_its_mirror_image_are_zero_apart() {
        let g = jeans();
        let s = Surface::new(&g).unwrap();
        let v = g.labels[3].vertex;
        let p = s.point(v);
        assert!(s.geodesic_cm(v, [-p[0], p[1], p[2]]) < 1e-9);
        assert!(s.geodesic_cm(v, [p[0], p[1], -p[2]]) < 1e-9);
    }

    #[test]
    fn geodesic_is_at_least_the_straight_line_and_symmetric() {
        let g = jeans();
        let s = Surface::new(&g).unwrap();
        let (a, b) = (g.labels[0].vertex, g.labels[7].vertex);
        let (pa, pb) = (s.point(a), s.point(b));
        let straight = 100.0 * (0..3).map(|k| (pa[k] - pb[k]).powi(2)).sum::<f64>().sqrt();
        let ab = s.geodesic_from(a)[b as usize] * 100.0;
        let ba = s.geodesic_from(b)[a as usize] * 100.0;
        assert!(ab >= straight - 1e-9, "{ab} < {straight}");
        assert!((ab - ba).abs() < 1e-9);
    }

    #[test]
    fn sites_cover_the_whole_garment_within_the_spacing() {
        let g = jeans();
        let s = Surface::new(&g).unwrap();
        let spacing = 0.10;
        let sites = s.sites(spacing).unwrap();
        assert!(sites.len() > 5, "{} sites", sites.len());
        // Every vertex of the garment (all quarters, both layers) lies within the spacing
        // (plus one edge for the image's snap) of some site's image.
        let mut nearest = vec![f64::INFINITY; s.vertex_count()];
        for &site in &sites {
            for img in s.images(s.point(site)) {
                let d = s.geodesic_from(img);
                for (n, x) in nearest.iter_mut().zip(d) {
                    *n = n.min(x);
                }
            }
        }
        let worst = nearest.iter().copied().fold(0.0, f64::max);
        assert!(
            worst <= spacing + 0.04,
            "a vertex {worst} m from every site"
        );
        assert!(s.sites(0.001).is_err());
    }

    #[test]
    fn correspondence_is_the_identity_on_one_garment_and_follows_the_extent() {
        let g = jeans();
        let s = Surface::new(&g).unwrap();
        for l in &g.labels {
            let p = s.point(l.vertex);
            let q = s.extent.map_to(p, &s.extent);
            assert!((0..3).all(|k| (p[k] - q[k]).abs() < 1e-9), "{p:?} → {q:?}");
        }
        let big = cloth_sim::garment::template("jeans", cloth_sim::Size::L, 0.03).unwrap();
        let sb = Surface::new(&big).unwrap();
        // The labels of the graded garment sit near the template's labels mapped onto it.
        for (a, b) in g.labels.iter().zip(&big.labels) {
            let mapped = s.extent.map_to(s.point(a.vertex), &sb.extent);
            let d = sb.geodesic_cm(b.vertex, mapped);
            assert!(d < 5.0, "label {}: {d} cm", a.id);
        }
    }
}
