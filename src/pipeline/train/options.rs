//! `drape train`'s options: the command line's fields over the paper's defaults and a
//! `--config` JSON, merged into one [`PipelineConfig`] (the CLI and `python -m
//! drape.distributed train` share it).

use super::*;

/// `drape train`'s options over the paper defaults: the one place where the CLI, `drape select`
/// and `python -m drape.distributed train` turn them into a [`PipelineConfig`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrainOptions {
    /// A JSON file of configuration fields (the rest keep their defaults).
    pub config: Option<std::path::PathBuf>,
    /// Start from [`PipelineConfig::small`] rather than the paper's configuration.
    pub small: bool,
    pub seed: Option<u64>,
    /// Codebook size k (layer 1's columns, when they are the 1×1 level, follow it).
    pub codebook_size: Option<usize>,
    pub lambda: Option<f32>,
    /// Dense SIFT step and bin size, pixels.
    pub step: Option<usize>,
    pub bin: Option<usize>,
    /// Longer side of the resized crop, pixels.
    pub crop_size: Option<usize>,
    /// Height groups to train on.
    pub groups: Option<Vec<u8>>,
}

impl TrainOptions {
    /// The configuration, validated; a key of the file that no field takes is refused.
    pub fn config(&self) -> Result<PipelineConfig> {
        let mut cfg = if self.small {
            PipelineConfig::small()
        } else {
            PipelineConfig::default()
        };
        if let Some(p) = &self.config {
            let bad = |message: String| Error::invalid("config", p.display().to_string(), message);
            let bytes =
                crate::dataset::integrity::read_regular(p, crate::limits::MAX_CONFIG_BYTES)?;
            let text = String::from_utf8_lossy(&bytes);
            let over: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
            let mut base = serde_json::to_value(&cfg).map_err(|e| bad(e.to_string()))?;
            merge_json(&mut base, over.clone());
            cfg = serde_json::from_value(base).map_err(|e| bad(e.to_string()))?;
            let parsed = serde_json::to_value(&cfg).map_err(|e| bad(e.to_string()))?;
            crate::config_check::no_unknown_keys(&over, &parsed).map_err(|key| {
                bad(format!(
                    "unknown key {key} (a misspelt field would be ignored)"
                ))
            })?;
        }
        if let Some(s) = self.seed {
            cfg.seed = s;
        }
        if let Some(k) = self.codebook_size {
            cfg.dict.n_atoms = k;
            if let classifier::Layer1Features::Columns { start: 0, .. } =
                cfg.classifier.layer1_features
            {
                cfg.classifier.layer1_features =
                    classifier::Layer1Features::Columns { start: 0, len: k };
            }
        }
        if let Some(l) = self.lambda {
            cfg.dict.lambda = l;
        }
        if let Some(s) = self.step {
            cfg.sift.step = s;
        }
        if let Some(b) = self.bin {
            cfg.sift.bin_size = b;
        }
        if let Some(c) = self.crop_size {
            cfg.crop_size_px = c;
        }
        if self.groups.is_some() {
            cfg.train_groups = self.groups.clone();
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

/// `over` merged into `base`, object by object.
pub fn merge_json(base: &mut serde_json::Value, over: serde_json::Value) {
    match (base, over) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (k, v) in o {
                merge_json(b.entry(k).or_insert(serde_json::Value::Null), v);
            }
        }
        (b, o) => *b = o,
    }
}
