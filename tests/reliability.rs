//! Bad inputs, damaged files and concurrent writers: each is refused with a message naming the
//! file, field and limit — never a panic, a hang, an unbounded allocation or a silent success.

use depth_render::{Backend, Intrinsics, RenderConfig};
use drape::dataset::{self, Pinhole, ShardMeta, ViewRecord, read_shard, write_shard};
use drape::generate::{GenerateConfig, ViewSpec, generate, shard_file};
use drape::progress::{Event, Progress};
use drape::{Error, pipeline::input};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("drape-rel-{name}-{}", std::process::id()));
    fs::remove_dir_all(&d).ok();
    fs::create_dir_all(&d).unwrap();
    d
}

/// A small shard in the real format: 3 views of 24 × 16, a mesh attachment.
fn small_shard(path: &Path) {
    let intr = Pinhole {
        width: 24,
        height: 16,
        fx: 30.0,
        fy: 30.0,
        cx: 11.5,
        cy: 7.5,
    };
    let views: Vec<ViewRecord> = (0..3)
        .map(|i| {
            let n = (intr.width * intr.height) as usize;
            let depth: Vec<f32> = (0..n)
                .map(|p| 0.9 + 0.002 * ((p * 7 + i) % 50) as f32)
                .collect();
            ViewRecord {
                intrinsics: intr,
                mask: depth
                    .iter()
                    .map(|&d| if d < 0.95 { 255 } else { 0 })
                    .collect(),
                depth,
                position: [i as f64, 1.0, 0.5],
                orientation: [0.0, 0.0, 0.0, 1.0],
                height_group: 2,
                azimuth_deg: 12.0 * i as f64,
            }
        })
        .collect();
    let meta = ShardMeta {
        garment: "shorts".into(),
        category: "shorts".into(),
        label: 3,
        size: "M".into(),
        material: "{}".into(),
        sensor: "ideal".into(),
        seed: 1,
        drape_stats: "{}".into(),
        code_version: "test".into(),
        grasp: None,
    };
    write_shard(
        path,
        &meta,
        &views,
        Some(b"ply\nformat ascii 1.0\nend_header\n"),
    )
    .unwrap();
}

/// Twenty single-byte flips at offsets spread over the whole file (first and last byte
/// included): every one is refused by `read_shard`, naming the shard. Before CRCs were checked
/// 19 of 20 passed.
#[test]
fn twenty_of_twenty_byte_flips_are_detected() {
    let dir = scratch("flips");
    let path = dir.join("shorts_003.mcap");
    small_shard(&path);
    let good = fs::read(&path).unwrap();
    read_shard(&path).expect("the intact shard reads");
    let n = good.len();
    let mut detected = 0;
    for k in 0..20 {
        let at = k * (n - 1) / 19;
        let mut bad = good.clone();
        bad[at] ^= 0x10;
        let p = dir.join(format!("flip{k:02}.mcap"));
        fs::write(&p, &bad).unwrap();
        match read_shard(&p) {
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains(&format!("flip{k:02}.mcap")), "{msg}");
                detected += 1;
            }
            Ok(_) => eprintln!("flip at byte {at} of {n} passed"),
        }
    }
    assert_eq!(detected, 20, "single-byte flips detected");

    // A truncated shard says so (it said "Bad magic number").
    let p = dir.join("short.mcap");
    fs::write(&p, &good[..n / 2]).unwrap();
    let e = read_shard(&p).unwrap_err().to_string();
    assert!(e.contains("truncated"), "{e}");
    fs::remove_dir_all(&dir).ok();
}

fn tiny() -> GenerateConfig {
    let mut cfg = GenerateConfig {
        garments: vec!["shorts".into()],
        labels: Some(vec![1]),
        edge_length: 0.04,
        views: ViewSpec::Rotate(2),
        intrinsics: Intrinsics {
            width: 40,
            height: 30,
            fx: 33.0,
            fy: 33.0,
            cx: 19.5,
            cy: 14.5,
        },
        ..Default::default()
    };
    cfg.drape.max_steps = 20;
    cfg
}

fn render() -> RenderConfig {
    RenderConfig {
        backend: Backend::Reference,
        ..Default::default()
    }
}

