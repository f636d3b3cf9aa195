//! Exact SVM dual QP by clarabel's interior point method.
//!
//! `min_α ½ αᵀQα − eᵀα  s.t.  0 ≤ α_i ≤ U  (U may be ∞),  and optionally yᵀα = 0`,
//! in clarabel's form `min ½ xᵀPx + qᵀx, Ax + s = b, s ∈ K`: the equality row goes to
//! the zero cone, `−α + s = 0` and `α + s = U` to the non-negative cone. The dense
//! Q makes this O(n²) memory and O(n³) time: it is the oracle for SMO / dual CD and a
//! selectable solver for problems of a few hundred samples.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use crate::error::{Error, Result};

/// Solves the dual; `q` is dense symmetric n × n (row-major). Returns α clipped to the box.
pub(crate) fn solve_svm_dual(
    q: &[f64],
    n: usize,
    equality_y: Option<&[f64]>,
    upper: f64,
) -> Result<Vec<f64>> {
    if n == 0 || q.len() != n * n {
        return Err(Error::Solver(format!(
            "Q has {} entries for n = {n}",
            q.len()
        )));
    }
    // Upper triangle of P, column by column.
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::with_capacity(n * (n + 1) / 2);
    let mut nzval = Vec::with_capacity(n * (n + 1) / 2);
    colptr.push(0);
    for j in 0..n {
        for i in 0..=j {
            rowval.push(i);
            nzval.push(q[i * n + j]);
        }
        colptr.push(rowval.len());
    }
    let p = CscMatrix::new(n, n, colptr, rowval, nzval);
    let lin = vec![-1.0; n];

    let has_eq = equality_y.is_some();
    let has_upper = upper.is_finite();
    let n_eq = usize::from(has_eq);
    let m = n_eq + n + if has_upper { n } else { 0 };
    let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = vec![0.0; m];
    if let Some(y) = equality_y {
        for (j, &yj) in y.iter().enumerate() {
            ii.push(0);
            jj.push(j);
            vv.push(yj);
        }
    }
    for j in 0..n {
        ii.push(n_eq + j);
        jj.push(j);
        vv.push(-1.0);
        if has_upper {
            ii.push(n_eq + n + j);
            jj.push(j);
            vv.push(1.0);
            b[n_eq + n + j] = upper;
        }
    }
    let a = CscMatrix::new_from_triplets(m, n, ii, jj, vv);
    let mut cones = Vec::new();
    if has_eq {
        cones.push(SupportedConeT::ZeroConeT(1));
    }
    cones.push(SupportedConeT::NonnegativeConeT(m - n_eq));

    let settings = DefaultSettings {
        verbose: false,
        max_iter: 200,
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &lin, &a, &b, &cones, settings)
        .map_err(|e| Error::Solver(format!("setup failed: {e}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        s => {
            return Err(Error::Solver(format!("terminated with status {s:?}")));
        }
    }
    // Interior-point iterates never touch the bounds; snap the ~1e-10 residue so that
    // support vectors and bound sets mean what they mean for SMO / dual CD.
    let x = &solver.solution.x;
    let scale = x
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let snap = 1e-8 * if upper.is_finite() { upper } else { scale };
    Ok(x.iter()
        .map(|&a| {
            let a = a.max(0.0).min(upper);
            if a < snap {
                0.0
            } else if upper - a < snap {
                upper
            } else {
                a
            }
        })
        .collect())
}

/// Largest binary problem the clarabel path accepts.
pub(crate) const MAX_EXACT_SAMPLES: usize = 4000;

/// The exact path forms the dense l × l dual; refuse sizes where that is unreasonable.
pub(crate) fn check_exact_size(l: usize) -> Result<()> {
    if l > MAX_EXACT_SAMPLES {
        return Err(Error::invalid(
            "solver",
            format!("Clarabel with {l} samples in one binary problem"),
            "used for at most 4000 samples (it forms the dense dual); use the iterative solver",
        ));
    }
    Ok(())
}
