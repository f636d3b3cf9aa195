//! The paper's evaluation protocols (§V), as pure functions over predictions and a driver.
//!
//! **Rank (Table I).** Held-out label `h` of a garment whose labels in the dataset are `L`; the remaining labels
//! `R = L \ {h}` are ordered by their flat-garment Euclidean distance to `h`. The rank of a
//! prediction `p ∈ R` is `1 + |{r ∈ R : d(r, h) < d(p, h)}|`: 1 = the nearest remaining label,
//! and labels at equal distance share the best rank among them. Per held-out label the views'
//! predictions are reduced to one label by Algorithm 1 (the two-layer classifier's output),
//! its final lookup restricted to the remaining labels,
//! and the per-view mean rank is reported beside it.
//!
//! **Category accuracy (Table II).** Every test grasp (all views of one shard) votes with layer
//! 1; a grasp whose winning share is below the threshold is discarded (regrasp). Accuracy is the
//! fraction of decided grasps whose category is right; the discard rate the fraction of all
//! grasps discarded.
//!
//! **Distance (Table III, Fig. 7).** For a grasp whose category is right, the distance between
//! the predicted and the true label on the flat garment (cm). Fig. 7's curve at tolerance `t` is
//! the fraction of a garment's test grasps recognised within `t` cm; discarded and
//! mis-categorised grasps count as not recognised at any tolerance.
//!
//! **Distance from the true grasp point.** Where the test set records where each grasp was
//! (drape's grasp truth, a `truth.json`), a grasp is scored from that point on the test
//! garment itself — its cut, size and proportions — to each estimate: the predicted label's
//! point, Algorithm 1's continuous mean, the grasp point estimator's point. The headline
//! distance is **geodesic** (along the cloth, both layers joined at the seams as sewn, to the
//! estimate's nearest symmetric image; [`crate::dataset::surface`]), since a regrasp travels the cloth;
//! the flat-plane distance of the paper is kept beside it.

use super::PipelineConfig;
use super::model::{GarmentInfo, Model};
use super::point::{PointEstimate, PointEstimator};
use super::train::{FeatureSet, fit_classifier};
use crate::dataset::surface::{Extent, Surface, SurfaceCache};
use crate::dataset::variation::{GraspTruth, symmetric_distance};
use crate::error::Result;
use crate::progress::Progress;
use classifier::{LinearSvm, TwoLayerClassifier, label_pruning};
use rayon::prelude::*;
use serde::Serialize;

/// Rank of `predicted` among the `labels` (the garment's labels in the dataset) other than
/// `held_out`, by flat-garment distance to `held_out`.
pub fn rank_among_remaining(
    g: &GarmentInfo,
    labels: &[u32],
    held_out: u32,
    predicted: u32,
) -> usize {
    let dp = g.distance_cm(predicted, held_out);
    1 + labels
        .iter()
        .filter(|&&r| r != held_out && g.distance_cm(r, held_out) < dp)
        .count()
}

/// Fraction of entries with a distance ≤ each threshold (`None` = never recognised).
pub fn cumulative_within(distances: &[Option<f64>], thresholds: &[f64]) -> Vec<f64> {
    let n = distances.len().max(1) as f64;
    thresholds
        .iter()
        .map(|&t| {
            distances
                .iter()
                .filter(|d| d.is_some_and(|d| d <= t + 1e-9))
                .count() as f64
                / n
        })
        .collect()
}

/// `(accuracy among decided, discard rate, decided, total)` from `(true, predicted)` pairs.
pub fn category_accuracy(pairs: &[(u32, Option<u32>)]) -> (f64, f64, usize, usize) {
    let decided: Vec<_> = pairs
        .iter()
        .filter_map(|&(t, p)| p.map(|p| (t, p)))
        .collect();
    let correct = decided.iter().filter(|(t, p)| t == p).count();
    let acc = if decided.is_empty() {
        f64::NAN
    } else {
        correct as f64 / decided.len() as f64
    };
    let discard = if pairs.is_empty() {
        f64::NAN
    } else {
        1.0 - decided.len() as f64 / pairs.len() as f64
    };
    (acc, discard, decided.len(), pairs.len())
}

