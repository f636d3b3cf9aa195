//! # cloth_sim — garment templates and the drape to rest
//!
//! The first stage of drape (paper §III-A, §III-C; Fig. 2, 4): garments built from 2-D
//! sewing-pattern panels, each with its grasp point labels and geometry table, hung from the
//! gripper at one grasp point label and simulated under gravity with extended position-based
//! dynamics (XPBD, "small steps": Macklin et al. 2019) until they come to rest.
//!
//! Inputs: a [`Garment`] (a built-in template or a user OBJ + labels file), the grasp point
//! label to hold it by, a [`Gripper`] (URDF collision geometry) and a
//! [`DrapeConfig`]. Output: the draped mesh (vertices, faces) as plain
//! arrays plus [`DrapeStats`].
//!
//! World frame: metres, z up, gravity along −z. The gripper's pinch point is the origin: the
//! held label's vertex hangs there (within half a layer gap, along the jaw axis x), the
//! garment below it.
//!
//! Use: [`drape`] (or [`sim::drape_labels`] for several labels in parallel) runs a drape to
//! the end; [`Simulation`] is the same loop one [`step`](Simulation::step) at a time, with the
//! positions, velocities and step count in between.
//!
//! Module layout (one idea each):
//! - [`garment`]: panels, templates, meshing, stitching, grasp point labels, geometry tables,
//!   mesh checks (`garment::topology`), OBJ + labels import/export (`garment::io`).
//! - [`category`]: the garment categories, beneath `garment` and `material` (both use them).
//! - [`material`]: per-material compliance and areal density presets.
//! - [`sim`]: the drape to rest — configuration, [`Simulation`] and its parts (start, pick-up,
//!   rest test), the XPBD step (one file per constraint family), self-collision, the rest
//!   shape the solver works from, metrics and the draped mesh's files.
//! - [`gripper`]: the gripper from URDF (urdf-rs → parry3d shapes): type and pose, URDF,
//!   meshes.
//! - [`obj`]: the Wavefront OBJ reader and writer shared by garments, drapes and the
//!   gripper's meshes.
//! - [`error`]: the crate's one error type.
//! - `testing` (feature `testing`): generated cloths for tests and benches.

pub mod category;
pub mod error;
pub mod garment;
pub mod gripper;
pub mod material;
pub mod obj;
pub mod sim;
#[cfg(any(test, feature = "testing"))]
pub mod testing;

pub use error::{Error, Result};
pub use garment::{Category, Garment, GeometryTable, GraspLabel, Size};
pub use gripper::{Gripper, ToolPose};
pub use material::Material;
pub use sim::{Drape, DrapeConfig, DrapeStats, Hold, Simulation, StepInfo, StepOutcome, drape};
