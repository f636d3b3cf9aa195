//! Reference dense SIFT straight from the `features` crate, for the Python test that checks
//! `drape.DenseSift` returns the Rust result bit for bit.
//!
//! `dsift_reference IMAGE.f32 WIDTH HEIGHT CONFIG.json OUT_PREFIX` reads a row-major
//! little-endian float32 image, runs `DenseSift::extract` with the JSON `DsiftConfig`, and
//! writes `OUT_PREFIX.frames.f32` (n × 3), `OUT_PREFIX.descr.f32` (n × 128) and
//! `OUT_PREFIX.sizes.f32` (n), all little-endian float32.

use std::process::ExitCode;

fn write_f32(path: &str, v: impl Iterator<Item = f32>) -> std::io::Result<()> {
    let bytes: Vec<u8> = v.flat_map(f32::to_le_bytes).collect();
    std::fs::write(path, bytes)
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    let [_, image, width, height, config, out] = args.as_slice() else {
        return Err("usage: dsift_reference IMAGE.f32 WIDTH HEIGHT CONFIG.json OUT_PREFIX".into());
    };
    let w: usize = width.parse().map_err(|e| format!("WIDTH: {e}"))?;
    let h: usize = height.parse().map_err(|e| format!("HEIGHT: {e}"))?;
    let bytes = std::fs::read(image).map_err(|e| format!("{image}: {e}"))?;
    let pixels: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let text = std::fs::read_to_string(config).map_err(|e| format!("{config}: {e}"))?;
    let cfg: features::DsiftConfig =
        serde_json::from_str(&text).map_err(|e| format!("{config}: {e}"))?;
    let sift = features::DenseSift::new(cfg).map_err(|e| e.to_string())?;
    let d = sift.extract(&pixels, w, h).map_err(|e| e.to_string())?;
    let io = |e: std::io::Error| e.to_string();
    write_f32(
        &format!("{out}.frames.f32"),
        d.frames.iter().flatten().copied(),
    )
    .map_err(io)?;
    write_f32(&format!("{out}.descr.f32"), d.descriptors.iter().copied()).map_err(io)?;
    write_f32(&format!("{out}.sizes.f32"), d.sizes.iter().copied()).map_err(io)?;
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("dsift_reference: {e}");
            ExitCode::FAILURE
        }
    }
}