/// `n × (n + 1)` counts: rows = true class, columns = predicted class, the last = undecided.
pub fn confusion(pairs: &[(u32, Option<u32>)], n: usize) -> Vec<Vec<usize>> {
    let mut m = vec![vec![0; n + 1]; n];
    for &(t, p) in pairs {
        m[t as usize][p.map(|p| p as usize).unwrap_or(n)] += 1;
    }
    m
}

/// Height-group sets of Table I.
pub fn table1_groups() -> Vec<(String, Vec<u8>)> {
    let mut g: Vec<(String, Vec<u8>)> = (1..=5).map(|i| (format!("Group {i}"), vec![i])).collect();
    g.push(("Group 2, 3, 4".into(), vec![2, 3, 4]));
    g.push(("All".into(), vec![1, 2, 3, 4, 5]));
    g
}

/// Training sets of Table II and Fig. 7.
pub fn table2_groups() -> Vec<(String, Vec<u8>)> {
    vec![
        ("Group 3".into(), vec![3]),
        ("Group 2, 3, 4".into(), vec![2, 3, 4]),
        ("All".into(), vec![1, 2, 3, 4, 5]),
    ]
}

/// One held-out label of Table I.
#[derive(Clone, Debug, Serialize)]
pub struct LoloTrial {
    pub held_out: u32,
    /// Algorithm 1's label from the held-out views' predictions.
    pub predicted: u32,
    pub rank: usize,
    pub mean_view_rank: f64,
    pub views: usize,
}

/// Leave-one-grasp-point-out on one garment's views (`fs` holds only that garment, and only the
/// height groups wanted): layer 2 trained on all labels but one, tested on the held-out views.
pub fn leave_one_label_out(
    fs: &FeatureSet,
    g: &GarmentInfo,
    cfg: &PipelineConfig,
) -> Result<Vec<LoloTrial>> {
    let mut labels: Vec<u32> = fs.meta.iter().map(|m| m.label).collect();
    labels.sort_unstable();
    labels.dedup();
    if labels.len() < 3 {
        // Training on one remaining label has no rank to score.
        return Ok(Vec::new());
    }
    let trials: Vec<Result<Option<LoloTrial>>> = labels
        .par_iter()
        .map(|&h| {
            let train = fs.filter(|m| m.label != h);
            let test = fs.filter(|m| m.label == h);
            if test.is_empty() {
                return Ok(None);
            }
            let y: Vec<u32> = train.meta.iter().map(|m| m.label).collect();
            let mut svm = LinearSvm::new(classifier::LinearSvmConfig {
                seed: cfg.seed,
                ..cfg.classifier.layer2.clone()
            });
            svm.fit(train.matrix()?, &y)?;
            let pred = svm.predict(test.matrix()?)?;
            // Algorithm 1's final nearest-label lookup runs over the trained labels only (the
            // held-out label and labels absent from the dataset are moved out of reach), so
            // the output is a remaining label and has a rank.
            let table: Vec<[f64; 3]> = g
                .flat
                .iter()
                .enumerate()
                .map(|(i, &p)| {
                    let l = i as u32 + 1;
                    if l != h && labels.binary_search(&l).is_ok() {
                        p
                    } else {
                        [1e6; 3]
                    }
                })
                .collect();
            let predicted = label_pruning(&pred, &table, cfg.classifier.xi)?;
            let mean_view_rank = pred
                .iter()
                .map(|&p| rank_among_remaining(g, &labels, h, p) as f64)
                .sum::<f64>()
                / pred.len() as f64;
            Ok(Some(LoloTrial {
                held_out: h,
                predicted,
                rank: rank_among_remaining(g, &labels, h, predicted),
                mean_view_rank,
                views: pred.len(),
            }))
        })
        .collect();
    let mut out = Vec::new();
    for t in trials {
        if let Some(t) = t? {
            out.push(t);
        }
    }
    Ok(out)
}

/// One row of Table I for one garment.
#[derive(Clone, Debug, Serialize)]
pub struct Table1Cell {
    pub garment: String,
    pub group: String,
    pub cameras_per_label: f64,
    pub mean_rank: f64,
    pub mean_view_rank: f64,
    pub trials: Vec<LoloTrial>,
}

