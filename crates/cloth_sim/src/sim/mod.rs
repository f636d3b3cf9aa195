//! The drape to rest: the garment hung from the gripper at one grasp point label and
//! simulated under gravity with XPBD until it stops moving (paper §III-A: "we simulate the
//! garment hanging under gravity from the grasp point").
//!
//! # Initial state
//! [`InitialState::Hanging`] (default): the flat garment is turned rigidly so that its plane
//! is vertical (world y–z, the layers stacked along x — the direction the jaws close) and the
//! direction from the grasp point to the garment's centroid points straight down; the held
//! layers are centred between the jaws at the world origin (the tool frame's pinch point), so
//! the grasp vertex lies on the jaw axis within half a layer gap of the origin. Cloth that
//! starts above the hold falls when released.
//! *The pick-up phase*: a real garment is lifted from a table with all of its cloth below the
//! fingertips, while this start lays the cloth beyond the grasp point up through the fingers,
//! the gripper's base and its wrist. So the hold is there from the first step but the
//! gripper's shapes join only once that cloth has fallen clear of them — no free vertex
//! inside a shape and no edge through one — or after `pickup_seconds` at the latest; until
//! then the air drag is `pickup_damping`, and the rest test starts with them. A hold with no
//! cloth in the gripper's way is unaffected (its shapes join before the first step); with
//! cloth above the hold the join usually comes at the time limit, cloth that wandered into a
//! finger next to the pinch being pushed back into the slot then. (Shapes present from the
//! start caught that cloth inside the base and on the finger tops: edge strains up to 30 %
//! and garments hanging on the gripper, their centre of mass 2–3 cm off the hold; see
//! BENCHMARKS.md.)
//! [`InitialState::Flat`]: the mesh as given, translated so the held vertex is at the origin
//! (a cloth laid flat and released; used for the MuJoCo comparison). The gripper's collision
//! shapes take part only in the hanging start (laid flat the cloth would lie in the jaws).
//! A seeded jitter (default 0.1 mm) breaks exact symmetries of the flat start.
//! *Curl*: a garment lifted from a pile was not lying flat. With `start_curl` = κ ≠ 0 the
//! hanging start is bent, before the jaws close, about an axis in the garment's plane (at
//! `start_curl_axis_deg` from the vertical) through the grasp point: a point at distance `s`
//! from that axis, `h` off the layers' mid-plane along their normal, goes to angle `θ = κ s` on
//! a cylinder of radius `1/κ − h`: the mid-plane keeps its lengths and the layers their gap
//! (a layer's lengths change by κh, under 1 % for a curl radius above 0.3 m), so the bend
//! creates no crossing and almost no strain, and the drape falls from another shape.
//!
//! # The hold
//! Every vertex within the gripper's jaw radius (Euclidean rest distance, so both layers
//! between the jaws) of the grasp vertex is attached to the tool frame (infinite mass).
//! Optionally (`Gripper::with_jaw_depth`, default 0 = off) the pads also clamp, in the hanging
//! start, the cloth connected to the pinch that lies between them above it.
//! Self-collision: vertex–triangle and boundary-edge–edge proximities with remembered sides,
//! searched with a spatial hash into Verlet lists (a skin beyond the thickness, searched again
//! only once some vertex has travelled far enough to close it) and linearised every step;
//! friction between layers and against the gripper (the material's Coulomb coefficient).
//! Each substep projects the gripper's contacts before the layers', so that where both cannot
//! be met (cloth bunched against a finger) a finger presses cloth into itself rather than
//! through the next layer. Those leave layers passing through each other edge across edge
//! inside folds (at the default 1.5 cm on 24 of the 115 paper holds, at 3 cm on 62);
//! [`DrapeConfig::all_edge_pairs`] pairs every two edges and leaves almost none, at 2.3–3.3
//! times the cost per step (BENCHMARKS.md).
//! See [`collision`]; gripper collision: vertices against the URDF's parry3d shapes.
//!
//! # At rest
//! Motion is judged on the average of two consecutive step states, `m_k = (x_k + x_{k−1})/2`.
//! The run stops when, over a window of `rest_steps` consecutive steps, no free vertex's `m`
//! has moved faster than `rest_speed` (net displacement over the window / its duration) and
//! no step of the window had a vertex faster than ten times that over two steps
//! (`|x_k − x_{k−2}| / 2Δt`); or after `max_steps`; [`DrapeStats`] says which. Why averages:
//! the contacts are linearised once per step, and where two layers are squeezed together (under
//! the pinch, against a fingertip) a vertex can settle into a period-2 cycle, alternating every
//! step between two positions a fraction of a millimetre apart with its contact normals
//! switching between two linearisations; the garment's shape is static, and the two-step
//! average removes exactly that cycle while a garment that creeps or swings does not pass.
//! Averaging over the window likewise lets a drape end whose contacts keep a few vertices
//! trembling by tens of micrometres per step. Non-finite or exploding positions end
//! the run with [`Error::Diverged`].
//!
//! Everything runs single-threaded in a fixed order, so a run is bit-identical for the same
//! inputs and seed; [`drape_labels`] parallelises over grasp point labels with rayon.

pub mod collision;
pub mod fixtures;
mod io;
pub mod metrics;
mod solver;
pub mod topology;

use crate::error::{Error, Result};
use crate::garment::Garment;
use crate::gripper::Gripper;
use crate::material::Material;
use collision::{
    EdgePair, HashGrid, Pair, boundary_edges, find_edge_pairs, find_pairs, rest_thickness,
};
use glam::DVec3;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use solver::{Constraints, Contact, State, StepParams, Tether};
use topology::{Topology, v3};

