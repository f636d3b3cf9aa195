//! Garment families: the range of garments one category covers, as coordinates in a cube.
//!
//! A category is not one garment. Each family parameter `k` of a category (a
//! [`Proportions`] factor, or the size grade) has a plausible range `[lo_k, hi_k]` around the
//! template's value `t_k` (1 for a factor, 0 for the grade); a garment of the family is a
//! point `u ∈ [−1, 1]^d` of the family's cube, mapped piecewise-linearly so that `u = 0` is
//! the template and `u_k = ±1` the range's ends:
//!
//! ```text
//!     p_k(u_k) = t_k + u_k · (hi_k − t_k)    (u_k ≥ 0)
//!     p_k(u_k) = t_k + u_k · (t_k − lo_k)    (u_k < 0)
//! ```
//!
//! A training set draws from an inner box `|u_k| ≤ b`; a held-out set from the shell
//! `b < |u_k| ≤ 1` in every coordinate — garments whose every parameter lies beyond what
//! training saw, within what shops sell.
//!
//! # Sources of the ranges
//! * **Size**: ±2.5 size steps around M (XS − ½ … XL + ½), graded by
//!   [`super::templates::WIDTH_STEP`] and [`super::templates::LENGTH_STEP`] per step: the
//!   steps of the men's and women's body-dimension tables of EN 13402-3 / ISO 8559-2 (chest
//!   and hip ≈ 8 cm per size on ≈ 100 cm; back and leg lengths ≈ 2.5–4 cm).
//! * **Fit and cut** (factors on top of the size): the ease allowances and style variations
//!   of ready-to-wear pattern cutting (W. Aldrich, *Metric Pattern Cutting for Menswear* and
//!   *for Women's Wear*: slim to relaxed chest ease ≈ 8–24 cm, shoulder and armhole depth
//!   ±2–3 cm, crew to scoop necks, sleeve lengths from ¾ to long), and the leg styles of
//!   trousers (skinny ≈ 30 cm to wide ≈ 50 cm leg openings; cropped to full-length inseams;
//!   low to high rise ±3 cm). Shorts' inseams run from ≈ 13 to 27 cm, towels from a hand
//!   towel (30 × 55 cm) to a bath towel (70 × 140 cm).

use super::Category;
use super::templates::Proportions;
use crate::error::{Error, Result};

/// One family parameter: the [`Proportions`] field it sets and its range at `u = ±1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FamilyParam {
    /// The [`Proportions`] field (`grade` is in size steps, the rest are factors).
    pub name: &'static str,
    pub lo: f64,
    pub hi: f64,
}

const fn param(name: &'static str, lo: f64, hi: f64) -> FamilyParam {
    FamilyParam { name, lo, hi }
}

/// The size grade's range, size steps from the configured size.
const GRADE: FamilyParam = param("grade", -2.5, 2.5);

const SWEATER: [FamilyParam; 10] = [
    GRADE,
    param("width", 0.90, 1.15),
    param("length", 0.90, 1.12),
    param("limb_length", 0.85, 1.10),
    param("limb_width", 0.80, 1.25),
    param("shoulder", 0.90, 1.12),
    param("neck", 0.80, 1.25),
    param("armhole", 0.88, 1.15),
    param("sleeve_angle", 0.80, 1.20),
    param("hem", 0.90, 1.06),
];

const TSHIRT: [FamilyParam; 10] = [
    GRADE,
    param("width", 0.90, 1.15),
    param("length", 0.90, 1.12),
    param("limb_length", 0.85, 1.30),
    param("limb_width", 0.85, 1.20),
    param("shoulder", 0.90, 1.12),
    param("neck", 0.80, 1.30),
    param("armhole", 0.88, 1.15),
    param("sleeve_angle", 0.75, 1.30),
    param("hem", 0.92, 1.06),
];

const JEANS: [FamilyParam; 6] = [
    GRADE,
    param("width", 0.92, 1.10),
    param("waist", 0.92, 1.08),
    param("length", 0.88, 1.12),
    param("limb_length", 0.85, 1.08),
    param("limb_width", 0.78, 1.30),
];

const SHORTS: [FamilyParam; 6] = [
    GRADE,
    param("width", 0.92, 1.10),
    param("waist", 0.92, 1.08),
    param("length", 0.88, 1.12),
    param("limb_length", 0.70, 1.40),
    param("limb_width", 0.85, 1.20),
];