/// Table I over every garment and height-group set.
pub fn table1(
    fs: &FeatureSet,
    garments: &[GarmentInfo],
    cfg: &PipelineConfig,
) -> Result<Vec<Table1Cell>> {
    let mut out = Vec::new();
    for (c, g) in garments.iter().enumerate() {
        for (name, groups) in table1_groups() {
            let sub = fs.filter(|m| m.category == c as u32 && groups.contains(&m.height_group));
            let trials = leave_one_label_out(&sub, g, cfg)?;
            if trials.is_empty() {
                continue;
            }
            let n = trials.len() as f64;
            out.push(Table1Cell {
                garment: g.name.clone(),
                group: name,
                cameras_per_label: trials.iter().map(|t| t.views as f64).sum::<f64>() / n,
                mean_rank: trials.iter().map(|t| t.rank as f64).sum::<f64>() / n,
                mean_view_rank: trials.iter().map(|t| t.mean_view_rank).sum::<f64>() / n,
                trials,
            });
        }
    }
    Ok(out)
}

/// One test grasp (all views of one test shard).
#[derive(Clone, Debug, Serialize)]
pub struct Trial {
    pub shard: usize,
    pub garment: String,
    pub true_category: u32,
    pub true_label: u32,
    pub category: Option<u32>,
    pub label: Option<u32>,
    pub vote_share: f64,
    pub views: usize,
    /// Flat-garment distance between predicted and true label (cm), when the category is right.
    pub distance_cm: Option<f64>,
    /// Flat-garment distance (cm, to the nearest symmetric image) from the true grasp point to
    /// the predicted label's point on the test garment, when the category is right and the
    /// test set records where the grasp was.
    pub point_distance_cm: Option<f64>,
    /// The same from the continuous estimate instead of the predicted label: the mean of the
    /// labels Algorithm 1 kept, their points taken on the test garment (beyond the paper).
    pub estimate_distance_cm: Option<f64>,
    /// Flat-garment distance (cm, nearest symmetric image) from the true grasp point to the
    /// nearest label of the test garment, when the test set records where the grasp was: no
    /// estimate among the labels (a label's point, or a mean of labels' points near it) comes
    /// much nearer.
    pub nearest_label_cm: Option<f64>,
    /// Geodesic distances (cm, along the test garment's cloth, to the nearest symmetric
    /// image; [`crate::dataset::surface`]) from the true grasp point to the predicted label's point,
    /// to Algorithm 1's continuous mean of the kept labels, and to the grasp point
    /// estimator's point (carried to the test garment by the extents' correspondence), when
    /// the category is right and the test set says on which garment the grasp was.
    pub label_geodesic_cm: Option<f64>,
    pub continuous_geodesic_cm: Option<f64>,
    pub point_geodesic_cm: Option<f64>,
    /// The estimator's point's flat-plane distance (cm, nearest symmetric image), beside.
    pub point_euclidean_cm: Option<f64>,
    /// The estimator's uncertainty radius (cm) for this answer.
    pub point_radius_cm: Option<f64>,
    /// The grasp was at a random point of the garment, not at (or near) a label.
    pub random_grasp: bool,
    /// Whether the test garment's cut, and its cloth, were drawn inside the box of their
    /// families' cubes or from the shell outside it ([`crate::dataset::variation::Region`]), and the
    /// size it would be sold as, where the test set records them.
    pub garment_region: Option<crate::dataset::variation::Region>,
    pub cloth_region: Option<crate::dataset::variation::Region>,
    pub size: Option<cloth_sim::Size>,
    /// Per-view layer-1 predictions.
    pub view_categories: Vec<u32>,
}

impl Trial {
    /// The distance the report scores: from the true grasp point when the test set records
    /// it, else between the labels (the paper's measure); `None` when discarded or
    /// mis-categorised.
    pub fn score_cm(&self) -> Option<f64> {
        self.point_distance_cm.or(self.distance_cm)
    }

