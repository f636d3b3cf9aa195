//! Sensor models: an ideal depth camera, or the artefacts of a Kinect v1 structured-light sensor.
//!
//! The Kinect v1 triangulates depth from the disparity `d = f·b / z` between its IR camera and
//! its IR projector (baseline `b = 7.5 cm`, projector on the camera's +x side, `f = fx`), with
//! disparities quantised to 1/8 pixel. [`SensorModel::Kinect`] models, in this order, on each
//! pixel of an ideal frame:
//!
//! 1. **Lateral noise at depth edges**: pixels within one pixel of a depth discontinuity or of
//!    the silhouette read their depth from a neighbour displaced by a Gaussian offset of
//!    σ_L = 0.8 px per axis (rounded to whole pixels), so edges jitter. 0.8 px is the constant
//!    term of Nguyen, Izadi, Lovell (2012)'s lateral model; its small angle-dependent term is
//!    omitted.
//! 2. **Missing data**: no return where the projector cannot see the surface (its shadow
//!    beside nearer surfaces, computed per row from the disparity order), on the far side of a
//!    discontinuity with probability 0.5 (the correlation window straddles two depths), at
//!    grazing incidence (probability rising linearly from 0 at 70° to 1 at 85° between the
//!    viewing ray and the surface normal), and outside the working range 0.5–4.5 m.
//!    A discontinuity is a neighbour disparity jump of more than 0.5 px (2.9 cm at 1.5 m).
//! 3. **Axial noise**: σ(z) = 0.0012 + 0.0019 (z − 0.4)² m (Nguyen et al. 2012, fitted on
//!    real, hence quantised, Kinect data). The Gaussian part added to z has variance
//!    σ(z)² − q(z)²/12 with q(z) = z² / (8 f b), so that together with step 4 (which adds the
//!    variance q²/12 of a uniform quantisation error, Sheppard) the total axial standard
//!    deviation is σ(z).
//! 4. **Disparity quantisation**: `z ← f b / (round(8 f b / z) / 8)`.
//!
//! Pixels without depth get mask 0. Each image row draws from its own ChaCha8 stream of the
//! seed, so the result depends only on the seed (not on the thread count).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::camera::Intrinsics;
use crate::error::{Error, Result};
use crate::frame::DepthFrame;

/// How rendered frames are degraded into sensor frames.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum SensorModel {
    /// Frames as rendered.
    #[default]
    Ideal,
    /// Kinect v1 artefacts (see the module documentation).
    Kinect(KinectConfig),
}

/// Constants of the Kinect v1 model; `Default` gives the values documented in the module.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KinectConfig {
    /// Constant term of σ(z), metres (Nguyen et al. 2012: 0.0012).
    pub axial_sigma_a_m: f64,
    /// Quadratic coefficient of σ(z), 1/metre (Nguyen et al. 2012: 0.0019).
    pub axial_sigma_b_per_m: f64,
    /// Depth of minimal noise in σ(z), metres (Nguyen et al. 2012: 0.4).
    pub axial_sigma_z0_m: f64,
    /// IR camera – projector baseline, metres, projector on the camera's +x side (7.5 cm).
    pub baseline_m: f64,
    /// Disparity sub-pixel resolution: disparities are multiples of 1/this pixel (8);
    /// 0 disables quantisation.
    pub disparity_subpixel: u32,
    /// Standard deviation of the lateral displacement of edge pixels, pixels (0.8).
    pub lateral_sigma_px: f64,
    /// Neighbour disparity jump that makes a depth discontinuity, pixels (0.5).
    pub discontinuity_disparity_px: f64,
    /// Probability that a pixel on the far side of a discontinuity has no return (0.5).
    pub discontinuity_dropout: f64,
    /// Remove pixels the projector cannot illuminate (shadows beside nearer surfaces).
    pub projector_shadow: bool,
    /// Incidence angle at which returns start to drop out, degrees (70).
    pub grazing_start_deg: f64,
    /// Incidence angle beyond which there is never a return, degrees (85).
    pub grazing_full_deg: f64,
    /// Nearest depth with a return, metres (0.5).
    pub min_range_m: f64,
    /// Farthest depth with a return, metres (4.5).
    pub max_range_m: f64,
}

impl Default for KinectConfig {
    fn default() -> Self {
        KinectConfig {
            axial_sigma_a_m: 0.0012,
            axial_sigma_b_per_m: 0.0019,
            axial_sigma_z0_m: 0.4,
            baseline_m: 0.075,
            disparity_subpixel: 8,
            lateral_sigma_px: 0.8,
            discontinuity_disparity_px: 0.5,
            discontinuity_dropout: 0.5,
            projector_shadow: true,
            grazing_start_deg: 70.0,
            grazing_full_deg: 85.0,
            min_range_m: 0.5,
            max_range_m: 4.5,
        }
    }
}

