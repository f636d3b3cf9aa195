//! Lasso coding: analytic solutions, solver agreement, warm starts, determinism, bad input.

use sparse_code::synth::{SiftLikeConfig, sift_like};
use sparse_code::{
    Codebook, Encoder, Error, LassoConfig, Solver, duality_gap, encode, encode_warm,
};

fn data(k: usize, n: usize, seed: u64) -> (Codebook, Vec<f32>) {
    let all = sift_like(
        k + n,
        &SiftLikeConfig {
            seed,
            ..Default::default()
        },
    );
    (
        Codebook::from_unnormalized(k, 128, all[..k * 128].to_vec()).unwrap(),
        all[k * 128..].to_vec(),
    )
}

/// With an orthonormal dictionary the Lasso decouples: w = soft(Dx, λ) (or max(Dx − λ, 0)).
#[test]
fn orthonormal_dictionary_gives_soft_thresholding() {
    let d = 16;
    // A rotation: Householder reflection of the identity, I − 2vvᵀ/‖v‖².
    let v: Vec<f64> = (0..d).map(|i| (i as f64 * 0.7).sin() + 0.3).collect();
    let vv: f64 = v.iter().map(|a| a * a).sum();
    let mut atoms = vec![0.0f32; d * d];
    for i in 0..d {
        for j in 0..d {
            atoms[i * d + j] = ((if i == j { 1.0 } else { 0.0 }) - 2.0 * v[i] * v[j] / vv) as f32;
        }
    }
    let cb = Codebook::from_unnormalized(d, d, atoms).unwrap();
    let x: Vec<f32> = (0..3 * d)
        .map(|i| ((i * 37 % 11) as f32 - 5.0) * 0.1)
        .collect();
    for non_negative in [false, true] {
        for solver in [Solver::ActiveSet, Solver::Fista, Solver::Ista] {
            let cfg = LassoConfig {
                lambda: 0.12,
                solver,
                non_negative,
                tol: 1e-9,
                ..Default::default()
            };
            let dense = encode(&cb, &x, &cfg).unwrap().to_dense();
            for s in 0..3 {
                for j in 0..d {
                    let c: f64 = (0..d)
                        .map(|t| cb.atom(j)[t] as f64 * x[s * d + t] as f64)
                        .sum();
                    let expect = if non_negative {
                        (c - 0.12).max(0.0)
                    } else {
                        c.signum() * (c.abs() - 0.12).max(0.0)
                    };
                    let got = dense[s * d + j] as f64;
                    assert!(
                        (got - expect).abs() < 1e-5,
                        "{solver:?} nn={non_negative}: {got} vs {expect}"
                    );
                }
            }
        }
    }
}

#[test]
fn fista_and_ista_reach_the_active_set_objective() {
    let (cb, x) = data(128, 40, 3);
    let lambda = 0.1;
    let exact_cfg = LassoConfig {
        lambda,
        ..Default::default()
    };
    let exact = encode(&cb, &x, &exact_cfg).unwrap();
    let p_exact = exact.objectives(&cb, &x, lambda);
    for solver in [Solver::Fista, Solver::Ista] {
        let cfg = LassoConfig {
            lambda,
            solver,
            tol: 1e-7,
            max_iter: 400_000,
            ..Default::default()
        };
        let codes = encode(&cb, &x, &cfg).unwrap();
        assert!(
            codes.max_gap() <= 2e-7,
            "{solver:?} gap {}",
            codes.max_gap()
        );
        for (i, (p, q)) in codes
            .objectives(&cb, &x, lambda)
            .iter()
            .zip(&p_exact)
            .enumerate()
        {
            // Each is within its gap of the optimum, so they agree to about 1e-6.
            assert!((p - q).abs() <= 2e-6 * q, "{solver:?} code {i}: {p} vs {q}");
        }
    }
}

/// The gap each code reports is an independent f64 recomputation's within rounding.
#[test]
fn certified_gaps_match_independent_recomputation() {
    let (cb, x) = data(256, 50, 4);
    for non_negative in [false, true] {
        let cfg = LassoConfig {
            lambda: 0.15,
            non_negative,
            ..Default::default()
        };
        let codes = encode(&cb, &x, &cfg).unwrap();
        for i in 0..codes.n {
            let (idx, val) = codes.row(i);
            let g = duality_gap(
                &cb,
                &x[i * 128..(i + 1) * 128],
                idx,
                val,
                cfg.lambda,
                non_negative,
            );
            assert!(g <= 2.0 * cfg.tol, "code {i}: gap {g}");
            assert!(idx.windows(2).all(|w| w[0] < w[1]));
            if non_negative {
                assert!(val.iter().all(|&v| v > 0.0));
            }
        }
    }
}

