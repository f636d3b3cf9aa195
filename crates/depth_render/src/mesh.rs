//! Triangle meshes of a scene: the garment (the object) and occluders such as the gripper.

use crate::error::{Error, Result};

/// A triangle mesh in world coordinates (metres). Triangles are double-sided (cloth has no
/// inside), so the winding order does not matter.
#[derive(Clone, Copy, Debug)]
pub struct Mesh<'a> {
    /// Vertex positions, metres, world frame.
    pub vertices: &'a [[f32; 3]],
    /// Triangles as vertex indices.
    pub faces: &'a [[u32; 3]],
    /// `true` for the garment: its pixels are set in the object mask. `false` for occluders (the
    /// gripper) that appear in the depth image but not in the mask.
    pub is_object: bool,
}

impl Mesh<'_> {
    /// Checks that every vertex is finite and every face index in range.
    pub(crate) fn validate(&self, index: usize) -> Result<()> {
        if let Some((vertex, v)) = self
            .vertices
            .iter()
            .enumerate()
            .find(|(_, v)| v.iter().any(|c| !c.is_finite()))
        {
            return Err(Error::NonFiniteVertex {
                mesh: index,
                vertex,
                value: *v,
            });
        }
        let n = self.vertices.len();
        for (face, f) in self.faces.iter().enumerate() {
            if let Some(&bad) = f.iter().find(|&&i| i as usize >= n) {
                return Err(Error::FaceIndexOutOfRange {
                    mesh: index,
                    face,
                    index: bad,
                    n_vertices: n,
                });
            }
        }
        Ok(())
    }
}

pub(crate) fn validate_all(meshes: &[Mesh]) -> Result<()> {
    meshes
        .iter()
        .enumerate()
        .try_for_each(|(i, m)| m.validate(i))
}
