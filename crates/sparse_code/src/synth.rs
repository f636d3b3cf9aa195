//! SIFT-like synthetic descriptors and raw descriptor files.
//!
//! Real dense-SIFT descriptors of rendered depth images come from the `features` stage; until
//! the pipeline produces them, tests and benchmarks use descriptors with the same statistics
//! that matter for coding: 128 = 4×4 cells × 8 orientation bins, non-negative, L2-normalised,
//! clamped at 0.2 and renormalised (Lowe's rule, as VLFeat does), with cluster structure (each
//! descriptor mixes 1–3 of `n_clusters` edge patterns, so a few atoms explain it). Descriptors
//! written by the real pipeline as raw little-endian f32 can be read with
//! [`read_f32_descriptors`] and used in their place.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Gamma, Normal};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, check_rows};

/// SIFT descriptor dimension.
pub const SIFT_DIM: usize = 128;

/// Parameters of the synthetic descriptor generator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SiftLikeConfig {
    /// Number of underlying edge patterns.
    pub n_clusters: usize,
    /// Most patterns mixed into one descriptor.
    pub max_mixture: usize,
    /// Standard deviation of the log-normal multiplicative noise per bin.
    pub noise: f32,
    pub seed: u64,
}

impl Default for SiftLikeConfig {
    fn default() -> Self {
        Self {
            n_clusters: 256,
            max_mixture: 3,
            noise: 0.35,
            seed: 7,
        }
    }
}

/// `n` SIFT-like descriptors, `n × 128` row-major.
pub fn sift_like(n: usize, cfg: &SiftLikeConfig) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let n_clusters = cfg.n_clusters.max(1);
    let gamma = Gamma::new(2.0, 1.0).expect("valid gamma");
    // An edge pattern: a straight edge at angle φ through the patch with offset ρ; cells near it
    // vote strongly for the orientation φ, the others weakly for random orientations.
    let centers: Vec<[f64; SIFT_DIM]> = (0..n_clusters)
        .map(|_| {
            let phi = rng.random_range(0.0..std::f64::consts::TAU);
            let rho = rng.random_range(-1.5..1.5);
            let mut h = [0.0f64; SIFT_DIM];
            for cy in 0..4 {
                for cx in 0..4 {
                    let (px, py) = (cx as f64 - 1.5, cy as f64 - 1.5);
                    let dist = (px * phi.cos() + py * phi.sin() - rho).abs();
                    let strength = (-dist * dist).exp() * gamma.sample(&mut rng)
                        + 0.05 * gamma.sample(&mut rng);
                    let local = if dist < 1.2 {
                        phi
                    } else {
                        rng.random_range(0.0..std::f64::consts::TAU)
                    };
                    for o in 0..8 {
                        let ang = o as f64 * std::f64::consts::TAU / 8.0;
                        let dtheta = (ang - local).sin().atan2((ang - local).cos());
                        h[(cy * 4 + cx) * 8 + o] = strength * (-2.0 * dtheta * dtheta).exp();
                    }
                }
            }
            h
        })
        .collect();
    let noise = Normal::new(0.0, cfg.noise as f64).expect("valid noise");
    let mut out = Vec::with_capacity(n * SIFT_DIM);
    let mut v = [0.0f64; SIFT_DIM];
    for _ in 0..n {
        v.fill(0.0);
        let m = rng.random_range(1..=cfg.max_mixture.max(1));
        for _ in 0..m {
            let c = &centers[rng.random_range(0..n_clusters)];
            let w = gamma.sample(&mut rng);
            for (vi, ci) in v.iter_mut().zip(c) {
                *vi += w * ci;
            }
        }
        for vi in v.iter_mut() {
            *vi = (*vi * noise.sample(&mut rng).exp() + 0.002 * gamma.sample(&mut rng)).max(0.0);
        }
        normalize(&mut v);
        v.iter_mut().for_each(|x| *x = x.min(0.2));
        normalize(&mut v);
        out.extend(v.iter().map(|&x| x as f32));
    }
    out
}

fn normalize(v: &mut [f64]) {
    let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if norm > 0.0 {
        v.iter_mut().for_each(|x| *x /= norm);
    }
}

/// Reads descriptors stored as raw little-endian f32, `d` values per descriptor.
pub fn read_f32_descriptors(path: impl AsRef<Path>, d: usize) -> Result<Vec<f32>> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if bytes.len() % 4 != 0 {
        return Err(Error::DimensionMismatch {
            what: "raw f32 file length in bytes (multiple of 4)",
            got: bytes.len(),
            expected: bytes.len() / 4 * 4,
        });
    }
    let x: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    check_rows("descriptors file", &x, d)?;
    Ok(x)
}

/// Writes values as raw little-endian f32.
pub fn write_f32(path: impl AsRef<Path>, x: &[f32]) -> Result<()> {
    let path = path.as_ref();
    let bytes: Vec<u8> = x.iter().flat_map(|v| v.to_le_bytes()).collect();
    envelope::write_atomic(path, &bytes).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}
