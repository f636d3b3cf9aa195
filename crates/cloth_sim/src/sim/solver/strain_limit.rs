//! Strain limiting: `|xᵢ − xⱼ| ≤ (1 + s)L` with the material's locking strain s, hard, on the
//! stretch constraints' edges.

use super::Constraints;
use super::stretch::Stretch;
use glam::DVec3;

/// The locking length. Where the weight of the garment concentrates (the armpit seam that
/// carries the sweater's body when it hangs from a cuff) a chain of edges is locked at once,
/// and sweeping only the edges found locked pushes their neighbours past the limit in turn:
/// the default 1.5 cm sweater ended its drape with edges at 18 % against the knit's 8 %. So
/// the full pass is repeated, each followed by sweeps over the edges it found locked, until a
/// pass finds none past the limit by more than [`LIMIT_TOL`] or [`LIMIT_PASSES`] are done.
/// (Checking again only the edges around the locked ones instead of every edge cost less per
/// step but took the default sweater 979 steps to rest instead of 527, and left four layer
/// crossings on the 3 cm sweater of the tests; BENCHMARKS.md.)
///
/// Every pass after the first visits only the edges a projection has disturbed since they were
/// last checked within the limit, in the same order: an edge within its limit whose endpoints
/// have not moved since is within it still, so skipping it changes no bit of the result, and a
/// repeated pass costs the few hundred edges around the locked chain instead of all of them.
#[inline(never)]
pub(super) fn limit_stretch(cons: &Constraints, sc: &mut LimitScratch, x: &mut [DVec3]) {
    /// Projects the edge onto its locking length if it is past it: (moved, past the limit by
    /// more than the tolerance).
    #[inline]
    fn project(c: &Stretch, x: &mut [DVec3]) -> (bool, bool) {
        let (i, j) = (c.i as usize, c.j as usize);
        let d = x[j] - x[i];
        let l2 = d.length_squared();
        if l2 <= c.limit * c.limit {
            return (false, false);
        }
        let l = l2.sqrt();
        let g = d * ((l - c.limit) / l);
        x[i] += g * c.ri;
        x[j] -= g * (1.0 - c.ri);
        (true, l > c.limit * (1.0 + LIMIT_TOL))
    }
    /// Marks the edges at the endpoints of edge `k`, which just moved: those after `split` for
    /// the rest of this pass (`cur`), the others (`k` itself included) for the next one.
    #[inline]
    fn disturb(cons: &Constraints, k: usize, split: usize, cur: &mut [u64], next: &mut [u64]) {
        let c = &cons.stretch[k];
        for v in [c.i as usize, c.j as usize] {
            for &f in &cons.edges_at[cons.at[v] as usize..cons.at[v + 1] as usize] {
                let f = f as usize;
                let set = if f > split { &mut *cur } else { &mut *next };
                set[f / 64] |= 1 << (f % 64);
            }
        }
    }
    let m = cons.stretch.len();
    let words = m.div_ceil(64);
    let LimitScratch { locked, cur, next } = sc;
    // The first pass visits every edge: the substep's other constraints have moved everything.
    cur.clear();
    cur.resize(words, !0);
    if !m.is_multiple_of(64) {
        cur[words - 1] = (1 << (m % 64)) - 1;
    }
    next.clear();
    next.resize(words, 0);
    for _ in 0..LIMIT_PASSES {
        locked.clear();
        for wi in 0..words {
            loop {
                let word = cur[wi];
                if word == 0 {
                    break;
                }
                cur[wi] = word & (word - 1);
                let k = wi * 64 + word.trailing_zeros() as usize;
                let (moved, past) = project(&cons.stretch[k], x);
                if moved {
                    disturb(cons, k, k, cur, next);
                }
                if past {
                    locked.push(k as u32);
                }
            }
        }
        if locked.is_empty() {
            break;
        }
        for _ in 0..LIMIT_SWEEPS {
            for &k in locked.iter() {
                if project(&cons.stretch[k as usize], x).0 {
                    // Outside a pass: every disturbed edge waits for the next one.
                    disturb(cons, k as usize, usize::MAX, cur, next);
                }
            }
        }
        std::mem::swap(cur, next);
    }
}

/// Scratch of [`limit_stretch`]: the edges a pass found locked, and the disturbed edges still
/// to visit in this pass and in the next, as bit sets over the stretch constraints.
#[derive(Default)]
pub(super) struct LimitScratch {
    locked: Vec<u32>,
    cur: Vec<u64>,
    next: Vec<u64>,
}

/// Largest number of full passes of [`limit_stretch`] per substep.
const LIMIT_PASSES: usize = 10;
/// Sweeps over the edges a pass found locked.
const LIMIT_SWEEPS: usize = 4;
/// Relative excess over the locking length that still counts as at the limit.
const LIMIT_TOL: f64 = 1e-4;

/// The stretch constraints at each vertex, as CSR offsets `at` (n + 1 of them) into `edges_at`.
pub(super) fn edges_at(stretch: &[Stretch], n: usize) -> (Vec<u32>, Vec<u32>) {
    let mut at = vec![0u32; n + 1];
    for c in stretch {
        at[c.i as usize + 1] += 1;
        at[c.j as usize + 1] += 1;
    }
    for v in 0..n {
        at[v + 1] += at[v];
    }
    let mut fill = at.clone();
    let mut edges_at = vec![0u32; at[n] as usize];
    for (k, c) in stretch.iter().enumerate() {
        for v in [c.i, c.j] {
            edges_at[fill[v as usize] as usize] = k as u32;
            fill[v as usize] += 1;
        }
    }
    (at, edges_at)
}
