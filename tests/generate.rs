//! `drape generate` as a library call: deterministic files, resumable after a kill, refusal of a
//! changed configuration, and clear errors for bad requests. Kept small (a coarse shorts mesh,
//! a few low-resolution views) so it runs in seconds.

use depth_render::{Backend, Intrinsics, RenderConfig};
use drape::generate::{GenerateConfig, ViewSpec, generate, shard_file};
use drape::progress::Progress;
use drape::{Error, dataset};
use std::fs;
use std::path::{Path, PathBuf};

fn tiny() -> GenerateConfig {
    let mut cfg = GenerateConfig {
        garments: vec!["shorts".into()],
        labels: Some(vec![1, 7]),
        edge_length: 0.04,
        views: ViewSpec::Rotate(3),
        sensor: "kinect".into(),
        seed: 5,
        perturb_material: 0.3,
        intrinsics: Intrinsics {
            width: 80,
            height: 60,
            fx: 66.0,
            fy: 66.0,
            cx: 39.5,
            cy: 29.5,
        },
        ..Default::default()
    };
    cfg.drape.max_steps = 60;
    cfg
}

fn render() -> RenderConfig {
    RenderConfig {
        backend: Backend::Reference,
        ..Default::default()
    }
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("drape-gen-{name}-{}", std::process::id()));
    fs::remove_dir_all(&d).ok();
    d
}

fn bytes(dir: &Path, f: &str) -> Vec<u8> {
    fs::read(dir.join(f)).unwrap()
}

#[test]
fn deterministic_resumable_and_refuses_a_changed_config() {
    let cfg = tiny();
    let (a, b) = (scratch("a"), scratch("b"));
    let r = generate(&a, &cfg, false, 2, &render(), Progress::NONE).unwrap();
    assert_eq!((r.written, r.skipped), (2, 0));
    generate(&b, &cfg, false, 1, &render(), Progress::NONE).unwrap();
    let files = [shard_file("shorts", 1), shard_file("shorts", 7)];
    for f in &files {
        assert_eq!(
            bytes(&a, f),
            bytes(&b, f),
            "{f} differs between two runs with the same seed"
        );
    }

    // The dataset reads back with its manifest and views.
    let ds = dataset::Dataset::open(&a).unwrap();
    assert!(ds.manifest.complete);
    assert_eq!(ds.manifest.shards.len(), 2);
    let shard = ds.shards().next().unwrap().unwrap();
    assert_eq!(shard.views.len(), 3);
    assert_eq!(shard.meta.sensor, "kinect");
    assert!(shard.views.iter().all(|v| v.height_group == 0));
    assert!(shard.views[0].mask.contains(&255), "the garment is in view");
    assert!(
        shard
            .mesh_ply
            .as_ref()
            .is_some_and(|p| p.starts_with(b"ply"))
    );

    // A killed run: one shard missing, a partial file left behind. The rerun redoes exactly that.
    fs::remove_file(a.join(&files[1])).unwrap();
    fs::write(a.join(format!(".{}.partial", files[1])), b"half a shard").unwrap();
    let before = fs::metadata(a.join(&files[0])).unwrap().modified().unwrap();
    let r = generate(&a, &cfg, false, 1, &render(), Progress::NONE).unwrap();
    assert_eq!((r.written, r.skipped), (1, 1));
    assert_eq!(
        fs::metadata(a.join(&files[0])).unwrap().modified().unwrap(),
        before,
        "a finished shard was rewritten"
    );
    assert_eq!(bytes(&a, &files[1]), bytes(&b, &files[1]));
    assert!(!a.join(format!(".{}.partial", files[1])).exists());

    // A dataset begun by a build with another solver revision is refused: its drapes differ.
    let manifest = a.join("manifest.json");
    let original = fs::read(&manifest).unwrap();
    let mut v: serde_json::Value = serde_json::from_slice(&original).unwrap();
    assert_eq!(v["code_version"], drape::generate::code_version().as_str());
    v["code_version"] = "0.1.0 (drape solver revision 8)".into();
    fs::write(&manifest, serde_json::to_vec(&v).unwrap()).unwrap();
    match generate(&a, &cfg, false, 1, &render(), Progress::NONE) {
        Err(Error::ConfigChanged { field, old, .. }) => {
            assert_eq!(
                (field.as_str(), old.as_str()),
                ("code_version", "0.1.0 (drape solver revision 8)")
            )
        }
        r => panic!("expected a refusal, got {r:?}"),
    }
    fs::write(&manifest, &original).unwrap();

    // Another config is refused, naming the field; --force regenerates.
    let other = GenerateConfig {
        seed: 6,
        ..cfg.clone()
    };
    match generate(&a, &other, false, 1, &render(), Progress::NONE) {
        Err(Error::ConfigChanged { field, .. }) => assert_eq!(field, "seed"),
        r => panic!("expected a refusal, got {r:?}"),
    }
    let r = generate(&a, &other, true, 1, &render(), Progress::NONE).unwrap();
    assert_eq!(r.written, 2);
    assert_ne!(
        bytes(&a, &files[0]),
        bytes(&b, &files[0]),
        "another seed gives another shard"
    );

    // A damaged finished shard is re-verified on resume, rewritten and reported.
    let kept = bytes(&a, &files[0]);
    fs::write(a.join(&files[0]), b"not an mcap file").unwrap();
    let r = generate(&a, &other, false, 1, &render(), Progress::NONE).unwrap();
    assert_eq!((r.written, r.skipped), (1, 1));
    assert_eq!(r.rewritten.len(), 1);
    assert_eq!(r.rewritten[0].0, files[0]);
    assert!(r.rewritten[0].1.contains("damaged"), "{:?}", r.rewritten);
    assert_eq!(bytes(&a, &files[0]), kept);
    fs::remove_dir_all(&a).ok();
    fs::remove_dir_all(&b).ok();
}

