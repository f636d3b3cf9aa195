//! Shared helpers of the integration tests: temp dirs, the Python oracle, data sets.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use classifier::{CodesView, MatrixView, PyramidConfig, spatial_pyramid_pool};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub struct Dataset {
    pub xtr: Vec<f32>,
    pub ytr: Vec<u32>,
    pub xte: Vec<f32>,
    pub yte: Vec<u32>,
    pub d: usize,
}

impl Dataset {
    /// The training rows.
    pub fn train(&self) -> MatrixView<'_> {
        view(&self.xtr, self.d)
    }

    /// The test rows.
    pub fn test(&self) -> MatrixView<'_> {
        view(&self.xte, self.d)
    }
}

/// `x` as rows of `d` values (the tests' buffers hold whole rows).
pub fn view(x: &[f32], d: usize) -> MatrixView<'_> {
    MatrixView::new(x, d).unwrap()
}

/// A fresh directory under the system temp dir, removed when the value drops.
pub struct TempDir(pub PathBuf);

impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

pub fn tmpdir(name: &str) -> TempDir {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    let p = std::env::temp_dir().join(format!("classifier-{name}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&p).unwrap();
    TempDir(p)
}

pub fn oracle_script() -> PathBuf {
    // The manifest directory of this run: cargo sets it for the test process too. (The
    // compile-time `env!` would name wherever the binary was first built: cargo reuses a
    // build for a checkout at another path that shares the target directory.)
    let root = std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo");
    Path::new(&root).join("tests/oracle/svm_oracle.py")
}

/// Runs the oracle script; panics with a clear message when python or a package is missing.
pub fn python(args: &[&str]) {
    let out = Command::new("python3")
        .arg(oracle_script())
        .args(args)
        .env("OMP_NUM_THREADS", "1")
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run python3 ({e}); install Python 3 with numpy, scipy, scikit-learn, liblinear-official, libsvm-official (scripts/install-test-deps.sh)")
        });
    if !out.status.success() {
        panic!(
            "oracle script {:?} failed (are numpy, scipy, scikit-learn, liblinear-official and libsvm-official installed? see scripts/install-test-deps.sh):\n{}",
            args,
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

fn write_f32(p: &Path, v: &[f32]) {
    std::fs::write(
        p,
        v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>(),
    )
    .unwrap();
}
fn write_u32(p: &Path, v: &[u32]) {
    std::fs::write(
        p,
        v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>(),
    )
    .unwrap();
}
fn read_f32(p: &Path) -> Vec<f32> {
    std::fs::read(p)
        .unwrap()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}
fn read_u32(p: &Path) -> Vec<u32> {
    std::fs::read(p)
        .unwrap()
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

pub fn write_dataset(dir: &Path, ds: &Dataset) {
    write_f32(&dir.join("X_train.f32"), &ds.xtr);
    write_u32(&dir.join("y_train.u32"), &ds.ytr);
    write_f32(&dir.join("X_test.f32"), &ds.xte);
    write_u32(&dir.join("y_test.u32"), &ds.yte);
    let meta = serde_json::json!({"n_train": ds.ytr.len(), "n_test": ds.yte.len(), "d": ds.d});
    std::fs::write(dir.join("meta.json"), meta.to_string()).unwrap();
}

pub fn read_dataset(dir: &Path) -> Dataset {
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("meta.json")).unwrap()).unwrap();
    Dataset {
        xtr: read_f32(&dir.join("X_train.f32")),
        ytr: read_u32(&dir.join("y_train.u32")),
        xte: read_f32(&dir.join("X_test.f32")),
        yte: read_u32(&dir.join("y_test.u32")),
        d: meta["d"].as_u64().unwrap() as usize,
    }
}

/// scikit-learn's bundled digits (8×8, /16), stratified 70/30 split, via the oracle script.
pub fn digits() -> (TempDir, Dataset) {
    let dir = tmpdir("digits");
    python(&["digits", dir.to_str().unwrap()]);
    let ds = read_dataset(&dir);
    (dir, ds)
}

pub fn oracle_json(dir: &Path, mode: &str, params: serde_json::Value) -> serde_json::Value {
    python(&[mode, dir.to_str().unwrap(), &params.to_string()]);
    let f = dir.join(format!("{mode}_out.json"));
    serde_json::from_str(&std::fs::read_to_string(f).unwrap()).unwrap()
}

pub fn accuracy(pred: &[u32], truth: &[u32]) -> f64 {
    100.0 * pred.iter().zip(truth).filter(|(a, b)| a == b).count() as f64 / truth.len() as f64
}

/// ScSPM-shaped images: `n_desc` descriptors at random crop positions, each a sparse code
/// over `k` atoms drawn partly from per-class, per-cell preferred atoms; pooled with the
/// crate's own spatial pyramid (21·k dims, L2-normalised).
pub fn scspm_images(
    seed: u64,
    n_per_class: usize,
    n_classes: usize,
    k: usize,
    n_desc: usize,
    signal: f64,
) -> (Vec<f32>, Vec<u32>, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let prefs: Vec<Vec<Vec<u32>>> = (0..n_classes)
        .map(|_| {
            (0..16)
                .map(|_| (0..4).map(|_| rng.random_range(0..k as u32)).collect())
                .collect()
        })
        .collect();
    let cfg = PyramidConfig::default();
    let d = cfg.output_dim(k);
    let mut x = Vec::new();
    let mut y = Vec::new();
    for i in 0..n_per_class * n_classes {
        let c = i % n_classes;
        let mut positions = Vec::with_capacity(n_desc);
        let mut indptr = vec![0usize];
        let mut indices = Vec::new();
        let mut values = Vec::new();
        for _ in 0..n_desc {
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
                indices.push(a);
                let mag = -(1.0 - rng.random::<f64>()).ln();
                values.push(if rng.random::<bool>() { mag } else { -mag } as f32);
            }
            indptr.push(indices.len());
            positions.push(p);
        }
        let codes = CodesView::Csr {
            indptr: &indptr,
            indices: &indices,
            values: &values,
            k,
        };
        x.extend(spatial_pyramid_pool(codes, &positions, &cfg).unwrap());
        y.push(c as u32);
    }
    (x, y, d)
}

/// A train/test split of [`scspm_images`] (different seeds for the two parts).
pub fn scspm_dataset(
    n_train_per_class: usize,
    n_test_per_class: usize,
    n_classes: usize,
    k: usize,
    signal: f64,
) -> Dataset {
    // Same class preferences (seed) for both parts; test images from a continued stream.
    let (x, y, d) = scspm_images(
        7,
        n_train_per_class + n_test_per_class,
        n_classes,
        k,
        150,
        signal,
    );
    let n_train = n_train_per_class * n_classes;
    Dataset {
        xtr: x[..n_train * d].to_vec(),
        ytr: y[..n_train].to_vec(),
        xte: x[n_train * d..].to_vec(),
        yte: y[n_train..].to_vec(),
        d,
    }
}
