//! The dataset's manifest (`manifest.json`): the generation config, every finished shard with
//! its SHA-256 and how its drape ended, and whether the generation completed. A [`Dataset`] is a
//! directory read through its manifest, one shard at a time, each checked against its hash.

use super::shard::{Shard, ShardMeta, read_shard_checked, read_shard_mesh};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The manifest of a dataset directory (`manifest.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Manifest format version; readers refuse others.
    pub format: u32,
    pub code_version: String,
    /// The generation config, as JSON; a rerun with another config is refused unless forced.
    pub config: serde_json::Value,
    pub shards: Vec<ManifestShard>,
    /// False while a generation is under way (or was killed); the listed shards are complete.
    pub complete: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ManifestShard {
    /// File name relative to the dataset directory.
    pub file: String,
    pub garment: String,
    pub category: String,
    pub label: u32,
    pub views: usize,
    /// SHA-256 of the finished file (lower-case hex), checked whenever the shard is read.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sha256: Option<String>,
    /// How its drape ended (shards of a drape; not synthetic ones).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drape: Option<DrapeRecord>,
}

/// How a shard's drape ended, as the manifest lists it (from its [`ShardMeta::drape_stats`]),
/// so that a dataset's drapes can be judged without opening its shards.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DrapeRecord {
    /// The rest criterion was met (not the step budget).
    pub at_rest: bool,
    pub steps: usize,
    /// Largest edge stretch l/L − 1 at the end.
    pub max_strain: f64,
    /// Layer crossings at the end ([`cloth_sim::sim::metrics::nonlocal_self_intersections`]).
    pub crossings: usize,
}

impl DrapeRecord {
    pub fn of(s: &cloth_sim::DrapeStats) -> Self {
        Self {
            at_rest: s.rest_reached,
            steps: s.steps,
            max_strain: s.max_strain,
            crossings: s.crossings,
        }
    }

    /// The record of a shard's metadata (`None` where it holds no drape statistics).
    pub fn of_meta(meta: &ShardMeta) -> Option<Self> {
        serde_json::from_str::<cloth_sim::DrapeStats>(&meta.drape_stats)
            .ok()
            .map(|s| Self::of(&s))
    }
}

pub const MANIFEST_FORMAT: u32 = 1;
pub const MANIFEST: &str = "manifest.json";

/// A dataset directory: its manifest, and shards streamed one at a time.
pub struct Dataset {
    pub dir: PathBuf,
    pub manifest: Manifest,
}

/// Reads and checks a manifest file.
pub fn read_manifest(path: &Path) -> Result<Manifest> {
    let bytes = crate::dataset::integrity::read_regular(path, crate::limits::MAX_LISTING_BYTES)?;
    let text = String::from_utf8_lossy(&bytes);
    let manifest: Manifest = serde_json::from_str(&text).map_err(|e| Error::Dataset {
        path: path.into(),
        message: format!("manifest is not valid: {e}"),
    })?;
    if manifest.format != MANIFEST_FORMAT {
        return Err(Error::Dataset {
            path: path.into(),
            message: format!(
                "manifest format {} (this drape reads format {MANIFEST_FORMAT})",
                manifest.format
            ),
        });
    }
    Ok(manifest)
}

impl Dataset {
    pub fn open(dir: &Path) -> Result<Self> {
        Ok(Self {
            dir: dir.into(),
            manifest: read_manifest(&dir.join(MANIFEST))?,
        })
    }

    /// Streams the shards in manifest order; only one is in memory at a time.
    pub fn shards(&self) -> impl Iterator<Item = Result<Shard>> + '_ {
        self.manifest.shards.iter().map(|s| self.read_shard(s))
    }

    /// Reads one shard of the manifest, checked against its recorded hash.
    pub fn read_shard(&self, entry: &ManifestShard) -> Result<Shard> {
        read_shard_checked(&self.dir.join(&entry.file), entry.sha256.as_deref())
    }

    /// One shard's draped mesh alone (PLY bytes), checked like [`Self::read_shard`].
    pub fn read_mesh(&self, entry: &ManifestShard) -> Result<Option<Vec<u8>>> {
        read_shard_mesh(&self.dir.join(&entry.file), entry.sha256.as_deref())
    }
}