impl KinectConfig {
    /// Checks every constant's range.
    pub fn validate(&self) -> Result<()> {
        let nonneg = [
            ("kinect.axial_sigma_a_m", self.axial_sigma_a_m),
            ("kinect.axial_sigma_b_per_m", self.axial_sigma_b_per_m),
            ("kinect.lateral_sigma_px", self.lateral_sigma_px),
            (
                "kinect.discontinuity_disparity_px",
                self.discontinuity_disparity_px,
            ),
            ("kinect.min_range_m", self.min_range_m),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(name, v, "must be finite and ≥ 0"));
            }
        }
        if !self.axial_sigma_z0_m.is_finite() {
            return Err(Error::invalid(
                "kinect.axial_sigma_z0_m",
                self.axial_sigma_z0_m,
                "must be finite",
            ));
        }
        if !(self.baseline_m.is_finite() && self.baseline_m > 0.0) {
            return Err(Error::invalid(
                "kinect.baseline_m",
                self.baseline_m,
                "must be finite and > 0",
            ));
        }
        if !(0.0..=1.0).contains(&self.discontinuity_dropout) {
            return Err(Error::invalid(
                "kinect.discontinuity_dropout",
                self.discontinuity_dropout,
                "must be in [0, 1]",
            ));
        }
        if !(self.grazing_start_deg >= 0.0 && self.grazing_start_deg < self.grazing_full_deg) {
            return Err(Error::invalid(
                "kinect.grazing_start_deg",
                self.grazing_start_deg,
                "must be ≥ 0 and < kinect.grazing_full_deg",
            ));
        }
        if !(self.grazing_full_deg <= 90.0) {
            return Err(Error::invalid(
                "kinect.grazing_full_deg",
                self.grazing_full_deg,
                "must be ≤ 90",
            ));
        }
        if !(self.max_range_m > self.min_range_m && self.max_range_m.is_finite()) {
            return Err(Error::invalid(
                "kinect.max_range_m",
                self.max_range_m,
                "must be finite and > kinect.min_range_m",
            ));
        }
        Ok(())
    }

    /// The total axial standard deviation σ(z) of Nguyen et al., metres.
    pub fn axial_sigma(&self, z: f64) -> f64 {
        let dz = z - self.axial_sigma_z0_m;
        self.axial_sigma_a_m + self.axial_sigma_b_per_m * dz * dz
    }

    /// Depth step of one disparity quantum at depth `z`, metres (0 without quantisation).
    pub fn quantisation_step(&self, z: f64, fx: f64) -> f64 {
        if self.disparity_subpixel == 0 {
            0.0
        } else {
            z * z / (fx * self.baseline_m * self.disparity_subpixel as f64)
        }
    }
}

impl SensorModel {
    /// Degrades `frame` in place, deterministically for a given `seed` (give every frame of a
    /// dataset its own seed, e.g. derived from the shard seed and the view index, or the frames
    /// share their noise).
    pub fn apply(&self, frame: &mut DepthFrame, intr: &Intrinsics, seed: u64) -> Result<()> {
        frame.validate()?;
        intr.validate()?;
        if frame.width != intr.width as usize || frame.height != intr.height as usize {
            return Err(Error::IntrinsicsMismatch {
                frame_width: frame.width,
                frame_height: frame.height,
                width: intr.width,
                height: intr.height,
            });
        }
        match self {
            SensorModel::Ideal => Ok(()),
            SensorModel::Kinect(k) => {
                k.validate()?;
                kinect(k, frame, intr, seed);
                Ok(())
            }
        }
    }
}

const EDGE: u8 = 1;
const FAR_SIDE: u8 = 2;
const SHADOW: u8 = 4;

/// Per-pixel facts about the ideal frame that the noise model needs.
struct Analysis {
    /// `EDGE`: within one pixel of a discontinuity or the silhouette; `FAR_SIDE`: farther than
    /// a neighbour across a discontinuity; `SHADOW`: not lit by the projector.
    flags: Vec<u8>,
    /// Cosine of the angle between the viewing ray and the surface normal, on pixels with a
    /// return (1 when the neighbourhood defines no normal).
    cos_incidence: Vec<f32>,
    /// Rows and columns that can change: the returns' bounding box grown by one pixel.
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
}

