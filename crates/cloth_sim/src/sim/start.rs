//! The state a run starts from: the hanging start of a held garment (module docs of
//! [`super`], "Initial state" and "The hold") or given positions and velocities.

use super::config::{DrapeConfig, InitialState};
use super::rest_shape::RestShape;
use crate::gripper::Gripper;
use glam::DVec3;
use rand::{Rng, SeedableRng};

/// How a bare mesh is held.
#[derive(Clone, Copy, Debug)]
pub struct Hold<'a> {
    /// The grasp vertex.
    pub vertex: u32,
    /// Jaw radius, m (0 pins the single vertex).
    pub radius: f64,
    /// Collision geometry (used in the hanging start), if any.
    pub gripper: Option<&'a Gripper>,
}

/// Positions, velocities, inverse masses (0 = held) and the held vertices.
pub(crate) struct Start {
    pub x: Vec<DVec3>,
    pub v: Vec<DVec3>,
    pub w: Vec<f64>,
    pub held: Vec<u32>,
}

impl Start {
    /// The start of a mesh held at `hold.vertex` (in range), as `cfg.initial` says; with
    /// `use_gripper` the pads also clamp the cloth between them.
    pub fn held(
        topo: &RestShape,
        rest: &[DVec3],
        hold: &Hold,
        cfg: &DrapeConfig,
        use_gripper: bool,
    ) -> Start {
        let n = rest.len();
        let grasp = hold.vertex as usize;
        let held: Vec<u32> = (0..n as u32)
            .filter(|&i| {
                (rest[i as usize] - rest[grasp]).length() <= hold.radius || i as usize == grasp
            })
            .collect();

        let mut x: Vec<DVec3> = match cfg.initial {
            InitialState::Hanging => {
                let [bx, by, bz] = hanging_frame(rest, grasp);
                let (sn, cs) = cfg.start_roll_deg.to_radians().sin_cos();
                rest.iter()
                    .map(|p| {
                        let d = *p - rest[grasp];
                        let q = DVec3::new(bx.dot(d), by.dot(d), bz.dot(d));
                        let q = if cfg.start_roll_deg == 0.0 {
                            q
                        } else {
                            DVec3::new(q.x, cs * q.y - sn * q.z, sn * q.y + cs * q.z)
                        };
                        curl(q, cfg.start_curl, cfg.start_curl_axis_deg)
                    })
                    .collect()
            }
            InitialState::Flat => rest.iter().map(|p| *p - rest[grasp]).collect(),
        };
        if cfg.initial == InitialState::Hanging {
            // The jaws close on what they hold from both sides: centre the held layers between
            // them (the grasp vertex lies on one layer, so it ends up half a layer gap off the
            // tool origin; left on the origin, the other layer started pressed into a pad).
            let (lo, hi) = held
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &h| {
                    (lo.min(x[h as usize].x), hi.max(x[h as usize].x))
                });
            let centre = 0.5 * (lo + hi);
            for p in &mut x {
                p.x -= centre;
            }
        }
        // Between the pads: in the hanging start the jaws (closing along x) clamp every vertex
        // within the jaw radius of their mid-plane, from the pinch point up to the jaw depth.
        // Only cloth connected to the pinch within the pad size counts: another part of the
        // garment that merely lies in that box in the flat layout is not between these pads.
        let mut held = held;
        if use_gripper {
            let g = hold.gripper.unwrap();
            let (near_pinch, _) = topo.dijkstra(&held);
            let reach = g.jaw_depth() + 2.0 * g.jaw_radius();
            for (i, p) in x.iter().enumerate() {
                if p.y.abs() <= g.jaw_radius()
                    && p.z >= 0.0
                    && p.z <= g.jaw_depth()
                    && near_pinch[i] <= reach
                    && !held.contains(&(i as u32))
                {
                    held.push(i as u32);
                }
            }
            held.sort_unstable();
        }
        // A tilted gripper: the start laid out in the tool's frame turns with it about the hold.
        if cfg.initial == InitialState::Hanging && cfg.gripper_tilt_deg != 0.0 {
            let r = cfg.tool_pose().tilt_rotation();
            for p in &mut x {
                let q = r * nalgebra::Vector3::new(p.x, p.y, p.z);
                *p = DVec3::new(q.x, q.y, q.z);
            }
        }
        let mut w: Vec<f64> = topo.mass.iter().map(|m| 1.0 / m).collect();
        for &h in &held {
            w[h as usize] = 0.0;
        }
        if cfg.jitter > 0.0 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(cfg.seed);
            for i in 0..n {
                let j = DVec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                if w[i] > 0.0 {
                    x[i] += j * cfg.jitter;
                }
            }
        }
        let v = vec![DVec3::ZERO; n];
        Start { x, v, w, held }
    }

    /// The start at `x0` with velocities `v0` (both of the mesh's length), the vertices in
    /// `held` (in range) pinned where they start.
    pub fn given(topo: &RestShape, x0: &[DVec3], v0: &[DVec3], held: &[u32]) -> Start {
        let mut w: Vec<f64> = topo.mass.iter().map(|m| 1.0 / m).collect();
        let mut v = v0.to_vec();
        let mut held = held.to_vec();
        held.sort_unstable();
        held.dedup();
        for &h in &held {
            w[h as usize] = 0.0;
            v[h as usize] = DVec3::ZERO;
        }
        Start {
            x: x0.to_vec(),
            v,
            w,
            held,
        }
    }
}

