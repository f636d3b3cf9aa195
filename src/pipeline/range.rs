//! What training saw of the garments' size and shape, and the "no garment" answer.
//!
//! The two-layer classifier (§IV-C, §IV-D) always names one of the trained categories: shown a
//! wall, a box, or a garment merged with the wall behind it by the segmentation, it still answers
//! "jeans". Recognition therefore first asks whether the segmented object is garment-like *for
//! this model*, by seven statistics of each frame ([`ObjectStats`]), all positive:
//!
//! | statistic | meaning | a wall / a box |
//! |---|---|---|
//! | `height_m`, `width_m`, `sqrt_area_m` | the mask's extent at its median depth, metres | larger than any garment |
//! | `emptiness` | 1 − mask pixels / bounding-box pixels | ≈ 0 (a full rectangle) |
//! | `compactness` | perimeter² / (4π · area), pixel edges counted | small (a straight outline) |
//! | `concavity` | 1 − mask pixels / convex-hull pixels | ≈ 0 (convex) |
//! | `relief` | RMS residual about the best plane / metric √area | ≈ 0 (a flat face) |
//!
//! Training records, over its views, the `q` and `1 − q` quantiles `[lo, hi]` of each statistic
//! ([`TrainingRange::from_stats`], `q` = [`QUANTILE`]). A frame's *exceedance* of statistic `v`
//! is how far it lies outside its range on a log scale, in units of the range's own log width:
//! `max(0, ln lo − ln v, ln v − ln hi) / (ln hi − ln lo)` for the sizes, the first term alone for
//! the shape statistics (a wall and a box are fuller, straighter, more convex and flatter than a
//! garment, never more ragged: a sensor's noisy edges are). The frame is unlike every garment
//! when the exceedances add up to more than [`THRESHOLD`]: half a range beyond in one statistic,
//! or less in several at once. Log scales because the statistics are ratios and sizes (a wall
//! twice as wide as the widest garment is as far out as one half as wide as the narrowest);
//! the sum because a box is a little too full, too straight and too flat at once, while a
//! garment of another make, or seen by another sensor, may be off in one statistic by a
//! little. A grasp is "no garment" when more than half of its frames with an object are unlike
//! every garment, or when no frame holds an object at all; its answer then names no category
//! and gives the reason ([`super::recognize::Recognition::reason`]).
//!
//! What it cannot tell: an object of a garment's size whose outline and surface look like a
//! garment's to these statistics — a box turned to show three faces, seen by a Kinect, is as
//! full, convex and compact as the most compact views of hanging shorts.

use super::view::ViewCrop;
use serde::{Deserialize, Serialize};

/// Names of the statistics, in [`ObjectStats::values`] order.
pub const STATS: [&str; 7] = [
    "height_m",
    "width_m",
    "sqrt_area_m",
    "emptiness",
    "compactness",
    "concavity",
    "relief",
];

/// The first `SIZES` statistics are sizes (out of range on either side); the others, shape
/// statistics, only below.
pub const SIZES: usize = 3;

/// Lower and upper quantile of the training views that bound each statistic.
pub const QUANTILE: f64 = 0.005;

/// Summed exceedance above which a frame is unlike every garment training saw.
pub const THRESHOLD: f64 = 0.5;

/// Values are clamped to this before their logarithm (an exactly flat face has relief 0).
const FLOOR: f64 = 1e-6;

/// The six statistics of one frame's segmented object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectStats {
    pub values: [f64; 7],
}

impl ObjectStats {
    /// Statistics of a crop taken by a camera of focal length `focal_px`.
    pub fn of(crop: &ViewCrop, focal_px: f64) -> Self {
        let e = crop.metric_extent(focal_px);
        let s = crop.shape;
        Self {
            values: [
                e[0] as f64,
                e[1] as f64,
                e[2] as f64,
                1.0 - s.fill as f64,
                s.compactness as f64,
                1.0 - s.solidity as f64,
                s.relief as f64 * focal_px,
            ],
        }
    }
}

