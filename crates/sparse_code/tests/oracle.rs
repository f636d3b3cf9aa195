//! Oracle tests against scikit-learn and SPAMS (run by `python3`, scripts in tests/oracle/).
//! They fail, never skip, when python3 or a package is missing.

use std::path::{Path, PathBuf};
use std::process::Command;

use sparse_code::synth::{SiftLikeConfig, sift_like, write_f32};
use sparse_code::{Codebook, DictConfig, DictionaryLearner, LassoConfig, MatrixView, encode};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sparse_code_{name}_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run_python(script: &str, dir: &Path) -> serde_json::Value {
    // The manifest directory of this run: cargo sets it for the test process too. (The
    // compile-time `env!` would name wherever the binary was first built: cargo reuses a
    // build for a checkout at another path that shares the target directory.)
    let root = std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo");
    let path = Path::new(&root).join("tests/oracle").join(script);
    let out = Command::new("python3").arg(&path).arg(dir).output().unwrap_or_else(|e| {
        panic!("cannot run python3 ({e}); install Python 3 with numpy, scikit-learn and spams (scripts/install-test-deps.sh)")
    });
    assert!(
        out.status.success(),
        "oracle {script} failed (numpy, scikit-learn and spams are required; see scripts/install-test-deps.sh):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{}", String::from_utf8_lossy(&out.stdout));
    serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap()
}

fn f(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("missing {key} in oracle result"))
}

/// Codebook of k data descriptors (as dictionary learning initialises it) and n other descriptors.
fn data(k: usize, n: usize, seed: u64, centred: bool) -> (Codebook, Vec<f32>) {
    let mut all = sift_like(
        k + n,
        &SiftLikeConfig {
            seed,
            ..Default::default()
        },
    );
    if centred {
        // Non-negative descriptors and atoms give mostly non-negative codes anyway; centring
        // makes the w ≥ 0 constraint bind.
        let mut mean = [0.0f64; 128];
        for r in all.chunks_exact(128) {
            mean.iter_mut().zip(r).for_each(|(m, &v)| *m += v as f64);
        }
        let m = (k + n) as f64;
        for r in all.chunks_exact_mut(128) {
            r.iter_mut()
                .zip(&mean)
                .for_each(|(v, &mu)| *v -= (mu / m) as f32);
        }
    }
    let cb = Codebook::from_unnormalized(k, 128, all[..k * 128].to_vec()).unwrap();
    (cb, all[k * 128..].to_vec())
}

