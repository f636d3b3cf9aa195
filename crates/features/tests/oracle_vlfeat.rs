//! Oracle tests against VLFeat 0.9.21 itself (`libvl` via a test-only FFI shim).
//!
//! Frames and descriptors must be identical to VLFeat's, bit for bit (float descriptors and
//! frame norms included), in every configuration tested.

mod common;

use common::images::{garment_depth_crop, sharp_edges, textured};
use common::vlfeat::{VlParams, vl_dsift, vl_imsmooth};
use features::{
    DenseSift, DepthMapping, Descriptors, DsiftConfig, MultiScale, depth_to_intensity, quantize,
    smooth,
};

/// Compares our output with VLFeat's: identical frames (positions and norms) and descriptors
/// identical bit for bit, the README's claim. (The spec allowed 0.1 % of uint8 entries off by
/// one; the implementation follows VLFeat's operation order exactly, and every case here is
/// bit-identical, so anything less is a regression.)
fn assert_matches_vlfeat(
    label: &str,
    ours: &Descriptors,
    vl_frames: &[[f64; 3]],
    vl_descr: &[f32],
) {
    assert_eq!(ours.len(), vl_frames.len(), "{label}: frame count");
    assert_eq!(
        ours.descriptors.len(),
        vl_descr.len(),
        "{label}: descriptor length"
    );
    for (i, (a, b)) in ours.frames.iter().zip(vl_frames).enumerate() {
        assert_eq!(
            [a[0] as f64, a[1] as f64, a[2] as f64],
            *b,
            "{label}: frame {i} (x, y, norm)"
        );
    }
    let differ: Vec<usize> = (0..vl_descr.len())
        .filter(|&i| ours.descriptors[i].to_bits() != vl_descr[i].to_bits())
        .collect();
    if let Some(&i) = differ.first() {
        let max_uint8 = differ
            .iter()
            .map(|&j| (quantize(ours.descriptors[j]) as i32 - quantize(vl_descr[j]) as i32).abs())
            .max()
            .unwrap_or(0);
        panic!(
            "{label}: {} of {} descriptor values differ from VLFeat's bitwise (first: value {i} of frame {}, {:e} vs {:e}; max uint8 difference {max_uint8})",
            differ.len(),
            vl_descr.len(),
            i / 128,
            ours.descriptors[i],
            vl_descr[i]
        );
    }
    eprintln!(
        "{label}: {} frames, {} descriptor values, bit-identical to VLFeat",
        ours.len(),
        vl_descr.len()
    );
}

fn compare(label: &str, image: &[f32], width: usize, height: usize, cfg: DsiftConfig) {
    let ours = DenseSift::new(cfg.clone())
        .unwrap()
        .extract(image, width, height)
        .unwrap();
    let bounds = cfg
        .bounds
        .map(|b| [b[0], b[1], b[2].min(width - 1), b[3].min(height - 1)]);
    let p = VlParams {
        step: cfg.step,
        bin_size: cfg.bin_size,
        fast: cfg.fast,
        window_size: cfg.window_size as f64,
        bounds,
    };
    let (vf, vd) = vl_dsift(image, width, height, &p);
    assert!(!vf.is_empty(), "{label}: VLFeat produced no frames");
    assert_matches_vlfeat(label, &ours, &vf, &vd);
}

/// step/bin combinations of the spec, both modes.
fn sweep(name: &str, image: &[f32], width: usize, height: usize) {
    for &(step, bin_size) in &[(4, 4), (8, 4), (3, 6)] {
        for fast in [true, false] {
            let cfg = DsiftConfig {
                step,
                bin_size,
                fast,
                ..DsiftConfig::default()
            };
            let label = format!(
                "{name} {width}x{height} step {step} bin {bin_size} {}",
                if fast { "fast" } else { "gaussian" }
            );
            compare(&label, image, width, height, cfg);
        }
    }
}

#[test]
fn garment_depth_crop_matches_vlfeat() {
    let (w, h) = (120, 160);
    let (depth, mask) = garment_depth_crop(w, h);
    let image = depth_to_intensity(&depth, &mask, w, h, DepthMapping::MinMax).unwrap();
    sweep("garment crop (min-max)", &image, w, h);
    let image = depth_to_intensity(
        &depth,
        &mask,
        w,
        h,
        DepthMapping::MedianCentred { range_m: 0.2 },
    )
    .unwrap();
    compare(
        "garment crop (median-centred) step 4 bin 4 fast",
        &image,
        w,
        h,
        DsiftConfig::default(),
    );
}

#[test]
fn sharp_depth_edges_match_vlfeat() {
    let (w, h) = (128, 96);
    sweep("sharp edges", &sharp_edges(w, h), w, h);
}

#[test]
fn odd_sized_image_matches_vlfeat() {
    let (w, h) = (97, 131);
    sweep("odd size", &textured(w, h, 3), w, h);
}

#[test]
fn full_frame_480x640_matches_vlfeat() {
    let (w, h) = (640, 480);
    let (depth, mask) = garment_depth_crop(w, h);
    let image = depth_to_intensity(&depth, &mask, w, h, DepthMapping::MinMax).unwrap();
    for fast in [true, false] {
        let cfg = DsiftConfig {
            fast,
            ..DsiftConfig::default()
        };
        compare(
            &format!("garment 640x480 step 4 bin 4 fast={fast}"),
            &image,
            w,
            h,
            cfg,
        );
    }
}