/// The hanging start's curl (module docs, "Initial state"): `q` in the hanging frame (x the
/// layers' normal, y–z their plane) bent with curvature `kappa` along the in-plane direction
/// `axis_deg` from the vertical.
fn curl(q: DVec3, kappa: f64, axis_deg: f64) -> DVec3 {
    if kappa == 0.0 {
        return q;
    }
    let (sa, ca) = axis_deg.to_radians().sin_cos();
    // Along the arc (u) and across it (the bend's axis direction).
    let u = DVec3::new(0.0, sa, ca);
    let s = q.dot(u);
    let theta = kappa * s;
    let (st, ct) = theta.sin_cos();
    let across = DVec3::new(0.0, q.y, q.z) - u * s;
    // (1/κ − h)·sin θ along the arc, 1/κ − (1/κ − h)·cos θ off the plane, written without
    // the difference of two large numbers for a slight curl.
    let half = (0.5 * theta).sin();
    across
        + u * (st / kappa - q.x * st)
        + DVec3::new(2.0 * half * half / kappa + q.x * ct, 0.0, 0.0)
}

/// Rigid transform of the flat garment into the hanging start (module docs): the rows of the
/// rotation, the layers' normal first, the vertical last.
fn hanging_frame(rest: &[DVec3], grasp: usize) -> [DVec3; 3] {
    let n = rest.len() as f64;
    let c = rest.iter().copied().sum::<DVec3>() / n;
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for p in rest {
        let d = *p - c;
        let d = nalgebra::Vector3::new(d.x, d.y, d.z);
        cov += d * d.transpose();
    }
    let eig = nalgebra::SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let col = |k: usize| {
        let v = eig.eigenvectors.column(order[k]);
        DVec3::new(v[0], v[1], v[2])
    };
    let normal = col(0).normalize();
    let mut down = c - rest[grasp];
    down -= normal * normal.dot(down);
    if down.length() < 0.01 {
        down = col(2);
    }
    let bz = (-down).normalize();
    let bx = normal;
    let by = bz.cross(bx);
    [bx, by, bz]
}

#[cfg(test)]
mod curl_tests {
    use super::curl;
    use glam::DVec3;

    #[test]
    fn the_curl_bends_the_mid_plane_isometrically_and_keeps_the_layer_gap() {
        let (kappa, axis) = (2.5, 30.0_f64);
        let (sa, ca) = axis.to_radians().sin_cos();
        let u = DVec3::new(0.0, sa, ca);
        let across = DVec3::new(0.0, ca, -sa);
        for &(s1, s2) in &[(0.0, 0.4), (-0.3, 0.5), (0.1, 0.12)] {
            let (a, b) = (curl(u * s1, kappa, axis), curl(u * s2, kappa, axis));
            // The chord of an arc of length |s1 − s2| on a circle of radius 1/κ.
            let chord = 2.0 / kappa * (kappa * (s2 - s1) / 2.0).abs().sin();
            assert!(((a - b).length() - chord).abs() < 1e-12);
            // Along the axis, nothing bends.
            let c = curl(u * s1 + across * 0.2, kappa, axis);
            assert!(((c - a) - across * 0.2).length() < 1e-12);
            // Two layers 3 mm apart stay 3 mm apart, along the cylinder's radius.
            let h = curl(u * s1 + DVec3::X * 0.003, kappa, axis);
            assert!(((h - a).length() - 0.003).abs() < 1e-12);
        }
        // The grasp point stays; κ = 0 and κ → 0 are the flat start.
        assert_eq!(curl(DVec3::ZERO, kappa, axis), DVec3::ZERO);
        let q = DVec3::new(0.001, 0.2, -0.3);
        assert_eq!(curl(q, 0.0, axis), q);
        assert!((curl(q, 1e-9, axis) - q).length() < 1e-9);
    }
}
