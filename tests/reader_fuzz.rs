//! Arbitrary bytes into every reader of outside data — `.npy`, PNG, MCAP (shards and
//! recordings), OBJ and labels JSON: each returns a value or an error, and never panics.
//! Inputs are random bytes, and real files with random edits (which reach deeper than noise).

use drape::pipeline::input;
use proptest::prelude::*;
use std::path::PathBuf;
use std::sync::OnceLock;

fn dir() -> &'static PathBuf {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("drape-reader-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    })
}

/// Unique file per case (proptest may run cases of several tests at once).
fn file(name: &str, bytes: &[u8]) -> PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static N: AtomicUsize = AtomicUsize::new(0);
    let p = dir().join(format!("{}-{name}", N.fetch_add(1, Ordering::Relaxed)));
    std::fs::write(&p, bytes).unwrap();
    p
}

fn edited(base: &[u8], edits: &[(usize, u8)], cut: Option<usize>) -> Vec<u8> {
    let mut b = base.to_vec();
    for &(i, x) in edits {
        if !b.is_empty() {
            let n = b.len();
            b[i % n] = x;
        }
    }
    if let Some(c) = cut {
        b.truncate(c % (base.len() + 1));
    }
    b
}

fn real_npy() -> &'static Vec<u8> {
    static B: OnceLock<Vec<u8>> = OnceLock::new();
    B.get_or_init(|| {
        let p = dir().join("real.npy");
        input::write_npy_f32(&p, 5, 4, &[1.5; 20]).unwrap();
        std::fs::read(p).unwrap()
    })
}

fn real_png() -> &'static Vec<u8> {
    static B: OnceLock<Vec<u8>> = OnceLock::new();
    B.get_or_init(|| {
        let p = dir().join("real.png");
        input::write_png16(&p, 5, 4, &[1.5; 20]).unwrap();
        std::fs::read(p).unwrap()
    })
}

fn real_mcap() -> &'static Vec<u8> {
    static B: OnceLock<Vec<u8>> = OnceLock::new();
    B.get_or_init(|| {
        use drape::dataset::{Pinhole, ShardMeta, ViewRecord, write_shard};
        let intr = Pinhole {
            width: 6,
            height: 4,
            fx: 5.0,
            fy: 5.0,
            cx: 3.0,
            cy: 2.0,
        };
        let v = ViewRecord {
            intrinsics: intr,
            depth: (0..24).map(|i| 1.0 + i as f32 * 0.01).collect(),
            mask: vec![255; 24],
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
        let p = dir().join("real.mcap");
        write_shard(&p, &meta, &[v.clone(), v], Some(b"ply")).unwrap();
        std::fs::read(p).unwrap()
    })
}

const OBJ: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n";
const LABELS: &str = r#"{"format": "drape-garment-labels", "version": 1, "category": "shorts",
 "labels": {"1": {"vertex": 0}, "2": {"point": [1.0, 1.0, 0.0]}}}"#;

fn edits() -> impl Strategy<Value = Vec<(usize, u8)>> {
    prop::collection::vec((any::<usize>(), any::<u8>()), 0..6)
}

proptest! {
    // The same inputs every run, so that CI cannot turn red by chance; another fixed seed or
    // more cases here explore further.
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0),
        ..ProptestConfig::default()
    })]

    #[test]
    fn npy_never_panics(raw in prop::collection::vec(any::<u8>(), 0..256), e in edits(), cut in prop::option::of(any::<usize>()), real in any::<bool>()) {
        let bytes = if real { edited(real_npy(), &e, cut) } else { raw };
        let p = file("x.npy", &bytes);
        let _ = input::read_npy(&p);
        std::fs::remove_file(p).ok();
    }

    #[test]
    fn npy_header_text_never_panics(shape in "[0-9, ()]{0,40}", descr in "[<=|]?[fiu][1248]") {
        let header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend_from_slice(&(header.len() as u16).to_le_bytes());
        b.extend_from_slice(header.as_bytes());
        b.extend_from_slice(&[0x3f; 64]);
        let p = file("h.npy", &b);
        let _ = input::read_npy(&p);
        std::fs::remove_file(p).ok();
    }

    #[test]
    fn png_never_panics(raw in prop::collection::vec(any::<u8>(), 0..256), e in edits(), cut in prop::option::of(any::<usize>()), real in any::<bool>()) {
        let bytes = if real { edited(real_png(), &e, cut) } else { raw };
        let p = file("x.png", &bytes);
        let _ = input::read_png16(&p);
        std::fs::remove_file(p).ok();
    }

    #[test]
    fn mcap_never_panics(raw in prop::collection::vec(any::<u8>(), 0..256), e in edits(), cut in prop::option::of(any::<usize>()), real in any::<bool>()) {
        let bytes = if real { edited(real_mcap(), &e, cut) } else { raw };
        let p = file("x.mcap", &bytes);
        let _ = drape::dataset::read_shard(&p);
        let _ = input::read_mcap(&p, drape::dataset::TOPIC_DEPTH);
        let _ = drape::integrity::verify_mcap(&bytes);
        std::fs::remove_file(p).ok();
    }

    #[test]
    fn obj_and_labels_never_panic(e in edits(), cut in prop::option::of(any::<usize>()), which in any::<bool>(), noise in "[vf0-9 ./\\-\n#e]{0,80}") {
        let (obj, labels) = if which {
            (format!("{}{noise}", String::from_utf8_lossy(&edited(OBJ.as_bytes(), &e, cut))), LABELS.to_string())
        } else {
            (OBJ.to_string(), String::from_utf8_lossy(&edited(LABELS.as_bytes(), &e, cut)).into_owned())
        };
        let _ = cloth_sim::garment::io::parse_obj(&obj, std::path::Path::new("x.obj"));
        let (o, l) = (file("g.obj", obj.as_bytes()), file("g.labels.json", labels.as_bytes()));
        let _ = cloth_sim::garment::io::load(&o, &l);
        std::fs::remove_file(o).ok();
        std::fs::remove_file(l).ok();
    }
}
