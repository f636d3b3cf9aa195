//! A recording's TF tree (`/tf`, `/tf_static`: `tf2_msgs/msg/TFMessage`), for where the gripper
//! is in the camera's frame and where the answer is in a frame the user names.
//!
//! Each transform gives `child_frame_id`'s pose in `header.frame_id`. A frame's pose at a time is
//! the chain of the latest transforms at or before that time (static ones at any time) up to
//! the tree's root; two frames are related through the root they share.

use crate::dataset::ros2::TransformStamped;
use std::collections::HashMap;

/// A rigid transform: `p ↦ R p + t`, `R` from the unit quaternion `(x, y, z, w)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rigid {
    pub rotation: [[f64; 3]; 3],
    pub translation: [f64; 3],
}

impl Rigid {
    pub const IDENTITY: Rigid = Rigid {
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0; 3],
    };

    /// From a translation and a quaternion `(x, y, z, w)` (normalised here); `None` for a zero
    /// or non-finite quaternion.
    pub fn from_quaternion(t: [f64; 3], q: [f64; 4]) -> Option<Self> {
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(n.is_finite() && n > 1e-9) || t.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let [x, y, z, w] = q.map(|v| v / n);
        Some(Self {
            rotation: [
                [
                    1.0 - 2.0 * (y * y + z * z),
                    2.0 * (x * y - z * w),
                    2.0 * (x * z + y * w),
                ],
                [
                    2.0 * (x * y + z * w),
                    1.0 - 2.0 * (x * x + z * z),
                    2.0 * (y * z - x * w),
                ],
                [
                    2.0 * (x * z - y * w),
                    2.0 * (y * z + x * w),
                    1.0 - 2.0 * (x * x + y * y),
                ],
            ],
            translation: t,
        })
    }

    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + self.translation[i])
    }

    /// A direction (no translation).
    pub fn rotate(&self, d: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        [0, 1, 2].map(|i| r[i][0] * d[0] + r[i][1] * d[1] + r[i][2] * d[2])
    }

    /// `self ∘ other`: first `other`, then `self`.
    pub fn then_after(&self, other: &Rigid) -> Rigid {
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = (0..3)
                    .map(|k| self.rotation[i][k] * other.rotation[k][j])
                    .sum();
            }
        }
        Rigid {
            rotation: r,
            translation: self.apply(other.translation),
        }
    }

    pub fn inverse(&self) -> Rigid {
        let r = &self.rotation;
        let rt = [0, 1, 2].map(|i| [r[0][i], r[1][i], r[2][i]]);
        let inv = Rigid {
            rotation: rt,
            translation: [0.0; 3],
        };
        let t = inv.rotate(self.translation);
        Rigid {
            rotation: rt,
            translation: t.map(|v| -v),
        }
    }
}

/// The most frames one tree may hold.
pub const MAX_FRAMES: usize = 4096;

/// The transforms of a recording, by child frame, each list in log-time order.
#[derive(Clone, Debug, Default)]
pub struct TfTree {
    edges: HashMap<String, Vec<(u64, String, Rigid)>>,
}

impl TfTree {
    /// Adds one transform logged at `t_ns` (`static_` ones hold at every time); `Err` names the
    /// problem (a non-finite pose, too many frames).
    pub fn add(&mut self, t_ns: u64, tr: &TransformStamped, static_: bool) -> Result<(), String> {
        let rigid = Rigid::from_quaternion(tr.translation, tr.rotation).ok_or_else(|| {
            format!(
                "transform {} → {}: translation {:?} / rotation {:?} is not a finite pose",
                tr.header.frame_id, tr.child_frame_id, tr.translation, tr.rotation
            )
        })?;
        if !self.edges.contains_key(&tr.child_frame_id) && self.edges.len() >= MAX_FRAMES {
            return Err(format!("more than {MAX_FRAMES} frames in the TF tree"));
        }
        let list = self.edges.entry(tr.child_frame_id.clone()).or_default();
        list.push((
            if static_ { 0 } else { t_ns },
            tr.header.frame_id.clone(),
            rigid,
        ));
        Ok(())
    }

    /// Sorts every frame's transforms by time: call once all are added.
    pub fn finish(&mut self) {
        for l in self.edges.values_mut() {
            l.sort_by_key(|e| e.0);
        }
    }

    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// `frame`'s pose in its tree's root at `t_ns`, and the root's name.
    fn to_root(&self, frame: &str, t_ns: u64) -> (Rigid, String) {
        let mut pose = Rigid::IDENTITY;
        let mut cur = frame.to_string();
        // A chain longer than the tree has frames is a cycle.
        for _ in 0..=self.edges.len() {
            let Some(list) = self.edges.get(&cur) else {
                break;
            };
            let at = list.partition_point(|e| e.0 <= t_ns);
            let (_, parent, r) = &list[at.saturating_sub(1)];
            pose = r.then_after(&pose);
            cur = parent.clone();
        }
        (pose, cur)
    }

    /// `frame`'s pose in its tree's root at `t_ns`; `None` when the tree does not know `frame`.
    pub fn root_of(&self, frame: &str, t_ns: u64) -> Option<Rigid> {
        self.edges
            .contains_key(frame)
            .then(|| self.to_root(frame, t_ns).0)
    }

    /// The transform taking `from`-frame coordinates to `to`-frame coordinates at `t_ns`;
    /// `None` when the two frames are not in one tree.
    pub fn lookup(&self, to: &str, from: &str, t_ns: u64) -> Option<Rigid> {
        let (a, ra) = self.to_root(from, t_ns);
        let (b, rb) = self.to_root(to, t_ns);
        (ra == rb).then(|| b.inverse().then_after(&a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::ros2::Header;

    fn tr(parent: &str, child: &str, t: [f64; 3], q: [f64; 4]) -> TransformStamped {
        TransformStamped {
            header: Header::at(0, parent),
            child_frame_id: child.into(),
            translation: t,
            rotation: q,
        }
    }

    #[test]
    fn a_chain_composes_and_inverts() {
        let mut tree = TfTree::default();
        let s = std::f64::consts::FRAC_1_SQRT_2;
        // camera 1 m up, turned 90° about z; gripper at x = 2 in the world, moving at t = 10.
        tree.add(
            0,
            &tr("world", "camera", [0.0, 0.0, 1.0], [0.0, 0.0, s, s]),
            true,
        )
        .unwrap();
        tree.add(
            5,
            &tr("world", "gripper", [2.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
            false,
        )
        .unwrap();
        tree.add(
            10,
            &tr("world", "gripper", [3.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
            false,
        )
        .unwrap();
        tree.finish();
        // The gripper's origin in the camera: world (2, 0, 0) − (0, 0, 1), turned by −90° about z.
        let g = tree.lookup("camera", "gripper", 7).unwrap().apply([0.0; 3]);
        for (a, b) in g.iter().zip([0.0, -2.0, -1.0]) {
            assert!((a - b).abs() < 1e-12, "{g:?}");
        }
        let g = tree
            .lookup("camera", "gripper", 10)
            .unwrap()
            .apply([0.0; 3]);
        assert!((g[1] + 3.0).abs() < 1e-12);
        let back = tree.lookup("gripper", "camera", 7).unwrap().apply(g);
        assert!(back.iter().all(|v| v.is_finite()));
        assert!(tree.lookup("camera", "elsewhere", 7).is_none());
        assert!(
            tree.add(0, &tr("a", "b", [0.0; 3], [0.0; 4]), false)
                .is_err()
        );
    }
}
