//! The whole pipeline on tiny synthetic datasets in the real on-disk format: train, save/load,
//! determinism, every evaluation protocol and the report, recognition from `.npy`, PNG16 and
//! MCAP inputs, and bad inputs.

use drape::generate::ViewSpec;
use drape::pipeline::PipelineConfig;
use drape::pipeline::eval::{category_accuracy, evaluate};
use drape::pipeline::input::{self, DepthImage, SegmentConfig, segment};
use drape::pipeline::model::Model;
use drape::pipeline::recognize::Recognizer;
use drape::pipeline::synthetic::{SyntheticConfig, write_dataset};
use drape::pipeline::train::{Training, dataset_features, shard_features, shard_sample, train};
use drape::progress::{Event, Progress};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

struct Fixture {
    dir: PathBuf,
    train_dir: PathBuf,
    test_dir: PathBuf,
    model_path: PathBuf,
    model: Model,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("drape-pipeline-e2e-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let train_dir = dir.join("train");
        let test_dir = dir.join("test");
        write_dataset(
            &train_dir,
            &SyntheticConfig {
                labels: vec![1, 2, 3, 4],
                ..Default::default()
            },
        )
        .unwrap();
        write_dataset(
            &test_dir,
            &SyntheticConfig {
                labels: vec![1, 2, 3, 4],
                views: ViewSpec::Rotate(6),
                kinect: true,
                perturb: 0.05,
                seed: 9,
                ..Default::default()
            },
        )
        .unwrap();
        let model = train(&train_dir, &PipelineConfig::small(), Progress::NONE).unwrap();
        let model_path = dir.join("model.drape");
        model.save(&model_path).unwrap();
        Fixture {
            dir,
            train_dir,
            test_dir,
            model_path,
            model,
        }
    })
}

/// Training reports its phases to the progress callback, in order, each with its size, and
/// draws nothing itself; the model is the same with or without a callback.
#[test]
fn training_reports_its_phases_to_the_callback() {
    let f = fixture();
    let seen = std::sync::Mutex::new(Vec::new());
    let record = |e: Event<'_>| {
        if let Event::Begin { phase, total } = e {
            seen.lock().unwrap().push((phase, total));
        }
    };
    let model = train(
        &f.train_dir,
        &PipelineConfig::small(),
        Progress::new(&record),
    )
    .unwrap();
    assert_eq!(model.fingerprint(), f.model.fingerprint());
    let seen = seen.into_inner().unwrap();
    let phases: Vec<&str> = seen.iter().map(|p| p.0).collect();
    assert_eq!(
        phases,
        [
            "read+crop",
            "sample",
            "codebook",
            "features",
            "svm",
            "shapes"
        ]
    );
    assert_eq!(seen[0].1, 12, "one unit a shard");
    // One unit a view with a garment pixel.
    assert!(seen[1].1 > 0 && seen[1].1 as usize <= 3 * 4 * 12);
    assert_eq!(seen[3].1, seen[1].1);
}

/// The shard tasks of a cluster, run one by one in reverse (as a cluster may finish them), then
/// handed to the training in manifest order: the model of `train`, to the fingerprint.
#[test]
fn training_shard_by_shard_gives_the_model_of_train() {
    let f = fixture();
    let cfg = PipelineConfig::small();
    let mut run = Training::new(&f.train_dir, &cfg).unwrap();
    let ds = drape::dataset::Dataset::open(&f.train_dir).unwrap();
    let n = run.shards();
    assert_eq!(n, 12);
    let garments = run.garments().to_vec();
    let samples: Vec<_> = (0..n)
        .rev()
        .map(|s| shard_sample(&ds, s, &garments, &cfg).unwrap())
        .collect();
    // Out of order is refused, naming the shard expected.
    let err = run
        .add_sample(1, samples[0].clone())
        .unwrap_err()
        .to_string();
    assert!(err.contains("next is 0 of 12"), "{err}");
    assert!(
        run.learn_codebook(Progress::NONE).is_err(),
        "no codebook before every sample"
    );
    for (s, part) in samples.into_iter().rev().enumerate() {
        run.add_sample(s, part).unwrap();
    }
    let codebook = run.learn_codebook(Progress::NONE).unwrap().clone();
    assert_eq!(codebook, f.model.codebook);
    for s in 0..n {
        let part = shard_features(&ds, s, &garments, &cfg, &codebook).unwrap();
        run.add_features(s, part).unwrap();
    }
    let model = run.finish(Progress::NONE).unwrap();
    assert_eq!(model.fingerprint(), f.model.fingerprint());
    assert_eq!(model.classifier, f.model.classifier);
    assert_eq!(model.range, f.model.range);
    assert_eq!(model.training.views, f.model.training.views);
    assert_eq!(
        model.training.mean_nonzeros_per_code,
        f.model.training.mean_nonzeros_per_code
    );
    // The fingerprint sees what the model computes: another seed, another fingerprint.
    let other = train(
        &f.train_dir,
        &PipelineConfig {
            seed: 1,
            ..PipelineConfig::small()
        },
        Progress::NONE,
    )
    .unwrap();
    assert_ne!(other.fingerprint(), f.model.fingerprint());
    // And not the timings.
    let mut retimed = f.model.clone();
    retimed.training.seconds_total += 1.0;
    assert_eq!(retimed.fingerprint(), f.model.fingerprint());
}

