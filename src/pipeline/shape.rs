//! # shape — where a regrasp target hangs: training drapes registered against the frame
//!
//! A robot that holds a garment at one point regrasps it at another: a label the user names
//! (the left hip, a sleeve's cuff) or any point of the flat garment. The point estimator says
//! where the garment is held; this module says where, in the observed frame, the target is.
//!
//! **The hanging shape.** For each category and each grasp site `s` of the point estimator
//! ([`super::point`]), training keeps one drape held near `s`: the training shard whose grasp
//! point, carried to the model's garment, lies nearest the site. Of its rest mesh (the shard's
//! `drape.ply`: metres, world frame, z up, the hold at the origin) it keeps a farthest-point
//! sample `P` of at most [`SHAPE_POINTS`] vertices, each with its place `F` on the model's flat
//! garment (the instance's flat point carried by the flat extents' correspondence,
//! [`crate::dataset::surface::Extent::map_to`]).
//!
//! **Registration.** The observed garment is the frame's mask back-projected, `O` (camera
//! frame). Gravity `d` is known in the camera frame (from TF, else the optical frame's +y, a
//! camera held about level), so a shape point `p` lands at
//!
//! ```text
//!   c(p) = t + σ · R(θ, m) · p,     R(θ, m) = [e₁ e₂ u] · Rz(θ) · diag(m, 1, 1)
//! ```
//!
//! with `u = −d`, `e₁` the camera's x axis made horizontal, `e₂ = u × e₁`; `θ` the yaw about
//! the vertical, `m = ±1` the mirror (a grasp at the site's mirror image hangs as the mirror of
//! the shape); `σ` the ratio of the observed and the shape's vertical extents (clamped to
//! [`SCALE_RANGE`]: sizes differ). For each `(θ, m)` on a [`COARSE_STEP_DEG`] grid, then on a
//! [`FINE_STEP_DEG`] grid about the best, the translation is the gripper's position when the
//! frame gives it (the shape's origin is the hold). Without it, it starts at the difference of the
//! observed centroid and the centroid of the shape's points a camera would see (one view sees
//! one side: the whole shape's centroid can lie a garment's half-width behind it), and at the
//! plain centroids' difference; from each it takes the steps of [`ICP_TRUNCATION_M`] of translation-only ICP (the
//! nearest shape point of each observed point; pairs farther than the step's truncation, a
//! shrinking one, left out), and keeps the start of least cost. The cost is
//!
//! ```text
//!   E = mean_o min(‖o − c(P)‖, τ) + τ · (share of c(P) that fall off the mask or lie more
//!       than SLACK in front of the observed surface)
//! ```
//!
//! — the first term asks the shape to cover what was seen, the second that it hides nothing
//! behind what was seen and claims no pixel the camera saw empty.
//!
//! **The target.** Each symmetric image of the target's flat point (the garment's symmetries,
//! [`crate::dataset::surface::Extent::image_points`]) takes the inverse-distance mean of its
//! [`TARGET_NEIGHBOURS`] nearest shape points on the same layer, and lands at `c` of it. An image
//! whose pixel is on the mask and whose depth is within [`SLACK_M`] of the observed depth there
//! is *visible*: its answer is the observed surface point at that pixel. The answer is the
//! visible image nearest the camera, else the nearest hidden one (its predicted point).

use super::Result;
use super::camera::Pinhole;
use super::input::DepthImage;
use super::locate::{Located, mask_points};
use crate::dataset::surface::{Extent, Layer};
use crate::error::Error;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Most points a hanging shape keeps: enough that neighbouring points of a garment lie a few
/// centimetres apart, few enough that registering one frame takes milliseconds.
pub const SHAPE_POINTS: usize = 400;
/// Most observed points registration uses (a stride through the mask's points).
pub const OBSERVED_POINTS: usize = 300;
/// The truncation τ of the cost and the ICP pairs, metres.
pub const TRUNCATE_M: f64 = 0.10;
/// How far a shape point may lie in front of the observed surface before it counts as a
/// contradiction, and how far a target from it before it counts as hidden, metres (the
/// garment's thickness, a sensor's noise and the shape's mismatch).
pub const SLACK_M: f64 = 0.04;
/// Yaw grid of the first pass and of the refinement about its best, degrees.
pub const COARSE_STEP_DEG: f64 = 10.0;
pub const FINE_STEP_DEG: f64 = 2.0;
/// Translation-only ICP per candidate rotation: each step's truncation, metres.
pub const ICP_TRUNCATION_M: [f64; 6] = [0.3, 0.2, 0.15, 0.1, 0.1, 0.1];
/// The cell of the visibility test, pixels: about the shape points' spacing on the image.
pub const VISIBILITY_CELL_PX: f64 = 6.0;
/// Bounds of the scale between the observed garment and the training drape.
pub const SCALE_RANGE: (f64, f64) = (0.75, 1.33);
/// Shape points whose mean places a target.
pub const TARGET_NEIGHBOURS: usize = 4;

