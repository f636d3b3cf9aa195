//! Online dictionary learning: monotone progress, constraints, determinism, streaming, errors.

use sparse_code::synth::{SiftLikeConfig, sift_like};
use sparse_code::{Codebook, DictConfig, DictionaryLearner, Error, MatrixView};

const D: usize = 128;

fn cfg(k: usize) -> DictConfig {
    DictConfig {
        n_atoms: k,
        batch_size: 128,
        seed: 3,
        ..Default::default()
    }
}

#[test]
fn objective_decreases_over_passes_and_atoms_stay_unit_norm() {
    let n = 4000;
    let x = sift_like(
        n,
        &SiftLikeConfig {
            seed: 21,
            n_clusters: 64,
            ..Default::default()
        },
    );
    let mut learner = DictionaryLearner::new(cfg(64)).unwrap();
    let mut objectives = Vec::new();
    // Pass 0 is the initial codebook (drawn from the data), then one pass per iteration.
    for pass in 0..4 {
        if pass == 0 {
            learner
                .partial_fit(MatrixView::new(&x[..128 * D], D).unwrap())
                .unwrap();
        } else {
            for b in x.chunks(128 * D) {
                learner.partial_fit(MatrixView::new(b, D).unwrap()).unwrap();
            }
        }
        let codes = learner.transform(MatrixView::new(&x, D).unwrap()).unwrap();
        objectives.push(codes.mean_objective(learner.codebook().unwrap(), &x, 0.15));
    }
    for w in objectives.windows(2) {
        assert!(
            w[1] < w[0],
            "objective did not decrease over passes: {objectives:?}"
        );
    }
    let cb = learner.codebook().unwrap();
    for j in 0..cb.k {
        let norm: f32 = cb.atom(j).iter().map(|v| v * v).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-5, "atom {j}: norm {norm}");
    }
    assert_eq!(learner.n_steps(), 1 + 3 * n.div_ceil(128));
}

#[test]
fn fit_is_deterministic_for_seed_and_thread_count() {
    let x = sift_like(
        1500,
        &SiftLikeConfig {
            seed: 2,
            ..Default::default()
        },
    );
    let run = |seed: u64, threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut l = DictionaryLearner::new(DictConfig {
                seed,
                n_passes: 2,
                ..cfg(48)
            })
            .unwrap();
            l.fit(MatrixView::with_shape(&x, 1500, D).unwrap())
                .unwrap()
                .clone()
        })
    };
    let a = run(1, 2);
    assert_eq!(a, run(1, 2));
    assert_ne!(a, run(2, 2));
    let b = run(1, 1);
    assert_eq!(b, run(1, 1));
}

#[test]
fn fit_from_init_matches_manual_partial_fit_stream() {
    let x = sift_like(
        1000,
        &SiftLikeConfig {
            seed: 4,
            ..Default::default()
        },
    );
    let init = Codebook::from_unnormalized(32, D, x[..32 * D].to_vec()).unwrap();
    let c = DictConfig {
        shuffle: false,
        ..cfg(32)
    };
    let mut a = DictionaryLearner::with_init(c.clone(), init.clone()).unwrap();
    a.fit(MatrixView::with_shape(&x, 1000, D).unwrap()).unwrap();
    let mut b = DictionaryLearner::with_init(c, init).unwrap();
    for batch in x.chunks(128 * D) {
        b.partial_fit(MatrixView::new(batch, D).unwrap()).unwrap();
    }
    assert_eq!(a.codebook().unwrap(), b.codebook().unwrap());
    assert_eq!(a.batch_costs(), b.batch_costs());
}

