//! Segmentation of the hanging garment in a depth frame without an object mask, in a scene with
//! a robot arm, a table, a wall and other objects.
//!
//! 1. **Range.** Valid pixels within `[min_depth_m, max_depth_m]`, back-projected to camera-frame
//!    points with the frame's own intrinsics.
//! 2. **Support planes.** Floors and table tops are found by RANSAC (3-point planes scored on a
//!    subsample, then refit by least squares on every inlier) and removed: a plane is a support
//!    plane when its normal is within `plane_max_tilt_deg` of the "down" direction and its
//!    inliers cover at least `plane_min_area_m2`. Only near-horizontal planes are removed: a
//!    hanging garment is never horizontal, and a vertical wall is kept so that a garment merged
//!    with it is seen for what it is (the model's [`super::range`] check answers "no garment").
//!    "Down" is the image's +y (a camera held about level) unless the caller knows it (a TF tree).
//! 3. **Gripper and arm.** With the gripper's position known (its jaws' centre, where the cloth is
//!    held, in the camera frame), every point higher than `gripper_clearance_m` above it along
//!    "up" is the gripper or the arm that carries it, and is removed: the garment hangs below.
//! 4. **Components.** The remaining pixels are grouped 4-connected, two neighbours joining when
//!    their depths differ by less than `jump_m`; components under `min_fraction` of the image are
//!    noise. With a gripper, the garment grows from the components within `gripper_reach_m`
//!    of it, whatever their size, by what hangs with them (`grow`: a sleeve in front of the body
//!    is a component of its own, a thin part seen edge-on breaks into specks); when that is
//!    smaller than `min_fraction` of the image, nothing hangs there and the frame has no garment.
//!    Without a gripper, the garment is the nearest component by median depth (the garment
//!    hangs in front of the sensor), grown alike from its highest point. The gripper, which
//!    touches the garment, is then part of it: give its position where it is in view. With
//!    `hold_from_frame`, the hold is first looked for in the frame (`hold_in_frame`: the
//!    topmost object that hangs, below the narrow reach of an arm and gripper) and the frame
//!    segmented as if the gripper were there; where that finds nothing, the nearest component.

use super::camera::Pinhole;
use serde::{Deserialize, Serialize};

/// Segmentation parameters (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegmentConfig {
    pub min_depth_m: f32,
    pub max_depth_m: f32,
    pub jump_m: f32,
    pub min_fraction: f64,
    /// Distance of a point from a plane for it to be the plane's, metres.
    #[serde(default = "d_plane_tol")]
    pub plane_tol_m: f64,
    /// Smallest area of a support plane's inliers, m².
    #[serde(default = "d_plane_area")]
    pub plane_min_area_m2: f64,
    /// Largest angle between a support plane's normal and "down", degrees.
    #[serde(default = "d_plane_tilt")]
    pub plane_max_tilt_deg: f64,
    /// RANSAC hypotheses per plane.
    #[serde(default = "d_ransac")]
    pub ransac_iterations: usize,
    /// Height above the gripper's jaws from which points are the gripper and arm, metres.
    #[serde(default = "d_clearance")]
    pub gripper_clearance_m: f64,
    /// Farthest the garment's nearest point may be from the gripper, metres.
    #[serde(default = "d_reach")]
    pub gripper_reach_m: f64,
    /// Without the gripper's position, find where the garment is held in the frame
    /// (the topmost object that hangs, below an arm and gripper: module docs, step 4) before
    /// falling back to the nearest object.
    #[serde(default)]
    pub hold_from_frame: bool,
}

fn d_plane_tol() -> f64 {
    0.012
}
fn d_plane_area() -> f64 {
    0.04
}
fn d_plane_tilt() -> f64 {
    20.0
}
fn d_ransac() -> usize {
    150
}
fn d_clearance() -> f64 {
    0.0
}
fn d_reach() -> f64 {
    0.05
}

impl Default for SegmentConfig {
    fn default() -> Self {
        Self {
            min_depth_m: 0.3,
            max_depth_m: 4.5,
            jump_m: 0.05,
            min_fraction: 0.002,
            plane_tol_m: d_plane_tol(),
            plane_min_area_m2: d_plane_area(),
            plane_max_tilt_deg: d_plane_tilt(),
            ransac_iterations: d_ransac(),
            gripper_clearance_m: d_clearance(),
            gripper_reach_m: d_reach(),
            hold_from_frame: false,
        }
    }
}

