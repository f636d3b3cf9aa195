//! `drape recognize`: depth frames of one grasp → category, grasp point label, its flat-garment
//! coordinates and the vote share.
//!
//! Each frame is segmented ([`super::segment`], unless it carries a mask), then follows
//! the training path exactly ([`super::view`]); the frames' feature vectors go to the
//! two-layer classifier as one group (layer-1 vote with the model's threshold, layer 2 and
//! Algorithm 1). A grasp whose object is not garment-like for the model (a wall, a box, a
//! garment merged with the wall behind it; [`super::range`]), or that shows no object at all,
//! is answered with no category and the reason.

use super::camera::Pinhole;
use super::input::{DepthImage, Stamp};
use super::model::Model;
use super::point::PointEstimate;
use super::range::ObjectStats;
use super::segment::{SceneHint, SegmentConfig, segment_scene};
use super::view::{self, ViewCrop};
use crate::error::{Error, Result, input_err};
use ::features::DenseSift;
use classifier::Decision;
use matrix::MatrixView;
use serde::Serialize;
use sparse_code::Encoder;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A model prepared for recognition (SIFT extractor and the codebook's Gram matrix). It owns
/// its model (shared through an [`Arc`]), so it can be kept, moved and sent between threads
/// on its own.
pub struct Recognizer {
    pub model: Arc<Model>,
    pub dsift: DenseSift,
    pub encoder: Encoder<'static>,
    pub segment: SegmentConfig,
}

/// Wall time of each stage of one frame.
#[derive(Clone, Debug, Default, Serialize)]
pub struct StageTimes {
    pub segment: Duration,
    pub crop: Duration,
    pub sift: Duration,
    pub encode: Duration,
    pub pool: Duration,
}

/// The answer for one grasp.
#[derive(Clone, Debug, Serialize)]
pub struct Recognition {
    /// Garment category (`None`: see [`Self::reason`]).
    pub category: Option<String>,
    pub garment: Option<String>,
    pub vote_share: f64,
    pub label: Option<u32>,
    /// Flat-garment coordinates of the label, metres.
    pub flat_xyz: Option<[f64; 3]>,
    /// A grasp point between the labels (beyond the paper): Algorithm 1's final mean of the
    /// labels it kept, flat-garment metres; the label is the one nearest it.
    pub estimate_xyz: Option<[f64; 3]>,
    /// The labels Algorithm 1 kept (their mean is `estimate_xyz`).
    pub kept_labels: Vec<u32>,
    /// The grasp point estimator's answer: a point of the whole garment with its vertex,
    /// layer, panel, uncertainty radius and alternatives ([`super::point`]), in `point_frame`.
    pub point: Option<PointEstimate>,
    /// The grasp point label nearest `point` (under the garment's symmetry) and its point.
    pub point_nearest_label: Option<u32>,
    pub point_nearest_label_xyz: Option<[f64; 3]>,
    /// The frame of `point`, `flat_xyz` and `estimate_xyz`, in words.
    pub point_frame: Option<String>,
    pub frames: usize,
    /// Frames with a garment and descriptors (the others are skipped).
    pub frames_used: usize,
    pub frame_categories: Vec<String>,
    pub frame_labels: Vec<u32>,
    /// Frames skipped, each with its source and why (no valid depth, no garment in range).
    pub skipped: Vec<String>,
    /// Why no category is named: `"no garment: …"` (no object, or one unlike every garment
    /// training saw) or `"undecided: …"` (the vote is below the threshold — regrasp); `None`
    /// when a category is named.
    pub reason: Option<String>,
    /// The intrinsics of the first frame (pixels) and where they came from.
    pub intrinsics: Option<Pinhole>,
    pub intrinsics_source: String,
    /// Whether any frame was recognised with assumed intrinsics (a Kinect's 525 px at 640 px
    /// wide, scaled to the width): its metric size is then only as right as that guess.
    pub intrinsics_assumed: bool,
    /// Frame id and stamp of the last frame used (ROS inputs).
    pub stamp: Option<Stamp>,
    /// Where, in the last used frame, the garment is held ([`super::locate`]).
    pub grasp_in_camera: Option<super::locate::Located>,
    /// The regrasp target asked for, located in the last used frame ([`super::regrasp`]).
    pub regrasp: Option<super::shape::RegraspTarget>,
    /// Why the regrasp target asked for could not be located.
    pub regrasp_unavailable: Option<String>,
}

impl Recognizer {
    /// Prepares a copy of `model` (see [`Recognizer::shared`] to share one without a copy).
    pub fn new(model: &Model) -> Result<Self> {
        Self::shared(Arc::new(model.clone()))
    }

    /// Prepares `model` for recognition, sharing it.
    pub fn shared(model: Arc<Model>) -> Result<Self> {
        Ok(Self {
            dsift: DenseSift::new(model.config.sift.clone())?,
            encoder: Encoder::owned(model.codebook.clone(), &model.config.dict.lasso_config())?,
            segment: SegmentConfig::default(),
            model,
        })
    }

    /// The garment's mask in a frame: its own, else the segmentation's; `Err` says why there
    /// is none.
    pub fn mask(&self, f: &DepthImage) -> std::result::Result<std::borrow::Cow<'_, [u8]>, String> {
        match &f.mask {
            Some(m) => Ok(std::borrow::Cow::Owned(m.clone())),
            None => {
                let hint = SceneHint {
                    gripper: f.gripper,
                    down: f.tf.as_ref().map(|t| t.down),
                };
                segment_scene(
                    f.width,
                    f.height,
                    &f.depth,
                    &f.pinhole().0,
                    &hint,
                    &self.segment,
                )
                .map(std::borrow::Cow::Owned)
            }
        }
    }

    /// The garment crop of a frame (its mask, else the segmentation); `Err` says why none.
    pub fn crop_or_why(
        &self,
        f: &DepthImage,
        t: &mut StageTimes,
    ) -> std::result::Result<ViewCrop, String> {
        self.crop_and_mask(f, t).map(|(c, _)| c)
    }

    /// [`Self::crop_or_why`] with the garment's mask in the full frame.
    fn crop_and_mask(
        &self,
        f: &DepthImage,
        t: &mut StageTimes,
    ) -> std::result::Result<(ViewCrop, Vec<u8>), String> {
        let s = Instant::now();
        let mask = self.mask(f);
        t.segment += s.elapsed();
        let mask = mask?.into_owned();
        let s = Instant::now();
        let c = view::crop_and_resize(
            f.width,
            f.height,
            &f.depth,
            &mask,
            self.model.config.crop_margin_px,
            self.model.config.crop_size_px,
        );
        t.crop += s.elapsed();
        c.map(|c| (c, mask))
            .ok_or_else(|| "the garment's mask is empty".into())
    }

    /// The garment crop of a frame (its mask, else the segmentation).
    pub fn crop(&self, f: &DepthImage, t: &mut StageTimes) -> Option<ViewCrop> {
        self.crop_or_why(f, t).ok()
    }

    /// The feature vector of one frame; `None` when no garment or no descriptor is found. The
    /// metric extent divides by the frame's own focal lengths (assumed ones when it has none,
    /// [`DepthImage::pinhole`]).
    pub fn frame_feature(&self, f: &DepthImage, t: &mut StageTimes) -> Result<Option<Vec<f32>>> {
        let cam = f.pinhole().0;
        Ok(self.frame_feature_with(f, &cam, t)?.ok().map(|(v, _)| v))
    }

    /// [`Self::frame_feature`] for a sensor of focal length `focal_px` (pixels).
    pub fn frame_feature_at(
        &self,
        f: &DepthImage,
        focal_px: f64,
        t: &mut StageTimes,
    ) -> Result<Option<Vec<f32>>> {
        Ok(self.frame_feature_stats(f, focal_px, t)?.map(|(v, _)| v))
    }

    /// [`Self::frame_feature_at`] with the object's size and shape statistics.
    pub fn frame_feature_stats(
        &self,
        f: &DepthImage,
        focal_px: f64,
        t: &mut StageTimes,
    ) -> Result<Option<(Vec<f32>, ObjectStats)>> {
        let cam = Pinhole {
            fx: focal_px,
            fy: focal_px,
            ..f.pinhole().0
        };
        Ok(self.frame_feature_with(f, &cam, t)?.ok())
    }

    /// The feature vector and object statistics of one frame seen by `cam`; `Ok(Err(why))`
    /// when the frame has no garment or no descriptor on it.
    pub fn frame_feature_with(
        &self,
        f: &DepthImage,
        cam: &Pinhole,
        t: &mut StageTimes,
    ) -> Result<std::result::Result<(Vec<f32>, ObjectStats), String>> {
        Ok(self.frame_feature_mask(f, cam, t)?.map(|(v, s, _)| (v, s)))
    }

    /// [`Self::frame_feature_with`] with the garment's mask.
    #[allow(clippy::type_complexity)]
    fn frame_feature_mask(
        &self,
        f: &DepthImage,
        cam: &Pinhole,
        t: &mut StageTimes,
    ) -> Result<std::result::Result<(Vec<f32>, ObjectStats, Vec<u8>), String>> {
        let (mut crop, mask) = match self.crop_and_mask(f, t) {
            Ok(c) => c,
            Err(why) => return Ok(Err(why)),
        };
        let s = Instant::now();
        let d = match view::sift(&self.dsift, &crop) {
            Ok(d) if !d.is_empty() => d,
            Ok(_)
            | Err(Error::Features(
                ::features::Error::TooSmall { .. } | ::features::Error::EmptyObject { .. },
            )) => return Ok(Err("no dense SIFT descriptor on the garment".into())),
            Err(e) => return Err(e),
        };
        t.sift += s.elapsed();
        let s = Instant::now();
        let codes = self.encoder.encode(&d.descriptors)?;
        t.encode += s.elapsed();
        let s = Instant::now();
        let v = view::pool(
            &codes,
            &view::positions(&d, &crop),
            &self.model.config.pyramid,
        )?;
        t.pool += s.elapsed();
        let focal = crop.to_one_focal(cam);
        Ok(Ok((
            self.model.config.feature(&crop, focal, v),
            ObjectStats::of(&crop, focal),
            mask,
        )))
    }

    /// Classifies the pooled features of one grasp (`m × d`).
    /// The category name of class `c` (its number where the model has no such garment).
    fn category_name(&self, c: u32) -> String {
        self.model
            .garment(c)
            .map(|g| g.category.clone())
            .unwrap_or_else(|| format!("category {c}"))
    }

    pub fn classify(&self, x: &[f32]) -> Result<Decision> {
        let x = MatrixView::new(x, self.model.classifier_dim())?;
        Ok(self.model.classifier.predict_group(x)?)
    }

    /// Recognises one grasp from its frames.
    pub fn recognize(&self, frames: &[DepthImage]) -> Result<(Recognition, StageTimes)> {
        self.recognize_with(frames, None)
    }

    /// [`Self::recognize`], with the regrasp target `regrasp` located in the answer
    /// ([`super::regrasp`]); where it cannot be, `regrasp_unavailable` says why (an answer
    /// without a garment: its reason).
    pub fn recognize_with(
        &self,
        frames: &[DepthImage],
        regrasp: Option<&super::shape::TargetSpec>,
    ) -> Result<(Recognition, StageTimes)> {
        let (mut r, t) = self.answer_with(frames, regrasp)?;
        if regrasp.is_some() && r.regrasp.is_none() && r.regrasp_unavailable.is_none() {
            r.regrasp_unavailable = Some(
                r.reason
                    .clone()
                    .unwrap_or_else(|| "no category was decided".into()),
            );
        }
        Ok((r, t))
    }

    fn answer_with(
        &self,
        frames: &[DepthImage],
        regrasp: Option<&super::shape::TargetSpec>,
    ) -> Result<(Recognition, StageTimes)> {
        let mut t = StageTimes::default();
        let seen = self.see_frames(frames, &mut t)?;
        if frames.is_empty() {
            return Err(input_err("", "no frame to recognise".to_string()));
        }
        let base = seen.unanswered(frames);
        let nothing = |reason: String| Recognition {
            reason: Some(reason),
            ..base.clone()
        };
        if frames.iter().all(|f| !f.has_valid_depth()) {
            // What a depth camera returns for an empty scene: nothing within its range.
            let r = nothing(format!(
                "no garment: {} in any of {} frame(s)",
                super::input::NO_VALID_DEPTH,
                frames.len()
            ));
            return Ok((r, t));
        }
        let used = seen.used;
        if used == 0 {
            let r = nothing(format!(
                "no garment: no object with dense SIFT descriptors within {}–{} m in any of {} frame(s) (first: {})",
                self.segment.min_depth_m,
                self.segment.max_depth_m,
                frames.len(),
                seen.skipped.first().map(String::as_str).unwrap_or("-")
            ));
            return Ok((r, t));
        }
        let d = self.classify(&seen.x)?;
        let frame_categories: Vec<String> = d
            .image_categories
            .iter()
            .map(|&c| self.category_name(c))
            .collect();
        if super::range::grasp_is_unlike(seen.unlike.len(), used) {
            let mut r = nothing(format!(
                "no garment: in {} of {used} frame(s) the object is unlike every garment training saw \
                 (first: {})",
                seen.unlike.len(),
                seen.unlike[0]
            ));
            r.frame_categories = frame_categories;
            r.frame_labels = d.image_labels.clone();
            return Ok((r, t));
        }
        let mut r = self.answer(&seen, &d, frame_categories, base)?;
        if let Some(spec) = regrasp {
            (r.regrasp, r.regrasp_unavailable) =
                self.regrasp_target(spec, &seen, d.category, r.point.as_ref());
        }
        Ok((r, t))
    }

    /// Every frame validated, segmented and pooled: what the frames of one grasp give before
    /// classification.
    fn see_frames<'a>(
        &self,
        frames: &'a [DepthImage],
        t: &mut StageTimes,
    ) -> Result<FramesSeen<'a>> {
        let mut seen = FramesSeen::default();
        for f in frames {
            f.validate_shape()?;
            if !f.has_valid_depth() {
                seen.skipped
                    .push(format!("{}: no pixel has a valid depth", f.source));
                continue;
            }
            let (cam, guessed) = f.pinhole();
            if let Some(c) = &f.camera {
                c.pinhole.validate(&c.source, f.width, f.height)?;
            }
            seen.assumed |= guessed;
            match self.frame_feature_mask(f, &cam, t)? {
                Ok((v, stats, mask)) => {
                    seen.x.extend(v);
                    seen.used += 1;
                    seen.last_used = Some((f, mask));
                    if let Some(o) = self.model.range.check(&stats) {
                        let why: Vec<String> = o.iter().map(|o| o.to_string()).collect();
                        seen.unlike.push(why.join(", "));
                    }
                }
                Err(why) => seen.skipped.push(format!("{}: {why}", f.source)),
            }
        }
        Ok(seen)
    }

    /// The answer of a classified grasp: category, label (paper mode), the point estimate with
    /// its nearest label, and the grasp point located in the last frame used.
    fn answer(
        &self,
        seen: &FramesSeen<'_>,
        d: &Decision,
        frame_categories: Vec<String>,
        base: Recognition,
    ) -> Result<Recognition> {
        let g = d.category.and_then(|c| self.model.garment(c));
        let reason = d.category.is_none().then(|| {
            format!(
                "undecided: the leading category has {:.0} % of the votes, below the threshold {:.0} % — regrasp",
                100.0 * d.vote_share,
                100.0 * self.model.classifier.config.vote_threshold
            )
        });
        let point = match (&self.model.point, d.category) {
            (Some(p), Some(c)) => {
                let xm = MatrixView::new(&seen.x, self.model.classifier_dim())?;
                Some(p.estimate(c, xm)?)
            }
            _ => None,
        };
        let nearest = g.zip(point.as_ref()).map(|(g, p)| {
            let l = crate::dataset::variation::nearest_label(&g.flat, p.flat_xyz);
            (l, g.flat.get(l as usize - 1).copied())
        });
        Ok(Recognition {
            category: d.category.map(|c| self.category_name(c)),
            garment: g.map(|g| g.name.clone()),
            vote_share: d.vote_share,
            label: d.label,
            flat_xyz: g
                .zip(d.label)
                .and_then(|(g, l)| g.flat.get(l as usize - 1).copied()),
            estimate_xyz: d.center,
            kept_labels: d.kept_labels.clone(),
            point_frame: point
                .as_ref()
                .and(self.model.point.as_ref())
                .map(|p| p.frame()),
            point,
            point_nearest_label: nearest.map(|n| n.0),
            point_nearest_label_xyz: nearest.and_then(|n| n.1),
            frame_categories,
            frame_labels: d.image_labels.clone(),
            reason,
            grasp_in_camera: seen
                .last_used
                .as_ref()
                .and_then(|(f, mask)| super::locate::grasp_point(f, mask)),
            ..base
        })
    }

    /// The regrasp target asked for, located in the last used frame, or why it cannot be.
    fn regrasp_target(
        &self,
        spec: &super::shape::TargetSpec,
        seen: &FramesSeen<'_>,
        category: Option<u32>,
        point: Option<&PointEstimate>,
    ) -> (Option<super::shape::RegraspTarget>, Option<String>) {
        let located = match (category, point, &seen.last_used) {
            (None, ..) => Err("no category was decided".to_string()),
            (_, None, _) => {
                Err("no grasp point was estimated (the model has no point estimator)".into())
            }
            (Some(c), Some(p), Some((f, mask))) => {
                super::regrasp::locate(&self.model, spec, c, p, f, mask)
            }
            (_, _, None) => Err("no frame was used".into()),
        };
        match located {
            Ok(t) => (Some(t), None),
            Err(why) => (None, Some(why)),
        }
    }
}

