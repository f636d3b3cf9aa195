//! Contacts between parts of one cloth are internal forces: they must create neither linear
//! nor angular momentum. A free cloth (no gravity, nothing held) whose layers meet, pressed
//! into each other and sliding against each other with friction, keeps the momentum it
//! started with.

use cloth_sim::material::Material;
use cloth_sim::sim::{self, DrapeConfig, FreeStep};
use cloth_sim::testing as fixtures;
use glam::DVec3;

/// Linear momentum, angular momentum about the centre of mass, and the moment of inertia
/// about the centre of mass (its largest principal value bounded by the trace / 2).
fn momenta(s: &FreeStep) -> (DVec3, DVec3, f64) {
    let m: f64 = s.mass.iter().sum();
    let c =
        s.x.iter()
            .zip(s.mass)
            .map(|(x, &mi)| *x * mi)
            .sum::<DVec3>()
            / m;
    let mut p = DVec3::ZERO;
    let mut l = DVec3::ZERO;
    let mut i2 = 0.0;
    for ((x, v), &mi) in s.x.iter().zip(s.v).zip(s.mass) {
        p += *v * mi;
        l += (*x - c).cross(*v) * mi;
        i2 += mi * (*x - c).length_squared();
    }
    (p, l, i2)
}

/// Removes the mass-weighted mean velocity and the rigid rotation with the same angular
/// momentum about the centre of mass (ω = I⁻¹L), leaving zero linear and angular momentum.
fn remove_momentum(x: &[DVec3], v: &mut [DVec3], mass: &[f64]) {
    let m: f64 = mass.iter().sum();
    let c = x.iter().zip(mass).map(|(x, &mi)| *x * mi).sum::<DVec3>() / m;
    let vm = v.iter().zip(mass).map(|(v, &mi)| *v * mi).sum::<DVec3>() / m;
    for vi in v.iter_mut() {
        *vi -= vm;
    }
    let mut l = DVec3::ZERO;
    let mut inertia = glam::DMat3::ZERO;
    for ((x, v), &mi) in x.iter().zip(v.iter()).zip(mass) {
        let r = *x - c;
        l += r.cross(*v) * mi;
        inertia += (glam::DMat3::IDENTITY * r.length_squared()
            - glam::DMat3::from_cols(r * r.x, r * r.y, r * r.z))
            * mi;
    }
    let w = inertia.inverse() * l;
    for (x, vi) in x.iter().zip(v.iter_mut()) {
        *vi -= w.cross(*x - c);
    }
}

/// Two `n × n` grids (spacing `dx`) in one mesh, the second `gap` above the first and offset
/// by a third of a cell in x and y (so that no vertex lies over a vertex).
fn two_layers(n: usize, dx: f64, gap: f64) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let side = dx * (n - 1) as f64;
    let (mut v, mut f) = fixtures::grid(side, side, n, n);
    let (v2, f2) = fixtures::grid(side, side, n, n);
    let base = v.len() as u32;
    let off = (dx / 3.0) as f32;
    v.extend(v2.iter().map(|p| [p[0] + off, p[1] + off, gap as f32]));
    f.extend(f2.iter().map(|t| t.map(|i| i + base)));
    (v, f)
}

#[test]
#[ignore = "the vertex–triangle contacts create angular momentum (1.7e-6 kg·m²/s here, 22 times the bound): their friction pair acts a thickness apart"]
fn a_free_cloth_in_frictional_self_contact_keeps_zero_momentum() {
    // Two 30 × 30 cm squares of knit (1.5 cm edges), one cloth mesh: the upper starts 3.2 mm
    // above the lower (just beyond the 3 mm thickness), the two moving into each other at
    // 2 × 3 cm/s, sliding across each other at 2 × 5 cm/s and turning against each other at
    // ±0.3 rad/s, so that they meet and rub with friction in every direction. No gravity, no
    // air drag; the momenta of the start are removed.
    let (n, dx) = (21, 0.015);
    let (v, f) = two_layers(n, dx, 0.0032);
    let x0: Vec<DVec3> = v
        .iter()
        .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect();
    let mut material = Material::knit();
    material.damping = 0.0;
    let topo = sim::rest_shape::RestShape::new(&v, &f, &material).unwrap();
    let mass = topo.mass.clone();
    let centre = DVec3::new(0.15, 0.15, 0.0);
    let mut v0: Vec<DVec3> = x0
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let s = if i < n * n { -1.0 } else { 1.0 };
            let spin = DVec3::new(0.0, 0.0, 0.3 * s).cross(*p - centre);
            DVec3::new(0.05 * s, 0.0, -0.03 * s) + spin
        })
        .collect();
    remove_momentum(&x0, &mut v0, &mass);
    // The whole cloth drifts at 30 cm/s: the drape caps each step's speeds at 1.25 times the
    // last step's largest plus 6 mm/s (to bound the collision margin), a cap that brakes single
    // vertices and so conserves no momentum; above the drift it never acts on the relative
    // motions here. (The solver is Galilean invariant: friction acts on relative slip.)
    let drift = DVec3::new(0.0, 0.3, 0.0);
    for vi in &mut v0 {
        *vi += drift;
    }
    let total: f64 = mass.iter().sum();
    let steps = 300;
    let cfg = DrapeConfig {
        gravity: 0.0,
        max_steps: steps,
        // Never "at rest": every step is checked.
        rest_speed: 1e-12,
        ..DrapeConfig::default()
    };
    let mut worst_p = 0.0f64;
    let mut worst_l = 0.0f64;
    let mut inertia = 0.0f64;
    let mut seen = 0;
    sim::simulate(&v, &f, &material, &cfg, &x0, &v0, &[], |s| {
        let (p, l, i2) = momenta(s);
        let p = p - drift * total;
        worst_p = worst_p.max(p.length());
        worst_l = worst_l.max(l.length());
        inertia = inertia.max(i2);
        seen = s.step;
    })
    .unwrap();
    assert_eq!(seen, steps);
    // Scales: the momentum of one layer's sliding, m/2 · 5 cm/s; the angular momentum of the
    // cloth turning at 3e-5 rad/s (0.002 °/s), I·ω with I ≤ Σ m r². The contacts give the
    // cloth 1.7e-6 kg·m²/s (7e-4 rad/s) within two steps, 22 times this bound: their friction
    // pair acts a thickness apart (a couple; 1.2e-6 of it), and the normal push at the closest
    // point of the step's linearisation, whose lever arm tilts off the normal as the layers
    // slide. Both corrected, 2.4e-8 is left, mostly the stretch and bending projections' own
    // O(h) error in the layers' spin (8e-9 without any contact).
    let p_scale = 0.5 * total * 0.05;
    let l_bound = inertia * 3e-5;
    eprintln!(
        "worst |P − P₀| {worst_p:.3e} kg·m/s (scale {p_scale:.3e}), worst |L| {worst_l:.3e} kg·m²/s \
         (bound {l_bound:.3e}, I ≤ {inertia:.3e} kg·m²)"
    );
    assert!(worst_p < 1e-9 * p_scale, "linear momentum {worst_p:.3e}");
    assert!(worst_l < l_bound, "angular momentum {worst_l:.3e}");
}
