//! The codebook D: k atoms of dimension d, stored row-major with unit-norm rows, and its
//! versioned on-disk format.
//!
//! File layout (all little-endian): magic `DRPCBOOK` (8 bytes), format version `u32`,
//! `k: u32`, `d: u32`, `k·d` atoms as `f32`, then a 64-bit FNV-1a checksum of every preceding
//! byte. A file of another version, a truncated file or a flipped bit is reported as a
//! [`SparseCodeError::CodebookFile`] naming the problem, never loaded silently.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Result, SparseCodeError, check_finite};

/// Magic bytes opening a codebook file.
pub const CODEBOOK_MAGIC: &[u8; 8] = b"DRPCBOOK";
/// The only codebook file version this build reads and writes.
pub const CODEBOOK_VERSION: u32 = 1;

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
                return Err(SparseCodeError::InvalidConfig {
                    field: "atom norm",
                    value: format!("{norm} (atom {j})"),
                    requirement: "1 (atoms must be unit-norm; use Codebook::from_unnormalized)",
                });
            }
        }
        Ok(cb)
    }

    /// Builds a codebook from arbitrary non-zero rows, scaling each to unit norm.
    pub fn from_unnormalized(k: usize, d: usize, mut atoms: Vec<f32>) -> Result<Self> {
        if k == 0 {
            return Err(SparseCodeError::Empty {
                what: "codebook atoms (k = 0)",
            });
        }
        if d == 0 {
            return Err(SparseCodeError::Empty {
                what: "codebook dimension (d = 0)",
            });
        }
        if atoms.len() != k * d {
            return Err(SparseCodeError::DimensionMismatch {
                what: "codebook atoms length (k·d)",
                got: atoms.len(),
                expected: k * d,
            });
        }
        check_finite("codebook atoms", &atoms)?;
        for (j, row) in atoms.chunks_exact_mut(d).enumerate() {
            let norm = row_norm(row);
            if !(norm > 1e-12) {
                return Err(SparseCodeError::ZeroAtom { index: j, norm });
            }
            row.iter_mut().for_each(|v| *v /= norm);
        }
        Ok(Self { k, d, atoms })
    }

    fn unchecked_shape(k: usize, d: usize, atoms: Vec<f32>) -> Result<Self> {
        if k == 0 {
            return Err(SparseCodeError::Empty {
                what: "codebook atoms (k = 0)",
            });
        }
        if d == 0 {
            return Err(SparseCodeError::Empty {
                what: "codebook dimension (d = 0)",
            });
        }
        // Checked: a product that wrapped around matched a short atom list.
        if k.checked_mul(d) != Some(atoms.len()) {
            return Err(SparseCodeError::DimensionMismatch {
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
        let mut buf = Vec::with_capacity(28 + 4 * self.atoms.len());
        buf.extend_from_slice(CODEBOOK_MAGIC);
        buf.extend_from_slice(&CODEBOOK_VERSION.to_le_bytes());
        buf.extend_from_slice(&(self.k as u32).to_le_bytes());
        buf.extend_from_slice(&(self.d as u32).to_le_bytes());
        for v in &self.atoms {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        let sum = fnv1a(&buf);
        buf.extend_from_slice(&sum.to_le_bytes());
        std::fs::write(path, &buf).map_err(|source| SparseCodeError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads a codebook written by [`Codebook::save`], rejecting other versions and damaged files.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| SparseCodeError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let bad = |reason: String| SparseCodeError::CodebookFile {
            path: path.to_path_buf(),
            reason,
        };
        if bytes.len() < 28 {
            return Err(bad(format!(
                "{} bytes is shorter than the 28-byte header and checksum",
                bytes.len()
            )));
        }
        if &bytes[..8] != CODEBOOK_MAGIC {
            return Err(bad("missing DRPCBOOK magic: not a codebook file".into()));
        }
        let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
        let version = u32_at(8);
        if version != CODEBOOK_VERSION {
            return Err(bad(format!(
                "format version {version} is not supported (this build reads version {CODEBOOK_VERSION})"
            )));
        }
        let (k, d) = (u32_at(12) as usize, u32_at(16) as usize);
        let expected = 20usize
            .checked_add(
                k.checked_mul(d)
                    .and_then(|n| n.checked_mul(4))
                    .unwrap_or(usize::MAX),
            )
            .and_then(|n| n.checked_add(8));
        if expected != Some(bytes.len()) {
            return Err(bad(format!(
                "length {} bytes does not match k = {k}, d = {d} (truncated or corrupt)",
                bytes.len()
            )));
        }
        let body = &bytes[..bytes.len() - 8];
        let stored = u64::from_le_bytes(bytes[bytes.len() - 8..].try_into().unwrap());
        if fnv1a(body) != stored {
            return Err(bad("checksum mismatch (file is corrupt)".into()));
        }
        let atoms = body[20..]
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

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}
