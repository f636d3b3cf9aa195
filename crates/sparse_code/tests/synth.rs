//! SIFT-like generator statistics and the raw f32 descriptor file round trip.

use sparse_code::synth::{SIFT_DIM, SiftLikeConfig, read_f32_descriptors, sift_like, write_f32};

#[test]
fn descriptors_are_sift_like() {
    let x = sift_like(500, &SiftLikeConfig::default());
    assert_eq!(x.len(), 500 * SIFT_DIM);
    for r in x.chunks_exact(SIFT_DIM) {
        assert!(r.iter().all(|&v| v >= 0.0 && v.is_finite()));
        let norm: f32 = r.iter().map(|v| v * v).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-5, "norm {norm}");
    }
    // Deterministic for a seed, different across seeds.
    assert_eq!(x, sift_like(500, &SiftLikeConfig::default()));
    assert_ne!(
        x,
        sift_like(
            500,
            &SiftLikeConfig {
                seed: 8,
                ..Default::default()
            }
        )
    );
}

#[test]
fn raw_file_round_trip_and_errors() {
    let x = sift_like(10, &SiftLikeConfig::default());
    let p = std::env::temp_dir().join(format!("sparse_code_synth_{}.f32", std::process::id()));
    write_f32(&p, &x).unwrap();
    assert_eq!(read_f32_descriptors(&p, SIFT_DIM).unwrap(), x);
    let e = read_f32_descriptors(&p, 100).unwrap_err().to_string();
    assert!(e.contains("dimension mismatch"), "{e}");
    std::fs::write(&p, [0u8; 6]).unwrap();
    assert!(read_f32_descriptors(&p, 1).is_err());
    std::fs::remove_file(&p).ok();
}
