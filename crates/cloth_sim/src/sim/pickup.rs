//! The pick-up phase of the hanging start (module docs of [`super`], "Initial state"): the
//! hold is there from the first step, the gripper's shapes join once the cloth that started
//! in or above them has fallen clear, or after `pickup_seconds` at the latest; until then the
//! air drag is `pickup_damping`.

use super::config::DrapeConfig;
use crate::material::Material;
use glam::DVec3;
use parry3d::math::Pose;
use parry3d::shape::SharedShape;

/// Whether and when the gripper's shapes joined.
pub(crate) struct Pickup {
    /// The step by which the shapes join whatever the cloth does.
    last_step: usize,
    pickup_damping: f64,
    joined: bool,
    joined_step: Option<usize>,
}

impl Pickup {
    /// Without the gripper's shapes there is nothing to join: the phase is over before it
    /// starts.
    pub fn new(cfg: &DrapeConfig, use_gripper: bool) -> Self {
        Self {
            last_step: (cfg.pickup_seconds / cfg.dt).round() as usize,
            pickup_damping: cfg.pickup_damping,
            joined: !use_gripper,
            joined_step: None,
        }
    }

    pub fn joined(&self) -> bool {
        self.joined
    }

    /// The step after which the shapes joined; `None` while they have not, or without them.
    pub fn joined_step(&self) -> Option<usize> {
        self.joined_step
    }

    /// Before step `step_no + 1`: joins the shapes once the cloth is clear of them or the
    /// phase's time is up.
    pub fn update(
        &mut self,
        step_no: usize,
        x: &[DVec3],
        w: &[f64],
        edges: &[[u32; 2]],
        colliders: &[(Pose, SharedShape)],
        reach: f64,
    ) {
        if !self.joined
            && (step_no >= self.last_step || cloth_clear_of(x, w, edges, colliders, reach))
        {
            self.joined = true;
            self.joined_step = Some(step_no);
        }
    }

    /// The air drag of the step: the material's, raised to the pick-up's until the join.
    pub fn damping(&self, material: &Material) -> f64 {
        if self.joined {
            material.damping
        } else {
            material.damping.max(self.pickup_damping)
        }
    }
}

/// True when no free vertex lies inside a gripper shape and no edge passes through one: the
/// cloth that started in or above the gripper has fallen clear and its shapes can join. Only
/// the vertices and edges within the gripper's reach are tested.
fn cloth_clear_of(
    x: &[DVec3],
    w: &[f64],
    edges: &[[u32; 2]],
    colliders: &[(Pose, SharedShape)],
    reach: f64,
) -> bool {
    use parry3d::math::Vector;
    use parry3d::query::Ray;
    let pt = |p: DVec3| Vector::new(p.x as f32, p.y as f32, p.z as f32);
    let within = |i: u32| x[i as usize].length() <= reach;
    let vertex_inside = (0..x.len() as u32)
        .filter(|&i| w[i as usize] > 0.0 && within(i))
        .any(|i| {
            let p = pt(x[i as usize]);
            colliders.iter().any(|(pose, s)| s.contains_point(pose, p))
        });
    !vertex_inside
        && !edges
            .iter()
            .filter(|e| within(e[0]) || within(e[1]))
            .any(|e| {
                let (a, b) = (x[e[0] as usize], x[e[1] as usize]);
                let ray = Ray::new(pt(a), pt(b - a));
                colliders
                    .iter()
                    .any(|(pose, s)| s.intersects_ray(pose, &ray, 1.0))
            })
}