/// Descriptors living on the first 64 dimensions, and a codebook of 8 of them plus 8 unit
/// atoms on the other 64 dimensions, which no descriptor can use (zero correlation).
fn unusable_atoms_learner(warmup: usize) -> (DictionaryLearner, Vec<f32>) {
    let mut x = sift_like(
        600,
        &SiftLikeConfig {
            seed: 9,
            ..Default::default()
        },
    );
    for row in x.chunks_mut(D) {
        row[64..].fill(0.0);
    }
    let mut atoms = x[..8 * D].to_vec();
    for j in 0..8 {
        let mut e = vec![0.0f32; D];
        e[64 + j] = 1.0;
        atoms.extend_from_slice(&e);
    }
    let init = Codebook::from_unnormalized(16, D, atoms).unwrap();
    let l = DictionaryLearner::with_init(
        DictConfig {
            shuffle: false,
            resample_warmup: warmup,
            ..cfg(16)
        },
        init,
    )
    .unwrap();
    (l, x)
}

fn off_support_mass(cb: &Codebook, j: usize) -> f32 {
    cb.atom(j)[64..].iter().map(|v| v * v).sum()
}

#[test]
fn unused_atoms_are_resampled() {
    let (mut l, x) = unusable_atoms_learner(0);
    l.partial_fit(MatrixView::new(&x[..128 * D], D).unwrap())
        .unwrap();
    assert_eq!(l.n_resampled(), 8);
    // Replaced by descriptors: the atoms now lie (up to the 1 % noise) where the data is.
    let cb = l.codebook().unwrap();
    for j in 8..16 {
        assert!(off_support_mass(cb, j) < 0.01, "atom {j} not resampled");
    }
}

/// Regression: resampling from the first batch on replaced most of a large codebook (atoms
/// unused only because one batch of 256 descriptors cannot use 1024 atoms) by copies of that
/// batch's descriptors, which cost ≈ 0.5 % of held-out objective on real dense SIFT
/// (BENCHMARKS.md). Before `resample_warmup` descriptors, unused atoms are kept.
#[test]
fn no_resampling_before_warmup() {
    let (mut l, x) = unusable_atoms_learner(10_000);
    l.fit(MatrixView::with_shape(&x, 600, D).unwrap()).unwrap();
    assert_eq!(l.n_resampled(), 0);
    let cb = l.codebook().unwrap();
    for j in 8..16 {
        assert_eq!(off_support_mass(cb, j), 1.0, "atom {j} changed");
    }
    // Resampling starts with the first batch after `warmup` descriptors (batch 128: the 4th).
    let (mut l, x) = unusable_atoms_learner(3 * 128);
    for (t, batch) in x.chunks(128 * D).enumerate() {
        l.partial_fit(MatrixView::new(batch, D).unwrap()).unwrap();
        if t < 3 {
            assert_eq!(l.n_resampled(), 0, "resampled during warm-up at step {t}");
        } else if t == 3 {
            assert_eq!(l.n_resampled(), 8);
        }
    }
}

#[test]
fn forgetting_schedule_matches_spams_train_dl() {
    use sparse_code::dictionary::spams_forgetting_factor as beta;
    // SPAMS trainDL (modeParam AUTO): scal = (num_elem + 1 − b)/(num_elem + 1),
    // num_elem = t·b for t < b, b² + t − b after.
    let b = 256usize;
    assert_eq!(beta(0, b), 1.0);
    assert!((beta(1, b) - 1.0 / 257.0).abs() < 1e-15);
    assert!((beta(2, b) - 257.0 / 513.0).abs() < 1e-15);
    let nb = (b * b + 300 - b) as f64;
    assert!((beta(300, b) - (nb + 1.0 - 256.0) / (nb + 1.0)).abs() < 1e-15);
    // Weight of batch s after step t is Π_{u=s+1..t} β_u ≈ s/t for t < b (ρ = 1).
    let w = |s: usize, t: usize| ((s + 1)..=t).map(|u| beta(u, b)).product::<f64>();
    assert!((w(10, 100) - 0.1).abs() < 1e-3, "{}", w(10, 100));
    assert!(w(0, 100) < 1e-4);
    for t in 1..2 * b {
        let v = beta(t, b);
        assert!(v > 0.0 && v < 1.0, "β_{t} = {v}");
    }
    assert_eq!(beta(5, 1), 5.0 / 6.0);
}

