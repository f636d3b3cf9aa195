//! Drapes every grasp point label (or a given list) of a template and prints one line of
//! statistics per drape plus a summary — how the solver's defaults are checked across holds.
//!
//! `cargo run --release -p cloth_sim --example sweep -- GARMENT EDGE_M [LABEL,LABEL,…]`
use cloth_sim::gripper::Gripper;
use cloth_sim::sim::{self, DrapeConfig, metrics};

/// An experiment knob from the environment (unset or unparsable: `None`).
fn env<T: std::str::FromStr>(name: &str) -> Option<T> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

/// The template's material with the environment's knobs over it.
fn override_material(g: &mut cloth_sim::Garment) {
    // BEND=compliance (1/(N·m)): the material's bending compliance, for experiments.
    if let Some(b) = env::<f64>("BEND") {
        g.material.bend_compliance = b;
    }
    // DAMP=rate (1/s): the material's damping, for experiments.
    if let Some(c) = env::<f64>("DAMP") {
        g.material.damping = c;
    }
    // FRIC=μ: the material's friction coefficient, for experiments.
    if let Some(f) = env::<f64>("FRIC") {
        g.material.friction = f;
    }
}

/// The gripper: the default two-finger one, or the environment's.
fn gripper_from_env() -> Gripper {
    // URDF=path: another gripper (tool link `tool0`), for experiments.
    let mut grip = match std::env::var("URDF") {
        Ok(p) => Gripper::from_urdf(std::path::Path::new(&p), "tool0", None).expect("gripper"),
        Err(_) => Gripper::default_two_finger(),
    };
    // JAW=depth (m): the pads also clamp the cloth between them up to this height.
    if let Some(j) = env::<f64>("JAW") {
        grip = grip.with_jaw_depth(j).expect("jaw depth");
    }
    grip
}

/// The solver's defaults with the environment's knobs over them.
fn drape_config_from_env() -> DrapeConfig {
    let mut cfg = DrapeConfig::default();
    // REST_STEPS=n: the rest window, for experiments.
    if let Some(r) = env("REST_STEPS") {
        cfg.rest_steps = r;
    }
    // SUBSTEPS=n, MAXSTEPS=n: the solver's substeps and step budget, for experiments.
    if let Some(n) = env("SUBSTEPS") {
        cfg.substeps = n;
    }
    if let Some(n) = env("MAXSTEPS") {
        cfg.max_steps = n;
    }
    // SEED=n: the initial jitter's seed (another sample of the drapes' chaotic paths to rest).
    if let Some(n) = env("SEED") {
        cfg.seed = n;
    }
    // PICKUP=seconds: the longest pick-up phase, for experiments.
    if let Some(t) = env("PICKUP") {
        cfg.pickup_seconds = t;
    }
    // EE=1: edge–edge proximities between every two edges (`DrapeConfig::all_edge_pairs`).
    if std::env::var("EE").is_ok_and(|v| v == "1") {
        cfg.all_edge_pairs = true;
    }
    // TE=0: no long-range attachments (tethers), for experiments.
    if std::env::var("TE").is_ok_and(|v| v == "0") {
        cfg.tethers = false;
    }
    // GC=0: no gripper collision, for experiments.
    if std::env::var("GC").is_ok_and(|v| v == "0") {
        cfg.gripper_collision = false;
    }
    cfg
}

/// The sweep's running totals, for the summary line.
#[derive(Default)]
struct Totals {
    at_rest: usize,
    cpu: f64,
    worst_strain: f64,
    with_isect: usize,
}

/// One drape's line of statistics; adds it to the totals.
fn report_drape(l: u32, d: &sim::Drape, g: &cloth_sim::Garment, grip: &Gripper, t: &mut Totals) {
    let si = metrics::count_self_intersections(&d.vertices, &d.faces);
    // Layers through layers (metrics::nonlocal_self_intersections: crease grazing at the
    // seams left out); those within 6 cm of the hold are in the jaws.
    let pairs = metrics::nonlocal_self_intersections(&d.vertices, &d.faces);
    // Intersections within 6 cm of the hold (the jaws) are told apart from the rest.
    let nonlocal = pairs.len();
    // …and those above the hold (cloth that stood above the grasp point and fell over the
    // gripper).
    let above = pairs
        .iter()
        .filter(|&&(a, b)| {
            [a, b].iter().all(|&t| {
                d.faces[t as usize]
                    .iter()
                    .all(|&v| d.vertices[v as usize][2] > 0.0)
            })
        })
        .count();
    let near = pairs
        .iter()
        .filter(|&&(a, b)| {
            [a, b].iter().any(|&t| {
                d.faces[t as usize].iter().any(|&v| {
                    let p = d.vertices[v as usize];
                    (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() < 0.06
                })
            })
        })
        .count();
    // Cloth inside the gripper's fingers (mm).
    let sunk = grip.penetration(&d.vertices, d.tool_pose()) * 1e3;
    let com = metrics::center_of_mass(&d.vertices, &d.faces, &g.vertices);
    println!(
        "label {l:3} steps {:4} joined {:>4} rest {:5} wall {:6.2}s strain max {:.3} mean {:.4} com_xy {:.1} mm selfint {si}, non-local {nonlocal} ({near} at the jaws, {above} above the hold) in fingers {sunk:.2} mm",
        d.stats.steps,
        d.stats
            .gripper_joined_step
            .map_or("-".to_string(), |k| k.to_string()),
        d.stats.rest_reached,
        d.stats.wall_seconds,
        d.stats.max_strain,
        d.stats.mean_strain,
        1e3 * com[0].hypot(com[1]),
    );
    t.at_rest += d.stats.rest_reached as usize;
    t.cpu += d.stats.wall_seconds;
    t.worst_strain = t.worst_strain.max(d.stats.max_strain);
    t.with_isect += (!pairs.is_empty()) as usize;
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() < 2 {
        eprintln!("usage: sweep GARMENT EDGE_M [LABEL,LABEL,…]");
        std::process::exit(2);
    }
    let edge: f32 = a[1].parse().expect("edge length in metres");
    let mut g = cloth_sim::garment::template(&a[0], cloth_sim::Size::M, edge).expect("template");
    override_material(&mut g);
    let labels: Vec<u32> = match a.get(2) {
        Some(l) => l.split(',').map(|s| s.parse().expect("label id")).collect(),
        None => g.labels.iter().map(|l| l.id).collect(),
    };
    let grip = gripper_from_env();
    let cfg = drape_config_from_env();
    let t = std::time::Instant::now();
    let drapes = sim::drape_labels(&g, &labels, &grip, &cfg);
    let wall = t.elapsed().as_secs_f64();
    let mut totals = Totals::default();
    for (l, d) in labels.iter().zip(drapes) {
        let d = d.expect("drape");
        // OUT=dir: also write each draped mesh as OBJ.
        if let Ok(dir) = std::env::var("OUT") {
            let path = std::path::Path::new(&dir).join(format!("{}_{l:03}.obj", a[0]));
            d.write_obj(&path).expect("write OBJ");
        }
        report_drape(*l, &d, &g, &grip, &mut totals);
    }
    let Totals {
        at_rest,
        cpu,
        worst_strain,
        with_isect,
    } = totals;
    println!(
        "{} {} labels: {at_rest} at rest, {with_isect} with non-local self-intersections, worst strain {worst_strain:.3}, \
         {cpu:.1} s of drape time, {wall:.1} s wall",
        a[0],
        labels.len()
    );
}
