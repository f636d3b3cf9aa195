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
        shard_file: None,
        config_sha256: None,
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
    // What a configuration file can say that the command line's parser refuses.
    for n in [0, u32::MAX] {
        refused(
            GenerateConfig {
                grasps: drape::variation::GraspSpec::Random(n),
                ..base.clone()
            },
            &["grasps", "10000"],
        );
    }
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
            &["empty item"],
        ),
        (
            vec!["generate", "--out", &ds, "--perturb-material", "NaN"],
            &["perturb-material", "NaN", "finite"],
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
        shard_file: None,
        config_sha256: None,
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

/// Every count is bounded where it is parsed, and every list item checked: each request of
/// the hostile-user probe that once panicked, hung, aborted, clamped or merged is refused with
/// exit status 1, naming the option, the value and the bound, inside a 4 GB address space.
#[test]
fn counts_lists_and_numbers_are_refused_not_clamped() {
    let dir = scratch("counts");
    small_shard(&dir.join("s.mcap"));
    // Command lines split at spaces, DIR standing for the scratch directory.
    let cases: [(&str, &[&str]); 21] = [
        ("generate --out DIR/ds --jobs 0", &["jobs", "256"]),
        ("generate --out DIR/ds --jobs 4000", &["jobs", "256"]),
        ("generate --out DIR/ds --jobs 100000", &["256"]),
        ("generate --out DIR/ds --labels 1,,2", &["empty item"]),
        (
            "generate --out DIR/ds --labels 1-3,2",
            &["labels = 2", "twice"],
        ),
        (
            "generate --out DIR/ds --garments ,",
            &["garments", "empty item"],
        ),
        (
            "generate --out DIR/ds --vary-set tilt_deg=10,tilt_deg=20",
            &["vary-set = tilt_deg", "twice"],
        ),
        // One range, the templates' own, whatever the value.
        (
            "generate --out DIR/ds --edge-length 100",
            &["[0.004, 0.05]"],
        ),
        (
            "generate --out DIR/ds --edge-length 0.5",
            &["[0.004, 0.05]"],
        ),
        (
            "generate --out DIR/ds --drapes-per-label 0",
            &["drapes_per_label", "1000"],
        ),
        (
            "train --data DIR/ds --groups 1,1",
            &["train_groups = 1", "twice"],
        ),
        (
            "train --data DIR/ds --lambda 1e300",
            &["1e300", "single-precision"],
        ),
        (
            "select --data DIR/ds --validation DIR/ds --metric-weight=-1",
            &["metric_weight = -1", "[0, 1000]"],
        ),
        (
            "select --data DIR/ds --validation DIR/ds --lambda 0.1,0.1",
            &["lambda = 0.1", "twice"],
        ),
        (
            "select --data DIR/ds --validation DIR/ds --vote-threshold 0",
            &["vote_threshold", "(0, 1]"],
        ),
        ("demo --out DIR/demo --labels 0", &["labels = 0", "1..=25"]),
        ("demo --out DIR/demo --labels 1000000000", &["1..=25"]),
        (
            "demo --synthetic --out DIR/demo --test-views=100000000",
            &["test_views = 100000000", "3600"],
        ),
        ("preview DIR/s.mcap --tile 0", &["tile = 0", "16..=24"]),
        ("preview DIR/s.mcap --tile 1000000000", &["16..=24"]),
        // The OS error of a missing file, once (it was printed again as the cause).
        (
            "recognize --model DIR/missing.drape x.npy",
            &["(os error 2)"],
        ),
    ];
    let root = dir.display().to_string();
    for (line, words) in cases {
        let line = line.replace("DIR", &root);
        let args: Vec<&str> = line.split(' ').collect();
        let (code, err) = drape_limited(&args);
        assert_eq!(code, 1, "{line}: {err}");
        for w in words {
            assert!(err.contains(w), "{line}: {w:?} not in {err}");
        }
        assert!(err.matches("os error").count() <= 1, "{line}: {err}");
    }
    assert!(!dir.join("ds").exists() && !dir.join("demo").exists());
    fs::remove_dir_all(&dir).ok();
}

/// A CRC-32 (IEEE, as PNG uses) of `bytes`, bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 == 1 {
                (c >> 1) ^ 0xedb8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A 16-bit grayscale PNG whose header says `w × h` and whose image data is a few bytes: any
/// attempt to decode it fails, so a refusal that names the size was made from the header.
fn png_header_only(w: u32, h: u32) -> Vec<u8> {
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut c = (data.len() as u32).to_be_bytes().to_vec();
        let body: Vec<u8> = kind.iter().chain(data).copied().collect();
        c.extend_from_slice(&body);
        c.extend_from_slice(&crc32(&body).to_be_bytes());
        c
    };
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[16, 0, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &ihdr));
    png.extend(chunk(b"IDAT", &[0x78, 0x9c, 0x03, 0x00]));
    png.extend(chunk(b"IEND", &[]));
    png
}