impl Analysis {
    #[cfg(test)]
    fn shadow(&self, i: usize) -> bool {
        self.flags[i] & SHADOW != 0
    }
}

fn analyse(k: &KinectConfig, f: &DepthFrame, intr: &Intrinsics) -> Analysis {
    let (w, h) = (f.width, f.height);
    let n = w * h;
    let fb = intr.fx * k.baseline_m;
    // Outside the bounding box of the returns (most of a garment image) nothing can change,
    // so all work below is confined to it.
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (usize::MAX, 0, usize::MAX, 0);
    for (y, row) in f.depth.chunks_exact(w).enumerate() {
        if let Some(first) = row.iter().position(|d| !d.is_nan()) {
            let last = row.iter().rposition(|d| !d.is_nan()).unwrap_or(first);
            x_lo = x_lo.min(first);
            x_hi = x_hi.max(last);
            y_lo = y_lo.min(y);
            y_hi = y;
        }
    }
    let mut a = Analysis {
        flags: vec![0u8; n],
        cos_incidence: vec![0.0f32; n],
        rows: 0..0,
        cols: 0..0,
    };
    if x_lo == usize::MAX {
        return a;
    }
    a.rows = y_lo.saturating_sub(1)..(y_hi + 2).min(h);
    a.cols = x_lo.saturating_sub(1)..(x_hi + 2).min(w);
    let (rows, cols) = (a.rows.clone(), a.cols.clone());
    // Disparity in pixels, NaN where there is no return.
    let disp = |i: usize| fb / f.depth[i] as f64;
    // 3 × 3 "any neighbour has a return" / "all have one", by separable max / min filters.
    let (mut hmax, mut hmin) = (vec![0u8; n], vec![0u8; n]);
    for y in rows.clone() {
        for x in cols.clone() {
            let (x0, x1) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let (mut mx, mut mn) = (0u8, 1u8);
            for d in &f.depth[y * w + x0..=y * w + x1] {
                let v = u8::from(!d.is_nan());
                mx = mx.max(v);
                mn = mn.min(v);
            }
            hmax[y * w + x] = mx;
            hmin[y * w + x] = mn;
        }
    }
    let row_start = rows.start * w;
    let row_end = rows.end * w;
    a.flags[row_start..row_end]
        .par_chunks_mut(w)
        .zip(a.cos_incidence[row_start..row_end].par_chunks_mut(w))
        .enumerate()
        .for_each(|(ry, (flag_row, cos_row))| {
            let y = rows.start + ry;
            let (y0, y1) = (y.saturating_sub(1), (y + 1).min(h - 1));
            for x in cols.clone() {
                let i = y * w + x;
                let (mut any, mut all) = (0u8, 1u8);
                for ny in y0..=y1 {
                    any = any.max(hmax[ny * w + x]);
                    all = all.min(hmin[ny * w + x]);
                }
                if f.depth[i].is_nan() {
                    // Background: an edge only next to the silhouette.
                    flag_row[x] = if any == 0 { 0 } else { EDGE };
                    continue;
                }
                let d = disp(i);
                let mut flags = if all == 0 { EDGE } else { 0 };
                let (x0, x1) = (x.saturating_sub(1), (x + 1).min(w - 1));
                for ny in y0..=y1 {
                    for j in ny * w + x0..=ny * w + x1 {
                        let dn = disp(j);
                        // NaN neighbours fail this test; `all` above accounts for them.
                        if (d - dn).abs() > k.discontinuity_disparity_px {
                            flags |= EDGE;
                            if dn > d {
                                flags |= FAR_SIDE;
                            }
                        }
                    }
                }
                flag_row[x] = flags;
                cos_row[x] =
                    cos_incidence(&disp, f, intr, k.discontinuity_disparity_px, x, y) as f32;
            }
            if k.projector_shadow {
                // Projector on +x: it sees pixel x at column x − d(x). Scanning right to left,
                // a pixel whose projector column lies right of one already seen to its right is
                // hidden from the projector by that nearer surface.
                let mut min_col = f64::INFINITY;
                for x in cols.clone().rev() {
                    if f.depth[y * w + x].is_nan() {
                        continue;
                    }
                    let col = x as f64 - disp(y * w + x);
                    if col > min_col + 1e-9 {
                        flag_row[x] |= SHADOW;
                    }
                    min_col = min_col.min(col);
                }
            }
        });
    a
}