/// What is known of the scene besides the frame, in the camera frame (metres).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SceneHint {
    /// Where the gripper holds the cloth (its jaws' centre).
    pub gripper: Option<[f64; 3]>,
    /// The direction of gravity, any length (default: the image's +y).
    pub down: Option<[f64; 3]>,
}

/// The garment's mask (255) in a frame, or why there is none.
pub fn segment_scene(
    width: usize,
    height: usize,
    depth: &[f32],
    camera: &Pinhole,
    hint: &SceneHint,
    cfg: &SegmentConfig,
) -> std::result::Result<Vec<u8>, String> {
    let n = width * height;
    if depth.len() != n {
        return Err(format!(
            "{} depth values for a {width} × {height} image",
            depth.len()
        ));
    }
    let down = unit(hint.down.unwrap_or([0.0, 1.0, 0.0]))
        .ok_or("the direction of gravity is a zero or non-finite vector")?;
    let fr = Frame {
        width,
        height,
        depth,
        camera,
        down,
        cfg,
        min_px: ((cfg.min_fraction * n as f64).ceil() as usize).max(20),
    };
    let mut keep: Vec<bool> = depth
        .iter()
        .map(|d| d.is_finite() && *d >= cfg.min_depth_m && *d <= cfg.max_depth_m)
        .collect();
    let point = |i: usize| fr.point(i);
    remove_support_planes(width, height, &mut keep, &point, depth, camera, down, cfg);
    let members = match hint.gripper {
        Some(g) => held_garment(&fr, keep, g)?,
        None => free_garment(&fr, keep)?,
    };
    let mut mask = vec![0u8; n];
    for &i in &members {
        mask[i] = 255;
    }
    Ok(mask)
}

/// A frame as segmentation sees it, once its range is known.
struct Frame<'a> {
    width: usize,
    height: usize,
    depth: &'a [f32],
    camera: &'a Pinhole,
    /// Gravity, unit.
    down: [f64; 3],
    cfg: &'a SegmentConfig,
    /// Fewest pixels of a component that is not noise.
    min_px: usize,
}

impl Frame<'_> {
    /// Pixel `i` back-projected.
    fn point(&self, i: usize) -> [f64; 3] {
        let w = self.width;
        self.camera
            .back_project((i % w) as f64, (i / w) as f64, self.depth[i] as f64)
    }

    /// The kept pixels' components, and those that are not noise (indices into the first).
    fn components(&self, keep: &[bool]) -> (Vec<Vec<usize>>, Vec<u32>, Vec<usize>) {
        let (all, label) = components(self.width, self.height, self.depth, keep, self.cfg);
        let big = (0..all.len())
            .filter(|&c| all[c].len() >= self.min_px)
            .collect();
        (all, label, big)
    }

    fn nothing_in_range(&self, above_gripper: bool) -> String {
        format!(
            "no object within {}–{} m (after removing floor and table planes{})",
            self.cfg.min_depth_m,
            self.cfg.max_depth_m,
            if above_gripper {
                " and what is above the gripper"
            } else {
                ""
            }
        )
    }
}

