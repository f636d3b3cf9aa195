//! Random edits of a real (small) trained model file, re-checksummed so that they reach the
//! parser and the consistency checks: each one is refused with an error or loads into a model
//! that recognises coherently — never a panic, never a category that no garment names.
//!
//! The edits are structural, where a wrong value is most harmful: a number (a dimension, an
//! index, a label, a count) set to 0, −1, one more, or a huge value; an array shortened,
//! lengthened or emptied; an object losing a key; a value replaced by null. Elements of long
//! arrays (weights, atoms) are sampled at their ends only, so that most edits hit structure.

use drape::pipeline::input::DepthImage;
use drape::pipeline::model::{MODEL_FORMAT, MODEL_MAGIC, Model};
use drape::pipeline::recognize::Recognizer;
use drape::pipeline::synthetic::{SyntheticConfig, write_dataset};
use drape::pipeline::{PipelineConfig, train::train};
use drape::progress::Progress;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use serde_json::Value;
use std::path::PathBuf;

/// FNV-1a 64, the model file's payload checksum (as its layout documents).
fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The model's payload encoding (CBOR) of an edited payload tree.
fn cbor(v: &Value) -> Vec<u8> {
    let mut out = Vec::new();
    ciborium::into_writer(v, &mut out).unwrap();
    out
}

fn file_bytes(format: u32, payload: &[u8]) -> Vec<u8> {
    let mut b = MODEL_MAGIC.to_vec();
    b.extend_from_slice(&format.to_le_bytes());
    b.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    b.extend_from_slice(&fnv1a64(payload).to_le_bytes());
    b.extend_from_slice(payload);
    b
}

/// JSON pointers of the nodes edits may hit.
fn nodes(v: &Value, at: String, out: &mut Vec<String>) {
    out.push(at.clone());
    match v {
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                if i < 3 || i + 3 >= a.len() {
                    nodes(x, format!("{at}/{i}"), out);
                }
            }
        }
        Value::Object(o) => {
            for (k, x) in o {
                nodes(
                    x,
                    format!("{at}/{}", k.replace('~', "~0").replace('/', "~1")),
                    out,
                );
            }
        }
        _ => {}
    }
}

fn mutate(v: &mut Value, kind: u8) {
    match (kind, &mut *v) {
        (0, Value::Number(_)) => *v = 0.into(),
        (1, Value::Number(_)) => *v = (-1).into(),
        (2, Value::Number(n)) => {
            *v = match n.as_u64() {
                Some(u) => (u + 1).into(),
                None => (n.as_f64().unwrap_or(0.0) * 1e30).into(),
            }
        }
        (3, Value::Number(_)) => *v = u64::from(u32::MAX).into(),
        (4, Value::Array(a)) => drop(a.pop()),
        (5, Value::Array(a)) => {
            if let Some(x) = a.first().cloned() {
                a.push(x)
            }
        }
        (6, Value::Array(a)) => a.clear(),
        (6, Value::Object(o)) => {
            if let Some(k) = o.keys().next().cloned() {
                o.remove(&k);
            }
        }
        (3, Value::Bool(b)) => *b = !*b,
        (_, Value::String(s)) => s.push('x'),
        // Anything else (and kind 7): null.
        _ => *v = Value::Null,
    }
}

struct Base {
    dir: PathBuf,
    payload: Value,
    nodes: Vec<String>,
    frames: Vec<DepthImage>,
}

fn base() -> Base {
    let dir = std::env::temp_dir().join(format!("drape-model-fuzz-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let data = dir.join("data");
    write_dataset(
        &data,
        &SyntheticConfig {
            labels: vec![1, 2, 3],
            width: 96,
            ..Default::default()
        },
    )
    .unwrap();
    let mut cfg = PipelineConfig::small();
    cfg.dict.n_atoms = 8;
    cfg.classifier.layer1_features = classifier::Layer1Features::Columns { start: 0, len: 8 };
    let model = train(&data, &cfg, Progress::NONE).unwrap();
    let path = dir.join("model.drape");
    model.save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let payload: Value = ciborium::from_reader(&bytes[28..]).unwrap();
    let mut n = Vec::new();
    nodes(&payload, String::new(), &mut n);
    // A frame with a garment-like object in front of a wall, as recognition sees one.
    let (w, h) = (64, 48);
    let depth = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            if (20..44).contains(&x) && (6..42).contains(&y) {
                1.0 + 0.002 * (x as f32 - 32.0).abs() + 0.001 * y as f32
            } else {
                3.0
            }
        })
        .collect();
    let frames = vec![DepthImage {
        width: w,
        height: h,
        depth,
        mask: None,
        source: "frame".into(),
        camera: None,
        stamp: None,
        gripper: None,
        tf: None,
    }];
    // The unedited model loads and recognises.
    let m = Model::load(&path).unwrap();
    Recognizer::new(&m).unwrap().recognize(&frames).unwrap();
    Base {
        dir,
        payload,
        nodes: n,
        frames,
    }
}