    /// The distance the tables score the estimate `e` by: geodesic where the test set says on
    /// which garment the grasp was, else the flat-plane distance ([`Trial::euclidean_of`]).
    pub fn score_of(&self, e: Estimate) -> Option<f64> {
        match e {
            Estimate::Label => self.label_geodesic_cm,
            Estimate::Continuous => self.continuous_geodesic_cm,
            Estimate::Point => self.point_geodesic_cm,
        }
        .or_else(|| self.euclidean_of(e))
    }

    /// The flat-plane distance (cm, nearest symmetric image) of the estimate `e`: the
    /// paper's measure, beside the geodesic one.
    pub fn euclidean_of(&self, e: Estimate) -> Option<f64> {
        match e {
            Estimate::Label => self.score_cm(),
            Estimate::Continuous => self.estimate_distance_cm,
            Estimate::Point => self.point_euclidean_cm,
        }
    }
}

pub use super::Estimate;

/// The model's grasp estimate first, then the others it can make.
pub fn estimates(model: &Model) -> Vec<Estimate> {
    let mut all = vec![model.config.grasp_estimate];
    for e in [Estimate::Point, Estimate::Continuous, Estimate::Label] {
        if !all.contains(&e) && (e != Estimate::Point || model.point.is_some()) {
            all.push(e);
        }
    }
    all
}

/// The mean of the points of `labels` (1-based) in `points` (`None` if any is unknown).
fn mean_point(points: &[[f64; 3]], labels: &[u32]) -> Option<[f64; 3]> {
    if labels.is_empty() {
        return None;
    }
    let mut m = [0.0; 3];
    for &l in labels {
        let p = points.get((l as usize).checked_sub(1)?)?;
        for k in 0..3 {
            m[k] += p[k];
        }
    }
    let n = labels.len() as f64;
    Some(m.map(|c| c / n))
}

/// The distances of one right-category trial from its true grasp point on the test garment
/// ([`crate::dataset::surface`]): `(label, continuous, point)` geodesic, and the point's flat-plane
/// distance.
struct Scored {
    label: Option<f64>,
    continuous: Option<f64>,
    point: Option<f64>,
    point_euclidean: Option<f64>,
}

fn score_on_garment(
    t: Option<&GraspTruth>,
    d: &classifier::Decision,
    point: Option<&(PointEstimate, Extent)>,
    g: &GarmentInfo,
    true_label: u32,
    cache: &SurfaceCache,
) -> Result<Scored> {
    // The estimator's point on the test garment: carried over by the extents where the test
    // garment is known, else taken on the model's garment.
    let on_test = |s: Option<&Surface>| {
        point.map(|(p, model)| match s {
            Some(s) => model.map_to(p.flat_xyz, &s.extent),
            None => p.flat_xyz,
        })
    };
    let Some(t) = t else {
        // No truth: the true label's point on the model's garment stands for the grasp.
        let truth = g.flat.get((true_label as usize).wrapping_sub(1)).copied();
        return Ok(Scored {
            label: None,
            continuous: None,
            point: None,
            point_euclidean: on_test(None)
                .zip(truth)
                .map(|(e, p)| 100.0 * symmetric_distance(p, e)),
        });
    };
    let surface = t.instance.as_ref().map(|i| cache.get(i)).transpose()?;
    let point_euclidean =
        on_test(surface.as_deref()).map(|e| 100.0 * symmetric_distance(t.point, e));
    let Some(s) = surface else {
        return Ok(Scored {
            label: None,
            continuous: None,
            point: None,
            point_euclidean,
        });
    };
    let v = if (t.vertex as usize) < s.vertex_count() {
        t.vertex
    } else {
        s.nearest_vertex(t.point)
    };
    let dist = s.geodesic_from(v);
    let at = |p: Option<[f64; 3]>| p.map(|p| s.nearest_image_cm(&dist, p));
    Ok(Scored {
        label: at(d
            .label
            .and_then(|l| t.label_points.get((l as usize).wrapping_sub(1)).copied())),
        continuous: at(mean_point(&t.label_points, &d.kept_labels)),
        point: at(on_test(Some(&s))),
        point_euclidean,
    })
}

