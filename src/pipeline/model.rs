//! The trained model: one versioned, checksummed file holding everything recognition needs.
//!
//! The file is an [`envelope`] with magic `DRAPEMDL` and the model format (length, FNV-1a
//! checksum, atomic write) around a CBOR payload of [`Model`]: codebook, both SVM layers, the
//! pipeline configuration, the garments' geometry tables, the code version and a training
//! summary. CBOR keeps JSON's field names (a reader of another version can still read the
//! versions and say why it refuses) but stores floats as bits: every value exact, the file
//! about half the size of JSON and read several times faster, which is the wait before a
//! robot's first frame. `python3 -c "import cbor2; …"` or any CBOR reader inspects it. A model
//! written by another format or another drape version is refused with a message saying so
//! (the feature path must be the one the SVMs were trained on).
//!
//! The checksum proves the payload is the one written, not that it is coherent: a loaded model
//! is also checked against itself ([`Model::check`]) — codebook shape and norms, the
//! classifier's tables, the garments' geometry tables and how they index each other, the
//! training range of [`super::range`] — so an
//! edited or miswritten model is refused with the inconsistency named instead of panicking or
//! answering with a category no garment names.

use super::PipelineConfig;
use super::range::TrainingRange;
use crate::error::{Error, IoContext, Result};
use classifier::TwoLayerClassifier;
use serde::{Deserialize, Serialize};
use sparse_code::Codebook;
use std::path::Path;

pub const MODEL_MAGIC: &[u8; 8] = b"DRAPEMDL";
/// 2: CBOR payload (1 was JSON).
pub const MODEL_FORMAT: u32 = 2;
pub const CODE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// One garment the model knows: its layer-1 category id is its index in [`Model::garments`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GarmentInfo {
    pub name: String,
    pub category: String,
    /// Grasp point labels 1..=n.
    pub labels: usize,
    /// Flat-garment coordinates of each label (metres, `flat[id − 1]`).
    pub flat: Vec<[f64; 3]>,
    /// Euclidean label distances on the flat garment, cm, `n × n` row-major.
    pub euclidean_cm: Vec<f64>,
}

impl GarmentInfo {
    pub fn distance_cm(&self, a: u32, b: u32) -> f64 {
        self.euclidean_cm[(a as usize - 1) * self.labels + (b as usize - 1)]
    }
    pub fn max_distance_cm(&self) -> f64 {
        self.euclidean_cm.iter().copied().fold(0.0, f64::max)
    }
}

/// What training saw and how long it took.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingSummary {
    pub dataset: String,
    pub shards: usize,
    pub views: usize,
    /// Views without a garment or without any descriptor on it.
    pub views_skipped: usize,
    pub codebook_samples: usize,
    pub mean_descriptors_per_view: f64,
    pub mean_nonzeros_per_code: f64,
    pub seconds_sift_sample: f64,
    pub seconds_codebook: f64,
    pub seconds_features: f64,
    pub seconds_svm: f64,
    pub seconds_total: f64,
}

impl TrainingSummary {
    /// What training saw and how long each pass took, for a person (`out`: the model file).
    pub fn describe(&self, out: &Path) -> String {
        format!(
            "{}: trained on {} views of {} shards ({} skipped) in {:.1} s (sample {:.1} s, codebook {:.1} s, features {:.1} s, SVMs {:.1} s)",
            out.display(),
            self.views,
            self.shards,
            self.views_skipped,
            self.seconds_total,
            self.seconds_sift_sample,
            self.seconds_codebook,
            self.seconds_features,
            self.seconds_svm
        )
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model {
    pub format: u32,
    pub code_version: String,
    pub config: PipelineConfig,
    pub codebook: Codebook,
    pub classifier: TwoLayerClassifier,
    pub garments: Vec<GarmentInfo>,
    pub training: TrainingSummary,
    /// The size and shape of the objects training saw, for the "no garment" answer.
    #[serde(default)]
    pub range: TrainingRange,
    /// The grasp point estimator over the whole garment (`None`: trained without one).
    #[serde(default)]
    pub point: Option<super::point::PointEstimator>,
    /// The hanging shapes that place regrasp targets (empty: trained without them).
    #[serde(default)]
    pub shapes: super::shape::Shapes,
}

#[derive(Deserialize)]
struct Versions {
    format: u32,
    code_version: String,
}

impl Model {
    /// SHA-256 (hex) of what the model computes — configuration, codebook, classifier,
    /// garments and training range — leaving out the training summary (its timings and the
    /// dataset's path). Two trainings of the same data with the same configuration give the
    /// same fingerprint, on one machine or on a cluster.
    pub fn fingerprint(&self) -> String {
        let content = (
            self.format,
            &self.code_version,
            &self.config,
            &self.codebook,
            &self.classifier,
            &self.garments,
            &self.range,
            &self.point,
            &self.shapes,
        );
        // Serialising plain data to memory does not fail.
        let bytes = serde_json::to_vec(&content).unwrap_or_default();
        crate::dataset::integrity::sha256_hex(&bytes)
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        let mut payload = Vec::new();
        ciborium::into_writer(self, &mut payload).map_err(|e| Error::ModelFile {
            path: path.into(),
            reason: format!("serialisation failed: {e}"),
        })?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).at(dir)?;
        }
        envelope::save(path, MODEL_MAGIC, self.format, &payload).at(path)
    }

