//! The wgpu pipeline against the reference rasterizer on a cloth-like scene: a folded hanging
//! sheet (5,041 vertices) held by a gripper stand-in, all 90 dome views at 640 × 480.
//! Depths must agree within 1 mm (and masks exactly) on ≥ 99.5 % of the pixels where either
//! backend sees a surface.

mod common;

use common::*;
use depth_render::synthetic::{cuboid, folded_cloth};
use depth_render::*;

#[test]
fn wgpu_matches_reference_on_a_folded_cloth() {
    let cloth = folded_cloth(71, 0.6, 0.9);
    assert_eq!(cloth.vertices.len(), 5041);
    let gripper = cuboid([0.0, 0.0, 0.04], [0.03, 0.06, 0.04]);
    let meshes = [cloth.as_mesh(true), gripper.as_mesh(false)];
    let intr = Intrinsics::default();
    let views = dome(&DomeConfig::default(), [0.0, 0.0, -0.45]).unwrap();
    let reference = Renderer::new(&RenderConfig {
        backend: Backend::Reference,
        ..RenderConfig::default()
    })
    .unwrap();
    let expected = reference.render(&meshes, &views, &intr).unwrap();
    let object_px: usize = expected
        .iter()
        .map(|f| f.mask.iter().filter(|&&m| m == 255).count())
        .sum();
    let gripper_px: usize = expected
        .iter()
        .map(|f| {
            f.mask
                .iter()
                .zip(&f.depth)
                .filter(|(m, d)| **m == 0 && !d.is_nan())
                .count()
        })
        .sum();
    assert!(
        object_px > 90 * 20_000,
        "cloth too small in the images: {object_px} px"
    );
    assert!(
        gripper_px > 90 * 100,
        "gripper barely visible: {gripper_px} px"
    );
    for (name, r) in wgpu_backends() {
        let got = r.render(&meshes, &views, &intr).unwrap();
        assert_eq!(got.len(), 90);
        let (mut agree, mut union) = (0, 0);
        for (k, (g, e)) in got.iter().zip(&expected).enumerate() {
            let (a, u) = agreement(g, e, 0.001);
            assert!(
                a as f64 >= 0.99 * u as f64,
                "{name} view {k}: {a} of {u} pixels agree"
            );
            agree += a;
            union += u;
        }
        let frac = agree as f64 / union as f64;
        eprintln!(
            "{name}: {agree} of {union} foreground pixels agree ({:.4} %)",
            100.0 * frac
        );
        assert!(frac >= 0.995, "{name}: only {:.3} % agree", 100.0 * frac);
        // A second call reuses the pipeline and buffers and must give identical frames.
        let again = r.render(&meshes, &views[..20], &intr).unwrap();
        for (a, b) in again.iter().zip(&got) {
            assert!(
                a.depth
                    .iter()
                    .zip(&b.depth)
                    .all(|(x, y)| x.to_bits() == y.to_bits())
            );
        }
    }
}

/// Batching: results do not depend on how many views go into one submission.
#[test]
fn batching_does_not_change_frames() {
    let cloth = folded_cloth(31, 0.6, 0.9);
    let intr = quarter_vga();
    let views = dome(&DomeConfig::default(), [0.0, 0.0, -0.45]).unwrap();
    let mut outs = Vec::new();
    for per in [1, 7, 90] {
        let r = Renderer::new(&RenderConfig {
            backend: Backend::Wgpu,
            wgpu_backends: WgpuBackends::All,
            views_per_submission: per,
            ..RenderConfig::default()
        })
        .expect("a wgpu adapter (install mesa-vulkan-drivers)");
        outs.push(
            r.render(&[cloth.as_mesh(true)], &views[..23], &intr)
                .unwrap(),
        );
    }
    for o in &outs[1..] {
        assert_eq!(o.len(), 23);
        for (a, b) in o.iter().zip(&outs[0]) {
            assert!(
                a.depth
                    .iter()
                    .zip(&b.depth)
                    .all(|(x, y)| x.to_bits() == y.to_bits())
            );
            assert_eq!(a.mask, b.mask);
        }
    }
}

/// `Backend::Auto` takes wgpu only on a hardware adapter: on software adapters the reference
/// rasterizer was measured faster (BENCHMARKS.md).
#[test]
fn auto_prefers_reference_over_software_adapters() {
    let auto = Renderer::new(&RenderConfig::default()).unwrap();
    let wgpu = wgpu_backends();
    let all_software = wgpu.iter().all(|(d, _)| d.ends_with("(Cpu)"));
    assert_eq!(
        auto.is_wgpu(),
        !all_software,
        "auto chose {}",
        auto.description()
    );
}
