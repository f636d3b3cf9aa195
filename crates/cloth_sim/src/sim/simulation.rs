//! The drape loop as a value: a [`Simulation`] holds the cloth's state and everything its steps
//! need, and [`Simulation::step`] advances it by one step — the gripper's motion, the collision
//! search and linearisation, the solver's substeps, the divergence check and the rest test, in
//! that order. [`drape_mesh`](super::drape_mesh) and [`simulate`](super::simulate) are drivers
//! over it.

use super::collision::{
    EdgePair, HashGrid, Pair, boundary_edges, find_edge_pairs, find_pairs, rest_thickness,
};
use super::config::{DrapeConfig, InitialState, Rotation};
use super::metrics;
use super::pickup::Pickup;
use super::rest::RestDetector;
use super::rest_shape::{RestShape, v3};
use super::results::{Drape, DrapeStats, StepInfo};
use super::solver::{self, Constraints, Contact, GripperContact, State, StepParams, Tether};
use super::start::{Hold, Start};
use crate::error::{Error, Result};
use crate::gripper::{Gripper, ToolPose};
use crate::material::Material;
use glam::DVec3;
use parry3d::math::Pose;
use parry3d::shape::SharedShape;
use std::time::Instant;

/// What one [`Simulation::step`] did.
#[derive(Clone, Copy, Debug)]
pub struct StepOutcome {
    pub info: StepInfo,
    /// The step completed a rest window with the garment at rest (and any turn of the gripper
    /// done): the drape is over.
    pub at_rest: bool,
}

/// A cloth on the drape's solver, stepped one step at a time.
pub struct Simulation<'a> {
    cfg: DrapeConfig,
    material: Material,
    faces: Vec<[u32; 3]>,
    topo: RestShape,
    cons: Constraints,
    state: State,
    held: Vec<u32>,
    /// The held vertices' positions before any turn of the gripper.
    held_start: Vec<DVec3>,
    tethers: Vec<Tether>,
    thickness: Vec<f64>,
    thick_max: f64,
    gravity: DVec3,
    started: Instant,
    step_no: usize,
    rest_reached: bool,
    /// Largest vertex speed over the last step (the next step's speed cap follows it).
    last_speed: f64,
    max_speed: f64,
    /// Positions at the start of this step and of the previous one.
    x_step_start: Vec<DVec3>,
    x_before: Vec<DVec3>,
    collide: SelfCollision,
    grip: GripperSurfaces<'a>,
    pickup: Pickup,
    turn: Turn,
    rest: RestDetector,
}

/// Self-collision's Verlet lists and this step's linearised contacts.
struct SelfCollision {
    grid: HashGrid,
    stamp: Vec<u32>,
    pairs: Vec<Pair>,
    contacts: Vec<Contact>,
    /// Positions at the last search, and the skin beyond the thickness it searched.
    x_search: Vec<DVec3>,
    skin: f64,
    /// Each vertex's bound on its travel over the step.
    travel: Vec<f64>,
    /// The edges paired with the others (the boundary's, or empty with every edge paired).
    boundary: Vec<[u32; 2]>,
    edge_pairs: Vec<EdgePair>,
    /// With every edge in pairs, only those the step can close are projected (the rest are
    /// tracked once per step).
    active: Vec<u32>,
    stepped_pairs: Vec<EdgePair>,
}

/// The gripper's collision shapes, where the turn has put them.
struct GripperSurfaces<'a> {
    gripper: Option<&'a Gripper>,
    /// Tilted at the start, turned by the turn.
    pose: ToolPose,
    colliders: Vec<(Pose, SharedShape)>,
    /// Distance from the origin within which the shapes lie.
    reach: f64,
    /// Cloth vertices keep half the cloth thickness off the gripper's surfaces.
    gap: f64,
    near: Vec<u32>,
    contacts: Vec<GripperContact>,
}

