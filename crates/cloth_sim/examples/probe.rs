//! Quick look at a drape of a generated cloth:
//! `cargo run --release -p cloth_sim --example probe -- KIND W H EDGE LABEL SUBSTEPS SELFCOLL [OUT.obj]`
//! (`--help` prints the usage line).
//!
//! KIND is a template (`sweater`, `jeans`, `shorts`, `tshirt`, `towel`: W and H unused), `pillow`
//! (a W × H pillowcase) or anything else (a W × H square grid held by a corner or its centre);
//! EDGE is the edge length (m), SELFCOLL > 0 turns self-collision on. The draped mesh is
//! written to OUT.obj (default `out/probe.obj`, its folder created).
//!
//! Environment knobs, for experiments: GC, TE (gripper collision, tethers: 0 = off), EE (1:
//! every edge in edge–edge pairs), DT,
//! MAXSTEPS, TRAVEL (max step travel), FLAT, JAW; material DAMP, SL (strain limit), FRIC, STR
//! (stretch compliance), RHO (density), BEND (bend compliance); EVERY (progress period, steps),
//! ENERGY (record energies), ONCE (skip the second run that finds the fastest vertices, and
//! everything after it: the OBJ is not written then).
//!
//! Prints the drape statistics, the stretch / flat-bend / fold-bend energy split at the end,
//! the vertices that moved most over the last step and the most strained edges.
//!
//! The energies are XPBD's constraint potentials, `E = ½ C² / α` per constraint with `C` the
//! constraint value (stretch: `|x_j − x_i| − L`; bend: the dihedral angle's change from rest,
//! wrapped to (−π, π]) and `α` its compliance; a hinge counts as "flat" when its rest angle
//! is under 0.05 rad and as a fold (a seam's crease) otherwise.
use cloth_sim::Garment;
use cloth_sim::gripper::Gripper;
use cloth_sim::material::Material;
use cloth_sim::sim::{self, Drape, DrapeConfig, metrics};
use cloth_sim::testing as fixtures;
use std::path::PathBuf;

const USAGE: &str =
    "usage: probe KIND W H EDGE LABEL SUBSTEPS SELFCOLL [OUT.obj]   (default OUT: out/probe.obj)";

/// The command line: the cloth, the hold, the solver switches and where the drape goes.
struct Args {
    kind: String,
    width: f64,
    height: f64,
    edge: f64,
    label: u32,
    substeps: usize,
    self_collision: bool,
    out: PathBuf,
}

/// Parses the command line, or prints the usage line and exits (status 0 for `--help`, 2
/// for a malformed line).
fn parse_args() -> Args {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "--help" || a == "-h") {
        println!("{USAGE}");
        std::process::exit(0);
    }
    if !(7..=8).contains(&args.len()) {
        eprintln!("{USAGE}");
        std::process::exit(2);
    }
    let num = |i: usize| -> f64 {
        args[i].parse().unwrap_or_else(|_| {
            eprintln!("argument {i} ({:?}) is not a number\n{USAGE}", args[i]);
            std::process::exit(2)
        })
    };
    Args {
        kind: args[0].clone(),
        width: num(1),
        height: num(2),
        edge: num(3),
        label: num(4) as u32,
        substeps: num(5) as usize,
        self_collision: num(6) > 0.0,
        out: args
            .get(7)
            .map_or_else(|| PathBuf::from("out/probe.obj"), PathBuf::from),
    }
}

/// An experiment knob from the environment (unset or unparsable: `None`).
fn env(k: &str) -> Option<f64> {
    std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok())
}

/// The cloth to drape: a template, a pillowcase or a square grid (held by a corner, label 1,
/// or its centre, label 2).
fn build_cloth(a: &Args) -> Garment {
    let (w, h, e) = (a.width, a.height, a.edge);
    match a.kind.as_str() {
        "sweater" | "jeans" | "shorts" | "tshirt" | "towel" => {
            cloth_sim::garment::template(&a.kind, cloth_sim::Size::M, e as f32).unwrap()
        }
        "pillow" => fixtures::pillowcase_garment(w, h, e, 0.006, Material::knit()),
        _ => {
            let nx = (w / e).round() as usize + 1;
            let ny = (h / e).round() as usize + 1;
            let (v, f) = fixtures::grid(w, h, nx, ny);
            let corner = (ny * nx - 1) as u32;
            fixtures::garment(
                "sq",
                cloth_sim::Category::Towel,
                v,
                f,
                &[corner, (nx / 2 + nx * (ny / 2)) as u32],
                Material::knit(),
            )
        }
    }
}

