//! Helper binary of `benches/peer_compare.py`: generates SIFT-like descriptors, codes
//! descriptors and learns dictionaries with this crate, timing each call in-process and
//! writing results as raw files plus one JSON line on stdout.
//!
//! ```text
//! peer_bench gen    n=N seed=S out=X.f32
//! peer_bench encode dict=D.f32 k=K x=X.f32 lambda=L threads=T out=PREFIX [solver=active_set|fista|ista]
//! peer_bench learn  x=X.f32 init=D0.f32 k=K lambda=L batch=B passes=P threads=T out=D.f32
//!                  [shuffle=1|0] [sweeps=S] [seed=S] [warmup=N] [rule=random|worst]
//! ```
//! Descriptor and dictionary files are raw little-endian f32, row-major, d = 128.
//! `encode` writes PREFIX.indptr (u64), PREFIX.indices (u32), PREFIX.values (f32).

use std::collections::HashMap;
use std::time::Instant;

use sparse_code::synth::{SIFT_DIM, SiftLikeConfig, read_f32_descriptors, sift_like, write_f32};
use sparse_code::{
    Codebook, DictConfig, DictionaryLearner, LassoConfig, MatrixView, ResampleRule, Solver, encode,
};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cmd = args.get(1).map(String::as_str).unwrap_or("");
    let kv: HashMap<String, String> = args[2.min(args.len())..]
        .iter()
        .filter_map(|a| {
            a.split_once('=')
                .map(|(k, v)| (k.to_string(), v.to_string()))
        })
        .collect();
    let get = |k: &str| {
        kv.get(k)
            .unwrap_or_else(|| panic!("missing argument {k}=..."))
            .clone()
    };
    let num = |k: &str, def: &str| kv.get(k).cloned().unwrap_or(def.to_string());
    let threads: usize = num("threads", "1").parse().unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let d = SIFT_DIM;
    match cmd {
        "gen" => {
            let n: usize = get("n").parse().unwrap();
            let cfg = SiftLikeConfig {
                seed: num("seed", "7").parse().unwrap(),
                ..Default::default()
            };
            write_f32(get("out"), &sift_like(n, &cfg)).unwrap();
        }
        "encode" => {
            let k: usize = get("k").parse().unwrap();
            let cb =
                Codebook::from_unnormalized(k, d, read_f32_descriptors(get("dict"), d).unwrap())
                    .unwrap();
            let x = read_f32_descriptors(get("x"), d).unwrap();
            let solver = match num("solver", "active_set").as_str() {
                "fista" => Solver::Fista,
                "ista" => Solver::Ista,
                _ => Solver::ActiveSet,
            };
            let cfg = LassoConfig {
                lambda: get("lambda").parse().unwrap(),
                solver,
                tol: num("tol", "1e-6").parse().unwrap(),
                max_iter: num("max_iter", "1000").parse().unwrap(),
                ..Default::default()
            };
            let t = Instant::now();
            let codes = pool.install(|| encode(&cb, &x, &cfg)).unwrap();
            let secs = t.elapsed().as_secs_f64();
            let obj = codes.mean_objective(&cb, &x, cfg.lambda);
            let out = get("out");
            let indptr: Vec<u8> = codes
                .indptr
                .iter()
                .flat_map(|&p| (p as u64).to_le_bytes())
                .collect();
            std::fs::write(format!("{out}.indptr"), indptr).unwrap();
            let idx: Vec<u8> = codes.indices.iter().flat_map(|p| p.to_le_bytes()).collect();
            std::fs::write(format!("{out}.indices"), idx).unwrap();
            write_f32(format!("{out}.values"), &codes.values).unwrap();
            println!(
                "{{\"seconds\": {secs}, \"mean_objective\": {obj}, \"mean_nnz\": {}, \"max_gap\": {}}}",
                codes.mean_nnz(),
                codes.max_gap()
            );
        }
        "learn" => {
            let k: usize = get("k").parse().unwrap();
            let x = read_f32_descriptors(get("x"), d).unwrap();
            let init =
                Codebook::from_unnormalized(k, d, read_f32_descriptors(get("init"), d).unwrap())
                    .unwrap();
            let cfg = DictConfig {
                n_atoms: k,
                lambda: get("lambda").parse().unwrap(),
                batch_size: num("batch", "256").parse().unwrap(),
                n_passes: num("passes", "1").parse().unwrap(),
                shuffle: num("shuffle", "1") != "0",
                sweeps: num("sweeps", "2").parse().unwrap(),
                seed: num("seed", "0").parse().unwrap(),
                resample_warmup: num("warmup", "10000").parse().unwrap(),
                resample_rule: if num("rule", "random") == "worst" {
                    ResampleRule::WorstCoded
                } else {
                    ResampleRule::Random
                },
                ..Default::default()
            };
            let mut learner = DictionaryLearner::with_init(cfg, init).unwrap();
            let t = Instant::now();
            pool.install(|| learner.fit(MatrixView::new(&x, d).unwrap()).map(|_| ()))
                .unwrap();
            let secs = t.elapsed().as_secs_f64();
            write_f32(get("out"), &learner.codebook().unwrap().atoms).unwrap();
            println!(
                "{{\"seconds\": {secs}, \"steps\": {}, \"resampled\": {}}}",
                learner.n_steps(),
                learner.n_resampled()
            );
        }
        _ => {
            eprintln!("usage: peer_bench gen|encode|learn key=value ...");
            std::process::exit(2);
        }
    }
}
