//! Bad-input errors, batch determinism and analytic properties of the descriptor.

mod common;

use common::images::{garment_depth_crop, textured};
use features::{
    DenseSift, DepthMapping, DescriptorSet, DsiftConfig, Error, ImageView, MaskedImageView,
    MultiScale, depth_to_intensity, transpose_descriptor,
};

fn sift() -> DenseSift {
    DenseSift::new(DsiftConfig::default()).unwrap()
}

#[test]
fn bad_configuration_is_rejected_with_field_and_value() {
    let e = DenseSift::new(DsiftConfig {
        step: 0,
        ..DsiftConfig::default()
    })
    .unwrap_err();
    assert_eq!(e.to_string(), "step = 0 must be ≥ 1");
    let e = DenseSift::new(DsiftConfig {
        bin_size: 0,
        ..DsiftConfig::default()
    })
    .unwrap_err();
    assert_eq!(e.to_string(), "bin_size = 0 must be ≥ 1");
    let e = DenseSift::new(DsiftConfig {
        window_size: -1.0,
        ..DsiftConfig::default()
    })
    .unwrap_err();
    assert_eq!(e.to_string(), "window_size = -1 must be finite and > 0");
    let e = DenseSift::new(DsiftConfig {
        smoothing_sigma: f32::NAN,
        ..DsiftConfig::default()
    })
    .unwrap_err();
    assert!(e.to_string().starts_with("smoothing_sigma = NaN"), "{e}");
    let e = DenseSift::new(DsiftConfig {
        min_coverage: -0.1,
        ..DsiftConfig::default()
    })
    .unwrap_err();
    assert_eq!(e.to_string(), "min_coverage = -0.1 must be in [0, 1]");
    let e = DenseSift::new(DsiftConfig {
        bounds: Some([10, 0, 5, 20]),
        ..DsiftConfig::default()
    })
    .unwrap_err();
    assert!(e.to_string().starts_with("bounds = [10, 0, 5, 20]"), "{e}");
    let ms = MultiScale {
        sizes: vec![4, 0],
        ..MultiScale::default()
    };
    let e = DenseSift::new(DsiftConfig {
        multiscale: Some(ms),
        ..DsiftConfig::default()
    })
    .unwrap_err();
    assert_eq!(e.to_string(), "multiscale.sizes[i] = 0 must be ≥ 1");
}

#[test]
fn bad_images_are_rejected() {
    let s = sift();
    assert_eq!(
        s.extract(&[], 0, 0).unwrap_err(),
        Error::EmptyImage {
            width: 0,
            height: 0
        }
    );
    let e = s.extract(&[0.0; 10], 4, 4).unwrap_err();
    assert_eq!(
        e.to_string(),
        "image holds 10 values but the image is 4 × 4 = 16"
    );
    // 12 × 12 cannot hold a 13 × 13 frame (bin size 4).
    let e = s.extract(&[0.0; 144], 12, 12).unwrap_err();
    assert_eq!(
        e,
        Error::TooSmall {
            width: 12,
            height: 12,
            bin_size: 4,
            needed: 13
        }
    );
    let mut im = vec![0.5f32; 20 * 20];
    im[3 * 20 + 7] = f32::NAN;
    assert_eq!(
        s.extract(&im, 20, 20).unwrap_err().to_string(),
        "image pixel (x = 7, y = 3) is NaN; values must be finite"
    );
    im[3 * 20 + 7] = f32::INFINITY;
    assert!(matches!(
        s.extract(&im, 20, 20),
        Err(Error::NonFinite { x: 7, y: 3, .. })
    ));
    // Bounds outside the image, and bounds too tight for one frame.
    let b = DenseSift::new(DsiftConfig {
        bounds: Some([25, 0, 30, 19]),
        ..DsiftConfig::default()
    })
    .unwrap();
    assert!(matches!(
        b.extract(&vec![0.5; 400], 20, 20),
        Err(Error::InvalidBounds { .. })
    ));
    let b = DenseSift::new(DsiftConfig {
        bounds: Some([0, 0, 10, 19]),
        ..DsiftConfig::default()
    })
    .unwrap();
    assert!(matches!(
        b.extract(&vec![0.5; 400], 20, 20),
        Err(Error::TooSmall { width: 11, .. })
    ));
}