/// How the cloth starts (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InitialState {
    #[default]
    Hanging,
    Flat,
}

/// Turn the gripper about the vertical axis once the garment is at rest, then let it settle
/// again (the paper's real experiment rotates the hanging garment).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rotation {
    /// Total turn, degrees (positive = counter-clockwise seen from above).
    pub angle_deg: f64,
    /// Duration of the turn, s (constant angular speed).
    pub seconds: f64,
}

/// The revision of the drape's results: bumped by every change that alters any drape (its bits
/// for the same garment, hold, configuration and seed). Datasets record it, so that resuming
/// one refuses to mix drapes of two revisions. 9: the gripper's contacts are projected before
/// the layers'.
pub const SOLVER_REVISION: u32 = 9;

/// Configuration of the drape. `Default` gives the settings the tests and benches use.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DrapeConfig {
    /// Step length Δt, s.
    pub dt: f64,
    /// XPBD substeps per step.
    pub substeps: usize,
    /// Step budget.
    pub max_steps: usize,
    /// At rest when the largest net vertex speed over a window of steps is below this, m/s …
    pub rest_speed: f64,
    /// … for a window of this many consecutive steps (see the module docs). The default,
    /// 30 steps (0.5 s), is long enough that a garment still creeping by about a millimetre
    /// per second is not let through (10 steps passed a slide that went on at 1.2 mm/s).
    pub rest_steps: usize,
    /// Cloth thickness kept between layers (self-collision) and to the gripper, m.
    pub thickness: f64,
    pub self_collision: bool,
    pub gripper_collision: bool,
    /// Long-range attachment tethers (strain limiting from the hold).
    pub tethers: bool,
    /// Edge–edge proximities between every two edges instead of between the boundary edges
    /// and the rest: no layer then passes through another edge across edge inside a fold
    /// (the layer crossings the vertex–triangle contacts leave), at 2.3–3.3 times the cost
    /// per step, and fewer holds come to rest within the budget (`BENCHMARKS.md`).
    /// Off by default.
    pub all_edge_pairs: bool,
    /// Largest distance a vertex may travel in one step, m (bounds the collision margin).
    pub max_step_travel: f64,
    /// Seed of the initial jitter.
    pub seed: u64,
    /// Amplitude of the seeded initial jitter, m.
    pub jitter: f64,
    /// Gravitational acceleration along −z, m/s².
    pub gravity: f64,
    pub initial: InitialState,
    /// Turn of the hanging start about the jaws' closing axis (the layers' normal), degrees:
    /// the garment is picked up with the line from the grasp point to its centroid this far
    /// off the vertical, so it swings into another rest, as a garment lifted from a crumpled
    /// pile does (0 = straight down, the paper's start).
    pub start_roll_deg: f64,
    /// Curvature of the hanging start's curl, 1/m (module docs, "Initial state"; 0 = flat,
    /// the paper's start; the sign picks the side the garment curls to).
    pub start_curl: f64,
    /// Direction of the curl's arc in the garment's plane, degrees from the vertical.
    pub start_curl_axis_deg: f64,
    /// Longest pick-up phase of the hanging start, s: the gripper's shapes join once the cloth
    /// that started above the grasp point has fallen clear of them, or after this long
    /// (module docs, "Initial state").
    pub pickup_seconds: f64,
    /// Air drag during the pick-up phase, 1/s (at least the material's damping): the pick-up
    /// prepares the start and its dynamics are not part of the drape, so the cloth falling past
    /// the gripper is slowed (terminal speed g/c ≈ 1 m/s) rather than whipping through the
    /// layers gathered at the pinch.
    pub pickup_damping: f64,
    pub rotate_after: Option<Rotation>,
    /// Compute kinetic, gravitational and elastic energy every step (for [`StepInfo`]).
    pub record_energy: bool,
}

impl Default for DrapeConfig {
    fn default() -> Self {
        Self {
            dt: 1.0 / 60.0,
            substeps: 20,
            max_steps: 1200,
            rest_speed: 1e-3,
            rest_steps: 30,
            thickness: 0.003,
            self_collision: true,
            gripper_collision: true,
            tethers: true,
            all_edge_pairs: false,
            max_step_travel: 0.01,
            seed: 0,
            jitter: 1e-4,
            gravity: 9.81,
            initial: InitialState::Hanging,
            start_roll_deg: 0.0,
            start_curl: 0.0,
            start_curl_axis_deg: 0.0,
            pickup_seconds: 2.0,
            pickup_damping: 10.0,
            rotate_after: None,
            record_energy: false,
        }
    }
}

