//! Garments: sewing-pattern panels stitched into closed two-layer meshes, their grasp point
//! labels (paper §III-C, Fig. 3–4) and geometry tables (Algorithm 1's table T).
//!
//! OWNER: the garment helper. The shared types below are the contract with `sim` and the
//! root package; their fields may grow but not change meaning.
//!
//! # Building a garment
//! A template is a [`panel::Pattern`]: 2-D sewing-pattern panels in metres (front, back,
//! sleeve halves, legs) with named edges, the seams that join them, the openings left open,
//! and the grasp point label sites in panel coordinates. [`template`] grades the pattern to
//! the [`Size`], meshes every panel at the target edge length (equilateral lattice inside,
//! Delaunay along the boundary: `triangulate`), welds the panels along their seams into one
//! two-layer mesh laid flat (`stitch`), maps each label site to its nearest vertex in the
//! region of interest, validates the result ([`topology`]) and computes the geometry table
//! ([`geometry`]). A user's garment comes from an OBJ mesh plus a labels file ([`io`]).
//!
//! Conventions: metres; flat layout in the xy plane (x across, 0 on the centre line; y up
//! from the hem), the front layer at z = +gap/2, the back layer at z = −gap/2, seams between
//! the layers at z = 0; triangles counter-clockwise seen from outside. The towel is a single
//! sheet at z = 0 centred on the origin (one boundary loop, its rim).

pub mod family;
pub mod geometry;
pub mod io;
pub mod panel;
mod stitch;
pub mod templates;
pub mod topology;
mod triangulate;

// `Category` lives below both `garment` and `material` (the material presets are per
// category), so that neither imports the other for it; its public path stays here.
pub use crate::category::Category;
use crate::error::{Error, Result};
use crate::material::{Material, preset_for};
use serde::{Deserialize, Serialize};

/// Garment size; scales the template's proportions ([`templates::grading`]).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
pub enum Size {
    XS,
    S,
    #[default]
    M,
    L,
    XL,
}

/// One grasp point label: where the robot may hold the garment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraspLabel {
    /// 1-based label id, as printed on the paper's label pads.
    pub id: u32,
    /// The mesh vertex the label maps to.
    pub vertex: u32,
    /// Panel name and 2-D panel coordinates (metres) the label was defined at; this is what
    /// survives a change of mesh resolution. `None` for user meshes labelled by vertex.
    pub panel: Option<(String, [f64; 2])>,
}

/// Geometry table of a garment: where every label lies on the garment laid flat, and the
/// pairwise label distances in cm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GeometryTable {
    /// 3-D coordinates (metres) of each label on the flat garment, indexed by `id - 1`.
    pub flat: Vec<[f64; 3]>,
    /// Euclidean distance on the flat garment, cm, row-major `n × n` (Algorithm 1 uses this).
    pub euclidean_cm: Vec<f64>,
    /// Geodesic distance along the surface, cm, row-major `n × n`.
    pub geodesic_cm: Vec<f64>,
}

/// A garment ready to drape: its rest mesh, labels, material and geometry table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Garment {
    /// Template name (`sweater`, `jeans`, …) or the user's name.
    pub name: String,
    pub category: Category,
    pub size: Size,
    /// Rest-state vertex positions, metres: the garment laid flat (both layers stacked a few
    /// millimetres apart), its reference lengths for the stretch constraints.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles, counter-clockwise seen from outside the garment.
    pub faces: Vec<[u32; 3]>,
    /// Grasp point labels, sorted by id (ids 1..=n).
    pub labels: Vec<GraspLabel>,
    pub material: Material,
    pub geometry: GeometryTable,
}

impl Size {
    pub const ALL: [Size; 5] = [Size::XS, Size::S, Size::M, Size::L, Size::XL];