#[test]
fn training_is_deterministic_and_the_model_round_trips() {
    let f = fixture();
    let loaded = Model::load(&f.model_path).unwrap();
    assert_eq!(loaded, f.model);
    assert_eq!(f.model.garments.len(), 3);
    assert_eq!(f.model.codebook.k, 64);
    assert_eq!(
        f.model.training.views + f.model.training.views_skipped,
        3 * 4 * 12
    );
    let again = train(&f.train_dir, &PipelineConfig::small(), Progress::NONE).unwrap();
    assert_eq!(again.codebook, f.model.codebook, "same seed, same codebook");
    assert_eq!(again.classifier, f.model.classifier, "same seed, same SVMs");
}

#[test]
fn evaluation_protocols_and_report() {
    let f = fixture();
    let (_, trainf) = dataset_features(&f.train_dir, &f.model, Progress::NONE).unwrap();
    let (_, testf) = dataset_features(&f.test_dir, &f.model, Progress::NONE).unwrap();
    assert_eq!(testf.len(), 3 * 4 * 6);
    // On its own training data layer 1 must be (nearly) always right.
    let self_ev = evaluate(&f.model, &trainf, &trainf, false, Progress::NONE).unwrap();
    let all = self_ev.test.iter().find(|r| r.group == "All").unwrap();
    let pairs: Vec<_> = all
        .trials
        .iter()
        .map(|t| (t.true_category, t.category))
        .collect();
    let (acc, _, decided, total) = category_accuracy(&pairs);
    assert_eq!(total, 12);
    assert!(
        decided >= 10 && acc >= 0.9,
        "training-set accuracy {acc} over {decided} decided"
    );
    // Table I: every garment, every group; ranks within 1..=3 (3 remaining labels).
    assert_eq!(self_ev.table1.len(), 3 * 7);
    for c in &self_ev.table1 {
        assert_eq!(c.trials.len(), 4);
        for t in &c.trials {
            assert!(
                (1..=3).contains(&t.rank) && t.predicted != t.held_out,
                "{t:?}"
            );
        }
    }
    let ev = evaluate(&f.model, &trainf, &testf, true, Progress::NONE).unwrap();
    assert_eq!(ev.test.len(), 3);
    for r in &ev.test {
        assert_eq!(r.trials.len(), 12);
        for t in &r.trials {
            // A distance exists exactly when the category is right, and it is the table's.
            assert_eq!(t.distance_cm.is_some(), t.category == Some(t.true_category));
            if let (Some(d), Some(l)) = (t.distance_cm, t.label) {
                let g = &f.model.garments[t.true_category as usize];
                assert_eq!(d, g.distance_cm(l, t.true_label));
            }
        }
    }
    let out = f.dir.join("report");
    let report = drape::pipeline::report::write_report(
        &out,
        &f.model,
        &ev,
        &f.model_path,
        &f.train_dir,
        &f.test_dir,
    )
    .unwrap();
    let md = std::fs::read_to_string(&report).unwrap();
    for needle in [
        "Table I",
        "Table II",
        "Table III",
        "Fig. 7",
        "Confusion",
        "\"n_atoms\": 64",
        "Grasp point error along the cloth",
        "| point | labels | all |",
    ] {
        assert!(md.contains(needle), "report lacks {needle}");
    }
    let png = std::fs::read(out.join("fig7.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let csv = std::fs::read_to_string(out.join("fig7.csv")).unwrap();
    // Curves are non-decreasing in the tolerance and end at the recognised fraction.
    let mut last: std::collections::HashMap<String, f64> = Default::default();
    for line in csv.lines().skip(1) {
        // `"panel","curve",x,y` (the curve names hold commas).
        let p: Vec<&str> = line.rsplitn(3, ',').collect();
        let key = p[2].to_string();
        let y: f64 = p[0].parse().unwrap();
        assert!(
            y >= last.get(&key).copied().unwrap_or(0.0) - 1e-12,
            "{line}"
        );
        last.insert(key, y);
    }
    assert_eq!(last.len(), 9);
}

fn first_view(dir: &Path) -> (drape::dataset::Shard, DepthImage) {
    let ds = drape::dataset::Dataset::open(dir).unwrap();
    let shard = ds.shards().next().unwrap().unwrap();
    let v = &shard.views[5];
    let img = DepthImage {
        width: v.intrinsics.width as usize,
        height: v.intrinsics.height as usize,
        depth: v.depth.clone(),
        mask: None,
        source: "view".into(),
        camera: None,
        stamp: None,
        gripper: None,
        tf: None,
    };
    (shard, img)
}

#[test]
fn recognition_from_npy_png_directory_and_mcap() {
    let f = fixture();
    let r = Recognizer::new(&f.model).unwrap();
    let (shard, img) = first_view(&f.train_dir);
    // Segmentation finds the renderer's garment mask.
    let seg = segment(img.width, img.height, &img.depth, &SegmentConfig::default()).unwrap();
    let truth = &shard.views[5].mask;
    let inter = seg
        .iter()
        .zip(truth)
        .filter(|(a, b)| **a != 0 && **b != 0)
        .count() as f64;
    let union = seg
        .iter()
        .zip(truth)
        .filter(|(a, b)| **a != 0 || **b != 0)
        .count() as f64;
    assert!(inter / union > 0.95, "IoU {}", inter / union);

    let dir = f.dir.join("inputs");
    std::fs::create_dir_all(&dir).unwrap();
    input::write_npy_f32(&dir.join("a.npy"), img.width, img.height, &img.depth).unwrap();
    input::write_png16(&dir.join("b.png"), img.width, img.height, &img.depth).unwrap();
    let a = input::read_input(&dir.join("a.npy"), "").unwrap();
    let (ra, _) = r.recognize(&a).unwrap();
    let (rb, _) = r
        .recognize(&input::read_input(&dir.join("b.png"), "").unwrap())
        .unwrap();
    assert_eq!(ra.frames, 1);
    assert_eq!(
        ra.category.as_deref(),
        Some(shard.meta.category.as_str()),
        "a training view is recognised"
    );
    assert_eq!(
        rb.category, ra.category,
        "millimetre PNG gives the same category"
    );
    let flat = ra.flat_xyz.unwrap();
    let g = f
        .model
        .garments
        .iter()
        .find(|g| g.name == shard.meta.garment)
        .unwrap();
    assert_eq!(flat, g.flat[ra.label.unwrap() as usize - 1]);
    // A directory is one grasp of two frames.
    let (rd, _) = r.recognize(&input::read_input(&dir, "").unwrap()).unwrap();
    assert_eq!(rd.frames, 2);
    // An MCAP shard's depth topic: every view of the grasp.
    let ds = drape::dataset::Dataset::open(&f.test_dir).unwrap();
    let mcap = f.test_dir.join(&ds.manifest.shards[0].file);
    let frames = input::read_input(&mcap, drape::dataset::TOPIC_DEPTH).unwrap();
    assert_eq!(frames.len(), 6);
    let (rm, _) = r.recognize(&frames).unwrap();
    assert_eq!(rm.frames_used, 6);
    assert!((0.0..=1.0).contains(&rm.vote_share));
    let json = serde_json::to_value(&rm).unwrap();
    assert!(json.get("vote_share").is_some() && json.get("label").is_some());
}

#[test]
fn bad_inputs_are_clear_errors() {
    let f = fixture();
    let dir = f.dir.join("bad");
    std::fs::create_dir_all(&dir).unwrap();
    // A model from another drape version.
    let bytes = std::fs::read(&f.model_path).unwrap();
    let mut v: serde_json::Value = ciborium::from_reader(&bytes[28..]).unwrap();
    v["code_version"] = "0.0.1-old".into();
    let mut payload = Vec::new();
    ciborium::into_writer(&v, &mut payload).unwrap();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in &payload {
        h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
    let mut out = bytes[..12].to_vec();
    out.extend((payload.len() as u64).to_le_bytes());
    out.extend(h.to_le_bytes());
    out.extend(&payload);
    let old = dir.join("old.drape");
    std::fs::write(&old, &out).unwrap();
    let e = Model::load(&old).unwrap_err();
    assert!(matches!(e, drape::Error::ModelVersion { .. }), "{e}");
    assert!(
        e.to_string().contains("0.0.1-old") && e.to_string().contains("retrain"),
        "{e}"
    );
    // A damaged model.
    std::fs::write(dir.join("cut.drape"), &bytes[..bytes.len() / 2]).unwrap();
    assert!(
        Model::load(&dir.join("cut.drape"))
            .unwrap_err()
            .to_string()
            .contains("truncated")
    );
    // An image of the wrong size, and an all-NaN image.
    input::write_npy_f32(&dir.join("small.npy"), 10, 8, &[1.0; 80]).unwrap();
    let e = input::read_input(&dir.join("small.npy"), "")
        .unwrap_err()
        .to_string();
    assert!(e.contains("10 × 8") && e.contains("at least"), "{e}");
    input::write_npy_f32(&dir.join("nan.npy"), 64, 48, &[f32::NAN; 64 * 48]).unwrap();
    let e = input::read_input(&dir.join("nan.npy"), "")
        .unwrap_err()
        .to_string();
    assert!(e.contains("no pixel has a valid depth"), "{e}");
    // An npy whose data is shorter than its shape.
    let mut b = std::fs::read(dir.join("small.npy")).unwrap();
    b.truncate(b.len() - 8);
    std::fs::write(dir.join("short.npy"), &b).unwrap();
    assert!(
        input::read_input(&dir.join("short.npy"), "")
            .unwrap_err()
            .to_string()
            .contains("truncated")
    );
    // An MCAP file without the topic names the topics it has.
    let ds = drape::dataset::Dataset::open(&f.test_dir).unwrap();
    let mcap = f.test_dir.join(&ds.manifest.shards[0].file);
    let e = input::read_input(&mcap, "/kinect/depth")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no message on topic /kinect/depth") && e.contains("/camera/depth/image"),
        "{e}"
    );
    // An empty directory.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let e = input::read_input(&empty, "").unwrap_err().to_string();
    assert!(e.contains("no .npy or .png"), "{e}");
    // A frame without any object in range (a far wall only) is answered "no garment".
    let r = Recognizer::new(&f.model).unwrap();
    let wall = DepthImage {
        width: 64,
        height: 48,
        depth: vec![9.0; 64 * 48],
        mask: None,
        source: "wall".into(),
        camera: None,
        stamp: None,
        gripper: None,
        tf: None,
    };
    let (none, _) = r.recognize(&[wall]).unwrap();
    assert_eq!(
        (none.category, none.label, none.frames_used),
        (None, None, 0)
    );
    assert!(none.reason.unwrap().starts_with("no garment: no object"));
    // A dataset with one label per garment, and one with a single garment.
    let one = dir.join("one-label");
    write_dataset(
        &one,
        &SyntheticConfig {
            labels: vec![2],
            dome_cameras: vec![1, 1, 1, 1, 1],
            ..Default::default()
        },
    )
    .unwrap();
    let e = train(&one, &PipelineConfig::small(), Progress::NONE)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("only grasp point label [2]") && e.contains("at least two labels"),
        "{e}"
    );
    let single = dir.join("one-garment");
    write_dataset(
        &single,
        &SyntheticConfig {
            garments: vec!["jeans".into()],
            labels: vec![1, 2],
            dome_cameras: vec![1, 1, 1, 1, 1],
            ..Default::default()
        },
    )
    .unwrap();
    let e = train(&single, &PipelineConfig::small(), Progress::NONE)
        .unwrap_err()
        .to_string();
    assert!(e.contains("only one garment category"), "{e}");
}

#[test]
fn cli_recognize_prints_json_and_reports_errors() {
    let f = fixture();
    let dir = f.dir.join("cli");
    std::fs::create_dir_all(&dir).unwrap();
    let (shard, img) = first_view(&f.train_dir);
    let npy = dir.join("view.npy");
    input::write_npy_f32(&npy, img.width, img.height, &img.depth).unwrap();
    let exe = env!("CARGO_BIN_EXE_drape");
    let out = std::process::Command::new(exe)
        .args(["recognize", "--model"])
        .arg(&f.model_path)
        .arg(&npy)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["category"].as_str(), Some(shard.meta.category.as_str()));
    assert_eq!(v["frames"], 1);
    // A missing model is an error with exit status 1 and the path in the message.
    let out = std::process::Command::new(exe)
        .args(["recognize", "--model", "/nonexistent/m.drape"])
        .arg(&npy)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/m.drape"));
}

