//! # point — the grasp point estimator: where on the whole garment it is held
//!
//! The paper's layer 2 names one of its grasp point labels, which cover part of one quarter of
//! each garment; a robot grasps anywhere. The estimator answers a point of the whole garment:
//!
//! * **sites** — per category, the grasp sites of its garment at spacing `h`
//!   ([`crate::dataset::surface::Surface::sites`]): a farthest-point sample of the folded quarter, so
//!   that every point of the garment lies within about `h` of a site's symmetric image;
//! * **classes** — each training view is labelled with the site nearest its grasp's true
//!   point, carried from its garment instance to the model's garment by the flat extents'
//!   correspondence ([`crate::dataset::surface::Extent`]) and folded into the quarter;
//! * **per-view sites** — a linear SVM per category over the site classes (one-vs-rest, as
//!   layer 2) names a site for each view of the grasp;
//! * **the grasp's point** — Algorithm 1 ([`classifier::label_pruning_trace`]) with the sites'
//!   flat coordinates as its geometry table keeps a mutually consistent subset of the views'
//!   sites and returns their mean `c`; the answer is the vertex of the folded quarter nearest
//!   `c`, in the frame of the model's garment (`drape garments --export` at the model's size
//!   and edge length), with its layer and sewing-pattern panel;
//! * **hypotheses** — the answer, then the most voted other sites more than `h` from it and
//!   from each other (a second guess for a regrasp planner);
//! * **uncertainty** — `radius_cm`, a radius that held 90 % of the validation set's errors
//!   (set by `drape select`, [`super::select`]); `None` until calibrated.
//!
//! Views of the category's other instances make the classes, so the estimator sees every cut
//! and cloth that training saw; the paper's label classifier is unchanged beside it.

use super::Result;
use crate::dataset::surface::{Extent, Layer, Surface};
use crate::error::Error;
use classifier::{LinearSvm, LinearSvmConfig, label_pruning_trace};
use cloth_sim::Garment;
use matrix::MatrixView;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Most hypotheses an answer lists.
pub const HYPOTHESES: usize = 3;

/// The estimator's hyperparameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PointConfig {
    /// Train the estimator at all.
    pub enabled: bool,
    /// Spacing of the estimator's sites along the cloth, metres (its classes).
    pub site_spacing_m: f64,
    /// The per-category site SVMs.
    pub svm: LinearSvmConfig,
    /// Algorithm 1's stopping threshold on the mean shift, metres.
    pub xi: f64,
    /// Radius (cm) that held 90 % of the validation errors (`drape select` sets it).
    pub radius_cm: Option<f64>,
}

impl Default for PointConfig {
    fn default() -> Self {
        PointConfig {
            enabled: true,
            site_spacing_m: crate::dataset::variation::DEFAULT_SITE_SPACING_M,
            svm: LinearSvmConfig::default(),
            xi: 0.01,
            radius_cm: None,
        }
    }
}

impl PointConfig {
    pub fn validate(&self) -> Result<()> {
        let (lo, hi) = crate::dataset::surface::SITE_SPACING_M;
        if !(lo..=hi).contains(&self.site_spacing_m) {
            return Err(Error::invalid(
                "point.site_spacing_m",
                self.site_spacing_m,
                format!("in [{lo}, {hi}] m"),
            ));
        }
        if !(self.xi >= 0.0 && self.xi.is_finite()) {
            return Err(Error::invalid("point.xi", self.xi, "finite and ≥ 0"));
        }
        if let Some(r) = self.radius_cm
            && !(r > 0.0 && r.is_finite())
        {
            return Err(Error::invalid("point.radius_cm", r, "finite and > 0"));
        }
        Ok(())
    }
}

/// One category's sites and their classifier.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CategorySites {
    /// The model's garment of this category (its flat extent: the answer's frame).
    pub extent: Extent,
    /// Site `s` (1-based) at `sites[s − 1]`, flat coordinates in the folded quarter.
    pub sites: Vec<[f64; 3]>,
    /// The folded quarter's vertices of the model's garment (the answers snap to them) and
    /// their vertex ids on its mesh.
    pub quarter: Vec<[f64; 3]>,
    pub quarter_ids: Vec<u32>,
    /// The panel of each quarter vertex (an index into `panels`; `u16::MAX`: none known).
    pub quarter_panel: Vec<u16>,
    pub panels: Vec<String>,
    svm: SiteModel,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum SiteModel {
    /// Every training view of the category had this site (or the category had none).
    Constant(u32),
    Svm(LinearSvm),
}

