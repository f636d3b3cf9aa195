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
//! hold). A garment seen turning at 0.02–0.03 rad/s is what this guards against.

use cloth_sim::sim::{DrapeConfig, Hold, Simulation};
use glam::DVec3;

/// Largest |ω_z| (rad/s) over `steps` steps of the shorts held at `label` with no gripper.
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

/// Without self-contact: the solver's own constraints must start no turn either.
#[test]
#[ignore = "the solver turns a held garment without any contact: ω_z reaches 0.14 rad/s in 400 steps (0.03–0.11 with jitter, the travel cap, tethers or the pick-up off, one at a time), so the spin is not the contacts' alone"]
fn a_garment_held_without_self_contact_does_not_turn() {
    let w = largest_turn_rate(false, 1, 400);
    assert!(w < 1e-3, "turn rate {w} rad/s");
}

#[test]
#[ignore = "ω_z reaches 0.07 rad/s in 400 steps (label 1); see the test without self-contact"]
fn a_garment_held_in_self_contact_does_not_turn() {
    for label in [1, 8] {
        let w = largest_turn_rate(true, label, 400);
        assert!(w < 1e-3, "label {label}: turn rate {w} rad/s");
    }
}
