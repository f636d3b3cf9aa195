//! Material parameters of the cloth: areal density and XPBD compliances.
//!
//! OWNER: the simulation helper (presets, validation, sources). The struct is shared with
//! `garment` and the root package.

use serde::{Deserialize, Serialize};

/// Per-material parameters of the XPBD drape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Preset name (`knit`, `denim`, `twill`, `jersey`, `terry`) or a user's name.
    pub name: String,
    /// Areal density, kg/m² (knit sweater ≈ 0.300).
    pub density: f64,
    /// Stretch compliance (inverse stiffness), m/N.
    pub stretch_compliance: f64,
    /// Bending compliance, 1/(N·m).
    pub bend_compliance: f64,
    /// Velocity damping / air drag coefficient, 1/s.
    pub damping: f64,
    /// Coulomb friction coefficient against itself and the gripper.
    pub friction: f64,
}