    pub fn name(self) -> &'static str {
        match self {
            Size::XS => "XS",
            Size::S => "S",
            Size::M => "M",
            Size::L => "L",
            Size::XL => "XL",
        }
    }

    /// Size steps from M (XS = −2 … XL = +2).
    pub fn steps(self) -> i32 {
        self as i32 - Size::M as i32
    }

    /// The size `grade` steps from this one, rounded to the nearest size and clamped to
    /// XS–XL: the size a continuously graded garment ([`templates::Proportions::grade`])
    /// is sold as.
    pub fn nearest(self, grade: f64) -> Size {
        let k = (self.steps() as f64 + grade).round().clamp(-2.0, 2.0) as i32;
        Size::ALL[(k + 2) as usize]
    }

    pub fn from_name(name: &str) -> Option<Size> {
        Size::ALL
            .into_iter()
            .find(|s| s.name().eq_ignore_ascii_case(name))
    }
}

/// One entry of the template catalogue.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TemplateInfo {
    /// Template name, as passed to [`template`].
    pub name: &'static str,
    pub category: Category,
    /// Number of grasp point labels.
    pub labels: usize,
    /// The openings (one boundary loop each).
    pub openings: Vec<&'static str>,
    /// Sizes available.
    pub sizes: [Size; 5],
    /// The paper's largest label distance (Fig. 7), cm, where it gives one.
    pub paper_max_label_distance_cm: Option<f64>,
}

/// The built-in templates: the paper's three garments, then the t-shirt and the towel.
pub fn catalogue() -> Vec<TemplateInfo> {
    Category::ALL
        .into_iter()
        .map(|c| {
            let (p, _) = templates::pattern(c, Size::M);
            TemplateInfo {
                name: c.name(),
                category: c,
                labels: p.labels.len(),
                openings: p.openings,
                sizes: Size::ALL,
                paper_max_label_distance_cm: match c {
                    Category::Sweater => Some(70.0),
                    Category::Jeans => Some(65.0),
                    Category::Shorts => Some(51.0),
                    _ => None,
                },
            }
        })
        .collect()
}

/// Shortest target edge length of a template mesh, metres (the vertex count grows as its
/// inverse square).
pub const MIN_EDGE_LENGTH: f32 = 0.004;
/// Longest target edge length, metres: coarser meshes no longer resolve the garments' limbs.
pub const MAX_EDGE_LENGTH: f32 = 0.05;
/// The default target edge length, metres: the mesh resolution the protocol trains at (the CLI,
/// the Python bindings and every default configuration take it from here).
pub const DEFAULT_EDGE_LENGTH: f32 = 0.015;
/// The default distance between the front and back layers of the flat rest state, metres.
pub const DEFAULT_LAYER_GAP: f32 = 0.005;

/// How a built-in template is meshed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TemplateConfig {
    pub size: Size,
    /// Target triangle edge length, metres (default 0.015; allowed 0.004 ..= 0.05).
    pub edge_length: f32,
    /// Distance between the front and back layers of the flat rest state, metres
    /// (default 0.005; allowed 0.0005 ..= 0.02 and at most twice the edge length, so that
    /// the triangle rows along the seams between the layers tilt by at most 45°).
    pub layer_gap: f32,
    /// The garment's proportions relative to the template, before the size grading
    /// ([`templates::Proportions`]; default: the template's).
    pub proportions: templates::Proportions,
}

impl Default for TemplateConfig {
    fn default() -> Self {
        TemplateConfig {
            size: Size::M,
            edge_length: DEFAULT_EDGE_LENGTH,
            layer_gap: DEFAULT_LAYER_GAP,
            proportions: templates::Proportions::default(),
        }
    }
}

