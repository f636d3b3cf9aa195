//! Driver of the side-by-side peer benchmark (scripts/peer_bench.py).
//!
//! `svm_peer gen-scspm DIR N_TRAIN_PER_CLASS N_TEST_PER_CLASS N_CLASSES K SIGNAL`
//!     writes an ScSPM-shaped data set (pooled with this crate, 21·K dims).
//! `svm_peer train DIR linear C TOL REPEATS` / `svm_peer train DIR rbf C GAMMA TOL REPEATS`
//!     (`linear-per-class` instead of `linear`: the one-class-at-a-time dual CD)
//!     trains on DIR's train split (best of REPEATS), predicts the test split, prints JSON.

use std::path::Path;
use std::time::Instant;

use classifier::{
    CodesView, LinearSolver, LinearSvm, LinearSvmConfig, MatrixView, PyramidConfig, RbfSvm,
    RbfSvmConfig, spatial_pyramid_pool,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn write(p: &Path, bytes: Vec<u8>) {
    std::fs::write(p, bytes).unwrap();
}
fn rf32(p: &Path) -> Vec<f32> {
    std::fs::read(p)
        .unwrap()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}
fn ru32(p: &Path) -> Vec<u32> {
    std::fs::read(p)
        .unwrap()
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn generate(dir: &Path, n_tr: usize, n_te: usize, n_classes: usize, k: usize, signal: f64) {
    std::fs::create_dir_all(dir).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let prefs: Vec<Vec<Vec<u32>>> = (0..n_classes)
        .map(|_| {
            (0..16)
                .map(|_| (0..4).map(|_| rng.random_range(0..k as u32)).collect())
                .collect()
        })
        .collect();
    let cfg = PyramidConfig::default();
    let d = cfg.output_dim(k);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for i in 0..(n_tr + n_te) * n_classes {
        let c = i % n_classes;
        let (mut pos, mut indptr, mut idx, mut val) = (vec![], vec![0usize], vec![], vec![]);
        for _ in 0..150 {
            let p = [rng.random::<f32>(), rng.random::<f32>()];
            let cell = ((p[1] * 4.0) as usize).min(3) * 4 + ((p[0] * 4.0) as usize).min(3);
            let mut atoms: Vec<u32> = (0..3)
                .map(|_| {
                    if rng.random::<f64>() < signal {
                        prefs[c][cell][rng.random_range(0..4)]
                    } else {
                        rng.random_range(0..k as u32)
                    }
                })
                .collect();
            atoms.sort_unstable();
            atoms.dedup();
            for a in atoms {
                idx.push(a);
                let m = -(1.0 - rng.random::<f64>()).ln();
                val.push(if rng.random::<bool>() { m } else { -m } as f32);
            }
            indptr.push(idx.len());
            pos.push(p);
        }
        let codes = CodesView::Csr {
            indptr: &indptr,
            indices: &idx,
            values: &val,
            k,
        };
        x.extend(spatial_pyramid_pool(codes, &pos, &cfg).unwrap());
        y.push(c as u32);
    }
    let split = n_tr * n_classes;
    let b = |v: &[f32]| v.iter().flat_map(|f| f.to_le_bytes()).collect::<Vec<u8>>();
    let bu = |v: &[u32]| v.iter().flat_map(|f| f.to_le_bytes()).collect::<Vec<u8>>();
    write(&dir.join("X_train.f32"), b(&x[..split * d]));
    write(&dir.join("X_test.f32"), b(&x[split * d..]));
    write(&dir.join("y_train.u32"), bu(&y[..split]));
    write(&dir.join("y_test.u32"), bu(&y[split..]));
    let meta = format!(
        "{{\"n_train\": {split}, \"n_test\": {}, \"d\": {d}}}",
        y.len() - split
    );
    std::fs::write(dir.join("meta.json"), meta).unwrap();
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let dir = Path::new(&a[2]);
    match a[1].as_str() {
        "gen-scspm" => generate(
            dir,
            a[3].parse().unwrap(),
            a[4].parse().unwrap(),
            a[5].parse().unwrap(),
            a[6].parse().unwrap(),
            a[7].parse().unwrap(),
        ),
        "train" => {
            let meta = std::fs::read_to_string(dir.join("meta.json")).unwrap();
            let d: usize = meta
                .split("\"d\":")
                .nth(1)
                .unwrap()
                .trim()
                .trim_end_matches('}')
                .trim()
                .parse()
                .unwrap();
            let (xtr, ytr, xte, yte) = (
                rf32(&dir.join("X_train.f32")),
                ru32(&dir.join("y_train.u32")),
                rf32(&dir.join("X_test.f32")),
                ru32(&dir.join("y_test.u32")),
            );
            let c: f64 = a[4].parse().unwrap();
            let (mut best, mut pred_s, mut pred, mut extra) =
                (f64::INFINITY, 0.0, vec![], String::new());
            let repeats: usize = a.last().unwrap().parse().unwrap();
            for _ in 0..repeats {
                if a[3].starts_with("linear") {
                    let mut m = LinearSvm::new(LinearSvmConfig {
                        c,
                        tol: a[5].parse().unwrap(),
                        solver: if a[3] == "linear-per-class" {
                            LinearSolver::DualCdPerClass
                        } else {
                            LinearSolver::DualCd
                        },
                        ..Default::default()
                    });
                    let t = Instant::now();
                    m.fit(MatrixView::new(&xtr, d).unwrap(), &ytr).unwrap();
                    best = best.min(t.elapsed().as_secs_f64());
                    let t = Instant::now();
                    pred = m.predict(MatrixView::new(&xte, d).unwrap()).unwrap();
                    pred_s = t.elapsed().as_secs_f64();
                } else {
                    let mut m = RbfSvm::new(RbfSvmConfig {
                        c,
                        gamma: a[5].parse().unwrap(),
                        tol: a[6].parse().unwrap(),
                        ..Default::default()
                    });
                    let t = Instant::now();
                    m.fit(MatrixView::new(&xtr, d).unwrap(), &ytr).unwrap();
                    best = best.min(t.elapsed().as_secs_f64());
                    let t = Instant::now();
                    pred = m.predict(MatrixView::new(&xte, d).unwrap()).unwrap();
                    pred_s = t.elapsed().as_secs_f64();
                    extra = format!(", \"total_sv\": {}", m.model().unwrap().n_support());
                }
            }
            let acc = 100.0 * pred.iter().zip(&yte).filter(|(p, t)| p == t).count() as f64
                / yte.len() as f64;
            println!(
                "{{\"train_seconds\": {best}, \"predict_seconds\": {pred_s}, \"n_test\": {}, \"accuracy\": {acc}, \"threads\": {}{extra}}}",
                yte.len(),
                rayon::current_num_threads()
            );
        }
        m => panic!("unknown mode {m}"),
    }
}
