//! Deterministic test images (no renderer exists yet, so the "rendered garment depth crop" is
//! synthesised analytically: a draped-cloth height field with folds inside a hanging-garment
//! silhouette, NaN background and a few missing returns).
#![allow(dead_code)]

/// xorshift64*: a tiny deterministic generator for test noise.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_f32(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32) / (1u64 << 24) as f32
    }
}

/// A garment hanging from a grasp point near the top centre, seen by a depth camera ~1.2 m away:
/// returns (depth in metres with NaN background, mask).
pub fn garment_depth_crop(width: usize, height: usize) -> (Vec<f32>, Vec<u8>) {
    let mut depth = vec![f32::NAN; width * height];
    let mut mask = vec![0u8; width * height];
    let mut rng = Rng::new(7);
    let (w, h) = (width as f32, height as f32);
    for y in 0..height {
        for x in 0..width {
            let u = (x as f32 + 0.5) / w - 0.5; // −0.5 … 0.5
            let v = (y as f32 + 0.5) / h; // 0 top … 1 bottom
            // Silhouette: narrow at the grasp point, widening like hanging cloth, wavy hem.
            let half_width = 0.06 + 0.38 * (v / 0.85).min(1.0).powf(0.7) + 0.02 * (9.0 * v).sin();
            let hem = 0.93 + 0.03 * (11.0 * u).sin();
            if v < 0.04 || v > hem || u.abs() > half_width {
                continue;
            }
            // Folds radiating from the grasp point: deeper and wider further down.
            let s = u / half_width; // −1 … 1 across the garment
            let folds = 0.025 * v * (7.0 * std::f32::consts::PI * s + 3.0 * v).cos()
                + 0.01 * v * (17.0 * s - 5.0 * v).sin();
            // Cloth bulges towards the camera in the middle and recedes at the sides.
            let bulge = -0.05 * (1.0 - s * s) * v.sqrt();
            let tilt = 0.04 * v;
            let d = 1.2 + bulge + tilt + folds + 0.0005 * (rng.next_f32() - 0.5);
            let i = y * width + x;
            mask[i] = 1;
            // A few missing returns on the object (grazing angles).
            depth[i] = if rng.next_f32() < 0.003 { f32::NAN } else { d };
        }
    }
    (depth, mask)
}

/// Piecewise-constant depths with sharp discontinuities: nested rectangles, a disc, a step.
pub fn sharp_edges(width: usize, height: usize) -> Vec<f32> {
    let mut im = vec![0.0f32; width * height];
    for y in 0..height {
        for x in 0..width {
            let (fx, fy) = (x as f32, y as f32);
            let mut v = if x < width / 3 { 0.2 } else { 0.35 };
            if (width / 4..3 * width / 4).contains(&x) && (height / 5..height / 2).contains(&y) {
                v = 0.8;
            }
            let (cx, cy, r) = (
                0.65 * width as f32,
                0.7 * height as f32,
                0.18 * height as f32,
            );
            if (fx - cx).powi(2) + (fy - cy).powi(2) < r * r {
                v = 1.0;
            }
            if fx + 0.5 * fy < 0.3 * width as f32 {
                v = 0.0;
            }
            im[y * width + x] = v;
        }
    }
    im
}

/// Smooth structure plus noise, for odd sizes.
pub fn textured(width: usize, height: usize, seed: u64) -> Vec<f32> {
    let mut rng = Rng::new(seed);
    (0..width * height)
        .map(|i| {
            let (x, y) = ((i % width) as f32, (i / width) as f32);
            let s = 0.5
                + 0.25 * (0.21 * x + 0.05 * y).sin() * (0.13 * y).cos()
                + 0.15 * (0.02 * x * y).sin();
            (s + 0.1 * (rng.next_f32() - 0.5)).clamp(0.0, 1.0)
        })
        .collect()
}
