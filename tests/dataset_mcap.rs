//! Shards written by drape open in the official MCAP readers (PyPI `mcap` + `mcap-ros2-support`)
//! with the topics, schemas, counts and depth values drape wrote, and read back in Rust.

use drape::dataset::{Pinhole, ShardMeta, ViewRecord, read_shard, write_shard};
use std::process::Command;

fn views() -> Vec<ViewRecord> {
    let intr = Pinhole {
        width: 37,
        height: 23,
        fx: 525.0,
        fy: 525.0,
        cx: 18.0,
        cy: 11.0,
    };
    (0..5)
        .map(|i| {
            let n = (intr.width * intr.height) as usize;
            let depth: Vec<f32> = (0..n)
                .map(|p| {
                    if (p + i) % 7 == 0 {
                        f32::NAN
                    } else {
                        0.8 + 0.001 * p as f32 + i as f32
                    }
                })
                .collect();
            let mask = depth
                .iter()
                .map(|d| if d.is_nan() { 0 } else { 255 })
                .collect();
            ViewRecord {
                intrinsics: intr,
                depth,
                mask,
                position: [i as f64, 2.0, -0.5],
                orientation: [0.0, 0.0, (0.1 * i as f64).sin(), (0.1 * i as f64).cos()],
                height_group: (i % 5 + 1) as u8,
                azimuth_deg: 40.0 * i as f64,
            }
        })
        .collect()
}

fn meta() -> ShardMeta {
    ShardMeta {
        garment: "sweater".into(),
        category: "sweater".into(),
        label: 17,
        size: "M".into(),
        material: r#"{"name":"knit"}"#.into(),
        sensor: "ideal".into(),
        seed: 42,
        drape_stats: r#"{"steps":10}"#.into(),
        code_version: env!("CARGO_PKG_VERSION").into(),
        grasp: None,
        shard_file: None,
        config_sha256: None,
    }
}

#[test]
fn shard_round_trips_in_rust() {
    let dir = std::env::temp_dir().join(format!("drape-mcap-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.mcap");
    let v = views();
    write_shard(&path, &meta(), &v, Some(b"ply\n")).unwrap();
    let s = read_shard(&path).unwrap();
    assert_eq!(s.meta, meta());
    assert_eq!(s.views.len(), v.len());
    for (a, b) in s.views.iter().zip(&v) {
        assert_eq!(a.intrinsics, b.intrinsics);
        assert_eq!(a.mask, b.mask);
        assert_eq!(a.height_group, b.height_group);
        assert!(
            a.depth
                .iter()
                .zip(&b.depth)
                .all(|(x, y)| x.to_bits() == y.to_bits())
        );
    }
    assert_eq!(s.mesh_ply.as_deref(), Some(&b"ply\n"[..]));
    // No temporary file is left behind.
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 1, "{left:?}");
    // A truncated file is a clear error naming the file.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let err = read_shard(&path).unwrap_err().to_string();
    assert!(err.contains("s.mcap"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn official_python_reader_sees_what_drape_wrote() {
    let dir = std::env::temp_dir().join(format!("drape-mcap-py-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.mcap");
    let v = views();
    write_shard(
        &path,
        &meta(),
        &v,
        Some(b"ply\nformat ascii 1.0\nend_header\n"),
    )
    .unwrap();
    // The manifest directory of this run: cargo sets it for the test process too. (The
    // compile-time `env!` would name wherever the binary was first built: cargo reuses a
    // build for a checkout at another path that shares the target directory.)
    let root = std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo");
    let script = std::path::Path::new(&root).join("tests/oracle/read_shard.py");
    let out = Command::new("python3")
        .arg(script)
        .arg(&path)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "the MCAP Python reader failed (scripts/install-test-deps.sh installs mcap and mcap-ros2-support):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for (topic, ty) in [
        ("/camera/depth/image", "sensor_msgs/msg/Image"),
        ("/camera/depth/mask", "sensor_msgs/msg/Image"),
        ("/camera/depth/camera_info", "sensor_msgs/msg/CameraInfo"),
        ("/camera/pose", "geometry_msgs/msg/PoseStamped"),
    ] {
        assert_eq!(j["schemas"][topic], ty);
        assert_eq!(j["topics"][topic], 5);
    }
    for (i, view) in v.iter().enumerate() {
        let d = &j["depth"][i];
        let valid: Vec<f64> = view
            .depth
            .iter()
            .filter(|x| !x.is_nan())
            .map(|&x| x as f64)
            .collect();
        let nan = view.depth.len() - valid.len();
        assert_eq!(d[2].as_u64().unwrap() as usize, nan);
        let min = valid.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!((d[0].as_f64().unwrap() - min).abs() < 1e-9);
        let sum: f64 = valid.iter().sum();
        assert!((d[3].as_f64().unwrap() - sum).abs() < 1e-3 * sum);
        assert_eq!(
            j["mask_sum"][i].as_u64().unwrap(),
            view.mask.iter().map(|&m| m as u64).sum::<u64>()
        );
        assert_eq!(j["k"][i][0].as_f64().unwrap(), 525.0);
        assert_eq!(j["pose"][i][0].as_f64().unwrap(), view.position[0]);
        assert_eq!(j["pose"][i][6].as_f64().unwrap(), view.orientation[3]);
    }
    assert_eq!(j["metadata"]["drape.shard"]["label"], "17");
    assert_eq!(j["metadata"]["drape.shard"]["garment"], "sweater");
    assert_eq!(
        j["metadata"]["drape.views"]["003"],
        r#"{"azimuth_deg":120.0,"height_group":4}"#
    );
    assert_eq!(j["attachments"][0][0], "drape.ply");
    std::fs::remove_dir_all(&dir).ok();
}
