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
//! *Tilt*: with `gripper_tilt_deg` ≠ 0 the gripper's approach direction leans off the vertical
//! ([`crate::gripper::ToolPose`]) and the start laid out in its frame — the held cloth between
//! the pads included — turns with it about the hold point; the garment then swings into its
//! rest against the leaning fingers.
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
//! See `collision`; gripper collision: vertices against the URDF's parry3d shapes.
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
//!
//! # Layout
//! [`Simulation`] is the loop as a value (`simulation`): one [`Simulation::step`] per call,
//! built from its parts — the start (`start`: the hanging frame, curl, the hold), the pick-up
//! phase and the gripper's joining (`pickup`), the rest test (`rest`) and the XPBD step
//! (`solver`, one file per constraint family) on the cloth's [`rest_shape`], with
//! self-collision's pair search in `collision`. [`drape_mesh`] and [`simulate`] run it to the
//! end; [`DrapeConfig`] and its validation are in `config`, the results in `results`, their
//! PLY and OBJ files in `export`, and the measures of a drape in [`metrics`].

mod collision;
mod config;
mod export;
pub mod metrics;
mod pickup;
mod rest;
pub mod rest_shape;
mod results;
mod simulation;
mod solver;
mod start;

pub use config::{DrapeConfig, InitialState, Rotation};
pub use results::{Drape, DrapeStats, Energy, FreeStep, StepInfo};
pub use simulation::{Simulation, StepOutcome};
pub use start::Hold;

use crate::error::{Error, Result};
use crate::garment::Garment;
use crate::gripper::Gripper;
use crate::material::Material;
use glam::DVec3;

/// The revision of the drape's results: bumped by every change that alters any drape (its bits
/// for the same garment, hold, configuration and seed). Datasets record it, so that resuming
/// one refuses to mix drapes of two revisions. 9: the gripper's contacts are projected before
/// the layers'. (A tilted gripper is new, not a change: untilted drapes keep their bits.)
pub const SOLVER_REVISION: u32 = 9;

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

/// Drapes a bare mesh (no labels) held at one vertex: the core of [`drape`].
pub fn drape_mesh(
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    material: &Material,
    hold: Hold,
    cfg: &DrapeConfig,
    mut observer: impl FnMut(&StepInfo),
) -> Result<Drape> {
    Simulation::new(vertices, faces, material, hold, cfg)?.run(|info, _| observer(info))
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
    let sim = Simulation::free(vertices, faces, material, cfg, x0, v0, held)?;
    sim.run(|info, s| {
        observer(&FreeStep {
            step: info.step,
            x: s.positions(),
            v: s.velocities(),
            mass: s.masses(),
        })
    })
}