#[test]
fn bad_requests_are_clear_errors() {
    let out = scratch("bad");
    let unknown = GenerateConfig {
        garments: vec!["kilt".into()],
        ..tiny()
    };
    let e = generate(&out, &unknown, false, 1, &render(), Progress::NONE)
        .unwrap_err()
        .to_string();
    assert!(e.contains("kilt") && e.contains("sweater"), "{e}");
    let label = GenerateConfig {
        labels: Some(vec![26]),
        ..tiny()
    };
    let e = generate(&out, &label, true, 1, &render(), Progress::NONE)
        .unwrap_err()
        .to_string();
    assert!(e.contains("26") && e.contains("shorts"), "{e}");
    let sensor = GenerateConfig {
        sensor: "lidar".into(),
        ..tiny()
    };
    let e = generate(&out, &sensor, true, 1, &render(), Progress::NONE)
        .unwrap_err()
        .to_string();
    assert!(e.contains("lidar"), "{e}");
    assert!("rotate:0".parse::<ViewSpec>().is_err() && "sphere".parse::<ViewSpec>().is_err());
    // An output path below a regular file cannot be created.
    let file = scratch("file");
    fs::write(&file, b"x").unwrap();
    let e = generate(
        &file.join("sub"),
        &tiny(),
        false,
        1,
        &render(),
        Progress::NONE,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("sub"), "{e}");
    fs::remove_file(&file).ok();
    fs::remove_dir_all(&out).ok();
}