/// Step 4 with the gripper at `g` (module docs): what is above it cut away, the garment grown
/// from what hangs within its reach.
fn held_garment(
    fr: &Frame<'_>,
    mut keep: Vec<bool>,
    g: [f64; 3],
) -> std::result::Result<Vec<usize>, String> {
    let (cfg, depth, down) = (fr.cfg, fr.depth, fr.down);
    let along = RayDot::new(fr.camera, fr.width, fr.height, down);
    let g_down = dot(g, down);
    for (i, k) in keep.iter_mut().enumerate() {
        // Height above the jaws: minus the component along "down".
        if *k && -(along.at(i, depth[i]) - g_down) > cfg.gripper_clearance_m {
            *k = false;
        }
    }
    let (all, label, big) = fr.components(&keep);
    if big.is_empty() {
        return Err(fr.nothing_in_range(true));
    }
    // Every part within reach of the gripper seeds the garment, however small: the sensor
    // drops a thin part seen edge-on, and its pieces are specks. Also what hangs straight below
    // it within `HANG_GAP_M`: a garment seen edge-on can be missing from the frame for a
    // stretch under the jaws.
    let near = |c: &Vec<usize>| {
        // Depth first: a point farther in depth than the reach is not near.
        let span = (cfg.gripper_reach_m.max(HANG_GAP_M) + HANG_RADIUS_M) as f32;
        c.iter().any(|&i| {
            if (depth[i] - g[2] as f32).abs() > span {
                return false;
            }
            let d = sub(fr.point(i), g);
            let below = dot(d, down);
            let aside = norm(sub(d, down.map(|x| x * below)));
            norm(d) <= cfg.gripper_reach_m
                || (below > 0.0 && below < HANG_GAP_M && aside < HANG_RADIUS_M)
        })
    };
    let seeds: Vec<usize> = (0..all.len()).filter(|&c| near(&all[c])).collect();
    let point = |i: usize| fr.point(i);
    let m = grow(fr.width, fr.height, depth, &all, &label, &seeds, g, &point);
    if m.len() < fr.min_px {
        let dist = big
            .iter()
            .flat_map(|&c| all[c].iter())
            .map(|&i| norm(sub(fr.point(i), g)))
            .fold(f64::INFINITY, f64::min);
        return Err(format!(
            "nothing hangs from the gripper at ({:.3}, {:.3}, {:.3}) m: {} pixels within {} m of it, and the nearest object is {:.2} m away",
            g[0],
            g[1],
            g[2],
            m.len(),
            cfg.gripper_reach_m,
            dist
        ));
    }
    Ok(m)
}

/// Step 4 without the gripper's position (module docs): the hold found in the frame when the
/// configuration asks, the frame then segmented as if the gripper were there; else the
/// nearest component, grown from its highest point.
fn free_garment(fr: &Frame<'_>, keep: Vec<bool>) -> std::result::Result<Vec<usize>, String> {
    let (all, label, big) = fr.components(&keep);
    if big.is_empty() {
        return Err(fr.nothing_in_range(false));
    }
    let comps: Vec<&Vec<usize>> = big.iter().map(|&c| &all[c]).collect();
    let point = |i: usize| fr.point(i);
    let found = fr
        .cfg
        .hold_from_frame
        .then(|| hold_in_frame(&comps, &point, fr.down));
    if let Some(hold) = found.flatten()
        && let Ok(m) = held_garment(fr, keep, hold)
    {
        return Ok(m);
    }
    let best = nearest_component(&comps, fr.depth);
    // Grown like a held garment's, from its highest point: the parts the sensor cut off it
    // (a sleeve seen edge-on) join it again.
    let down = fr.down;
    let top = comps[best]
        .iter()
        .map(|&i| fr.point(i))
        .max_by(|a, b| (-dot(*a, down)).total_cmp(&-dot(*b, down)))
        .expect("components are not empty");
    Ok(grow(
        fr.width,
        fr.height,
        fr.depth,
        &all,
        &label,
        &[big[best]],
        top,
        &point,
    ))
}

/// Widest a hanging garment is across, metres: a wider object is a wall, a shelf, a table.
const MAX_HANGING_WIDTH_M: f64 = 1.0;
/// Shortest a hanging garment is, metres.
const MIN_HANGING_HEIGHT_M: f64 = 0.15;
/// Height of the slabs a hanging object's width is measured in, metres.
const SLAB_M: f64 = 0.02;
/// Widest an arm and a gripper are across, metres: below them the garment is wider.
const NECK_WIDTH_M: f64 = 0.12;

