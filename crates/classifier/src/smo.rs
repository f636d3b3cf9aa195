//! SMO for the C-SVC dual with second-order working-set selection
//! (Fan, Chen, Lin, JMLR 2005; the solver of LIBSVM).
//!
//! `min_α f(α) = ½ αᵀQα − eᵀα,  yᵀα = 0,  0 ≤ α_i ≤ C`, `Q_ij = y_i y_j K(x_i, x_j)`.
//! Each step picks `i = argmax_{t ∈ I_up} −y_t ∇f_t` and, among `j ∈ I_low` with
//! `−y_j ∇f_j < −y_i ∇f_i`, the one with the largest second-order decrease
//! `b_ij² / a_ij` (`a_ij = Q_ii + Q_jj − 2 y_i y_j Q_ij`, `b_ij = −y_i∇f_i + y_j∇f_j`),
//! then solves the two-variable sub-problem analytically and clips to the box. It
//! stops when the maximal violation `m(α) − M(α) < ε`. Shrinking (every min(l, 1000)
//! steps) drops bounded variables that cannot move; `Ḡ_i = C Σ_{α_j = C} Q_ij` lets the
//! gradient of shrunk variables be rebuilt cheaply before the final full check.
//!
//! The solver permutes its arrays so that the active set is a prefix, like LIBSVM; kernel
//! rows come from a [`QMatrix`] in the original order and are indexed through `perm`.

use std::sync::Arc;

const TAU: f64 = 1e-12;

/// Source of rows of Q (original sample order).
pub(crate) trait QMatrix {
    fn row(&mut self, i: usize) -> Arc<[f32]>;
    fn diag(&self, i: usize) -> f64;
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Bound {
    Lower,
    Upper,
    Free,
}

/// Result of one binary solve (α in the original order).
#[derive(Clone, Debug)]
pub(crate) struct SmoSolution {
    pub alpha: Vec<f64>,
    pub rho: f64,
    pub objective: f64,
    pub iterations: usize,
}

struct Solver<'q, Q: QMatrix> {
    q: &'q mut Q,
    l: usize,
    active: usize,
    perm: Vec<usize>,
    y: Vec<f64>,
    g: Vec<f64>,
    g_bar: Vec<f64>,
    alpha: Vec<f64>,
    status: Vec<Bound>,
    qd: Vec<f64>,
    c: f64,
    eps: f64,
    unshrink: bool,
}