fn lasso_vs_oracles(non_negative: bool) {
    let (k, n, lambda) = (512, 300, 0.15f32);
    let (cb, x) = data(k, n, 11, true);
    let cfg = LassoConfig {
        lambda,
        non_negative,
        ..Default::default()
    };
    let codes = encode(&cb, &x, &cfg).unwrap();
    assert!(
        codes.max_gap() <= cfg.tol as f32,
        "solver-certified gap {}",
        codes.max_gap()
    );
    let dir = temp_dir(if non_negative { "lasso_pos" } else { "lasso" });
    write_f32(dir.join("D.f32"), &cb.atoms).unwrap();
    write_f32(dir.join("X.f32"), &x).unwrap();
    let indptr: Vec<u8> = codes
        .indptr
        .iter()
        .flat_map(|&p| (p as u64).to_le_bytes())
        .collect();
    std::fs::write(dir.join("codes.indptr"), indptr).unwrap();
    let idx: Vec<u8> = codes.indices.iter().flat_map(|p| p.to_le_bytes()).collect();
    std::fs::write(dir.join("codes.indices"), idx).unwrap();
    write_f32(dir.join("codes.values"), &codes.values).unwrap();
    let header = serde_json::json!({"k": k, "d": 128, "n": n, "lambda": lambda, "non_negative": non_negative});
    std::fs::write(dir.join("header.json"), header.to_string()).unwrap();
    let r = run_python("lasso_oracle.py", &dir);
    let ours = f(&r, "mean_obj_ours");
    for peer in ["sklearn", "spams"] {
        let theirs = f(&r, &format!("mean_obj_{peer}"));
        assert!(
            (ours - theirs).abs() <= 1e-6 * theirs,
            "mean objective {ours} vs {peer} {theirs}"
        );
        // No code worse than the peer's by more than 1e-6 relative.
        assert!(f(&r, &format!("max_rel_excess_vs_{peer}")) <= 1e-6, "{r}");
        assert!(f(&r, &format!("support_agree_{peer}")) >= 0.95, "{r}");
    }
    // Duality gap recomputed independently in float64 from D, X and the returned codes.
    assert!(f(&r, "max_gap_ours") <= 2.0 * cfg.tol, "{r}");
    if non_negative {
        assert!(f(&r, "min_code") >= 0.0);
    } else {
        assert!(
            f(&r, "min_code") < 0.0,
            "signed test should have negative codes: {r}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn lasso_matches_sklearn_lasso_lars_and_spams() {
    lasso_vs_oracles(false);
}

#[test]
fn non_negative_lasso_matches_sklearn_and_spams() {
    lasso_vs_oracles(true);
}

/// One pass over 10,000 descriptors (k = 256, batch 256) from the same initial dictionary:
/// our held-out objective must not exceed scikit-learn MiniBatchDictionaryLearning's (both in
/// file order), nor, learning with shuffled mini-batches as SPAMS always does, SPAMS
/// `trainDL`'s.
/// (The setting is 100k descriptors and k = 1024; scaled down so scikit-learn's LARS
/// finishes in well under a minute.)
#[test]
fn dictionary_learning_beats_sklearn_minibatch_and_spams_traindl() {
    let (k, n_train, n_held, lambda) = (256, 10_000, 2_000, 0.15f32);
    let all = sift_like(
        k + n_train + n_held,
        &SiftLikeConfig {
            seed: 5,
            ..Default::default()
        },
    );
    let d = 128;
    let init = Codebook::from_unnormalized(k, d, all[..k * d].to_vec()).unwrap();
    let train = &all[k * d..(k + n_train) * d];
    let held = &all[(k + n_train) * d..];
    let cfg = DictConfig {
        n_atoms: k,
        lambda,
        batch_size: 256,
        shuffle: false,
        ..Default::default()
    };
    let mut shuffled = DictionaryLearner::with_init(
        DictConfig {
            shuffle: true,
            ..cfg.clone()
        },
        init.clone(),
    )
    .unwrap();
    shuffled
        .fit(MatrixView::with_shape(train, n_train, d).unwrap())
        .unwrap();
    let mut learner = DictionaryLearner::with_init(cfg, init.clone()).unwrap();
    learner
        .fit(MatrixView::with_shape(train, n_train, d).unwrap())
        .unwrap();
    let ours = learner.codebook().unwrap();
    for j in 0..k {
        let norm: f32 = ours.atom(j).iter().map(|v| v * v).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-5, "atom {j} norm {norm}");
    }
    let dir = temp_dir("dict");
    write_f32(dir.join("D0.f32"), &init.atoms).unwrap();
    write_f32(dir.join("train.f32"), train).unwrap();
    write_f32(dir.join("held.f32"), held).unwrap();
    write_f32(dir.join("ours.f32"), &ours.atoms).unwrap();
    write_f32(
        dir.join("ours_shuffled.f32"),
        &shuffled.codebook().unwrap().atoms,
    )
    .unwrap();
    let header = serde_json::json!({"k": k, "d": d, "n_train": n_train, "n_held": n_held,
        "lambda": lambda, "batch_size": 256});
    std::fs::write(dir.join("header.json"), header.to_string()).unwrap();
    let r = run_python("dict_oracle.py", &dir);
    let (ours_obj, sk, init_obj) = (
        f(&r, "heldout_ours"),
        f(&r, "heldout_sklearn"),
        f(&r, "heldout_init"),
    );
    assert!(ours_obj < init_obj, "{r}");
    assert!(
        ours_obj <= sk,
        "held-out objective {ours_obj} > scikit-learn's {sk}"
    );
    let (ours_sh, spams) = (f(&r, "heldout_ours_shuffled"), f(&r, "heldout_spams"));
    assert!(spams < init_obj, "{r}");
    assert!(
        ours_sh <= spams,
        "held-out objective {ours_sh} (shuffled) > SPAMS trainDL's {spams}"
    );
    // Our own coder agrees with SPAMS on the held-out objective.
    let mine = encode(
        ours,
        held,
        &LassoConfig {
            lambda,
            ..Default::default()
        },
    )
    .unwrap();
    let m = mine.mean_objective(ours, held, lambda);
    assert!((m - ours_obj).abs() <= 1e-6 * ours_obj, "{m} vs {ours_obj}");
    std::fs::remove_dir_all(&dir).ok();
}