/// Runs the two-layer classifier (and the grasp point estimator, where given) on every test
/// grasp.
pub fn test_trials(
    clf: &TwoLayerClassifier,
    point: Option<&PointEstimator>,
    test: &FeatureSet,
    garments: &[GarmentInfo],
) -> Result<Vec<Trial>> {
    let mut shards: Vec<usize> = test.meta.iter().map(|m| m.shard).collect();
    shards.dedup();
    shards.sort_unstable();
    shards.dedup();
    let cache = SurfaceCache::default();
    shards
        .par_iter()
        .map(|&s| {
            let sub = test.filter(|m| m.shard == s);
            let m = &sub.meta[0];
            let d = clf.predict_group(sub.matrix()?)?;
            let g = &garments[m.category as usize];
            let truth = test.truth.get(s).and_then(Option::as_ref);
            let right = d.category == Some(m.category);
            let estimate = match (point, d.category) {
                (Some(p), Some(c)) if right => Some((
                    p.estimate(c, sub.matrix()?)?,
                    p.categories[c as usize].extent,
                )),
                _ => None,
            };
            let (distance_cm, point_distance_cm) = match d.label {
                Some(l) if right => (
                    Some(g.distance_cm(l, m.label)),
                    truth.and_then(|t| t.distance_to_label_cm(l)),
                ),
                _ => (None, None),
            };
            // The estimate on the test garment where its truth says where the labels were,
            // else on the training garment against the true label's point (Euclidean, as the
            // labels' distances).
            let estimate_distance_cm = if right {
                match truth {
                    Some(t) => mean_point(&t.label_points, &d.kept_labels)
                        .map(|c| 100.0 * crate::dataset::variation::symmetric_distance(t.point, c)),
                    None => {
                        let c = mean_point(&g.flat, &d.kept_labels);
                        let p = g.flat.get((m.label as usize).wrapping_sub(1));
                        c.zip(p).map(|(c, p)| {
                            100.0 * (0..3).map(|k| (c[k] - p[k]).powi(2)).sum::<f64>().sqrt()
                        })
                    }
                }
            } else {
                None
            };
            let sc = if right {
                score_on_garment(truth, &d, estimate.as_ref(), g, m.label, &cache)?
            } else {
                Scored {
                    label: None,
                    continuous: None,
                    point: None,
                    point_euclidean: None,
                }
            };
            Ok(Trial {
                shard: s,
                garment: g.name.clone(),
                true_category: m.category,
                true_label: m.label,
                category: d.category,
                label: d.label,
                vote_share: d.vote_share,
                views: sub.len(),
                distance_cm,
                point_distance_cm,
                estimate_distance_cm,
                nearest_label_cm: truth.and_then(|t| {
                    (1..=t.label_points.len() as u32)
                        .filter_map(|l| t.distance_to_label_cm(l))
                        .min_by(f64::total_cmp)
                }),
                label_geodesic_cm: sc.label,
                continuous_geodesic_cm: sc.continuous,
                point_geodesic_cm: sc.point,
                point_euclidean_cm: sc.point_euclidean,
                point_radius_cm: estimate.as_ref().and_then(|e| e.0.radius_cm),
                random_grasp: truth.is_some_and(|t| t.random),
                garment_region: truth.and_then(|t| t.family.as_ref().map(|f| f.region)),
                cloth_region: truth.and_then(|t| t.cloth.as_ref().map(|c| c.region)),
                size: truth.and_then(|t| t.size),
                view_categories: d.image_categories,
            })
        })
        .collect()
}

/// How many test grasps `drape recognize` would answer "no garment" for (its rule: more than
/// half of a grasp's views unlike every garment training saw, [`super::range`]). On a test set
/// of garments, every one is a false rejection.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Screening {
    pub grasps: usize,
    pub no_garment: usize,
    pub views: usize,
    pub views_unlike: usize,
}

/// [`Screening`] of `test` against `range`; `None` when `test` carries no statistics or the
/// model no range.
pub fn screen(range: &super::range::TrainingRange, test: &FeatureSet) -> Option<Screening> {
    if test.stats.len() != test.len() || test.is_empty() || range.bounds.is_empty() {
        return None;
    }
    let mut per: std::collections::BTreeMap<usize, (usize, usize)> = Default::default();
    for (m, s) in test.meta.iter().zip(&test.stats) {
        let e = per.entry(m.shard).or_default();
        e.0 += 1;
        e.1 += range.check(s).is_some() as usize;
    }
    Some(Screening {
        grasps: per.len(),
        no_garment: per
            .values()
            .filter(|&&(n, u)| super::range::grasp_is_unlike(u, n))
            .count(),
        views: test.len(),
        views_unlike: per.values().map(|(_, u)| u).sum(),
    })
}