/// Writes dataset `src` as an external set in `dir`: each shard's views as `.npy` frames (only
/// the garment's depth: what a segmentation of a real frame would keep) and a `truth.json` giving
/// half the grasps by label, a quarter by vertex, a quarter by flat-garment point.
fn export_as_external(src: &Path, dir: &Path) {
    use drape::pipeline::external::TRUTH_FILE;
    let ds = drape::dataset::Dataset::open(src).unwrap();
    let mut grasps = Vec::new();
    for (i, shard) in ds.shards().enumerate() {
        let shard = shard.unwrap();
        let sub = dir.join(format!("grasp_{i:02}"));
        std::fs::create_dir_all(&sub).unwrap();
        for (k, v) in shard.views.iter().enumerate() {
            // Only the garment's depth: what a segmentation of a real frame would keep.
            let depth: Vec<f32> = v
                .depth
                .iter()
                .zip(&v.mask)
                .map(|(&d, &m)| if m != 0 { d } else { f32::NAN })
                .collect();
            input::write_npy_f32(
                &sub.join(format!("{k:03}.npy")),
                v.intrinsics.width as usize,
                v.intrinsics.height as usize,
                &depth,
            )
            .unwrap();
        }
        let g =
            cloth_sim::garment::template(&shard.meta.garment, cloth_sim::Size::M, 0.015).unwrap();
        // Half the grasps by label, a quarter by vertex, a quarter by flat-garment point.
        let mut e = serde_json::json!({
            "frames": format!("grasp_{i:02}/"),
            "category": shard.meta.category,
            "garment": shard.meta.garment,
        });
        let l = shard.meta.label;
        match i % 4 {
            0 | 1 => e["label"] = l.into(),
            2 => e["grasp_vertex"] = g.label(l).unwrap().vertex.into(),
            _ => {
                let p = g.geometry.flat[l as usize - 1];
                e["grasp_point"] = serde_json::json!([p[0], p[1]]);
            }
        }
        grasps.push(e);
    }
    std::fs::write(
        dir.join(TRUTH_FILE),
        serde_json::to_vec(&serde_json::json!({ "grasps": grasps })).unwrap(),
    )
    .unwrap();
}

