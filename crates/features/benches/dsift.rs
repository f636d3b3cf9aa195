//! Dense SIFT speed, side by side with VLFeat 0.9.21 in one process (feature `vlfeat-bench`).
//!
//! `cargo bench -p features --features vlfeat-bench --bench dsift`
//!
//! * `single/<mode>_step<k>/{drape,vlfeat}`: one 640 × 480 garment depth crop, bin size 4,
//!   single-threaded, whole call (VLFeat: `vl_dsift_new_basic` + `process` + copy-out, as
//!   `vl_dsift` does).
//! * `throughput/<threads>`: 16 crops through `extract_batch` on a rayon pool of 1 and 2 threads.
//!
//! Before timing, the outputs are checked to be identical to VLFeat's (with the feature on).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use features::{DenseSift, DepthMapping, DsiftConfig, ImageView, depth_to_intensity};

#[path = "../tests/common/images.rs"]
mod images;
#[cfg(feature = "vlfeat-bench")]
#[path = "../tests/common/vlfeat.rs"]
mod vlfeat;

const W: usize = 640;
const H: usize = 480;

fn crop() -> Vec<f32> {
    let (depth, mask) = images::garment_depth_crop(W, H);
    depth_to_intensity(&depth, &mask, W, H, DepthMapping::MinMax).unwrap()
}

fn bench_single(c: &mut Criterion) {
    let image = crop();
    let mut group = c.benchmark_group("single");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    for &(fast, step) in &[(true, 4usize), (true, 8), (false, 4), (false, 8)] {
        let cfg = DsiftConfig {
            fast,
            step,
            bin_size: 4,
            ..DsiftConfig::default()
        };
        let sift = DenseSift::new(cfg).unwrap();
        let name = format!("{}_step{step}", if fast { "fast" } else { "gaussian" });
        #[cfg(feature = "vlfeat-bench")]
        let params = vlfeat::VlParams {
            step,
            bin_size: 4,
            fast,
            window_size: 2.0,
            bounds: None,
        };
        #[cfg(feature = "vlfeat-bench")]
        {
            let ours = sift.extract(&image, W, H).unwrap();
            let (vf, vd) = vlfeat::vl_dsift(&image, W, H, &params);
            assert_eq!(ours.len(), vf.len(), "{name}: frame count");
            assert!(
                ours.descriptors
                    .iter()
                    .zip(&vd)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{name}: descriptors not identical"
            );
            assert!(
                ours.frames
                    .iter()
                    .zip(&vf)
                    .all(|(a, b)| [a[0] as f64, a[1] as f64, a[2] as f64] == *b),
                "{name}: frames not identical"
            );
            eprintln!("{name}: {} frames, bit-identical to VLFeat", vf.len());
        }
        #[cfg(feature = "vlfeat-bench")]
        paired_ratio(&name, &image, &sift, &params);
        group.bench_function(format!("{name}/drape"), |b| {
            b.iter(|| black_box(sift.extract(black_box(&image), W, H).unwrap()))
        });
        #[cfg(feature = "vlfeat-bench")]
        group.bench_function(format!("{name}/vlfeat"), |b| {
            b.iter(|| black_box(vlfeat::vl_dsift(black_box(&image), W, H, &params)))
        });
    }
    group.finish();
}

/// Alternates drape and VLFeat call by call and reports the median of the per-pair time ratios:
/// on a shared, loaded machine this is steadier than comparing two separately measured means.
#[cfg(feature = "vlfeat-bench")]
fn paired_ratio(name: &str, image: &[f32], sift: &DenseSift, params: &vlfeat::VlParams) {
    use std::time::Instant;
    let pairs = if params.fast { 21 } else { 7 };
    let (mut ours, mut theirs, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..pairs {
        let t = Instant::now();
        black_box(sift.extract(image, W, H).unwrap());
        let a = t.elapsed().as_secs_f64();
        let t = Instant::now();
        black_box(vlfeat::vl_dsift(image, W, H, params));
        let b = t.elapsed().as_secs_f64();
        ours.push(a);
        theirs.push(b);
        ratios.push(b / a);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    eprintln!(
        "paired {name}: drape median {:.1} ms, VLFeat median {:.1} ms, median speed-up {:.1}x ({pairs} pairs)",
        1e3 * median(&mut ours),
        1e3 * median(&mut theirs),
        median(&mut ratios)
    );
}

fn bench_throughput(c: &mut Criterion) {
    let n = 16;
    let images: Vec<Vec<f32>> = (0..n)
        .map(|i| {
            // Different crops: shift the garment by rolling columns.
            let base = crop();
            let mut im = vec![0.0; W * H];
            for y in 0..H {
                for x in 0..W {
                    im[y * W + x] = base[y * W + (x + 7 * i) % W];
                }
            }
            im
        })
        .collect();
    let views: Vec<ImageView> = images
        .iter()
        .map(|p| ImageView {
            pixels: p,
            width: W,
            height: H,
        })
        .collect();
    let sift = DenseSift::new(DsiftConfig::default()).unwrap();
    let mut group = c.benchmark_group("throughput");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    group.throughput(Throughput::Elements(n as u64));
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        group.bench_function(format!("fast_step4_640x480_x16/threads{threads}"), |b| {
            b.iter(|| pool.install(|| black_box(sift.extract_batch(black_box(&views)).unwrap())))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_single, bench_throughput);
criterion_main!(benches);