impl<Q: QMatrix> Solver<'_, Q> {
    #[inline]
    fn bound(&self, a: f64) -> Bound {
        if a >= self.c {
            Bound::Upper
        } else if a <= 0.0 {
            Bound::Lower
        } else {
            Bound::Free
        }
    }
    #[inline]
    fn is_upper(&self, t: usize) -> bool {
        self.status[t] == Bound::Upper
    }
    #[inline]
    fn is_lower(&self, t: usize) -> bool {
        self.status[t] == Bound::Lower
    }
    #[inline]
    fn is_free(&self, t: usize) -> bool {
        self.status[t] == Bound::Free
    }

    fn row(&mut self, t: usize) -> Arc<[f32]> {
        self.q.row(self.perm[t])
    }

    fn swap(&mut self, a: usize, b: usize) {
        self.perm.swap(a, b);
        self.y.swap(a, b);
        self.g.swap(a, b);
        self.g_bar.swap(a, b);
        self.alpha.swap(a, b);
        self.status.swap(a, b);
        self.qd.swap(a, b);
    }

    /// Second-order working set (WSS 2 of Fan et al.); `None` when ε-optimal.
    fn select_working_set(&mut self) -> Option<(usize, usize)> {
        let mut gmax = f64::NEG_INFINITY;
        let mut gmax2 = f64::NEG_INFINITY;
        let mut gmax_idx = usize::MAX;
        let mut gmin_idx = usize::MAX;
        let mut obj_diff_min = f64::INFINITY;
        for t in 0..self.active {
            if self.y[t] > 0.0 {
                if !self.is_upper(t) && -self.g[t] >= gmax {
                    gmax = -self.g[t];
                    gmax_idx = t;
                }
            } else if !self.is_lower(t) && self.g[t] >= gmax {
                gmax = self.g[t];
                gmax_idx = t;
            }
        }
        let i = gmax_idx;
        let q_i = if i != usize::MAX {
            Some(self.row(i))
        } else {
            None
        };
        for j in 0..self.active {
            let (grad_diff, quad_sign) = if self.y[j] > 0.0 {
                if self.is_lower(j) {
                    continue;
                }
                gmax2 = gmax2.max(self.g[j]);
                (gmax + self.g[j], -1.0)
            } else {
                if self.is_upper(j) {
                    continue;
                }
                gmax2 = gmax2.max(-self.g[j]);
                (gmax - self.g[j], 1.0)
            };
            if grad_diff > 0.0 {
                let q_i = q_i.as_ref().unwrap();
                let qij = q_i[self.perm[j]] as f64;
                let quad = self.qd[i] + self.qd[j] + 2.0 * quad_sign * self.y[i] * qij;
                let obj_diff = -(grad_diff * grad_diff) / if quad > 0.0 { quad } else { TAU };
                if obj_diff <= obj_diff_min {
                    gmin_idx = j;
                    obj_diff_min = obj_diff;
                }
            }
        }
        if gmax + gmax2 < self.eps || gmin_idx == usize::MAX {
            None
        } else {
            Some((gmax_idx, gmin_idx))
        }
    }

    fn be_shrunk(&self, t: usize, gmax1: f64, gmax2: f64) -> bool {
        if self.is_upper(t) {
            if self.y[t] > 0.0 {
                -self.g[t] > gmax1
            } else {
                -self.g[t] > gmax2
            }
        } else if self.is_lower(t) {
            if self.y[t] > 0.0 {
                self.g[t] > gmax2
            } else {
                self.g[t] > gmax1
            }
        } else {
            false
        }
    }

    fn do_shrinking(&mut self) {
        let mut gmax1 = f64::NEG_INFINITY; // max over I_up of −y∇f
        let mut gmax2 = f64::NEG_INFINITY; // max over I_low of y∇f
        for t in 0..self.active {
            if self.y[t] > 0.0 {
                if !self.is_upper(t) {
                    gmax1 = gmax1.max(-self.g[t]);
                }
                if !self.is_lower(t) {
                    gmax2 = gmax2.max(self.g[t]);
                }
            } else {
                if !self.is_upper(t) {
                    gmax2 = gmax2.max(-self.g[t]);
                }
                if !self.is_lower(t) {
                    gmax1 = gmax1.max(self.g[t]);
                }
            }
        }
        if !self.unshrink && gmax1 + gmax2 <= self.eps * 10.0 {
            // Close to optimal: undo the shrinking once so the end game sees every variable.
            self.unshrink = true;
            self.reconstruct_gradient();
            self.active = self.l;
        }
        let mut t = 0;
        while t < self.active {
            if self.be_shrunk(t, gmax1, gmax2) {
                self.active -= 1;
                while self.active > t {
                    if !self.be_shrunk(self.active, gmax1, gmax2) {
                        self.swap(t, self.active);
                        break;
                    }
                    self.active -= 1;
                }
            }
            t += 1;
        }
    }

    /// Rebuilds ∇f of the shrunk variables from Ḡ and the free α's.
    fn reconstruct_gradient(&mut self) {
        if self.active == self.l {
            return;
        }
        for j in self.active..self.l {
            self.g[j] = self.g_bar[j] - 1.0;
        }
        let n_free = (0..self.active).filter(|&t| self.is_free(t)).count();
        if n_free * self.l > 2 * self.active * (self.l - self.active) {
            for i in self.active..self.l {
                let q_i = self.row(i);
                let mut acc = 0.0;
                for j in 0..self.active {
                    if self.is_free(j) {
                        acc += self.alpha[j] * q_i[self.perm[j]] as f64;
                    }
                }
                self.g[i] += acc;
            }
        } else {
            for i in 0..self.active {
                if self.is_free(i) {
                    let q_i = self.row(i);
                    let a = self.alpha[i];
                    for j in self.active..self.l {
                        self.g[j] += a * q_i[self.perm[j]] as f64;
                    }
                }
            }
        }
    }

    fn calculate_rho(&self) -> f64 {
        let (mut ub, mut lb) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut n_free, mut sum_free) = (0usize, 0.0);
        for t in 0..self.active {
            let yg = self.y[t] * self.g[t];
            if self.is_upper(t) {
                if self.y[t] < 0.0 {
                    ub = ub.min(yg)
                } else {
                    lb = lb.max(yg)
                }
            } else if self.is_lower(t) {
                if self.y[t] > 0.0 {
                    ub = ub.min(yg)
                } else {
                    lb = lb.max(yg)
                }
            } else {
                n_free += 1;
                sum_free += yg;
            }
        }
        if n_free > 0 {
            sum_free / n_free as f64
        } else {
            (ub + lb) / 2.0
        }
    }

    fn update_pair(&mut self, i: usize, j: usize) {
        let q_i = self.row(i);
        let q_j = self.row(j);
        let c = self.c;
        let (old_ai, old_aj) = (self.alpha[i], self.alpha[j]);
        let qij = q_i[self.perm[j]] as f64;
        let (mut ai, mut aj) = (old_ai, old_aj);
        if self.y[i] != self.y[j] {
            let mut quad = self.qd[i] + self.qd[j] + 2.0 * qij;
            if quad <= 0.0 {
                quad = TAU;
            }
            let delta = (-self.g[i] - self.g[j]) / quad;
            let diff = ai - aj;
            ai += delta;
            aj += delta;
            if diff > 0.0 {
                if aj < 0.0 {
                    aj = 0.0;
                    ai = diff;
                }
            } else if ai < 0.0 {
                ai = 0.0;
                aj = -diff;
            }
            if diff > 0.0 {
                if ai > c {
                    ai = c;
                    aj = c - diff;
                }
            } else if aj > c {
                aj = c;
                ai = c + diff;
            }
        } else {
            let mut quad = self.qd[i] + self.qd[j] - 2.0 * qij;
            if quad <= 0.0 {
                quad = TAU;
            }
            let delta = (self.g[i] - self.g[j]) / quad;
            let sum = ai + aj;
            ai -= delta;
            aj += delta;
            if sum > c {
                if ai > c {
                    ai = c;
                    aj = sum - c;
                }
            } else if aj < 0.0 {
                aj = 0.0;
                ai = sum;
            }
            if sum > c {
                if aj > c {
                    aj = c;
                    ai = sum - c;
                }
            } else if ai < 0.0 {
                ai = 0.0;
                aj = sum;
            }
        }
        self.alpha[i] = ai;
        self.alpha[j] = aj;
        let (dai, daj) = (ai - old_ai, aj - old_aj);
        for k in 0..self.active {
            let pk = self.perm[k];
            self.g[k] += q_i[pk] as f64 * dai + q_j[pk] as f64 * daj;
        }
        let (ui, uj) = (self.is_upper(i), self.is_upper(j));
        self.status[i] = self.bound(ai);
        self.status[j] = self.bound(aj);
        for (t, was_upper, q_t) in [(i, ui, &q_i), (j, uj, &q_j)] {
            if was_upper != self.is_upper(t) {
                let s = if was_upper { -c } else { c };
                for k in 0..self.l {
                    self.g_bar[k] += s * q_t[self.perm[k]] as f64;
                }
            }
        }
    }
}

