//! Bad input, determinism, the cache bound, serialisation and the two-layer classifier.

mod common;

use classifier::*;
use common::*;

fn toy() -> (Vec<f32>, Vec<u32>) {
    let x = vec![0.0, 0.0, 0.1, 0.2, 1.0, 1.0, 0.9, 1.1, 0.0, 1.0, 0.1, 0.9];
    let y = vec![0, 0, 1, 1, 2, 2];
    (x, y)
}

#[test]
fn bad_input_errors_name_field_and_value() {
    let (x, y) = toy();
    let one = vec![3u32; 6];
    let e = LinearSvm::new(LinearSvmConfig::default())
        .fit(view(&x, 2), &one)
        .unwrap_err();
    assert!(matches!(e, Error::OneClass { class: 3 }), "{e}");
    let e = RbfSvm::new(RbfSvmConfig::default())
        .fit(view(&x, 2), &one)
        .unwrap_err();
    assert!(matches!(e, Error::OneClass { class: 3 }), "{e}");

    let mut xn = x.clone();
    xn[5] = f32::NAN;
    let e = LinearSvm::new(LinearSvmConfig::default())
        .fit(view(&xn, 2), &y)
        .unwrap_err();
    assert!(matches!(e, Error::NonFinite { row: 2, col: 1, .. }), "{e}");
    let e = RbfSvm::new(RbfSvmConfig::default())
        .fit(view(&xn, 2), &y)
        .unwrap_err();
    assert!(matches!(e, Error::NonFinite { row: 2, col: 1, .. }), "{e}");

    // 11 values are not whole rows of 2: the view refuses them before the estimator sees them.
    let e = Error::from(MatrixView::new(&x[..11], 2).unwrap_err());
    assert!(
        matches!(e, Error::Shape(ShapeError::PartialRow { len: 11, cols: 2 })),
        "{e}"
    );
    let e = LinearSvm::new(LinearSvmConfig::default())
        .fit(view(&x, 2), &y[..5])
        .unwrap_err();
    assert!(
        matches!(
            e,
            Error::DimensionMismatch {
                expected: 6,
                got: 5,
                ..
            }
        ),
        "{e}"
    );
    let e = RbfSvm::new(RbfSvmConfig::default())
        .fit(view(&x, 3), &y)
        .unwrap_err();
    assert!(matches!(e, Error::DimensionMismatch { .. }), "{e}");
    let e = LinearSvm::new(LinearSvmConfig::default())
        .fit(view(&[], 2), &[])
        .unwrap_err();
    assert!(matches!(e, Error::Empty { .. }), "{e}");

    for c in [0.0, -1.0, f64::NAN] {
        let e = LinearSvm::new(LinearSvmConfig {
            c,
            ..Default::default()
        })
        .fit(view(&x, 2), &y)
        .unwrap_err();
        assert!(e.to_string().starts_with(&format!("c = {c}")), "{e}");
        let e = RbfSvm::new(RbfSvmConfig {
            c,
            ..Default::default()
        })
        .fit(view(&x, 2), &y)
        .unwrap_err();
        assert!(e.to_string().starts_with(&format!("c = {c}")), "{e}");
    }
    for gamma in [0.0, -0.5] {
        let e = RbfSvm::new(RbfSvmConfig {
            gamma,
            ..Default::default()
        })
        .fit(view(&x, 2), &y)
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("gamma = {gamma} must be finite and > 0")
        );
    }
    let e = LinearSvm::new(LinearSvmConfig {
        tol: 0.0,
        ..Default::default()
    })
    .fit(view(&x, 2), &y)
    .unwrap_err();
    assert!(e.to_string().contains("tol = 0"), "{e}");
    let e = LinearSvm::new(LinearSvmConfig {
        bias: Some(-1.0),
        ..Default::default()
    })
    .fit(view(&x, 2), &y)
    .unwrap_err();
    assert!(e.to_string().contains("bias = -1"), "{e}");

    // Predicting before fitting, and with the wrong width.
    assert!(matches!(
        LinearSvm::new(LinearSvmConfig::default()).predict(view(&x, 2)),
        Err(Error::NotFitted)
    ));
    assert!(matches!(
        RbfSvm::new(RbfSvmConfig::default()).predict(view(&x, 2)),
        Err(Error::NotFitted)
    ));
    let mut lin = LinearSvm::new(LinearSvmConfig::default());
    lin.fit(view(&x, 2), &y).unwrap();
    assert!(matches!(
        lin.predict(view(&x, 3)),
        Err(Error::DimensionMismatch { .. })
    ));
    assert!(matches!(
        lin.predict(view(&[0.0, f32::INFINITY], 2)),
        Err(Error::NonFinite { .. })
    ));
    let mut rbf = RbfSvm::new(RbfSvmConfig::default());
    rbf.fit(view(&x, 2), &y).unwrap();
    assert!(matches!(
        rbf.predict(view(&x[..6], 3)),
        Err(Error::DimensionMismatch { .. })
    ));
    assert!(
        rbf.predict_proba(view(&x, 2)).is_err(),
        "probabilities need probability = true"
    );

    // Malformed CSR.
    assert!(FeatureMatrix::csr(&[0, 2], &[1, 0], &[1.0, 1.0], 2).is_err());
    assert!(FeatureMatrix::csr(&[0, 1], &[2], &[1.0], 2).is_err());
    assert!(FeatureMatrix::csr(&[0, 3], &[0], &[1.0], 2).is_err());
}