/// On a headless machine with XDG_RUNTIME_DIR unset, Mesa's software adapters printed
/// "XDG_RUNTIME_DIR is invalid or not set" on every adapter probe, burying the generator's
/// progress; the command line now gives them a private directory. (Where the probe finds a
/// hardware adapter and never loads Mesa, this cannot fail.)
#[test]
fn the_cli_keeps_mesa_quiet_without_a_runtime_dir() {
    let dir = scratch("cli_runtime_dir");
    let tmp = dir.join("tmp");
    fs::create_dir_all(&tmp).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_drape"))
        .args(["generate", "--garments", "shorts", "--labels", "1"])
        .args(["--edge-length", "0.04", "--views", "rotate:2", "--out"])
        .arg(dir.join("ds"))
        .env_remove("XDG_RUNTIME_DIR")
        .env("TMPDIR", &tmp)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("XDG_RUNTIME_DIR"), "{stderr}");
    let made = fs::read_dir(&tmp).unwrap().flatten().map(|e| e.path());
    let runtime: Vec<PathBuf> = made
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("drape-runtime-")
        })
        .collect();
    assert_eq!(runtime.len(), 1, "{runtime:?}");
    use std::os::unix::fs::PermissionsExt;
    let mode = fs::metadata(&runtime[0]).unwrap().permissions().mode();
    assert_eq!(mode & 0o777, 0o700);
}

/// `--vary-set` changes the preset's ranges and the manifest records them; a key that is no
/// field is refused, naming the fields.
#[test]
fn the_cli_sets_variation_ranges_and_records_them() {
    let dir = scratch("cli_vary_set");
    let run = |set: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_drape"))
            .args(["generate", "--garments", "shorts", "--labels", "1"])
            .args([
                "--edge-length",
                "0.04",
                "--views",
                "rotate:2",
                "--vary",
                "train",
            ])
            .args(["--vary-set", set, "--out"])
            .arg(dir.join("ds"))
            .output()
            .unwrap()
    };
    let out = run("tilt_deg=25,bend_range=6");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = dataset::Dataset::open(&dir.join("ds")).unwrap().manifest;
    let v = &m.config["variation"];
    assert_eq!(v["tilt_deg"], 25.0);
    assert_eq!(v["bend_range"], 6.0);
    assert_eq!(v["grasp_radius_m"], 0.03);
    let t = truth(&dir.join("ds"), &m.shards[0].file);
    assert!(t.tilt_deg <= 25.0 && t.bend_factor <= 6.0);
    let out = run("tilt=25");
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("no variation field `tilt`") && stderr.contains("tilt_deg"),
        "{stderr}"
    );
}

fn truth(dir: &Path, file: &str) -> drape::variation::GraspTruth {
    let s = dataset::read_shard(&dir.join(file)).unwrap();
    serde_json::from_str(
        s.meta
            .grasp
            .as_deref()
            .expect("the shard records its grasp"),
    )
    .unwrap()
}

