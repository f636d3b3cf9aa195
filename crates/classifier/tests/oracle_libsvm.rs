//! RBF SVM vs. LIBSVM (`libsvm-official`, one thread): same C, γ, tolerance, shrinking.
//! Accuracy within 0.5 points, total support vectors within 2 %, and each pair's
//! dual objective within 1e-3 relative.

mod common;

use classifier::{RbfSvm, RbfSvmConfig};
use common::*;
use serde_json::json;

fn compare(dir: &std::path::Path, ds: &Dataset, c: f64, gamma: f64) -> RbfSvm {
    let lib = oracle_json(
        dir,
        "libsvm",
        json!({"c": c, "g": gamma, "e": 1e-3, "h": 1}),
    );
    let mut svm = RbfSvm::new(RbfSvmConfig {
        c,
        gamma,
        tol: 1e-3,
        ..Default::default()
    });
    svm.fit(ds.train(), &ds.ytr).unwrap();
    let pred = svm.predict(ds.test()).unwrap();
    let acc = accuracy(&pred, &ds.yte);
    let lib_acc = lib["accuracy"].as_f64().unwrap();
    let model = svm.model().unwrap();
    let (nsv, lib_nsv) = (model.n_support() as f64, lib["total_sv"].as_f64().unwrap());
    println!("C={c} γ={gamma}: accuracy {acc:.3} vs {lib_acc:.3} %, nSV {nsv} vs {lib_nsv}");
    assert!(
        (acc - lib_acc).abs() <= 0.5,
        "accuracy {acc} vs LIBSVM {lib_acc}"
    );
    assert!(
        (nsv - lib_nsv).abs() <= 0.02 * lib_nsv,
        "nSV {nsv} vs LIBSVM {lib_nsv}"
    );

    // LIBSVM's pairs follow its own label order; the dual objective is symmetric in
    // the pair's orientation, so pairs are matched as unordered class sets.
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
    let k = labels.len();
    let mut lib_pairs = Vec::new();
    for i in 0..k {
        for j in i + 1..k {
            lib_pairs.push((labels[i].min(labels[j]), labels[i].max(labels[j])));
        }
    }
    assert_eq!(objs.len(), model.pairs.len());
    for p in &model.pairs {
        let key = (model.classes[p.a], model.classes[p.b]);
        let theirs = objs[lib_pairs.iter().position(|&q| q == key).unwrap()];
        let rel = (p.dual_objective - theirs).abs() / theirs.abs();
        assert!(
            rel < 1e-3,
            "pair {key:?}: dual {} vs LIBSVM {theirs}",
            p.dual_objective
        );
    }
    svm
}

#[test]
fn digits_matches_libsvm() {
    let (dir, ds) = digits();
    compare(&dir, &ds, 1.0, 0.1);
    compare(&dir, &ds, 10.0, 0.02);
}

#[test]
fn scspm_shaped_matches_libsvm() {
    let dir = tmpdir("scspm-rbf");
    let ds = scspm_dataset(60, 40, 3, 64, 0.12);
    write_dataset(&dir, &ds);
    compare(&dir, &ds, 1.0, 1.0);
    compare(&dir, &ds, 10.0, 0.5);
}

#[test]
fn platt_probabilities_agree_with_libsvm() {
    let (dir, ds) = digits();
    let lib = oracle_json(
        &dir,
        "libsvm",
        json!({"c": 1.0, "g": 0.1, "e": 1e-3, "h": 1, "b": 1}),
    );
    let mut svm = RbfSvm::new(RbfSvmConfig {
        c: 1.0,
        gamma: 0.1,
        probability: true,
        ..Default::default()
    });
    svm.fit(ds.train(), &ds.ytr).unwrap();
    let p = svm.predict_proba(ds.test()).unwrap();
    let k = 10;
    let labels: Vec<usize> = lib["labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    let lp = lib["probabilities"].as_array().unwrap();
    // The folds of the internal cross-validation differ (random), so probabilities agree
    // only approximately; the mean absolute difference stays small.
    let mut diff = 0.0;
    for (i, row) in p.chunks(k).enumerate() {
        assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-6);
        for (col, &lab) in labels.iter().enumerate() {
            diff += (row[lab] - lp[i][col].as_f64().unwrap()).abs();
        }
    }
    let mad = diff / (p.len() as f64);
    println!("mean |p − p_LIBSVM| = {mad:.4}");
    assert!(mad < 0.01, "mean absolute probability difference {mad}");
    // Most probable class agrees with the vote on nearly every test image.
    let pred = svm.predict(ds.test()).unwrap();
    let agree = p
        .chunks(k)
        .zip(&pred)
        .filter(|(row, c)| {
            row.iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .unwrap()
                .0
                == **c as usize
        })
        .count();
    assert!(
        agree as f64 >= 0.97 * pred.len() as f64,
        "{agree} of {}",
        pred.len()
    );
}
