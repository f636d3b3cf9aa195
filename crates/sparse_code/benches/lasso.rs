//! Criterion benches of Lasso coding and one dictionary-learning step, single-threaded, on
//! SIFT-like synthetic descriptors (k = 1024, λ = 0.15). Peer comparisons: peer_compare.py.

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use sparse_code::synth::{SiftLikeConfig, sift_like};
use sparse_code::{
    Codebook, DictConfig, DictionaryLearner, Encoder, LassoConfig, MatrixView, Solver,
};

fn setup(k: usize, n: usize) -> (Codebook, Vec<f32>) {
    let all = sift_like(
        k + n,
        &SiftLikeConfig {
            seed: 3,
            ..Default::default()
        },
    );
    (
        Codebook::from_unnormalized(k, 128, all[..k * 128].to_vec()).unwrap(),
        all[k * 128..].to_vec(),
    )
}

fn benches(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (cb, x) = setup(1024, 2000);
    let mut g = c.benchmark_group("lasso_k1024_1thread");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_secs(1));
    let cfg = LassoConfig::default();
    let enc = Encoder::new(&cb, &cfg).unwrap();
    g.bench_function("active_set_2000_descriptors", |b| {
        b.iter(|| pool.install(|| enc.encode(&x).unwrap()))
    });
    g.finish();

    // ISTA/FISTA converge slowly on coherent SIFT dictionaries (L = λ_max(G) is large), so they
    // are benchmarked on a small problem next to the exact solver on the same problem.
    let (cb_s, x_s) = setup(256, 64);
    let mut g = c.benchmark_group("lasso_k256_64desc_1thread");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_secs(1));
    for (name, solver) in [
        ("active_set", Solver::ActiveSet),
        ("fista", Solver::Fista),
        ("ista", Solver::Ista),
    ] {
        let c = LassoConfig {
            solver,
            tol: 1e-4,
            max_iter: 100_000,
            ..cfg.clone()
        };
        let enc = Encoder::new(&cb_s, &c).unwrap();
        g.bench_function(format!("{name}_tol1e-4"), |b| {
            b.iter(|| pool.install(|| enc.encode(&x_s).unwrap()))
        });
    }
    g.finish();

    let mut g = c.benchmark_group("dictionary_k1024_1thread");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(5))
        .warm_up_time(Duration::from_secs(1));
    let batch = &x[..256 * 128];
    g.bench_function("partial_fit_batch256", |b| {
        b.iter_batched(
            || DictionaryLearner::with_init(DictConfig::default(), cb.clone()).unwrap(),
            |mut l| pool.install(|| l.partial_fit(MatrixView::new(batch, 128).unwrap()).unwrap()),
            criterion::BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(lasso, benches);
criterion_main!(lasso);