/// The variation reaches every shard, seeded by the dataset seed and the shard: several drapes
/// per label differ from each other, each grasp lies within the grasp radius of its label (plus
/// one mesh edge for a grasp moved to the other layer), random grasps record their point and
/// nearest label, and the files are the same bytes whatever the number of jobs.
#[test]
fn varied_drapes_are_recorded_seeded_and_deterministic() {
    let variation = drape::variation::Variation {
        drapes_per_label: 2,
        ..drape::variation::Variation::train()
    };
    let cfg = GenerateConfig {
        labels: Some(vec![7]),
        variation: variation.clone(),
        // The cloth is drawn around the preset (perturbed, it would be drawn around that).
        perturb_material: 0.0,
        ..tiny()
    };
    let (a, b) = (scratch("vary-a"), scratch("vary-b"));
    generate(&a, &cfg, false, 2, &render(), Progress::NONE).unwrap();
    generate(&b, &cfg, false, 1, &render(), Progress::NONE).unwrap();
    let files = ["shorts_007-00.mcap", "shorts_007-01.mcap"];
    for f in files {
        assert_eq!(bytes(&a, f), bytes(&b, f), "{f} depends on the job count");
    }
    assert_ne!(bytes(&a, files[0]), bytes(&a, files[1]));
    let (t0, t1) = (truth(&a, files[0]), truth(&a, files[1]));
    assert_ne!(t0.proportions, t1.proportions);
    for t in [&t0, &t1] {
        assert!(!t.random && t.label_points.len() == 25);
        let d = t.distance_to_label_cm(7).unwrap();
        assert!(
            d <= 100.0 * (variation.grasp_radius_m + 0.04) + 1e-9,
            "grasp {d:.1} cm from label 7: {t:?}"
        );
        // The garment is a point of the shorts' family inside the training box, its cut is
        // the family's at that point, and the size it is sold as is S, M or L.
        let family = t.family.as_ref().expect("the family point is recorded");
        assert_eq!(family.region, drape::variation::Region::Inside);
        assert!(family.u.iter().all(|u| u.abs() <= variation.family));
        assert_eq!(
            t.proportions,
            cloth_sim::garment::family::proportions(cloth_sim::Category::Shorts, &family.u)
                .unwrap()
        );
        assert!(matches!(
            t.size,
            Some(cloth_sim::Size::S | cloth_sim::Size::M | cloth_sim::Size::L)
        ));
        // The cloth likewise, its material the twill range's at its point.
        let cloth = t.cloth.as_ref().expect("the cloth is recorded");
        assert_eq!(cloth.region, drape::variation::Region::Inside);
        assert!(cloth.u.iter().all(|u| u.abs() <= variation.cloth));
        let range = cloth_sim::material::ClothRange::of(cloth_sim::Category::Shorts);
        assert!((range.density.0..=range.density.1).contains(&cloth.material.density));
        assert!((range.thickness.0..=range.thickness.1).contains(&cloth.thickness));
        assert_eq!(t.bend_factor, 1.0);
        assert!(t.start_roll_deg.abs() <= variation.start_roll_deg);
        assert!(t.start_curl != 0.0 && t.start_curl.abs() <= variation.start_curl);
        assert!(t.start_curl_axis_deg.abs() <= 90.0);
        assert!(t.tilt_deg > 0.0 && t.tilt_deg <= variation.tilt_deg);
        assert!((0.0..360.0).contains(&t.tilt_axis_deg));
    }
    assert_ne!(t0.start_curl, t1.start_curl);
    assert_ne!(t0.tilt_axis_deg, t1.tilt_axis_deg);
    assert_ne!(t0.cloth, t1.cloth);

    // Held out: every coordinate of the cut and of the cloth beyond the training box.
    let h = scratch("vary-held-out");
    let held = GenerateConfig {
        labels: Some(vec![7]),
        variation: drape::variation::Variation {
            held_out: 1.0,
            ..drape::variation::Variation::test()
        },
        ..tiny()
    };
    generate(&h, &held, false, 2, &render(), Progress::NONE).unwrap();
    let t = truth(&h, "shorts_007.mcap");
    let (f, c) = (t.family.unwrap(), t.cloth.unwrap());
    assert_eq!(
        (f.region, c.region),
        (
            drape::variation::Region::Outside,
            drape::variation::Region::Outside
        )
    );
    let bx = drape::variation::Variation::TRAINING_BOX;
    assert!(
        f.u.iter()
            .chain(&c.u)
            .all(|u| u.abs() > bx && u.abs() <= 1.0),
        "{f:?} {c:?}"
    );
    fs::remove_dir_all(h).ok();
    // The manifest says how each drape ended, as its shard's statistics do.
    let ds = drape::dataset::Dataset::open(&a).unwrap();
    for e in &ds.manifest.shards {
        let rec = e.drape.expect("a drape's shard has its record");
        let meta = drape::dataset::read_shard(&a.join(&e.file)).unwrap().meta;
        assert_eq!(Some(rec), drape::dataset::DrapeRecord::of_meta(&meta));
        assert!(rec.steps > 0 && rec.max_strain.is_finite() && rec.max_strain < 0.2);
    }

    // Random grasps: their label is the one nearest their point, in the manifest too.
    let r = scratch("vary-random");
    let rc = GenerateConfig {
        grasps: "random:2".parse().unwrap(),
        ..tiny()
    };
    generate(&r, &rc, false, 2, &render(), Progress::NONE).unwrap();
    let ds = dataset::Dataset::open(&r).unwrap();
    assert_eq!(ds.manifest.shards.len(), 2);
    for s in &ds.manifest.shards {
        let t = truth(&r, &s.file);
        assert!(t.random && s.file.starts_with("shorts_r000"));
        assert_eq!(
            s.label,
            drape::variation::nearest_label(&t.label_points, t.point)
        );
        let nearest = t.distance_to_label_cm(s.label).unwrap();
        assert!((1..=25).all(|l| t.distance_to_label_cm(l).unwrap() >= nearest));
    }

    // The dataset seed reaches the drape itself, not only the material and the noise.
    let (s5, s6) = (scratch("seed5"), scratch("seed6"));
    let plain = GenerateConfig {
        labels: Some(vec![1]),
        perturb_material: 0.0,
        sensor: "ideal".into(),
        ..tiny()
    };
    generate(&s5, &plain, false, 1, &render(), Progress::NONE).unwrap();
    generate(
        &s6,
        &GenerateConfig { seed: 6, ..plain },
        false,
        1,
        &render(),
        Progress::NONE,
    )
    .unwrap();
    let mesh = |d: &Path| {
        dataset::read_shard(&d.join(shard_file("shorts", 1)))
            .unwrap()
            .mesh_ply
    };
    assert_ne!(mesh(&s5), mesh(&s6), "the seed did not change the drape");
    for d in [a, b, r, s5, s6] {
        fs::remove_dir_all(d).ok();
    }
}

