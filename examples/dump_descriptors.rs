//! Dumps the dense-SIFT descriptors of every view of the given shards as raw little-endian
//! float32 (128 per descriptor): real depth-image descriptors for the sparse-coding peer
//! comparison (`crates/sparse_code/benches/peer_compare.py --descriptors FILE`).
//!
//!     cargo run --release --example dump_descriptors -- OUT.f32 SHARD.mcap [SHARD.mcap …]
//!
//! Each view is cropped to the garment's mask (8-pixel margin, as in training), mapped to
//! intensity and described with the default `DsiftConfig` (bin 4, step 4, fast); frames less
//! than half on the garment are dropped, as the paper does.

use depth_render::{DepthFrame, crop_to_mask};
use features::{DenseSift, DsiftConfig};
use std::io::Write;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (out, shards) = args
        .split_first()
        .ok_or("usage: dump_descriptors OUT.f32 SHARD.mcap…")?;
    let sift = DenseSift::new(DsiftConfig::default())?;
    let mut file = std::io::BufWriter::new(std::fs::File::create(out)?);
    let mut total = 0usize;
    for path in shards {
        let shard = drape::dataset::read_shard(std::path::Path::new(path))?;
        for v in &shard.views {
            let frame = DepthFrame {
                width: v.intrinsics.width as usize,
                height: v.intrinsics.height as usize,
                depth: v.depth.clone(),
                mask: v.mask.clone(),
            };
            let Some(crop) = crop_to_mask(&frame, 8) else {
                continue;
            };
            let d = sift.extract_depth(&crop.depth, &crop.mask, crop.width, crop.height)?;
            for x in &d.descriptors {
                file.write_all(&x.to_le_bytes())?;
            }
            total += d.frames.len();
        }
    }
    file.flush()?;
    println!("{total} descriptors → {out}");
    Ok(())
}
