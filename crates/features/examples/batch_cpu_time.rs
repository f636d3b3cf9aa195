//! Batch throughput probe: 3 × 64 copies of a 640 × 480 garment depth crop through
//! `DenseSift::extract_batch` (fast mode, step 4) on a rayon pool of N threads.
//!
//! Run under `/usr/bin/time` to see how much CPU the process actually received:
//! `cargo run --release -p features --example batch_cpu_time -- 2`
//! On a shared VM, wall-clock throughput only scales with threads if the scheduler grants the
//! extra core; comparing user CPU time across thread counts shows the parallel overhead.

#[path = "../tests/common/images.rs"]
mod images;

use std::time::Instant;

use features::{DenseSift, DepthMapping, DsiftConfig, ImageView, depth_to_intensity};

fn main() {
    let threads: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    let (w, h) = (640, 480);
    let (depth, mask) = images::garment_depth_crop(w, h);
    let image = depth_to_intensity(&depth, &mask, w, h, DepthMapping::MinMax).expect("valid crop");
    let views = vec![
        ImageView {
            pixels: &image,
            width: w,
            height: h
        };
        64
    ];
    let sift = DenseSift::new(DsiftConfig::default()).expect("default config is valid");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    let rounds = 3;
    let start = Instant::now();
    for _ in 0..rounds {
        pool.install(|| std::hint::black_box(sift.extract_batch(&views).expect("valid images")));
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "threads {threads}: {} images in {secs:.2} s wall = {:.1} images/s",
        rounds * views.len(),
        (rounds * views.len()) as f64 / secs
    );
}
