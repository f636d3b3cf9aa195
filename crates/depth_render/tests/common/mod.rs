//! Helpers shared by the integration tests: the backends to test, analytic ray casting, and
//! frame comparison.
#![allow(dead_code)]

use depth_render::*;

/// Every backend this machine offers: the reference rasterizer and each wgpu API that has an
/// adapter. Panics (failing the test) when wgpu has no adapter at all, because then the wgpu
/// path would go untested; `scripts/install-test-deps.sh` installs Mesa's lavapipe for that.
pub fn backends() -> Vec<(String, Renderer)> {
    let mut out = vec![(
        "reference".to_string(),
        Renderer::new(&RenderConfig {
            backend: Backend::Reference,
            ..RenderConfig::default()
        })
        .unwrap(),
    )];
    out.extend(wgpu_backends());
    out
}

/// The wgpu renderers only (Vulkan and GL, whichever have adapters); at least one is required.
pub fn wgpu_backends() -> Vec<(String, Renderer)> {
    let mut out = Vec::new();
    let mut errors = Vec::new();
    for api in [WgpuBackends::Vulkan, WgpuBackends::Gl] {
        match Renderer::new(&RenderConfig {
            backend: Backend::Wgpu,
            wgpu_backends: api,
            ..RenderConfig::default()
        }) {
            Ok(r) => out.push((r.description(), r)),
            Err(e) => errors.push(format!("{api:?}: {e}")),
        }
    }
    assert!(
        !out.is_empty(),
        "no wgpu adapter on this machine, so the wgpu path cannot be tested ({}); install Mesa's \
         software drivers (scripts/install-test-deps.sh: mesa-vulkan-drivers libvulkan1)",
        errors.join("; ")
    );
    for e in errors {
        eprintln!("wgpu backend unavailable here: {e}");
    }
    out
}

/// World-frame ray through the centre of pixel (u, v): origin and direction with unit
/// camera-z component, so the ray parameter at a hit equals the camera-axis depth.
pub fn pixel_ray(view: &View, intr: &Intrinsics, u: usize, v: usize) -> ([f64; 3], [f64; 3]) {
    let (r, t) = view.world_from_camera;
    let dc = [
        (u as f64 - intr.cx) / intr.fx,
        (v as f64 - intr.cy) / intr.fy,
        1.0,
    ];
    let d = [
        r[0][0] * dc[0] + r[0][1] * dc[1] + r[0][2] * dc[2],
        r[1][0] * dc[0] + r[1][1] * dc[1] + r[1][2] * dc[2],
        r[2][0] * dc[0] + r[2][1] * dc[1] + r[2][2] * dc[2],
    ];
    (t, d)
}

pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Compares a rendered frame with an analytic depth image (NaN = miss) on every pixel whose
/// 3 × 3 neighbourhood agrees on hit / miss (i.e. off the silhouette). Returns the number of
/// interior hit pixels checked and the largest depth error; panics on a hit/miss or mask
/// mismatch.
pub fn check_against_analytic(
    name: &str,
    frame: &DepthFrame,
    analytic: &[f64],
    object: bool,
    tol_m: f64,
) -> (usize, f64) {
    let (w, h) = (frame.width, frame.height);
    assert_eq!(frame.depth.len(), w * h, "{name}");
    let mut checked = 0;
    let mut max_err: f64 = 0.0;
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let hit = !analytic[i].is_nan();
            let mut interior = true;
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx >= 0 && ny >= 0 && nx < w as i64 && ny < h as i64 {
                        let j = ny as usize * w + nx as usize;
                        interior &= analytic[j].is_nan() != hit;
                    }
                }
            }
            if !interior {
                continue;
            }
            let got = frame.depth[i];
            if hit {
                assert!(
                    !got.is_nan(),
                    "{name}: pixel ({x}, {y}) should see {} m",
                    analytic[i]
                );
                let err = (got as f64 - analytic[i]).abs();
                assert!(
                    err <= tol_m,
                    "{name}: pixel ({x}, {y}) depth {got} vs analytic {} (error {err} m)",
                    analytic[i]
                );
                assert_eq!(
                    frame.mask[i],
                    if object { 255 } else { 0 },
                    "{name} ({x}, {y})"
                );
                max_err = max_err.max(err);
                checked += 1;
            } else {
                assert!(
                    got.is_nan(),
                    "{name}: pixel ({x}, {y}) should be empty, got {got}"
                );
                assert_eq!(frame.mask[i], 0, "{name} ({x}, {y})");
            }
        }
    }
    (checked, max_err)
}

/// Fraction of the pixels where either frame has a return on which both have one, with depths
/// within `tol_m` and equal masks.
pub fn agreement(a: &DepthFrame, b: &DepthFrame, tol_m: f32) -> (usize, usize) {
    let mut union = 0;
    let mut agree = 0;
    for i in 0..a.depth.len() {
        let (da, db) = (a.depth[i], b.depth[i]);
        if da.is_nan() && db.is_nan() {
            continue;
        }
        union += 1;
        if !da.is_nan() && !db.is_nan() && (da - db).abs() <= tol_m && a.mask[i] == b.mask[i] {
            agree += 1;
        }
    }
    (agree, union)
}

/// Kinect v1 intrinsics at a quarter of the resolution (160 × 120): small frames for tests that
/// render many views.
pub fn quarter_vga() -> Intrinsics {
    Intrinsics {
        width: 160,
        height: 120,
        fx: 131.25,
        fy: 131.25,
        cx: 79.5,
        cy: 59.5,
    }
}