#[test]
fn mismatched_mask_and_coverage_are_rejected() {
    let s = sift();
    let im = vec![0.5f32; 20 * 20];
    let e = s
        .extract_on_object(&im, &[1u8; 399], 20, 20, 0.5)
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "mask holds 399 values but the image is 20 × 20 = 400"
    );
    let e = s
        .extract_on_object(&im, &[1u8; 400], 20, 20, 1.5)
        .unwrap_err();
    assert_eq!(e.to_string(), "min_coverage = 1.5 must be in [0, 1]");
    assert!(
        s.extract_on_object(&im, &[1u8; 400], 20, 20, f32::NAN)
            .is_err()
    );
    let e = depth_to_intensity(&[1.0; 400], &[1u8; 100], 20, 20, DepthMapping::MinMax).unwrap_err();
    assert!(matches!(
        e,
        Error::SizeMismatch {
            what: "mask",
            len: 100,
            ..
        }
    ));
}

#[test]
fn batch_equals_sequential_and_is_deterministic() {
    let s = sift();
    let sizes = [(97usize, 131usize), (64, 64), (120, 80), (33, 200)];
    let images: Vec<Vec<f32>> = sizes
        .iter()
        .enumerate()
        .map(|(i, &(w, h))| textured(w, h, i as u64))
        .collect();
    let views: Vec<ImageView> = images
        .iter()
        .zip(&sizes)
        .map(|(p, &(width, height))| ImageView {
            pixels: p,
            width,
            height,
        })
        .collect();
    let batch = s.extract_batch(&views).unwrap();
    for (b, v) in batch.iter().zip(&views) {
        assert_eq!(*b, s.extract(v.pixels, v.width, v.height).unwrap());
    }
    assert_eq!(batch, s.extract_batch(&views).unwrap());
    let set = DescriptorSet::concat(&batch);
    assert_eq!(
        set.frames.len(),
        batch.iter().map(|b| b.len()).sum::<usize>()
    );
    assert_eq!(set.descriptors.len(), set.frames.len() * 128);
    assert_eq!(
        set.image.iter().filter(|&&i| i == 2).count(),
        batch[2].len()
    );
    // One bad image fails the whole batch with its error.
    let bad = vec![0.5f32; 10];
    let mut views = views;
    views.push(ImageView {
        pixels: &bad,
        width: 5,
        height: 5,
    });
    assert!(matches!(
        s.extract_batch(&views),
        Err(Error::SizeMismatch { len: 10, .. })
    ));
}

#[test]
fn on_object_batch_and_depth_path_agree() {
    let (w, h) = (120, 160);
    let (depth, mask) = garment_depth_crop(w, h);
    let s = sift();
    let s06 = DenseSift::new(DsiftConfig {
        min_coverage: 0.6,
        ..DsiftConfig::default()
    })
    .unwrap();
    let direct = s06.extract_depth(&depth, &mask, w, h).unwrap();
    let crops = [MaskedImageView {
        pixels: &depth,
        mask: &mask,
        width: w,
        height: h,
    }; 2];
    for b in s06.extract_depth_batch(&crops).unwrap() {
        assert_eq!(b, direct);
    }
    let image = depth_to_intensity(&depth, &mask, w, h, DepthMapping::MinMax).unwrap();
    let views = [MaskedImageView {
        pixels: &image,
        mask: &mask,
        width: w,
        height: h,
    }; 3];
    for b in s.extract_on_object_batch(&views, 0.6).unwrap() {
        assert_eq!(b, direct);
    }
    assert!(direct.len() > 100);
    // Every kept frame's centre is on the object.
    for f in &direct.frames {
        assert_eq!(mask[f[1] as usize * w + f[0] as usize], 1, "{f:?}");
    }
}