/// One training drape's hanging shape (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HangingShape {
    /// Rest positions, metres, world frame (z up, the hold at the origin).
    pub points: Vec<[f32; 3]>,
    /// The same points on the model's flat garment, metres.
    pub flat: Vec<[f32; 3]>,
    /// The whole drape's vertical extent, metres (the scale's reference: a sample can miss
    /// the lowest vertex).
    pub height_m: f32,
    /// The training shard it was taken from.
    pub shard: String,
}

/// The hanging shapes of a model: per category, per grasp site (`site − 1`); `None` where no
/// training drape was held nearest that site.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Shapes {
    pub categories: Vec<Vec<Option<HangingShape>>>,
}

/// Farthest-point sample of `k` of `points` (indices), starting at the first: deterministic,
/// and spread evenly over the cloth where a stride would follow the mesh's numbering.
pub fn farthest_points(points: &[[f64; 3]], k: usize) -> Vec<usize> {
    if points.is_empty() || k == 0 {
        return Vec::new();
    }
    let mut chosen = vec![0usize];
    let mut near: Vec<f64> = points.iter().map(|p| dist2(*p, points[0])).collect();
    while chosen.len() < k.min(points.len()) {
        let (i, &d) = near
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))
            .unwrap_or((0, &0.0));
        if d <= 0.0 {
            break;
        }
        chosen.push(i);
        for (n, p) in near.iter_mut().zip(points) {
            *n = n.min(dist2(*p, points[i]));
        }
    }
    chosen
}

impl HangingShape {
    /// The shape of a drape: `rest[v]` the world position of vertex `v`, `flat[v]` its place
    /// on the model's flat garment.
    pub fn of(rest: &[[f32; 3]], flat: &[[f64; 3]], shard: String) -> Result<Self> {
        if rest.len() != flat.len() || rest.is_empty() {
            return Err(Error::invalid(
                "hanging shape",
                format!("{} rest positions, {} flat points", rest.len(), flat.len()),
                "one flat point per rest position, at least one",
            ));
        }
        let keep = farthest_points(flat, SHAPE_POINTS);
        let (lo, hi) = rest
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), p| {
                (l.min(p[2]), h.max(p[2]))
            });
        Ok(HangingShape {
            height_m: hi - lo,
            points: keep.iter().map(|&i| rest[i]).collect(),
            flat: keep.iter().map(|&i| flat[i].map(|c| c as f32)).collect(),
            shard,
        })
    }

    fn point(&self, i: usize) -> [f64; 3] {
        self.points[i].map(|c| c as f64)
    }

    /// Where flat point `q` hangs (world frame): the inverse-distance mean of its nearest
    /// shape points on its layer (module docs).
    pub fn hanging_at(&self, q: [f64; 3], extent: &Extent) -> Option<[f64; 3]> {
        let layer = extent.layer(q);
        let mut near: Vec<(f64, usize)> = (0..self.flat.len())
            .filter(|&i| {
                let l = extent.layer(self.flat[i].map(|c| c as f64));
                layer == Layer::Seam || l == Layer::Seam || l == layer
            })
            .map(|i| (dist2(self.flat[i].map(|c| c as f64), q), i))
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        near.truncate(TARGET_NEIGHBOURS);
        if near.is_empty() {
            return None;
        }
        let (mut sum, mut wsum) = ([0.0; 3], 0.0);
        for (d2, i) in near {
            let w = 1.0 / (d2 + 1e-6);
            let p = self.point(i);
            for k in 0..3 {
                sum[k] += w * p[k];
            }
            wsum += w;
        }
        Some(sum.map(|s| s / wsum))
    }
}