/// The grasp-level rule: a grasp is "no garment" when more than half of its `frames` with an
/// object are unlike every garment (`unlike` of them).
pub fn grasp_is_unlike(unlike: usize, frames: usize) -> bool {
    2 * unlike > frames
}

/// Per statistic, the range training saw (`[lo, hi]`, [`STATS`] order) and the threshold.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingRange {
    /// Empty: no range recorded, every object is accepted.
    pub bounds: Vec<[f64; 2]>,
    pub threshold: f64,
    /// Training views the range was taken over.
    pub views: usize,
}

/// One statistic of a frame outside the training range.
#[derive(Clone, Debug, PartialEq)]
pub struct OutOfRange {
    pub stat: &'static str,
    pub value: f64,
    /// The training range.
    pub range: [f64; 2],
    /// How far outside, in log widths of the range (module documentation).
    pub exceedance: f64,
}

impl std::fmt::Display for OutOfRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} {:.3} outside {:.3}–{:.3}",
            self.stat, self.value, self.range[0], self.range[1]
        )
    }
}

impl TrainingRange {
    /// The range of `stats` (one per training view) at quantiles [`QUANTILE`], with
    /// [`THRESHOLD`]; empty when `stats` is.
    pub fn from_stats(stats: &[ObjectStats]) -> Self {
        if stats.is_empty() {
            return Self::default();
        }
        let bounds = (0..STATS.len())
            .map(|j| {
                let mut v: Vec<f64> = stats
                    .iter()
                    .map(|s| s.values[j].max(FLOOR))
                    .filter(|v| v.is_finite())
                    .collect();
                if v.is_empty() {
                    return [FLOOR, f64::MAX];
                }
                v.sort_by(f64::total_cmp);
                let at = |q: f64| v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
                let (lo, hi) = (at(QUANTILE), at(1.0 - QUANTILE));
                // A range of one value has no width to measure by: give it 1 % either side.
                if hi > lo {
                    [lo, hi]
                } else {
                    [lo / 1.01, hi * 1.01]
                }
            })
            .collect();
        Self {
            bounds,
            threshold: THRESHOLD,
            views: stats.len(),
        }
    }

    /// Exceedance of statistic `j` of `s` (0 inside the range). The shape statistics count
    /// below their range only: above it an outline is more ragged, fuller of gaps or folds than
    /// training's — a sensor's noisy edges, not a box.
    pub fn exceedance(&self, s: &ObjectStats, j: usize) -> f64 {
        let [lo, hi] = self.bounds[j].map(f64::ln);
        let v = s.values[j];
        let v = if v.is_nan() { FLOOR } else { v.max(FLOOR) }.ln();
        let above = if j < SIZES { v - hi } else { 0.0 };
        (lo - v).max(above).max(0.0) / (hi - lo)
    }

    /// `None` when the object of `s` is garment-like (module documentation), else the
    /// statistics outside their ranges, the farthest first.
    pub fn check(&self, s: &ObjectStats) -> Option<Vec<OutOfRange>> {
        if self.bounds.len() != STATS.len() {
            return None;
        }
        let mut out: Vec<OutOfRange> = (0..STATS.len())
            .filter_map(|j| {
                let e = self.exceedance(s, j);
                (e > 0.0).then_some(OutOfRange {
                    stat: STATS[j],
                    value: s.values[j],
                    range: self.bounds[j],
                    exceedance: e,
                })
            })
            .collect();
        if out.iter().map(|o| o.exceedance).sum::<f64>() <= self.threshold {
            return None;
        }
        out.sort_by(|a, b| b.exceedance.total_cmp(&a.exceedance));
        Some(out)
    }