/// What the frames of one grasp gave before classification.
#[derive(Default)]
struct FramesSeen<'a> {
    /// The used frames' pooled features, a row each.
    x: Vec<f32>,
    used: usize,
    skipped: Vec<String>,
    /// Frames whose object is not garment-like, with the first reason.
    unlike: Vec<String>,
    /// Some frame's intrinsics were assumed.
    assumed: bool,
    /// The last frame used and its garment mask (where the answer is located).
    last_used: Option<(&'a DepthImage, Vec<u8>)>,
}

impl FramesSeen<'_> {
    /// The answer that says nothing yet: every field of the frames filled (intrinsics, time
    /// stamp, skipped frames), none of the garment's.
    fn unanswered(&self, frames: &[DepthImage]) -> Recognition {
        let first = frames.first();
        let intrinsics_source = match first.and_then(|f| f.camera.as_ref()) {
            Some(c) => c.source.clone(),
            None => "assumed: a Kinect v1's 525 px focal length at 640 px wide, scaled to the frame's width; principal point at the centre".into(),
        };
        Recognition {
            category: None,
            garment: None,
            vote_share: 0.0,
            label: None,
            flat_xyz: None,
            estimate_xyz: None,
            kept_labels: Vec::new(),
            point: None,
            point_nearest_label: None,
            point_nearest_label_xyz: None,
            point_frame: None,
            frames: frames.len(),
            frames_used: self.used,
            frame_categories: Vec::new(),
            frame_labels: Vec::new(),
            skipped: self.skipped.clone(),
            reason: None,
            intrinsics: first.map(|f| f.pinhole().0),
            intrinsics_source,
            intrinsics_assumed: self.assumed,
            stamp: self
                .last_used
                .as_ref()
                .map(|u| u.0)
                .or(first)
                .and_then(|f| f.stamp.clone()),
            grasp_in_camera: None,
            regrasp: None,
            regrasp_unavailable: None,
        }
    }
}

