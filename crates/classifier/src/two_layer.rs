//! The two-layer classifier of Fig. 5 (Section IV-D).
//!
//! Layer 1: one RBF SVM over garment categories. Every depth image of a grasp votes;
//! the most voted category is accepted only if it is unique and its share of the votes
//! reaches `vote_threshold` (paper: 60 %), else the grasp is "undecided — regrasp".
//! Layer 2: per category, one linear SVM over its grasp point labels; each image
//! predicts a label and Algorithm 1 ([`crate::pruning`]) reduces them to one, with the
//! category's geometry table.

use std::borrow::Cow;
use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::linear::LinearSvm;
use crate::linear_config::LinearSvmConfig;
use crate::pruning::label_pruning_trace;
use crate::rbf::{RbfSvm, RbfSvmConfig};
use matrix::MatrixView;

/// Which part of each image's feature vector layer 1 sees.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Layer1Features {
    /// The full vector (e.g. the pooled pyramid, as layer 2).
    Same,
    /// Columns `start..start + len` (e.g. the 1×1 pyramid level `0..k`, a max-pooled
    /// codeword histogram of the whole crop).
    Columns { start: usize, len: usize },
}

/// Configuration of both layers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TwoLayerConfig {
    /// Layer-1 (category) RBF SVM.
    pub layer1: RbfSvmConfig,
    /// Layer-2 (grasp point label) linear SVMs.
    pub layer2: LinearSvmConfig,
    /// Minimum vote share of the winning category, in (0, 1] (paper: 0.6).
    pub vote_threshold: f64,
    /// Algorithm 1's stopping threshold ξ on the mean shift, in geometry-table units.
    pub xi: f64,
    /// Layer-1 input.
    pub layer1_features: Layer1Features,
}

impl Default for TwoLayerConfig {
    fn default() -> Self {
        TwoLayerConfig {
            layer1: RbfSvmConfig::default(),
            layer2: LinearSvmConfig::default(),
            vote_threshold: 0.6,
            xi: 0.01,
            layer1_features: Layer1Features::Same,
        }
    }
}

impl TwoLayerConfig {
    /// Checks every field (the pipeline checks a configuration file with it before training).
    pub fn validate(&self) -> Result<()> {
        if !(self.vote_threshold > 0.0 && self.vote_threshold <= 1.0) {
            return Err(Error::invalid(
                "vote_threshold",
                self.vote_threshold,
                "in (0, 1]",
            ));
        }
        if !(self.xi >= 0.0 && self.xi.is_finite()) {
            return Err(Error::invalid("xi", self.xi, "finite and ≥ 0"));
        }
        self.layer1.validate()?;
        self.layer2.validate()
    }
}

/// Outcome of layer-1 voting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vote {
    /// The accepted category, `None` = undecided (regrasp).
    pub winner: Option<u32>,
    /// Share of the most voted category (of the lowest id among tied ones).
    pub share: f64,
    /// `(category, votes)` sorted by category id.
    pub counts: Vec<(u32, usize)>,
}

/// Majority vote with a share threshold: accepted iff the top category is unique and
/// `votes / m ≥ threshold` (compared exactly in integers up to 1e-12 of slack for
/// thresholds like 0.6 that binary floating point cannot represent).
pub fn vote(predictions: &[u32], threshold: f64) -> Result<Vote> {
    if predictions.is_empty() {
        return Err(Error::Empty {
            what: "grasp image group",
        });
    }
    if !(threshold > 0.0 && threshold <= 1.0) {
        return Err(Error::invalid("vote_threshold", threshold, "in (0, 1]"));
    }
    let mut counts: Vec<(u32, usize)> = Vec::new();
    let mut sorted = predictions.to_vec();
    sorted.sort_unstable();
    for c in sorted {
        match counts.last_mut() {
            Some((k, n)) if *k == c => *n += 1,
            _ => counts.push((c, 1)),
        }
    }
    let top = counts.iter().map(|c| c.1).max().unwrap();
    let leaders: Vec<u32> = counts.iter().filter(|c| c.1 == top).map(|c| c.0).collect();
    let m = predictions.len() as f64;
    let share = top as f64 / m;
    let reaches = top as f64 >= threshold * m - 1e-12 * m;
    let winner = if leaders.len() == 1 && reaches {
        Some(leaders[0])
    } else {
        None
    };
    Ok(Vote {
        winner,
        share,
        counts,
    })
}

