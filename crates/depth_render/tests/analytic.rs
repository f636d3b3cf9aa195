//! Analytic scenes: planes and spheres at known distances, rendered on every backend this
//! machine offers; every pixel off the silhouette must be within 2 mm of the ray-cast depth.

mod common;

use common::*;
use depth_render::synthetic::{cuboid, plane, sphere};
use depth_render::*;

const TOL_M: f64 = 0.002;

/// Analytic depth of a parallelogram `origin + a e1 + b e2`, a, b ∈ [0, 1].
fn plane_depth(
    view: &View,
    intr: &Intrinsics,
    o: [f64; 3],
    e1: [f64; 3],
    e2: [f64; 3],
) -> Vec<f64> {
    let n = [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ];
    let (g11, g12, g22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
    let det = g11 * g22 - g12 * g12;
    let mut out = Vec::new();
    for v in 0..intr.height as usize {
        for u in 0..intr.width as usize {
            let (t, d) = pixel_ray(view, intr, u, v);
            let s = dot(n, sub(o, t)) / dot(n, d);
            let p = [t[0] + s * d[0], t[1] + s * d[1], t[2] + s * d[2]];
            let q = sub(p, o);
            let (r1, r2) = (dot(q, e1), dot(q, e2));
            let a = (g22 * r1 - g12 * r2) / det;
            let b = (g11 * r2 - g12 * r1) / det;
            let inside = s > 0.0 && (0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b);
            out.push(if inside { s } else { f64::NAN });
        }
    }
    out
}

fn sphere_depth(view: &View, intr: &Intrinsics, c: [f64; 3], r: f64) -> Vec<f64> {
    let mut out = Vec::new();
    for v in 0..intr.height as usize {
        for u in 0..intr.width as usize {
            let (t, d) = pixel_ray(view, intr, u, v);
            let oc = sub(t, c);
            let (a, b, cc) = (dot(d, d), 2.0 * dot(oc, d), dot(oc, oc) - r * r);
            let disc = b * b - 4.0 * a * cc;
            out.push(if disc >= 0.0 {
                (-b - disc.sqrt()) / (2.0 * a)
            } else {
                f64::NAN
            });
        }
    }
    out
}

#[test]
fn tilted_planes_at_known_distances() {
    let intr = Intrinsics::default();
    let target = [0.0, 0.0, -0.45];
    for (name, r) in backends() {
        for radius in [0.8, 1.5, 3.0] {
            let cfg = DomeConfig {
                radius_m: radius,
                ..DomeConfig::default()
            };
            let all = dome(&cfg, target).unwrap();
            // One camera per height group.
            let views: Vec<View> = [0, 20, 40, 70, 85].iter().map(|&i| all[i]).collect();
            // A 1 m × 0.8 m panel through the target, tilted about two axes.
            let o = [-0.45, -0.3, -0.9];
            let e1 = [0.9, 0.2, 0.35];
            let e2 = [0.1, 0.5, 0.7];
            let m = plane(o, e1, e2, 9);
            let frames = r.render(&[m.as_mesh(true)], &views, &intr).unwrap();
            for (k, (f, v)) in frames.iter().zip(&views).enumerate() {
                let exact = plane_depth(v, &intr, o, e1, e2);
                let label = format!("{name} plane radius {radius} view {k}");
                let (n, err) = check_against_analytic(&label, f, &exact, true, TOL_M);
                assert!(n > 5_000, "{label}: only {n} interior pixels");
                eprintln!("{label}: {n} pixels, max error {:.2e} m", err);
            }
        }
    }
}

#[test]
fn spheres_at_known_distances() {
    let intr = Intrinsics::default();
    for (name, r) in backends() {
        for (dist, radius) in [(0.9, 0.2), (1.5, 0.3), (3.5, 0.4)] {
            let c = [0.05, -0.02, -0.4];
            let m = sphere(c, radius, 120, 240);
            let cfg = DomeConfig {
                radius_m: dist,
                ..DomeConfig::default()
            };
            let views: Vec<View> = dome(&cfg, [0.0, 0.0, -0.4])
                .unwrap()
                .into_iter()
                .step_by(13)
                .collect();
            let frames = r.render(&[m.as_mesh(true)], &views, &intr).unwrap();
            for (k, (f, v)) in frames.iter().zip(&views).enumerate() {
                let exact = sphere_depth(v, &intr, c, radius);
                let label = format!("{name} sphere r {radius} at {dist} m view {k}");
                let (n, err) = check_against_analytic(&label, f, &exact, true, TOL_M);
                assert!(n > 1_000, "{label}: only {n} interior pixels");
                eprintln!("{label}: {n} pixels, max error {:.2e} m", err);
            }
        }
    }
}

/// Widths that are not multiples of 64 pixels (rows padded to 256 bytes in the GPU read-back)
/// and odd sizes, with the principal point off-centre.
#[test]
fn odd_image_sizes() {
    let c = [0.0, 0.0, -0.45];
    let m = sphere(c, 0.3, 60, 120);
    let views = rotation_capture(
        &RotationConfig {
            views_per_turn: 5,
            ..RotationConfig::default()
        },
        c,
    )
    .unwrap();
    for (name, r) in backends() {
        for (w, h) in [(100, 75), (333, 251), (65, 49), (7, 3), (1, 1), (1000, 17)] {
            let intr = Intrinsics {
                width: w,
                height: h,
                fx: 525.0 * w as f64 / 640.0,
                fy: 525.0 * w as f64 / 640.0,
                cx: (w as f64 - 1.0) * 0.45,
                cy: (h as f64 - 1.0) * 0.55,
            };
            let frames = r.render(&[m.as_mesh(true)], &views, &intr).unwrap();
            assert_eq!(frames.len(), views.len());
            for (k, (f, v)) in frames.iter().zip(&views).enumerate() {
                assert_eq!((f.width, f.height), (w as usize, h as usize));
                let exact = sphere_depth(v, &intr, c, 0.3);
                let label = format!("{name} {w}×{h} view {k}");
                check_against_analytic(&label, f, &exact, true, TOL_M);
            }
        }
    }
}

/// The gripper occludes the garment: its pixels carry its depth but are not in the mask.
#[test]
fn occluder_is_in_depth_but_not_in_mask() {
    let intr = Intrinsics::default();
    let view = View {
        world_from_camera: look_at([0.0, -2.0, -0.4], [0.0, 0.0, -0.4]).unwrap(),
        height_group: 0,
        azimuth_deg: 270.0,
        elevation_deg: 0.0,
    };
    // Garment stand-in: a panel facing the camera at y = 0 (2 m away).
    let garment = plane([-0.5, 0.0, -0.9], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 5);
    // Gripper stand-in: a 10 cm cube whose front face is at y = −1 (1 m from the camera).
    let gripper = cuboid([0.0, -0.95, -0.4], [0.05, 0.05, 0.05]);
    for (name, r) in backends() {
        for order in [false, true] {
            let meshes = if order {
                vec![gripper.as_mesh(false), garment.as_mesh(true)]
            } else {
                vec![garment.as_mesh(true), gripper.as_mesh(false)]
            };
            let f = &r.render(&meshes, &[view], &intr).unwrap()[0];
            let at = |u: usize, v: usize| (f.depth[v * 640 + u], f.mask[v * 640 + u]);
            // Cube face spans ±0.05 m at 1 m: ±26 px around the principal point.
            let (d, m) = at(320, 240);
            assert!((d - 1.0).abs() < 1e-4 && m == 0, "{name}: centre {d} {m}");
            let (d, m) = at(320 + 40, 240);
            assert!(
                (d - 2.0).abs() < 1e-4 && m == 255,
                "{name}: garment {d} {m}"
            );
            let (d, m) = at(5, 5);
            assert!(d.is_nan() && m == 0, "{name}: corner {d} {m}");
        }
    }
}
