//! Every constraint family of the step, projected alone on a randomly posed cloth with random
//! masses, conserves linear momentum and angular momentum about every point to round-off —
//! except where a body outside the cloth acts, and there the change is that body's impulse.
//!
//! The solver's velocities are `v = (x − x₀)/h` (x₀: the substep's start), so the state's
//! momenta are `P = Σ m v` and `L_p = Σ m (x − p) × v`; a projection that moves `x` by `Δx`
//! changes them by `ΔP = Σ m Δx / h` and `ΔL_p = Σ m (x₀ − p) × Δx / h`. The internal families
//! (stretch, bending, strain limit, contacts between the cloth's own layers with or without
//! friction, edge–edge) must give `ΔP = 0` and `ΔL_p = 0` for all p when nothing is held. A
//! held vertex h (infinite mass) takes a reaction `−ΔP` at its position, so with a hold the
//! balance is `ΔL_p = (x₀_h − p) × ΔP`, for every p; tethers (which pull towards the hold)
//! are checked that way. The gripper's impulse on each vertex must lie in its contact's
//! Coulomb cone. The air drag and the travel cap are a drag uniform over the cloth: they
//! scale `P` and `L_p` by one common factor.
//!
//! Tolerance: relative 1e-10 of `Σ m |x₀ − p| |Δx| / h`, the size of the moments involved.