impl SelfCollision {
    /// Empty lists for `n` vertices: the hash grid's cells hold a vertex's reach over a step
    /// on both sides (twice the thickness plus the step's travel bound, at least 5 mm).
    fn new(cfg: &DrapeConfig, faces: &[[u32; 3]], n: usize) -> Self {
        SelfCollision {
            grid: HashGrid::new((2.0 * (cfg.thickness + cfg.max_step_travel)).max(0.005)),
            stamp: Vec::new(),
            pairs: Vec::new(),
            contacts: Vec::new(),
            x_search: Vec::new(),
            skin: 0.0,
            travel: Vec::with_capacity(n),
            boundary: if cfg.all_edge_pairs {
                Vec::new()
            } else {
                boundary_edges(faces)
            },
            edge_pairs: Vec::new(),
            active: Vec::new(),
            stepped_pairs: Vec::new(),
        }
    }
}

impl<'a> GripperSurfaces<'a> {
    /// The gripper at the configuration's tool pose, not yet placed (see [`Self::place`]).
    fn new(gripper: Option<&'a Gripper>, cfg: &DrapeConfig) -> Self {
        GripperSurfaces {
            gripper,
            pose: cfg.tool_pose(),
            colliders: Vec::new(),
            reach: 0.0,
            gap: 0.5 * cfg.thickness,
            near: Vec::new(),
            contacts: Vec::new(),
        }
    }
}

impl GripperSurfaces<'_> {
    fn place(&mut self, yaw: f64) {
        self.pose.yaw = yaw;
        if let Some(g) = self.gripper {
            self.colliders = g.world_colliders(&self.pose);
            self.reach = self
                .colliders
                .iter()
                .map(|(pose, s)| {
                    let a = s.compute_aabb(pose);
                    (a.mins.length().max(a.maxs.length())) as f64
                })
                .fold(0.0, f64::max);
        }
    }
}

/// The turn of the gripper once the garment is at rest (`DrapeConfig::rotate_after`).
struct Turn {
    rotation: Option<Rotation>,
    /// Steps of the turn done while it is under way.
    rotating: Option<usize>,
    /// The turn is done (or there is none).
    rotated: bool,
}

/// The checked inputs of either start: the configuration, the material and the rest shape
/// built from them.
fn rest_shape(
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    material: &Material,
    cfg: &DrapeConfig,
) -> Result<RestShape> {
    cfg.validate()?;
    material.validate()?;
    RestShape::new(vertices, faces, material)
}

impl<'a> Simulation<'a> {
    /// The drape of a bare mesh held at `hold.vertex` (the hanging or flat start of
    /// `cfg.initial`; the gripper's shapes take part in the hanging start only).
    pub fn new(
        vertices: &[[f32; 3]],
        faces: &[[u32; 3]],
        material: &Material,
        hold: Hold<'a>,
        cfg: &DrapeConfig,
    ) -> Result<Self> {
        let started = Instant::now();
        let topo = rest_shape(vertices, faces, material, cfg)?;
        let n = vertices.len();
        let grasp = hold.vertex as usize;
        if grasp >= n {
            return Err(Error::Mesh(format!(
                "hold vertex {grasp} out of range ({n} vertices)"
            )));
        }
        let rest: Vec<DVec3> = vertices.iter().map(|&p| v3(p)).collect();
        let use_gripper =
            cfg.gripper_collision && cfg.initial == InitialState::Hanging && hold.gripper.is_some();
        let init = Start::held(&topo, &rest, &hold, cfg, use_gripper);
        let gripper = if use_gripper { hold.gripper } else { None };
        Ok(Self::start(
            topo, &rest, faces, material, cfg, init, gripper, started,
        ))
    }