#[test]
fn bad_input_is_rejected() {
    let err = |c: DictConfig| DictionaryLearner::new(c).err().unwrap().to_string();
    assert!(
        err(DictConfig {
            n_atoms: 0,
            ..cfg(8)
        })
        .contains("n_atoms = 0")
    );
    assert!(
        err(DictConfig {
            batch_size: 0,
            ..cfg(8)
        })
        .contains("batch_size")
    );
    assert!(
        err(DictConfig {
            lambda: 0.0,
            ..cfg(8)
        })
        .contains("lambda = 0")
    );
    assert!(
        err(DictConfig {
            forgetting_factor: Some(1.5),
            ..cfg(8)
        })
        .contains("forgetting_factor")
    );
    assert!(
        err(DictConfig {
            n_passes: 0,
            ..cfg(8)
        })
        .contains("n_passes")
    );
    let mut l = DictionaryLearner::new(cfg(8)).unwrap();
    assert!(matches!(l.codebook(), Err(Error::NotFitted)));
    assert!(l.transform(MatrixView::new(&[0.0; D], D).unwrap()).is_err());
    assert!(
        l.partial_fit(MatrixView::new(&[], D).unwrap())
            .unwrap_err()
            .to_string()
            .contains("empty")
    );
    // 100 values are not one descriptor: the view refuses them before the learner sees them.
    let e = Error::from(MatrixView::with_shape(&[0.5; 100], 1, D).unwrap_err());
    assert!(matches!(e, Error::Shape(_)), "{e}");
    assert!(
        e.to_string().contains("100 values are not 1 rows of 128"),
        "{e}"
    );
    let mut nan = vec![0.1f32; 2 * D];
    nan[3] = f32::INFINITY;
    assert!(
        l.partial_fit(MatrixView::new(&nan, D).unwrap())
            .unwrap_err()
            .to_string()
            .contains("non-finite")
    );
    assert!(
        l.fit(MatrixView::with_shape(&[0.0; 4 * D], 4, D).unwrap())
            .unwrap_err()
            .to_string()
            .contains("non-zero descriptors")
    );
    let x = sift_like(20, &SiftLikeConfig::default());
    l.partial_fit(MatrixView::new(&x, D).unwrap()).unwrap();
    assert!(
        l.partial_fit(MatrixView::new(&x[..64], 64).unwrap())
            .unwrap_err()
            .to_string()
            .contains("dimension")
    );
}

#[test]
fn the_learner_under_the_estimator_contract_is_its_inherent_methods() {
    use sparse_code::{Transform, Unsupervised};
    let x = sift_like(
        600,
        &SiftLikeConfig {
            seed: 5,
            n_clusters: 16,
            ..Default::default()
        },
    );
    let m = MatrixView::new(&x, D).unwrap();
    let mut a = DictionaryLearner::new(cfg(16)).unwrap();
    Unsupervised::fit(&mut a, m).unwrap();
    let mut b = DictionaryLearner::new(cfg(16)).unwrap();
    b.fit(m).unwrap();
    assert_eq!(a.codebook().unwrap(), b.codebook().unwrap());
    let (ca, cb) = (
        Transform::transform(&a, m.slice_rows(0, 50)).unwrap(),
        b.transform(m.slice_rows(0, 50)).unwrap(),
    );
    assert_eq!(ca, cb);
    assert_eq!(ca.n, 50);
    // Rows of another length than the atoms' are refused, naming both.
    let short = vec![0.5f32; 64];
    assert!(matches!(
        a.transform(MatrixView::new(&short, 64).unwrap()),
        Err(Error::DimensionMismatch {
            got: 64,
            expected: 128,
            ..
        })
    ));
}