#[test]
fn warm_start_from_the_solution_reproduces_it() {
    let (cb, x) = data(256, 60, 6);
    let cfg = LassoConfig {
        lambda: 0.15,
        ..Default::default()
    };
    let cold = encode(&cb, &x, &cfg).unwrap();
    let warm = encode_warm(&cb, &x, &cfg, &cold).unwrap();
    let (a, b) = (
        cold.mean_objective(&cb, &x, 0.15),
        warm.mean_objective(&cb, &x, 0.15),
    );
    assert!((a - b).abs() <= 1e-9 * a);
    // A warm start from a perturbed codebook's codes converges to the same optimum.
    let mut atoms = cb.atoms.clone();
    atoms
        .iter_mut()
        .enumerate()
        .for_each(|(i, v)| *v += 0.01 * ((i % 7) as f32 - 3.0) / 3.0);
    let other = Codebook::from_unnormalized(cb.k, cb.d, atoms).unwrap();
    let init = encode(&other, &x, &cfg).unwrap();
    let fista = LassoConfig {
        solver: Solver::Fista,
        max_iter: 100_000,
        ..cfg.clone()
    };
    for c in [&cfg, &fista] {
        let w = encode_warm(&cb, &x, c, &init).unwrap();
        let m = w.mean_objective(&cb, &x, 0.15);
        assert!((m - a).abs() <= 2e-6 * a, "{:?}: {m} vs {a}", c.solver);
    }
}

#[test]
fn codes_do_not_depend_on_thread_count_or_block_size() {
    let (cb, x) = data(256, 700, 8);
    let cfg = LassoConfig::default();
    let run = |threads: usize, bs: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            encode(
                &cb,
                &x,
                &LassoConfig {
                    batch_size: bs,
                    ..cfg.clone()
                },
            )
            .unwrap()
        })
    };
    let one = run(1, 256);
    assert_eq!(one, run(2, 256));
    assert_eq!(one, run(3, 256));
    // Block size changes only how the GEMM is split, not the per-descriptor solve.
    let other = run(2, 100);
    assert_eq!(one.indices, other.indices);
}

#[test]
fn bad_input_is_rejected_with_a_named_error() {
    let (cb, x) = data(32, 4, 9);
    let cfg = LassoConfig::default();
    let err = |r: Result<sparse_code::Codes, Error>| r.unwrap_err().to_string();
    let e = err(encode(&cb, &x[..130], &cfg));
    assert!(e.contains("dimension mismatch") && e.contains("130"), "{e}");
    let mut bad = x.clone();
    bad[5] = f32::NAN;
    let e = err(encode(&cb, &bad, &cfg));
    assert!(e.contains("non-finite") && e.contains("index 5"), "{e}");
    for lambda in [0.0, -1.0, f32::NAN] {
        let e = err(encode(
            &cb,
            &x,
            &LassoConfig {
                lambda,
                ..cfg.clone()
            },
        ));
        assert!(e.contains("lambda") && e.contains("> 0"), "{e}");
    }
    let e = err(encode(&cb, &[], &cfg));
    assert!(e.contains("empty input"), "{e}");
    let e = err(encode(
        &cb,
        &x,
        &LassoConfig {
            tol: 0.0,
            ..cfg.clone()
        },
    ));
    assert!(e.contains("tol"), "{e}");
    let e = err(encode(
        &cb,
        &x,
        &LassoConfig {
            max_iter: 0,
            ..cfg.clone()
        },
    ));
    assert!(e.contains("max_iter"), "{e}");
    let e = err(encode(
        &cb,
        &x,
        &LassoConfig {
            batch_size: 0,
            ..cfg.clone()
        },
    ));
    assert!(e.contains("batch_size"), "{e}");
    // Zero atoms.
    let e = Codebook::from_unnormalized(0, 128, vec![])
        .unwrap_err()
        .to_string();
    assert!(e.contains("k = 0"), "{e}");
    let zero = Codebook {
        k: 0,
        d: 128,
        atoms: vec![],
    };
    assert!(err(encode(&zero, &x, &cfg)).contains("k = 0"));
    let e = Codebook::from_unnormalized(2, 2, vec![1.0, 0.0, 0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("atom 1"), "{e}");
    let e = Codebook::new(1, 2, vec![2.0, 0.0]).unwrap_err().to_string();
    assert!(e.contains("unit-norm"), "{e}");
    // Warm start of the wrong shape.
    let codes = encode(&cb, &x, &cfg).unwrap();
    let e = Encoder::new(&cb, &cfg)
        .unwrap()
        .encode_warm(&x[..128], &codes)
        .unwrap_err()
        .to_string();
    assert!(e.contains("warm-start"), "{e}");
}

#[test]
fn zero_descriptor_has_zero_code() {
    let (cb, _) = data(32, 1, 10);
    let codes = encode(&cb, &[0.0; 128], &LassoConfig::default()).unwrap();
    assert_eq!(codes.nnz(), 0);
    assert_eq!(codes.gap, vec![0.0]);
}
