//! The Kinect model's axial noise: the standard deviation measured per depth over many pixels
//! matches σ(z) = 0.0012 + 0.0019 (z − 0.4)² within 10 % (quantisation included).

use depth_render::*;

#[test]
fn axial_std_matches_nguyen_sigma() {
    let cfg = KinectConfig::default();
    let model = SensorModel::Kinect(cfg.clone());
    let (w, h) = (160usize, 120usize);
    let intr = Intrinsics {
        width: w as u32,
        height: h as u32,
        fx: 525.0,
        fy: 525.0,
        cx: 79.5,
        cy: 59.5,
    };
    for z0 in [0.6, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0] {
        let q = cfg.quantisation_step(z0, intr.fx);
        // Fronto-parallel planes (no edges, incidence ≤ 12°) whose true depths are spread evenly
        // over one quantisation step, as the depths of a real surface are.
        let (mut sum, mut sum2, mut n) = (0.0f64, 0.0f64, 0usize);
        for j in 0..16 {
            let z = z0 + q * (j as f64 + 0.5) / 16.0;
            for seed in 0..4u64 {
                let mut f = DepthFrame {
                    width: w,
                    height: h,
                    depth: vec![z as f32; w * h],
                    mask: vec![255; w * h],
                };
                model.apply(&mut f, &intr, seed * 100 + j).unwrap();
                for &d in &f.depth {
                    assert!(!d.is_nan(), "no dropout expected on a plane at {z} m");
                    let e = d as f64 - (z as f32) as f64;
                    sum += e;
                    sum2 += e * e;
                    n += 1;
                }
            }
        }
        let mean = sum / n as f64;
        let std = (sum2 / n as f64 - mean * mean).sqrt();
        let sigma = cfg.axial_sigma(z0 + q / 2.0);
        eprintln!(
            "z = {z0} m: measured σ = {std:.5} m, model σ(z) = {sigma:.5} m, bias {mean:.2e} m, n = {n}"
        );
        assert!(
            (std / sigma - 1.0).abs() < 0.10,
            "z = {z0}: measured std {std} vs σ(z) = {sigma}"
        );
        assert!(mean.abs() < 0.1 * sigma, "z = {z0}: bias {mean}");
    }
}

#[test]
fn grazing_surfaces_and_range_limits_lose_returns() {
    let intr = Intrinsics::default();
    let model = SensorModel::Kinect(KinectConfig::default());
    // A floor seen at a shallow angle: incidence grows towards the horizon rows.
    let (w, h) = (640usize, 480usize);
    let mut f = DepthFrame::empty(w, h);
    let cam_height = 0.3; // camera 0.3 m above a plane y = +0.3 (optical y is down)
    for v in 0..h {
        let dy = (v as f64 - intr.cy) / intr.fy;
        if dy > 0.0 {
            for u in 0..w {
                f.depth[v * w + u] = (cam_height / dy) as f32;
                f.mask[v * w + u] = 255;
            }
        }
    }
    let before = f.valid_count();
    model.apply(&mut f, &intr, 9).unwrap();
    // Incidence at row v is atan(fy / (v − cy)) from the normal: beyond 85° (v − cy < 46 px)
    // every return is gone; the bottom rows (incidence < 65°, z < 0.5 m is out of range only
    // for v − cy > 315, i.e. never) keep theirs.
    for v in 240..=285 {
        for u in 0..w {
            assert!(
                f.depth[v * w + u].is_nan() || v as f64 - intr.cy > 45.0,
                "row {v}"
            );
        }
    }
    let kept = (470..480)
        .flat_map(|v| (0..w).map(move |u| v * w + u))
        .filter(|&i| !f.depth[i].is_nan())
        .count();
    assert!(kept > 10 * w * 9 / 10, "{kept}");
    assert!(f.valid_count() < before);
    // Far beyond the 4.5 m range: no returns.
    let mut far = DepthFrame {
        width: w,
        height: h,
        depth: vec![6.0; w * h],
        mask: vec![255; w * h],
    };
    model.apply(&mut far, &intr, 1).unwrap();
    assert_eq!(far.valid_count(), 0);
    assert!(far.mask.iter().all(|&m| m == 0));
}

#[test]
fn edges_jitter_and_lose_far_side_returns() {
    // A near square (1.2 m) in front of a far wall (2.5 m).
    let intr = Intrinsics::default();
    let (w, h) = (640usize, 480usize);
    let mut f = DepthFrame::empty(w, h);
    for v in 0..h {
        for u in 0..w {
            let near = (200..440).contains(&u) && (120..360).contains(&v);
            f.depth[v * w + u] = if near { 1.2 } else { 2.5 };
            f.mask[v * w + u] = if near { 255 } else { 0 };
        }
    }
    let clean = f.clone();
    let no_jitter = KinectConfig {
        lateral_sigma_px: 0.0,
        ..KinectConfig::default()
    };
    SensorModel::Kinect(no_jitter)
        .apply(&mut f, &intr, 5)
        .unwrap();
    // Far-side pixels along the top edge (row 119) drop with probability ½: Binomial(200, ½).
    let dropped = (220..420)
        .filter(|&u| f.depth[119 * w + u].is_nan())
        .count();
    assert!(
        (70..=130).contains(&dropped),
        "{dropped} of 200 far-side pixels dropped"
    );
    assert!((220..420).all(|u| !f.depth[118 * w + u].is_nan() && !f.depth[120 * w + u].is_nan()));
    // The projector (7.5 cm to the camera's right) cannot light a strip left of the square
    // f·b·(1/1.2 − 1/2.5) = 17.06 px wide.
    for v in 130..350 {
        assert!((183..200).all(|u| f.depth[v * w + u].is_nan()), "row {v}");
        assert!(!f.depth[v * w + 181].is_nan(), "row {v}");
        assert!(!f.depth[v * w + 441].is_nan(), "row {v}");
    }
    let mut f = clean.clone();
    SensorModel::Kinect(KinectConfig::default())
        .apply(&mut f, &intr, 5)
        .unwrap();
    // Edge pixels are displaced laterally: some near-side pixels read the far wall and vice versa.
    let flipped = (220..420)
        .filter(|&u| {
            let (a, b) = (f.depth[120 * w + u], clean.depth[120 * w + u]);
            !a.is_nan() && (a - b).abs() > 0.5
        })
        .count();
    assert!(flipped > 10, "{flipped}");
    // Interior pixels stay on their surface (noise is millimetres).
    assert!((f.depth[240 * w + 320] - 1.2).abs() < 0.05);
    assert_eq!(f.mask[240 * w + 320], 255);
}