/// Results of one training set on the test set.
#[derive(Clone, Debug, Serialize)]
pub struct TestResult {
    pub group: String,
    pub trials: Vec<Trial>,
}

/// Everything the report shows.
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    pub table1: Vec<Table1Cell>,
    pub test: Vec<TestResult>,
    /// Whether the test set is a separate dataset (else the training data itself).
    pub unseen_test_set: bool,
    pub train_views: usize,
    pub test_views: usize,
    /// The "no garment" check on the test grasps ([`super::range`]), where the test set's
    /// object statistics are known.
    pub screening: Option<Screening>,
    pub seconds: f64,
    /// SHA-256 of the test sets' content ([`content_fingerprint`]), where they were files.
    pub test_fingerprint: Option<String>,
}

/// SHA-256 (hex) naming the content of test sets: each drape dataset by its shards' names and
/// the SHA-256s its manifest records (checked whenever a shard is read), each external set by
/// its `truth.json` and its frame files' names and sizes — so a report says which set it
/// scored, and a set scored before is recognised.
pub fn content_fingerprint(dirs: &[std::path::PathBuf]) -> Result<String> {
    let mut text = String::new();
    for d in dirs {
        if super::external::is_external(d) {
            let truth = d.join(super::external::TRUTH_FILE);
            let bytes = std::fs::read(&truth).map_err(|source| crate::Error::Io {
                path: truth.clone(),
                source,
            })?;
            text += &format!(
                "external {}\n",
                crate::dataset::integrity::sha256_hex(&bytes)
            );
            let mut files: Vec<(String, u64)> = walk_sizes(d);
            files.sort();
            for (f, n) in files {
                text += &format!("{f} {n}\n");
            }
        } else {
            let ds = crate::dataset::Dataset::open(d)?;
            for s in &ds.manifest.shards {
                text += &format!("{} {}\n", s.file, s.sha256.as_deref().unwrap_or("-"));
            }
        }
    }
    Ok(crate::dataset::integrity::sha256_hex(text.as_bytes()))
}

/// Relative paths and sizes of the files under `dir` (links not followed).
fn walk_sizes(dir: &std::path::Path) -> Vec<(String, u64)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let Ok(m) = e.metadata() else { continue };
            let p = e.path();
            if m.is_dir() {
                stack.push(p);
            } else if m.is_file() {
                let rel = p.strip_prefix(dir).unwrap_or(&p).display().to_string();
                out.push((rel, m.len()));
            }
        }
    }
    out
}

/// Tables II, III and Fig. 7 of the trained model alone on `test`: no Table I, no classifier
/// retrained on subsets of the training views (the scoring of a validation set, where only
/// the model as trained is being chosen).
pub fn evaluate_model(model: &Model, test: &FeatureSet) -> Result<Evaluation> {
    let t0 = std::time::Instant::now();
    Ok(Evaluation {
        table1: Vec::new(),
        test: vec![TestResult {
            group: "All (as trained)".into(),
            trials: test_trials(
                &model.classifier,
                model.point.as_ref(),
                test,
                &model.garments,
            )?,
        }],
        unseen_test_set: true,
        train_views: model.training.views,
        test_views: test.len(),
        screening: screen(&model.range, test),
        seconds: t0.elapsed().as_secs_f64(),
        test_fingerprint: None,
    })
}

/// Concatenates the feature sets of several test sets into one (their shards renumbered).
pub fn concat(sets: Vec<FeatureSet>) -> FeatureSet {
    let mut out = FeatureSet::default();
    for s in sets {
        let offset = out
            .truth
            .len()
            .max(out.meta.iter().map(|m| m.shard + 1).max().unwrap_or(0));
        let shards = s.meta_shards().max(s.truth.len());
        out.d = s.d;
        out.x.extend_from_slice(&s.x);
        out.meta.extend(s.meta.into_iter().map(|mut m| {
            m.shard += offset;
            m
        }));
        let mut truth = s.truth;
        truth.resize(shards, None);
        out.truth.extend(truth);
        out.stats.extend(s.stats);
        out.skipped += s.skipped;
    }
    out
}

