//! Criterion bench: 90 dome views at 640 × 480 of a 5,041-vertex folded cloth, on the
//! reference rasterizer and on each wgpu adapter (software ones on a CPU-only machine).
//! `render` allocates fresh frames per call; `*_render_into` renders into the same 90 frames
//! every call (no page faults), as dataset generation does.
//!
//! `cargo bench -p depth_render --bench render`

use criterion::{Criterion, criterion_group, criterion_main};
use depth_render::synthetic::folded_cloth;
use depth_render::*;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let cloth = folded_cloth(71, 0.6, 0.9);
    let intr = Intrinsics::default();
    let views = dome(&DomeConfig::default(), [0.0, 0.0, -0.45]).unwrap();
    let meshes = [cloth.as_mesh(true)];
    let mut g = c.benchmark_group("render_90_views_640x480");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    // `_batch1`: one view per submission, to show what batching views buys.
    for (name, backend, api, per) in [
        ("reference", Backend::Reference, WgpuBackends::All, 16),
        ("wgpu_vulkan", Backend::Wgpu, WgpuBackends::Vulkan, 16),
        ("wgpu_vulkan_batch1", Backend::Wgpu, WgpuBackends::Vulkan, 1),
        ("wgpu_gl", Backend::Wgpu, WgpuBackends::Gl, 16),
    ] {
        let cfg = RenderConfig {
            backend,
            wgpu_backends: api,
            views_per_submission: per,
            ..RenderConfig::default()
        };
        match Renderer::new(&cfg) {
            Ok(r) => {
                eprintln!("{name}: {}", r.description());
                g.bench_function(name, |b| {
                    b.iter(|| r.render(&meshes, &views, &intr).unwrap())
                });
                if per == 16 {
                    let mut frames = r.render(&meshes, &views, &intr).unwrap();
                    g.bench_function(format!("{name}_render_into"), |b| {
                        b.iter(|| r.render_into(&meshes, &views, &intr, &mut frames).unwrap())
                    });
                }
            }
            Err(e) => eprintln!("{name}: unavailable ({e})"),
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