#[test]
fn window_size_and_bounds_match_vlfeat() {
    let (w, h) = (97, 131);
    let image = textured(w, h, 11);
    for fast in [true, false] {
        for &window_size in &[1.5f32, 3.0] {
            let cfg = DsiftConfig {
                fast,
                window_size,
                step: 5,
                bin_size: 5,
                bounds: Some([7, 3, 80, 1000]),
                ..DsiftConfig::default()
            };
            compare(
                &format!("bounds+window {window_size} fast={fast}"),
                &image,
                w,
                h,
                cfg,
            );
        }
    }
}

#[test]
fn smoothing_matches_vl_imsmooth() {
    let (w, h) = (97, 131);
    let image = textured(w, h, 5);
    for &sigma in &[0.5f32, 4.0 / 6.0, 1.0, 10.0 / 6.0, 3.0] {
        let ours = smooth(&image, w, h, sigma).unwrap();
        let vl = vl_imsmooth(&image, w, h, sigma as f64);
        let differ = ours
            .iter()
            .zip(&vl)
            .filter(|(a, b)| a.to_bits() != b.to_bits())
            .count();
        assert_eq!(
            differ,
            0,
            "sigma {sigma}: {differ} of {} smoothed pixels differ from vl_imsmooth's bitwise",
            vl.len()
        );
    }
}

/// `vl_phow` composed from VLFeat primitives (smooth at σ = size/magnif, `vl_dsift` with shifted
/// bounds, zero low-contrast descriptors) against our multi-scale extraction.
#[test]
fn multiscale_matches_vl_phow_composition() {
    let (w, h) = (120, 160);
    let (depth, mask) = garment_depth_crop(w, h);
    let image = depth_to_intensity(&depth, &mask, w, h, DepthMapping::MinMax).unwrap();
    let ms = MultiScale::default();
    let cfg = DsiftConfig {
        step: 3,
        window_size: 1.5,
        multiscale: Some(ms.clone()),
        ..DsiftConfig::default()
    };
    let ours = DenseSift::new(cfg).unwrap().extract(&image, w, h).unwrap();
    let largest = *ms.sizes.iter().max().unwrap();
    let (mut vf, mut vd) = (Vec::new(), Vec::new());
    let mut zeroed = 0;
    for &s in &ms.sizes {
        let off = (1.5 * (largest - s) as f64).floor() as usize;
        let smoothed = vl_imsmooth(&image, w, h, (s as f32 / ms.magnif) as f64);
        let p = VlParams {
            step: 3,
            bin_size: s,
            fast: true,
            window_size: 1.5,
            bounds: Some([off, off, w - 1, h - 1]),
        };
        let (f, mut d) = vl_dsift(&smoothed, w, h, &p);
        for (k, fr) in f.iter().enumerate() {
            if fr[2] < ms.contrast_threshold as f64 {
                d[k * 128..(k + 1) * 128].fill(0.0);
                zeroed += 1;
            }
        }
        vf.extend(f);
        vd.extend(d);
    }
    eprintln!("multiscale: {zeroed} low-contrast descriptors zeroed");
    assert!(
        zeroed > 0,
        "the background should produce low-contrast frames"
    );
    assert_matches_vlfeat("phow multiscale", &ours, &vf, &vd);
    // Shared centres: the first frame of every scale sits at the same point.
    let mut firsts = Vec::new();
    for &s in &ms.sizes {
        let i = ours.sizes.iter().position(|&z| z == s as f32).unwrap();
        firsts.push(ours.frames[i]);
    }
    assert!(
        firsts
            .iter()
            .all(|f| f[0] == firsts[0][0] && f[1] == firsts[0][1]),
        "{firsts:?}"
    );
}

/// Frames off the object are dropped; the kept ones are exactly VLFeat's descriptors at the
/// frames whose support (brute-force count) is on the mask.
#[test]
fn on_object_keeps_vlfeat_descriptors_of_covered_frames() {
    let (w, h) = (120, 160);
    let (depth, mask) = garment_depth_crop(w, h);
    let image = depth_to_intensity(&depth, &mask, w, h, DepthMapping::MinMax).unwrap();
    let sift = DenseSift::new(DsiftConfig::default()).unwrap();
    for &min_coverage in &[0.5f32, 0.9] {
        let kept = sift
            .extract_on_object(&image, &mask, w, h, min_coverage)
            .unwrap();
        let (vf, vd) = vl_dsift(
            &image,
            w,
            h,
            &VlParams {
                step: 4,
                bin_size: 4,
                fast: true,
                window_size: 2.0,
                bounds: None,
            },
        );
        let (mut ef, mut ed) = (Vec::new(), Vec::new());
        for (k, f) in vf.iter().enumerate() {
            let (x0, y0) = ((f[0] - 6.0) as usize, (f[1] - 6.0) as usize);
            let mut on = 0;
            for y in y0..=y0 + 12 {
                for x in x0..=x0 + 12 {
                    on += (mask[y * w + x] != 0) as usize;
                }
            }
            if on as f64 / 169.0 >= min_coverage as f64 {
                ef.push(*f);
                ed.extend_from_slice(&vd[k * 128..(k + 1) * 128]);
            }
        }
        assert!(
            !ef.is_empty() && ef.len() < vf.len(),
            "coverage {min_coverage}: {} of {}",
            ef.len(),
            vf.len()
        );
        assert_matches_vlfeat(
            &format!("on-object coverage {min_coverage}"),
            &kept,
            &ef,
            &ed,
        );
    }
}