/// |cos| of the angle between the viewing ray and the normal of the surface through the
/// back-projected neighbours (central differences, one-sided next to holes and
/// discontinuities); 1 when the neighbourhood does not define a normal.
fn cos_incidence(
    disp: &dyn Fn(usize) -> f64,
    f: &DepthFrame,
    intr: &Intrinsics,
    jump_px: f64,
    x: usize,
    y: usize,
) -> f64 {
    let (w, h) = (f.width, f.height);
    let di = disp(y * w + x);
    let point = |px: usize, py: usize| {
        let z = f.depth[py * w + px] as f64;
        [
            (px as f64 - intr.cx) / intr.fx * z,
            (py as f64 - intr.cy) / intr.fy * z,
            z,
        ]
    };
    // A neighbour usable for the tangent: has a return on the same surface.
    let pick = |px: usize, py: usize| {
        let dn = disp(py * w + px);
        if !dn.is_nan() && (dn - di).abs() <= jump_px {
            (px, py)
        } else {
            (x, y)
        }
    };
    let l = if x > 0 { pick(x - 1, y) } else { (x, y) };
    let r = if x + 1 < w { pick(x + 1, y) } else { (x, y) };
    let u = if y > 0 { pick(x, y - 1) } else { (x, y) };
    let d = if y + 1 < h { pick(x, y + 1) } else { (x, y) };
    if l == r || u == d {
        return 1.0;
    }
    let (pl, pr, pu, pd) = (
        point(l.0, l.1),
        point(r.0, r.1),
        point(u.0, u.1),
        point(d.0, d.1),
    );
    let tx = [pr[0] - pl[0], pr[1] - pl[1], pr[2] - pl[2]];
    let ty = [pd[0] - pu[0], pd[1] - pu[1], pd[2] - pu[2]];
    let n = [
        tx[1] * ty[2] - tx[2] * ty[1],
        tx[2] * ty[0] - tx[0] * ty[2],
        tx[0] * ty[1] - tx[1] * ty[0],
    ];
    let p = point(x, y);
    let nn = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    let pn = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
    if nn == 0.0 || pn == 0.0 {
        return 1.0;
    }
    ((n[0] * p[0] + n[1] * p[1] + n[2] * p[2]).abs() / (nn * pn).sqrt()).min(1.0)
}