impl TemplateConfig {
    pub fn validate(&self) -> Result<()> {
        let h = self.edge_length;
        if !(h.is_finite() && (MIN_EDGE_LENGTH..=MAX_EDGE_LENGTH).contains(&h)) {
            return Err(Error::invalid(
                "edge_length",
                h,
                format!(
                    "must lie in [{MIN_EDGE_LENGTH}, {MAX_EDGE_LENGTH}] m (the default is {DEFAULT_EDGE_LENGTH} m)"
                ),
            ));
        }
        self.proportions.validate()?;
        let g = self.layer_gap;
        if !(g.is_finite() && (0.0005..=0.02).contains(&g) && g <= 2.0 * h) {
            return Err(Error::invalid(
                "layer_gap",
                g,
                format!(
                    "must lie in [0.0005, 0.02] m and be at most 2 × edge_length = {} m",
                    2.0 * h
                ),
            ));
        }
        Ok(())
    }
}

fn known_names() -> String {
    Category::ALL
        .iter()
        .map(|c| c.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The built-in garment `name` at `size`, meshed at `edge_length` metres (≈ 0.015 by default).
pub fn template(name: &str, size: Size, edge_length: f32) -> Result<Garment> {
    build(
        name,
        &TemplateConfig {
            size,
            edge_length,
            ..TemplateConfig::default()
        },
    )
}

/// The built-in garment `name` meshed as `config` says.
pub fn build(name: &str, config: &TemplateConfig) -> Result<Garment> {
    let category = Category::from_name(name).ok_or_else(|| Error::UnknownGarment {
        name: name.to_string(),
        known: known_names(),
    })?;
    config.validate()?;
    let h = config.edge_length as f64;
    let (pattern, roi) = templates::pattern_with(category, config.size, &config.proportions);
    let st = stitch::stitch(&pattern, h, config.layer_gap as f64)?;
    let label_vertices = stitch::map_labels(&pattern, &st, &roi, h)?;
    let labels = label_vertices
        .iter()
        .zip(&pattern.labels)
        .enumerate()
        .map(|(i, (&v, site))| GraspLabel {
            id: i as u32 + 1,
            vertex: v,
            panel: Some((site.panel.clone(), site.at)),
        })
        .collect();
    let g = Garment::new(
        category.name(),
        category,
        config.size,
        st.vertices,
        st.faces,
        labels,
        preset_for(category),
    )?;
    let loops = g.boundary_loops().len();
    if loops != pattern.openings.len() {
        return Err(Error::Mesh(format!(
            "{name}: {loops} boundary loops but the pattern has {} openings ({:?})",
            pattern.openings.len(),
            pattern.openings
        )));
    }
    Ok(g)
}

/// The sewing-pattern panels of the built-in garment of `category` (at `config`'s size and
/// proportions) that the flat point `p` lies on, deepest first: the panels of `p`'s layer (by
/// the sign of z; a point between the layers, on a seam, may lie on either) whose outline holds
/// (x, y) within `tolerance` metres, ordered by how far inside their outline it lies (a point on
/// a seam lies on both panels it joins).
pub fn panels_at(
    category: Category,
    config: &TemplateConfig,
    p: [f64; 3],
    tolerance: f64,
) -> Vec<String> {
    let (pattern, _) = templates::pattern_with(category, config.size, &config.proportions);
    let gap = config.layer_gap as f64;
    let q = [p[0], p[1]];
    let layer_ok = |l: panel::Layer| {
        let z = l.z_sign() * gap / 2.0;
        l == panel::Layer::Single || (p[2] - z).abs() <= gap / 4.0 || p[2].abs() <= gap / 4.0
    };
    // Signed depth: the distance to the outline, positive inside.
    let mut found: Vec<(f64, &str)> = pattern
        .panels
        .iter()
        .filter(|pn| layer_ok(pn.layer))
        .filter_map(|pn| {
            let outline = pn.outline();
            let d = panel::boundary_distance(&outline, q);
            let depth = if panel::inside(&outline, q) { d } else { -d };
            (depth >= -tolerance).then_some((depth, pn.name.as_str()))
        })
        .collect();
    found.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(b.1)));
    found.into_iter().map(|(_, n)| n.to_string()).collect()
}

/// The deepest of [`panels_at`] (`None` when no panel holds the point).
pub fn panel_at(
    category: Category,
    config: &TemplateConfig,
    p: [f64; 3],
    tolerance: f64,
) -> Option<String> {
    panels_at(category, config, p, tolerance).into_iter().next()
}