/// The solver configuration: the command line's substeps and self-collision, then the
/// environment's knobs.
fn drape_config(a: &Args) -> DrapeConfig {
    let mut cfg = DrapeConfig {
        substeps: a.substeps,
        self_collision: a.self_collision,
        ..DrapeConfig::default()
    };
    if let Some(v) = env("GC") {
        cfg.gripper_collision = v > 0.0;
    }
    if let Some(v) = env("TE") {
        cfg.tethers = v > 0.0;
    }
    if let Some(v) = env("EE") {
        cfg.all_edge_pairs = v > 0.0;
    }
    cfg.record_energy = std::env::var("ENERGY").is_ok();
    if let Some(v) = env("MAXSTEPS") {
        cfg.max_steps = v as usize;
    }
    if let Some(v) = env("TRAVEL") {
        cfg.max_step_travel = v;
    }
    if let Some(v) = env("DT") {
        cfg.dt = v;
    }
    if let Some(v) = env("FLAT")
        && v > 0.0
    {
        cfg.initial = sim::InitialState::Flat;
    }
    cfg
}

/// The environment's material knobs, over the cloth's own material.
fn override_material(g: &mut Garment) {
    if let Some(v) = env("DAMP") {
        g.material.damping = v;
    }
    if let Some(v) = env("SL") {
        g.material.strain_limit = v;
    }
    if let Some(v) = env("FRIC") {
        g.material.friction = v;
    }
    if let Some(v) = env("STR") {
        g.material.stretch_compliance = v;
    }
    if let Some(v) = env("RHO") {
        g.material.density = v;
    }
    if let Some(v) = env("BEND") {
        g.material.bend_compliance = v;
    }
}

/// The drape, with a progress line every EVERY steps (default 60) on stderr.
fn drape_with_progress(g: &Garment, a: &Args, grip: &Gripper, cfg: &DrapeConfig) -> Drape {
    sim::drape_with_progress(g, a.label, grip, cfg, |s| {
        if s.step
            % std::env::var("EVERY")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(60)
            == 0
        {
            eprintln!(
                "step {} v {:.4} E {:?}",
                s.step,
                s.max_speed,
                s.energy
                    .map(|e| (e.kinetic, e.gravitational, e.elastic, e.total()))
            )
        }
    })
    .unwrap()
}

/// One line of drape statistics.
fn print_stats(g: &Garment, d: &Drape) {
    let com = metrics::center_of_mass(&d.vertices, &d.faces, &g.vertices);
    let si = metrics::count_self_intersections(&d.vertices, &d.faces);
    println!(
        "n {} steps {} rest {} wall {:.2}s strain max {:.4} mean {:.4} com {:?} selfint {} held {}",
        g.vertices.len(),
        d.stats.steps,
        d.stats.rest_reached,
        d.stats.wall_seconds,
        d.stats.max_strain,
        d.stats.mean_strain,
        com,
        si,
        d.held.len()
    );
}

/// The elastic energy at the end split into stretch, flat bending and fold bending (the
/// module header's `½ C² / α`), and the 12 hinges holding the most of it.
fn print_energy_split(g: &Garment, d: &Drape) {
    use cloth_sim::sim::rest_shape::{RestShape, dihedral, v3, wrap_angle};
    let topo = RestShape::new(&g.vertices, &g.faces, &g.material).unwrap();
    let x: Vec<glam::DVec3> = d.vertices.iter().map(|&p| v3(p)).collect();
    let mut es = 0.0;
    for (k, e) in topo.edges.iter().enumerate() {
        let c = (x[e[1] as usize] - x[e[0] as usize]).length() - topo.edge_rest[k];
        es += 0.5 * c * c / topo.edge_compliance[k];
    }
    let mut hb: Vec<(f64, usize, f64, f64)> = Vec::new();
    let (mut ef, mut efold) = (0.0, 0.0);
    for (k, h) in topo.hinges.iter().enumerate() {
        if let Some((t, _)) = dihedral(h.map(|i| x[i as usize])) {
            let c = wrap_angle(t - topo.hinge_rest[k]);
            let e = 0.5 * c * c / topo.hinge_compliance[k];
            if topo.hinge_rest[k].abs() < 0.05 {
                ef += e
            } else {
                efold += e
            }
            hb.push((e, k, topo.hinge_rest[k], t));
        }
    }
    hb.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!("E stretch {es:.4} flat-bend {ef:.4} fold-bend {efold:.4}");
    for (e, k, r, t) in hb.iter().take(12) {
        let h = topo.hinges[*k];
        println!(
            "  hinge {k} {:?} E {e:.4} rest {r:.3} now {t:.3} at {:?} restpos {:?}",
            h, d.vertices[h[0] as usize], g.vertices[h[0] as usize]
        );
    }
}