impl Shapes {
    /// The shape for site `site` (1-based) of `category`, or the nearest site's that has one
    /// (`sites`: the category's site flat points).
    pub fn nearest(&self, category: u32, site: u32, sites: &[[f64; 3]]) -> Option<&HangingShape> {
        let shapes = self.categories.get(category as usize)?;
        let at = sites.get((site as usize).checked_sub(1)?)?;
        (0..shapes.len().min(sites.len()))
            .filter(|&i| shapes[i].is_some())
            .min_by(|&a, &b| {
                dist2(sites[a], *at)
                    .total_cmp(&dist2(sites[b], *at))
                    .then(a.cmp(&b))
            })
            .and_then(|i| shapes[i].as_ref())
    }

    /// Checks the tables agree with the point estimator's (a model file's claim).
    pub fn check(&self, sites_per_category: &[usize]) -> Result<()> {
        if self.categories.is_empty() {
            return Ok(());
        }
        let bad = |what: String| Error::invalid("hanging shapes", what, "consistent shape tables");
        if self.categories.len() != sites_per_category.len() {
            return Err(bad(format!(
                "{} categories for {} in the point estimator",
                self.categories.len(),
                sites_per_category.len()
            )));
        }
        for (c, (shapes, &n)) in self.categories.iter().zip(sites_per_category).enumerate() {
            if shapes.len() != n {
                return Err(bad(format!(
                    "category {c}: {} shapes for {n} sites",
                    shapes.len()
                )));
            }
            for s in shapes.iter().flatten() {
                let ok = !s.points.is_empty()
                    && s.points.len() == s.flat.len()
                    && s.points.len() <= SHAPE_POINTS
                    && s.points
                        .iter()
                        .chain(&s.flat)
                        .flatten()
                        .all(|c| c.is_finite())
                    && s.height_m.is_finite()
                    && s.height_m >= 0.0;
                if !ok {
                    return Err(bad(format!(
                        "category {c}: a shape of {} points",
                        s.points.len()
                    )));
                }
            }
        }
        Ok(())
    }
}

/// A camera-frame or world point.
type V3 = Vector3<f64>;

fn v3(a: [f64; 3]) -> V3 {
    V3::from(a)
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (v3(a) - v3(b)).norm_squared()
}

/// A registration of a hanging shape against a frame (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Registration {
    pub yaw_deg: f64,
    pub mirrored: bool,
    pub scale: f64,
    /// Camera-frame rotation times scale: `c(p) = translation + linear · p`.
    pub linear: Matrix3<f64>,
    pub translation: V3,
    /// The cost `E` at the answer, metres.
    pub cost: f64,
    /// Mean truncated distance of the observed points to the registered shape, metres.
    pub fit_m: f64,
}

impl Registration {
    /// Where the registration puts shape point `p` (world frame), camera frame.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        (self.translation + self.linear * v3(p)).into()
    }
}

/// What registration sees of a frame: its camera, depth, mask and observed points.
pub struct Observed<'a> {
    pub camera: Pinhole,
    pub width: usize,
    pub height: usize,
    pub depth: &'a [f32],
    pub mask: &'a [u8],
    /// Camera-frame points of the mask (at most [`OBSERVED_POINTS`]).
    pub points: Vec<V3>,
    /// Gravity in the camera frame, unit.
    pub down: V3,
    /// Where the gripper holds the garment (camera frame), when the frame says.
    pub hold: Option<V3>,
}

impl<'a> Observed<'a> {
    /// The frame `f` with its garment mask; `None` when the mask has no valid depth.
    pub fn of(f: &'a DepthImage, mask: &'a [u8]) -> Option<Self> {
        let all = mask_points(f, mask);
        if all.is_empty() {
            return None;
        }
        let stride = all.len().div_ceil(OBSERVED_POINTS).max(1);
        let down =
            f.tf.as_ref()
                .and_then(|t| v3(t.down).try_normalize(1e-9))
                .unwrap_or(V3::y());
        Some(Observed {
            camera: f.pinhole().0,
            width: f.width,
            height: f.height,
            depth: &f.depth,
            mask,
            points: all.into_iter().step_by(stride).map(v3).collect(),
            down,
            hold: f.gripper.map(v3),
        })
    }

    /// The observed surface point at the pixel `c` projects to, when that pixel is on the
    /// mask.
    fn surface_point(&self, c: &V3) -> Option<V3> {
        let [u, v] = self.camera.project((*c).into())?;
        let z = self.surface_depth(c)?;
        Some(v3(self.camera.back_project(u.round(), v.round(), z)))
    }