impl DrapeConfig {
    pub fn validate(&self) -> Result<()> {
        fn bad(field: &'static str, value: impl ToString, message: &str) -> Result<()> {
            Err(Error::Config {
                field,
                value: value.to_string(),
                message: message.into(),
            })
        }
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.1) {
            return bad("dt", self.dt, "must lie in (0, 0.1] s");
        }
        if !(1..=1000).contains(&self.substeps) {
            return bad("substeps", self.substeps, "must lie in 1..=1000");
        }
        if self.max_steps == 0 {
            return bad("max_steps", 0, "must be ≥ 1");
        }
        if !(self.rest_speed.is_finite() && self.rest_speed > 0.0) {
            return bad(
                "rest_speed",
                self.rest_speed,
                "must be a positive speed in m/s",
            );
        }
        if self.rest_steps == 0 {
            return bad("rest_steps", 0, "must be ≥ 1");
        }
        if !(self.thickness.is_finite() && (0.0..=0.05).contains(&self.thickness)) {
            return bad("thickness", self.thickness, "must lie in [0, 0.05] m");
        }
        if !(self.max_step_travel.is_finite()
            && self.max_step_travel > 0.0
            && self.max_step_travel <= 0.1)
        {
            return bad(
                "max_step_travel",
                self.max_step_travel,
                "must lie in (0, 0.1] m",
            );
        }
        if !(self.jitter.is_finite() && (0.0..=0.01).contains(&self.jitter)) {
            return bad("jitter", self.jitter, "must lie in [0, 0.01] m");
        }
        if !(self.pickup_seconds.is_finite() && self.pickup_seconds >= 0.0) {
            return bad(
                "pickup_seconds",
                self.pickup_seconds,
                "must be a duration ≥ 0 s",
            );
        }
        if !(self.pickup_damping.is_finite() && self.pickup_damping >= 0.0) {
            return bad(
                "pickup_damping",
                self.pickup_damping,
                "must be a rate ≥ 0 in 1/s",
            );
        }
        if !(self.start_roll_deg.is_finite() && self.start_roll_deg.abs() <= 180.0) {
            return bad(
                "start_roll_deg",
                self.start_roll_deg,
                "must be an angle in [-180, 180] degrees",
            );
        }
        if !(self.start_curl.is_finite() && self.start_curl.abs() <= 20.0) {
            return bad(
                "start_curl",
                self.start_curl,
                "must be a curvature in [-20, 20] 1/m",
            );
        }
        if !self.start_curl_axis_deg.is_finite() {
            return bad(
                "start_curl_axis_deg",
                self.start_curl_axis_deg,
                "must be finite",
            );
        }
        if !self.gravity.is_finite() {
            return bad("gravity", self.gravity, "must be finite");
        }
        if let Some(r) = self.rotate_after {
            if !r.angle_deg.is_finite() {
                return bad("rotate_after.angle_deg", r.angle_deg, "must be finite");
            }
            if !(r.seconds.is_finite() && r.seconds > 0.0) {
                return bad("rotate_after.seconds", r.seconds, "must be positive");
            }
        }
        Ok(())
    }
}

/// Two-step speeds up to this multiple of `rest_speed` count as jitter inside a rest window;
/// above it the garment is visibly moving and the window starts again.
const REST_JITTER: f64 = 10.0;

/// Statistics of one drape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DrapeStats {
    pub steps: usize,
    pub simulated_seconds: f64,
    /// True when the rest criterion was met, false when the step budget ran out.
    pub rest_reached: bool,
    /// Largest vertex speed over the last step, m/s.
    pub final_max_speed: f64,
    /// Largest net vertex speed over the last complete rest window (displacement of the
    /// two-step average position over the window / its duration, see the module docs), m/s;
    /// `None` when no window was completed.
    #[serde(default)]
    pub final_window_speed: Option<f64>,
    /// The step after which the gripper's shapes joined the pick-up (module docs, "Initial
    /// state"); `None` without gripper collision.
    #[serde(default)]
    pub gripper_joined_step: Option<usize>,
    /// Largest edge stretch l/L − 1 at the end (see [`metrics::edge_strain`]).
    pub max_strain: f64,
    /// Mean |l/L − 1| over all edges at the end.
    pub mean_strain: f64,
    /// Largest edge compression 1 − l/L at the end.
    pub max_compression: f64,
    /// Layer crossings at the end: triangle pairs far apart on the mesh that intersect
    /// ([`metrics::nonlocal_self_intersections`]).
    #[serde(default)]
    pub crossings: usize,
    pub wall_seconds: f64,
}

/// The draped garment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Drape {
    /// World positions, m (z up; the held cloth centred at the origin, see the module docs).
    pub vertices: Vec<[f32; 3]>,
    pub faces: Vec<[u32; 3]>,
    /// Grasp point label id at each vertex, 0 = none.
    pub vertex_labels: Vec<u32>,
    /// Held label id (0 for a bare mesh).
    pub label_id: u32,
    /// The vertices attached to the gripper.
    pub held: Vec<u32>,
    /// Final gripper yaw about z, rad.
    pub yaw: f64,
    pub stats: DrapeStats,
}

/// Energies of the free vertices, J.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Energy {
    pub kinetic: f64,
    /// m·g·z, relative to z = 0.
    pub gravitational: f64,
    /// Stretch and bending, Σ C²/(2α) over compliant constraints.
    pub elastic: f64,
}

impl Energy {
    pub fn total(&self) -> f64 {
        self.kinetic + self.gravitational + self.elastic
    }
}

/// What an observer sees after every step.
#[derive(Clone, Copy, Debug)]
pub struct StepInfo {
    /// 1-based step count.
    pub step: usize,
    /// Largest vertex speed over the step, m/s.
    pub max_speed: f64,
    /// Gripper yaw, rad (changes while rotating).
    pub yaw: f64,
    /// Only with `record_energy`.
    pub energy: Option<Energy>,
}

/// How a bare mesh is held.
#[derive(Clone, Copy, Debug)]
pub struct Hold<'a> {
    /// The grasp vertex.
    pub vertex: u32,
    /// Jaw radius, m (0 pins the single vertex).
    pub radius: f64,
    /// Collision geometry (used in the hanging start), if any.
    pub gripper: Option<&'a Gripper>,
}

