//! Material parameters of the cloth: areal density and XPBD compliances.
//!
//! The solver turns these continuum quantities into per-constraint compliances so that a
//! material drapes the same at any mesh resolution:
//!
//! - stretch: `stretch_compliance = 1/E₂ᴅ` (m/N), the inverse in-plane tensile stiffness per
//!   unit width. An edge of rest length `L` carrying the area `A_e` (a third of each adjacent
//!   triangle) gets the spring stiffness `k_e = E₂ᴅ·A_e/L²`, so uniform strain ε stores
//!   `½E₂ᴅ ε²` per unit area; its XPBD compliance is `α_e = 1/k_e` (m/N).
//! - bending: `bend_compliance = 1/B` (1/(N·m)), the inverse bending rigidity. A hinge (two
//!   triangles of areas A₁, A₂ sharing an edge of length `l`) stores the discrete-shell energy
//!   `½·B·3l²/(A₁+A₂)·(θ−θ₀)²` (Grinspun et al. 2003), so `α_h = (A₁+A₂)/(3 l² B)` (1/(N·m)).
//! - mass: `density` (kg/m²) times a third of the area of every triangle at a vertex.
//!
//! # Sources of the presets
//! Areal densities are the usual fabric weights (GSM) quoted by mills and in textile
//! references (e.g. Kadolph, *Textiles*, 11th ed., ch. 13 on fabric weight): single jersey
//! 140–180 g/m², cotton twill (chino/shorts) 200–280 g/m², medium sweater knit 250–350 g/m²,
//! terry towelling 350–500 g/m², 12–14 oz/yd² denim 400–480 g/m².
//! Bending rigidities follow Kawabata KES-FB2 measurements of apparel fabrics (B ≈ 0.02–0.5
//! gf·cm²/cm ≈ 2·10⁻⁶ – 5·10⁻⁵ N·m; 1 gf·cm²/cm = 9.81·10⁻⁵ N·m) and the measured cloth
//! models of Wang, O'Brien & Ramamoorthi, "Data-driven elastic models for cloth" (SIGGRAPH
//! 2011). Tensile stiffnesses are the low-strain (initial) moduli of the same references,
//! raised where needed so that the strain at rest, with the whole garment hanging from one
//! grasp point, stays below 3 % on average — the spec's realism bound — because real knits
//! would stretch more than the XPBD mesh can represent without wrinkling artefacts.

use crate::error::{Error, Result};
use crate::garment::Category;
use serde::{Deserialize, Serialize};

/// Per-material parameters of the XPBD drape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Preset name (`knit`, `denim`, `twill`, `jersey`, `terry`) or a user's name.
    pub name: String,
    /// Areal density, kg/m² (knit sweater ≈ 0.300).
    pub density: f64,
    /// Stretch compliance (inverse in-plane tensile stiffness per unit width), m/N.
    pub stretch_compliance: f64,
    /// Bending compliance (inverse bending rigidity), 1/(N·m).
    pub bend_compliance: f64,
    /// Velocity damping / air drag coefficient, 1/s (velocities decay as e^(−damping·t)).
    /// It shapes only the way to rest, not the rest shape (a static equilibrium); the presets
    /// use 4/s, about the critical damping of a 0.6 m garment's pendulum swing (2√(g/l)),
    /// so drapes settle in a few simulated seconds.
    pub damping: f64,
    /// Coulomb friction coefficient against itself and the gripper.
    pub friction: f64,
    /// Strain at which the fabric locks, l/L − 1: beyond it an edge is inextensible (a hard
    /// constraint). Woven and knitted fabrics are strongly non-linear in tension — a soft
    /// initial region (the compliance above, yarns straightening) then a steep rise once the
    /// yarns jam (Kawabata KES-FB1 tensile curves; the strain-limiting models of Provot 1995
    /// and Thomaszewski et al. 2009) — so where the weight of the whole garment concentrates
    /// (a seam corner, the pinch) the stretch stops at this limit instead of growing with
    /// the load. Presets: knits 8 %, wovens 4–5 %.
    #[serde(default = "default_strain_limit")]
    pub strain_limit: f64,
}

fn default_strain_limit() -> f64 {
    0.08
}

/// Bending rigidity in N·m from a KES-FB2 value in gf·cm²/cm.
fn kes_bending(gf_cm2_per_cm: f64) -> f64 {
    gf_cm2_per_cm * 9.81e-5
}

impl Material {
    /// Medium-weight sweater knit (≈ 300 g/m²).
    pub fn knit() -> Self {
        Self {
            name: "knit".into(),
            density: 0.300,
            stretch_compliance: 1.0 / 2000.0,
            bend_compliance: 1.0 / kes_bending(0.05),
            damping: 4.0,
            friction: 0.5,
            strain_limit: 0.08,
        }
    }