#[test]
fn training_is_deterministic_across_thread_counts_and_cache_sizes() {
    let ds = scspm_dataset(30, 0, 4, 32, 0.12);
    let fit_both = |threads: usize, cache_mb: f64| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut lin = LinearSvm::new(LinearSvmConfig {
                seed: 5,
                ..Default::default()
            });
            lin.fit(ds.train(), &ds.ytr).unwrap();
            let mut rbf = RbfSvm::new(RbfSvmConfig {
                cache_mb,
                ..Default::default()
            });
            rbf.fit(ds.train(), &ds.ytr).unwrap();
            (lin, rbf)
        })
    };
    let (l1, r1) = fit_both(1, 100.0);
    let (l2, r2) = fit_both(2, 100.0);
    // A cache of two rows (≈ 1 KiB) recomputes rows constantly but must give the same model.
    let (_, r3) = fit_both(2, 0.0005);
    assert_eq!(l1, l2);
    assert_eq!(r1, r2);
    assert_eq!(r1.model(), r3.model());
    // A different seed permutes differently: same optimum, different iterates.
    let mut l4 = LinearSvm::new(LinearSvmConfig {
        seed: 6,
        ..Default::default()
    });
    l4.fit(ds.train(), &ds.ytr).unwrap();
    assert_ne!(l1.model(), l4.model());
}

#[test]
fn binary_decision_sign_and_decision_shapes() {
    let (x, y) = toy();
    let y2: Vec<u32> = y.iter().map(|&c| u32::from(c == 2) + 5).collect(); // classes 5, 6
    let mut lin = LinearSvm::new(LinearSvmConfig::default());
    lin.fit(view(&x, 2), &y2).unwrap();
    let dv = lin.decision_function(view(&x, 2)).unwrap();
    assert_eq!(dv.len(), 6);
    let pred = lin.predict(view(&x, 2)).unwrap();
    for (d, p) in dv.iter().zip(&pred) {
        assert_eq!(*p, if *d > 0.0 { 6 } else { 5 });
    }
    let mut rbf = RbfSvm::new(RbfSvmConfig::default());
    rbf.fit(view(&x, 2), &y).unwrap();
    assert_eq!(rbf.decision_function(view(&x, 2)).unwrap().len(), 6 * 3);
    assert_eq!(rbf.predict(view(&x, 2)).unwrap(), y);
    let mut lin3 = LinearSvm::new(LinearSvmConfig::default());
    lin3.fit(view(&x, 2), &y).unwrap();
    assert_eq!(lin3.decision_function(view(&x, 2)).unwrap().len(), 6 * 3);
}

/// Three categories × 6 grasp point labels; each (category, label) pair is one
/// ScSPM-shaped image class. Returns train/test images with both annotations.
/// Training features, their width, categories and labels; the same for the test images; the
/// geometry table of each category.
type Garments = (
    Vec<f32>,
    usize,
    Vec<u32>,
    Vec<u32>,
    Vec<f32>,
    Vec<u32>,
    Vec<u32>,
    Vec<Vec<[f64; 3]>>,
);

fn garments() -> Garments {
    let (n_cat, n_lab, n_train, n_test) = (3usize, 6usize, 16usize, 10usize);
    let (x, y, d) = scspm_images(11, n_train + n_test, n_cat * n_lab, 32, 150, 0.2);
    let split = n_train * n_cat * n_lab;
    let cat = |c: u32| c / n_lab as u32;
    let lab = |c: u32| c % n_lab as u32 + 1;
    let geometry: Vec<Vec<[f64; 3]>> = (0..n_cat)
        .map(|c| {
            (0..n_lab)
                .map(|l| [l as f64 * 0.1, c as f64, (l % 2) as f64 * 0.05])
                .collect()
        })
        .collect();
    (
        x[..split * d].to_vec(),
        d,
        y[..split].iter().map(|&c| cat(c)).collect(),
        y[..split].iter().map(|&c| lab(c)).collect(),
        x[split * d..].to_vec(),
        y[split..].iter().map(|&c| cat(c)).collect(),
        y[split..].iter().map(|&c| lab(c)).collect(),
        geometry,
    )
}

