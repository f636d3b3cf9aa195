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

use crate::category::Category;
use crate::error::{Error, Result};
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

/// The plausible cloths of a category: each drawn parameter's range `[lo, hi]` around the
/// category's preset, sampled log-uniformly from a cube coordinate `u` ∈ [−1, 1] (`u = 0`
/// the preset, `u = ±1` the ends):
///
/// ```text
///     x(u) = x₀ · (hi / x₀)^u   (u ≥ 0),     x(u) = x₀ · (x₀ / lo)^u   (u < 0)
/// ```
///
/// so that a training set can draw an inner box and a held-out set the shell around it, as
/// for the garment's cut ([`crate::garment::family`]).
///
/// # Sources of the ranges
/// Areal densities: the fabric weights of each class (Kadolph, *Textiles*, ch. 13: jersey
/// 110–220 g/m², knits 180–450, twill 180–320, denim 10–16 oz/yd² ≈ 340–540, terry 300–600).
/// Bending rigidities: the spread of Kawabata KES-FB2 values within a class (≈ ×0.3–×3 of the
/// class median; from a soft knit that crumples to a stiff felted knit that hangs in broad
/// flat panels). Tensile stiffnesses: ×0.6–×2 of the preset (KES-FB1 initial moduli), never
/// so soft that the strain limit carries the hanging weight alone. Friction: the
/// fabric-on-fabric kinetic coefficients of Gupta's measurements (≈ 0.3–0.9). Thickness:
/// the KES-FB3 thickness at 0.5 gf/cm² (jersey ≈ 0.6 mm to a heavy knit ≈ 4 mm; the solver's
/// contact thickness). Damping shapes only the way to rest ([`Material::damping`]), drawn
/// over ×0.6–×1.6 so that the path differs but every drape still settles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClothRange {
    /// Areal density, kg/m².
    pub density: (f64, f64),
    /// Tensile stiffness per unit width, N/m (1 / stretch compliance).
    pub stretch_stiffness: (f64, f64),
    /// Bending rigidity, N·m (1 / bending compliance).
    pub bending_rigidity: (f64, f64),
    pub friction: (f64, f64),
    /// Damping, 1/s.
    pub damping: (f64, f64),
    /// Contact thickness, m ([`crate::sim::DrapeConfig::thickness`]).
    pub thickness: (f64, f64),
}

/// The number of cloth coordinates a draw takes ([`ClothRange::at`]).
pub const CLOTH_PARAMETERS: usize = 6;

/// The names of the cloth coordinates, in [`ClothRange::at`]'s order.
pub const CLOTH_PARAMETER_NAMES: [&str; CLOTH_PARAMETERS] = [
    "density",
    "stretch_stiffness",
    "bending_rigidity",
    "friction",
    "damping",
    "thickness",
];

/// A drawn cloth: the material and the contact thickness it drapes with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cloth {
    pub material: Material,
    /// Contact thickness, m.
    pub thickness: f64,
}

/// `x0` carried log-linearly towards `lo` (u < 0) or `hi` (u > 0); exactly `x0` at u = 0.
fn log_toward(x0: f64, (lo, hi): (f64, f64), u: f64) -> f64 {
    if u == 0.0 {
        x0
    } else if u > 0.0 {
        x0 * (hi / x0).powf(u)
    } else {
        x0 * (x0 / lo).powf(u)
    }
}

impl ClothRange {
    /// The range of a category's cloths, around [`preset_for`] and the default contact
    /// thickness of 3 mm.
    pub fn of(category: Category) -> ClothRange {
        let b = |lo: f64, hi: f64| (kes_bending(lo), kes_bending(hi));
        let common = |density, stretch, bending| ClothRange {
            density,
            stretch_stiffness: stretch,
            bending_rigidity: bending,
            friction: (0.3, 0.9),
            damping: (2.5, 6.5),
            thickness: (0.0015, 0.005),
        };
        match category {
            Category::Sweater => common((0.18, 0.45), (1200.0, 4000.0), b(0.015, 0.45)),
            Category::Jeans => common((0.34, 0.54), (5000.0, 16000.0), b(0.15, 1.2)),
            Category::Shorts => common((0.18, 0.32), (3000.0, 10000.0), b(0.05, 0.5)),
            Category::Tshirt => common((0.11, 0.22), (900.0, 3000.0), b(0.01, 0.1)),
            Category::Towel => common((0.30, 0.60), (1800.0, 6000.0), b(0.07, 0.6)),
        }
    }

