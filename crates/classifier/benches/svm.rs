//! Criterion benches: pooling, linear / RBF SVM training and prediction on
//! ScSPM-shaped data generated with this crate's own pyramid pooling.

use std::time::Duration;

use classifier::*;
use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` images of `n_desc` descriptors, codes over `k` atoms (3 non-zeros each).
fn images(n: usize, n_classes: usize, k: usize, n_desc: usize) -> (Vec<f32>, Vec<u32>, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let cfg = PyramidConfig::default();
    let prefs: Vec<Vec<u32>> = (0..n_classes * 16)
        .map(|_| (0..4).map(|_| rng.random_range(0..k as u32)).collect())
        .collect();
    let mut x = Vec::new();
    let mut y = Vec::new();
    for i in 0..n {
        let c = i % n_classes;
        let (mut pos, mut dense) = (Vec::new(), vec![0.0f32; n_desc * k]);
        for t in 0..n_desc {
            let p = [rng.random::<f32>(), rng.random::<f32>()];
            let cell = ((p[1] * 4.0) as usize).min(3) * 4 + ((p[0] * 4.0) as usize).min(3);
            for _ in 0..3 {
                let a = if rng.random::<f64>() < 0.1 {
                    prefs[c * 16 + cell][rng.random_range(0..4)]
                } else {
                    rng.random_range(0..k as u32)
                };
                dense[t * k + a as usize] = rng.random::<f32>() * 2.0 - 1.0;
            }
            pos.push(p);
        }
        x.extend(
            spatial_pyramid_pool(
                CodesView::Dense(MatrixView::new(&dense, k).unwrap()),
                &pos,
                &cfg,
            )
            .unwrap(),
        );
        y.push(c as u32);
    }
    (x, y, cfg.output_dim(k))
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("classifier");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_secs(1));

    // Pooling one image: 600 descriptors, k = 1024 (21,504 output dims).
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let k = 1024;
    let (mut indptr, mut indices, mut values, mut pos) = (vec![0usize], vec![], vec![], vec![]);
    for _ in 0..600 {
        let mut a: Vec<u32> = (0..5).map(|_| rng.random_range(0..k as u32)).collect();
        a.sort_unstable();
        a.dedup();
        for j in a {
            indices.push(j);
            values.push(rng.random::<f32>() - 0.5);
        }
        indptr.push(indices.len());
        pos.push([rng.random::<f32>(), rng.random::<f32>()]);
    }
    let cfg = PyramidConfig::default();
    g.bench_function("pool_600desc_k1024", |b| {
        b.iter(|| {
            spatial_pyramid_pool(
                CodesView::Csr {
                    indptr: &indptr,
                    indices: &indices,
                    values: &values,
                    k,
                },
                &pos,
                &cfg,
            )
            .unwrap()
        })
    });

    // Linear: 500 images × 21,504 dims, 10 classes.
    let (x, y, d) = images(600, 10, 1024, 150);
    let (xtr, ytr, xte) = (&x[..500 * d], &y[..500], &x[500 * d..]);
    g.bench_function("linear_fit_500x21504_10cls", |b| {
        b.iter(|| {
            let mut s = LinearSvm::new(LinearSvmConfig::default());
            s.fit(MatrixView::new(xtr, d).unwrap(), ytr).unwrap();
            s
        })
    });
    // One-vs-rest over 50 classes (a large label set's class count): the joint solver (default)
    // against the one-class-at-a-time loop, side by side.
    let (x50, y50, _) = images(1000, 50, 1024, 150);
    for (name, solver) in [
        ("linear_fit_1000x21504_50cls_joint", LinearSolver::DualCd),
        (
            "linear_fit_1000x21504_50cls_per_class",
            LinearSolver::DualCdPerClass,
        ),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut s = LinearSvm::new(LinearSvmConfig {
                    solver,
                    ..Default::default()
                });
                s.fit(MatrixView::new(&x50, d).unwrap(), &y50).unwrap();
                s
            })
        });
    }
    let mut lin = LinearSvm::new(LinearSvmConfig::default());
    lin.fit(MatrixView::new(xtr, d).unwrap(), ytr).unwrap();
    g.bench_function("linear_predict_100x21504_10cls", |b| {
        b.iter(|| lin.predict(MatrixView::new(xte, d).unwrap()).unwrap())
    });

    // RBF: 300 images × 21,504 dims, 3 classes (the paper-scale RBF shape, halved).
    let (x3, y3, _) = images(400, 3, 1024, 150);
    let (xtr3, ytr3, xte3) = (&x3[..300 * d], &y3[..300], &x3[300 * d..]);
    g.bench_function("rbf_fit_300x21504_3cls", |b| {
        b.iter(|| {
            let mut s = RbfSvm::new(RbfSvmConfig::default());
            s.fit(MatrixView::new(xtr3, d).unwrap(), ytr3).unwrap();
            s
        })
    });
    let mut rbf = RbfSvm::new(RbfSvmConfig::default());
    rbf.fit(MatrixView::new(xtr3, d).unwrap(), ytr3).unwrap();
    g.bench_function("rbf_predict_100x21504_3cls", |b| {
        b.iter(|| rbf.predict(MatrixView::new(xte3, d).unwrap()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