    /// A cloth (rest shape `vertices`) started from the positions `x0` with the velocities
    /// `v0`, the vertices in `held` pinned where they start, no gripper (see
    /// [`simulate`](super::simulate)).
    #[allow(clippy::too_many_arguments)]
    pub fn free(
        vertices: &[[f32; 3]],
        faces: &[[u32; 3]],
        material: &Material,
        cfg: &DrapeConfig,
        x0: &[DVec3],
        v0: &[DVec3],
        held: &[u32],
    ) -> Result<Self> {
        let started = Instant::now();
        let topo = rest_shape(vertices, faces, material, cfg)?;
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
        let init = Start::given(&topo, x0, v0, held);
        Ok(Self::start(
            topo, &rest, faces, material, cfg, init, None, started,
        ))
    }

    /// Everything the steps from `init` need: `gripper` is the gripper whose shapes take part
    /// (the hanging start), if any.
    #[allow(clippy::too_many_arguments)]
    fn start(
        mut topo: RestShape,
        rest: &[DVec3],
        faces: &[[u32; 3]],
        material: &Material,
        cfg: &DrapeConfig,
        init: Start,
        gripper: Option<&'a Gripper>,
        started: Instant,
    ) -> Self {
        let Start { x, v, w, held } = init;
        let n = x.len();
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

        let state = State {
            v,
            prev: x.clone(),
            x,
            w,
        };
        let cons = Constraints::new(
            &topo,
            rest,
            &state.w,
            cfg.dt / cfg.substeps as f64,
            material.strain_limit,
        );
        let collide = SelfCollision::new(cfg, faces, n);
        let mut grip = GripperSurfaces::new(gripper, cfg);
        grip.place(0.0);
        // The step's speed cap follows the last step's largest speed: start it from the initial
        // velocities (zero for the drape) so that a cloth started moving is not braked.
        let last_speed = state
            .v
            .iter()
            .zip(&state.w)
            .filter(|(_, w)| **w > 0.0)
            .map(|(v, _)| v.length())
            .fold(0.0f64, f64::max);
        Self {
            pickup: Pickup::new(cfg, gripper.is_some()),
            turn: Turn {
                rotation: cfg.rotate_after,
                rotating: None,
                rotated: cfg.rotate_after.is_none(),
            },
            rest: RestDetector::new(cfg, n),
            cfg: cfg.clone(),
            material: material.clone(),
            faces: faces.to_vec(),
            topo,
            cons,
            state,
            held,
            held_start,
            tethers,
            thickness,
            thick_max,
            gravity: DVec3::new(0.0, 0.0, -cfg.gravity),
            started,
            step_no: 0,
            rest_reached: false,
            last_speed,
            max_speed: f64::INFINITY,
            x_step_start: Vec::with_capacity(n),
            x_before: Vec::with_capacity(n),
            collide,
            grip,
        }
    }

    /// Positions, m.
    pub fn positions(&self) -> &[DVec3] {
        &self.state.x
    }

    /// Velocities, m/s.
    pub fn velocities(&self) -> &[DVec3] {
        &self.state.v
    }

    /// Lumped vertex masses, kg (a third of each adjacent triangle's mass), held vertices
    /// included.
    pub fn masses(&self) -> &[f64] {
        &self.topo.mass
    }

    /// The vertices attached to the gripper.
    pub fn held(&self) -> &[u32] {
        &self.held
    }

    /// Steps done.
    pub fn step_count(&self) -> usize {
        self.step_no
    }

    /// Gripper yaw about z, rad.
    pub fn yaw(&self) -> f64 {
        self.grip.pose.yaw
    }

    /// The rest test has been met (and any turn of the gripper done).
    pub fn at_rest(&self) -> bool {
        self.rest_reached
    }

    /// At rest or out of steps (`max_steps`).
    pub fn done(&self) -> bool {
        self.rest_reached || self.step_no >= self.cfg.max_steps
    }

    /// Steps until [`done`](Self::done), calling `observer` after every step; then
    /// [`finish`](Self::finish).
    pub fn run(mut self, mut observer: impl FnMut(&StepInfo, &Self)) -> Result<Drape> {
        while !self.done() {
            let out = self.step()?;
            observer(&out.info, &self);
        }
        Ok(self.finish())
    }