/// Solves the C-SVC dual for labels `y ∈ {±1}` starting from α = 0.
pub(crate) fn solve<Q: QMatrix>(
    q: &mut Q,
    y: &[f64],
    c: f64,
    eps: f64,
    shrinking: bool,
) -> SmoSolution {
    let l = y.len();
    let qd: Vec<f64> = (0..l).map(|i| q.diag(i)).collect();
    let mut s = Solver {
        q,
        l,
        active: l,
        perm: (0..l).collect(),
        y: y.to_vec(),
        g: vec![-1.0; l],
        g_bar: vec![0.0; l],
        alpha: vec![0.0; l],
        status: vec![Bound::Lower; l],
        qd,
        c,
        eps,
        unshrink: false,
    };
    let max_iter = (100 * l).max(10_000_000);
    let mut counter = l.min(1000) + 1;
    let mut iter = 0;
    while iter < max_iter {
        counter -= 1;
        if counter == 0 {
            counter = l.min(1000);
            if shrinking {
                s.do_shrinking();
            }
        }
        let (i, j) = match s.select_working_set() {
            Some(p) => p,
            None => {
                // Optimal on the active set: verify on the whole problem.
                s.reconstruct_gradient();
                s.active = l;
                match s.select_working_set() {
                    Some(p) => {
                        counter = 1;
                        p
                    }
                    None => break,
                }
            }
        };
        iter += 1;
        s.update_pair(i, j);
    }
    if s.active < l {
        s.reconstruct_gradient();
        s.active = l;
    }
    let rho = s.calculate_rho();
    let objective = 0.5 * (0..l).map(|t| s.alpha[t] * (s.g[t] - 1.0)).sum::<f64>();
    let mut alpha = vec![0.0; l];
    for t in 0..l {
        alpha[s.perm[t]] = s.alpha[t];
    }
    SmoSolution {
        alpha,
        rho,
        objective,
        iterations: iter,
    }
}

/// ρ of a given α (e.g. from the exact QP) by the same rule SMO uses, with ∇f = Qα − e.
pub(crate) fn rho_from_alpha<Q: QMatrix>(
    q: &mut Q,
    y: &[f64],
    alpha: &[f64],
    c: f64,
) -> (f64, f64) {
    let l = y.len();
    let mut g = vec![-1.0; l];
    for (i, &a) in alpha.iter().enumerate() {
        if a != 0.0 {
            let r = q.row(i);
            for (gj, rj) in g.iter_mut().zip(r.iter()) {
                *gj += a * *rj as f64;
            }
        }
    }
    let qd: Vec<f64> = (0..l).map(|i| q.diag(i)).collect();
    let s = Solver {
        q,
        l,
        active: l,
        perm: (0..l).collect(),
        y: y.to_vec(),
        g,
        g_bar: vec![0.0; l],
        alpha: alpha.to_vec(),
        status: alpha
            .iter()
            .map(|&a| {
                if a >= c {
                    Bound::Upper
                } else if a <= 0.0 {
                    Bound::Lower
                } else {
                    Bound::Free
                }
            })
            .collect(),
        qd,
        c,
        eps: 0.0,
        unshrink: true,
    };
    let rho = s.calculate_rho();
    let objective = 0.5 * (0..l).map(|t| alpha[t] * (s.g[t] - 1.0)).sum::<f64>();
    (rho, objective)
}