#[test]
fn bad_variations_are_refused_before_any_work() {
    let out = scratch("bad-vary");
    for (v, field) in [
        (
            drape::variation::Variation {
                drapes_per_label: 0,
                ..Default::default()
            },
            "drapes_per_label",
        ),
        (
            drape::variation::Variation {
                other_layer: 1.5,
                ..Default::default()
            },
            "other_layer",
        ),
        (
            drape::variation::Variation {
                bend_range: f64::NAN,
                ..Default::default()
            },
            "bend_range",
        ),
    ] {
        let cfg = GenerateConfig {
            variation: v,
            ..tiny()
        };
        match generate(&out, &cfg, false, 1, &render(), Progress::NONE) {
            Err(Error::InvalidParameter { field: f, .. }) => assert_eq!(f, field),
            r => panic!("{field}: expected a refusal, got {r:?}"),
        }
        assert!(!out.join("manifest.json").exists());
    }
    for bad in ["random:0", "random:x", "labels:3", "random:4294967295"] {
        assert!(bad.parse::<drape::variation::GraspSpec>().is_err(), "{bad}");
    }
    assert!("random:0".parse::<ViewSpec>().is_err());
    assert!("random:100000000".parse::<ViewSpec>().is_err());
    let neg = GenerateConfig {
        perturb_material: -1.0,
        ..tiny()
    };
    assert!(generate(&out, &neg, false, 1, &render(), Progress::NONE).is_err());
    fs::remove_dir_all(&out).ok();
}

#[test]
fn the_three_phases_by_hand_write_what_generate_writes() {
    use drape::generate::{Plan, ShardOutcome, finish, make_planned_shard, prepare};
    let cfg = tiny();
    let (a, b) = (scratch("phases-a"), scratch("phases-b"));
    generate(&a, &cfg, false, 1, &render(), Progress::NONE).unwrap();
    fs::create_dir_all(&b).unwrap();
    let lock = drape::lock::DatasetLock::acquire(&b).unwrap();
    // The plan crosses a process boundary as JSON; the shards run in reverse order.
    let plan: Plan = serde_json::from_str(
        &serde_json::to_string(&prepare(&lock, &cfg, false).unwrap()).unwrap(),
    )
    .unwrap();
    assert_eq!(
        (plan.shards.len(), plan.todo.len(), plan.skipped),
        (2, 2, 0)
    );
    let renderer = depth_render::Renderer::new(&render()).unwrap();
    let mut outcomes: Vec<ShardOutcome> = Vec::new();
    let first = make_planned_shard(&b, &cfg, &plan.todo[1], &renderer).unwrap();
    // Without every shard, the manifest stays incomplete.
    let e = finish(&lock, &cfg, &plan, std::slice::from_ref(&first)).unwrap_err();
    assert!(e.to_string().contains(&plan.todo[0].file), "{e}");
    assert!(
        !dataset::read_manifest(&b.join(dataset::MANIFEST))
            .unwrap()
            .complete
    );
    outcomes.push(first);
    outcomes.push(make_planned_shard(&b, &cfg, &plan.todo[0], &renderer).unwrap());
    let r = finish(&lock, &cfg, &plan, &outcomes).unwrap();
    assert_eq!((r.written, r.skipped), (2, 0));
    for f in [
        dataset::MANIFEST,
        &shard_file("shorts", 1),
        &shard_file("shorts", 7),
    ] {
        assert_eq!(bytes(&a, f), bytes(&b, f), "{f} differs");
    }
    // A shard whose file is not the one its id names is refused, not written.
    let mut wrong = plan.todo[0].clone();
    wrong.file = "../elsewhere.mcap".into();
    assert!(make_planned_shard(&b, &cfg, &wrong, &renderer).is_err());
    drop(lock);
    fs::remove_dir_all(&a).ok();
    fs::remove_dir_all(&b).ok();
}

