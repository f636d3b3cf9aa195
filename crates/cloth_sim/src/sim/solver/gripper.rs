//! The gripper's surfaces: cloth vertices kept a gap off the tangent planes of the parry3d
//! shapes, with Coulomb friction.

use glam::DVec3;
use parry3d::math::{Pose, Vector};
use parry3d::shape::SharedShape;

/// A cloth vertex near a gripper surface, linearised for one step: `n·(x − q) ≥ gap`, with
/// `q` the closest surface point and `n` the outward normal there.
pub struct GripperContact {
    vertex: u32,
    q: DVec3,
    n: DVec3,
}

/// The step's gripper contacts: every free vertex in `near` whose distance to a collision
/// shape is below `reach`. A vertex found inside a shape leaves through the nearest face.
pub fn linearise_gripper(
    x: &[DVec3],
    near: &[u32],
    colliders: &[(Pose, SharedShape)],
    reach: f64,
    out: &mut Vec<GripperContact>,
) {
    out.clear();
    for &vi in near {
        let xv = x[vi as usize];
        let pt = Vector::new(xv.x as f32, xv.y as f32, xv.z as f32);
        for (pose, shape) in colliders {
            let proj = shape.project_point(pose, pt, false);
            let q = DVec3::new(
                proj.point.x as f64,
                proj.point.y as f64,
                proj.point.z as f64,
            );
            let d = xv - q;
            let dl = d.length();
            if dl < 1e-9 || (!proj.is_inside && dl > reach) {
                continue;
            }
            let n = if proj.is_inside { -d / dl } else { d / dl };
            out.push(GripperContact { vertex: vi, q, n });
        }
    }
}

#[inline(never)]
pub(super) fn project_gripper(
    gripper: &[GripperContact],
    gap: f64,
    friction: f64,
    prev: &[DVec3],
    x: &mut [DVec3],
) {
    // Keep the gap off the tangent plane; friction acts on the slip of this substep.
    for c in gripper {
        let vi = c.vertex as usize;
        let dist = c.n.dot(x[vi] - c.q);
        if dist >= gap {
            continue;
        }
        let depth = gap - dist;
        let mut corr = c.n * depth;
        if friction > 0.0 {
            let rel = x[vi] - prev[vi];
            let slip = rel - c.n * c.n.dot(rel);
            let sl = slip.length();
            let cap = friction * depth;
            corr -= if sl <= cap { slip } else { slip * (cap / sl) };
        }
        x[vi] += corr;
    }
}