    /// Advances by one step: the gripper's turn, the step's collision margin, self-collision
    /// and gripper contacts linearised, the pick-up's join, the solver's substeps, the
    /// divergence check and the rest test. Non-finite or exploding positions are
    /// [`Error::Diverged`].
    pub fn step(&mut self) -> Result<StepOutcome> {
        self.turn_gripper();
        let cfg = &self.cfg;
        let margin = (1.25 * self.last_speed * cfg.dt + cfg.gravity.abs() * cfg.dt * cfg.dt + 1e-4)
            .min(cfg.max_step_travel);
        if cfg.self_collision {
            self.linearise_self_collision(margin);
        }
        self.pickup.update(
            self.step_no,
            &self.state.x,
            &self.state.w,
            &self.topo.edges,
            &self.grip.colliders,
            self.grip.reach,
        );
        self.linearise_gripper(margin);
        std::mem::swap(&mut self.x_before, &mut self.x_step_start);
        self.x_step_start.clear();
        self.x_step_start.extend_from_slice(&self.state.x);
        let blown = self.solve(margin);
        self.step_no += 1;
        if let Some(i) = blown {
            return Err(Error::Diverged {
                step: self.step_no,
                hint: format!("velocity of vertex {i} overflowed; {}", self.check_hint()),
            });
        }
        let (ms, ms2) = self.travel()?;
        let cfg = &self.cfg;
        self.max_speed = ms.sqrt() / cfg.dt;
        self.last_speed = self.max_speed;
        let energy = cfg.record_energy.then(|| {
            metrics::energy(
                &self.topo,
                &self.state.x,
                &self.state.v,
                &self.state.w,
                cfg.gravity,
            )
        });
        let info = StepInfo {
            step: self.step_no,
            max_speed: self.max_speed,
            yaw: self.grip.pose.yaw,
            energy,
        };
        if self.turn.rotating.is_none()
            && self.pickup.joined()
            && self
                .rest
                .observe(&self.state.x, &self.x_step_start, &self.state.w, ms2)
        {
            if self.turn.rotated {
                self.rest_reached = true;
            } else {
                self.turn.rotating = Some(0);
            }
        }
        Ok(StepOutcome {
            info,
            at_rest: self.rest_reached,
        })
    }

    /// The draped mesh and its statistics, as the simulation stands.
    pub fn finish(self) -> Drape {
        let n = self.state.x.len();
        let out: Vec<[f32; 3]> = self
            .state
            .x
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect();
        let (max_strain, mean_strain, max_compression) =
            metrics::edge_strain(&out, &self.topo.edges, &self.topo.edge_rest);
        // The solver's time, without the crossing count after it.
        let wall_seconds = self.started.elapsed().as_secs_f64();
        let crossings = metrics::nonlocal_self_intersections(&out, &self.faces).len();
        Drape {
            vertices: out,
            faces: self.faces,
            vertex_labels: vec![0; n],
            label_id: 0,
            held: self.held,
            yaw: self.grip.pose.yaw,
            tilt: self.grip.pose.tilt,
            tilt_axis: self.grip.pose.tilt_axis,
            stats: DrapeStats {
                steps: self.step_no,
                simulated_seconds: self.step_no as f64 * self.cfg.dt,
                rest_reached: self.rest_reached,
                final_max_speed: self.max_speed,
                final_window_speed: self.rest.window_speed(),
                gripper_joined_step: self.pickup.joined_step(),
                max_strain,
                mean_strain,
                max_compression,
                crossings,
                wall_seconds,
            },
        }
    }