    pub fn load(path: &Path) -> Result<Self> {
        let bytes = crate::dataset::integrity::read_regular(path, crate::limits::MAX_MODEL_BYTES)?;
        let bad = |reason: String| Error::ModelFile {
            path: path.into(),
            reason,
        };
        let opened = envelope::open(&bytes, MODEL_MAGIC, "model written by `drape train`")
            .map_err(|e| bad(e.to_string()))?;
        let (format, payload) = (opened.format, opened.payload);
        // Decoded once, whole: the versions are checked on the result. Only a payload that
        // does not decode as this version's model is read again for its versions alone (a
        // partial decode still walks the whole payload: it would double every load).
        let (v, model) = match ciborium::from_reader::<Self, _>(payload) {
            Ok(m) => (
                Versions {
                    format: m.format,
                    code_version: m.code_version.clone(),
                },
                Ok(m),
            ),
            Err(e) => (
                ciborium::from_reader::<Versions, _>(payload)
                    .map_err(|_| bad(format!("unreadable payload: {e}")))?,
                Err(e),
            ),
        };
        // The checksum covers the payload only: a header that disagrees with it is damaged,
        // not a model of another format.
        if format != v.format {
            return Err(bad(format!(
                "the header says model format {format}, the checksummed payload {} (the header is damaged)",
                v.format
            )));
        }
        if format != MODEL_FORMAT || v.code_version != CODE_VERSION {
            return Err(Error::ModelVersion {
                path: path.into(),
                found_format: format,
                expected_format: MODEL_FORMAT,
                found_code: v.code_version,
                expected_code: CODE_VERSION.into(),
            });
        }
        let model = model.map_err(|e| bad(format!("unreadable payload: {e}")))?;
        model.check().map_err(|e| bad(e.to_string()))?;
        Ok(model)
    }

    /// Checks that the parts of a model agree (see the module documentation).
    pub fn check(&self) -> Result<()> {
        let bad = |reason: String| Error::invalid("model", "(loaded)", reason);
        self.config.validate()?;
        self.codebook.check()?;
        if self.codebook.d != 128 {
            return Err(bad(format!(
                "codebook atoms have {} dimensions; dense SIFT descriptors have 128",
                self.codebook.d
            )));
        }
        if self.codebook.k != self.config.dict.n_atoms {
            return Err(bad(format!(
                "codebook of {} atoms, configuration says {}",
                self.codebook.k, self.config.dict.n_atoms
            )));
        }
        self.range.validate().map_err(bad)?;
        self.classifier.check_fitted()?;
        if self.classifier.n_features() != self.classifier_dim() {
            return Err(bad(format!(
                "the classifier takes {} features; the codebook and pyramid give {}",
                self.classifier.n_features(),
                self.classifier_dim()
            )));
        }
        let tables = self.classifier.geometry();
        if tables.len() != self.garments.len() {
            return Err(bad(format!(
                "{} garments but {} classifier geometry tables",
                self.garments.len(),
                tables.len()
            )));
        }
        for (g, table) in self.garments.iter().zip(tables) {
            let n = g.labels;
            if n == 0 || n > crate::limits::MAX_LABEL as usize {
                return Err(bad(format!("garment {} has {n} labels", g.name)));
            }
            if g.flat.len() != n || table.len() != n || g.euclidean_cm.len() != n * n {
                return Err(bad(format!(
                    "garment {}: {n} labels but {} flat coordinates, {} geometry entries, {} distances",
                    g.name,
                    g.flat.len(),
                    table.len(),
                    g.euclidean_cm.len()
                )));
            }
            let finite = g.flat.iter().flatten().chain(&g.euclidean_cm);
            if let Some(v) = finite.copied().find(|v| !v.is_finite()) {
                return Err(bad(format!("garment {}: geometry value {v}", g.name)));
            }
        }
        match &self.point {
            Some(p) => {
                p.check(self.garments.len())?;
                let sites: Vec<usize> = p.categories.iter().map(|c| c.sites.len()).collect();
                self.shapes.check(&sites)?;
            }
            None if !self.shapes.categories.is_empty() => {
                return Err(bad("hanging shapes without a point estimator".into()));
            }
            None => {}
        }
        Ok(())
    }

    /// The garment of a layer-1 category id.
    pub fn garment(&self, category: u32) -> Option<&GarmentInfo> {
        self.garments.get(category as usize)
    }
}