#[test]
fn edited_models_are_refused_or_recognise_coherently() {
    let b = base();
    let path = b.dir.join("edited.drape");
    let (refused, loaded) = (std::cell::Cell::new(0usize), std::cell::Cell::new(0usize));
    // The same 300 edits every run (CI must not turn red by chance); `DRAPE_FUZZ_CASES=N`
    // and `DRAPE_FUZZ_SEED=S` explore others, e.g. thousands in a longer run.
    let cases = std::env::var("DRAPE_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    let seed: u64 = std::env::var("DRAPE_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &key),
    );
    let strategy = (any::<prop::sample::Index>(), 0u8..8, 0u8..16);
    let result = runner.run(&strategy, |(node, kind, raw)| {
        let mut v = b.payload.clone();
        let at = &b.nodes[node.index(b.nodes.len())];
        mutate(v.pointer_mut(at).unwrap(), kind);
        let mut payload = cbor(&v);
        // One case in sixteen also flips a raw payload byte (still re-checksummed).
        if raw == 0 {
            let i = node.index(payload.len());
            payload[i] ^= 0x04;
        }
        std::fs::write(&path, file_bytes(MODEL_FORMAT, &payload)).unwrap();
        let m = match Model::load(&path) {
            Err(_) => {
                refused.set(refused.get() + 1);
                return Ok(());
            }
            Ok(m) => m,
        };
        loaded.set(loaded.get() + 1);
        let Ok(r) = Recognizer::new(&m) else {
            return Ok(());
        };
        if let Ok((rec, _)) = r.recognize(&b.frames) {
            // Whatever it answers names a garment the model knows, with a label of its own.
            if let Some(c) = &rec.category {
                let g = rec
                    .garment
                    .as_ref()
                    .and_then(|g| m.garments.iter().find(|x| &x.name == g));
                let g = g.ok_or_else(|| {
                    TestCaseError::fail(format!("edit at {at}: category {c} names no garment"))
                })?;
                prop_assert_eq!(&g.category, c);
                let l = rec.label.unwrap();
                prop_assert!(
                    l >= 1 && l as usize <= g.labels,
                    "label {} of {}",
                    l,
                    g.labels
                );
            }
        }
        Ok(())
    });
    let (refused, loaded) = (refused.get(), loaded.get());
    eprintln!(
        "{} edits: {refused} refused, {loaded} loaded",
        refused + loaded
    );
    result.unwrap();
    // Every number of the configuration and the training range at each extreme (0, −1, +1,
    // 2³²−1): refused, or recognising within bounded memory (a smoothing σ of 2³²−1 once
    // asked for 100 GB of filter taps).
    let mut swept = 0;
    for at in b
        .nodes
        .iter()
        .filter(|a| a.starts_with("/config") || a.starts_with("/range"))
    {
        if !b.payload.pointer(at).is_some_and(Value::is_number) {
            continue;
        }
        for kind in 0..4 {
            let mut v = b.payload.clone();
            mutate(v.pointer_mut(at).unwrap(), kind);
            std::fs::write(&path, file_bytes(MODEL_FORMAT, &cbor(&v))).unwrap();
            swept += 1;
            if let Ok(m) = Model::load(&path)
                && let Ok(r) = Recognizer::new(&m)
            {
                let _ = r.recognize(&b.frames);
            }
        }
    }
    assert!(swept > 100, "{swept} configuration edits");
    // A flipped header byte (the format field, outside the checksum) is called damage, not
    // another format.
    let payload = cbor(&b.payload);
    std::fs::write(&path, file_bytes(MODEL_FORMAT | 0x1_0000, &payload)).unwrap();
    let e = Model::load(&path).unwrap_err().to_string();
    assert!(e.contains("header is damaged"), "{e}");
    std::fs::remove_dir_all(&b.dir).ok();
}