/// The answer for one grasp (a group of depth images).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// Garment category, `None` = undecided — regrasp.
    pub category: Option<u32>,
    /// Vote share of the leading category.
    pub vote_share: f64,
    /// Grasp point label (1-based) after Algorithm 1; `None` when undecided.
    pub label: Option<u32>,
    /// Layer-1 category predicted by each image.
    pub image_categories: Vec<u32>,
    /// Layer-2 label predicted by each image (empty when undecided).
    pub image_labels: Vec<u32>,
    /// Algorithm 1's final mean `c₂` of the kept labels' coordinates (the geometry table's
    /// frame): a grasp point estimate between the labels, beyond the paper (which returns the
    /// label nearest it). `None` when undecided.
    pub center: Option<[f64; 3]>,
    /// The predicted labels Algorithm 1 kept (their mean is `center`; empty when undecided).
    pub kept_labels: Vec<u32>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum Layer2 {
    /// Every training image of the category had this label.
    Constant(u32),
    Svm(LinearSvm),
}

/// Two-layer category / grasp point classifier.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TwoLayerClassifier {
    /// Configuration.
    pub config: TwoLayerConfig,
    n_features: usize,
    layer1: Option<RbfSvm>,
    /// `(category id, model)`, sorted by id.
    layer2: Vec<(u32, Layer2)>,
    geometry: Vec<Vec<[f64; 3]>>,
}

impl TwoLayerClassifier {
    /// Unfitted classifier.
    pub fn new(config: TwoLayerConfig) -> Self {
        TwoLayerClassifier {
            config,
            n_features: 0,
            layer1: None,
            layer2: Vec::new(),
            geometry: Vec::new(),
        }
    }