impl Garment {
    /// Validates the mesh ([`topology::validate`]), the labels (ids 1..=n in order, distinct
    /// existing vertices) and the material, then computes the geometry table.
    pub fn new(
        name: impl Into<String>,
        category: Category,
        size: Size,
        vertices: Vec<[f32; 3]>,
        faces: Vec<[u32; 3]>,
        labels: Vec<GraspLabel>,
        material: Material,
    ) -> Result<Garment> {
        let name = name.into();
        topology::validate(&vertices, &faces)?;
        check_labels(&name, vertices.len(), &labels)?;
        material.validate()?;
        let lv: Vec<u32> = labels.iter().map(|l| l.vertex).collect();
        let geometry = GeometryTable::compute(&vertices, &faces, &lv);
        Ok(Garment {
            name,
            category,
            size,
            vertices,
            faces,
            labels,
            material,
            geometry,
        })
    }

    /// The grasp point label `id` (1-based).
    pub fn label(&self, id: u32) -> Result<&GraspLabel> {
        if id == 0 || id as usize > self.labels.len() {
            return Err(Error::LabelOutOfRange {
                garment: self.name.clone(),
                label: id,
                count: self.labels.len(),
            });
        }
        Ok(&self.labels[id as usize - 1])
    }

    /// Largest Euclidean distance between two labels on the flat garment, cm.
    pub fn max_label_distance_cm(&self) -> f64 {
        self.geometry.max_euclidean_cm()
    }

    /// Per-vertex label id (0 where no label sits).
    pub fn vertex_labels(&self) -> Vec<u32> {
        let mut out = vec![0; self.vertices.len()];
        for l in &self.labels {
            out[l.vertex as usize] = l.id;
        }
        out
    }

    /// The boundary loops (openings), each a closed vertex cycle.
    pub fn boundary_loops(&self) -> Vec<Vec<u32>> {
        topology::boundary_loops(&self.faces)
    }

    /// V − E + F (2 − number of openings for a garment of sphere topology).
    pub fn euler_characteristic(&self) -> i64 {
        topology::euler_characteristic(self.vertices.len(), &self.faces)
    }

    /// Total surface area, m².
    pub fn surface_area(&self) -> f64 {
        self.faces
            .iter()
            .map(|&t| topology::triangle_area(&self.vertices, t))
            .sum()
    }

    /// Mean and largest edge length, metres.
    pub fn edge_lengths(&self) -> (f64, f64) {
        let edges = topology::edge_map(&self.faces);
        let (mut sum, mut max) = (0.0, 0.0f64);
        for &(a, b) in edges.keys() {
            let (p, q) = (self.vertices[a as usize], self.vertices[b as usize]);
            let l = (0..3)
                .map(|k| ((p[k] - q[k]) as f64).powi(2))
                .sum::<f64>()
                .sqrt();
            sum += l;
            max = max.max(l);
        }
        (sum / edges.len() as f64, max)
    }
}

fn check_labels(name: &str, n_vertices: usize, labels: &[GraspLabel]) -> Result<()> {
    let mut seen = std::collections::HashMap::new();
    for (i, l) in labels.iter().enumerate() {
        if l.id as usize != i + 1 {
            return Err(Error::Mesh(format!(
                "{name}: grasp point labels must be numbered 1..={} in order; position {} holds label {}",
                labels.len(),
                i + 1,
                l.id
            )));
        }
        if l.vertex as usize >= n_vertices {
            return Err(Error::Mesh(format!(
                "{name}: label {} is on vertex {}, but the mesh has {n_vertices} vertices",
                l.id, l.vertex
            )));
        }
        if let Some(prev) = seen.insert(l.vertex, l.id) {
            return Err(Error::Mesh(format!(
                "{name}: labels {prev} and {} are both on vertex {}",
                l.id, l.vertex
            )));
        }
    }
    Ok(())
}