/// Without the gripper's position, where the garment is held, from the frame alone (module
/// docs, step 4): the topmost component that hangs — no wider than [`MAX_HANGING_WIDTH_M`]
/// across and taller than [`MIN_HANGING_HEIGHT_M`] — and in it, from the top down, the first
/// [`SLAB_M`] slab wider than [`NECK_WIDTH_M`]: the garment's top, under the arm and gripper
/// that reach down to it (at its very top where none is in view). The hold is the point of the
/// narrow slab above it nearest that slab's middle. `None` when nothing hangs.
fn hold_in_frame(
    comps: &[&Vec<usize>],
    point: &impl Fn(usize) -> [f64; 3],
    down: [f64; 3],
) -> Option<[f64; 3]> {
    let up = down.map(|c| -c);
    let x = [1.0, 0.0, 0.0];
    let across = unit(sub(x, down.map(|d| d * dot(x, down))))?;
    let mut best: Option<(f64, Vec<[f64; 3]>)> = None;
    for c in comps {
        let pts: Vec<[f64; 3]> = c
            .iter()
            .step_by((c.len() / 4000).max(1))
            .map(|&i| point(i))
            .collect();
        let (lo_h, hi_h) = span(pts.iter().map(|p| dot(*p, up)));
        let (lo_a, hi_a) = span(pts.iter().map(|p| dot(*p, across)));
        let hangs = hi_a - lo_a <= MAX_HANGING_WIDTH_M && hi_h - lo_h >= MIN_HANGING_HEIGHT_M;
        if hangs && best.as_ref().is_none_or(|(top, _)| hi_h > *top) {
            best = Some((hi_h, pts));
        }
    }
    let (top, pts) = best?;
    let slab = |k: usize| -> Vec<[f64; 3]> {
        let hi = top - k as f64 * SLAB_M;
        pts.iter()
            .filter(|p| {
                let h = dot(**p, up);
                h <= hi && h > hi - SLAB_M
            })
            .copied()
            .collect()
    };
    let width = |s: &[[f64; 3]]| {
        let (lo, hi) = span(s.iter().map(|p| dot(*p, across)));
        hi - lo
    };
    let slabs = (MIN_HANGING_HEIGHT_M / SLAB_M).ceil() as usize * 8;
    let k = (0..slabs).find(|&k| width(&slab(k)) > NECK_WIDTH_M)?;
    let neck = slab(k.saturating_sub(1));
    let n = neck.len().max(1) as f64;
    let mid = [0, 1, 2].map(|j| neck.iter().map(|p| p[j]).sum::<f64>() / n);
    neck.into_iter()
        .min_by(|a, b| norm(sub(*a, mid)).total_cmp(&norm(sub(*b, mid))))
}

/// The least and greatest of `v` (infinite bounds when empty).
fn span(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
        (l.min(x), h.max(x))
    })
}

/// The component nearest the camera by its median depth (the first of equals).
fn nearest_component(comps: &[&Vec<usize>], depth: &[f32]) -> usize {
    let mut best = (f32::INFINITY, 0);
    for (c, m) in comps.iter().enumerate() {
        let mut z: Vec<f32> = m.iter().map(|&i| depth[i]).collect();
        let mid = z.len() / 2;
        let (_, &mut med, _) = z.select_nth_unstable_by(mid, f32::total_cmp);
        if med < best.0 {
            best = (med, c);
        }
    }
    best.1
}

/// The mask (255) of the garment in a frame seen by an unknown camera (assumed intrinsics,
/// no gripper); `None` when there is none.
pub fn segment(width: usize, height: usize, depth: &[f32], cfg: &SegmentConfig) -> Option<Vec<u8>> {
    let cam = Pinhole::assumed(width, height);
    segment_scene(width, height, depth, &cam, &SceneHint::default(), cfg).ok()
}

/// The kept pixels' depth-connected components: every one, and each pixel's component
/// (`u32::MAX` where not kept).
fn components(
    width: usize,
    height: usize,
    depth: &[f32],
    keep: &[bool],
    cfg: &SegmentConfig,
) -> (Vec<Vec<usize>>, Vec<u32>) {
    let n = width * height;
    let mut label = vec![u32::MAX; n];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for s in 0..n {
        if label[s] != u32::MAX || !keep[s] {
            continue;
        }
        let id = out.len() as u32;
        label[s] = id;
        stack.push(s);
        let mut members = Vec::new();
        while let Some(i) = stack.pop() {
            members.push(i);
            let (x, y) = (i % width, i / width);
            // The 4-neighbours written out: this loop visits every pixel of the frame, and the
            // iterator's bounds checks were a third of its time.
            for (inside, j) in [
                (x > 0, i.wrapping_sub(1)),
                (x + 1 < width, i + 1),
                (y > 0, i.wrapping_sub(width)),
                (y + 1 < height, i + width),
            ] {
                if inside
                    && label[j] == u32::MAX
                    && keep[j]
                    && (depth[j] - depth[i]).abs() < cfg.jump_m
                {
                    label[j] = id;
                    stack.push(j);
                }
            }
        }
        out.push(members);
    }
    (out, label)
}