/// Drapes `garment` held at grasp point label `label_id` (1-based).
pub fn drape(
    garment: &Garment,
    label_id: u32,
    gripper: &Gripper,
    cfg: &DrapeConfig,
) -> Result<Drape> {
    drape_with_progress(garment, label_id, gripper, cfg, |_| {})
}

/// [`drape`] with an observer called after every step (progress bars, energy curves).
pub fn drape_with_progress(
    garment: &Garment,
    label_id: u32,
    gripper: &Gripper,
    cfg: &DrapeConfig,
    observer: impl FnMut(&StepInfo),
) -> Result<Drape> {
    let count = garment.labels.len();
    let label = garment
        .labels
        .iter()
        .find(|l| l.id == label_id)
        .ok_or_else(|| Error::LabelOutOfRange {
            garment: garment.name.clone(),
            label: label_id,
            count,
        })?;
    let mut d = drape_at(garment, label.vertex, gripper, cfg, observer)?;
    d.label_id = label_id;
    Ok(d)
}

/// Drapes `garment` held at any mesh vertex (a grasp between the labels, as a robot's is);
/// the result's `label_id` is 0 and `vertex_labels` marks the labels as in [`drape`].
pub fn drape_at(
    garment: &Garment,
    vertex: u32,
    gripper: &Gripper,
    cfg: &DrapeConfig,
    observer: impl FnMut(&StepInfo),
) -> Result<Drape> {
    if vertex as usize >= garment.vertices.len() {
        return Err(Error::Mesh(format!(
            "grasp vertex {vertex} is out of range: the mesh has {} vertices",
            garment.vertices.len()
        )));
    }
    let hold = Hold {
        vertex,
        radius: gripper.jaw_radius(),
        gripper: Some(gripper),
    };
    let mut d = drape_mesh(
        &garment.vertices,
        &garment.faces,
        &garment.material,
        hold,
        cfg,
        observer,
    )?;
    for l in &garment.labels {
        if let Some(slot) = d.vertex_labels.get_mut(l.vertex as usize) {
            *slot = l.id;
        }
    }
    Ok(d)
}

/// Drapes several grasp point labels in parallel (rayon); each run is itself deterministic,
/// so the results do not depend on the thread count.
pub fn drape_labels(
    garment: &Garment,
    labels: &[u32],
    gripper: &Gripper,
    cfg: &DrapeConfig,
) -> Vec<Result<Drape>> {
    use rayon::prelude::*;
    labels
        .par_iter()
        .map(|&l| drape(garment, l, gripper, cfg))
        .collect()
}

/// Rigid transform of the flat garment into the hanging start (module docs).
/// The hanging start's curl (module docs, "Initial state"): `q` in the hanging frame (x the
/// layers' normal, y–z their plane) bent with curvature `kappa` along the in-plane direction
/// `axis_deg` from the vertical.
fn curl(q: DVec3, kappa: f64, axis_deg: f64) -> DVec3 {
    if kappa == 0.0 {
        return q;
    }
    let (sa, ca) = axis_deg.to_radians().sin_cos();
    // Along the arc (u) and across it (the bend's axis direction).
    let u = DVec3::new(0.0, sa, ca);
    let s = q.dot(u);
    let theta = kappa * s;
    let (st, ct) = theta.sin_cos();
    let across = DVec3::new(0.0, q.y, q.z) - u * s;
    // (1/κ − h)·sin θ along the arc, 1/κ − (1/κ − h)·cos θ off the plane, written without
    // the difference of two large numbers for a slight curl.
    let half = (0.5 * theta).sin();
    across
        + u * (st / kappa - q.x * st)
        + DVec3::new(2.0 * half * half / kappa + q.x * ct, 0.0, 0.0)
}

fn hanging_frame(rest: &[DVec3], grasp: usize) -> [DVec3; 3] {
    let n = rest.len() as f64;
    let c = rest.iter().copied().sum::<DVec3>() / n;
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for p in rest {
        let d = *p - c;
        let d = nalgebra::Vector3::new(d.x, d.y, d.z);
        cov += d * d.transpose();
    }
    let eig = nalgebra::SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let col = |k: usize| {
        let v = eig.eigenvectors.column(order[k]);
        DVec3::new(v[0], v[1], v[2])
    };
    let normal = col(0).normalize();
    let mut down = c - rest[grasp];
    down -= normal * normal.dot(down);
    if down.length() < 0.01 {
        down = col(2);
    }
    let bz = (-down).normalize();
    let bx = normal;
    let by = bz.cross(bx);
    [bx, by, bz]
}

/// True when no free vertex lies inside a gripper shape and no edge passes through one: the
/// cloth that started in or above the gripper has fallen clear and its shapes can join. Only
/// the vertices and edges within the gripper's reach are tested.
fn cloth_clear_of(
    x: &[DVec3],
    w: &[f64],
    edges: &[[u32; 2]],
    colliders: &[(parry3d::math::Pose, parry3d::shape::SharedShape)],
    reach: f64,
) -> bool {
    use parry3d::math::Vector;
    use parry3d::query::Ray;
    let pt = |p: DVec3| Vector::new(p.x as f32, p.y as f32, p.z as f32);
    let within = |i: u32| x[i as usize].length() <= reach;
    let vertex_inside = (0..x.len() as u32)
        .filter(|&i| w[i as usize] > 0.0 && within(i))
        .any(|i| {
            let p = pt(x[i as usize]);
            colliders.iter().any(|(pose, s)| s.contains_point(pose, p))
        });
    !vertex_inside
        && !edges
            .iter()
            .filter(|e| within(e[0]) || within(e[1]))
            .any(|e| {
                let (a, b) = (x[e[0] as usize], x[e[1] as usize]);
                let ray = Ray::new(pt(a), pt(b - a));
                colliders
                    .iter()
                    .any(|(pose, s)| s.intersects_ray(pose, &ray, 1.0))
            })
}

