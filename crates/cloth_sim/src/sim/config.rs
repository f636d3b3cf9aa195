//! The drape's configuration and its validation.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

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
    /// Tilt of the gripper's approach direction off the vertical, degrees (0 = straight down,
    /// the paper's hold): the gripper and the hanging start with it are turned about the hold
    /// point ([`crate::gripper::ToolPose`]) and the garment swings into its rest from there.
    pub gripper_tilt_deg: f64,
    /// Direction of the horizontal axis the tilt turns about, degrees from the jaws' closing
    /// axis: 0 leans the gripper in the garment's plane, 90 towards one of its layers.
    pub gripper_tilt_axis_deg: f64,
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
    /// Compute kinetic, gravitational and elastic energy every step (for [`StepInfo`](super::StepInfo)).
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
            gripper_tilt_deg: 0.0,
            gripper_tilt_axis_deg: 0.0,
            pickup_seconds: 2.0,
            pickup_damping: 10.0,
            rotate_after: None,
            record_energy: false,
        }
    }
}

impl DrapeConfig {
    /// The gripper's pose at the start (no yaw; the tilt in radians).
    pub fn tool_pose(&self) -> crate::gripper::ToolPose {
        crate::gripper::ToolPose {
            yaw: 0.0,
            tilt: self.gripper_tilt_deg.to_radians(),
            tilt_axis: self.gripper_tilt_axis_deg.to_radians(),
        }
    }

    pub fn validate(&self) -> Result<()> {
        fn bad(field: &str, value: impl ToString, requirement: &str) -> Result<()> {
            Err(Error::invalid(field, value, requirement))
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
        if !(self.gripper_tilt_deg.is_finite() && (0.0..=60.0).contains(&self.gripper_tilt_deg)) {
            return bad(
                "gripper_tilt_deg",
                self.gripper_tilt_deg,
                "must be an angle in [0, 60] degrees (flip the axis for the other side)",
            );
        }
        if !self.gripper_tilt_axis_deg.is_finite() {
            return bad(
                "gripper_tilt_axis_deg",
                self.gripper_tilt_axis_deg,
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