/// The vertices that still moved over the last step: the drape is run again one step
/// shorter (`d2`) and compared with `d` vertex by vertex — the places that keep the drape
/// from resting.
fn print_fastest_vertices(g: &Garment, d: &Drape, d2: &Drape) {
    let moved = |i: usize| -> f32 {
        (0..3)
            .map(|k| (d.vertices[i][k] - d2.vertices[i][k]).powi(2))
            .sum::<f32>()
            .sqrt()
    };
    let mut best = (0.0f32, 0usize);
    for i in 0..d.vertices.len() {
        let dd = moved(i);
        if dd > best.0 {
            best = (dd, i);
        }
    }
    let mut fast: Vec<(f32, usize)> = (0..d.vertices.len())
        .map(|i| (moved(i), i))
        .filter(|p| p.0 > 0.002)
        .collect();
    fast.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!("{} vertices moved > 2 mm in the last step", fast.len());
    for (dd, i) in fast.iter().take(40) {
        println!(
            "  v {i} {dd:.4} rest {:?} now {:?}",
            g.vertices[*i], d.vertices[*i]
        );
    }
    println!(
        "fastest vertex {} moved {:.5} at {:?} rest {:?}",
        best.1, best.0, d.vertices[best.1], g.vertices[best.1]
    );
}

/// The 5 most strained edges (`length / rest length − 1`, every face's three edges).
fn print_most_strained_edges(g: &Garment, d: &Drape) {
    let mut es: Vec<(f64, [u32; 2])> = Vec::new();
    for f in &d.faces {
        for k in 0..3 {
            let (a, b) = (f[k] as usize, f[(k + 1) % 3] as usize);
            let l = |x: &Vec<[f32; 3]>| {
                ((0..3).map(|c| (x[a][c] - x[b][c]).powi(2)).sum::<f32>() as f64).sqrt()
            };
            es.push((l(&d.vertices) / l(&g.vertices) - 1.0, [a as u32, b as u32]));
        }
    }
    es.sort_by(|x, y| y.0.total_cmp(&x.0));
    for (st, e) in es.iter().take(5) {
        let p = d.vertices[e[0] as usize];
        println!(
            "strain {:.3} edge {:?} at {:?} held {}",
            st,
            e,
            p,
            d.held.contains(&e[0]) || d.held.contains(&e[1])
        );
    }
}

/// The non-local self-intersections (layers through layers), the first 8 pairs, and
/// parry's distance between the first pair's triangles as a cross-check.
fn print_self_intersections(g: &Garment, d: &Drape) {
    println!(
        "nonlocal {}",
        metrics::nonlocal_self_intersections(&d.vertices, &d.faces).len()
    );
    let pairs = metrics::nonlocal_self_intersections(&d.vertices, &d.faces);
    for &(a, b) in pairs.iter().take(8) {
        let fa = d.faces[a as usize];
        let fb = d.faces[b as usize];
        println!(
            "pair {:?} {:?} z {:.3} {:.3} rest {:?} {:?}",
            fa,
            fb,
            d.vertices[fa[0] as usize][2],
            d.vertices[fb[0] as usize][2],
            g.vertices[fa[0] as usize],
            g.vertices[fb[0] as usize]
        );
    }
    if let Some(&(a, b)) = pairs.first() {
        use parry3d::math::{Pose, Vector};
        let t = |f: [u32; 3]| {
            let p = |i: u32| {
                let v = d.vertices[i as usize];
                Vector::new(v[0], v[1], v[2])
            };
            parry3d::shape::Triangle::new(p(f[0]), p(f[1]), p(f[2]))
        };
        let (ta, tb) = (t(d.faces[a as usize]), t(d.faces[b as usize]));
        println!(
            "parry distance {:?}",
            parry3d::query::distance(&Pose::IDENTITY, &ta, &Pose::IDENTITY, &tb)
        );
        println!("A {:?}\nB {:?}", ta, tb);
    }
}

/// The draped mesh as OBJ, its folder created first.
fn write_drape(d: &Drape, out: &std::path::Path) {
    if let Some(dir) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).unwrap();
    }
    d.write_obj(out).unwrap();
    eprintln!("wrote {}", out.display());
}

fn main() {
    let a = parse_args();
    let mut g = build_cloth(&a);
    println!(
        "rest selfint {}",
        metrics::count_self_intersections(&g.vertices, &g.faces)
    );
    let cfg = drape_config(&a);
    override_material(&mut g);
    let mut grip = Gripper::default_two_finger();
    if let Some(v) = env("JAW") {
        grip = grip.with_jaw_depth(v).unwrap();
    }
    let d = drape_with_progress(&g, &a, &grip, &cfg);
    print_stats(&g, &d);
    print_energy_split(&g, &d);
    if std::env::var("ONCE").is_ok() {
        return;
    }
    let mut c2 = cfg.clone();
    c2.max_steps = d.stats.steps - 1;
    let d2 = sim::drape(&g, a.label, &grip, &c2).unwrap();
    print_fastest_vertices(&g, &d, &d2);
    print_most_strained_edges(&g, &d);
    print_self_intersections(&g, &d);
    write_drape(&d, &a.out);
}
