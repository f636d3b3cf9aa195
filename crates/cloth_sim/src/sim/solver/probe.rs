//! One constraint family of the step projected alone (feature `testing`), for the tests that
//! check each family's momentum balance.
//!
//! The solver's velocity is `v = (x − x₀)/h` with `x₀` the substep's start, so the angular
//! momentum about a point `p` is `L_p = Σ m (x − p) × v = Σ m (x₀ − p) × (x − p)/h`, and a
//! projection moving `x` by `Δx` changes it by `Σ m (x₀ − p) × Δx / h`: the corrections must
//! be free of moment about the substep's *start* positions, not the current ones. A
//! [`Probe`] holds a cloth with given masses, held vertices and step-start positions `x₀`,
//! and applies one family to given current positions `x`; the caller compares the momenta.

use super::contacts::{Contact, linearise_contacts};
use super::gripper::{GripperContact, linearise_gripper};
use super::{Constraints, State, StepParams, Tether};
use crate::error::Result;
use crate::gripper::{Gripper, ToolPose};
use crate::material::Material;
use crate::sim::collision::{EdgePair, HashGrid, Pair, find_edge_pairs, find_pairs};
use crate::sim::rest_shape::{RestShape, v3};
use glam::DVec3;

/// A family of the step's corrections.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// The prediction's air drag `e^{−c h}` and the travel cap.
    Damping,
    Tethers,
    Stretch,
    Bending,
    Gripper,
    /// Vertex–triangle contacts without friction.
    VertexTriangle,
    /// Vertex–triangle contacts with the material's friction.
    Friction,
    EdgeEdge,
    StrainLimit,
}

/// A cloth on which one family at a time is projected (module docs).
pub struct Probe {
    faces: Vec<[u32; 3]>,
    topo: RestShape,
    cons: Constraints,
    mass: Vec<f64>,
    w: Vec<f64>,
    held: Vec<u32>,
    h: f64,
    friction: f64,
    damping: f64,
    thickness: Vec<f64>,
    gripper: Option<Gripper>,
}

