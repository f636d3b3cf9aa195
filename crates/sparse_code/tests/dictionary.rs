//! Online dictionary learning: monotone progress, constraints, determinism, streaming, errors.

use sparse_code::synth::{SiftLikeConfig, sift_like};
use sparse_code::{Codebook, DictConfig, DictionaryLearner, SparseCodeError};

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
            learner.partial_fit(&x[..128 * D], D).unwrap();
        } else {
            for b in x.chunks(128 * D) {
                learner.partial_fit(b, D).unwrap();
            }
        }
        let codes = learner.transform(&x).unwrap();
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
            l.fit(&x, 1500, D).unwrap().clone()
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
    a.fit(&x, 1000, D).unwrap();
    let mut b = DictionaryLearner::with_init(c, init).unwrap();
    for batch in x.chunks(128 * D) {
        b.partial_fit(batch, D).unwrap();
    }
    assert_eq!(a.codebook().unwrap(), b.codebook().unwrap());
    assert_eq!(a.batch_costs(), b.batch_costs());
}

#[test]
fn unused_atoms_are_resampled() {
    // Duplicated atoms: only one of each pair can be used, the other is resampled.
    let x = sift_like(
        600,
        &SiftLikeConfig {
            seed: 9,
            ..Default::default()
        },
    );
    let mut atoms = x[..8 * D].to_vec();
    atoms.extend_from_slice(&x[..8 * D]);
    let init = Codebook::from_unnormalized(16, D, atoms).unwrap();
    let mut l = DictionaryLearner::with_init(
        DictConfig {
            shuffle: false,
            ..cfg(16)
        },
        init,
    )
    .unwrap();
    l.fit(&x, 600, D).unwrap();
    assert!(l.n_resampled() > 0);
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
    assert!(matches!(l.codebook(), Err(SparseCodeError::NotFitted)));
    assert!(l.transform(&[0.0; D]).is_err());
    assert!(
        l.partial_fit(&[], D)
            .unwrap_err()
            .to_string()
            .contains("empty")
    );
    assert!(
        l.fit(&[0.5; 100], 1, D)
            .unwrap_err()
            .to_string()
            .contains("dimension mismatch")
    );
    let mut nan = vec![0.1f32; 2 * D];
    nan[3] = f32::INFINITY;
    assert!(
        l.partial_fit(&nan, D)
            .unwrap_err()
            .to_string()
            .contains("non-finite")
    );
    assert!(
        l.fit(&[0.0; 4 * D], 4, D)
            .unwrap_err()
            .to_string()
            .contains("non-zero descriptors")
    );
    let x = sift_like(20, &SiftLikeConfig::default());
    l.partial_fit(&x, D).unwrap();
    assert!(
        l.partial_fit(&x[..64], 64)
            .unwrap_err()
            .to_string()
            .contains("dimension")
    );
}
