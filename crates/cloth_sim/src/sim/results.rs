//! What a drape returns, and what an observer sees after every step.

use crate::gripper::ToolPose;
use glam::DVec3;
use serde::{Deserialize, Serialize};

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
    /// Largest edge stretch l/L − 1 at the end (see [`super::metrics::edge_strain`]).
    pub max_strain: f64,
    /// Mean |l/L − 1| over all edges at the end.
    pub mean_strain: f64,
    /// Largest edge compression 1 − l/L at the end.
    pub max_compression: f64,
    /// Layer crossings at the end: triangle pairs far apart on the mesh that intersect
    /// ([`super::metrics::nonlocal_self_intersections`]).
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
    /// The gripper's tilt and its axis, rad ([`ToolPose`]; 0 = straight down).
    #[serde(default)]
    pub tilt: f64,
    #[serde(default)]
    pub tilt_axis: f64,
    pub stats: DrapeStats,
}

impl Drape {
    /// Where the gripper stands at the end: for rendering it with the garment.
    pub fn tool_pose(&self) -> ToolPose {
        ToolPose {
            yaw: self.yaw,
            tilt: self.tilt,
            tilt_axis: self.tilt_axis,
        }
    }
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

/// What [`simulate`](super::simulate)'s observer sees after every step.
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