    /// The observed depth at the pixel `c` projects to, when that pixel is on the mask.
    fn surface_depth(&self, c: &V3) -> Option<f64> {
        let [u, v] = self.camera.project((*c).into())?;
        let (u, v) = (u.round(), v.round());
        if u < 0.0 || v < 0.0 || u >= self.width as f64 || v >= self.height as f64 {
            return None;
        }
        let i = v as usize * self.width + u as usize;
        let z = self.depth[i];
        (self.mask[i] != 0 && z.is_finite() && z > 0.0).then_some(z as f64)
    }

    /// The horizontal basis `[e₁ e₂ u]` of the module docs, as columns.
    fn basis(&self) -> Matrix3<f64> {
        let u = -self.down;
        let horizontal = |a: V3| (a - a.dot(&u) * u).try_normalize(1e-9);
        let e1 = horizontal(V3::x())
            .or_else(|| horizontal(V3::z()))
            .unwrap_or(V3::x());
        Matrix3::from_columns(&[e1, u.cross(&e1), u])
    }
}

/// The points of `c` (camera frame) a camera would see: per cell of [`VISIBILITY_CELL_PX`]
/// pixels, those within [`SLACK_M`] of the cell's nearest.
fn visible(obs: &Observed<'_>, c: &[V3]) -> Vec<V3> {
    let cell = |p: &V3| {
        let [u, v] = obs.camera.project((*p).into())?;
        let (cu, cv) = (u / VISIBILITY_CELL_PX, v / VISIBILITY_CELL_PX);
        (cu.abs() < 1e6 && cv.abs() < 1e6).then(|| (cu.floor() as i64, cv.floor() as i64))
    };
    let mut nearest = std::collections::HashMap::new();
    for p in c {
        if let Some(k) = cell(p) {
            let z = nearest.entry(k).or_insert(f64::INFINITY);
            *z = p.z.min(*z);
        }
    }
    let out: Vec<V3> = c
        .iter()
        .filter(|p| {
            cell(p)
                .and_then(|k| nearest.get(&k))
                .is_some_and(|z| p.z <= z + SLACK_M)
        })
        .copied()
        .collect();
    if out.is_empty() { c.to_vec() } else { out }
}

/// The camera-frame linear map `σ · [e₁ e₂ u] · Rz(θ) · diag(m, 1, 1)` (module docs).
fn linear(basis: &Matrix3<f64>, theta: f64, mirrored: bool, s: f64) -> Matrix3<f64> {
    let m = if mirrored { -1.0 } else { 1.0 };
    let rz = nalgebra::Rotation3::from_axis_angle(&V3::z_axis(), theta);
    basis * rz.matrix() * Matrix3::from_diagonal(&V3::new(m, 1.0, 1.0)) * s
}

fn nearest_dist2(o: &V3, c: &[V3]) -> (f64, usize) {
    let mut best = (f64::INFINITY, 0);
    for (j, p) in c.iter().enumerate() {
        let d = (o - p).norm_squared();
        if d < best.0 {
            best = (d, j);
        }
    }
    best
}

fn mean(v: &[V3]) -> V3 {
    v.iter().sum::<V3>() / v.len().max(1) as f64
}

/// The scale σ: the observed garment's vertical extent over the shape's, clamped.
fn scale_of(obs: &Observed<'_>, shape: &HangingShape) -> f64 {
    let up = -obs.down;
    let (lo, hi) = obs
        .points
        .iter()
        .map(|p| p.dot(&up))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
            (l.min(x), h.max(x))
        });
    let (seen, held) = (hi - lo, shape.height_m as f64);
    if held > 1e-6 && seen.is_finite() {
        (seen / held).clamp(SCALE_RANGE.0, SCALE_RANGE.1)
    } else {
        1.0
    }
}

/// Mean of `to[nearest] − from` over the pairs nearer than `tau` (`None`: no pair).
fn mean_shift(from: &[V3], to: &[V3], tau: f64) -> Option<V3> {
    let pulls: Vec<V3> = from
        .iter()
        .filter_map(|o| {
            let (d2, j) = nearest_dist2(o, to);
            (d2 < tau * tau).then(|| to[j] - o)
        })
        .collect();
    (!pulls.is_empty()).then(|| mean(&pulls))
}

/// Mean of `o − c` over the points `c` whose pixel shows the garment at `o`, nearer than
/// `tau`: the depth image's own correspondence (`None`: no pair).
fn projective_shift(obs: &Observed<'_>, c: &[V3], tau: f64) -> Option<V3> {
    let pulls: Vec<V3> = c
        .iter()
        .filter_map(|p| {
            let o = obs.surface_point(p)?;
            ((o - p).norm_squared() < tau * tau).then(|| o - p)
        })
        .collect();
    (!pulls.is_empty()).then(|| mean(&pulls))
}