/// The estimator: per category id, its sites and classifier.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointEstimator {
    pub config: PointConfig,
    pub categories: Vec<CategorySites>,
    /// The size and mesh edge length of the model's garments: the answers' frame is theirs
    /// (`drape garments --export DIR --size SIZE --edge-length EDGE`).
    pub size: cloth_sim::Size,
    pub edge_length: f32,
}

/// One point of the garment an answer names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hypothesis {
    /// Flat-garment coordinates, metres, in the model garment's frame (folded quarter).
    pub flat_xyz: [f64; 3],
    /// Its vertex on the model garment's mesh.
    pub vertex: u32,
    /// Share of the grasp's views that named it (the kept share for the first hypothesis).
    pub share: f64,
}

/// The estimator's answer for one grasp.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointEstimate {
    /// Flat-garment coordinates, metres, in the model garment's frame (`drape garments
    /// --export` at the model's size and edge length), folded into the quarter x ≥ 0 on the
    /// front layer: the grasp is here or at one of its symmetric images.
    pub flat_xyz: [f64; 3],
    /// Its vertex on the model garment's mesh.
    pub vertex: u32,
    pub layer: Layer,
    /// The sewing-pattern panel it lies on (built-in garments).
    pub panel: Option<String>,
    /// A radius (cm, along the cloth) that held 90 % of the validation errors.
    pub radius_cm: Option<f64>,
    /// The answer first, then up to [`HYPOTHESES`] − 1 alternatives.
    pub hypotheses: Vec<Hypothesis>,
    /// The sites (1-based) Algorithm 1 kept.
    pub kept_sites: Vec<u32>,
}

