//! Quick look at a drape of a generated pillowcase: `cargo run --release --example probe -- W H EDGE LABEL`.
use cloth_sim::gripper::Gripper;
use cloth_sim::material::Material;
use cloth_sim::sim::{self, DrapeConfig, fixtures, metrics};

fn main() {
    let a: Vec<f64> = std::env::args().skip(1).map(|s| s.parse().unwrap()).collect();
    let (w, h, e, label) = (a[0], a[1], a[2], a[3] as u32);
    let g = fixtures::pillowcase_garment(w, h, e, 0.006, Material::knit());
    let mut cfg = DrapeConfig::default();
    if a.len() > 4 { cfg.substeps = a[4] as usize; }
    if a.len() > 5 { cfg.dt = a[5]; }
    let grip = Gripper::default_two_finger();
    let d = sim::drape_with_progress(&g, label, &grip, &cfg, |s| if s.step % 60 == 0 { eprintln!("step {} v {:.4}", s.step, s.max_speed) }).unwrap();
    let com = metrics::center_of_mass(&d.vertices, &d.faces, &g.vertices);
    let t = std::time::Instant::now();
    let si = metrics::count_self_intersections(&d.vertices, &d.faces);
    println!("n {} steps {} rest {} wall {:.2}s strain max {:.4} mean {:.4} com {:?} selfint {} ({:.2}s) held {}",
        g.vertices.len(), d.stats.steps, d.stats.rest_reached, d.stats.wall_seconds, d.stats.max_strain, d.stats.mean_strain, com, si, t.elapsed().as_secs_f64(), d.held.len());
    d.write_obj(std::path::Path::new("/tmp/probe.obj")).unwrap();
}