/// Translation-only ICP of the rotated shape `moved` from `t` ([`ICP_TRUNCATION_M`]): each
/// step averages the pull of the observed points on their nearest shape points and that of
/// the observed surface on the shape's visible points at their pixels (the nearest-point pull
/// alone lets a shape seen edge-on slide in depth).
fn icp(obs: &Observed<'_>, moved: &[V3], mut t: V3) -> V3 {
    for tau in ICP_TRUNCATION_M {
        let c: Vec<V3> = moved.iter().map(|p| p + t).collect();
        let fwd = mean_shift(&obs.points, &c, tau).map(|s| -s);
        let rev = projective_shift(obs, &visible(obs, &c), tau);
        let step = match (fwd, rev) {
            (Some(a), Some(b)) => (a + b) / 2.0,
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => break,
        };
        t += step;
    }
    t
}

/// The cost `E` and the fit term of the shape placed at `c` (module docs).
fn cost_of(obs: &Observed<'_>, c: &[V3]) -> (f64, f64) {
    let fit = obs
        .points
        .iter()
        .map(|o| nearest_dist2(o, c).0.sqrt().min(TRUNCATE_M))
        .sum::<f64>()
        / obs.points.len().max(1) as f64;
    let contradicted = c
        .iter()
        .filter(|p| match obs.surface_depth(p) {
            None => true,
            Some(z) => p.z < z - SLACK_M,
        })
        .count();
    (
        fit + TRUNCATE_M * contradicted as f64 / c.len().max(1) as f64,
        fit,
    )
}

/// The registration at one rotation: the translation by ICP from each start (module docs),
/// the best one's cost.
fn fit_at(obs: &Observed<'_>, shape: &HangingShape, lin: &Matrix3<f64>) -> (f64, f64, V3) {
    let moved: Vec<V3> = (0..shape.points.len())
        .map(|i| lin * v3(shape.point(i)))
        .collect();
    let observed = mean(&obs.points);
    let centroids = observed - mean(&moved);
    let placed: Vec<V3> = moved.iter().map(|p| p + centroids).collect();
    let seen = centroids + observed - mean(&visible(obs, &placed));
    // The given hold is the shape's origin: the translation, not a start.
    let translations: Vec<V3> = match obs.hold {
        Some(h) => vec![h],
        None => vec![icp(obs, &moved, seen), icp(obs, &moved, centroids)],
    };
    let mut best = (f64::INFINITY, f64::INFINITY, centroids);
    for t in translations {
        let c: Vec<V3> = moved.iter().map(|p| p + t).collect();
        let (cost, fit) = cost_of(obs, &c);
        if cost < best.0 {
            best = (cost, fit, t);
        }
    }
    best
}

/// Registers `shape` against the observed frame (module docs).
pub fn register(obs: &Observed<'_>, shape: &HangingShape) -> Registration {
    let b = obs.basis();
    let s = scale_of(obs, shape);
    let at = |deg: f64, mirrored: bool| {
        let lin = linear(&b, deg.to_radians(), mirrored, s);
        let (cost, fit, t) = fit_at(obs, shape, &lin);
        Registration {
            yaw_deg: deg.rem_euclid(360.0),
            mirrored,
            scale: s,
            linear: lin,
            translation: t,
            cost,
            fit_m: fit,
        }
    };
    let better = |a: Registration, b: Registration| if b.cost < a.cost { b } else { a };
    let coarse = (360.0 / COARSE_STEP_DEG).round() as usize;
    let mut best = at(0.0, false);
    for mirrored in [false, true] {
        for i in 0..coarse {
            if i > 0 || mirrored {
                best = better(best, at(i as f64 * COARSE_STEP_DEG, mirrored));
            }
        }
    }
    let (yaw, mirrored) = (best.yaw_deg, best.mirrored);
    let half = (COARSE_STEP_DEG / FINE_STEP_DEG).round() as i32;
    for j in (-half..=half).filter(|&j| j != 0) {
        best = better(best, at(yaw + j as f64 * FINE_STEP_DEG, mirrored));
    }
    best
}

/// What a regrasp target names: a grasp point label of the recognised garment, or a point of
/// its flat garment.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum TargetSpec {
    Label(u32),
    Flat([f64; 3]),
}