/// A directory input is read frame by frame: 32 links to one 8192 × 8192 PNG (64 Mpx each, 2³¹
/// in all) are refused from their headers at the frame that passes the 2²⁸-pixel budget, and
/// 3601 frames by their count, before anything is decoded; an all-inf image is named as such.
#[test]
fn a_directory_is_checked_frame_by_frame_before_decoding() {
    let dir = scratch("frames");
    let big = dir.join("big.png");
    fs::write(&big, png_header_only(8192, 8192)).unwrap();
    let grasp = dir.join("grasp");
    fs::create_dir_all(&grasp).unwrap();
    for i in 0..32 {
        std::os::unix::fs::symlink(&big, grasp.join(format!("{i:02}.png"))).unwrap();
    }
    let e = input::read_input(&grasp, "").unwrap_err().to_string();
    // 4 × 2²⁶ = 2²⁸ fit; the fifth frame (04.png) does not.
    assert!(e.contains("04.png") && e.contains("268435456"), "{e}");

    let many = dir.join("many");
    fs::create_dir_all(&many).unwrap();
    let small = dir.join("small.npy");
    input::write_npy_f32(&small, 32, 32, &[1.0; 1024]).unwrap();
    for i in 0..=drape::limits::MAX_FRAMES {
        std::os::unix::fs::symlink(&small, many.join(format!("{i:04}.npy"))).unwrap();
    }
    let e = input::read_input(&many, "").unwrap_err().to_string();
    assert!(e.contains("3600 frames"), "{e}");

    let inf = dir.join("inf.npy");
    input::write_npy_f32(&inf, 32, 32, &[f32::INFINITY; 1024]).unwrap();
    let e = input::read_input(&inf, "").unwrap_err().to_string();
    assert!(e.contains("infinite"), "{e}");
    fs::remove_dir_all(&dir).ok();
}

/// The hostile-user case: with `manifest.json` deleted and `shorts_001.mcap` replaced by a copy
/// of `shorts_002.mcap` (a valid shard: every CRC passes), a resumed run finds from the shard's
/// own metadata that it is label 2's, rewrites it, and the manifest it rebuilds lists label 1's
/// bytes under label 1. A shard of another seed is found the same way; an invalid manifest is
/// refused with the two ways out, and `--force` takes the first.
#[test]
fn a_manifest_rebuilt_from_the_shards_checks_what_it_lists() {
    let out = scratch("rebuild");
    let cfg = GenerateConfig {
        labels: Some(vec![1, 2]),
        ..tiny()
    };
    generate(&out, &cfg, false, 1, &render(), Progress::NONE).unwrap();
    let (one, two) = (
        out.join(shard_file("shorts", 1)),
        out.join(shard_file("shorts", 2)),
    );
    let good_one = fs::read(&one).unwrap();
    assert_ne!(good_one, fs::read(&two).unwrap());
    fs::remove_file(out.join(dataset::MANIFEST)).unwrap();
    fs::copy(&two, &one).unwrap();
    let r = generate(&out, &cfg, false, 1, &render(), Progress::NONE).unwrap();
    assert_eq!((r.written, r.skipped), (1, 1), "{r:?}");
    assert_eq!(r.rewritten.len(), 1, "{r:?}");
    let (file, why) = &r.rewritten[0];
    assert_eq!(file, "shorts_001.mcap");
    assert!(why.contains("label 2") && why.contains("plans 1"), "{why}");
    assert_eq!(
        fs::read(&one).unwrap(),
        good_one,
        "label 1's shard, made again"
    );
    let ds = dataset::Dataset::open(&out).unwrap();
    let listed = &ds.manifest.shards[0];
    assert_eq!((listed.file.as_str(), listed.label), ("shorts_001.mcap", 1));
    assert_eq!(
        listed.sha256.as_deref(),
        Some(drape::integrity::sha256_hex(&good_one).as_str())
    );
    assert_eq!(ds.read_shard(listed).unwrap().meta.label, 1);

    // A shard another seed made, under the right name: its configuration digest tells.
    fs::remove_file(out.join(dataset::MANIFEST)).unwrap();
    let other = scratch("rebuild-seed");
    let reseeded = GenerateConfig {
        seed: 9,
        ..cfg.clone()
    };
    generate(&other, &reseeded, false, 1, &render(), Progress::NONE).unwrap();
    fs::copy(other.join(shard_file("shorts", 2)), &two).unwrap();
    let r = generate(&out, &cfg, false, 1, &render(), Progress::NONE).unwrap();
    assert_eq!(r.rewritten.len(), 1, "{r:?}");
    assert!(r.rewritten[0].1.contains("seed 9"), "{:?}", r.rewritten);

    fs::write(out.join(dataset::MANIFEST), b"{ not json").unwrap();
    let e = generate(&out, &cfg, false, 1, &render(), Progress::NONE)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--force") && e.contains("remove manifest.json"),
        "{e}"
    );
    let r = generate(&out, &cfg, true, 1, &render(), Progress::NONE).unwrap();
    assert_eq!(r.written, 2);
    assert!(dataset::Dataset::open(&out).unwrap().manifest.complete);
    fs::remove_dir_all(&out).ok();
    fs::remove_dir_all(&other).ok();
}

/// The library refuses what the command line refuses: a thread count outside 1..=256 is a
/// typed error before any work (it was a panic at 4000 threads).
#[test]
fn worker_counts_are_bounded_in_the_library() {
    let out = std::env::temp_dir().join(format!("drape-rel-jobs-{}", std::process::id()));
    for jobs in [0, drape::limits::MAX_JOBS + 1, 100_000] {
        match generate(&out, &tiny(), false, jobs, &render(), Progress::NONE) {
            Err(Error::InvalidParameter {
                field,
                value,
                requirement,
            }) => {
                assert_eq!((field.as_str(), value), ("jobs", jobs.to_string()));
                assert!(requirement.contains("1..=256"), "{requirement}");
            }
            other => panic!("{jobs} jobs: {other:?}"),
        }
    }
    assert!(!out.exists());
}