fn kinect(k: &KinectConfig, frame: &mut DepthFrame, intr: &Intrinsics, seed: u64) {
    let a = analyse(k, frame, intr);
    let (w, h) = (frame.width, frame.height);
    let fb = intr.fx * k.baseline_m;
    let s = k.disparity_subpixel as f64;
    let cos_start = k.grazing_start_deg.to_radians().cos();
    let clean_depth = frame.depth.clone();
    let clean_mask = frame.mask.clone();
    frame
        .depth
        .par_chunks_mut(w)
        .zip(frame.mask.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, (depth_row, mask_row))| {
            if !a.rows.contains(&y) {
                return;
            }
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(y as u64);
            for x in a.cols.clone() {
                let i = y * w + x;
                let here = a.flags[i];
                if clean_depth[i].is_nan() && here & EDGE == 0 {
                    continue; // no return, and none nearby to be displaced into this pixel
                }
                let src = if here & EDGE != 0 && k.lateral_sigma_px > 0.0 {
                    let dx: f64 = rng.sample::<f64, _>(StandardNormal) * k.lateral_sigma_px;
                    let dy: f64 = rng.sample::<f64, _>(StandardNormal) * k.lateral_sigma_px;
                    let sx = (x as f64 + dx).round().clamp(0.0, w as f64 - 1.0) as usize;
                    let sy = (y as f64 + dy).round().clamp(0.0, h as f64 - 1.0) as usize;
                    sy * w + sx
                } else {
                    i
                };
                let (flags, cos_incidence) = (a.flags[src], a.cos_incidence[src] as f64);
                let mut z = clean_depth[src] as f64;
                if !z.is_nan() {
                    let grazing = if cos_incidence < cos_start {
                        let deg = cos_incidence.acos().to_degrees();
                        ((deg - k.grazing_start_deg) / (k.grazing_full_deg - k.grazing_start_deg))
                            .clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let dropped = flags & SHADOW != 0
                        || (flags & FAR_SIDE != 0 && rng.random::<f64>() < k.discontinuity_dropout)
                        || (grazing > 0.0 && rng.random::<f64>() < grazing)
                        || z < k.min_range_m
                        || z > k.max_range_m;
                    if dropped {
                        z = f64::NAN;
                    } else {
                        let sigma = k.axial_sigma(z);
                        let q = k.quantisation_step(z, intr.fx);
                        let sigma_gauss = (sigma * sigma - q * q / 12.0).max(0.0).sqrt();
                        z += sigma_gauss * rng.sample::<f64, _>(StandardNormal);
                        if s > 0.0 {
                            let d = (fb / z * s).round() / s;
                            z = if d > 0.0 { fb / d } else { f64::NAN };
                        }
                    }
                }
                depth_row[x] = z as f32;
                mask_row[x] = if z.is_nan() { 0 } else { clean_mask[src] };
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(w: usize, h: usize, z: f32) -> DepthFrame {
        let mut f = DepthFrame::empty(w, h);
        f.depth.iter_mut().for_each(|d| *d = z);
        f.mask.iter_mut().for_each(|m| *m = 255);
        f
    }

    fn intr(w: usize, h: usize) -> Intrinsics {
        Intrinsics {
            width: w as u32,
            height: h as u32,
            cx: (w as f64 - 1.0) / 2.0,
            cy: (h as f64 - 1.0) / 2.0,
            ..Intrinsics::default()
        }
    }

    #[test]
    fn ideal_is_identity_and_kinect_is_seeded() {
        let (w, h) = (64, 48);
        let f0 = plane(w, h, 1.2);
        let mut f = f0.clone();
        SensorModel::Ideal.apply(&mut f, &intr(w, h), 3).unwrap();
        assert_eq!(f, f0);
        let m = SensorModel::Kinect(KinectConfig::default());
        let (mut a, mut b, mut c) = (f0.clone(), f0.clone(), f0.clone());
        m.apply(&mut a, &intr(w, h), 3).unwrap();
        m.apply(&mut b, &intr(w, h), 3).unwrap();
        m.apply(&mut c, &intr(w, h), 4).unwrap();
        let bits = |f: &DepthFrame| f.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
        assert_ne!(bits(&a), bits(&c));
    }

    #[test]
    fn quantised_depths_sit_on_the_disparity_grid() {
        let (w, h) = (32, 24);
        let i = intr(w, h);
        let mut f = plane(w, h, 2.0);
        SensorModel::Kinect(KinectConfig::default())
            .apply(&mut f, &i, 1)
            .unwrap();
        let fb = i.fx * 0.075;
        for &z in &f.depth {
            let d8 = fb / z as f64 * 8.0;
            assert!((d8 - d8.round()).abs() < 1e-3, "{z} gives 8·disparity {d8}");
        }
    }

    #[test]
    fn projector_shadow_left_of_a_near_box() {
        // Background at 2 m, a box at 1.5 m over columns 100..140: the projector (+x side)
        // cannot see a strip left of the box as wide as the disparity difference.
        let (w, h) = (200, 20);
        let i = intr(w, h);
        let mut f = plane(w, h, 2.0);
        for y in 0..h {
            for x in 100..140 {
                f.depth[y * w + x] = 1.5;
            }
        }
        let cfg = KinectConfig {
            lateral_sigma_px: 0.0,
            discontinuity_dropout: 0.0,
            ..KinectConfig::default()
        };
        let a = analyse(&cfg, &f, &i);
        let fb = i.fx * 0.075;
        let width = fb * (1.0 / 1.5 - 1.0 / 2.0); // 6.56 px
        let row = 10 * w;
        let shadowed: Vec<usize> = (0..w).filter(|&x| a.shadow(row + x)).collect();
        assert_eq!(shadowed.len(), width.floor() as usize, "{shadowed:?}");
        assert!(
            shadowed.iter().all(|&x| (93..100).contains(&x)),
            "{shadowed:?}"
        );
        SensorModel::Kinect(cfg).apply(&mut f, &i, 0).unwrap();
        assert!(f.depth[row + 99].is_nan() && f.depth[row + 94].is_nan());
        assert!(!f.depth[row + 140].is_nan() && !f.depth[row + 90].is_nan());
        assert_eq!(f.mask[row + 99], 0);
    }

    #[test]
    fn bad_frames_and_configs_are_rejected() {
        let m = SensorModel::Kinect(KinectConfig::default());
        let mut f = plane(8, 8, 1.0);
        let e = m.apply(&mut f, &intr(8, 9), 0).unwrap_err();
        assert!(matches!(e, Error::IntrinsicsMismatch { .. }), "{e}");
        f.mask.pop();
        assert!(matches!(
            m.apply(&mut f, &intr(8, 8), 0),
            Err(Error::FrameSize { .. })
        ));
        let bad = SensorModel::Kinect(KinectConfig {
            baseline_m: 0.0,
            ..KinectConfig::default()
        });
        let e = bad
            .apply(&mut plane(8, 8, 1.0), &intr(8, 8), 0)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "kinect.baseline_m = 0 must be finite and > 0"
        );
    }
}