    /// Checks a loaded range: one `0 < lo < hi` pair per statistic (or none) and a threshold
    /// in [0, 100].
    pub fn validate(&self) -> std::result::Result<(), String> {
        if !(self.bounds.is_empty() || self.bounds.len() == STATS.len()) {
            return Err(format!(
                "training range has {} statistics, expected {} ({})",
                self.bounds.len(),
                STATS.len(),
                STATS.join(", ")
            ));
        }
        for (j, [lo, hi]) in self.bounds.iter().enumerate() {
            if !(*lo > 0.0 && lo < hi && hi.is_finite()) {
                return Err(format!("training range of {}: [{lo}, {hi}]", STATS[j]));
            }
        }
        if !(self.threshold.is_finite() && (0.0..=100.0).contains(&self.threshold)) {
            return Err(format!(
                "training range threshold {} outside [0, 100]",
                self.threshold
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(v: f64) -> ObjectStats {
        ObjectStats { values: [v; 7] }
    }

    fn with(j: usize, v: f64) -> ObjectStats {
        let mut s = stats(10.0);
        s.values[j] = v;
        s
    }

    /// Training values 1..=1001 in every statistic: the range is [6, 996] at quantiles 0.5 %.
    fn range() -> TrainingRange {
        let s: Vec<_> = (1..=1001).map(|i| stats(i as f64)).collect();
        TrainingRange::from_stats(&s)
    }

    #[test]
    fn the_range_is_the_quantiles_and_exceedance_is_in_log_widths() {
        let r = range();
        assert_eq!(r.bounds[0], [6.0, 996.0]);
        let w = (996.0f64 / 6.0).ln();
        assert_eq!(r.exceedance(&stats(50.0), 0), 0.0);
        assert!((r.exceedance(&stats(1992.0), 0) - 2f64.ln() / w).abs() < 1e-12);
        assert!((r.exceedance(&stats(3.0), 0) - 2f64.ln() / w).abs() < 1e-12);
        // Shape statistics count below their range only.
        assert_eq!(r.exceedance(&stats(1992.0), 4), 0.0);
        assert!((r.exceedance(&stats(3.0), 4) - 2f64.ln() / w).abs() < 1e-12);
        // A flat face (relief 0, clamped to 1e-6) lies far below any garment's relief.
        assert!(r.exceedance(&with(6, 0.0), 6) > 3.0);
        assert!(r.validate().is_ok());
    }

    #[test]
    fn one_statistic_far_out_or_several_a_little_make_a_frame_unlike_a_garment() {
        let r = range();
        let w = (996.0f64 / 6.0).ln();
        assert!(r.check(&stats(10.0)).is_none());
        // One statistic 0.4 log widths out: a garment of another make.
        assert!(r.check(&with(3, 6.0 * (-0.4 * w).exp())).is_none());
        // Far above in a shape statistic: a ragged outline, still a garment.
        assert!(r.check(&with(4, 1e6)).is_none());
        // One 0.6 out: a wall.
        let far = r.check(&with(1, 996.0 * (0.6 * w).exp())).unwrap();
        assert_eq!(far[0].stat, "width_m");
        // Three 0.2 out at once: a box.
        let mut b = stats(10.0);
        for j in 4..7 {
            b.values[j] = 6.0 * (-0.2 * w).exp();
        }
        let out = r.check(&b).unwrap();
        assert_eq!(out.len(), 3);
        assert!(out.iter().all(|o| (o.exceedance - 0.2).abs() < 1e-9));
    }

    #[test]
    fn an_empty_range_accepts_everything_and_bad_ranges_are_refused() {
        let r = TrainingRange::from_stats(&[]);
        assert!(r.check(&stats(1e9)).is_none());
        assert!(r.validate().is_ok());
        let mut bad = range();
        bad.bounds[3] = [2.0, 1.0];
        assert!(bad.validate().unwrap_err().contains("emptiness"));
        bad.bounds.pop();
        assert!(bad.validate().unwrap_err().contains("6 statistics"));
        let mut bad = range();
        bad.bounds[0] = [0.0, 1.0];
        assert!(bad.validate().is_err());
    }
}
