//! Versioned codebook files.

use sparse_code::Codebook;

fn sample() -> Codebook {
    let atoms: Vec<f32> = (0..6 * 5)
        .map(|i| ((i * 13 % 7) as f32 - 3.0) * 0.5 + 0.01)
        .collect();
    Codebook::from_unnormalized(6, 5, atoms).unwrap()
}

fn path(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("sparse_code_cb_{name}_{}.bin", std::process::id()))
}

#[test]
fn save_load_roundtrip_is_exact() {
    let cb = sample();
    let p = path("rt");
    cb.save(&p).unwrap();
    assert_eq!(Codebook::load(&p).unwrap(), cb);
    std::fs::remove_file(p).ok();
}

#[test]
fn wrong_version_corruption_and_truncation_are_reported() {
    let cb = sample();
    let p = path("bad");
    cb.save(&p).unwrap();
    let good = std::fs::read(&p).unwrap();
    let check = |bytes: &[u8], needle: &str| {
        std::fs::write(&p, bytes).unwrap();
        let e = Codebook::load(&p).unwrap_err().to_string();
        assert!(e.contains(needle), "expected '{needle}' in '{e}'");
    };
    let mut v = good.clone();
    v[8..12].copy_from_slice(&3u32.to_le_bytes());
    check(&v, "version 3 is not supported");
    let mut v = good.clone();
    v[40] ^= 0x10;
    check(&v, "checksum mismatch");
    check(&good[..good.len() - 3], "truncated");
    // Cut inside the header, after the magic: truncated, not another kind of file.
    check(&good[..10], "truncated header");
    let mut longer = good.clone();
    longer.extend_from_slice(b"appended");
    check(&longer, "8 trailing bytes");
    let mut v = good.clone();
    v[0] = b'X';
    check(&v, "not a codebook file");
    std::fs::remove_file(&p).ok();
    let e = Codebook::load(path("missing")).unwrap_err().to_string();
    assert!(e.contains("I/O error"), "{e}");
}