    /// The cloth at cube point `u` (one coordinate per [`CLOTH_PARAMETER_NAMES`] entry, each
    /// in [−1, 1]) around `preset` and the contact thickness `thickness`; the strain limit
    /// stays the preset's (it is the fabric class's yarn jamming, not a garment's).
    pub fn at(&self, preset: &Material, thickness: f64, u: &[f64]) -> Result<Cloth> {
        if u.len() != CLOTH_PARAMETERS {
            return Err(Error::invalid(
                "cloth",
                u.len(),
                format!("a cloth draw takes {CLOTH_PARAMETERS} coordinates"),
            ));
        }
        for (k, &uk) in u.iter().enumerate() {
            if !(uk.is_finite() && (-1.0..=1.0).contains(&uk)) {
                return Err(Error::invalid(
                    format!("cloth[{k}] ({})", CLOTH_PARAMETER_NAMES[k]),
                    uk,
                    "must lie in [-1, 1]",
                ));
            }
        }
        let mut m = preset.clone();
        m.density = log_toward(preset.density, self.density, u[0]);
        m.stretch_compliance = if u[1] == 0.0 {
            preset.stretch_compliance
        } else {
            1.0 / log_toward(
                1.0 / preset.stretch_compliance,
                self.stretch_stiffness,
                u[1],
            )
        };
        m.bend_compliance = if u[2] == 0.0 {
            preset.bend_compliance
        } else {
            1.0 / log_toward(1.0 / preset.bend_compliance, self.bending_rigidity, u[2])
        };
        m.friction = log_toward(preset.friction, self.friction, u[3]);
        m.damping = log_toward(preset.damping, self.damping, u[4]);
        let thickness = log_toward(thickness, self.thickness, u[5]);
        m.validate()?;
        Ok(Cloth {
            material: m,
            thickness,
        })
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

    #[test]
    fn cloth_ranges_hold_their_presets_and_reach_their_ends() {
        for c in Category::ALL {
            let r = ClothRange::of(c);
            let m = preset_for(c);
            let at = |u: [f64; 6]| r.at(&m, 0.003, &u).unwrap();
            let centre = at([0.0; 6]);
            assert_eq!(
                (centre.material.clone(), centre.thickness),
                (m.clone(), 0.003)
            );
            let hi = at([1.0; 6]);
            let lo = at([-1.0; 6]);
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
            for (x, (l, h), x0) in [
                (
                    (lo.material.density, hi.material.density),
                    r.density,
                    m.density,
                ),
                (
                    (
                        1.0 / lo.material.stretch_compliance,
                        1.0 / hi.material.stretch_compliance,
                    ),
                    r.stretch_stiffness,
                    1.0 / m.stretch_compliance,
                ),
                (
                    (
                        1.0 / lo.material.bend_compliance,
                        1.0 / hi.material.bend_compliance,
                    ),
                    r.bending_rigidity,
                    1.0 / m.bend_compliance,
                ),
                (
                    (lo.material.friction, hi.material.friction),
                    r.friction,
                    m.friction,
                ),
                (
                    (lo.material.damping, hi.material.damping),
                    r.damping,
                    m.damping,
                ),
                ((lo.thickness, hi.thickness), r.thickness, 0.003),
            ] {
                assert!(
                    l < x0 && x0 < h,
                    "{c:?}: the preset {x0} lies inside ({l}, {h})"
                );
                assert!(close(x.0, l) && close(x.1, h), "{c:?}: {x:?} vs ({l}, {h})");
            }
            // Log-uniform: the midpoint of u's half-range is the geometric mean.
            let half = at([0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
            assert!(close(
                half.material.density,
                (m.density * r.density.1).sqrt()
            ));
        }
        let e = ClothRange::of(Category::Jeans)
            .at(&Material::denim(), 0.003, &[0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("bending_rigidity") && e.contains('2'), "{e}");
    }
}
