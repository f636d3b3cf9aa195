//! Linear SVM vs. LIBLINEAR (`liblinear-official`): same loss, C, bias, tolerance.
//! Accuracy within 0.5 points, per-class dual objective within 1e-3 relative.

mod common;

use classifier::{FeatureMatrix, LinearSolver, LinearSvm, LinearSvmConfig, Loss, Multiclass};
use common::*;
use serde_json::json;

fn compare(dir: &std::path::Path, ds: &Dataset, loss: Loss, c: f64, tol: f64) {
    compare_solver(dir, ds, loss, c, tol, LinearSolver::DualCd)
}

fn compare_solver(
    dir: &std::path::Path,
    ds: &Dataset,
    loss: Loss,
    c: f64,
    tol: f64,
    solver: LinearSolver,
) {
    let s = match loss {
        Loss::L2 => 1,
        Loss::L1 => 3,
    };
    let lib = oracle_json(dir, "liblinear", json!({"s": s, "c": c, "e": tol, "B": 1}));
    let mut svm = LinearSvm::new(LinearSvmConfig {
        c,
        loss,
        bias: Some(1.0),
        tol,
        solver,
        ..Default::default()
    });
    svm.fit(ds.train(), &ds.ytr).unwrap();
    let pred = svm.predict(ds.test()).unwrap();
    let acc = accuracy(&pred, &ds.yte);
    let lib_acc = lib["accuracy"].as_f64().unwrap();
    println!("{solver:?} {loss:?} C={c}: ours {acc:.3} %, LIBLINEAR {lib_acc:.3} %");
    assert!(
        (acc - lib_acc).abs() <= 0.5,
        "{loss:?} C={c}: accuracy {acc} vs LIBLINEAR {lib_acc}"
    );

    let model = svm.model().unwrap();
    let labels: Vec<u32> = lib["labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as u32)
        .collect();
    let objs: Vec<f64> = lib["objectives"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(
        objs.len(),
        model.machines.len(),
        "one LIBLINEAR objective per one-vs-rest machine"
    );
    for (m, mach) in model.machines.iter().enumerate() {
        let lib_m = labels.iter().position(|&l| l == model.classes[m]).unwrap();
        let (ours, theirs) = (mach.dual_objective, objs[lib_m]);
        let rel = (ours - theirs).abs() / theirs.abs();
        println!(
            "  class {}: dual {ours:.6} vs {theirs:.6} (rel {rel:.2e})",
            model.classes[m]
        );
        assert!(
            rel < 1e-3,
            "{loss:?} C={c} class {}: dual {ours} vs LIBLINEAR {theirs}",
            model.classes[m]
        );
    }
}

#[test]
fn digits_l2_and_l1_loss_match_liblinear() {
    let (dir, ds) = digits();
    compare(&dir, &ds, Loss::L2, 1.0, 1e-3);
    compare(&dir, &ds, Loss::L1, 1.0, 1e-3);
    compare(&dir, &ds, Loss::L2, 0.1, 1e-3);
    compare_solver(&dir, &ds, Loss::L2, 1.0, 1e-3, LinearSolver::DualCdJoint);
    compare_solver(&dir, &ds, Loss::L1, 1.0, 1e-3, LinearSolver::DualCdJoint);
}

#[test]
fn scspm_shaped_matches_liblinear_dense_and_sparse() {
    let dir = tmpdir("scspm-linear");
    let ds = scspm_dataset(80, 40, 6, 64, 0.12);
    write_dataset(&dir, &ds);
    compare(&dir, &ds, Loss::L2, 1.0, 1e-3);
    compare(&dir, &ds, Loss::L1, 10.0, 1e-3);
    // The joint one-vs-rest solver (the default on sparser rows) against LIBLINEAR too.
    compare_solver(&dir, &ds, Loss::L2, 1.0, 1e-3, LinearSolver::DualCdJoint);
    compare_solver(&dir, &ds, Loss::L1, 10.0, 1e-3, LinearSolver::DualCdJoint);

    // The CSR path computes the same model as the dense one.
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
    let cfg = LinearSvmConfig {
        tol: 1e-3,
        ..Default::default()
    };
    let mut dense = LinearSvm::new(cfg.clone());
    dense.fit(ds.train(), &ds.ytr).unwrap();
    let mut sparse = LinearSvm::new(cfg);
    sparse
        .fit_matrix(
            FeatureMatrix::csr(&indptr, &indices, &values, ds.d).unwrap(),
            &ds.ytr,
        )
        .unwrap();
    for (a, b) in dense
        .model()
        .unwrap()
        .machines
        .iter()
        .zip(&sparse.model().unwrap().machines)
    {
        assert!((a.dual_objective - b.dual_objective).abs() <= 1e-9 * a.dual_objective.abs());
    }
    assert_eq!(
        dense.predict(ds.test()).unwrap(),
        sparse.predict(ds.test()).unwrap()
    );
}

/// Crammer–Singer primal `½ Σ‖w_m‖² + C Σ_i max_m (e_i^m + w_mᵀx_i − w_{y_i}ᵀx_i)`.
fn cs_primal(svm: &LinearSvm, ds: &Dataset, c: f64) -> f64 {
    let m = svm.model().unwrap();
    let k = m.classes.len();
    let dv = svm.decision_function(ds.train()).unwrap();
    let ww: f64 = m
        .machines
        .iter()
        .flat_map(|mc| mc.w.iter())
        .map(|v| v * v)
        .sum();
    let mut loss = 0.0;
    for (i, row) in dv.chunks(k).enumerate() {
        let yi = m.classes.binary_search(&ds.ytr[i]).unwrap();
        let worst = (0..k)
            .map(|c| if c == yi { 0.0 } else { 1.0 + row[c] - row[yi] })
            .fold(0.0f64, f64::max);
        loss += worst;
    }
    0.5 * ww + c * loss
}

#[test]
fn crammer_singer_matches_liblinear() {
    let (dir, ds) = digits();
    for c in [0.1, 1.0] {
        let lib = oracle_json(
            &dir,
            "liblinear",
            json!({"s": 4, "c": c, "e": 1e-3, "B": 1}),
        );
        let mut svm = LinearSvm::new(LinearSvmConfig {
            c,
            tol: 1e-3,
            multiclass: Multiclass::CrammerSinger,
            ..Default::default()
        });
        svm.fit(ds.train(), &ds.ytr).unwrap();
        let acc = accuracy(&svm.predict(ds.test()).unwrap(), &ds.yte);
        let lib_acc = lib["accuracy"].as_f64().unwrap();
        let primal = cs_primal(&svm, &ds, c);
        let lib_primal = lib["primal_cs"].as_f64().unwrap();
        let dual = svm.model().unwrap().machines[0].dual_objective;
        println!(
            "CS C={c}: accuracy {acc:.3} vs {lib_acc:.3}; primal {primal:.5} vs {lib_primal:.5}; dual {dual:.5}"
        );
        assert!(
            (acc - lib_acc).abs() <= 0.5,
            "accuracy {acc} vs LIBLINEAR {lib_acc}"
        );
        assert!(
            (primal - lib_primal).abs() <= 1e-3 * lib_primal,
            "primal {primal} vs LIBLINEAR {lib_primal}"
        );
        // Weak duality and a small gap at this tolerance.
        assert!(
            -dual <= primal * (1.0 + 1e-9) && primal + dual <= 1e-2 * primal,
            "primal {primal}, dual {dual}"
        );
    }
}