use cloth_sim::material::Material;
use cloth_sim::testing::{self as fixtures, Family, Probe};
use glam::{DQuat, DVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const H: f64 = 1.0 / 1200.0;
const THICK: f64 = 0.003;

/// A pillowcase (two layers 4 mm apart, seams folded at rest) turned and moved rigidly, each
/// vertex displaced by up to 1.5 mm (the substep's start `x₀`) and then by up to 2 mm more
/// (its current position `x`), with masses between 0.5 and 2 times 0.1 g.
struct Posed {
    v: Vec<[f32; 3]>,
    f: Vec<[u32; 3]>,
    mass: Vec<f64>,
    x0: Vec<DVec3>,
    x: Vec<DVec3>,
}

fn posed(seed: u64, centre: DVec3) -> Posed {
    let (v, f) = fixtures::pillowcase(0.09, 0.09, 0.015, 0.004);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let jitter = |a: f64, rng: &mut ChaCha8Rng| {
        DVec3::new(
            rng.random_range(-a..a),
            rng.random_range(-a..a),
            rng.random_range(-a..a),
        )
    };
    let turn = DQuat::from_axis_angle(DVec3::new(0.3, -0.7, 0.4).normalize(), 0.9);
    let mid = DVec3::new(0.045, 0.045, 0.0);
    let x0: Vec<DVec3> = v
        .iter()
        .map(|p| {
            let p = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            turn * (p - mid) + centre + jitter(0.0015, &mut rng)
        })
        .collect();
    let x: Vec<DVec3> = x0.iter().map(|p| *p + jitter(0.002, &mut rng)).collect();
    let mass: Vec<f64> = (0..v.len())
        .map(|_| 1e-4 * rng.random_range(0.5..2.0))
        .collect();
    Posed { v, f, mass, x0, x }
}

/// Points to take moments about: the origin, a far point and a few random ones.
fn points() -> Vec<DVec3> {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let mut p = vec![DVec3::ZERO, DVec3::new(3.0, -2.0, 5.0)];
    p.extend((0..3).map(|_| {
        DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
    }));
    p
}

/// The momentum change of the free vertices when `x` becomes `y` (module docs), and the scale
/// `Σ m |x₀ − p| |Δx| / h` of the moments involved.
fn change(c: &Posed, held: &[u32], y: &[DVec3], p: DVec3) -> (DVec3, DVec3, f64, f64) {
    let (mut dp, mut dl, mut sp, mut sl) = (DVec3::ZERO, DVec3::ZERO, 0.0, 0.0);
    for i in 0..c.x.len() {
        if held.contains(&(i as u32)) {
            continue;
        }
        let j = (y[i] - c.x[i]) * (c.mass[i] / H);
        dp += j;
        dl += (c.x0[i] - p).cross(j);
        sp += j.length();
        sl += (c.x0[i] - p).length() * j.length();
    }
    (dp, dl, sp, sl)
}

/// Projects `family` alone and checks the balance about every point; returns how far it
/// moved the cloth (so that a family with nothing to do cannot pass unnoticed).
fn check_balance(family: Family, held: &[u32], material: &Material, seed: u64) -> f64 {
    let c = posed(seed, DVec3::new(0.2, -0.1, 0.3));
    let probe = Probe::new(&c.v, &c.f, material, &c.mass, held, H, THICK, None).unwrap();
    let y = probe.project(family, &c.x0, &c.x, f64::INFINITY);
    for p in points() {
        let (dp, dl, sp, sl) = change(&c, held, &y, p);
        let reaction = match held.first() {
            Some(&h) => (c.x0[h as usize] - p).cross(dp),
            None => {
                assert!(
                    dp.length() <= 1e-10 * sp,
                    "{family:?}: ΔP {dp} (scale {sp:e})"
                );
                DVec3::ZERO
            }
        };
        let err = (dl - reaction).length();
        assert!(
            err <= 1e-10 * sl,
            "{family:?} held {held:?} about {p}: ΔL − (x₀_h − p) × ΔP = {err:e} (scale {sl:e})"
        );
    }
    c.x.iter().zip(&y).map(|(a, b)| (*a - *b).length()).sum()
}

fn knit() -> Material {
    Material::knit()
}

/// Stretch, bending and the strain limit, free and held at a corner; each moves the cloth.
#[test]
fn stretch_bending_and_the_strain_limit_are_torque_free() {
    for family in [Family::Stretch, Family::Bending, Family::StrainLimit] {
        for held in [&[][..], &[0][..]] {
            for seed in 0..3 {
                let moved = check_balance(family, held, &knit(), seed);
                assert!(moved > 1e-4, "{family:?}: moved {moved}");
            }
        }
    }
}

/// Tethers pull towards the hold: all their reaction is the hold's.
#[test]
fn tethers_act_through_the_hold() {
    for seed in 0..3 {
        let c = posed(seed, DVec3::ZERO);
        // Stretch the cloth by 10 % about the held vertex, so that tethers are taut.
        let stretched = Posed {
            x: c.x.iter().map(|p| c.x0[0] + (*p - c.x0[0]) * 1.1).collect(),
            ..c
        };
        let probe = Probe::new(
            &stretched.v,
            &stretched.f,
            &knit(),
            &stretched.mass,
            &[0],
            H,
            THICK,
            None,
        )
        .unwrap();
        let y = probe.project(Family::Tethers, &stretched.x0, &stretched.x, f64::INFINITY);
        let moved: f64 = y
            .iter()
            .zip(&stretched.x)
            .map(|(a, b)| (*a - *b).length())
            .sum();
        assert!(moved > 1e-3, "tethers moved {moved}");
        for p in points() {
            let (dp, dl, _, sl) = change(&stretched, &[0], &y, p);
            let err = (dl - (stretched.x0[0] - p).cross(dp)).length();
            assert!(err <= 1e-10 * sl, "about {p}: {err:e} (scale {sl:e})");
        }
    }
}

/// Vertex–triangle contacts (without and with friction) and edge–edge contacts between the
/// layers are internal: no momentum, no moment, free or held.
#[test]
fn self_contacts_with_and_without_friction_are_torque_free() {
    let c = posed(0, DVec3::ZERO);
    let probe = Probe::new(&c.v, &c.f, &knit(), &c.mass, &[], H, THICK, None).unwrap();
    let (vt, ee, _) = probe.contact_counts(&c.x0);
    assert!(
        vt > 50 && ee > 50,
        "{vt} vertex–triangle, {ee} edge–edge contacts"
    );
    for family in [Family::VertexTriangle, Family::Friction, Family::EdgeEdge] {
        for held in [&[][..], &[0][..]] {
            for seed in 0..3 {
                let moved = check_balance(family, held, &knit(), seed);
                assert!(moved > 1e-4, "{family:?}: moved {moved}");
            }
        }
    }
    // Friction changes the correction (it is not the frictionless one in disguise).
    let y0 = probe.project(Family::VertexTriangle, &c.x0, &c.x, f64::INFINITY);
    let y1 = probe.project(Family::Friction, &c.x0, &c.x, f64::INFINITY);
    let diff: f64 = y0.iter().zip(&y1).map(|(a, b)| (*a - *b).length()).sum();
    assert!(diff > 1e-4, "friction changed the contacts by {diff}");
}

/// A vertex beside a triangle, in its plane: no point of the triangle lies under it along the
/// push, so the reaction acts off the line of the vertex's impulse and a couple on the triangle
/// must cancel the moment — with and without friction, free and held.
#[test]
fn a_vertex_beside_a_triangle_pushes_it_without_a_moment() {
    let v: Vec<[f32; 3]> = vec![
        [0.0, 0.0, 0.0],
        [0.02, 0.0, 0.0],
        [0.0, 0.02, 0.0],
        [0.0114, 0.0114, 0.0003],
        [0.04, 0.03, 0.0],
        [0.03, 0.05, 0.001],
    ];
    let f = vec![[0, 1, 2], [3, 4, 5]];
    let x0: Vec<DVec3> = v
        .iter()
        .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect();
    // The vertex moves towards the triangle's edge and along it; the triangle slides.
    let mut x = x0.clone();
    x[3] += DVec3::new(-4e-4, -2e-4, 1e-4);
    for k in 0..3 {
        x[k] += DVec3::new(1e-4, 3e-4, -5e-5 * k as f64);
    }
    let c = Posed {
        v,
        f,
        mass: vec![1e-4, 2e-4, 1.5e-4, 0.7e-4, 1e-4, 1e-4],
        x0,
        x,
    };
    for family in [Family::VertexTriangle, Family::Friction] {
        for held in [&[][..], &[4][..]] {
            let probe = Probe::new(&c.v, &c.f, &knit(), &c.mass, held, H, THICK, None).unwrap();
            assert!(probe.contact_counts(&c.x0).0 >= 1);
            let y = probe.project(family, &c.x0, &c.x, f64::INFINITY);
            assert!(
                (y[3] - c.x[3]).length() > 1e-4,
                "{family:?}: the vertex was not pushed"
            );
            for p in points() {
                let (dp, dl, sp, sl) = change(&c, held, &y, p);
                assert!(dp.length() <= 1e-10 * sp, "{family:?}: ΔP {dp}");
                assert!(dl.length() <= 1e-10 * sl, "{family:?} about {p}: ΔL {dl}");
            }
        }
    }
}

/// The gripper is a body outside the cloth: each vertex's change is an impulse inside its
/// contact's Coulomb cone (a push off the surface, a tangential part at most μ times it).
#[test]
fn the_gripper_acts_by_impulses_in_its_friction_cones() {
    let gripper = cloth_sim::Gripper::default_two_finger();
    let c = posed(1, DVec3::new(0.0, 0.0, 0.01));
    let probe = Probe::new(&c.v, &c.f, &knit(), &c.mass, &[], H, THICK, Some(gripper)).unwrap();
    let normals = probe.gripper_normals(&c.x0);
    let y = probe.project(Family::Gripper, &c.x0, &c.x, f64::INFINITY);
    let mu = probe.friction();
    let mut checked = 0;
    for &(i, n) in &normals {
        // One contact per vertex: its impulse alone moved the vertex.
        if normals.iter().filter(|(j, _)| *j == i).count() > 1 {
            continue;
        }
        let d = y[i as usize] - c.x[i as usize];
        let normal = d.dot(n);
        let tangential = (d - n * normal).length();
        assert!(
            normal >= 0.0,
            "vertex {i} pulled into the gripper: {normal:e}"
        );
        assert!(
            tangential <= mu * normal * (1.0 + 1e-9) + 1e-15,
            "vertex {i}: tangential {tangential:e} > μ·normal {:e}",
            mu * normal
        );
        checked += usize::from(normal > 0.0);
    }
    assert!(checked > 10, "{checked} vertices pushed by the gripper");
    // Every vertex the gripper moved is one in contact.
    for i in 0..y.len() {
        if y[i] != c.x[i] {
            assert!(normals.iter().any(|(j, _)| *j as usize == i), "vertex {i}");
        }
    }
}

/// Air drag (the material's, or the pick-up's stronger one) scales the momenta by `e^{−c h}`.
/// The travel cap slows the vertices above it and gives back what it took as a rigid motion:
/// for a free cloth the momenta still scale by that factor alone, about every point; for a
/// held one, the angular momentum about the vertical through the hold does (the swing about
/// the horizontal axes it takes, as a brake from outside; the hold takes linear momentum).
#[test]
fn drag_and_the_travel_cap_scale_the_momenta() {
    for damping in [4.0, 10.0] {
        let material = Material { damping, ..knit() };
        let c = posed(2, DVec3::new(0.1, 0.2, -0.3));
        let decay = (-damping * H).exp();
        let speeds: Vec<f64> =
            c.x.iter()
                .zip(&c.x0)
                .map(|(x, x0)| (*x - *x0).length() * decay / H)
                .collect();
        let fastest = speeds.iter().copied().fold(0.0, f64::max);
        for held in [&[][..], &[0][..]] {
            let probe = Probe::new(&c.v, &c.f, &material, &c.mass, held, H, THICK, None).unwrap();
            let about = match held.first() {
                Some(&h) => vec![c.x[h as usize]],
                None => points(),
            };
            for cap in [f64::INFINITY, 0.5 * fastest] {
                let capped = speeds.iter().filter(|&&s| s > cap).count();
                let y = probe.project(Family::Damping, &c.x0, &c.x, cap);
                let top = (0..y.len())
                    .filter(|&i| !held.contains(&(i as u32)))
                    .map(|i| (y[i] - c.x[i]).length() / H)
                    .fold(0.0, f64::max);
                if cap.is_finite() {
                    // The cap binds on many vertices and holds, to what the give-back adds.
                    assert!(capped > 20, "{capped} vertices over the cap");
                    assert!(top < 0.6 * fastest, "fastest {top} after a cap at {cap}");
                }
                for &p in &about {
                    let (mut p0, mut l0, mut p1, mut l1, mut scale) =
                        (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, 0.0);
                    for i in 0..y.len() {
                        if held.contains(&(i as u32)) {
                            continue;
                        }
                        let m = c.mass[i];
                        let v0 = (c.x[i] - c.x0[i]) / H;
                        let v1 = (y[i] - c.x[i]) / H;
                        p0 += v0 * m;
                        l0 += (c.x[i] - p).cross(v0) * m;
                        p1 += v1 * m;
                        l1 += (y[i] - p).cross(v1) * m;
                        scale += m * (c.x[i] - p).length() * v0.length();
                    }
                    if held.is_empty() {
                        let err = (p1 - p0 * decay).length();
                        assert!(
                            err <= 1e-10 * scale,
                            "damping {damping}, cap {cap}: ΔP {err:e}"
                        );
                    }
                    // Held: the turn about the hold's vertical only.
                    let axis = if held.is_empty() {
                        DVec3::ONE
                    } else {
                        DVec3::Z
                    };
                    let err = ((l1 - l0 * decay) * axis).length();
                    assert!(
                        err <= 1e-10 * scale,
                        "damping {damping}, cap {cap}, held {held:?}, about {p}: ΔL {err:e} \
                         (scale {scale:e})"
                    );
                }
            }
        }
    }
}