    /// 12–13 oz denim (≈ 450 g/m²), the stiffest preset.
    pub fn denim() -> Self {
        Self {
            name: "denim".into(),
            density: 0.450,
            stretch_compliance: 1.0 / 8000.0,
            bend_compliance: 1.0 / kes_bending(0.40),
            damping: 4.0,
            friction: 0.6,
            strain_limit: 0.04,
        }
    }

    /// Cotton twill for shorts (≈ 250 g/m²).
    pub fn twill() -> Self {
        Self {
            name: "twill".into(),
            density: 0.250,
            stretch_compliance: 1.0 / 5000.0,
            bend_compliance: 1.0 / kes_bending(0.15),
            damping: 4.0,
            friction: 0.5,
            strain_limit: 0.05,
        }
    }

    /// Single jersey for t-shirts (≈ 160 g/m²).
    pub fn jersey() -> Self {
        Self {
            name: "jersey".into(),
            density: 0.160,
            stretch_compliance: 1.0 / 1500.0,
            bend_compliance: 1.0 / kes_bending(0.03),
            damping: 4.0,
            friction: 0.5,
            strain_limit: 0.08,
        }
    }

    /// Terry towelling (≈ 400 g/m²).
    pub fn terry() -> Self {
        Self {
            name: "terry".into(),
            density: 0.400,
            stretch_compliance: 1.0 / 3000.0,
            bend_compliance: 1.0 / kes_bending(0.20),
            damping: 4.0,
            friction: 0.7,
            strain_limit: 0.06,
        }
    }

    /// The preset by name (`knit`, `denim`, `twill`, `jersey`, `terry`).
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "knit" => Ok(Self::knit()),
            "denim" => Ok(Self::denim()),
            "twill" => Ok(Self::twill()),
            "jersey" => Ok(Self::jersey()),
            "terry" => Ok(Self::terry()),
            _ => Err(Error::invalid(
                "material",
                name,
                "unknown preset: must be one of knit, denim, twill, jersey, terry",
            )),
        }
    }

    /// Checks that every parameter is finite and physically meaningful.
    pub fn validate(&self) -> Result<()> {
        fn bad(field: &'static str, value: f64, message: &str) -> Result<()> {
            Err(Error::Material {
                field,
                value,
                message: message.to_string(),
            })
        }
        let d = self.density;
        if !d.is_finite() || d <= 0.0 || d > 20.0 {
            return bad("density", d, "areal density must lie in (0, 20] kg/m²");
        }
        let s = self.stretch_compliance;
        if !s.is_finite() || !(0.0..=1.0).contains(&s) {
            return bad(
                "stretch_compliance",
                s,
                "must lie in [0, 1] m/N (0 = inextensible)",
            );
        }
        let b = self.bend_compliance;
        if !b.is_finite() || !(0.0..=1e12).contains(&b) {
            return bad("bend_compliance", b, "must lie in [0, 1e12] 1/(N·m)");
        }
        let c = self.damping;
        if !c.is_finite() || !(0.0..=1000.0).contains(&c) {
            return bad(
                "damping",
                c,
                "must lie in [0, 1000] 1/s (negative damping adds energy)",
            );
        }
        let f = self.friction;
        if !f.is_finite() || !(0.0..=2.0).contains(&f) {
            return bad("friction", f, "must lie in [0, 2]");
        }
        let l = self.strain_limit;
        if !l.is_finite() || !(0.0..=10.0).contains(&l) {
            return bad("strain_limit", l, "must lie in [0, 10] (l/L − 1)");
        }
        Ok(())
    }
}

impl Default for Material {
    fn default() -> Self {
        Self::knit()
    }
}

/// The default material of a garment category: the sweater is knit, jeans denim, shorts
/// cotton twill, the t-shirt jersey and the towel terry.
pub fn preset_for(category: Category) -> Material {
    match category {
        Category::Sweater => Material::knit(),
        Category::Jeans => Material::denim(),
        Category::Shorts => Material::twill(),
        Category::Tshirt => Material::jersey(),
        Category::Towel => Material::terry(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate_and_have_spec_densities() {
        for (cat, gsm) in [
            (Category::Sweater, 300.0),
            (Category::Jeans, 450.0),
            (Category::Shorts, 250.0),
            (Category::Tshirt, 160.0),
            (Category::Towel, 400.0),
        ] {
            let m = preset_for(cat);
            m.validate().unwrap();
            assert!((m.density * 1000.0 - gsm).abs() < 1e-9, "{cat:?}");
            assert_eq!(Material::preset(&m.name).unwrap(), m);
        }
    }

    #[test]
    fn invalid_values_name_the_field() {
        let mut m = Material::knit();
        m.stretch_compliance = -1.0;
        let e = m.validate().unwrap_err().to_string();
        assert!(e.contains("stretch_compliance") && e.contains("-1"), "{e}");
        let mut m = Material::knit();
        m.density = f64::NAN;
        assert!(matches!(
            m.validate(),
            Err(Error::Material {
                field: "density",
                ..
            })
        ));
        assert!(Material::preset("silk").is_err());
    }
}
