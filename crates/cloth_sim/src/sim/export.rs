//! The draped mesh written to files: PLY and OBJ, written atomically (temp file, then rename) so a
//! reader never sees a half-written file.

use super::Drape;
use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

fn atomic_write(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    // A drape's mesh is a few hundred kilobytes: built in memory, then written in one piece.
    let mut bytes = Vec::new();
    write(&mut bytes)
        .and_then(|()| envelope::write_atomic(path, &bytes))
        .map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })
}

impl Drape {
    /// Binary little-endian PLY: vertex x, y, z (float, m) and `label` (uint, the grasp point
    /// label id at that vertex, 0 = none); faces as uchar-counted uint lists.
    pub fn write_ply(&self, path: &Path) -> Result<()> {
        atomic_write(path, |w| self.write_ply_to(w))
    }

    /// The PLY of [`write_ply`](Self::write_ply) into any writer (e.g. a dataset attachment).
    pub fn write_ply_to(&self, w: &mut dyn Write) -> std::io::Result<()> {
        write!(
            w,
            "ply\nformat binary_little_endian 1.0\ncomment drape: held label {} (stats: steps {}, rest {})\n\
             element vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uint label\n\
             element face {}\nproperty list uchar uint vertex_indices\nend_header\n",
            self.label_id,
            self.stats.steps,
            self.stats.rest_reached,
            self.vertices.len(),
            self.faces.len()
        )?;
        for (v, l) in self.vertices.iter().zip(&self.vertex_labels) {
            for c in v {
                w.write_all(&c.to_le_bytes())?;
            }
            w.write_all(&l.to_le_bytes())?;
        }
        for f in &self.faces {
            w.write_all(&[3u8])?;
            for i in f {
                w.write_all(&i.to_le_bytes())?;
            }
        }
        Ok(())
    }

    /// Wavefront OBJ; grasp point labels as `# label ID VERTEX` comments (1-based vertex).
    pub fn write_obj(&self, path: &Path) -> Result<()> {
        atomic_write(path, |w| {
            writeln!(
                w,
                "# drape: held label {}, {} steps, rest reached {}",
                self.label_id, self.stats.steps, self.stats.rest_reached
            )?;
            for (i, &l) in self.vertex_labels.iter().enumerate() {
                if l != 0 {
                    writeln!(w, "# label {} {}", l, i + 1)?;
                }
            }
            crate::obj::write(w, &self.vertices, &self.faces)
        })
    }
}