#[test]
fn two_layer_classifier_end_to_end_and_round_trip() {
    let (xtr, d, ctr, ltr, xte, cte, lte, geometry) = garments();
    let cfg = TwoLayerConfig {
        layer1: RbfSvmConfig {
            c: 10.0,
            gamma: 1.0,
            ..Default::default()
        },
        xi: 0.01,
        ..Default::default()
    };
    let mut clf = TwoLayerClassifier::new(cfg);
    clf.fit(view(&xtr, d), &ctr, &ltr, geometry.clone())
        .unwrap();

    // One grasp = the 10 test images of one (category, label).
    let n_classes = 18;
    let (mut decided, mut right_cat, mut right_label) = (0, 0, 0);
    for class in 0..n_classes {
        let rows: Vec<usize> = (0..cte.len()).filter(|&i| i % n_classes == class).collect();
        let group: Vec<f32> = rows
            .iter()
            .flat_map(|&i| xte[i * d..(i + 1) * d].iter().copied())
            .collect();
        let dec = clf.predict_group(view(&group, d)).unwrap();
        assert_eq!(dec.image_categories.len(), rows.len());
        if let Some(c) = dec.category {
            decided += 1;
            assert!(dec.vote_share >= 0.6);
            assert_eq!(dec.image_labels.len(), rows.len());
            // The continuous estimate is Algorithm 1's final mean, recomputed from what it
            // kept, and the label is the one nearest it.
            let g = &geometry[c as usize];
            let t = classifier::label_pruning_trace(&dec.image_labels, g, 0.01).unwrap();
            assert_eq!(dec.center, Some(t.center));
            assert_eq!(dec.kept_labels, t.kept);
            let n = t.kept.len() as f64;
            let mean: Vec<f64> = (0..3)
                .map(|k| t.kept.iter().map(|&l| g[l as usize - 1][k]).sum::<f64>() / n)
                .collect();
            for k in 0..3 {
                assert!((mean[k] - t.center[k]).abs() < 1e-12);
            }
            if c == cte[rows[0]] {
                right_cat += 1;
                if dec.label == Some(lte[rows[0]]) {
                    right_label += 1;
                }
            }
        } else {
            assert!(dec.label.is_none() && dec.vote_share < 0.6 + 1e-12);
            assert!(dec.center.is_none() && dec.kept_labels.is_empty());
        }
    }
    println!("decided {decided}/18, category right {right_cat}, label right {right_label}");
    assert!(
        decided >= 15 && right_cat >= decided - 1 && right_label >= 12,
        "{decided} {right_cat} {right_label}"
    );

    // Save / load: same decisions.
    let dir = tmpdir("two-layer");
    let path = dir.join("clf.bin");
    clf.save(&path).unwrap();
    let back = TwoLayerClassifier::load(&path).unwrap();
    assert_eq!(back, clf);
    let g: Vec<f32> = xte[..5 * d].to_vec();
    assert_eq!(
        back.predict_group(view(&g, d)).unwrap(),
        clf.predict_group(view(&g, d)).unwrap()
    );

    // Version mismatch, corruption, truncation, foreign files, wrong kind.
    let bytes = std::fs::read(&path).unwrap();
    let mut v2 = bytes.clone();
    v2[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    std::fs::write(&path, &v2).unwrap();
    let e = TwoLayerClassifier::load(&path).unwrap_err();
    assert!(
        matches!(
            e,
            Error::VersionMismatch {
                found,
                expected: FORMAT_VERSION,
                ..
            } if found == FORMAT_VERSION + 1
        ),
        "{e}"
    );
    let mut flipped = bytes.clone();
    let mid = bytes.len() / 2;
    flipped[mid] ^= 0x20;
    std::fs::write(&path, &flipped).unwrap();
    let e = TwoLayerClassifier::load(&path).unwrap_err();
    assert!(e.to_string().contains("checksum mismatch"), "{e}");
    std::fs::write(&path, &bytes[..bytes.len() - 10]).unwrap();
    let e = TwoLayerClassifier::load(&path).unwrap_err();
    assert!(e.to_string().contains("truncated"), "{e}");
    std::fs::write(&path, b"hello world, this is not a classifier").unwrap();
    let e = TwoLayerClassifier::load(&path).unwrap_err();
    assert!(e.to_string().contains("not a drape classifier file"), "{e}");
    let e = TwoLayerClassifier::load(dir.join("missing.bin")).unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e}");
    clf.layer2(0).unwrap().save(&path).unwrap();
    let e = TwoLayerClassifier::load(&path).unwrap_err();
    assert!(e.to_string().contains("holds a linear_svm"), "{e}");
    assert_eq!(&LinearSvm::load(&path).unwrap(), clf.layer2(0).unwrap());
}

