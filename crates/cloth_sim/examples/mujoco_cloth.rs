//! drape's side of the MuJoCo comparison (benches/mujoco_side_by_side.py): the 0.6 m × 0.6 m,
//! 40 × 40-vertex cloth at 200 g/m², laid flat and pinned at one vertex, simulated until the
//! largest vertex speed stays below 1 mm/s. Prints one JSON object (vertices, stats).
//!
//! `cargo run --release -p cloth_sim --example mujoco_cloth -- PIN_VERTEX`
use cloth_sim::material::Material;
use cloth_sim::sim::{self, DrapeConfig, Hold, InitialState};
use cloth_sim::testing as fixtures;

fn main() {
    let pin: u32 = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("pin vertex index"))
        .unwrap_or(41);
    let (v, f) = fixtures::grid(0.6, 0.6, 40, 40);
    // Jersey-like knit at the scenario's 200 g/m².
    let material = Material {
        density: 0.200,
        ..Material::jersey()
    };
    // Optional second argument: the step budget (default 1200 = 20 simulated seconds).
    let max_steps: usize = std::env::args()
        .nth(2)
        .map(|s| s.parse().expect("step budget"))
        .unwrap_or(1200);
    let mut cfg = DrapeConfig {
        initial: InitialState::Flat,
        max_steps,
        ..DrapeConfig::default()
    };
    if std::env::var("SC").is_ok_and(|v| v == "0") {
        cfg.self_collision = false;
    }
    if std::env::var("TE").is_ok_and(|v| v == "0") {
        cfg.tethers = false;
    }
    let mut material = material;
    if let Some(f) = std::env::var("SL").ok().and_then(|v| v.parse().ok()) {
        material.strain_limit = f;
    }
    if let Some(f) = std::env::var("FRIC").ok().and_then(|v| v.parse().ok()) {
        material.friction = f;
    }
    let hold = Hold {
        vertex: pin,
        radius: 0.0,
        gripper: None,
    };
    let every: usize = std::env::var("EVERY")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let d = sim::drape_mesh(&v, &f, &material, hold, &cfg, |s| {
        if every > 0 && s.step % every == 0 {
            eprint!("{}:{:.4} ", s.step, s.max_speed);
        }
    })
    .expect("drape");
    let out = serde_json::json!({
        "rest": v,
        "vertices": d.vertices,
        "faces": d.faces,
        "stats": d.stats,
    });
    println!("{out}");
}