/// Runs every protocol: Table I on `train` (simulated, the model's training data or another
/// simulated set), Table II / III / Fig. 7 on `test`, for the training sets of Table II.
pub fn evaluate(
    model: &Model,
    train: &FeatureSet,
    test: &FeatureSet,
    unseen: bool,
    progress: Progress<'_>,
) -> Result<Evaluation> {
    let t0 = std::time::Instant::now();
    let cfg = &model.config;
    let pb = progress.phase("table I", 0);
    let t1 = table1(train, &model.garments, cfg)?;
    drop(pb);
    let mut results = Vec::new();
    for (name, groups) in table2_groups() {
        let pb = progress.phase("table II", 0);
        pb.message(&name);
        let all = groups.len() == 5 && cfg.train_groups.is_none();
        let clf = if all {
            model.classifier.clone()
        } else {
            let sub = train.filter(|m| groups.contains(&m.height_group));
            let cats: std::collections::BTreeSet<u32> =
                sub.meta.iter().map(|m| m.category).collect();
            if cats.len() < 2 {
                continue;
            }
            fit_classifier(&sub, &model.garments, cfg)?
        };
        // The grasp point estimator is the model's, trained on every group.
        results.push(TestResult {
            group: name,
            trials: test_trials(&clf, model.point.as_ref(), test, &model.garments)?,
        });
        drop(pb);
    }
    Ok(Evaluation {
        table1: t1,
        test: results,
        unseen_test_set: unseen,
        train_views: train.len(),
        test_views: test.len(),
        screening: screen(&model.range, test),
        seconds: t0.elapsed().as_secs_f64(),
        test_fingerprint: None,
    })
}