impl Model {
    /// Length of the pooled feature vector the classifier expects.
    pub fn classifier_dim(&self) -> usize {
        self.config.feature_dim(self.codebook.k)
    }
}

impl Recognition {
    /// The human-readable answer.
    pub fn text(&self) -> String {
        match (&self.category, self.label) {
            (Some(c), Some(l)) => {
                let at = |p: [f64; 3]| format!("({:.3}, {:.3}, {:.3}) m", p[0], p[1], p[2]);
                let xyz = self
                    .flat_xyz
                    .map(|p| format!(" at {} on the flat garment", at(p)))
                    .unwrap_or_default();
                let xyz = match self.estimate_xyz {
                    Some(e) => format!("{xyz} (estimate between the labels {})", at(e)),
                    None => xyz,
                };
                let xyz = match &self.point {
                    Some(p) => format!(
                        "{xyz}; grasp point {} (vertex {}, {} layer{}{})",
                        at(p.flat_xyz),
                        p.vertex,
                        p.layer.name(),
                        p.panel
                            .as_ref()
                            .map(|n| format!(", panel {n}"))
                            .unwrap_or_default(),
                        p.radius_cm
                            .map(|r| format!(", within {r:.1} cm for 90 % of validation grasps"))
                            .unwrap_or_default()
                    ),
                    None => xyz,
                };
                format!(
                    "category {c} ({}, vote share {:.0} %), grasp point label {l}{xyz}{}; {} of {} frames used",
                    self.garment.as_deref().unwrap_or("?"),
                    100.0 * self.vote_share,
                    self.regrasp_text(),
                    self.frames_used,
                    self.frames
                )
            }
            _ => format!(
                "{}; {} of {} frames used",
                self.reason.as_deref().unwrap_or("undecided"),
                self.frames_used,
                self.frames
            ),
        }
    }

    /// The regrasp target's part of [`Self::text`].
    fn regrasp_text(&self) -> String {
        match (&self.regrasp, &self.regrasp_unavailable) {
            (Some(t), _) => {
                let p = t.located.camera_xyz;
                format!(
                    "; regrasp target ({}) at pixel ({:.0}, {:.0}), ({:.3}, {:.3}, {:.3}) m in the camera frame{} ({}, shape fit {:.1} cm)",
                    t.target,
                    t.located.pixel[0],
                    t.located.pixel[1],
                    p[0],
                    p[1],
                    p[2],
                    match (&t.located.target_frame, t.located.target_xyz) {
                        (Some(n), Some(q)) =>
                            format!(", ({:.3}, {:.3}, {:.3}) m in {n}", q[0], q[1], q[2]),
                        _ => String::new(),
                    },
                    if t.visible { "visible" } else { "hidden" },
                    t.fit_cm
                )
            }
            (None, Some(why)) => format!("; regrasp target not located: {why}"),
            (None, None) => String::new(),
        }
    }
}