/// The garment grown from the components `seeds` (held at `g`): those touching it in the
/// image (within `GAP_PX` pixels) across a depth step under `MERGE_M` — a sleeve or a fold hanging in front of the body,
/// a speck the sensor cut out — whose points all lie within `REACH_M` of the gripper (a
/// sweater held at a cuff hangs 1.3 m). A wall behind or an object in front is farther in
/// depth; an object beside, or standing on the floor, reaches beyond.
// The frame's size and depths, its components and their labels, the seeds, the gripper and
// the points: each a separate input of the growth.
#[allow(clippy::too_many_arguments)]
fn grow(
    width: usize,
    height: usize,
    depth: &[f32],
    comps: &[Vec<usize>],
    label: &[u32],
    seeds: &[usize],
    g: [f64; 3],
    point: &dyn Fn(usize) -> [f64; 3],
) -> Vec<usize> {
    const MERGE_M: f32 = 0.25;
    const REACH_M: f64 = 1.6;
    // Parts apart by a few pixels the sensor returned nothing for touch.
    const GAP_PX: usize = 4;
    let mut taken = vec![false; comps.len()];
    let mut out = Vec::new();
    for &c in seeds {
        taken[c] = true;
        out.extend_from_slice(&comps[c]);
    }
    let mut frontier = out.clone();
    let r = GAP_PX as isize;
    while let Some(i) = frontier.pop() {
        // A pixel whose four neighbours are all of its own component borders nothing new
        // (written out: every pixel of the garment passes here).
        let (ux, uy) = (i % width, i / width);
        let own = label[i];
        if ux > 0
            && uy > 0
            && ux + 1 < width
            && uy + 1 < height
            && label[i - 1] == own
            && label[i + 1] == own
            && label[i - width] == own
            && label[i + width] == own
        {
            continue;
        }
        let (x, y) = (ux as isize, uy as isize);
        for dy in -r..=r {
            for dx in -r..=r {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= width as isize || ny >= height as isize {
                    continue;
                }
                let j = ny as usize * width + nx as usize;
                let c = label[j];
                if c == u32::MAX || taken[c as usize] || (depth[j] - depth[i]).abs() >= MERGE_M {
                    continue;
                }
                let c = c as usize;
                taken[c] = true;
                if comps[c].iter().all(|&k| norm(sub(point(k), g)) < REACH_M) {
                    out.extend_from_slice(&comps[c]);
                    frontier.extend_from_slice(&comps[c]);
                }
            }
        }
    }
    out
}

/// How far below the gripper, and how near the vertical through it, the garment may first be
/// seen, metres.
const HANG_GAP_M: f64 = 0.45;
const HANG_RADIUS_M: f64 = 0.12;

/// How much thicker than the inlier tolerance the slab removed with a support plane is.
const SLAB: f64 = 3.0;