/// The headline figures of an evaluation, a line each: Table I's best rank per garment, then
/// each Table II group's category accuracy, discard rate and grasps within 15 cm.
pub fn summary(model: &Model, ev: &Evaluation) -> String {
    let mut s = String::new();
    for g in &model.garments {
        let best = ev
            .table1
            .iter()
            .filter(|c| c.garment == g.name)
            .min_by(|a, b| a.mean_rank.total_cmp(&b.mean_rank));
        if let Some(b) = best {
            s += &format!(
                "Table I  {:<8} best rank {:.2} ({})\n",
                g.name, b.mean_rank, b.group
            );
        }
    }
    for r in &ev.test {
        let pairs: Vec<_> = r
            .trials
            .iter()
            .map(|t| (t.true_category, t.category))
            .collect();
        let (a, d, _, _) = category_accuracy(&pairs);
        let within = |e: Estimate| {
            let dist: Vec<Option<f64>> = r.trials.iter().map(|t| t.score_of(e)).collect();
            cumulative_within(&dist, &[15.0])[0]
        };
        let all = estimates(model);
        let others: Vec<String> = all[1..]
            .iter()
            .map(|o| format!("{} {:.1} %", o.name(), 100.0 * within(*o)))
            .collect();
        s += &format!(
            "Table II {:<14} category accuracy {:.1} %, discarded {:.1} %, within 15 cm {:.1} % by the {} estimate ({})\n",
            r.group,
            100.0 * a,
            100.0 * d,
            100.0 * within(all[0]),
            all[0].name(),
            others.join(", ")
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Five labels on a line at 0, 1, 2, 4, 5 cm.
    fn line() -> GarmentInfo {
        let x = [0.0, 1.0, 2.0, 4.0, 5.0];
        let n = x.len();
        GarmentInfo {
            name: "line".into(),
            category: "towel".into(),
            labels: n,
            flat: x.iter().map(|&v| [v / 100.0, 0.0, 0.0]).collect(),
            euclidean_cm: (0..n * n).map(|i| (x[i / n] - x[i % n]).abs()).collect(),
        }
    }

    #[test]
    fn the_estimate_is_the_mean_of_the_kept_labels() {
        let g = line();
        let m = mean_point(&g.flat, &[1, 2, 2, 5]).unwrap();
        // Labels 1, 2, 2, 5 lie at 0, 1, 1, 5 cm.
        assert!((m[0] - 0.0175).abs() < 1e-15 && m[1] == 0.0);
        assert!(mean_point(&g.flat, &[]).is_none());
        assert!(mean_point(&g.flat, &[6]).is_none());
        assert!(mean_point(&g.flat, &[0]).is_none());
    }

    #[test]
    fn rank_one_is_the_nearest_remaining_label() {
        let g = line();
        // Held out label 3 (at 2 cm): remaining by distance 2 (1 cm), 1 (2 cm) and 4 (2 cm), 5 (3 cm).
        let all = [1, 2, 3, 4, 5];
        assert_eq!(rank_among_remaining(&g, &all, 3, 2), 1);
        assert_eq!(rank_among_remaining(&g, &all, 3, 1), 2);
        assert_eq!(
            rank_among_remaining(&g, &all, 3, 4),
            2,
            "equal distances share the best rank"
        );
        assert_eq!(rank_among_remaining(&g, &all, 3, 5), 4);
        // Held out label 1: 2, 3, 4, 5 in order.
        assert_eq!(
            (2..=5)
                .map(|p| rank_among_remaining(&g, &all, 1, p))
                .collect::<Vec<_>>(),
            vec![1, 2, 3, 4]
        );
        // Only the labels of the dataset count: without label 2, label 1 is the nearest to 3.
        assert_eq!(rank_among_remaining(&g, &[1, 3, 4, 5], 3, 1), 1);
    }

    #[test]
    fn cumulative_counts_unrecognised_as_failures() {
        let d = [Some(0.0), Some(3.0), None, Some(10.0)];
        assert_eq!(
            cumulative_within(&d, &[0.0, 2.9, 3.0, 10.0, 100.0]),
            vec![0.25, 0.25, 0.5, 0.75, 0.75]
        );
    }

    #[test]
    fn accuracy_and_discard_rate() {
        let pairs = [
            (0, Some(0)),
            (0, None),
            (1, Some(1)),
            (1, Some(0)),
            (2, None),
        ];
        let (acc, discard, decided, total) = category_accuracy(&pairs);
        assert!((acc - 2.0 / 3.0).abs() < 1e-12);
        assert!((discard - 0.4).abs() < 1e-12);
        assert_eq!((decided, total), (3, 5));
        let m = confusion(&pairs, 3);
        assert_eq!(
            m,
            vec![vec![1, 0, 0, 1], vec![1, 1, 0, 0], vec![0, 0, 0, 1]]
        );
    }

    #[test]
    fn leave_one_out_on_separable_features_predicts_a_neighbour() {
        use super::super::train::ViewMeta;
        // Feature = one-hot-ish position along the line: label l's views sit at x_l, so a
        // held-out label is closest in feature space to its geometric neighbours.
        let g = line();
        let xs = [0.0f32, 1.0, 2.0, 4.0, 5.0];
        let mut fs = FeatureSet {
            d: 8,
            ..Default::default()
        };
        for (i, &x) in xs.iter().enumerate() {
            for v in 0..6 {
                let x = x + (v as f32 - 2.5) * 0.05;
                fs.x.extend((0..8).map(|c| (-(x - c as f32).powi(2) / 4.0).exp()));
                fs.meta.push(ViewMeta {
                    shard: i,
                    category: 0,
                    label: i as u32 + 1,
                    height_group: 3,
                });
            }
        }
        let cfg = PipelineConfig {
            classifier: classifier::TwoLayerConfig {
                layer2: classifier::LinearSvmConfig {
                    c: 100.0,
                    ..Default::default()
                },
                ..Default::default()
            },
            ..PipelineConfig::default()
        };
        let trials = leave_one_label_out(&fs, &g, &cfg).unwrap();
        assert_eq!(trials.len(), 5);
        for t in &trials {
            assert_ne!(t.predicted, t.held_out);
            assert!(t.rank <= 2, "{t:?}");
        }
    }
}