/// A linear intensity ramp along x has gradient (a, 0) everywhere: all mass in orientation
/// bin 0, spread over the 16 spatial bins by the Gaussian window, and norm = Σh / 13².
#[test]
fn ramp_puts_all_mass_in_orientation_zero() {
    let (w, h) = (40, 40);
    let a = 0.01f32;
    let im: Vec<f32> = (0..w * h).map(|i| a * (i % w) as f32).collect();
    for fast in [true, false] {
        let d = DenseSift::new(DsiftConfig {
            fast,
            ..DsiftConfig::default()
        })
        .unwrap()
        .extract(&im, w, h)
        .unwrap();
        for k in 0..d.len() {
            let desc = d.descriptor(k);
            let off: f32 = desc
                .iter()
                .enumerate()
                .filter(|(i, _)| i % 8 != 0)
                .map(|(_, v)| v.abs())
                .sum();
            assert!(
                off < 1e-3,
                "fast={fast} frame {k}: off-orientation mass {off}"
            );
            let l2: f32 = desc.iter().map(|v| v * v).sum::<f32>().sqrt();
            assert!((l2 - 1.0).abs() < 1e-3, "unit norm, got {l2}");
            // Inner 2 × 2 bins weigh more than corners (Gaussian window, σ = 2 bins).
            assert!(
                desc[8 * 5] > desc[0],
                "fast={fast}: centre bin {} vs corner {}",
                desc[40],
                desc[0]
            );
        }
    }
    // Interior frame of the fast mode: the flat triangle has unit height over 2·4−1 taps
    // (sum 4), times the Gaussian mean per bin: the norm is a · Σ_bins 16·w_bin / 169.
    let d = DenseSift::new(DsiftConfig::default())
        .unwrap()
        .extract(&im, w, h)
        .unwrap();
    let sigma = 8.0f64;
    let mean = |b: usize| {
        let delta = 4.0 * (b as f64 - 1.5);
        (-3..=3)
            .map(|x| (-0.5 * ((x as f64 - delta) / sigma).powi(2)).exp())
            .sum::<f64>()
            / 7.0
    };
    let expected: f64 = (0..4)
        .flat_map(|by| (0..4).map(move |bx| (by, bx)))
        .map(|(by, bx)| 16.0 * mean(by) * 4.0 * mean(bx) * 4.0 / 16.0)
        .sum::<f64>()
        * a as f64
        / 169.0;
    let interior = d
        .frames
        .iter()
        .find(|f| f[0] > 15.0 && f[1] > 15.0 && f[0] < 25.0)
        .unwrap();
    assert!(
        (interior[2] as f64 - expected).abs() / expected < 1e-3,
        "norm {} vs analytic {expected}",
        interior[2]
    );
}

/// Transposing the image transposes every descriptor (VLFeat's defining identity for
/// `vl_dsift_transpose_descriptor`), checked on a generic image.
#[test]
fn transpose_identity() {
    let (w, h) = (53, 53);
    let im = textured(w, h, 9);
    let mut t = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            t[x * h + y] = im[y * w + x];
        }
    }
    for fast in [true, false] {
        let s = DenseSift::new(DsiftConfig {
            fast,
            ..DsiftConfig::default()
        })
        .unwrap();
        let a = s.extract(&im, w, h).unwrap();
        let b = s.extract(&t, h, w).unwrap();
        let n = (a.len() as f64).sqrt() as usize;
        for i in 0..n {
            for j in 0..n {
                let da: &[f32; 128] = a.descriptor(i * n + j).try_into().unwrap();
                let db = b.descriptor(j * n + i);
                let ta = transpose_descriptor(da);
                let max = ta
                    .iter()
                    .zip(db)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0f32, f32::max);
                // Not bit-exact: the fast atan2 is not exactly symmetric under x ↔ y.
                assert!(max < 2e-2, "fast={fast} frame ({i},{j}): {max}");
            }
        }
    }
}

#[test]
fn config_serde_round_trip_and_defaults() {
    let cfg = DsiftConfig::default();
    assert_eq!(
        (cfg.bin_size, cfg.step, cfg.fast, cfg.window_size),
        (4, 4, true, 2.0)
    );
    let json = serde_json::to_string(&cfg).unwrap();
    assert_eq!(serde_json::from_str::<DsiftConfig>(&json).unwrap(), cfg);
    // Missing fields take their defaults.
    let partial: DsiftConfig =
        serde_json::from_str(r#"{"step": 8, "multiscale": {"sizes": [6, 8]}}"#).unwrap();
    assert_eq!(partial.step, 8);
    assert_eq!(partial.bin_size, 4);
    assert_eq!(partial.multiscale.unwrap().magnif, 6.0);
}

/// Finite but extreme intensities overflow the gradient (as in VLFeat); no panic.
#[test]
fn extreme_finite_values_do_not_panic() {
    let (w, h) = (20, 20);
    let im: Vec<f32> = (0..w * h)
        .map(|i| if i % 3 == 0 { f32::MAX } else { -f32::MAX })
        .collect();
    let d = sift().extract(&im, w, h).unwrap();
    assert_eq!(d.len(), 4);
}
