//! Algorithm 1 of the paper (label pruning): reduce the `n_d` grasp point labels
//! predicted for one grasp to a single label using the garment's geometry table.
//!
//! With `Ω` the multiset of predicted labels' 3-D coordinates and `n = |Ω|`:
//! repeat { `c₁ = mean(Ω)`; remove the 5 labels of `Ω` farthest from `c₁`; `c₂ = mean(Ω)`;
//! stop if `‖c₁ − c₂‖ < ξ` or `|Ω| < n / 2` }; return the label of the geometry table
//! nearest `c₂`.
//!
//! Two points the paper leaves open are fixed here: a removal never empties `Ω` (at
//! most `|Ω| − 1` labels go, so a set of ≤ 5 labels keeps its single closest one), and
//! ties in distance are broken by position in the input (the later prediction goes
//! first; for the final lookup the lower label id wins).

use crate::error::{Error, Result};

/// Labels removed per iteration (the paper's 5).
pub const PRUNED_PER_ITERATION: usize = 5;

fn mean(points: &[[f64; 3]]) -> [f64; 3] {
    let mut m = [0.0; 3];
    for p in points {
        for k in 0..3 {
            m[k] += p[k];
        }
    }
    let n = points.len() as f64;
    [m[0] / n, m[1] / n, m[2] / n]
}

fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]) * (a[k] - b[k])).sum()
}

/// Runs Algorithm 1; `coords[l − 1]` is the 3-D position of grasp point label `l`
/// (1-based label ids), `xi ≥ 0` the mean-shift stopping threshold (coords' units).
pub fn label_pruning(predicted: &[u32], coords: &[[f64; 3]], xi: f64) -> Result<u32> {
    label_pruning_trace(predicted, coords, xi).map(|t| t.label)
}

/// What Algorithm 1 did (for tests and diagnostics).
#[derive(Clone, Debug, PartialEq)]
pub struct PruningTrace {
    /// The chosen label.
    pub label: u32,
    /// Final mean `c₂`.
    pub center: [f64; 3],
    /// Predicted labels surviving the pruning, in input order.
    pub kept: Vec<u32>,
    /// Iterations of the loop.
    pub iterations: usize,
}

/// [`label_pruning`] returning the trace.
pub fn label_pruning_trace(
    predicted: &[u32],
    coords: &[[f64; 3]],
    xi: f64,
) -> Result<PruningTrace> {
    if predicted.is_empty() {
        return Err(Error::Empty {
            what: "predicted label set Ω",
        });
    }
    if coords.is_empty() {
        return Err(Error::Empty {
            what: "geometry table",
        });
    }
    if !(xi >= 0.0 && xi.is_finite()) {
        return Err(Error::invalid("xi", xi, "finite and ≥ 0"));
    }
    for (i, c) in coords.iter().enumerate() {
        if let Some(k) = (0..3).find(|&k| !c[k].is_finite()) {
            return Err(Error::NonFinite {
                what: "geometry table",
                row: i,
                col: k,
                value: c[k],
            });
        }
    }
    for &l in predicted {
        if l == 0 || l as usize > coords.len() {
            return Err(Error::UnknownLabel {
                label: l,
                n_labels: coords.len(),
            });
        }
    }
    let n = predicted.len();
    // (input position, label) of the surviving predictions.
    let mut omega: Vec<(usize, u32)> = predicted.iter().copied().enumerate().collect();
    let pt = |l: u32| coords[l as usize - 1];
    let mut center2;
    let mut iterations = 0;
    loop {
        iterations += 1;
        let pts: Vec<[f64; 3]> = omega.iter().map(|&(_, l)| pt(l)).collect();
        let center1 = mean(&pts);
        let remove = PRUNED_PER_ITERATION.min(omega.len() - 1);
        // Farthest first; equal distances: later input position first.
        omega.sort_by(|a, b| {
            let (da, db) = (dist2(&pt(a.1), &center1), dist2(&pt(b.1), &center1));
            db.total_cmp(&da).then(b.0.cmp(&a.0))
        });
        omega.drain(..remove);
        omega.sort_by_key(|&(pos, _)| pos);
        let pts: Vec<[f64; 3]> = omega.iter().map(|&(_, l)| pt(l)).collect();
        center2 = mean(&pts);
        if dist2(&center1, &center2).sqrt() < xi {
            break;
        }
        if (omega.len() as f64) < 0.5 * n as f64 {
            break;
        }
        if remove == 0 {
            // A single survivor: the mean cannot move any more.
            break;
        }
    }
    let mut best = 0;
    for (i, c) in coords.iter().enumerate() {
        if dist2(c, &center2) < dist2(&coords[best], &center2) {
            best = i;
        }
    }
    Ok(PruningTrace {
        label: best as u32 + 1,
        center: center2,
        kept: omega.iter().map(|&(_, l)| l).collect(),
        iterations,
    })
}