/// Drapes a bare mesh (no labels) held at one vertex: the core of [`drape`].
pub fn drape_mesh(
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    material: &Material,
    hold: Hold,
    cfg: &DrapeConfig,
    mut observer: impl FnMut(&StepInfo),
) -> Result<Drape> {
    let start = std::time::Instant::now();
    cfg.validate()?;
    material.validate()?;
    let topo = Topology::new(vertices, faces, material)?;
    let n = vertices.len();
    let grasp = hold.vertex as usize;
    if grasp >= n {
        return Err(Error::Mesh(format!(
            "hold vertex {grasp} out of range ({n} vertices)"
        )));
    }
    let rest: Vec<DVec3> = vertices.iter().map(|&p| v3(p)).collect();
    let held: Vec<u32> = (0..n as u32)
        .filter(|&i| {
            (rest[i as usize] - rest[grasp]).length() <= hold.radius || i as usize == grasp
        })
        .collect();

    // Initial state.
    let use_gripper =
        cfg.gripper_collision && cfg.initial == InitialState::Hanging && hold.gripper.is_some();
    let mut x: Vec<DVec3> = match cfg.initial {
        InitialState::Hanging => {
            let [bx, by, bz] = hanging_frame(&rest, grasp);
            let (sn, cs) = cfg.start_roll_deg.to_radians().sin_cos();
            rest.iter()
                .map(|p| {
                    let d = *p - rest[grasp];
                    let q = DVec3::new(bx.dot(d), by.dot(d), bz.dot(d));
                    let q = if cfg.start_roll_deg == 0.0 {
                        q
                    } else {
                        DVec3::new(q.x, cs * q.y - sn * q.z, sn * q.y + cs * q.z)
                    };
                    curl(q, cfg.start_curl, cfg.start_curl_axis_deg)
                })
                .collect()
        }
        InitialState::Flat => rest.iter().map(|p| *p - rest[grasp]).collect(),
    };
    if cfg.initial == InitialState::Hanging {
        // The jaws close on what they hold from both sides: centre the held layers between
        // them (the grasp vertex lies on one layer, so it ends up half a layer gap off the
        // tool origin; left on the origin, the other layer started pressed into a pad).
        let (lo, hi) = held
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &h| {
                (lo.min(x[h as usize].x), hi.max(x[h as usize].x))
            });
        let centre = 0.5 * (lo + hi);
        for p in &mut x {
            p.x -= centre;
        }
    }
    // Between the pads: in the hanging start the jaws (closing along x) clamp every vertex
    // within the jaw radius of their mid-plane, from the pinch point up to the jaw depth.
    // Only cloth connected to the pinch within the pad size counts: another part of the
    // garment that merely lies in that box in the flat layout is not between these pads.
    let mut held = held;
    if use_gripper {
        let g = hold.gripper.unwrap();
        let (near_pinch, _) = topo.dijkstra(&held);
        let reach = g.jaw_depth() + 2.0 * g.jaw_radius();
        for (i, p) in x.iter().enumerate() {
            if p.y.abs() <= g.jaw_radius()
                && p.z >= 0.0
                && p.z <= g.jaw_depth()
                && near_pinch[i] <= reach
                && !held.contains(&(i as u32))
            {
                held.push(i as u32);
            }
        }
        held.sort_unstable();
    }
    let mut w: Vec<f64> = topo.mass.iter().map(|m| 1.0 / m).collect();
    for &h in &held {
        w[h as usize] = 0.0;
    }
    if cfg.jitter > 0.0 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(cfg.seed);
        for i in 0..n {
            let j = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if w[i] > 0.0 {
                x[i] += j * cfg.jitter;
            }
        }
    }
    let v = vec![DVec3::ZERO; n];
    let gripper = if use_gripper { hold.gripper } else { None };
    run(
        topo,
        &rest,
        faces,
        material,
        cfg,
        Start { x, v, w, held },
        gripper,
        start,
        |info, _| observer(info),
    )
}

/// The state a run starts from: positions, velocities, inverse masses (0 = held) and the held
/// vertices.
struct Start {
    x: Vec<DVec3>,
    v: Vec<DVec3>,
    w: Vec<f64>,
    held: Vec<u32>,
}

/// What [`simulate`]'s observer sees after every step.
#[derive(Clone, Copy, Debug)]
pub struct FreeStep<'a> {
    /// 1-based step count.
    pub step: usize,
    /// Positions, m.
    pub x: &'a [DVec3],
    /// Velocities, m/s.
    pub v: &'a [DVec3],
    /// Vertex masses, kg (lumped: a third of each adjacent triangle's mass); the held
    /// vertices' masses are listed too, though they do not move.
    pub mass: &'a [f64],
}

