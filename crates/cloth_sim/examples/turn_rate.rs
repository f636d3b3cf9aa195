//! The turn rate of a held garment about the vertical through its hold, step by step:
//! `ω_z = L_z / I_z` (`L_z = Σ m (r × v)_z`, `I_z = Σ m (r_x² + r_y²)`, `r` from the hold) — zero
//! in physics when nothing can exert a torque about that line (no gripper), which is what
//! `tests/spin.rs` asserts; with the gripper its fingers can.
//!
//! `cargo run --release -p cloth_sim --example turn_rate -- GARMENT EDGE_M LABEL STEPS [SELF [GRIP]]`
//! (SELF, GRIP: 1 = self-collision, the gripper's shapes; default 1 and 0). Prints ω_z every
//! 100 steps, the largest |ω_z| and the largest after step 200, the steps to rest and the wall
//! time of the drape.
use cloth_sim::gripper::Gripper;
use cloth_sim::sim::{DrapeConfig, Hold, Simulation};
use glam::DVec3;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() < 4 {
        eprintln!("usage: turn_rate GARMENT EDGE_M LABEL STEPS [SELF [GRIP]]");
        std::process::exit(2);
    }
    let edge: f32 = a[1].parse().expect("edge length in metres");
    let label: u32 = a[2].parse().expect("label id");
    let steps: usize = a[3].parse().expect("step budget");
    let flag = |k: usize, default: bool| a.get(k).map_or(default, |s| s == "1");
    let g = cloth_sim::garment::template(&a[0], cloth_sim::Size::M, edge).expect("template");
    let vertex = g
        .labels
        .iter()
        .find(|l| l.id == label)
        .expect("label")
        .vertex;
    let grip = Gripper::default_two_finger();
    let cfg = DrapeConfig {
        self_collision: flag(4, true),
        max_steps: steps,
        ..DrapeConfig::default()
    };
    let hold = if flag(5, false) {
        Hold {
            vertex,
            radius: grip.jaw_radius(),
            gripper: Some(&grip),
        }
    } else {
        Hold {
            vertex,
            radius: 0.0,
            gripper: None,
        }
    };
    let mut sim = Simulation::new(&g.vertices, &g.faces, &g.material, hold, &cfg).expect("drape");
    let (mut worst, mut late) = (0.0f64, 0.0f64);
    while !sim.done() {
        let out = sim.step().expect("step");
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
        let w = lz / iz;
        worst = worst.max(w.abs());
        if out.info.step > 200 {
            late = late.max(w.abs());
        }
        if out.info.step.is_multiple_of(100) {
            println!(
                "step {:5} ω_z {w:+.3e} rad/s, fastest {:.2e} m/s",
                out.info.step, out.info.max_speed
            );
        }
    }
    let d = sim.finish();
    println!(
        "{} {edge} label {label}: largest |ω_z| {worst:.3e} rad/s ({late:.3e} after step 200), {} steps, at rest {}, {:.2} s",
        a[0], d.stats.steps, d.stats.rest_reached, d.stats.wall_seconds
    );
}