/// A second writer on a dataset directory is refused at once, naming the holder's PID, while
/// the first runs; a damaged finished shard is re-verified, rewritten and reported on resume,
/// and refused by readers meanwhile.
#[test]
fn one_writer_per_dataset_and_damaged_shards_are_rewritten() {
    let out = scratch("lock");
    let second = std::sync::Mutex::new(None);
    let hook = |e: Event<'_>| {
        if let Event::Begin {
            phase: "shards", ..
        } = e
        {
            // The first run holds the lock from here on.
            *second.lock().unwrap() =
                Some(generate(&out, &tiny(), false, 1, &render(), Progress::NONE));
        }
    };
    let r = generate(&out, &tiny(), false, 1, &render(), Progress::new(&hook)).unwrap();
    assert_eq!(r.written, 1);
    match second.into_inner().unwrap() {
        Some(Err(Error::Locked { holder, .. })) => {
            assert_eq!(holder, format!("PID {}", std::process::id()))
        }
        other => panic!("the second writer was not refused: {other:?}"),
    }

    // The complete manifest records each shard's SHA-256.
    let ds = dataset::Dataset::open(&out).unwrap();
    let file = shard_file("shorts", 1);
    let sha = ds.manifest.shards[0]
        .sha256
        .clone()
        .expect("a recorded hash");
    let path = out.join(&file);
    let good = fs::read(&path).unwrap();
    assert_eq!(sha, drape::integrity::sha256_hex(&good));

    let mut bad = good.clone();
    let mid = bad.len() / 2;
    bad[mid] ^= 1;
    fs::write(&path, &bad).unwrap();
    let e = ds.shards().next().unwrap().unwrap_err().to_string();
    assert!(e.contains(&file) && e.contains("damaged"), "{e}");

    let r = generate(&out, &tiny(), false, 1, &render(), Progress::NONE).unwrap();
    assert_eq!((r.written, r.skipped, r.rewritten.len()), (1, 0, 1));
    assert_eq!(r.rewritten[0].0, file);
    assert_eq!(
        fs::read(&path).unwrap(),
        good,
        "the rewrite is the same shard"
    );
    let r = generate(&out, &tiny(), false, 1, &render(), Progress::NONE).unwrap();
    assert_eq!((r.written, r.skipped), (0, 1));
    fs::remove_dir_all(&out).ok();
}

#[test]
fn bad_generation_requests_are_refused_before_any_work() {
    let out = std::env::temp_dir().join(format!("drape-rel-never-{}", std::process::id()));
    let refused = |cfg: GenerateConfig, words: &[&str]| {
        let e = generate(&out, &cfg, false, 1, &render(), Progress::NONE)
            .unwrap_err()
            .to_string();
        for w in words {
            assert!(e.contains(w), "{w:?} not in {e}");
        }
        assert!(
            !out.exists(),
            "refused only after creating {}",
            out.display()
        );
    };
    let base = tiny();
    refused(
        GenerateConfig {
            garments: vec!["shorts".into(), "shorts".into()],
            ..base.clone()
        },
        &["shorts", "twice"],
    );
    refused(
        GenerateConfig {
            labels: Some(vec![1, 1, 1]),
            ..base.clone()
        },
        &["labels", "twice"],
    );
    refused(
        GenerateConfig {
            labels: Some(vec![]),
            ..base.clone()
        },
        &["labels", "no label"],
    );
    for p in [-1.0, f64::NAN, 1.0, f64::INFINITY] {
        refused(
            GenerateConfig {
                perturb_material: p,
                ..base.clone()
            },
            &["perturb_material"],
        );
    }
    refused(
        GenerateConfig {
            views: ViewSpec::Rotate(100_000_000),
            ..base.clone()
        },
        &["views", "3600"],
    );
    refused(
        GenerateConfig {
            edge_length: 1e-6,
            ..base.clone()
        },
        &["edge_length", "0.004"],
    );
}

