//! Duality gap of the Lasso, the stopping rule of every solver.
//!
//! Primal `P(w) = ½‖x − Dᵀw‖² + λ‖w‖₁`; dual `D(ν) = νᵀx − ½‖ν‖²` over `‖Dν‖_∞ ≤ λ`
//! (`Dν ≤ λ` componentwise when `w ≥ 0` is imposed). From a primal point the residual
//! `r = x − Dᵀw` is scaled into the dual feasible set, `ν = s·r` with
//! `s = min(1, λ / ‖Dr‖_∞)`, and `P(w) − D(ν) ≥ P(w) − P(w*) ≥ 0` bounds the sub-optimality.
//! Everything is computed from the quantities the solvers keep anyway: `‖x‖²`, the
//! correlations `Dx`, the residual correlations `c = Dr = Dx − Gw` and the code `w`, so the
//! gap costs `O(nnz)` beyond the `O(k)` scan for `‖c‖_∞`.

/// Primal objective and absolute duality gap of one code.
///
/// * `xx = ‖x‖²`, `w_dx = wᵀDx`, `w_gw = wᵀGw`, `l1 = ‖w‖₁`,
/// * `cmax = ‖c‖_∞` (or `max(0, max_j c_j)` for the non-negative Lasso).
pub(crate) fn primal_and_gap(
    xx: f64,
    w_dx: f64,
    w_gw: f64,
    l1: f64,
    cmax: f64,
    lambda: f64,
) -> (f64, f64) {
    let rr = (xx - 2.0 * w_dx + w_gw).max(0.0);
    let rx = xx - w_dx;
    let primal = 0.5 * rr + lambda * l1;
    let s = if cmax > lambda { lambda / cmax } else { 1.0 };
    let dual = s * rx - 0.5 * s * s * rr;
    (primal, (primal - dual).max(0.0))
}

/// Relative gap `gap / P(w)`; a zero objective (x = 0, w = 0) counts as solved.
pub(crate) fn relative(primal: f64, gap: f64) -> f64 {
    if primal > 0.0 { gap / primal } else { 0.0 }
}

/// Relative duality gap of one code `w` (sparse: `idx`, `val`) of descriptor `x` against
/// `codebook`, computed from scratch in f64 (independent of any solver state).
pub fn duality_gap(
    codebook: &crate::Codebook,
    x: &[f32],
    idx: &[u32],
    val: &[f32],
    lambda: f32,
    non_negative: bool,
) -> f64 {
    let mut r: Vec<f64> = x.iter().map(|&v| v as f64).collect();
    let mut l1 = 0.0;
    for (&j, &v) in idx.iter().zip(val) {
        l1 += (v as f64).abs();
        for (rt, &a) in r.iter_mut().zip(codebook.atom(j as usize)) {
            *rt -= v as f64 * a as f64;
        }
    }
    let mut cmax = 0.0f64;
    for j in 0..codebook.k {
        let c: f64 = codebook
            .atom(j)
            .iter()
            .zip(&r)
            .map(|(&a, &rt)| a as f64 * rt)
            .sum();
        cmax = cmax.max(if non_negative { c } else { c.abs() });
    }
    let rr: f64 = r.iter().map(|v| v * v).sum();
    let rx: f64 = r.iter().zip(x).map(|(rt, &xt)| rt * xt as f64).sum();
    let lambda = lambda as f64;
    let primal = 0.5 * rr + lambda * l1;
    let s = if cmax > lambda { lambda / cmax } else { 1.0 };
    let dual = s * rx - 0.5 * s * s * rr;
    relative(primal, (primal - dual).max(0.0))
}