/// `drape garments --family` prints every category's family and cloth ranges with the part
/// the training preset draws: the jeans' size grade ±2.5 steps, of which training sees ±1.5.
#[test]
fn the_cli_lists_the_garment_families_and_the_training_box() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_drape"))
        .args(["garments", "--family"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for c in cloth_sim::Category::ALL {
        let rows = stdout.lines().filter(|l| l.starts_with(c.name())).count();
        let want =
            cloth_sim::garment::family::parameters(c).len() + cloth_sim::material::CLOTH_PARAMETERS;
        assert_eq!(rows, want, "{}: {stdout}", c.name());
    }
    let grade = stdout
        .lines()
        .find(|l| l.starts_with("jeans") && l.contains(" grade "))
        .unwrap();
    let cols: Vec<&str> = grade.split_whitespace().collect();
    assert_eq!(
        &cols[2..],
        &["-2.500", "0.000", "2.500", "-1.500", "–", "1.500"],
        "{grade}"
    );
}

/// A dataset drawn through several cameras: each shard is rendered through one of them
/// (every view of a shard the same, recorded in its CameraInfo), both appear, and the draw is
/// the same for the same seed.
#[test]
fn each_shard_draws_its_camera_from_the_dataset_s_cameras() {
    let small = Intrinsics {
        width: 64,
        height: 48,
        fx: 52.8,
        fy: 52.8,
        cx: 31.5,
        cy: 23.5,
    };
    let cfg = GenerateConfig {
        labels: Some(vec![1, 4, 7, 10, 13, 16]),
        cameras: vec![tiny().intrinsics, small],
        ..tiny()
    };
    let (a, b) = (scratch("cameras-a"), scratch("cameras-b"));
    generate(&a, &cfg, false, 2, &render(), Progress::NONE).unwrap();
    generate(&b, &cfg, false, 1, &render(), Progress::NONE).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for l in [1, 4, 7, 10, 13, 16] {
        let f = shard_file("shorts", l);
        assert_eq!(bytes(&a, &f), bytes(&b, &f), "{f}");
        let shard = dataset::read_shard(&a.join(&f)).unwrap();
        let first = shard.views[0].intrinsics;
        assert!(cfg.cameras.contains(&first), "{first:?}");
        for v in &shard.views {
            assert_eq!(v.intrinsics, first);
            assert_eq!(v.depth.len(), (first.width * first.height) as usize);
        }
        seen.insert(first.width);
    }
    assert_eq!(seen.len(), 2, "six shards drew one camera only: {seen:?}");
    let mut too_many = cfg.clone();
    too_many.cameras = vec![small; drape::generate::MAX_CAMERAS + 1];
    let e = generate(
        &scratch("cameras-bad"),
        &too_many,
        false,
        1,
        &render(),
        Progress::NONE,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("cameras"), "{e}");
    for d in [a, b] {
        fs::remove_dir_all(d).ok();
    }
}