impl TargetSpec {
    /// `label:N`, or `X,Y` / `X,Y,front|back` (metres on the model's flat garment; front by
    /// default).
    pub fn parse(s: &str) -> Result<Self> {
        let bad = || {
            Error::invalid(
                "regrasp target",
                s,
                "label:N (a grasp point label) or X,Y[,front|back] (metres on the model's flat garment)",
            )
        };
        if let Some(n) = s.strip_prefix("label:") {
            let n: u32 = n.trim().parse().map_err(|_| bad())?;
            if n == 0 || n > crate::limits::MAX_LABEL {
                return Err(bad());
            }
            return Ok(TargetSpec::Label(n));
        }
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let num = |t: &str| {
            t.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && v.abs() <= 10.0)
        };
        let (x, y) = match parts.as_slice() {
            [x, y] | [x, y, _] => (num(x).ok_or_else(bad)?, num(y).ok_or_else(bad)?),
            _ => return Err(bad()),
        };
        let z = match parts.get(2) {
            None | Some(&"front") => 1.0,
            Some(&"back") => -1.0,
            Some(_) => return Err(bad()),
        };
        Ok(TargetSpec::Flat([x, y, z]))
    }

    /// In words, for the answer.
    pub fn describe(&self) -> String {
        match self {
            TargetSpec::Label(n) => format!("label {n}"),
            TargetSpec::Flat(p) => format!(
                "flat point ({:.3}, {:.3}) m, {} layer",
                p[0],
                p[1],
                if p[2] < 0.0 { "back" } else { "front" }
            ),
        }
    }
}

/// One symmetric image of the target in the frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TargetImage {
    /// The image on the model's flat garment, metres.
    pub flat_xyz: [f64; 3],
    /// Its pixel, when in front of the camera.
    pub pixel: Option<[f64; 2]>,
    /// Where the registered shape puts it, camera frame, metres.
    pub predicted_xyz: [f64; 3],
    /// On the observed surface (not hidden behind the garment).
    pub visible: bool,
}

/// The regrasp target located in the frame (module docs).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RegraspTarget {
    /// What was asked for, in words.
    pub target: String,
    /// The chosen image's flat point (model frame) and its place in the frame.
    pub flat_xyz: [f64; 3],
    pub located: Located,
    /// Whether the chosen image is on the observed surface (else hidden: its predicted point).
    pub visible: bool,
    /// Every symmetric image (the chosen one among them).
    pub images: Vec<TargetImage>,
    /// The registration: yaw about the vertical, mirrored, scale, the mean truncated
    /// distance of the observed points to the shape (cm).
    pub yaw_deg: f64,
    pub mirrored: bool,
    pub scale: f64,
    pub fit_cm: f64,
    /// The training shard whose hanging shape was registered.
    pub shape: String,
}

/// Locates the target's images `flats` (model frame) in the frame through `reg`.
pub fn locate_images(
    obs: &Observed<'_>,
    shape: &HangingShape,
    reg: &Registration,
    extent: &Extent,
    flats: &[[f64; 3]],
) -> Vec<TargetImage> {
    flats
        .iter()
        .filter_map(|&q| {
            let c = reg.apply(shape.hanging_at(q, extent)?);
            let pixel = obs.camera.project(c);
            let visible = obs
                .surface_depth(&v3(c))
                .is_some_and(|z| (c[2] - z).abs() <= SLACK_M);
            Some(TargetImage {
                flat_xyz: q,
                pixel,
                predicted_xyz: c,
                visible,
            })
        })
        .collect()
}

/// The image a robot would regrasp: the visible one nearest the camera, else the nearest.
pub fn choose(images: &[TargetImage]) -> Option<usize> {
    (0..images.len()).min_by(|&a, &b| {
        let (ia, ib) = (&images[a], &images[b]);
        ib.visible
            .cmp(&ia.visible)
            .then(ia.predicted_xyz[2].total_cmp(&ib.predicted_xyz[2]))
            .then(a.cmp(&b))
    })
}

