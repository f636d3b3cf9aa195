//! The codebook D: k atoms of dimension d, stored row-major with unit-norm rows, and its
//! versioned on-disk format.
//!
//! File layout: an [`envelope`] with magic `DRPCBOOK` (format version, length, FNV-1a
//! checksum, atomic write) around the payload `k: u32`, `d: u32`, then the `k·d` atoms as
//! `f32`, all little-endian. A file of another version, a truncated file or a flipped bit is
//! reported as a [`Error::CodebookFile`] naming the problem, never loaded silently.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, check_finite};

/// Magic bytes opening a codebook file.
pub const CODEBOOK_MAGIC: &[u8; 8] = b"DRPCBOOK";
/// The only codebook file version this build reads and writes (2: inside the envelope).
pub const CODEBOOK_VERSION: u32 = 2;

/// Rows are accepted as unit-norm when `|‖d_j‖ − 1|` is below this.
const UNIT_NORM_TOL: f32 = 1e-4;

/// A dictionary of `k` atoms of dimension `d` (`atoms` is `k × d` row-major, each row of unit
/// L2 norm). Descriptors are coded as `x ≈ Dᵀw`, i.e. as a sparse combination of rows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Codebook {
    /// Number of atoms (codebook size; the paper's visual-word count).
    pub k: usize,
    /// Descriptor dimension (128 for SIFT).
    pub d: usize,
    /// `k × d` row-major atoms, each of unit norm.
    pub atoms: Vec<f32>,
}

impl Codebook {
    /// Builds a codebook from `k × d` row-major atoms, checking shape and finiteness, and that
    /// every row already has unit norm (within 1e-4).
    pub fn new(k: usize, d: usize, atoms: Vec<f32>) -> Result<Self> {
        let cb = Self::unchecked_shape(k, d, atoms)?;
        for j in 0..k {
            let norm = row_norm(cb.atom(j));
            if (norm - 1.0).abs() > UNIT_NORM_TOL {
                return Err(Error::InvalidParameter {
                    field: "atom norm".into(),
                    value: format!("{norm} (atom {j})"),
                    requirement: "1 (atoms must be unit-norm; use Codebook::from_unnormalized)"
                        .into(),
                });
            }
        }
        Ok(cb)
    }

    /// Builds a codebook from arbitrary non-zero rows, scaling each to unit norm.
    pub fn from_unnormalized(k: usize, d: usize, mut atoms: Vec<f32>) -> Result<Self> {
        if k == 0 {
            return Err(Error::Empty {
                what: "codebook atoms (k = 0)",
            });
        }
        if d == 0 {
            return Err(Error::Empty {
                what: "codebook dimension (d = 0)",
            });
        }
        if atoms.len() != k * d {
            return Err(Error::DimensionMismatch {
                what: "codebook atoms length (k·d)",
                got: atoms.len(),
                expected: k * d,
            });
        }
        check_finite("codebook atoms", &atoms)?;
        for (j, row) in atoms.chunks_exact_mut(d).enumerate() {
            let norm = row_norm(row);
            if !(norm > 1e-12) {
                return Err(Error::ZeroAtom { index: j, norm });
            }
            row.iter_mut().for_each(|v| *v /= norm);
        }
        Ok(Self { k, d, atoms })
    }

    fn unchecked_shape(k: usize, d: usize, atoms: Vec<f32>) -> Result<Self> {
        if k == 0 {
            return Err(Error::Empty {
                what: "codebook atoms (k = 0)",
            });
        }
        if d == 0 {
            return Err(Error::Empty {
                what: "codebook dimension (d = 0)",
            });
        }
        // Checked: a product that wrapped around matched a short atom list.
        if k.checked_mul(d) != Some(atoms.len()) {
            return Err(Error::DimensionMismatch {
                what: "codebook atoms length (k·d)",
                got: atoms.len(),
                expected: k.saturating_mul(d),
            });
        }
        check_finite("codebook atoms", &atoms)?;
        Ok(Self { k, d, atoms })
    }

    /// Checks a codebook that did not come through [`Codebook::new`] (one deserialised from a
    /// model file): its shape, finiteness and unit-norm rows.
    pub fn check(&self) -> Result<()> {
        Self::new(self.k, self.d, self.atoms.clone()).map(|_| ())
    }

    /// Atom `j` (row `j` of D).
    pub fn atom(&self, j: usize) -> &[f32] {
        &self.atoms[j * self.d..(j + 1) * self.d]
    }

    /// Writes the codebook in the versioned binary format described in the module docs.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let mut payload = Vec::with_capacity(8 + 4 * self.atoms.len());
        payload.extend_from_slice(&(self.k as u32).to_le_bytes());
        payload.extend_from_slice(&(self.d as u32).to_le_bytes());
        for v in &self.atoms {
            payload.extend_from_slice(&v.to_le_bytes());
        }
        envelope::save(path, CODEBOOK_MAGIC, CODEBOOK_VERSION, &payload).map_err(|source| {
            Error::Io {
                path: path.to_path_buf(),
                source,
            }
        })
    }

    /// Reads a codebook written by [`Codebook::save`], rejecting other versions and damaged files.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let bad = |reason: String| Error::CodebookFile {
            path: path.to_path_buf(),
            reason,
        };
        let opened = envelope::open(&bytes, CODEBOOK_MAGIC, "codebook file")
            .map_err(|e| bad(e.to_string()))?;
        if opened.format != CODEBOOK_VERSION {
            return Err(bad(format!(
                "format version {} is not supported (this build reads version {CODEBOOK_VERSION})",
                opened.format
            )));
        }
        let body = opened.payload;
        if body.len() < 8 {
            return Err(bad(format!("{} payload bytes hold no k and d", body.len())));
        }
        let u32_at = |o: usize| u32::from_le_bytes(body[o..o + 4].try_into().unwrap());
        let (k, d) = (u32_at(0) as usize, u32_at(4) as usize);
        let expected = k
            .checked_mul(d)
            .and_then(|n| n.checked_mul(4))
            .and_then(|n| n.checked_add(8));
        if expected != Some(body.len()) {
            return Err(bad(format!(
                "payload of {} bytes does not match k = {k}, d = {d} (corrupt)",
                body.len()
            )));
        }
        let atoms = body[8..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        Self::new(k, d, atoms).map_err(|e| bad(e.to_string()))
    }
}

pub(crate) fn row_norm(row: &[f32]) -> f32 {
    row.iter()
        .map(|&v| (v as f64) * (v as f64))
        .sum::<f64>()
        .sqrt() as f32
}
