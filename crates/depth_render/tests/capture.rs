//! Capture geometry and the end-to-end path a dataset takes: the rotation capture equals turning
//! the garment in front of a fixed camera; the Kinect model on a rendered garment keeps most of
//! it; cropping keeps the whole object.

use depth_render::synthetic::{cuboid, folded_cloth};
use depth_render::*;

fn reference() -> Renderer {
    Renderer::new(&RenderConfig {
        backend: Backend::Reference,
        ..RenderConfig::default()
    })
    .unwrap()
}

/// View k of the rotation capture (camera at azimuth a_k) sees what the first camera sees after
/// the garment and gripper turn by −(a_k − a_0) about the vertical axis through the grasp point.
#[test]
fn rotation_capture_equals_turning_the_garment() {
    let intr = Intrinsics {
        width: 320,
        height: 240,
        fx: 262.5,
        fy: 262.5,
        cx: 159.5,
        cy: 119.5,
    };
    let cloth = folded_cloth(41, 0.6, 0.9);
    let gripper = cuboid([0.0, 0.02, 0.04], [0.03, 0.06, 0.04]);
    let cfg = RotationConfig {
        views_per_turn: 8,
        start_azimuth_deg: 90.0,
        height_m: 0.3,
        ..RotationConfig::default()
    };
    let views = rotation_capture(&cfg, [0.0, 0.0, -0.45]).unwrap();
    assert_eq!(views.len(), 8);
    assert!(views.iter().all(|v| v.height_group == 0));
    // Fixed camera height.
    assert!(
        views
            .iter()
            .all(|v| (v.position()[2] - (-0.45 + 0.3)).abs() < 1e-12)
    );
    let r = reference();
    let orbit = r
        .render(
            &[cloth.as_mesh(true), gripper.as_mesh(false)],
            &views,
            &intr,
        )
        .unwrap();
    for (k, v) in views.iter().enumerate() {
        let a = -(v.azimuth_deg - views[0].azimuth_deg).to_radians();
        let turn = |m: &depth_render::synthetic::OwnedMesh| {
            let mut m = m.clone();
            for p in &mut m.vertices {
                let (x, y) = (p[0] as f64, p[1] as f64);
                p[0] = (a.cos() * x - a.sin() * y) as f32;
                p[1] = (a.sin() * x + a.cos() * y) as f32;
            }
            m
        };
        let (c, g) = (turn(&cloth), turn(&gripper));
        let turned = &r
            .render(&[c.as_mesh(true), g.as_mesh(false)], &views[..1], &intr)
            .unwrap()[0];
        let (mut agree, mut union) = (0, 0);
        for i in 0..turned.depth.len() {
            let (p, q) = (turned.depth[i], orbit[k].depth[i]);
            if p.is_nan() && q.is_nan() {
                continue;
            }
            union += 1;
            if (p - q).abs() <= 1e-3 && turned.mask[i] == orbit[k].mask[i] {
                agree += 1;
            }
        }
        assert!(
            union > 1000,
            "view {k}: garment barely visible ({union} px)"
        );
        assert!(
            agree as f64 >= 0.995 * union as f64,
            "view {k}: {agree} of {union}"
        );
    }
}

#[test]
fn kinect_frames_of_a_garment_stay_usable_and_crop_keeps_the_object() {
    let intr = Intrinsics::default();
    let cloth = folded_cloth(71, 0.6, 0.9);
    let gripper = cuboid([0.0, 0.0, 0.04], [0.03, 0.06, 0.04]);
    let views = dome(&DomeConfig::default(), [0.0, 0.0, -0.45]).unwrap();
    let views: Vec<View> = views.into_iter().step_by(9).collect();
    let frames = reference()
        .render(
            &[cloth.as_mesh(true), gripper.as_mesh(false)],
            &views,
            &intr,
        )
        .unwrap();
    let model = SensorModel::Kinect(KinectConfig::default());
    for (k, ideal) in frames.iter().enumerate() {
        let mut f = ideal.clone();
        model.apply(&mut f, &intr, 1000 + k as u64).unwrap();
        let before = ideal.mask.iter().filter(|&&m| m == 255).count();
        let after = f.mask.iter().filter(|&&m| m == 255).count();
        // Edges, shadows and grazing folds lose some returns, not most.
        assert!(
            after as f64 > 0.75 * before as f64 && after < before,
            "view {k}: {after} of {before} object pixels kept"
        );
        // Surviving pixels stay near their ideal depth (σ ≈ 3.5 mm at 1.5 m, quantisation 7 mm)
        // except where lateral noise moved an edge.
        let interior_err: Vec<f32> = (0..f.depth.len())
            .filter(|&i| f.mask[i] == 255 && ideal.mask[i] == 255)
            .map(|i| (f.depth[i] - ideal.depth[i]).abs())
            .collect();
        let close = interior_err.iter().filter(|&&e| e < 0.02).count();
        assert!(close as f64 > 0.97 * interior_err.len() as f64, "view {k}");
        // Mask pixels always carry a depth.
        assert!((0..f.depth.len()).all(|i| f.mask[i] == 0 || !f.depth[i].is_nan()));

        let crop = crop_to_mask(&f, 8).expect("the garment is in view");
        let in_crop = crop.mask.iter().filter(|&&m| m == 255).count();
        assert_eq!(in_crop, after, "view {k}: crop lost object pixels");
        assert_eq!(crop.depth.len(), crop.width * crop.height);
        // The margin: no object pixel in the outer 8-pixel band unless clipped by the border.
        if crop.x0 > 0 && crop.x0 + crop.width < f.width {
            for y in 0..crop.height {
                assert_eq!(crop.mask[y * crop.width], 0);
                assert_eq!(crop.mask[y * crop.width + crop.width - 1], 0);
            }
        }
    }
}
