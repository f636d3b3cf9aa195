//! Test sets from outside drape: a directory with a `truth.json` and depth frames, so that a
//! model is scored on a real recording or on another simulator's renders with the same Tables
//! II, III and Fig. 7 as on a drape test set.
//!
//! ```json
//! {"grasps": [
//!   {"frames": "grasp_017/", "category": "jeans", "garment": "jeans", "label": 12},
//!   {"frames": "pick_3.mcap", "topic": "/camera/depth/image", "category": "shorts",
//!    "grasp_point": [0.12, 0.30]},
//!   {"frames": "g5/", "category": "sweater", "garment": "my/sweater.obj", "grasp_vertex": 811}
//! ]}
//! ```
//!
//! * `frames` (relative to the directory): a directory of `.npy` / PNG16 depth frames, one
//!   file, or an `.mcap` recording (`topic`, default `/camera/depth/image`). Frames without a
//!   mask are segmented as `drape recognize` does.
//! * `category`: the true category (one the model knows).
//! * `garment` (default: the category's built-in template): a built-in template name or a
//!   garment file `PATH.obj` with `PATH.labels.json` beside it (relative paths from the
//!   directory); `size` (S/M/L, default M) and `edge_length` (metres, default `cloth_sim::garment::DEFAULT_EDGE_LENGTH`) give the
//!   template's mesh, which `grasp_vertex` indexes.
//! * where the grasp was, one of: `label` (a grasp point label id), `grasp_vertex` (a vertex
//!   of that garment's mesh) or `grasp_point` (flat-garment coordinates in metres, `[x, y]` or
//!   `[x, y, z]`, the frame `drape garments --export` writes). A grasp given by vertex or point
//!   is scored from that point, to the nearest symmetric image (as random grasps are), and its
//!   true label is the label nearest it.
//! * `fx` (optional): the depth camera's focal length in pixels, for the garment's metric size
//!   (default: a Kinect's 525 px at 640 px wide, scaled to the frame width).

use super::input::read_input;
use super::model::Model;
use super::range::ObjectStats;
use super::recognize::{Recognizer, StageTimes};
use super::train::{FeatureSet, ViewMeta};
use crate::dataset::variation::{GraspTruth, nearest_label};
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::Deserialize;
use std::path::Path;

/// The name of the ground-truth file of an external test set.
pub const TRUTH_FILE: &str = "truth.json";

/// Most grasps in one truth file (each is read and featurised).
pub const MAX_GRASPS: usize = 100_000;

/// `truth.json` (module docs).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthFile {
    pub grasps: Vec<TruthGrasp>,
}

/// One grasp of `truth.json` (module docs).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthGrasp {
    pub frames: String,
    #[serde(default)]
    pub topic: Option<String>,
    pub category: String,
    #[serde(default)]
    pub garment: Option<String>,
    #[serde(default)]
    pub size: Option<String>,
    #[serde(default)]
    pub edge_length: Option<f32>,
    #[serde(default)]
    pub label: Option<u32>,
    #[serde(default)]
    pub grasp_vertex: Option<u32>,
    #[serde(default)]
    pub grasp_point: Option<Vec<f64>>,
    /// Focal length of the depth camera, pixels (default: a Kinect's, scaled to the frame
    /// width).
    #[serde(default)]
    pub fx: Option<f64>,
}

/// Whether `dir` is an external test set (holds a `truth.json`).
pub fn is_external(dir: &Path) -> bool {
    dir.join(TRUTH_FILE).is_file()
}

fn bad(path: &Path, field: String, message: impl Into<String>) -> Error {
    Error::Input {
        path: path.into(),
        reason: format!("{field}: {}", message.into()),
    }
}

/// Reads and checks `dir/truth.json`.
pub fn read_truth(dir: &Path) -> Result<TruthFile> {
    let path = dir.join(TRUTH_FILE);
    let bytes = crate::dataset::integrity::read_regular(&path, crate::limits::MAX_LISTING_BYTES)?;
    let t: TruthFile = serde_json::from_slice(&bytes).map_err(|e| Error::Input {
        path: path.clone(),
        reason: format!("not a valid truth file: {e}"),
    })?;
    if t.grasps.is_empty() || t.grasps.len() > MAX_GRASPS {
        return Err(bad(
            &path,
            "grasps".into(),
            format!(
                "lists {} grasps; 1..={MAX_GRASPS} are needed",
                t.grasps.len()
            ),
        ));
    }
    for (i, g) in t.grasps.iter().enumerate() {
        let given = [
            g.label.is_some(),
            g.grasp_vertex.is_some(),
            g.grasp_point.is_some(),
        ]
        .iter()
        .filter(|&&b| b)
        .count();
        if given != 1 {
            return Err(bad(
                &path,
                format!("grasps[{i}]"),
                "give exactly one of `label`, `grasp_vertex` or `grasp_point`",
            ));
        }
        if let Some(fx) = g.fx
            && !(fx.is_finite() && fx > 0.0)
        {
            return Err(bad(
                &path,
                format!("grasps[{i}].fx"),
                format!("{fx} must be a positive focal length in pixels"),
            ));
        }
        if let Some(p) = &g.grasp_point
            && !((2..=3).contains(&p.len()) && p.iter().all(|v| v.is_finite()))
        {
            return Err(bad(
                &path,
                format!("grasps[{i}].grasp_point"),
                format!("{p:?} must be 2 or 3 finite numbers (metres)"),
            ));
        }
    }
    Ok(t)
}