/// The site nearest flat point `p` (already folded), 1-based.
pub(crate) fn nearest_site(sites: &[[f64; 3]], p: [f64; 3]) -> u32 {
    let d2 = |q: &[f64; 3]| (0..3).map(|k| (q[k] - p[k]).powi(2)).sum::<f64>();
    (0..sites.len())
        .min_by(|&a, &b| d2(&sites[a]).total_cmp(&d2(&sites[b])).then(a.cmp(&b)))
        .map(|i| i as u32 + 1)
        .unwrap_or(1)
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

impl CategorySites {
    /// The sites and snap targets of garment `g` at `spacing_m` (no classifier yet).
    pub fn of(
        g: &Garment,
        spacing_m: f64,
        panel_of: impl Fn([f64; 3]) -> Option<String>,
    ) -> Result<Self> {
        let s = Surface::new(g)?;
        let extent = s.extent;
        let sites: Vec<[f64; 3]> = s
            .sites(spacing_m)?
            .into_iter()
            .map(|v| s.point(v))
            .collect();
        let (mut quarter, mut quarter_ids, mut quarter_panel) =
            (Vec::new(), Vec::new(), Vec::new());
        let mut panels: Vec<String> = Vec::new();
        for v in 0..s.vertex_count() as u32 {
            let p = s.point(v);
            if extent.fold(p) != p {
                continue;
            }
            quarter.push(p);
            quarter_ids.push(v);
            quarter_panel.push(match panel_of(p) {
                Some(name) => match panels.iter().position(|n| *n == name) {
                    Some(i) => i as u16,
                    None => {
                        panels.push(name);
                        (panels.len() - 1) as u16
                    }
                },
                None => u16::MAX,
            });
        }
        Ok(CategorySites {
            extent,
            sites,
            quarter,
            quarter_ids,
            quarter_panel,
            panels,
            svm: SiteModel::Constant(1),
        })
    }

    /// The site class of a grasp at relative place `unit` of its own garment
    /// ([`Extent::to_unit`]).
    pub fn site_of_unit(&self, unit: [f64; 3]) -> u32 {
        let p = self.extent.fold(self.extent.from_unit(unit));
        nearest_site(&self.sites, p)
    }

    /// The quarter vertex nearest `p` (index into `quarter`).
    fn snap(&self, p: [f64; 3]) -> usize {
        (0..self.quarter.len())
            .min_by(|&a, &b| {
                dist(self.quarter[a], p)
                    .total_cmp(&dist(self.quarter[b], p))
                    .then(a.cmp(&b))
            })
            .unwrap_or(0)
    }

    fn hypothesis(&self, p: [f64; 3], share: f64) -> Hypothesis {
        let q = self.snap(p);
        Hypothesis {
            flat_xyz: self.quarter.get(q).copied().unwrap_or(p),
            vertex: self.quarter_ids.get(q).copied().unwrap_or(0),
            share,
        }
    }

    /// The answer from the views' predicted sites (module docs).
    fn estimate(&self, predicted: &[u32], cfg: &PointConfig) -> Result<PointEstimate> {
        let trace = label_pruning_trace(predicted, &self.sites, cfg.xi)?;
        let m = predicted.len().max(1) as f64;
        let first = self.hypothesis(trace.center, trace.kept.len() as f64 / m);
        let mut counts: Vec<(u32, usize)> = Vec::new();
        for &s in predicted {
            match counts.iter_mut().find(|c| c.0 == s) {
                Some(c) => c.1 += 1,
                None => counts.push((s, 1)),
            }
        }
        counts.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        let mut hypotheses = vec![first.clone()];
        for (s, n) in counts {
            let p = self.sites[s as usize - 1];
            if hypotheses.len() < HYPOTHESES
                && hypotheses
                    .iter()
                    .all(|h| dist(h.flat_xyz, p) > cfg.site_spacing_m)
            {
                hypotheses.push(self.hypothesis(p, n as f64 / m));
            }
        }
        let q = self.snap(trace.center);
        Ok(PointEstimate {
            flat_xyz: first.flat_xyz,
            vertex: first.vertex,
            layer: self.extent.layer(first.flat_xyz),
            panel: self
                .quarter_panel
                .get(q)
                .and_then(|&i| self.panels.get(i as usize).cloned()),
            radius_cm: cfg.radius_cm,
            hypotheses,
            kept_sites: trace.kept,
        })
    }
}

impl PointEstimator {
    /// Fits the site SVMs. `x`: the training views' features; `category[i]`, `site[i]`: view
    /// i's category id and site class (1-based; 0 = no known grasp point, left out);
    /// `categories[c]`: category c's sites ([`CategorySites::of`]).
    pub fn fit(
        config: PointConfig,
        mut categories: Vec<CategorySites>,
        x: MatrixView<'_>,
        category: &[u32],
        site: &[u32],
    ) -> Result<Self> {
        config.validate()?;
        let (n, d) = (x.rows(), x.cols());
        if category.len() != n || site.len() != n {
            return Err(Error::invalid(
                "point estimator training",
                format!(
                    "{n} views, {} categories, {} sites",
                    category.len(),
                    site.len()
                ),
                "one category and one site per view",
            ));
        }
        let models: Vec<Result<SiteModel>> = (0..categories.len() as u32)
            .into_par_iter()
            .map(|c| {
                let rows: Vec<usize> = (0..n)
                    .filter(|&i| category[i] == c && site[i] > 0)
                    .collect();
                let yc: Vec<u32> = rows.iter().map(|&i| site[i]).collect();
                if yc.is_empty() || yc.iter().all(|&s| s == yc[0]) {
                    return Ok(SiteModel::Constant(yc.first().copied().unwrap_or(1)));
                }
                let xc: Vec<f32> = rows
                    .iter()
                    .flat_map(|&i| x.row(i).iter().copied())
                    .collect();
                let mut svm = LinearSvm::new(config.svm.clone());
                svm.fit(MatrixView::with_shape(&xc, rows.len(), d)?, &yc)?;
                Ok(SiteModel::Svm(svm))
            })
            .collect();
        for (c, m) in categories.iter_mut().zip(models) {
            c.svm = m?;
        }
        Ok(PointEstimator {
            config,
            categories,
            size: cloth_sim::Size::M,
            edge_length: cloth_sim::garment::DEFAULT_EDGE_LENGTH,
        })
    }

    /// The answer for one grasp of category `category` from its views' features.
    pub fn estimate(&self, category: u32, x: MatrixView<'_>) -> Result<PointEstimate> {
        let c = self.categories.get(category as usize).ok_or_else(|| {
            Error::invalid(
                "category",
                category,
                format!("below {} categories", self.categories.len()),
            )
        })?;
        let predicted = match &c.svm {
            SiteModel::Constant(s) => vec![*s; x.rows().max(1)],
            SiteModel::Svm(svm) => svm.predict(x)?,
        };
        c.estimate(&predicted, &self.config)
    }

    /// The answers' frame, in words.
    pub fn frame(&self) -> String {
        format!(
            "the flat garment of the model's template at size {} and edge length {} m, as `drape garments --export DIR --size {} --edge-length {}` writes it (metres; x across from the centre line, y up from the hem, front layer at z > 0), folded into the quarter x ≥ 0 on the front layer",
            self.size.name(),
            self.edge_length,
            self.size.name(),
            self.edge_length
        )
    }

    /// Checks the tables agree with each other (a model file's claim).
    pub fn check(&self, n_categories: usize) -> Result<()> {
        let bad = |what: String| Error::invalid("point estimator", what, "consistent site tables");
        if self.categories.len() != n_categories {
            return Err(bad(format!(
                "{} categories for {n_categories} garments",
                self.categories.len()
            )));
        }
        for (i, c) in self.categories.iter().enumerate() {
            let n = c.quarter.len();
            if c.sites.is_empty()
                || n == 0
                || c.quarter_ids.len() != n
                || c.quarter_panel.len() != n
            {
                return Err(bad(format!("category {i}: empty or mismatched tables")));
            }
            if c.quarter_panel
                .iter()
                .any(|&p| p != u16::MAX && p as usize >= c.panels.len())
            {
                return Err(bad(format!("category {i}: a panel index out of range")));
            }
            let k = c.sites.len() as u32;
            if let SiteModel::Constant(s) = c.svm
                && (s == 0 || s > k)
            {
                return Err(bad(format!("category {i}: site {s} of {k}")));
            }
        }
        self.config.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sites() -> CategorySites {
        let g = cloth_sim::garment::template("shorts", cloth_sim::Size::M, 0.03).unwrap();
        CategorySites::of(&g, 0.08, |_| None).unwrap()
    }

    #[test]
    fn a_unanimous_grasp_answers_its_site() {
        let c = sites();
        let cfg = PointConfig::default();
        for s in [1u32, 3, c.sites.len() as u32] {
            let e = c.estimate(&[s; 10], &cfg).unwrap();
            assert!(dist(e.flat_xyz, c.sites[s as usize - 1]) < 1e-9, "site {s}");
            // Algorithm 1 prunes a share of the views on its first pass, whatever they say.
            assert!(!e.kept_sites.is_empty() && e.kept_sites.iter().all(|&k| k == s));
            assert_eq!(e.hypotheses.len(), 1);
            let share = e.kept_sites.len() as f64 / 10.0;
            assert!((e.hypotheses[0].share - share).abs() < 1e-12);
        }
    }

    #[test]
    fn an_outlier_view_is_pruned_and_offered_as_a_second_guess() {
        let c = sites();
        let cfg = PointConfig::default();
        // Two sites far apart: nine views name the first, one names the far one.
        let far = (2..=c.sites.len() as u32)
            .max_by(|&a, &b| {
                dist(c.sites[0], c.sites[a as usize - 1])
                    .total_cmp(&dist(c.sites[0], c.sites[b as usize - 1]))
            })
            .unwrap();
        let mut views = vec![1u32; 9];
        views.push(far);
        let e = c.estimate(&views, &cfg).unwrap();
        assert!(dist(e.flat_xyz, c.sites[0]) < 1e-9);
        assert_eq!(e.hypotheses.len(), 2);
        assert!(dist(e.hypotheses[1].flat_xyz, c.sites[far as usize - 1]) < 1e-9);
        assert!((e.hypotheses[1].share - 0.1).abs() < 1e-12);
    }

    #[test]
    fn the_site_of_a_place_is_the_nearest_after_folding() {
        let c = sites();
        for (i, s) in c.sites.iter().enumerate() {
            let unit = c.extent.to_unit(*s);
            assert_eq!(c.site_of_unit(unit), i as u32 + 1);
            // The mirror image and the other layer's point name the same site.
            let mirror = c.extent.to_unit([-s[0], s[1], -s[2]]);
            assert_eq!(c.site_of_unit(mirror), i as u32 + 1);
        }
    }
}