/// Runs the CLI under a 4 GB address-space limit (what an absurd size used to exceed).
fn drape_limited(args: &[&str]) -> (i32, String) {
    let mut script = String::from("ulimit -v 4000000; exec \"$0\"");
    for i in 0..args.len() {
        script += &format!(" \"${}\"", i + 1);
    }
    let out = Command::new("sh")
        .arg("-c")
        .arg(&script)
        .arg(env!("CARGO_BIN_EXE_drape"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Every absurd size is refused with exit status 1 (not a panic's 101, not a kill) and its
/// limit in the message, inside a 4 GB address space.
#[test]
fn absurd_sizes_are_refused_within_4_gb() {
    let dir = scratch("sizes");
    let ds = dir.join("ds").display().to_string();
    let cases: Vec<(Vec<&str>, &[&str])> = vec![
        (
            vec!["generate", "--out", &ds, "--labels", "1-4294967295"],
            &["999"],
        ),
        (
            vec!["generate", "--out", &ds, "--views", "rotate:100000000"],
            &["3600"],
        ),
        (
            vec!["generate", "--out", &ds, "--labels", ","],
            &["no label"],
        ),
        (
            vec!["generate", "--out", &ds, "--perturb-material", "NaN"],
            &["perturb_material"],
        ),
        (
            vec!["train", "--data", &ds, "--crop-size", "100000"],
            &["crop_size_px", "1024"],
        ),
        (
            vec!["train", "--data", &ds, "--codebook-size", "100000000"],
            &["n_atoms", "8192"],
        ),
        (
            vec!["train", "--data", &ds, "--groups", "9"],
            &["train_groups"],
        ),
    ];
    for (args, words) in &cases {
        let (code, err) = drape_limited(args);
        assert_eq!(code, 1, "{args:?}: {err}");
        for w in *words {
            assert!(err.contains(w), "{args:?}: {w:?} not in {err}");
        }
    }
    assert!(!dir.join("ds").exists());

    // A .npy whose shape's product overflows.
    let npy = dir.join("huge.npy");
    let header = "{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967297), }";
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend_from_slice(&(header.len() as u16).to_le_bytes());
    b.extend_from_slice(header.as_bytes());
    b.extend_from_slice(&[0; 64]);
    fs::write(&npy, &b).unwrap();
    let e = input::read_input(&npy, "").unwrap_err().to_string();
    assert!(e.contains("16384"), "{e}");
    fs::remove_dir_all(&dir).ok();
}

/// Refusals of the command line that come before any work: special files, unknown config keys,
/// an output that is a directory, an interrupted dataset.
#[test]
fn files_are_checked_before_work_starts() {
    let dir = scratch("files");
    // A FIFO named like an image: opening it would block forever.
    let fifo = dir.join("x.npy");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let e = input::read_input(&fifo, "").unwrap_err().to_string();
    assert!(e.contains("FIFO"), "{e}");

    let cfg = dir.join("cfg.json");
    fs::write(&cfg, r#"{"crop_size": 64}"#).unwrap();
    let (code, err) = drape_limited(&[
        "train",
        "--data",
        "nowhere",
        "--config",
        cfg.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("unknown key \"crop_size\""), "{err}");

    let outdir = dir.join("model-dir");
    fs::create_dir_all(&outdir).unwrap();
    let (code, err) = drape_limited(&[
        "train",
        "--data",
        "nowhere",
        "--out",
        outdir.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("not a regular file"), "{err}");

    // An interrupted generation (manifest not complete, no shards listed yet).
    let ds = dir.join("interrupted");
    fs::create_dir_all(&ds).unwrap();
    let manifest = dataset::Manifest {
        format: dataset::MANIFEST_FORMAT,
        code_version: drape::generate::code_version(),
        config: serde_json::Value::Null,
        shards: vec![],
        complete: false,
    };
    fs::write(
        ds.join(dataset::MANIFEST),
        serde_json::to_vec(&manifest).unwrap(),
    )
    .unwrap();
    let (code, err) = drape_limited(&["train", "--small", "--data", ds.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("incomplete"), "{err}");
    fs::remove_dir_all(&dir).ok();
}

/// A failed write leaves no `.NAME.partial` file behind.
#[test]
fn failed_writes_remove_their_partial_files() {
    let dir = scratch("partial");
    let bad = ViewRecord {
        intrinsics: Pinhole {
            width: 4,
            height: 4,
            fx: 1.0,
            fy: 1.0,
            cx: 2.0,
            cy: 2.0,
        },
        depth: vec![1.0; 3],
        mask: vec![0; 16],
        position: [0.0; 3],
        orientation: [0.0, 0.0, 0.0, 1.0],
        height_group: 1,
        azimuth_deg: 0.0,
    };
    let meta = ShardMeta {
        garment: "shorts".into(),
        category: "shorts".into(),
        label: 1,
        size: "M".into(),
        material: "{}".into(),
        sensor: "ideal".into(),
        seed: 0,
        drape_stats: "{}".into(),
        code_version: "test".into(),
        grasp: None,
    };
    assert!(write_shard(&dir.join("a.mcap"), &meta, &[bad], None).is_err());
    // /dev/full: every write fails as on a full disk (the rename is never reached).
    let r = dataset::removing_on_error(&dir.join(".b.partial"), || {
        fs::write(dir.join(".b.partial"), b"x").unwrap();
        fs::write("/dev/full", b"x").map_err(|source| Error::Io {
            path: "/dev/full".into(),
            source,
        })
    });
    assert!(r.is_err());
    let left: Vec<_> = fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    fs::remove_dir_all(&dir).ok();
}

/// A reader that has closed the pipe (`drape garments | head -0`) ends the command by SIGPIPE,
/// as it ends `ls`, not with a panic and a backtrace. (The pipe is closed before the first
/// template is built, so the first line written meets it closed.)
#[test]
fn a_closed_pipe_ends_the_command_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_drape"))
        .args(["garments", "--edge-length", "0.05"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    // SIGPIPE is 13 on Linux and the BSDs.
    assert_eq!(out.status.signal(), Some(13), "{:?}: {stderr}", out.status);
}
