//! Tests that the drape is physical: static equilibrium, the analytic hang of a strip,
//! monotone energy decay, strain bounds, no self-intersections, determinism.

use cloth_sim::Category;
use cloth_sim::gripper::Gripper;
use cloth_sim::material::Material;
use cloth_sim::sim::{self, DrapeConfig, Hold, InitialState, metrics};
use cloth_sim::testing as fixtures;

fn square(side: f64, n: usize) -> cloth_sim::Garment {
    let (v, f) = fixtures::grid(side, side, n, n);
    let corner = (n * n - 1) as u32;
    let centre = (n / 2 + n * (n / 2)) as u32;
    fixtures::garment(
        "square",
        Category::Towel,
        v,
        f,
        &[corner, centre],
        Material::knit(),
    )
}

fn horizontal_offset(p: [f64; 3]) -> f64 {
    (p[0] * p[0] + p[1] * p[1]).sqrt()
}

#[test]
fn sim_square_pinned_at_corner_hangs_with_com_below_hold() {
    let g = square(0.3, 16);
    let d = sim::drape(
        &g,
        1,
        &Gripper::default_two_finger(),
        &DrapeConfig::default(),
    )
    .unwrap();
    assert!(d.stats.rest_reached, "{:?}", d.stats);
    // The held grasp point label's vertex hangs at the origin.
    assert_eq!(d.vertices[g.labels[0].vertex as usize], [0.0, 0.0, 0.0]);
    let com = metrics::center_of_mass(&d.vertices, &d.faces, &g.vertices);
    assert!(
        horizontal_offset(com) < 0.01,
        "centre of mass {com:?} not below the hold"
    );
    // A square held at a corner hangs along its diagonal: the COM sits about half the
    // diagonal (0.21 m) below the hold, less what the folds take up.
    assert!(com[2] < -0.15 && com[2] > -0.25, "{com:?}");
    assert_eq!(metrics::count_self_intersections(&d.vertices, &d.faces), 0);
}

