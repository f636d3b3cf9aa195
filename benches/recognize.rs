//! Per-stage latency of recognising one 640 × 480 depth frame on one core: segmentation, crop +
//! resize, dense SIFT, Lasso coding, pyramid pooling, both classifier layers, and the total.
//!
//! The model is `DRAPE_BENCH_MODEL` when set (e.g. one trained by `drape train`), otherwise one
//! trained here with the default configuration on a small synthetic dataset (the stand-ins of
//! `drape::pipeline::synthetic`); the frame is a synthetic 640 × 480 Kinect-noise render without
//! a mask, so segmentation is part of the path.

use criterion::{Criterion, criterion_group, criterion_main};
use depth_render::{Backend, RenderConfig, Renderer, SensorModel};
use drape::pipeline::input::DepthImage;
use drape::pipeline::model::Model;
use drape::pipeline::recognize::{Recognizer, StageTimes};
use drape::pipeline::synthetic::{SyntheticConfig, write_dataset};
use drape::pipeline::{PipelineConfig, view};
use std::hint::black_box;
use std::time::Duration;

fn model() -> Model {
    if let Ok(p) = std::env::var("DRAPE_BENCH_MODEL") {
        return Model::load(std::path::Path::new(&p)).expect("DRAPE_BENCH_MODEL loads");
    }
    let dir = std::env::temp_dir().join(format!("drape-bench-{}", std::process::id()));
    write_dataset(
        &dir,
        &SyntheticConfig {
            labels: (1..=6).collect(),
            width: 320,
            ..Default::default()
        },
    )
    .unwrap();
    let m = drape::pipeline::train::train(
        &dir,
        &PipelineConfig::default(),
        drape::progress::Progress::NONE,
    )
    .unwrap();
    std::fs::remove_dir_all(&dir).ok();
    m
}

fn frame() -> DepthImage {
    let intr = depth_render::Intrinsics::default();
    let mesh = depth_render::synthetic::folded_cloth(71, 0.5, 0.7);
    let views = depth_render::rotation_capture(
        &depth_render::RotationConfig {
            views_per_turn: 8,
            ..Default::default()
        },
        [0.0, 0.0, -0.35],
    )
    .unwrap();
    let r = Renderer::new(&RenderConfig {
        backend: Backend::Reference,
        ..Default::default()
    })
    .unwrap();
    let mut f = r
        .render(&[mesh.as_mesh(true)], &views[1..2], &intr)
        .unwrap()
        .remove(0);
    SensorModel::Kinect(Default::default())
        .apply(&mut f, &intr, 3)
        .unwrap();
    DepthImage {
        width: f.width,
        height: f.height,
        depth: f.depth,
        mask: None,
        source: "bench".into(),
        camera: None,
        stamp: None,
        gripper: None,
        tf: None,
    }
}

fn bench(c: &mut Criterion) {
    let m = model();
    // One core: every rayon task of the recognition path runs on this single worker.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let one = |f: &mut (dyn FnMut() + Send)| pool.install(f);
    let f = frame();
    let r = Recognizer::new(&m).unwrap();
    let cfg = &m.config;
    {
        let mut g = c.benchmark_group("recognize_640x480_one_core");
        g.sample_size(20)
            .measurement_time(Duration::from_secs(4))
            .warm_up_time(Duration::from_secs(1));
        let seg = drape::pipeline::input::segment(f.width, f.height, &f.depth, &r.segment).unwrap();
        let crop = view::crop_and_resize(
            f.width,
            f.height,
            &f.depth,
            &seg,
            cfg.crop_margin_px,
            cfg.crop_size_px,
        )
        .unwrap();
        let desc = view::sift(&r.dsift, &crop).unwrap();
        let codes = r.encoder.encode(&desc.descriptors).unwrap();
        let pos = view::positions(&desc, &crop);
        let pooled = view::pool(&codes, &pos, &cfg.pyramid).unwrap();
        eprintln!(
            "frame: crop {}×{}, {} descriptors, {:.1} non-zeros per code, {} pooled features, {} layer-1 support vectors",
            crop.width,
            crop.height,
            desc.len(),
            codes.mean_nnz(),
            pooled.len(),
            m.classifier
                .layer1()
                .and_then(|l| l.model())
                .map(|m| m.n_support())
                .unwrap_or(0)
        );
        g.bench_function("1_segment", |b| {
            b.iter(|| {
                one(&mut || {
                    drop(black_box(drape::pipeline::input::segment(
                        f.width,
                        f.height,
                        black_box(&f.depth),
                        &r.segment,
                    )))
                })
            })
        });
        g.bench_function("2_crop_resize", |b| {
            b.iter(|| {
                one(&mut || {
                    drop(black_box(view::crop_and_resize(
                        f.width,
                        f.height,
                        black_box(&f.depth),
                        &seg,
                        cfg.crop_margin_px,
                        cfg.crop_size_px,
                    )))
                })
            })
        });
        g.bench_function("3_dense_sift", |b| {
            b.iter(|| one(&mut || drop(black_box(view::sift(&r.dsift, black_box(&crop)).unwrap()))))
        });
        g.bench_function("4_lasso_codes", |b| {
            b.iter(|| {
                one(&mut || {
                    drop(black_box(
                        r.encoder.encode(black_box(&desc.descriptors)).unwrap(),
                    ))
                })
            })
        });
        g.bench_function("5_pyramid_pool", |b| {
            b.iter(|| {
                one(&mut || {
                    drop(black_box(
                        view::pool(black_box(&codes), &pos, &cfg.pyramid).unwrap(),
                    ))
                })
            })
        });
        g.bench_function("6_both_layers", |b| {
            b.iter(|| one(&mut || drop(black_box(r.classify(black_box(&pooled)).unwrap()))))
        });
        g.bench_function("total", |b| {
            b.iter(|| {
                one(&mut || {
                    let mut t = StageTimes::default();
                    let v = r.frame_feature(black_box(&f), &mut t).unwrap().unwrap();
                    drop(black_box(r.classify(&v).unwrap()));
                })
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