    /// Gripper motion (kinematic) during the turn: the held vertices and the shapes follow it.
    fn turn_gripper(&mut self) {
        let (Some(r), Some(k)) = (self.turn.rotation, self.turn.rotating) else {
            return;
        };
        let dt = self.cfg.dt;
        let total_steps = (r.seconds / dt).ceil().max(1.0) as usize;
        let k = k + 1;
        let yaw = r.angle_deg.to_radians() * (k.min(total_steps) as f64 / total_steps as f64);
        let (sn, cs) = yaw.sin_cos();
        for (h, p0) in self.held.iter().zip(&self.held_start) {
            self.state.x[*h as usize] =
                DVec3::new(cs * p0.x - sn * p0.y, sn * p0.x + cs * p0.y, p0.z);
        }
        self.grip.place(yaw);
        self.turn.rotating = if k >= total_steps { None } else { Some(k) };
        if self.turn.rotating.is_none() {
            self.turn.rotated = true;
            self.rest.restart();
        }
    }

    /// Searches the pair lists again once the Verlet skin is used up, and linearises the
    /// step's vertex–triangle contacts.
    fn linearise_self_collision(&mut self, margin: f64) {
        let cfg = &self.cfg;
        let col = &mut self.collide;
        let x = &self.state.x;
        // Verlet-list skin: the pair lists stay valid while no pair can have closed the
        // gap between the skin and the thickness, i.e. while twice the largest travel
        // since the search plus this step's reach fits in the skin.
        let moved = x
            .iter()
            .zip(&col.x_search)
            .map(|(a, b)| (*a - *b).length_squared())
            .fold(0.0, f64::max)
            .sqrt();
        if col.x_search.is_empty() || 2.0 * (moved + margin) > col.skin {
            col.skin = (2.0 * margin + cfg.thickness.max(1e-3)).min(2.0 * cfg.max_step_travel);
            let radius = self.thick_max + col.skin;
            let faces = &self.faces;
            find_pairs(
                x,
                faces,
                radius,
                &mut col.grid,
                &mut col.stamp,
                &mut col.pairs,
            );
            let edge_set: &[[u32; 2]] = if cfg.all_edge_pairs {
                &self.topo.edges
            } else {
                &col.boundary
            };
            find_edge_pairs(
                x,
                edge_set,
                cfg.all_edge_pairs,
                &self.topo,
                radius,
                &col.grid,
                &mut col.stamp,
                &mut col.edge_pairs,
            );
            col.x_search.clear();
            col.x_search.extend_from_slice(x);
        }
        // Each vertex's travel over the step, bounded as the global margin is, from its
        // own speed.
        col.travel.clear();
        col.travel.extend(self.state.v.iter().map(|v| {
            (1.25 * v.length() * cfg.dt + cfg.gravity.abs() * cfg.dt * cfg.dt + 1e-4).min(margin)
        }));
        solver::linearise_contacts(
            x,
            &self.state.w,
            &self.faces,
            &self.thickness,
            &mut col.pairs,
            self.thick_max + 2.0 * margin,
            &col.travel,
            &mut col.contacts,
        );
    }

    /// The step's gripper contacts: the free vertices within reach of the shapes, once they
    /// have joined.
    fn linearise_gripper(&mut self, margin: f64) {
        let grip = &mut self.grip;
        grip.near.clear();
        if self.pickup.joined() && grip.gripper.is_some() {
            let r = grip.reach + margin + grip.gap;
            let state = &self.state;
            grip.near.extend(
                (0..state.x.len() as u32)
                    .filter(|&i| state.w[i as usize] > 0.0 && state.x[i as usize].length() <= r),
            );
        }
        solver::linearise_gripper(
            &self.state.x,
            &grip.near,
            &grip.colliders,
            2.0 * margin + grip.gap,
            &mut grip.contacts,
        );
    }

