//! SMO and dual coordinate descent vs. the exact dual QP solved by clarabel:
//! dual objective within 1e-4 relative on a few hundred samples, several C and γ.

mod common;

use classifier::{LinearSolver, LinearSvm, LinearSvmConfig, Loss, RbfSolver, RbfSvm, RbfSvmConfig};
use common::*;

/// 300 digits of the two most confusable classes (3 vs 8) plus a third class.
fn subset(ds: &Dataset, classes: &[u32], per_class: usize) -> (Vec<f32>, Vec<u32>) {
    let mut x = Vec::new();
    let mut y = Vec::new();
    for &c in classes {
        let rows: Vec<usize> = (0..ds.ytr.len())
            .filter(|&i| ds.ytr[i] == c)
            .take(per_class)
            .collect();
        for i in rows {
            x.extend_from_slice(&ds.xtr[i * ds.d..(i + 1) * ds.d]);
            y.push(c);
        }
    }
    (x, y)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn smo_matches_clarabel_dual_objective() {
    let (_, ds) = digits();
    let (x, y) = subset(&ds, &[3, 8], 150);
    let scspm = scspm_dataset(100, 0, 2, 32, 0.12);
    for (c, gamma) in [(0.1, 0.02), (1.0, 0.02), (10.0, 0.1), (1.0, 0.5)] {
        for (name, xs, ys, d) in [
            ("digits 3/8", &x, &y, ds.d),
            ("ScSPM-shaped", &scspm.xtr, &scspm.ytr, scspm.d),
        ] {
            let fit = |solver| {
                let mut s = RbfSvm::new(RbfSvmConfig {
                    c,
                    gamma,
                    tol: 1e-4,
                    solver,
                    ..Default::default()
                });
                s.fit(view(xs, d), ys).unwrap();
                s
            };
            let smo = fit(RbfSolver::Smo);
            let exact = fit(RbfSolver::Clarabel);
            let (ps, pe) = (
                &smo.model().unwrap().pairs[0],
                &exact.model().unwrap().pairs[0],
            );
            let r = rel(ps.dual_objective, pe.dual_objective);
            println!(
                "{name} C={c} γ={gamma}: SMO {:.8} clarabel {:.8} rel {r:.1e}; ρ {:.5} vs {:.5}",
                ps.dual_objective, pe.dual_objective, ps.rho, pe.rho
            );
            assert!(
                r < 1e-4,
                "{name} C={c} γ={gamma}: SMO {} vs clarabel {}",
                ps.dual_objective,
                pe.dual_objective
            );
            assert!(
                (ps.rho - pe.rho).abs() < 1e-2 * (1.0 + pe.rho.abs()),
                "ρ {} vs {}",
                ps.rho,
                pe.rho
            );
            // Same classifier on the training set.
            let a = smo.predict(view(xs, d)).unwrap();
            let b = exact.predict(view(xs, d)).unwrap();
            let agree = a.iter().zip(&b).filter(|(p, q)| p == q).count();
            assert!(agree as f64 >= 0.99 * a.len() as f64);
        }
    }
}

#[test]
fn dual_cd_matches_clarabel_dual_objective() {
    let (_, ds) = digits();
    let (x, y) = subset(&ds, &[3, 8, 9], 100);
    for loss in [Loss::L1, Loss::L2] {
        for c in [0.1, 1.0, 10.0] {
            let fit = |solver| {
                let mut s = LinearSvm::new(LinearSvmConfig {
                    c,
                    loss,
                    tol: 1e-4,
                    max_iter: 100_000,
                    solver,
                    ..Default::default()
                });
                s.fit(view(&x, ds.d), &y).unwrap();
                s
            };
            let cd = fit(LinearSolver::DualCd);
            let exact = fit(LinearSolver::Clarabel);
            for (m, (a, b)) in cd
                .model()
                .unwrap()
                .machines
                .iter()
                .zip(&exact.model().unwrap().machines)
                .enumerate()
            {
                let r = rel(a.dual_objective, b.dual_objective);
                println!(
                    "{loss:?} C={c} machine {m}: CD {:.8} clarabel {:.8} rel {r:.1e}",
                    a.dual_objective, b.dual_objective
                );
                assert!(
                    r < 1e-4,
                    "{loss:?} C={c} machine {m}: CD {} vs clarabel {}",
                    a.dual_objective,
                    b.dual_objective
                );
            }
        }
    }
}