/// Removes the support planes (module documentation, step 2) from `keep`: up to two (a floor
/// and a table).
// The frame's size, kept pixels, points, depths and camera, gravity and the settings: each a
// separate input of the plane search.
#[allow(clippy::too_many_arguments)]
fn remove_support_planes(
    width: usize,
    height: usize,
    keep: &mut [bool],
    point: &dyn Fn(usize) -> [f64; 3],
    depth: &[f32],
    camera: &Pinhole,
    down: [f64; 3],
    cfg: &SegmentConfig,
) {
    // A point is the plane's only where the surface is: near the plane *and* facing along its
    // normal. Without the second test a horizontal slab through a wall or a hanging garment
    // would count that surface's strip as plane.
    let local_normal = |i: usize| -> Option<[f64; 3]> {
        let (x, y) = (i % width, i / width);
        if x == 0 || y == 0 || x + 1 == width || y + 1 == height {
            return None;
        }
        let ok = |j: usize| depth[j].is_finite() && (depth[j] - depth[i]).abs() < cfg.jump_m;
        let (l, r, u, d) = (i - 1, i + 1, i - width, i + width);
        if !(ok(l) && ok(r) && ok(u) && ok(d)) {
            return None;
        }
        unit(cross(sub(point(r), point(l)), sub(point(d), point(u))))
    };
    use rand::{Rng, SeedableRng};
    // A fixed seed: the same frame is always segmented alike.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5e9);
    let cos_tilt = cfg.plane_max_tilt_deg.to_radians().cos();
    let step = ((width * height) as f64 / 10_000.0).sqrt().ceil().max(1.0) as usize;
    for _ in 0..2 {
        // The hypotheses and their scores come from a subsample of the pixels that face along
        // "down" within the tilt: only they can lie on a support plane.
        let cand: Vec<([f64; 3], [f64; 3])> = (0..height)
            .step_by(step)
            .flat_map(|y| (0..width).step_by(step).map(move |x| y * width + x))
            .filter(|&i| keep[i])
            .filter_map(|i| {
                let n = local_normal(i)?;
                (dot(n, down).abs() >= cos_tilt).then(|| (point(i), n))
            })
            .collect();
        if cand.len() < 3 {
            return;
        }
        let mut best: Option<([f64; 3], f64, usize)> = None;
        for _ in 0..cfg.ransac_iterations {
            let [a, b, c] = [0; 3].map(|_| cand[rng.random_range(0..cand.len())].0);
            let Some(nrm) = unit(cross(sub(b, a), sub(c, a))) else {
                continue;
            };
            // Only near-horizontal planes are hypotheses worth scoring.
            if dot(nrm, down).abs() < cos_tilt {
                continue;
            }
            let off = dot(nrm, a);
            let count = cand
                .iter()
                .filter(|(p, n)| {
                    (dot(nrm, *p) - off).abs() < cfg.plane_tol_m && dot(*n, nrm).abs() > 0.8
                })
                .count();
            if best.is_none_or(|b| count > b.2) {
                best = Some((nrm, off, count));
            }
        }
        let Some((nrm, off, _)) = best else { return };
        let inlier = |(p, n): &&([f64; 3], [f64; 3])| {
            (dot(nrm, *p) - off).abs() < cfg.plane_tol_m && dot(*n, nrm).abs() > 0.8
        };
        let pts: Vec<[f64; 3]> = cand.iter().filter(inlier).map(|c| c.0).collect();
        let Some((nrm, off)) = refit(&pts) else {
            return;
        };
        if dot(nrm, down).abs() < cos_tilt {
            return;
        }
        // Each subsampled inlier stands for step² pixels, each covering (z/fx)·(z/fy) m² of a
        // fronto-parallel surface, over the cosine of the plane's inclination to the ray: its
        // area on the plane.
        let area: f64 = pts
            .iter()
            .map(|p| {
                let cos = (dot(nrm, *p) / norm(*p)).abs().max(0.2);
                (step * step) as f64 * p[2] * p[2] / (camera.fx * camera.fy) / cos
            })
            .sum();
        if area < cfg.plane_min_area_m2 {
            return;
        }
        // Removed: everything near the plane, whichever way it faces — the sensor's noise on a
        // table top (specks off the fitted plane, tilted local normals) included. Only cloth
        // lying on the table goes with it.
        let along = RayDot::new(camera, width, height, nrm);
        for (i, k) in keep.iter_mut().enumerate() {
            if *k && (along.at(i, depth[i]) - off).abs() < SLAB * cfg.plane_tol_m {
                *k = false;
            }
        }
    }
}

/// The least-squares plane of `pts`: the smallest eigenvector of their scatter about the
/// centroid.
fn refit(pts: &[[f64; 3]]) -> Option<([f64; 3], f64)> {
    if pts.len() < 3 {
        return None;
    }
    let m = pts.len() as f64;
    let c = [0, 1, 2].map(|k| pts.iter().map(|p| p[k]).sum::<f64>() / m);
    let mut s = nalgebra::Matrix3::<f64>::zeros();
    for p in pts {
        let d = nalgebra::Vector3::new(p[0] - c[0], p[1] - c[1], p[2] - c[2]);
        s += d * d.transpose();
    }
    let e = s.symmetric_eigen();
    let k = e.eigenvalues.imin();
    let v = e.eigenvectors.column(k);
    let nn = unit([v[0], v[1], v[2]])?;
    Some((nn, dot(nn, c)))
}