#[test]
fn two_layer_input_errors_and_layer1_columns() {
    let (xtr, d, ctr, ltr, xte, _, _, geometry) = garments();
    let mut clf = TwoLayerClassifier::new(TwoLayerConfig::default());
    assert!(matches!(
        clf.predict_group(view(&xte[..d], d)),
        Err(Error::NotFitted)
    ));
    let mut bad = ltr.clone();
    bad[0] = 7;
    let e = clf
        .fit(view(&xtr, d), &ctr, &bad, geometry.clone())
        .unwrap_err();
    assert!(
        matches!(
            e,
            Error::UnknownLabel {
                label: 7,
                n_labels: 6
            }
        ),
        "{e}"
    );
    let e = clf
        .fit(view(&xtr, d), &ctr, &ltr, geometry[..2].to_vec())
        .unwrap_err();
    assert!(matches!(e, Error::Category { category: 2, .. }), "{e}");
    let e = clf
        .fit(view(&xtr, d), &ctr[1..], &ltr, geometry.clone())
        .unwrap_err();
    assert!(matches!(e, Error::DimensionMismatch { .. }), "{e}");
    let e = TwoLayerClassifier::new(TwoLayerConfig {
        vote_threshold: 0.0,
        ..Default::default()
    })
    .fit(view(&xtr, d), &ctr, &ltr, geometry.clone())
    .unwrap_err();
    assert!(e.to_string().contains("vote_threshold = 0"), "{e}");

    // Layer 1 on the 1×1 pyramid level only (k = 32 columns).
    let mut clf = TwoLayerClassifier::new(TwoLayerConfig {
        layer1_features: Layer1Features::Columns { start: 0, len: 32 },
        ..Default::default()
    });
    clf.fit(view(&xtr, d), &ctr, &ltr, geometry).unwrap();
    assert_eq!(clf.layer1().unwrap().model().unwrap().n_features, 32);
    let dec = clf.predict_group(view(&xte[..3 * d], d)).unwrap();
    assert_eq!(dec.image_categories.len(), 3);
    assert!(matches!(
        clf.predict_group(view(&xte[..3 * (d - 1)], d - 1)),
        Err(Error::DimensionMismatch { .. })
    ));
}

/// Label 0 marks an image that trains layer 1 only (a grasp away from every label): layer 2
/// is then the one trained on the labelled images alone, and a category without a labelled
/// image is an error.
#[test]
fn label_zero_images_train_layer1_only() {
    let (xtr, d, ctr, ltr, xte, _, _, geometry) = garments();
    let n = ctr.len();
    // Every third image loses its label.
    let masked: Vec<u32> = (0..n)
        .map(|i| if i % 3 == 0 { 0 } else { ltr[i] })
        .collect();
    let mut clf = TwoLayerClassifier::new(TwoLayerConfig::default());
    clf.fit(view(&xtr, d), &ctr, &masked, geometry.clone())
        .unwrap();
    // Layer 2 of category 0 equals a linear SVM fitted on that category's labelled images.
    let rows: Vec<usize> = (0..n).filter(|&i| ctr[i] == 0 && masked[i] > 0).collect();
    let x0: Vec<f32> = rows
        .iter()
        .flat_map(|&i| xtr[i * d..(i + 1) * d].iter().copied())
        .collect();
    let y0: Vec<u32> = rows.iter().map(|&i| masked[i]).collect();
    let mut own = LinearSvm::new(TwoLayerConfig::default().layer2);
    own.fit(view(&x0, d), &y0).unwrap();
    assert_eq!(clf.layer2(0).unwrap(), &own);
    // Layer 1 saw every image: the same as with the labels intact.
    let mut full = TwoLayerClassifier::new(TwoLayerConfig::default());
    full.fit(view(&xtr, d), &ctr, &ltr, geometry.clone())
        .unwrap();
    assert_eq!(clf.layer1(), full.layer1());
    let dec = clf.predict_group(view(&xte[..4 * d], d)).unwrap();
    assert!(dec.image_labels.iter().all(|&l| l > 0));
    // No labelled image of category 1 at all.
    let none: Vec<u32> = (0..n)
        .map(|i| if ctr[i] == 1 { 0 } else { ltr[i] })
        .collect();
    let e = TwoLayerClassifier::new(TwoLayerConfig::default())
        .fit(view(&xtr, d), &ctr, &none, geometry)
        .unwrap_err();
    assert!(matches!(e, Error::Category { category: 1, .. }), "{e}");
}