    /// The solver's substeps for this step; the first vertex whose velocity overflowed, if any.
    fn solve(&mut self, margin: f64) -> Option<usize> {
        let cfg = &self.cfg;
        let grip = &self.grip;
        let params = StepParams {
            h: cfg.dt / cfg.substeps as f64,
            substeps: cfg.substeps,
            gravity: self.gravity,
            damping: self.pickup.damping(&self.material),
            max_speed: margin / cfg.dt,
            friction: self.material.friction,
            thickness: &self.thickness,
            gripper: &grip.contacts,
            gripper_gap: grip.gap,
            tethers: &self.tethers,
        };
        let col = &mut self.collide;
        if cfg.all_edge_pairs && cfg.self_collision {
            solver::active_edge_pairs(
                &mut col.edge_pairs,
                &self.state.x,
                &self.thickness,
                &col.travel,
                &mut col.active,
            );
            col.stepped_pairs.clear();
            col.stepped_pairs
                .extend(col.active.iter().map(|&k| col.edge_pairs[k as usize]));
            let blown = solver::step(
                &self.cons,
                &mut self.state,
                &params,
                &col.contacts,
                &mut col.stepped_pairs,
            );
            for (ep, &k) in col.stepped_pairs.iter().zip(&col.active) {
                col.edge_pairs[k as usize].side = ep.side;
            }
            blown
        } else {
            solver::step(
                &self.cons,
                &mut self.state,
                &params,
                &col.contacts,
                &mut col.edge_pairs,
            )
        }
    }

    /// The divergence check, and the largest squared travel of a free vertex over this step
    /// and over the last two (the latter judges rest: module docs, "At rest"; infinite until
    /// two steps exist).
    fn travel(&self) -> Result<(f64, f64)> {
        let n = self.state.x.len();
        let mut ms = 0.0f64;
        let mut ms2 = if self.x_before.len() == n {
            0.0f64
        } else {
            f64::INFINITY
        };
        for i in 0..n {
            let p = self.state.x[i];
            if !p.is_finite() || p.length() > 1e3 {
                return Err(Error::Diverged {
                    step: self.step_no,
                    hint: format!(
                        "vertex {i} at ({:.3e}, {:.3e}, {:.3e}); {}",
                        p.x,
                        p.y,
                        p.z,
                        self.check_hint()
                    ),
                });
            }
            if self.state.w[i] > 0.0 {
                ms = ms.max((p - self.x_step_start[i]).length_squared());
                if let Some(b) = self.x_before.get(i) {
                    ms2 = ms2.max((p - *b).length_squared());
                }
            }
        }
        Ok((ms, ms2))
    }

    /// What to check when the run diverges.
    fn check_hint(&self) -> String {
        let (m, cfg) = (&self.material, &self.cfg);
        format!(
            "check the material (density {}, stretch_compliance {}, bend_compliance {}, \
             damping {}), gravity {:e} and dt {}",
            m.density, m.stretch_compliance, m.bend_compliance, m.damping, cfg.gravity, cfg.dt
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::grid;

    /// Stepping by hand and [`Simulation::run`] are the same drape, bit for bit.
    #[test]
    fn stepping_by_hand_is_the_run() {
        let (v, f) = grid(0.2, 0.2, 9, 9);
        let cfg = DrapeConfig {
            initial: InitialState::Flat,
            max_steps: 40,
            ..DrapeConfig::default()
        };
        let m = Material::knit();
        let hold = || Hold {
            vertex: 4,
            radius: 0.0,
            gripper: None,
        };
        let mut seen = Vec::new();
        let run = Simulation::new(&v, &f, &m, hold(), &cfg)
            .unwrap()
            .run(|info, sim| seen.push((info.step, sim.step_count())))
            .unwrap();
        let mut sim = Simulation::new(&v, &f, &m, hold(), &cfg).unwrap();
        assert_eq!(sim.held(), &[4]);
        while !sim.done() {
            let out = sim.step().unwrap();
            assert_eq!(out.info.step, sim.step_count());
            assert_eq!(out.at_rest, sim.at_rest());
        }
        assert_eq!(seen.len(), sim.step_count());
        assert!(seen.iter().all(|&(a, b)| a == b));
        let by_hand = sim.finish();
        assert_eq!(run.vertices, by_hand.vertices);
        assert_eq!(run.stats.steps, by_hand.stats.steps);
    }
}