#[test]
fn sim_hanging_strip_matches_the_analytic_straight_hang() {
    // 2 cm × 51 cm strip, laid flat along +y and held by its whole top edge, released.
    let (ny, dy) = (35usize, 0.015);
    let len = dy * (ny - 1) as f64;
    let (v, f) = fixtures::grid(0.02, len, 3, ny);
    let m = Material::knit();
    let cfg = DrapeConfig {
        initial: InitialState::Flat,
        ..DrapeConfig::default()
    };
    let hold = Hold {
        vertex: 1,
        radius: 0.0105,
        gripper: None,
    };
    let d = sim::drape_mesh(&v, &f, &m, hold, &cfg, |_| {}).unwrap();
    assert!(d.stats.rest_reached, "{:?}", d.stats);
    assert_eq!(d.held, vec![0, 1, 2]);
    // Analytic hang: straight down, vertex (i, j) at (x_i − x_1, 0, −z(s_j)) where the
    // tension ρ·g·(L − s) per unit width stretches the cloth by ε(s) = ρg(L − s)/E₂ᴅ, so
    // z(s) = s + ρg(Ls − s²/2)/E₂ᴅ. (E₂ᴅ = 1/stretch_compliance; the extension is < 0.2 mm.)
    let e2d = 1.0 / m.stretch_compliance;
    let rho_g = m.density * 9.81;
    let mut worst = 0.0f64;
    for j in 0..ny {
        let s = dy * j as f64;
        let z = -(s + rho_g * (len * s - s * s / 2.0) / e2d);
        for i in 0..3 {
            let p = d.vertices[j * 3 + i];
            let want = [0.01 * i as f64 - 0.01, 0.0, z];
            let err = (0..3)
                .map(|k| (p[k] as f64 - want[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            worst = worst.max(err);
        }
    }
    assert!(
        worst < 2e-3,
        "largest deviation from the analytic hang {worst} m"
    );
}

#[test]
fn sim_soft_strip_locks_at_the_strain_limit() {
    // A strip soft enough that its own weight would stretch the top 10 % (ε(s) = ρg(L − s)/E₂ᴅ)
    // hangs with ε(s) = min(ρg(L − s)/E₂ᴅ, 0.05) once the fabric locks at 5 %.
    // Tethers off: they would hold every vertex at its rest path length from the hold.
    let (ny, dy) = (35usize, 0.015);
    let len = dy * (ny - 1) as f64;
    let (v, f) = fixtures::grid(0.02, len, 3, ny);
    let m = Material {
        stretch_compliance: 1.0 / 15.0,
        strain_limit: 0.05,
        ..Material::knit()
    };
    let cfg = DrapeConfig {
        initial: InitialState::Flat,
        tethers: false,
        ..DrapeConfig::default()
    };
    let hold = Hold {
        vertex: 1,
        radius: 0.0105,
        gripper: None,
    };
    let d = sim::drape_mesh(&v, &f, &m, hold, &cfg, |_| {}).unwrap();
    assert!(d.stats.rest_reached, "{:?}", d.stats);
    // Gauss–Seidel leaves a fraction of a percent where locked edges share vertices.
    assert!(
        d.stats.max_strain < 0.05 + 5e-3,
        "max strain {} past the 5 % limit",
        d.stats.max_strain
    );
    // Where the load exceeds what 5 % can carry elastically (the top half: ρg(L − s)/E₂ᴅ > 0.05
    // for s < L/2), every edge along the strip is locked at the limit.
    let along = |d: &sim::Drape, j: usize| {
        let (a, b) = (d.vertices[j * 3 + 1], d.vertices[(j + 1) * 3 + 1]);
        let l = (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f32>().sqrt() as f64;
        l / dy - 1.0
    };
    for j in 0..(ny - 1) * 2 / 5 {
        let e = along(&d, j);
        assert!(
            (0.045..0.055).contains(&e),
            "edge {j}: strain {e}, want the 5 % lock"
        );
    }
    // Without the limit the top stretches past it.
    let loose = Material {
        strain_limit: 10.0,
        ..m.clone()
    };
    let d = sim::drape_mesh(&v, &f, &loose, hold, &cfg, |_| {}).unwrap();
    assert!(along(&d, 0) > 0.08, "{:?}", d.stats);
}

#[test]
fn sim_square_energy_decreases_monotonically_after_release() {
    // Laid flat, pinned at one corner vertex, released: kinetic + gravitational + elastic
    // energy may only fall (damping and the projections dissipate; nothing injects energy).
    let (v, f) = fixtures::grid(0.3, 0.3, 16, 16);
    let cfg = DrapeConfig {
        initial: InitialState::Flat,
        record_energy: true,
        ..DrapeConfig::default()
    };
    let mut e = Vec::new();
    let hold = Hold {
        vertex: 255,
        radius: 0.0,
        gripper: None,
    };
    let d = sim::drape_mesh(&v, &f, &Material::knit(), hold, &cfg, |s| {
        e.push(s.energy.unwrap().total())
    })
    .unwrap();
    assert!(d.stats.rest_reached, "{:?}", d.stats);
    let drop = e[0] - e[e.len() - 1];
    assert!(
        drop > 0.05,
        "the cloth should lose its potential energy: {drop} J"
    );
    // The release transient: the first steps, while the projections resolve the initial
    // jitter (elastic energy of the 0.1 mm jitter), may wiggle.
    let transient = 5;
    // Tolerance: one XPBD iteration per substep leaves constraint residuals of order
    // F·h²/m (not the F·α of the continuum), so the elastic term C²/2α is measured with noise
    // of that order; measured rises are ≤ 0.2 % of the released energy. Allow 0.5 %.
    let tol = 5e-3 * drop;
    let mut worst = 0.0f64;
    let mut rises = Vec::new();
    for k in transient..e.len() - 1 {
        worst = worst.max(e[k + 1] - e[k]);
        if e[k + 1] - e[k] > tol {
            rises.push((k, e[k + 1] - e[k], e[k]));
        }
    }
    assert!(
        worst <= tol,
        "rises (step, dE, E): {:?}",
        &rises[..rises.len().min(10)]
    );
    assert!(
        worst <= tol,
        "energy rose by {worst} J after the transient (tolerance {tol} J)"
    );
}

#[test]
fn sim_two_layer_pillowcase_strain_and_no_self_intersections() {
    let g = fixtures::pillowcase_garment(0.3, 0.36, 0.02, 0.006, Material::knit());
    assert_eq!(metrics::count_self_intersections(&g.vertices, &g.faces), 0);
    let grip = Gripper::default_two_finger();
    for label in [1, 2, 5] {
        let d = sim::drape(&g, label, &grip, &DrapeConfig::default()).unwrap();
        assert!(d.stats.rest_reached, "label {label}: {:?}", d.stats);
        assert!(d.stats.mean_strain < 0.03, "label {label}: {:?}", d.stats);
        assert!(d.stats.max_strain < 0.10, "label {label}: {:?}", d.stats);
        let (mx, mean, _) = metrics::strain_against(&g.vertices, &d.vertices, &d.faces);
        assert!(
            (mx - d.stats.max_strain).abs() < 1e-9 && (mean - d.stats.mean_strain).abs() < 1e-9
        );
        let com = metrics::center_of_mass(&d.vertices, &d.faces, &g.vertices);
        assert!(
            horizontal_offset(com) < 0.01,
            "label {label}: COM {com:?} {:?}",
            d.stats
        );
        // Zero layers through layers; at most a few grazing pairs one ring apart at a seam
        // crease (the documented tolerance of metrics::nonlocal_self_intersections).
        let bad = metrics::nonlocal_self_intersections(&d.vertices, &d.faces);
        assert!(
            bad.is_empty(),
            "label {label}: {} intersecting pairs, e.g. {:?}",
            bad.len(),
            &bad[..bad.len().min(4)]
        );
        let all = metrics::count_self_intersections(&d.vertices, &d.faces);
        assert!(all <= 4, "label {label}: {all} grazing pairs at seams");
    }
}

#[test]
fn sim_is_bit_identical_for_the_same_seed() {
    let g = square(0.2, 11);
    let grip = Gripper::default_two_finger();
    let cfg = DrapeConfig {
        max_steps: 120,
        ..DrapeConfig::default()
    };
    let a = sim::drape(&g, 2, &grip, &cfg).unwrap();
    let b = sim::drape(&g, 2, &grip, &cfg).unwrap();
    let bits = |d: &sim::Drape| {
        d.vertices
            .iter()
            .flatten()
            .map(|x| x.to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a), bits(&b));
    let c = sim::drape(
        &g,
        2,
        &grip,
        &DrapeConfig {
            seed: 7,
            ..cfg.clone()
        },
    )
    .unwrap();
    assert_ne!(bits(&a), bits(&c), "the seed should change the jitter");
    // The parallel batch gives the same bits as the serial run.
    let batch = sim::drape_labels(&g, &[2, 2], &grip, &cfg);
    for r in batch {
        assert_eq!(bits(&r.unwrap()), bits(&a));
    }
}

#[test]
fn sim_rotating_the_gripper_turns_the_held_cloth() {
    let g = square(0.2, 11);
    let cfg = DrapeConfig {
        rotate_after: Some(sim::Rotation {
            angle_deg: 90.0,
            seconds: 1.0,
        }),
        ..DrapeConfig::default()
    };
    let d = sim::drape(&g, 1, &Gripper::default_two_finger(), &cfg).unwrap();
    assert!(d.stats.rest_reached, "{:?}", d.stats);
    assert!((d.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    let com = metrics::center_of_mass(&d.vertices, &d.faces, &g.vertices);
    assert!(horizontal_offset(com) < 0.01, "{com:?}");
}

#[test]
fn sim_rest_verdict_holds_when_the_drape_goes_on() {
    // The rest window judges net motion, so a drape it calls at rest must not be creeping:
    // simulated one more second (rest made unreachable), no vertex may drift more than
    // rest_speed × 1 s. Shorts (3 cm), hung by a leg opening.
    let g = cloth_sim::garment::template("shorts", cloth_sim::Size::M, 0.03).unwrap();
    let grip = Gripper::default_two_finger();
    let cfg = DrapeConfig::default();
    let d = sim::drape(&g, 10, &grip, &cfg).unwrap();
    assert!(d.stats.rest_reached, "{:?}", d.stats);
    let window = d.stats.final_window_speed.expect("a completed window");
    assert!(window < cfg.rest_speed, "{:?}", d.stats);
    let more = DrapeConfig {
        rest_speed: 1e-12,
        max_steps: d.stats.steps + (1.0 / cfg.dt).round() as usize,
        ..cfg.clone()
    };
    let d2 = sim::drape(&g, 10, &grip, &more).unwrap();
    assert!(!d2.stats.rest_reached);
    let drift = d
        .vertices
        .iter()
        .zip(&d2.vertices)
        .map(|(a, b)| {
            ((0..3)
                .map(|k| (a[k] - b[k]) as f64)
                .map(|x| x * x)
                .sum::<f64>())
            .sqrt()
        })
        .fold(0.0, f64::max);
    assert!(
        drift < cfg.rest_speed * 1.0,
        "drifted {drift:.2e} m in the second after rest"
    );
}

/// A tilted gripper: the held cloth turns with the jaws (its held vertices are the untilted
/// hold's turned by the tilt, to rounding), the garment still swings into the static
/// equilibrium of a body hung from a point — its centre of mass below the hold, where the
/// tilted start had put it 8 cm off — and no cloth sinks into the leaning fingers; the drape
/// differs from the untilted one and records the pose it was held in.
#[test]
fn sim_a_tilted_gripper_holds_the_cloth_turned_and_it_hangs_below_the_hold() {
    let g = fixtures::pillowcase_garment(0.3, 0.36, 0.02, 0.006, Material::knit());
    let grip = Gripper::default_two_finger();
    let straight = DrapeConfig::default();
    let a = sim::drape(&g, 2, &grip, &straight).unwrap();
    for axis in [0.0, 90.0] {
        let cfg = DrapeConfig {
            gripper_tilt_deg: 30.0,
            gripper_tilt_axis_deg: axis,
            ..DrapeConfig::default()
        };
        let d = sim::drape(&g, 2, &grip, &cfg).unwrap();
        assert!(d.stats.rest_reached, "axis {axis}: {:?}", d.stats);
        assert_eq!(d.held, a.held);
        let r = cfg.tool_pose().tilt_rotation();
        for &h in &d.held {
            let p = a.vertices[h as usize];
            let q = r * nalgebra::Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            let t = d.vertices[h as usize];
            let err = ((t[0] as f64 - q.x).powi(2)
                + (t[1] as f64 - q.y).powi(2)
                + (t[2] as f64 - q.z).powi(2))
            .sqrt();
            assert!(err < 1e-6, "axis {axis}: held vertex {h} off by {err}");
        }
        let com = metrics::center_of_mass(&d.vertices, &d.faces, &g.vertices);
        assert!(
            horizontal_offset(com) < 0.015,
            "axis {axis}: COM {com:?} {:?}",
            d.stats
        );
        assert!(com[2] < -0.1, "axis {axis}: {com:?}");
        let sunk = grip.penetration(&d.vertices, d.tool_pose());
        assert!(
            sunk < cfg.thickness,
            "axis {axis}: {sunk} m into the gripper"
        );
        assert_eq!(d.tilt, 30f64.to_radians());
        assert_eq!(d.tilt_axis, axis.to_radians());
        assert!(d.vertices != a.vertices);
    }
    // The start the tilt turned: its centre of mass 8 cm or more off the vertical.
    let start = DrapeConfig {
        gripper_tilt_deg: 30.0,
        max_steps: 1,
        ..DrapeConfig::default()
    };
    let s = sim::drape(&g, 2, &grip, &start).unwrap();
    let com = metrics::center_of_mass(&s.vertices, &s.faces, &g.vertices);
    assert!(horizontal_offset(com) > 0.08, "{com:?}");
}

#[test]
fn sim_a_tilt_out_of_range_is_refused() {
    let g = square(0.2, 5);
    for bad in [-1.0, 61.0, f64::NAN] {
        let cfg = DrapeConfig {
            gripper_tilt_deg: bad,
            ..DrapeConfig::default()
        };
        let e = sim::drape(&g, 1, &Gripper::default_two_finger(), &cfg).unwrap_err();
        assert!(e.to_string().contains("gripper_tilt_deg"), "{e}");
    }
}