/// The cloth started from the positions `x0` with the velocities `v0` (its rest shape is
/// `vertices`), the vertices in `held` pinned where they start (none: a free cloth) and no
/// gripper, stepped with the drape's solver and self-collision for `cfg.max_steps` steps or
/// until at rest (as [`drape_mesh`] judges it). Tethers to the held vertices as in the drape;
/// gravity is `cfg.gravity` (0 leaves a free cloth without external forces, so that whatever
/// its linear and angular momentum do is the solver's doing); `cfg.initial` and `cfg.jitter`
/// are not used.
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    material: &Material,
    cfg: &DrapeConfig,
    x0: &[DVec3],
    v0: &[DVec3],
    held: &[u32],
    mut observer: impl FnMut(&FreeStep),
) -> Result<Drape> {
    let start = std::time::Instant::now();
    cfg.validate()?;
    material.validate()?;
    let topo = Topology::new(vertices, faces, material)?;
    let n = vertices.len();
    if x0.len() != n || v0.len() != n {
        return Err(Error::Mesh(format!(
            "{} start positions and {} velocities for {n} vertices",
            x0.len(),
            v0.len()
        )));
    }
    if let Some(&h) = held.iter().find(|&&h| h as usize >= n) {
        return Err(Error::Mesh(format!(
            "held vertex {h} out of range ({n} vertices)"
        )));
    }
    let rest: Vec<DVec3> = vertices.iter().map(|&p| v3(p)).collect();
    let mut w: Vec<f64> = topo.mass.iter().map(|m| 1.0 / m).collect();
    let mut v = v0.to_vec();
    let mut held = held.to_vec();
    held.sort_unstable();
    held.dedup();
    for &h in &held {
        w[h as usize] = 0.0;
        v[h as usize] = DVec3::ZERO;
    }
    let mass = topo.mass.clone();
    let init = Start {
        x: x0.to_vec(),
        v,
        w,
        held,
    };
    run(
        topo,
        &rest,
        faces,
        material,
        cfg,
        init,
        None,
        start,
        |info, s| {
            observer(&FreeStep {
                step: info.step,
                x: &s.x,
                v: &s.v,
                mass: &mass,
            })
        },
    )
}