/// An external test set (`truth.json` + `.npy` frames, as another simulator or a real
/// recording would provide) is scored like the drape dataset it was exported from: the same
/// grasps, the same truth and (up to segmentation) the same categories; a grasp given by its
/// vertex or point is scored from that point.
#[test]
fn external_test_sets_score_like_drape_test_sets() {
    use drape::pipeline::eval::evaluate_model;
    use drape::pipeline::external::{TRUTH_FILE, external_features, is_external};
    let f = fixture();
    let dir = f.dir.join("external");
    let _ = std::fs::remove_dir_all(&dir);
    // The ideal-sensor training shards: their depth is valid on the whole mask, so segmenting
    // the exported frames recovers the masks and the features are the shards' own.
    export_as_external(&f.train_dir, &dir);
    assert!(is_external(&dir) && !is_external(&f.test_dir));
    let ext = evaluate_model(&f.model, &external_features(&dir, &f.model).unwrap()).unwrap();
    let (_, testf) = dataset_features(&f.train_dir, &f.model, Progress::NONE).unwrap();
    let own = evaluate_model(&f.model, &testf).unwrap();
    let (a, b) = (&ext.test[0].trials, &own.test[0].trials);
    assert_eq!(a.len(), 12);
    assert_eq!(a.len(), b.len());
    let mut same = 0;
    for (x, y) in a.iter().zip(b) {
        assert_eq!(
            (x.true_category, x.true_label),
            (y.true_category, y.true_label)
        );
        assert_eq!(x.random_grasp, x.shard % 4 >= 2, "{x:?}");
        // Every grasp of this set is at a label: its nearest label is 0 cm away.
        assert!(x.nearest_label_cm.unwrap() < 1e-6, "{x:?}");
        same += usize::from((x.category, x.label) == (y.category, y.label));
        // Scored from the grasp point: 0 cm when the predicted label is the true one.
        if x.category == Some(x.true_category) {
            let d = x
                .point_distance_cm
                .expect("an external grasp is scored from its point");
            // Along the cloth too, on the garment the truth names (its images included).
            let geo = x
                .label_geodesic_cm
                .expect("an external grasp is scored on its garment");
            assert!(geo + 0.6 >= d, "geodesic {geo} below the flat {d}: {x:?}");
            assert!(x.point_geodesic_cm.is_some(), "{x:?}");
            if x.label == Some(x.true_label) {
                assert!(d < 1e-6 && geo < 1e-6, "{x:?}");
            }
            // So is the continuous estimate.
            let e = x
                .estimate_distance_cm
                .expect("a decided grasp has an estimate");
            assert!(e.is_finite() && e >= 0.0, "{x:?}");
        } else {
            assert!(x.estimate_distance_cm.is_none(), "{x:?}");
        }
    }
    // Segmentation (nearest connected object, no mask) cuts some folded views differently from
    // the renderer's masks, which moves grasp labels more than categories.
    let cats = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.category == y.category)
        .count();
    assert!(
        cats >= 10,
        "{cats} of 12 categories agree with the shards' ({same} decisions)"
    );

    // `drape eval --model-only` scores it without a --data set; the report names the set the
    // model was trained on.
    let report = dir.join("report");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_drape"))
        .args(["eval", "--model-only", "--model"])
        .arg(&f.model_path)
        .arg("--test")
        .arg(&dir)
        .arg("--out")
        .arg(&report)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(md.contains(&f.model.training.dataset), "{md}");
    assert!(md.contains("Scored by the continuous estimate"), "{md}");
    assert!(
        md.contains("Of the 6 random-point grasps, 6 lie within 15 cm of some grasp point label"),
        "{md}"
    );
    let t3 = std::fs::read_to_string(report.join("table3.csv")).unwrap();
    let header = t3.lines().next().unwrap();
    assert!(
        header.contains(",estimate_distance_cm,label_geodesic_cm,")
            && header.ends_with(",point_radius_cm"),
        "{t3}"
    );
    assert!(md.contains("test data content (SHA-256"), "{md}");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_drape"))
        .args(["eval", "--model"])
        .arg(&f.model_path)
        .output()
        .unwrap();
    assert!(!out.status.success(), "--data is needed for Table I");

    // Bad truth files name the field.
    for (body, needle) in [
        (r#"{"grasps": []}"#, "grasps"),
        (
            r#"{"grasps": [{"frames": "grasp_00/", "category": "kilt", "label": 1}]}"#,
            "kilt",
        ),
        (
            r#"{"grasps": [{"frames": "grasp_00/", "category": "jeans"}]}"#,
            "exactly one",
        ),
        (
            r#"{"grasps": [{"frames": "grasp_00/", "category": "jeans", "label": 1, "colour": 3}]}"#,
            "colour",
        ),
        (
            r#"{"grasps": [{"frames": "grasp_00/", "category": "jeans", "grasp_vertex": 99999999}]}"#,
            "99999999",
        ),
    ] {
        std::fs::write(dir.join(TRUTH_FILE), body).unwrap();
        let e = external_features(&dir, &f.model).unwrap_err().to_string();
        assert!(
            e.contains(needle) && e.contains(TRUTH_FILE),
            "{needle}: {e}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `drape select` tries every grid point with both grasp estimates, and its scores are what
/// training with the chosen configuration and scoring the validation set give: the mean over
/// garments of the grasps within 15 cm by the chosen estimate.
#[test]
fn selection_scores_both_estimates_and_its_choice_reproduces() {
    use drape::pipeline::Estimate;
    use drape::pipeline::eval::evaluate_model;
    use drape::pipeline::select::{Grid, markdown, select};
    let f = fixture();
    let grid = Grid {
        lambda: vec![0.15],
        metric_weight: vec![1.0],
        vote_threshold: vec![0.5, 0.6],
        estimate: vec![Estimate::Label, Estimate::Continuous],
        site_spacing: vec![0.08],
    };
    let val = vec![f.test_dir.clone()];
    let sel = select(
        &f.train_dir,
        &val,
        &PipelineConfig::small(),
        &grid,
        Progress::NONE,
    )
    .unwrap();
    assert_eq!(sel.candidates.len(), 4);
    let kinds: Vec<Estimate> = sel.candidates.iter().map(|c| c.estimate).collect();
    assert_eq!(
        kinds,
        [
            Estimate::Label,
            Estimate::Continuous,
            Estimate::Label,
            Estimate::Continuous
        ]
    );
    let best = &sel.candidates[sel.best];
    assert_eq!(sel.config.grasp_estimate, best.estimate);
    assert_eq!(sel.config.classifier.vote_threshold, best.vote_threshold);
    let model = train(&f.train_dir, &sel.config, Progress::NONE).unwrap();
    let (_, vf) = dataset_features(&f.test_dir, &model, Progress::NONE).unwrap();
    let ev = evaluate_model(&model, &vf).unwrap();
    let trials = &ev.test[0].trials;
    scores_match_the_candidates(&sel, trials, model.garments.len() as u32);
    let md = markdown(&sel, &f.train_dir, &val);
    assert!(
        md.contains("| continuous |") && md.contains("| label |"),
        "{md}"
    );
}

/// `drape select` takes an external set as its validation set: its frames take recognition's
/// path with each λ's codebook, and a candidate's score is what the model trained with its
/// configuration scores on the external set.
#[test]
fn selection_on_an_external_validation_set_scores_what_its_model_scores() {
    use drape::pipeline::Estimate;
    use drape::pipeline::eval::evaluate_model;
    use drape::pipeline::external::external_features;
    use drape::pipeline::select::{Grid, select};
    let f = fixture();
    let dir = f.dir.join("external-validation");
    let _ = std::fs::remove_dir_all(&dir);
    export_as_external(&f.test_dir, &dir);
    let grid = Grid {
        lambda: vec![0.15],
        metric_weight: vec![1.0],
        vote_threshold: vec![0.5, 0.6],
        estimate: vec![Estimate::Label, Estimate::Continuous],
        site_spacing: vec![0.08],
    };
    let val = vec![dir.clone()];
    let sel = select(
        &f.train_dir,
        &val,
        &PipelineConfig::small(),
        &grid,
        Progress::NONE,
    )
    .unwrap();
    assert_eq!(sel.candidates.len(), 4);
    let model = train(&f.train_dir, &sel.config, Progress::NONE).unwrap();
    let ev = evaluate_model(&model, &external_features(&dir, &model).unwrap()).unwrap();
    let trials = &ev.test[0].trials;
    assert_eq!(
        trials.len(),
        drape::dataset::Dataset::open(&f.test_dir)
            .unwrap()
            .manifest
            .shards
            .len()
    );
    scores_match_the_candidates(&sel, trials, model.garments.len() as u32);
    std::fs::remove_dir_all(&dir).ok();
}

/// Each estimate's candidate at the chosen vote threshold scored what the trials say: the mean
/// over garments of the share within 15 cm.
fn scores_match_the_candidates(
    sel: &drape::pipeline::select::Selection,
    trials: &[drape::pipeline::eval::Trial],
    garments: u32,
) {
    use drape::pipeline::Estimate;
    use drape::pipeline::eval::cumulative_within;
    let best = &sel.candidates[sel.best];
    for e in [Estimate::Label, Estimate::Continuous] {
        let per: Vec<f64> = (0..garments)
            .map(|c| {
                let d: Vec<Option<f64>> = trials
                    .iter()
                    .filter(|t| t.true_category == c)
                    .map(|t| t.score_of(e))
                    .collect();
                cumulative_within(&d, &[15.0])[0]
            })
            .collect();
        let s = per.iter().sum::<f64>() / per.len() as f64;
        let c = sel
            .candidates
            .iter()
            .find(|c| c.estimate == e && c.vote_threshold == best.vote_threshold)
            .unwrap();
        assert!((s - c.score).abs() < 1e-12, "{e:?}: {s} vs {}", c.score);
    }
}
