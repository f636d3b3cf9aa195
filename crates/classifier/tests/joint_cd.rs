//! The joint one-vs-rest dual CD (`LinearSolver::DualCdJoint`, what the default
//! `DualCd` runs on sparse rows with more than two classes) against the
//! one-class-at-a-time solver (`LinearSolver::DualCdPerClass`, LIBLINEAR's loop) at a
//! tight tolerance: same per-class dual objectives and decision values. Both are run to
//! the same optimum from different visiting orders, so agreement checks the joint
//! bookkeeping (per-class α, shrinking, stopping) rather than a shared code path.

mod common;

use classifier::{FeatureMatrix, LinearSolver, LinearSvm, LinearSvmConfig, Loss};
use common::*;

fn fit(ds: &Dataset, solver: LinearSolver, loss: Loss, c: f64, bias: Option<f64>) -> LinearSvm {
    let mut s = LinearSvm::new(LinearSvmConfig {
        c,
        loss,
        bias,
        tol: 1e-5,
        max_iter: 100_000,
        solver,
        ..Default::default()
    });
    s.fit(ds.train(), &ds.ytr).unwrap();
    s
}

fn agree(ds: &Dataset, loss: Loss, c: f64, bias: Option<f64>) {
    let joint = fit(ds, LinearSolver::DualCdJoint, loss, c, bias);
    let single = fit(ds, LinearSolver::DualCdPerClass, loss, c, bias);
    let (mj, ms) = (joint.model().unwrap(), single.model().unwrap());
    assert_eq!(mj.machines.len(), ms.machines.len());
    let mut worst = 0.0f64;
    for (m, (a, b)) in mj.machines.iter().zip(&ms.machines).enumerate() {
        let rel = (a.dual_objective - b.dual_objective).abs() / b.dual_objective.abs();
        worst = worst.max(rel);
        assert!(
            a.dual_objective < 0.0 && rel < 1e-9,
            "{loss:?} C={c} machine {m}: joint dual {} vs per-class {}",
            a.dual_objective,
            b.dual_objective
        );
    }
    let (dj, dsg) = (
        joint.decision_function(ds.test()).unwrap(),
        single.decision_function(ds.test()).unwrap(),
    );
    let max_diff = dj
        .iter()
        .zip(&dsg)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    println!(
        "{} classes, {loss:?} C={c} bias {bias:?}: dual rel ≤ {worst:.1e}, decision |Δ| ≤ {max_diff:.1e}",
        mj.classes.len()
    );
    assert!(max_diff < 5e-4, "decision values differ by {max_diff}");
    assert_eq!(
        joint.predict(ds.test()).unwrap().len(),
        ds.yte.len(),
        "one prediction per test image"
    );
}

#[test]
fn joint_matches_per_class_on_one_group() {
    // 6 classes: one group of width 8.
    let ds = scspm_dataset(40, 10, 6, 64, 0.12);
    agree(&ds, Loss::L2, 1.0, Some(1.0));
    agree(&ds, Loss::L1, 10.0, Some(1.0));
    agree(&ds, Loss::L2, 0.1, None);
}

#[test]
fn joint_matches_per_class_over_several_groups() {
    // 37 classes: two groups (19, 18) of width 32.
    let ds = scspm_dataset(8, 2, 37, 32, 0.2);
    agree(&ds, Loss::L2, 1.0, Some(1.0));
    agree(&ds, Loss::L1, 1.0, Some(1.0));
}

#[test]
fn joint_matches_per_class_on_dense_digits() {
    // Digits (10 classes: one group of width 16) is > 30 % non-zero, so the joint
    // solver reads dense rows.
    let (_, ds) = digits();
    agree(&ds, Loss::L2, 1.0, Some(1.0));
    agree(&ds, Loss::L1, 0.1, Some(1.0));
}

#[test]
fn joint_dense_and_csr_rows_give_the_same_models() {
    let ds = scspm_dataset(20, 0, 5, 32, 0.12);
    let n = ds.ytr.len();
    let (mut indptr, mut indices, mut values) = (vec![0usize], Vec::new(), Vec::new());
    for i in 0..n {
        for (j, &v) in ds.xtr[i * ds.d..(i + 1) * ds.d].iter().enumerate() {
            if v != 0.0 {
                indices.push(j as u32);
                values.push(v);
            }
        }
        indptr.push(indices.len());
    }
    let fit = |x: FeatureMatrix<'_>| {
        let mut s = LinearSvm::new(LinearSvmConfig {
            solver: LinearSolver::DualCdJoint,
            ..Default::default()
        });
        s.fit_matrix(x, &ds.ytr).unwrap();
        s
    };
    let dense = fit(ds.train().into());
    let csr = fit(FeatureMatrix::csr(&indptr, &indices, &values, ds.d).unwrap());
    // Same margins bit for bit (dense rows are compacted to their non-zeros); only
    // `‖x_i‖²` is summed in another order, so the iterates differ in the last digits.
    for (a, b) in dense
        .model()
        .unwrap()
        .machines
        .iter()
        .zip(&csr.model().unwrap().machines)
    {
        let rel = (a.dual_objective - b.dual_objective).abs() / b.dual_objective.abs();
        assert!(
            rel < 1e-9,
            "dense {} vs CSR {}",
            a.dual_objective,
            b.dual_objective
        );
        assert_eq!(a.n_support, b.n_support);
    }
    assert_eq!(
        dense.predict(ds.train()).unwrap(),
        csr.predict(ds.train()).unwrap()
    );
}

#[test]
fn joint_respects_max_iter_per_class() {
    let ds = scspm_dataset(20, 0, 5, 32, 0.12);
    let mut s = LinearSvm::new(LinearSvmConfig {
        tol: 1e-12,
        max_iter: 3,
        solver: LinearSolver::DualCdJoint,
        ..Default::default()
    });
    s.fit(ds.train(), &ds.ytr).unwrap();
    for m in &s.model().unwrap().machines {
        assert_eq!(m.iterations, 3);
    }
}

#[test]
fn joint_groups_are_deterministic_across_thread_counts() {
    // 37 classes: two groups, trained in parallel with two threads.
    let ds = scspm_dataset(6, 0, 37, 32, 0.2);
    let fit = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut s = LinearSvm::new(LinearSvmConfig {
                    seed: 3,
                    solver: LinearSolver::DualCdJoint,
                    ..Default::default()
                });
                s.fit(ds.train(), &ds.ytr).unwrap();
                s
            })
    };
    let (a, b) = (fit(1), fit(2));
    assert!(
        a.model() == b.model(),
        "1 and 2 threads gave different models"
    );
    assert!(
        a.model() == fit(2).model(),
        "two runs gave different models"
    );
}