/// The drape loop from `init`: `gripper` is the gripper whose shapes take part (the hanging
/// start), if any.
#[allow(clippy::too_many_arguments)]
fn run(
    mut topo: Topology,
    rest: &[DVec3],
    faces: &[[u32; 3]],
    material: &Material,
    cfg: &DrapeConfig,
    init: Start,
    gripper: Option<&Gripper>,
    start: std::time::Instant,
    mut observer: impl FnMut(&StepInfo, &State),
) -> Result<Drape> {
    let Start { x, v, w, held } = init;
    let n = x.len();
    let use_gripper = gripper.is_some();
    let held_start: Vec<DVec3> = held.iter().map(|&h| x[h as usize]).collect();
    let (dist, src) = topo.dijkstra(&held);
    topo.order_edges_by(&dist);
    let tethers: Vec<Tether> = if cfg.tethers {
        (0..n)
            .filter(|&i| w[i] > 0.0 && dist[i].is_finite())
            .map(|i| Tether {
                vertex: i as u32,
                anchor: src[i],
                length: dist[i],
            })
            .collect()
    } else {
        Vec::new()
    };
    let thickness: Vec<f64> = if cfg.self_collision {
        rest_thickness(rest, faces, cfg.thickness)
    } else {
        vec![0.0; n]
    };
    let thick_max = thickness.iter().copied().fold(0.0, f64::max);

    let mut state = State {
        v,
        prev: x.clone(),
        x,
        w,
    };
    let gravity = DVec3::new(0.0, 0.0, -cfg.gravity);
    let mut grid = HashGrid::new((2.0 * (cfg.thickness + cfg.max_step_travel)).max(0.005));
    let mut stamp = Vec::new();
    let mut pairs: Vec<Pair> = Vec::new();
    let mut contacts: Vec<Contact> = Vec::new();
    let mut x_search: Vec<DVec3> = Vec::new();
    let mut skin = 0.0;
    let mut travel: Vec<f64> = Vec::with_capacity(n);
    let cons = Constraints::new(
        &topo,
        rest,
        &state.w,
        cfg.dt / cfg.substeps as f64,
        material.strain_limit,
    );
    let mut near = Vec::new();
    let mut gripper_contacts = Vec::new();
    let boundary;
    let edge_set: &[[u32; 2]] = if cfg.all_edge_pairs {
        &topo.edges
    } else {
        boundary = boundary_edges(faces);
        &boundary
    };
    // With every edge in pairs, only those the step can close are projected (the rest are
    // tracked once per step).
    let mut active = Vec::new();
    let mut stepped_pairs: Vec<EdgePair> = Vec::new();
    let mut edge_pairs: Vec<EdgePair> = Vec::new();

    let mut yaw = 0.0;
    let mut colliders = if use_gripper {
        gripper.unwrap().world_colliders(yaw)
    } else {
        Vec::new()
    };
    let reach = |cs: &[(parry3d::math::Pose, parry3d::shape::SharedShape)]| -> f64 {
        cs.iter()
            .map(|(pose, s)| {
                let a = s.compute_aabb(pose);
                (a.mins.length().max(a.maxs.length())) as f64
            })
            .fold(0.0, f64::max)
    };
    let mut gripper_reach = reach(&colliders);
    // The pick-up phase (module docs): the shapes join once the cloth is clear of them.
    let pickup_steps = (cfg.pickup_seconds / cfg.dt).round() as usize;
    let mut joined = !use_gripper;
    let mut joined_step = None;

    // Cloth vertices keep half the cloth thickness off the gripper's surfaces.
    let gripper_gap = 0.5 * cfg.thickness;
    let mut step_no = 0;
    let mut calm = 0;
    let mut window_start: Vec<DVec3> = Vec::with_capacity(n);
    let mut window_speed = None;
    let mut rest_reached = false;
    // The step's speed cap follows the last step's largest speed: start it from the initial
    // velocities (zero for the drape) so that a cloth started moving is not braked.
    let mut last_speed = state
        .v
        .iter()
        .zip(&state.w)
        .filter(|(_, w)| **w > 0.0)
        .map(|(v, _)| v.length())
        .fold(0.0f64, f64::max);
    let mut max_speed = f64::INFINITY;
    // Rotation phase bookkeeping: None = not started/none, Some(k) = steps done.
    let rotation = cfg.rotate_after;
    let mut rotating: Option<usize> = None;
    let mut rotated = rotation.is_none();
    let x_start_buf = &mut Vec::with_capacity(n);
    // Positions at the start of the previous step (two steps before the current end).
    let before = &mut Vec::with_capacity(n);
    while step_no < cfg.max_steps {
        // Gripper motion (kinematic) during the rotation phase.
        if let (Some(r), Some(k)) = (rotation, rotating) {
            let total_steps = (r.seconds / cfg.dt).ceil().max(1.0) as usize;
            let k = k + 1;
            yaw = r.angle_deg.to_radians() * (k.min(total_steps) as f64 / total_steps as f64);
            let (sn, cs) = yaw.sin_cos();
            for (h, p0) in held.iter().zip(&held_start) {
                state.x[*h as usize] =
                    DVec3::new(cs * p0.x - sn * p0.y, sn * p0.x + cs * p0.y, p0.z);
            }
            if use_gripper {
                colliders = gripper.unwrap().world_colliders(yaw);
                gripper_reach = reach(&colliders);
            }
            rotating = if k >= total_steps { None } else { Some(k) };
            if rotating.is_none() {
                rotated = true;
                calm = 0;
            }
        }
        let margin = (1.25 * last_speed * cfg.dt + cfg.gravity.abs() * cfg.dt * cfg.dt + 1e-4)
            .min(cfg.max_step_travel);
        if cfg.self_collision {
            // Verlet-list skin: the pair lists stay valid while no pair can have closed the
            // gap between the skin and the thickness, i.e. while twice the largest travel
            // since the search plus this step's reach fits in the skin.
            let moved = state
                .x
                .iter()
                .zip(&x_search)
                .map(|(a, b)| (*a - *b).length_squared())
                .fold(0.0, f64::max)
                .sqrt();
            if x_search.is_empty() || 2.0 * (moved + margin) > skin {
                skin = (2.0 * margin + cfg.thickness.max(1e-3)).min(2.0 * cfg.max_step_travel);
                let radius = thick_max + skin;
                find_pairs(&state.x, faces, radius, &mut grid, &mut stamp, &mut pairs);
                find_edge_pairs(
                    &state.x,
                    edge_set,
                    cfg.all_edge_pairs,
                    &topo,
                    radius,
                    &grid,
                    &mut stamp,
                    &mut edge_pairs,
                );
                x_search.clear();
                x_search.extend_from_slice(&state.x);
            }
            // Each vertex's travel over the step, bounded as the global margin is, from its
            // own speed.
            travel.clear();
            travel.extend(state.v.iter().map(|v| {
                (1.25 * v.length() * cfg.dt + cfg.gravity.abs() * cfg.dt * cfg.dt + 1e-4)
                    .min(margin)
            }));
            solver::linearise_contacts(
                &state.x,
                &state.w,
                faces,
                &thickness,
                &mut pairs,
                thick_max + 2.0 * margin,
                &travel,
                &mut contacts,
            );
        }
        if !joined
            && (step_no >= pickup_steps
                || cloth_clear_of(&state.x, &state.w, &topo.edges, &colliders, gripper_reach))
        {
            joined = true;
            joined_step = Some(step_no);
        }
        near.clear();
        if joined && use_gripper {
            let r = gripper_reach + margin + gripper_gap;
            near.extend(
                (0..n as u32)
                    .filter(|&i| state.w[i as usize] > 0.0 && state.x[i as usize].length() <= r),
            );
        }
        solver::linearise_gripper(
            &state.x,
            &near,
            &colliders,
            2.0 * margin + gripper_gap,
            &mut gripper_contacts,
        );
        std::mem::swap(before, x_start_buf);
        x_start_buf.clear();
        x_start_buf.extend_from_slice(&state.x);
        let params = StepParams {
            h: cfg.dt / cfg.substeps as f64,
            substeps: cfg.substeps,
            gravity,
            damping: if joined {
                material.damping
            } else {
                material.damping.max(cfg.pickup_damping)
            },
            max_speed: margin / cfg.dt,
            friction: material.friction,
            thickness: &thickness,
            gripper: &gripper_contacts,
            gripper_gap,
            tethers: &tethers,
        };
        let blown = if cfg.all_edge_pairs && cfg.self_collision {
            solver::active_edge_pairs(&mut edge_pairs, &state.x, &thickness, &travel, &mut active);
            stepped_pairs.clear();
            stepped_pairs.extend(active.iter().map(|&k| edge_pairs[k as usize]));
            let blown = solver::step(&cons, &mut state, &params, &contacts, &mut stepped_pairs);
            for (ep, &k) in stepped_pairs.iter().zip(&active) {
                edge_pairs[k as usize].side = ep.side;
            }
            blown
        } else {
            solver::step(&cons, &mut state, &params, &contacts, &mut edge_pairs)
        };
        step_no += 1;
        if let Some(i) = blown {
            return Err(Error::Diverged {
                step: step_no,
                hint: format!(
                    "velocity of vertex {i} overflowed; check the material (density {}, stretch_compliance {}, \
                     bend_compliance {}, damping {}), gravity {:e} and dt {}",
                    material.density,
                    material.stretch_compliance,
                    material.bend_compliance,
                    material.damping,
                    cfg.gravity,
                    cfg.dt
                ),
            });
        }

        // Divergence check and rest measure.
        // Largest squared travel of a free vertex over this step and over the last two (the
        // latter judges rest: module docs, "At rest"; infinite until two steps exist).
        let mut ms = 0.0f64;
        let mut ms2 = if before.len() == n {
            0.0f64
        } else {
            f64::INFINITY
        };
        for i in 0..n {
            let p = state.x[i];
            if !p.is_finite() || p.length() > 1e3 {
                return Err(Error::Diverged {
                    step: step_no,
                    hint: format!(
                        "vertex {i} at ({:.3e}, {:.3e}, {:.3e}); check the material (density {}, stretch_compliance {}, \
                         bend_compliance {}, damping {}), gravity {:e} and dt {}",
                        p.x,
                        p.y,
                        p.z,
                        material.density,
                        material.stretch_compliance,
                        material.bend_compliance,
                        material.damping,
                        cfg.gravity,
                        cfg.dt
                    ),
                });
            }
            if state.w[i] > 0.0 {
                ms = ms.max((p - x_start_buf[i]).length_squared());
                if let Some(b) = before.get(i) {
                    ms2 = ms2.max((p - *b).length_squared());
                }
            }
        }
        max_speed = ms.sqrt() / cfg.dt;
        last_speed = max_speed;
        let energy = cfg
            .record_energy
            .then(|| metrics::energy(&topo, &state.x, &state.v, &state.w, cfg.gravity));
        observer(
            &StepInfo {
                step: step_no,
                max_speed,
                yaw,
                energy,
            },
            &state,
        );
        if rotating.is_some() || !joined {
            continue;
        }
        if ms2.sqrt() / (2.0 * cfg.dt) >= REST_JITTER * cfg.rest_speed {
            calm = 0;
            continue;
        }
        // The two-step average position of vertex i.
        let mid = |i: usize| (state.x[i] + x_start_buf[i]) * 0.5;
        if calm == 0 {
            window_start.clear();
            window_start.extend((0..n).map(mid));
        }
        calm += 1;
        if calm < cfg.rest_steps {
            continue;
        }
        let drift = (0..n)
            .filter(|&i| state.w[i] > 0.0)
            .map(|i| (mid(i) - window_start[i]).length_squared())
            .fold(0.0, f64::max)
            .sqrt();
        let speed = drift / ((calm - 1).max(1) as f64 * cfg.dt);
        window_speed = Some(speed);
        calm = 0;
        if speed < cfg.rest_speed {
            if rotated {
                rest_reached = true;
                break;
            }
            rotating = Some(0);
        }
    }
    let out: Vec<[f32; 3]> = state
        .x
        .iter()
        .map(|p| [p.x as f32, p.y as f32, p.z as f32])
        .collect();
    let (max_strain, mean_strain, max_compression) =
        metrics::edge_strain(&out, &topo.edges, &topo.edge_rest);
    // The solver's time, without the crossing count after it.
    let wall_seconds = start.elapsed().as_secs_f64();
    let crossings = metrics::nonlocal_self_intersections(&out, faces).len();
    Ok(Drape {
        vertices: out,
        faces: faces.to_vec(),
        vertex_labels: vec![0; n],
        label_id: 0,
        held,
        yaw,
        stats: DrapeStats {
            steps: step_no,
            simulated_seconds: step_no as f64 * cfg.dt,
            rest_reached,
            final_max_speed: max_speed,
            final_window_speed: window_speed,
            gripper_joined_step: joined_step,
            max_strain,
            mean_strain,
            max_compression,
            crossings,
            wall_seconds,
        },
    })
}

