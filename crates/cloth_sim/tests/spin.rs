//! A garment held at one point turns about the vertical only if something exerts a torque
//! about the vertical line through the hold. Gravity is parallel to that line, the hold's
//! reaction passes through it, and stretch, bending, strain-limit and tether constraints are
//! internal forces (they act between vertices, or radially from the held one): none of them
//! can start a turn. Without a gripper to rub against, the only candidates are the contacts
//! between the garment's own layers — and they are internal forces too. So a garment held
//! still, without a gripper, must keep its angular momentum about that line at zero.
//!
//! The measure: the rigid turn rate `ω_z = L_z / I_z` of the garment about the vertical
//! through the held vertex (`L_z = Σ m (r × v)_z`, `I_z = Σ m (r_x² + r_y²)`, `r` from the
//! hold). Physics says exactly zero; the solver keeps it to round-off (every family is
//! torque-free about the substep's start positions: `tests/torque_free.rs`), so the bound is
//! 1e-9 rad/s over the whole drape — far below the 1e-3 rad/s a garment could be seen turning
//! at, and far above round-off (≈ 2e-13). The solver that linearised its constraints at the
//! current Gauss–Seidel positions turned these garments at up to 0.14 rad/s.

use cloth_sim::sim::{DrapeConfig, Hold, Simulation};
use glam::DVec3;

/// Largest |ω_z| (rad/s) over `steps` steps (or until at rest) of the shorts held at `label`
/// with no gripper.
fn largest_turn_rate(self_collision: bool, label: u32, steps: usize) -> f64 {
    let g = cloth_sim::garment::template("shorts", cloth_sim::Size::M, 0.03).unwrap();
    let vertex = g.labels.iter().find(|l| l.id == label).unwrap().vertex;
    let cfg = DrapeConfig {
        self_collision,
        max_steps: steps,
        ..DrapeConfig::default()
    };
    let hold = Hold {
        vertex,
        radius: 0.0,
        gripper: None,
    };
    let mut sim = Simulation::new(&g.vertices, &g.faces, &g.material, hold, &cfg).unwrap();
    let mut worst: f64 = 0.0;
    while !sim.done() {
        sim.step().unwrap();
        let pin: DVec3 = sim.positions()[vertex as usize];
        let (mut lz, mut iz) = (0.0, 0.0);
        for ((x, v), &m) in sim
            .positions()
            .iter()
            .zip(sim.velocities())
            .zip(sim.masses())
        {
            let r = *x - pin;
            lz += m * r.cross(*v).z;
            iz += m * (r.x * r.x + r.y * r.y);
        }
        if iz > 0.0 {
            worst = worst.max((lz / iz).abs());
        }
    }
    worst
}

/// Without self-contact: the solver's own constraints start no turn (before: 0.14 rad/s, from
/// the constraints' linearisation and the travel cap).
#[test]
fn a_garment_held_without_self_contact_does_not_turn() {
    let w = largest_turn_rate(false, 1, 400);
    assert!(w < 1e-9, "turn rate {w} rad/s");
}

/// With self-contact and friction between the layers (before: 0.07 rad/s at label 1, 0.08 at
/// label 8).
#[test]
fn a_garment_held_in_self_contact_does_not_turn() {
    for label in [1, 8] {
        let w = largest_turn_rate(true, label, 400);
        assert!(w < 1e-9, "label {label}: turn rate {w} rad/s");
    }
}