/// The chosen image's point: the observed surface at its pixel when visible, else its
/// predicted point.
pub fn image_point(obs: &Observed<'_>, image: &TargetImage) -> [f64; 3] {
    match (image.visible, image.pixel) {
        (true, Some([u, v])) => {
            let (u, v) = (u.round(), v.round());
            let z = obs.depth[v as usize * obs.width + u as usize] as f64;
            obs.camera.back_project(u, v, z)
        }
        _ => image.predicted_xyz,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hanging "garment": a sheet 0.5 m wide and 0.8 m long below the hold, bent into a
    /// shallow arc in depth, two layers 1 cm apart, with a sleeve-like flap on one side so that
    /// its yaw and mirror are identifiable.
    fn sheet() -> (Vec<[f32; 3]>, Vec<[f64; 3]>) {
        let (mut rest, mut flat) = (Vec::new(), Vec::new());
        for layer in [1.0f64, -1.0] {
            for i in 0..=40 {
                for j in 0..=64 {
                    let (x, y) = (-0.25 + 0.0125 * i as f64, 0.8 - 0.0125 * j as f64);
                    let bend = 0.15 * (x / 0.25).powi(2);
                    flat.push([x, y, 0.005 * layer]);
                    rest.push([x as f32, (bend + 0.005 * layer) as f32, (y - 0.8) as f32]);
                }
            }
            for i in 0..=16 {
                for j in 0..=16 {
                    let (x, y) = (0.25 + 0.0125 * i as f64, 0.8 - 0.0125 * j as f64);
                    flat.push([x, y, 0.005 * layer]);
                    let k = i as f64 * 0.0125;
                    rest.push([
                        0.25 + 0.7 * k as f32,
                        (0.15 + 0.7 * k + 0.005 * layer) as f32,
                        (y - 0.8) as f32,
                    ]);
                }
            }
        }
        (rest, flat)
    }

    fn extent() -> Extent {
        Extent {
            category: cloth_sim::Category::Sweater,
            half_width: 0.45,
            y_range: (0.0, 0.8),
            half_gap: 0.005,
        }
    }

    /// Renders points (world) seen by a level camera 1.4 m away after `yaw` into a depth map
    /// (a point splat z-buffer) and its mask.
    /// World point `p` turned by `yaw` about the vertical and seen by a level camera at
    /// `t`: the camera's x is the world's x, its y the world's −z (down), its z the world's y.
    fn seen(p: [f64; 3], yaw: f64, t: [f64; 3]) -> [f64; 3] {
        let (sn, cs) = yaw.sin_cos();
        let (x, y) = (cs * p[0] - sn * p[1], sn * p[0] + cs * p[1]);
        [t[0] + x, t[1] - p[2], t[2] + y]
    }

    fn observe(rest: &[[f32; 3]], yaw: f64) -> (DepthImage, Vec<u8>, [f64; 3]) {
        let (w, h) = (320usize, 240usize);
        let cam = Pinhole {
            fx: 260.0,
            fy: 260.0,
            cx: 159.5,
            cy: 119.5,
        };
        let t = [0.0, -0.4, 1.4];
        let mut depth = vec![f32::NAN; w * h];
        for p in rest {
            let c = seen(p.map(|c| c as f64), yaw, t);
            let Some([u, v]) = cam.project(c) else {
                continue;
            };
            for du in -1i32..=1 {
                for dv in -1i32..=1 {
                    let (x, y) = (u.round() as i32 + du, v.round() as i32 + dv);
                    if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
                        let i = y as usize * w + x as usize;
                        if !(depth[i] <= c[2] as f32) {
                            depth[i] = c[2] as f32;
                        }
                    }
                }
            }
        }
        let mask: Vec<u8> = depth
            .iter()
            .map(|d| if d.is_finite() { 255 } else { 0 })
            .collect();
        let mut f = DepthImage::new(w, h, depth, "synthetic");
        f.camera = Some(super::super::input::FrameCamera {
            pinhole: cam,
            source: "test".into(),
        });
        (f, mask, t)
    }

    #[test]
    fn a_turned_shape_registers_at_its_yaw_and_places_its_targets() {
        let (rest, flat) = sheet();
        let shape = HangingShape::of(&rest, &flat, "sheet".into()).unwrap();
        assert_eq!(shape.points.len(), SHAPE_POINTS);
        let ext = extent();
        // With the gripper's position every yaw; without it the translation is found by ICP,
        // which a thin sheet seen obliquely (73°, 311°) leaves free to slide in depth: front
        // and back views only.
        let cases = [
            (0.0f64, true),
            (73.0, true),
            (200.0, true),
            (311.0, true),
            (0.0, false),
            (200.0, false),
        ];
        for (yaw_deg, held) in cases {
            let (mut f, mask, t) = observe(&rest, yaw_deg.to_radians());
            if held {
                f.gripper = Some(t);
            }
            let obs = Observed::of(&f, &mask).unwrap();
            let reg = register(&obs, &shape);
            let err = (reg.yaw_deg - yaw_deg + 540.0).rem_euclid(360.0) - 180.0;
            assert!(
                !reg.mirrored && err.abs() <= 6.0,
                "yaw {yaw_deg}, held {held}: {reg:?}"
            );
            assert!(
                reg.fit_m < 0.035,
                "yaw {yaw_deg}, held {held}: fit {} m",
                reg.fit_m
            );
            // The flap's tip, a point near the hem's corner and one of the back layer land where
            // the shape put them.
            for q in [[0.45, 0.8, 0.005], [-0.2, 0.1, 0.005], [0.0, 0.4, -0.005]] {
                let i = flat.iter().position(|p| dist2(*p, q) < 1e-12).unwrap();
                let truth = seen(rest[i].map(|c| c as f64), yaw_deg.to_radians(), t);
                let got = &locate_images(&obs, &shape, &reg, &ext, &[q])[0];
                let e = dist2(got.predicted_xyz, truth).sqrt();
                assert!(
                    e < 0.06,
                    "yaw {yaw_deg}, held {held}, {q:?}: {e} m off ({reg:?})"
                );
            }
        }
    }

    #[test]
    fn shape_tables_are_checked_against_the_sites_and_the_nearest_stands_in() {
        let (rest, flat) = sheet();
        let shape = HangingShape::of(&rest, &flat, "a".into()).unwrap();
        let shapes = Shapes {
            categories: vec![vec![None, Some(shape.clone()), None]],
        };
        shapes.check(&[3]).unwrap();
        assert!(Shapes::default().check(&[3, 4]).is_ok());
        for (bad, sites) in [(shapes.clone(), vec![3, 1]), (shapes.clone(), vec![2])] {
            assert!(
                bad.check(&sites)
                    .unwrap_err()
                    .to_string()
                    .contains("hanging shapes")
            );
        }
        let mut nan = shapes.clone();
        nan.categories[0][1].as_mut().unwrap().points[0][0] = f32::NAN;
        assert!(nan.check(&[3]).is_err());
        // Site 3 has no shape: site 2's, the nearest that has one, stands in.
        let sites = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.3, 0.0, 0.0]];
        assert_eq!(shapes.nearest(0, 3, &sites), Some(&shape));
        assert_eq!(shapes.nearest(1, 1, &sites), None);
        assert!(HangingShape::of(&rest[..3], &flat[..2], "b".into()).is_err());
    }

    #[test]
    fn farthest_points_spread_and_repeat() {
        let pts: Vec<[f64; 3]> = (0..100).map(|i| [i as f64, 0.0, 0.0]).collect();
        let k = farthest_points(&pts, 3);
        assert_eq!(k, vec![0, 99, 49]);
        assert_eq!(farthest_points(&pts, 3), k);
        assert_eq!(farthest_points(&pts[..2], 5).len(), 2);
    }

    #[test]
    fn targets_parse_or_are_refused_with_their_form() {
        assert_eq!(
            TargetSpec::parse("label:15").unwrap(),
            TargetSpec::Label(15)
        );
        assert_eq!(
            TargetSpec::parse("0.1,0.5,back").unwrap(),
            TargetSpec::Flat([0.1, 0.5, -1.0])
        );
        assert_eq!(
            TargetSpec::parse("0.1, 0.5").unwrap(),
            TargetSpec::Flat([0.1, 0.5, 1.0])
        );
        for bad in [
            "label:0", "label:x", "1", "1,2,side", "nan,1", "1,2,3,4", "99,1",
        ] {
            let e = TargetSpec::parse(bad).unwrap_err().to_string();
            assert!(e.contains("label:N"), "{bad}: {e}");
        }
    }

    #[test]
    fn the_chosen_image_is_visible_then_nearest() {
        let img = |z: f64, visible: bool| TargetImage {
            flat_xyz: [0.0; 3],
            pixel: None,
            predicted_xyz: [0.0, 0.0, z],
            visible,
        };
        assert_eq!(
            choose(&[img(1.0, false), img(1.5, true), img(1.4, true)]),
            Some(2)
        );
        assert_eq!(choose(&[img(1.6, false), img(1.5, false)]), Some(1));
        assert_eq!(choose(&[]), None);
    }
}