const TOWEL: [FamilyParam; 2] = [param("width", 0.60, 1.40), param("length", 0.60, 1.55)];

/// The family parameters of a category, in the order of its cube's coordinates.
pub fn parameters(category: Category) -> &'static [FamilyParam] {
    match category {
        Category::Sweater => &SWEATER,
        Category::Tshirt => &TSHIRT,
        Category::Jeans => &JEANS,
        Category::Shorts => &SHORTS,
        Category::Towel => &TOWEL,
    }
}

impl FamilyParam {
    /// The template's value: 0 size steps for the grade, a factor of 1 otherwise.
    pub fn template(&self) -> f64 {
        if self.name == "grade" { 0.0 } else { 1.0 }
    }

    /// The value at cube coordinate `u` ∈ [−1, 1] (module docs).
    pub fn at(&self, u: f64) -> f64 {
        let t = self.template();
        if u >= 0.0 {
            t + u * (self.hi - t)
        } else {
            t + u * (t - self.lo)
        }
    }
}

/// The garment of `category`'s family at cube point `u` (one coordinate per
/// [`parameters`] entry, each in [−1, 1]).
pub fn proportions(category: Category, u: &[f64]) -> Result<Proportions> {
    let params = parameters(category);
    if u.len() != params.len() {
        return Err(Error::invalid(
            "family",
            u.len(),
            format!(
                "a {} needs {} family coordinates",
                category.name(),
                params.len()
            ),
        ));
    }
    let mut p = Proportions::default();
    for (k, (param, &uk)) in params.iter().zip(u).enumerate() {
        if !(uk.is_finite() && (-1.0..=1.0).contains(&uk)) {
            return Err(Error::invalid(
                format!("family[{k}] ({})", param.name),
                uk,
                "must lie in [-1, 1]",
            ));
        }
        let v = param.at(uk);
        let slot = match param.name {
            "grade" => &mut p.grade,
            "width" => &mut p.width,
            "length" => &mut p.length,
            "limb_length" => &mut p.limb_length,
            "limb_width" => &mut p.limb_width,
            "shoulder" => &mut p.shoulder,
            "neck" => &mut p.neck,
            "armhole" => &mut p.armhole,
            "sleeve_angle" => &mut p.sleeve_angle,
            "hem" => &mut p.hem,
            _ => &mut p.waist,
        };
        *slot = v;
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cube_maps_its_centre_to_the_template_and_its_corners_to_the_ranges() {
        for c in Category::ALL {
            let ps = parameters(c);
            let zero = vec![0.0; ps.len()];
            assert_eq!(proportions(c, &zero).unwrap(), Proportions::default());
            let hi = proportions(c, &vec![1.0; ps.len()]).unwrap();
            let lo = proportions(c, &vec![-1.0; ps.len()]).unwrap();
            for p in ps {
                assert!(p.lo < p.template() && p.template() < p.hi, "{}", p.name);
                let get = |q: &Proportions| {
                    if p.name == "grade" {
                        q.grade
                    } else {
                        q.factors().iter().find(|f| f.0 == p.name).unwrap().1
                    }
                };
                assert_eq!(get(&hi), p.hi, "{c:?} {}", p.name);
                assert_eq!(get(&lo), p.lo, "{c:?} {}", p.name);
            }
            hi.validate().unwrap();
            lo.validate().unwrap();
            // Every parameter names a field: none falls through to `waist` by mistake.
            let names: Vec<&str> = ps.iter().map(|p| p.name).collect();
            for n in &names {
                assert!(
                    *n == "grade" || Proportions::default().factors().iter().any(|f| f.0 == *n),
                    "{n}"
                );
            }
        }
    }

    #[test]
    fn bad_coordinates_are_refused_with_their_place() {
        let e = proportions(Category::Jeans, &[0.0; 3])
            .unwrap_err()
            .to_string();
        assert!(e.contains("6 family coordinates"), "{e}");
        let e = proportions(Category::Towel, &[0.0, 1.5])
            .unwrap_err()
            .to_string();
        assert!(e.contains("family[1] (length)") && e.contains("1.5"), "{e}");
    }
}