/// `n · p(i)` for every pixel's back-projected point at once: `p = d · r(x, y)` with the ray
/// `r = ((x − cx)/fx, (y − cy)/fy, 1)`, so `n · p = d · (a_x + b_y)` from one table per column
/// and one per row — a multiply and an add a pixel where the point itself took a closure call,
/// two divisions and a dot product (the whole-frame passes were most of segmentation's time).
struct RayDot {
    width: usize,
    col: Vec<f64>,
    row: Vec<f64>,
}

impl RayDot {
    fn new(camera: &Pinhole, width: usize, height: usize, n: [f64; 3]) -> Self {
        Self {
            width,
            col: (0..width)
                .map(|x| n[0] * ((x as f64 - camera.cx) / camera.fx))
                .collect(),
            row: (0..height)
                .map(|y| n[1] * ((y as f64 - camera.cy) / camera.fy) + n[2])
                .collect(),
        }
    }

    /// `n · p` of pixel `i` at depth `d`.
    fn at(&self, i: usize, d: f32) -> f64 {
        d as f64 * (self.col[i % self.width] + self.row[i / self.width])
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn unit(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = norm(a);
    (n.is_finite() && n > 1e-12).then(|| a.map(|x| x / n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segmentation_picks_the_nearest_connected_object() {
        let (w, h) = (40, 30);
        // Background wall at 3 m, a near box at 1.0–1.02 m, a small nearer speck (noise).
        let mut depth = vec![3.0f32; w * h];
        for y in 5..25 {
            for x in 10..20 {
                depth[y * w + x] = 1.0 + 0.001 * y as f32;
            }
        }
        depth[0] = 0.5;
        depth[1] = f32::NAN;
        let m = segment(w, h, &depth, &SegmentConfig::default()).unwrap();
        let on: Vec<usize> = (0..w * h).filter(|&i| m[i] != 0).collect();
        assert_eq!(on.len(), 200);
        assert!(
            on.iter()
                .all(|&i| (10..20).contains(&(i % w)) && (5..25).contains(&(i / w)))
        );
        assert!(segment(w, h, &vec![f32::NAN; w * h], &SegmentConfig::default()).is_none());
    }

    /// A floor seen by a level camera 1 m above it, analytically: the row's ray meets the plane
    /// y = 1 m; it is removed, and a vertical board standing in front of it is kept.
    #[test]
    fn a_floor_is_removed_and_a_board_standing_on_it_is_kept() {
        let (w, h) = (160, 120);
        let cam = Pinhole::assumed(w, h);
        let mut depth = vec![f32::NAN; w * h];
        for v in 0..h {
            let ray_y = (v as f64 - cam.cy) / cam.fy;
            for u in 0..w {
                let i = v * w + u;
                if ray_y > 0.05 {
                    depth[i] = (1.0 / ray_y).min(4.4) as f32;
                }
                // The board: 1.5 m away, across the middle columns, from the floor up.
                let y_at_board = ray_y * 1.5;
                if (60..100).contains(&u) && y_at_board < 1.0 && y_at_board > -0.5 {
                    depth[i] = 1.5;
                }
            }
        }
        let m = segment_scene(
            w,
            h,
            &depth,
            &cam,
            &SceneHint::default(),
            &SegmentConfig::default(),
        )
        .unwrap();
        for v in 0..h {
            let y_at_board = (v as f64 - cam.cy) / cam.fy * 1.5;
            for u in 0..w {
                let i = v * w + u;
                if depth[i] == 1.5 {
                    // The board's lowest rows lie within the plane tolerance of the floor.
                    if y_at_board < 1.0 - 0.02 {
                        assert!(m[i] != 0, "board pixel ({u}, {v}) removed");
                    }
                } else {
                    assert_eq!(m[i], 0, "floor pixel ({u}, {v}) kept");
                }
            }
        }
    }
}