impl Probe {
    /// The cloth `vertices`/`faces` of `material` (its rest shape and compliances) with the
    /// vertex masses `mass` (kg, the inverse masses the solver weighs by), the vertices `held`
    /// pinned, substep `h`, cloth thickness `thickness` (m) and, for [`Family::Gripper`], the
    /// gripper (untilted, unturned).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        vertices: &[[f32; 3]],
        faces: &[[u32; 3]],
        material: &Material,
        mass: &[f64],
        held: &[u32],
        h: f64,
        thickness: f64,
        gripper: Option<Gripper>,
    ) -> Result<Self> {
        let topo = RestShape::new(vertices, faces, material)?;
        let rest: Vec<DVec3> = vertices.iter().map(|&p| v3(p)).collect();
        let w: Vec<f64> = (0..mass.len())
            .map(|i| {
                if held.contains(&(i as u32)) {
                    0.0
                } else {
                    1.0 / mass[i]
                }
            })
            .collect();
        let cons = Constraints::new(&topo, &rest, &w, h, material.strain_limit);
        Ok(Self {
            faces: faces.to_vec(),
            topo,
            cons,
            mass: mass.to_vec(),
            w,
            held: held.to_vec(),
            h,
            friction: material.friction,
            damping: material.damping,
            thickness: vec![thickness; vertices.len()],
            gripper,
        })
    }

    /// The positions after projecting `family` once on the cloth that started the substep at
    /// `x0` and is now at `x` (for [`Family::Damping`], whose velocities are `(x − x0)/h`: the
    /// positions after the next prediction, with the travel cap at `max_speed`). Contacts are
    /// found and linearised at `x0`, as a step does at its start.
    pub fn project(&self, family: Family, x0: &[DVec3], x: &[DVec3], max_speed: f64) -> Vec<DVec3> {
        let n = x.len();
        let mut s = State {
            x: x.to_vec(),
            v: vec![DVec3::ZERO; n],
            prev: x0.to_vec(),
            w: self.w.clone(),
        };
        let tethers = self.tethers(x0);
        let grip = self.gripper_contacts(x0);
        let mut params = StepParams {
            h: self.h,
            substeps: 1,
            gravity: DVec3::ZERO,
            damping: self.damping,
            max_speed,
            friction: 0.0,
            thickness: &self.thickness,
            gripper: &grip,
            gripper_gap: 0.5 * self.thickness[0],
            tethers: &tethers,
        };
        let (prev, xs) = (&s.prev, &mut s.x);
        match family {
            Family::Damping => {
                for i in 0..n {
                    s.v[i] = (x[i] - x0[i]) / self.h;
                }
                s.x.copy_from_slice(x);
                super::predict(&mut s, &params, (-self.damping * self.h).exp());
            }
            Family::Tethers => super::tethers::project_tethers(&tethers, prev, xs),
            Family::Stretch => super::stretch::project_stretch(&self.cons.stretch, prev, xs),
            Family::Bending => super::bending::project_bending(&self.cons, &self.w, prev, xs),
            Family::Gripper => {
                params.friction = self.friction;
                super::gripper::project_gripper(&grip, params.gripper_gap, self.friction, prev, xs)
            }
            Family::VertexTriangle | Family::Friction => {
                let mu = if family == Family::Friction {
                    self.friction
                } else {
                    0.0
                };
                let contacts = self.contacts(x0);
                super::contacts::project_contacts(&contacts, mu, prev, xs);
            }
            Family::EdgeEdge => {
                let mut pairs = self.edge_pairs(x0);
                super::edge_pairs::project_edge_pairs(
                    &mut pairs,
                    &self.thickness,
                    &self.w,
                    prev,
                    xs,
                );
            }
            Family::StrainLimit => {
                let mut scratch = super::LimitScratch::default();
                super::strain_limit::limit_stretch(&self.cons, &mut scratch, prev, xs);
            }
        }
        s.x
    }

    /// Vertex masses, kg.
    pub fn masses(&self) -> &[f64] {
        &self.mass
    }

    /// How many contacts of each kind the posed cloth has (vertex–triangle, edge–edge,
    /// gripper), so that a test can tell that its families had something to do.
    pub fn contact_counts(&self, x0: &[DVec3]) -> (usize, usize, usize) {
        (
            self.contacts(x0).len(),
            self.edge_pairs(x0).len(),
            self.gripper_contacts(x0).len(),
        )
    }

    /// The gripper contacts linearised at `x0`: (vertex, outward surface normal).
    pub fn gripper_normals(&self, x0: &[DVec3]) -> Vec<(u32, DVec3)> {
        self.gripper_contacts(x0)
            .iter()
            .map(|c| (c.vertex, c.n))
            .collect()
    }

    /// The material's Coulomb coefficient.
    pub fn friction(&self) -> f64 {
        self.friction
    }

    /// Tethers from every free vertex to its nearest held one, as the drape builds them.
    fn tethers(&self, x0: &[DVec3]) -> Vec<Tether> {
        if self.held.is_empty() {
            return Vec::new();
        }
        let (dist, src) = self.topo.dijkstra(&self.held);
        (0..x0.len())
            .filter(|&i| self.w[i] > 0.0 && dist[i].is_finite())
            .map(|i| Tether {
                vertex: i as u32,
                anchor: src[i],
                length: dist[i],
            })
            .collect()
    }

    fn radius(&self) -> f64 {
        3.0 * self.thickness[0]
    }

    fn contacts(&self, x0: &[DVec3]) -> Vec<Contact> {
        let mut pairs: Vec<Pair> = Vec::new();
        let mut grid = HashGrid::new(2.0 * self.radius());
        find_pairs(
            x0,
            &self.faces,
            self.radius(),
            &mut grid,
            &mut Vec::new(),
            &mut pairs,
        );
        let travel = vec![self.radius(); x0.len()];
        let mut out = Vec::new();
        linearise_contacts(
            x0,
            &self.w,
            &self.faces,
            &self.thickness,
            &mut pairs,
            2.0 * self.radius(),
            &travel,
            &mut out,
        );
        out
    }

    fn edge_pairs(&self, x0: &[DVec3]) -> Vec<EdgePair> {
        let mut grid = HashGrid::new(2.0 * self.radius());
        grid.build(x0);
        let mut out = Vec::new();
        find_edge_pairs(
            x0,
            &self.topo.edges,
            true,
            &self.topo,
            self.radius(),
            &grid,
            &mut Vec::new(),
            &mut out,
        );
        out
    }

    fn gripper_contacts(&self, x0: &[DVec3]) -> Vec<GripperContact> {
        let mut out = Vec::new();
        if let Some(g) = &self.gripper {
            let colliders = g.world_colliders(&ToolPose::default());
            let near: Vec<u32> = (0..x0.len() as u32)
                .filter(|&i| self.w[i as usize] > 0.0)
                .collect();
            linearise_gripper(x0, &near, &colliders, self.radius(), &mut out);
        }
        out
    }
}