    /// Layer 1's input: `x` itself, or the configured columns of each row copied out.
    fn layer1_view<'x>(&self, x: MatrixView<'x>) -> Result<(Cow<'x, [f32]>, usize)> {
        let d = x.cols();
        match self.config.layer1_features {
            Layer1Features::Same => Ok((Cow::Borrowed(x.as_slice()), d)),
            Layer1Features::Columns { start, len } => {
                if len == 0 || start + len > d {
                    return Err(Error::invalid(
                        "layer1_features",
                        format!("columns {start}..{} of d = {d}", start + len),
                        "a non-empty column range inside the feature vector",
                    ));
                }
                Ok((
                    x.iter_rows()
                        .flat_map(|r| r[start..start + len].iter().copied())
                        .collect(),
                    len,
                ))
            }
        }
    }

    /// Trains both layers. `x`: n × d image features (row i is image i); `category[i]`:
    /// garment category id of image i; `label[i]`: its grasp point label (1-based; 0 = the
    /// image trains layer 1 only — a grasp away from every label);
    /// `geometry[c]`: the 3-D coordinates of category `c`'s labels (`geometry[c][l − 1]` for
    /// label `l`).
    pub fn fit(
        &mut self,
        x: MatrixView<'_>,
        category: &[u32],
        label: &[u32],
        geometry: Vec<Vec<[f64; 3]>>,
    ) -> Result<()> {
        self.config.validate()?;
        let (n, d) = (x.rows(), x.cols());
        if label.len() != n {
            return Err(Error::DimensionMismatch {
                what: "grasp point labels vs. images",
                expected: n,
                got: label.len(),
            });
        }
        if category.len() != n {
            return Err(Error::DimensionMismatch {
                what: "categories vs. images",
                expected: n,
                got: category.len(),
            });
        }
        for (i, (&c, &l)) in category.iter().zip(label).enumerate() {
            let g = geometry.get(c as usize).ok_or_else(|| Error::Category {
                category: c,
                reason: format!(
                    "image {i}: no geometry table (geometry has {} categories)",
                    geometry.len()
                ),
            })?;
            if l as usize > g.len() {
                return Err(Error::UnknownLabel {
                    label: l,
                    n_labels: g.len(),
                });
            }
        }
        let (x1, d1) = self.layer1_view(x)?;
        let mut layer1 = RbfSvm::new(self.config.layer1.clone());
        layer1.fit(MatrixView::with_shape(&x1, n, d1)?, category)?;
        let mut cats: Vec<u32> = category.to_vec();
        cats.sort_unstable();
        cats.dedup();
        let cfg2 = &self.config.layer2;
        let layer2: Vec<Result<(u32, Layer2)>> = cats
            .par_iter()
            .map(|&c| {
                let rows: Vec<usize> = (0..n)
                    .filter(|&i| category[i] == c && label[i] > 0)
                    .collect();
                if rows.is_empty() {
                    return Err(Error::Category {
                        category: c,
                        reason: "no image with a grasp point label (label 0 = none) for layer 2"
                            .into(),
                    });
                }
                let xc: Vec<f32> = rows
                    .iter()
                    .flat_map(|&i| x.row(i).iter().copied())
                    .collect();
                let yc: Vec<u32> = rows.iter().map(|&i| label[i]).collect();
                if yc.iter().all(|&l| l == yc[0]) {
                    return Ok((c, Layer2::Constant(yc[0])));
                }
                let mut svm = LinearSvm::new(cfg2.clone());
                svm.fit(MatrixView::with_shape(&xc, rows.len(), d)?, &yc)?;
                Ok((c, Layer2::Svm(svm)))
            })
            .collect();
        self.layer2 = layer2.into_iter().collect::<Result<_>>()?;
        self.layer1 = Some(layer1);
        self.geometry = geometry;
        self.n_features = d;
        Ok(())
    }

    /// Classifies one grasp from its `m` depth images' features (m × d).
    pub fn predict_group(&self, x: MatrixView<'_>) -> Result<Decision> {
        let layer1 = self.layer1.as_ref().ok_or(Error::NotFitted)?;
        let d = x.cols();
        if d != self.n_features {
            return Err(Error::DimensionMismatch {
                what: "features per image vs. trained classifier",
                expected: self.n_features,
                got: d,
            });
        }
        let (x1, d1) = self.layer1_view(x)?;
        let image_categories = layer1.predict(MatrixView::with_shape(&x1, x.rows(), d1)?)?;
        let v = vote(&image_categories, self.config.vote_threshold)?;
        let Some(cat) = v.winner else {
            return Ok(Decision {
                category: None,
                vote_share: v.share,
                label: None,
                image_categories,
                image_labels: Vec::new(),
                center: None,
                kept_labels: Vec::new(),
            });
        };
        let idx = self
            .layer2
            .binary_search_by_key(&cat, |e| e.0)
            .map_err(|_| Error::Category {
                category: cat,
                reason: "no layer-2 model".into(),
            })?;
        let image_labels = match &self.layer2[idx].1 {
            Layer2::Constant(l) => vec![*l; image_categories.len()],
            Layer2::Svm(svm) => svm.predict(x)?,
        };
        let trace =
            label_pruning_trace(&image_labels, &self.geometry[cat as usize], self.config.xi)?;
        Ok(Decision {
            category: Some(cat),
            vote_share: v.share,
            label: Some(trace.label),
            image_categories,
            image_labels,
            center: Some(trace.center),
            kept_labels: trace.kept,
        })
    }

    /// Feature count of the images it was trained on.
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// Geometry table of each category (`geometry()[c][l − 1]` for label `l`).
    pub fn geometry(&self) -> &[Vec<[f64; 3]>] {
        &self.geometry
    }

    /// Categories with a layer-2 model, in stored order.
    pub(crate) fn layer2_ids(&self) -> Vec<u32> {
        self.layer2.iter().map(|e| e.0).collect()
    }

    /// Layer 2 of a category: its SVM, or `Err(label)` when every training image had one label.
    pub(crate) fn layer2_of(&self, category: u32) -> Option<std::result::Result<&LinearSvm, u32>> {
        let i = self.layer2.binary_search_by_key(&category, |e| e.0).ok()?;
        Some(match &self.layer2[i].1 {
            Layer2::Svm(s) => Ok(s),
            Layer2::Constant(l) => Err(*l),
        })
    }

    /// Layer-1 model (for inspection).
    pub fn layer1(&self) -> Option<&RbfSvm> {
        self.layer1.as_ref()
    }

    /// Layer-2 linear SVM of a category (`None` if unknown or single-label).
    pub fn layer2(&self, category: u32) -> Option<&LinearSvm> {
        self.layer2
            .binary_search_by_key(&category, |e| e.0)
            .ok()
            .and_then(|i| match &self.layer2[i].1 {
                Layer2::Svm(s) => Some(s),
                Layer2::Constant(_) => None,
            })
    }

    /// Writes the trained classifier to one versioned file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        if self.layer1.is_none() {
            return Err(Error::NotFitted);
        }
        crate::persist::save(path.as_ref(), "two_layer_classifier", self)
    }

    /// Reads a classifier written by [`TwoLayerClassifier::save`], refusing one whose
    /// tables contradict each other ([`TwoLayerClassifier::check_fitted`]).
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let c: Self = crate::persist::load(path.as_ref(), "two_layer_classifier")?;
        c.check_fitted()?;
        Ok(c)
    }
}

impl LinearSvm {
    /// Writes the model to one versioned file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::persist::save(path.as_ref(), "linear_svm", self)
    }
    /// Reads a model written by [`LinearSvm::save`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let s: Self = crate::persist::load(path.as_ref(), "linear_svm")?;
        // A fitted model must be coherent; an unfitted one has nothing to check.
        if s.model().is_some() {
            s.check_fitted()?;
        }
        Ok(s)
    }
}

impl RbfSvm {
    /// Writes the model to one versioned file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::persist::save(path.as_ref(), "rbf_svm", self)
    }
    /// Reads a model written by [`RbfSvm::save`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let s: Self = crate::persist::load(path.as_ref(), "rbf_svm")?;
        // A fitted model must be coherent; an unfitted one has nothing to check.
        if s.model().is_some() {
            s.check_fitted()?;
        }
        Ok(s)
    }
}