#[cfg(test)]
mod curl_tests {
    use super::curl;
    use glam::DVec3;

    #[test]
    fn the_curl_bends_the_mid_plane_isometrically_and_keeps_the_layer_gap() {
        let (kappa, axis) = (2.5, 30.0_f64);
        let (sa, ca) = axis.to_radians().sin_cos();
        let u = DVec3::new(0.0, sa, ca);
        let across = DVec3::new(0.0, ca, -sa);
        for &(s1, s2) in &[(0.0, 0.4), (-0.3, 0.5), (0.1, 0.12)] {
            let (a, b) = (curl(u * s1, kappa, axis), curl(u * s2, kappa, axis));
            // The chord of an arc of length |s1 − s2| on a circle of radius 1/κ.
            let chord = 2.0 / kappa * (kappa * (s2 - s1) / 2.0).abs().sin();
            assert!(((a - b).length() - chord).abs() < 1e-12);
            // Along the axis, nothing bends.
            let c = curl(u * s1 + across * 0.2, kappa, axis);
            assert!(((c - a) - across * 0.2).length() < 1e-12);
            // Two layers 3 mm apart stay 3 mm apart, along the cylinder's radius.
            let h = curl(u * s1 + DVec3::X * 0.003, kappa, axis);
            assert!(((h - a).length() - 0.003).abs() < 1e-12);
        }
        // The grasp point stays; κ = 0 and κ → 0 are the flat start.
        assert_eq!(curl(DVec3::ZERO, kappa, axis), DVec3::ZERO);
        let q = DVec3::new(0.001, 0.2, -0.3);
        assert_eq!(curl(q, 0.0, axis), q);
        assert!((curl(q, 1e-9, axis) - q).length() < 1e-9);
    }
}
