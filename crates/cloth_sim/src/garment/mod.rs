//! Garments: sewing-pattern panels stitched into closed two-layer meshes, their grasp point
//! labels (paper §III-C, Fig. 3–4) and geometry tables (Algorithm 1's table T).
//!
//! OWNER: the garment helper. The shared types below are the contract with `sim` and the
//! root package; their fields may grow but not change meaning.

use crate::material::Material;
use serde::{Deserialize, Serialize};

/// Garment category (the first layer's classes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Category {
    Sweater,
    Jeans,
    Shorts,
    Tshirt,
    Towel,
}

/// Garment size; scales the template's proportions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Size {
    S,
    #[default]
    M,
    L,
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
#[derive(Clone, Debug, Serialize, Deserialize)]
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