/// The truth of one grasp: its category id in the model, its label and where it was.
fn grasp_truth(
    dir: &Path,
    i: usize,
    g: &TruthGrasp,
    model: &Model,
) -> Result<(u32, u32, GraspTruth)> {
    let path = dir.join(TRUTH_FILE);
    let category = model
        .garments
        .iter()
        .position(|m| m.category == g.category || m.name == g.category)
        .ok_or_else(|| {
            bad(
                &path,
                format!("grasps[{i}].category"),
                format!(
                    "{:?} is not a category of the model ({})",
                    g.category,
                    model
                        .garments
                        .iter()
                        .map(|m| m.category.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })? as u32;
    let spec = g.garment.clone().unwrap_or_else(|| g.category.clone());
    let size = match &g.size {
        Some(s) => cloth_sim::Size::from_name(s).ok_or_else(|| {
            bad(
                &path,
                format!("grasps[{i}].size"),
                format!("{s:?} is not XS, S, M, L or XL"),
            )
        })?,
        None => cloth_sim::Size::M,
    };
    let cfg = crate::dataset::generate::GenerateConfig {
        size,
        edge_length: g
            .edge_length
            .unwrap_or(cloth_sim::garment::DEFAULT_EDGE_LENGTH),
        ..Default::default()
    };
    let spec = if crate::dataset::generate::is_garment_file(&spec) {
        dir.join(&spec).display().to_string()
    } else {
        spec
    };
    let garment = crate::dataset::generate::load_garment(&spec, &cfg, &Default::default())?;
    let flat = garment.geometry.flat.clone();
    let (point, vertex, random) = match (g.label, g.grasp_vertex, &g.grasp_point) {
        (Some(l), _, _) => {
            let v = garment
                .label(l)
                .map_err(|e| bad(&path, format!("grasps[{i}].label"), e.to_string()))?;
            (flat[l as usize - 1], v.vertex, false)
        }
        (_, Some(v), _) => {
            let p = garment.vertices.get(v as usize).ok_or_else(|| {
                bad(
                    &path,
                    format!("grasps[{i}].grasp_vertex"),
                    format!(
                        "vertex {v} does not exist: {spec} has {} vertices",
                        garment.vertices.len()
                    ),
                )
            })?;
            (p.map(|c| c as f64), v, true)
        }
        (_, _, Some(p)) => (
            [p[0], p[1], p.get(2).copied().unwrap_or(0.0)],
            u32::MAX,
            true,
        ),
        _ => unreachable!("read_truth checks that one is given"),
    };
    let label = g.label.unwrap_or_else(|| nearest_label(&flat, point));
    let extent = crate::dataset::surface::Extent::of(&garment)?;
    let truth = GraspTruth {
        random,
        drape: 0,
        vertex,
        point,
        label_points: flat,
        other_layer: false,
        proportions: Default::default(),
        bend_factor: 1.0,
        start_roll_deg: 0.0,
        yaw_deg: 0.0,
        start_curl: 0.0,
        start_curl_axis_deg: 0.0,
        tilt_deg: 0.0,
        tilt_axis_deg: 0.0,
        site: None,
        layer: Some(extent.layer(point)),
        unit: Some(extent.to_unit(point)),
        panel: None,
        family: None,
        cloth: None,
        size: Some(size),
        instance: Some(crate::dataset::surface::Instance {
            spec: spec.clone(),
            size,
            edge_length: cfg.edge_length,
            proportions: Default::default(),
        }),
    };
    Ok((category, label, truth))
}

/// The pooled features of every frame of an external test set, one "shard" per grasp, with
/// each grasp's truth. Frames without a garment (or without descriptors) are skipped, as
/// `drape recognize` skips them.
pub fn external_features(dir: &Path, model: &Model) -> Result<FeatureSet> {
    let truth = read_truth(dir)?;
    let rec = Recognizer::new(model)?;
    let mut fs = FeatureSet {
        d: model.classifier_dim(),
        ..Default::default()
    };
    for (i, g) in truth.grasps.iter().enumerate() {
        let (category, label, t) = grasp_truth(dir, i, g, model)?;
        let frames = read_input(
            &dir.join(&g.frames),
            g.topic.as_deref().unwrap_or("/camera/depth/image"),
        )?;
        let rows: Vec<Option<(Vec<f32>, ObjectStats)>> = frames
            .par_iter()
            .map(|f| {
                let focal =
                    g.fx.unwrap_or_else(|| super::camera::default_focal_px(f.width));
                rec.frame_feature_stats(f, focal, &mut StageTimes::default())
            })
            .collect::<Result<_>>()?;
        for r in rows {
            match r {
                Some((x, stats)) => {
                    fs.x.extend(x);
                    fs.stats.push(stats);
                    fs.meta.push(ViewMeta {
                        shard: i,
                        category,
                        label,
                        height_group: 0,
                    });
                }
                None => fs.skipped += 1,
            }
        }
        fs.truth.push(Some(t));
    }
    if fs.is_empty() {
        return Err(Error::Input {
            path: dir.into(),
            reason: "no frame of the truth file's grasps shows a garment".into(),
        });
    }
    Ok(fs)
}
