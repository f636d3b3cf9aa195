//! What varies from one drape of a dataset to the next, where a real grasp varies.
//!
//! The paper drapes one template per category, held exactly at each grasp point label, and
//! photographs it from a fixed dome. A robot's grasp is none of that: the gripper closes a few
//! centimetres off any label, sometimes on the other layer, the garment was lifted from a
//! crumpled pile, it is another garment of the category (other proportions, other cloth), and
//! the camera stands wherever the robot put it. [`Variation`] samples each of these per shard,
//! seeded by the dataset seed and the shard's identity, so a dataset is still the same bytes
//! for the same seed:
//!
//! * **grasp point** — a vertex drawn uniformly among those within `grasp_radius_m` (geodesic,
//!   along the surface) of the label's vertex; with probability `other_layer` the vertex under
//!   it on the other layer (nearest in the flat garment's plane). [`GraspSpec::Random`] grasps
//!   at area-uniform random points of the whole garment instead of at labels.
//! * **start state** — the hanging start turned by up to ±`start_roll_deg` about the jaws'
//!   axis ([`cloth_sim::sim::DrapeConfig::start_roll_deg`]) and curled (a garment lifted from
//!   a pile does not lie flat) with a curvature uniform in ±`start_curl` along a direction
//!   uniform in the garment's plane ([`cloth_sim::sim::DrapeConfig::start_curl`]), and the
//!   drape's jitter seeded.
//! * **garment** — a point of the category's garment family
//!   ([`cloth_sim::garment::family`]: size XS–XL, fit, sleeve or leg length and width,
//!   shoulder, neck, armhole, rise, waist, hem): each cube coordinate uniform in
//!   ±`family`; with probability `held_out` instead in the shell `family` < |u| ≤ 1 in every
//!   coordinate — a garment outside every range a training set drawn with the same box saw.
//!   Older knobs beside it: each of the four basic [`Proportions`] factors uniform in
//!   1 ± `proportions`, bending stiffness scaled by a log-uniform factor in
//!   [1/`bend_range`, `bend_range`].
//! * **cloth** — likewise a point of the category's cloth cube
//!   ([`cloth_sim::material::ClothRange`]: density, tensile stiffness, bending rigidity,
//!   friction, damping, contact thickness, each log-uniform over its range) in ±`cloth`, or
//!   (independently, with probability `held_out`) in the shell outside it.
//! * **gripper** — its approach direction tilted off the vertical by up to `tilt_deg`, about a
//!   horizontal axis in any direction ([`cloth_sim::sim::DrapeConfig::gripper_tilt_deg`]): the
//!   garment swings into another rest against leaning fingers, and the camera sees them lean.
//! * **scene** — the gripper (and the garment on it) turned about the vertical by up to
//!   ±`yaw_deg` (physically the same drape, seen from elsewhere).
//! * **capture** — with `capture`, the rotating capture starts at a random angle; with
//!   [`ViewSpec::Random`](crate::dataset::generate::ViewSpec) every camera pose is random; Kinect
//!   noise parameters scaled by 1 ± `sensor` per shard.
//!
//! The truth of each shard ([`GraspTruth`]) records what was drawn, including the grasp point
//! in flat-garment coordinates, so that a grasp is scored by where it really was.

use crate::error::{Error, Result};
use cloth_sim::Garment;
use cloth_sim::garment::geometry::SurfaceGraph;
use cloth_sim::garment::templates::Proportions;
use cloth_sim::garment::topology::triangle_area;
use depth_render::{KinectConfig, View};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Where the gripper closes: at the grasp point labels, or at random points of the garment.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GraspSpec {
    /// One shard per grasp point label (and drape).
    #[default]
    Labels,
    /// N area-uniform random points of each garment, anywhere on it (a test of grasps
    /// between and beyond the labels).
    Random(u32),
    /// One shard per grasp site: a farthest-point sample of the whole (folded) garment at
    /// this geodesic spacing, millimetres ([`crate::dataset::surface::Surface::sites`]) — training
    /// grasps everywhere, for the grasp point estimator.
    Dense(u32),
    /// The labels' shards and the dense shards in one dataset (`labels+dense[:SPACING]`): the
    /// paper's label classifier and the grasp point estimator trained together.
    LabelsAndDense(u32),
}

/// The grasp-site spacing `--grasps dense` takes without one, metres.
pub const DEFAULT_SITE_SPACING_M: f64 = 0.08;

impl std::str::FromStr for GraspSpec {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "labels" => Ok(GraspSpec::Labels),
            "dense" => GraspSpec::dense(DEFAULT_SITE_SPACING_M, s),
            _ if s.starts_with("labels+dense") => {
                match s["labels+".len()..].parse::<GraspSpec>()? {
                    GraspSpec::Dense(mm) => Ok(GraspSpec::LabelsAndDense(mm)),
                    _ => unreachable!("`dense…` parses as dense"),
                }
            }
            _ if s.starts_with("dense:") => match s["dense:".len()..].parse::<f64>() {
                Ok(m) => GraspSpec::dense(m, s),
                Err(_) => Err(Error::invalid(
                    "grasps",
                    s,
                    "dense:SPACING needs the spacing in metres (e.g. dense:0.08)",
                )),
            },
            _ => match s.strip_prefix("random:").map(str::parse::<u32>) {
                Some(Ok(n)) if (1..=MAX_RANDOM_GRASPS).contains(&n) => Ok(GraspSpec::Random(n)),
                Some(_) => Err(Error::invalid(
                    "grasps",
                    s,
                    format!("random:N needs N in 1..={MAX_RANDOM_GRASPS}"),
                )),
                None => Err(Error::invalid(
                    "grasps",
                    s,
                    "expected `labels`, `random:N`, `dense[:SPACING]` or `labels+dense[:SPACING]`",
                )),
            },
        }
    }
}

impl GraspSpec {
    /// `dense` at `spacing_m` metres, within [`crate::dataset::surface::SITE_SPACING_M`].
    fn dense(spacing_m: f64, given: &str) -> Result<Self> {
        let (lo, hi) = crate::dataset::surface::SITE_SPACING_M;
        if !(lo..=hi).contains(&spacing_m) {
            return Err(Error::invalid(
                "grasps",
                given,
                format!("the dense spacing must lie in [{lo}, {hi}] m"),
            ));
        }
        Ok(GraspSpec::Dense((spacing_m * 1000.0).round() as u32))
    }

    /// The dense spacing in metres (`None` for other specs).
    pub fn site_spacing_m(self) -> Option<f64> {
        match self {
            GraspSpec::Dense(mm) | GraspSpec::LabelsAndDense(mm) => Some(mm as f64 / 1000.0),
            _ => None,
        }
    }
}

/// Most random grasps per garment (each is a drape).
pub const MAX_RANDOM_GRASPS: u32 = 10_000;
/// Most drapes per label.
pub const MAX_DRAPES_PER_LABEL: u32 = 1_000;

/// The ranges each shard's drape and capture are drawn from (module docs). `Default` (=
/// [`Variation::none`]) varies nothing but the drape's seed: the paper's protocol.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Variation {
    /// Drapes per grasp, each a different sample of everything below.
    pub drapes_per_label: u32,
    /// Largest geodesic distance of the grasp vertex from the label's, metres.
    pub grasp_radius_m: f64,
    /// Probability that the gripper closes on the other layer.
    pub other_layer: f64,
    /// Largest turn of the hanging start about the jaws' axis, degrees.
    pub start_roll_deg: f64,
    /// Largest curvature of the hanging start's curl, 1/m (2 = a radius of 0.5 m or more).
    pub start_curl: f64,
    /// Largest turn of the scene about the vertical, degrees (180 = any).
    pub yaw_deg: f64,
    /// Largest tilt of the gripper's approach direction off the vertical, degrees.
    pub tilt_deg: f64,
    /// Relative half-range of each proportion factor (0.1 = ±10 %).
    pub proportions: f64,
    /// Bending stiffness factor range [1/b, b], log-uniform (1 = the preset).
    pub bend_range: f64,
    /// The rotating capture starts at a random angle.
    pub capture: bool,
    /// Relative half-range of the Kinect model's noise parameters.
    pub sensor: f64,
    /// Half-width of the box of the garment family's cube each drape's garment is drawn
    /// from (0 = the template; 1 = the whole family).
    pub family: f64,
    /// Half-width of the box of the cloth's cube (0 = the category's preset).
    pub cloth: f64,
    /// Probability that a drape's garment, and independently its cloth, is drawn from the
    /// shell outside its box (every coordinate beyond it): held out from a training set
    /// drawn with the same boxes.
    pub held_out: f64,
}

/// Whether a drape's garment (or cloth) was drawn inside its box or from the shell outside.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Region {
    Inside,
    Outside,
}

impl Region {
    pub fn name(self) -> &'static str {
        match self {
            Region::Inside => "inside",
            Region::Outside => "outside",
        }
    }
}

/// A point of a family's (or cloth's) cube and the region it was drawn from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CubeDraw {
    pub u: Vec<f64>,
    pub region: Region,
}

/// The cloth a drape was draped with, and where in its category's cube it lies.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClothDraw {
    pub u: Vec<f64>,
    pub region: Region,
    pub material: cloth_sim::Material,
    /// Contact thickness, m.
    pub thickness: f64,
}

impl Default for Variation {
    fn default() -> Self {
        Self::none()
    }
}

impl Variation {
    /// Nothing varies but the drape's seed (the paper's protocol).
    pub fn none() -> Self {
        Variation {
            drapes_per_label: 1,
            grasp_radius_m: 0.0,
            other_layer: 0.0,
            start_roll_deg: 0.0,
            start_curl: 0.0,
            yaw_deg: 0.0,
            tilt_deg: 0.0,
            proportions: 0.0,
            bend_range: 1.0,
            capture: false,
            sensor: 0.0,
            family: 0.0,
            cloth: 0.0,
            held_out: 0.0,
        }
    }

    /// The box the training preset draws garments and cloths from; validation and test sets
    /// draw half their drapes inside it and half from the shell outside.
    pub const TRAINING_BOX: f64 = 0.6;

    /// For training sets: grasps within 3 cm of the labels and on either layer, starts turned
    /// up to 20° and curled to radii of 0.5 m or more, the gripper tilted up to 15°, any yaw,
    /// garments and cloths from the inner box (0.6) of their families' cubes.
    pub fn train() -> Self {
        Variation {
            grasp_radius_m: 0.03,
            other_layer: 0.3,
            start_roll_deg: 20.0,
            start_curl: 2.0,
            yaw_deg: 180.0,
            tilt_deg: 15.0,
            family: Self::TRAINING_BOX,
            cloth: Self::TRAINING_BOX,
            ..Self::none()
        }
    }

    /// For validation and test sets: wider than training everywhere (reality differs from
    /// the training set): grasps within 5 cm, half of them on the other layer, starts up to
    /// 35° and curled to radii of 0.33 m or more, the gripper tilted up to 30°, garments and
    /// cloths each half inside the training box and half from the shell outside it (held
    /// out), random capture start, Kinect noise ±30 %.
    pub fn test() -> Self {
        Variation {
            grasp_radius_m: 0.05,
            other_layer: 0.5,
            start_roll_deg: 35.0,
            start_curl: 3.0,
            yaw_deg: 180.0,
            tilt_deg: 30.0,
            capture: true,
            sensor: 0.3,
            family: Self::TRAINING_BOX,
            cloth: Self::TRAINING_BOX,
            held_out: 0.5,
            ..Self::none()
        }
    }

    /// The preset called `name` (`none`, `train`, `test`).
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "none" | "paper" => Ok(Self::none()),
            "train" => Ok(Self::train()),
            "test" => Ok(Self::test()),
            _ => Err(Error::invalid(
                "vary",
                name,
                "expected `none`, `train` or `test`",
            )),
        }
    }

    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, value: String, message: &str| {
            Err(Error::InvalidParameter {
                field: field.into(),
                value,
                requirement: message.into(),
            })
        };
        if !(1..=MAX_DRAPES_PER_LABEL).contains(&self.drapes_per_label) {
            return bad(
                "drapes_per_label",
                self.drapes_per_label.to_string(),
                &format!("must lie in 1..={MAX_DRAPES_PER_LABEL}"),
            );
        }
        let checks: [(&'static str, f64, f64, f64); 11] = [
            ("family", self.family, 0.0, 1.0),
            ("cloth", self.cloth, 0.0, 1.0),
            ("held_out", self.held_out, 0.0, 1.0),
            ("grasp_radius_m", self.grasp_radius_m, 0.0, 0.5),
            ("other_layer", self.other_layer, 0.0, 1.0),
            ("start_roll_deg", self.start_roll_deg, 0.0, 90.0),
            ("start_curl", self.start_curl, 0.0, 20.0),
            ("yaw_deg", self.yaw_deg, 0.0, 180.0),
            ("tilt_deg", self.tilt_deg, 0.0, 60.0),
            ("proportions", self.proportions, 0.0, 0.4),
            ("sensor", self.sensor, 0.0, 0.9),
        ];
        for (field, v, lo, hi) in checks {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return bad(field, v.to_string(), &format!("must lie in [{lo}, {hi}]"));
            }
        }
        for (field, b) in [("family", self.family), ("cloth", self.cloth)] {
            if self.held_out > 0.0 && b >= 1.0 {
                return bad(
                    field,
                    b.to_string(),
                    "must be below 1 where held_out > 0 (the shell outside a box of 1 is empty)",
                );
            }
        }
        if !(self.bend_range.is_finite() && (1.0..=100.0).contains(&self.bend_range)) {
            return bad(
                "bend_range",
                self.bend_range.to_string(),
                "must lie in [1, 100] (1 = the material preset)",
            );
        }
        Ok(())
    }

    /// Draws the garment's proportions and bending factor (in this order, from `rng`).
    pub fn sample_garment(&self, rng: &mut ChaCha8Rng) -> (Proportions, f64) {
        let p = self.proportions;
        let mut f = || {
            if p > 0.0 {
                1.0 + rng.random_range(-p..=p)
            } else {
                1.0
            }
        };
        let prop = Proportions {
            width: f(),
            length: f(),
            limb_length: f(),
            limb_width: f(),
            ..Proportions::default()
        };
        let b = self.bend_range.ln();
        let bend = if b > 0.0 {
            rng.random_range(-b..=b).exp()
        } else {
            1.0
        };
        (prop, bend)
    }

    /// Draws a point of a `d`-dimensional cube: each coordinate uniform in ±`half`, or with
    /// probability `held_out` uniform in the shell `half` < |u| ≤ 1 (a random sign each);
    /// `None` (nothing drawn) where both are 0.
    fn sample_cube(&self, half: f64, d: usize, rng: &mut ChaCha8Rng) -> Option<CubeDraw> {
        if half == 0.0 && self.held_out == 0.0 {
            return None;
        }
        let outside = self.held_out > 0.0 && rng.random_bool(self.held_out);
        let u = (0..d)
            .map(|_| {
                if outside {
                    let m: f64 = rng.random_range(half..=1.0);
                    if rng.random_bool(0.5) { m } else { -m }
                } else if half > 0.0 {
                    rng.random_range(-half..=half)
                } else {
                    0.0
                }
            })
            .collect();
        let region = if outside {
            Region::Outside
        } else {
            Region::Inside
        };
        Some(CubeDraw { u, region })
    }

    /// Draws the garment of a drape from its category's family (`None` where `family` and
    /// `held_out` are 0): its cube point and its proportions.
    pub fn sample_family(
        &self,
        category: cloth_sim::Category,
        rng: &mut ChaCha8Rng,
    ) -> Result<Option<(CubeDraw, Proportions)>> {
        let d = cloth_sim::garment::family::parameters(category).len();
        match self.sample_cube(self.family, d, rng) {
            None => Ok(None),
            Some(draw) => {
                let p = cloth_sim::garment::family::proportions(category, &draw.u)?;
                Ok(Some((draw, p)))
            }
        }
    }

    /// Draws the cloth of a drape around `preset` and the contact thickness `thickness`
    /// (`None` where `cloth` and `held_out` are 0).
    pub fn sample_cloth(
        &self,
        category: cloth_sim::Category,
        preset: &cloth_sim::Material,
        thickness: f64,
        rng: &mut ChaCha8Rng,
    ) -> Result<Option<ClothDraw>> {
        let d = cloth_sim::material::CLOTH_PARAMETERS;
        match self.sample_cube(self.cloth, d, rng) {
            None => Ok(None),
            Some(CubeDraw { u, region }) => {
                let c = cloth_sim::material::ClothRange::of(category).at(preset, thickness, &u)?;
                Ok(Some(ClothDraw {
                    u,
                    region,
                    material: c.material,
                    thickness: c.thickness,
                }))
            }
        }
    }

    /// Draws the start roll, the scene yaw, the start's curl and the gripper's tilt (in this
    /// order, from `rng`).
    pub fn sample_pose(&self, rng: &mut ChaCha8Rng) -> Pose {
        let mut u = |r: f64| {
            if r > 0.0 {
                rng.random_range(-r..=r)
            } else {
                0.0
            }
        };
        let start_roll_deg = u(self.start_roll_deg);
        let yaw_deg = u(self.yaw_deg);
        // Nothing more is drawn without a curl: datasets without one keep their bytes.
        let (start_curl, start_curl_axis_deg) = if self.start_curl > 0.0 {
            (u(self.start_curl), u(90.0))
        } else {
            (0.0, 0.0)
        };
        // Likewise without a tilt. The tilt's direction is uniform; its angle is uniform in
        // [0, tilt_deg].
        let (tilt_deg, tilt_axis_deg) = if self.tilt_deg > 0.0 {
            (
                rng.random_range(0.0..=self.tilt_deg),
                rng.random_range(0.0..360.0),
            )
        } else {
            (0.0, 0.0)
        };
        Pose {
            start_roll_deg,
            yaw_deg,
            start_curl,
            start_curl_axis_deg,
            tilt_deg,
            tilt_axis_deg,
        }
    }

    /// This variation with `settings` (`KEY=VALUE`, the fields' names as in the manifest)
    /// applied: how `drape generate --vary-set` widens or narrows a preset.
    pub fn with_settings(&self, settings: &[String]) -> Result<Self> {
        let mut value = serde_json::to_value(self).expect("a variation serialises");
        let keys: Vec<&str> = settings
            .iter()
            .map(|s| s.split_once('=').map_or(s.as_str(), |(k, _)| k.trim()))
            .collect();
        // `tilt_deg=10,tilt_deg=20` is a mistake, not "the last one wins".
        crate::config_check::distinct("vary-set", &keys)?;
        for s in settings {
            let bad = |requirement: String| Error::InvalidParameter {
                field: "vary-set".into(),
                value: s.clone(),
                requirement,
            };
            let (key, v) = s
                .split_once('=')
                .ok_or_else(|| bad("expected KEY=VALUE".into()))?;
            let (key, v) = (key.trim(), v.trim());
            let fields = value
                .as_object()
                .map(|o| o.keys().cloned().collect::<Vec<_>>().join(", "))
                .unwrap_or_default();
            let slot = value
                .get_mut(key)
                .ok_or_else(|| bad(format!("no variation field `{key}`; the fields: {fields}")))?;
            let parsed: serde_json::Value = serde_json::from_str(v)
                .map_err(|_| bad(format!("`{v}` is not a number or true/false")))?;
            if std::mem::discriminant(&parsed) != std::mem::discriminant(slot) {
                return Err(bad(format!("`{key}` takes a value like {slot}")));
            }
            *slot = parsed;
        }
        let out: Variation =
            serde_json::from_value(value).map_err(|e| Error::InvalidParameter {
                field: "vary-set".into(),
                value: settings.join(","),
                requirement: e.to_string(),
            })?;
        out.validate()?;
        Ok(out)
    }

    /// The grasp vertex near `vertex` (within the grasp radius, maybe on the other layer), and
    /// whether it is on the other layer.
    pub fn sample_grasp_vertex(
        &self,
        g: &Garment,
        vertex: u32,
        rng: &mut ChaCha8Rng,
    ) -> (u32, bool) {
        let mut v = vertex;
        if self.grasp_radius_m > 0.0 {
            let dist = SurfaceGraph::new(&g.vertices, &g.faces).dijkstra(vertex);
            let near: Vec<u32> = (0..g.vertices.len() as u32)
                .filter(|&i| dist[i as usize] <= self.grasp_radius_m)
                .collect();
            v = near[rng.random_range(0..near.len())];
        }
        let flip = self.other_layer > 0.0 && rng.random_bool(self.other_layer);
        if flip && let Some(o) = other_layer_vertex(g, v) {
            return (o, true);
        }
        (v, false)
    }

    /// Kinect parameters of one shard: the noise terms scaled by 1 ± `sensor`.
    pub fn sample_kinect(&self, base: &KinectConfig, rng: &mut ChaCha8Rng) -> KinectConfig {
        let s = self.sensor;
        let mut f = || {
            if s > 0.0 {
                1.0 + rng.random_range(-s..=s)
            } else {
                1.0
            }
        };
        let mut k = base.clone();
        k.axial_sigma_a_m *= f();
        k.axial_sigma_b_per_m *= f();
        k.lateral_sigma_px *= f();
        k.discontinuity_dropout = (k.discontinuity_dropout * f()).clamp(0.0, 1.0);
        k.grazing_start_deg = (k.grazing_start_deg * f()).min(k.grazing_full_deg - 1.0);
        k
    }
}

/// The vertex under `v` on the other layer: the nearest in the flat garment's plane among the
/// vertices on the other side of the layers' mid-plane (`None` for a single-layer garment).
pub fn other_layer_vertex(g: &Garment, v: u32) -> Option<u32> {
    let p = g.vertices[v as usize];
    let mid = {
        let (lo, hi) = g
            .vertices
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), q| {
                (lo.min(q[2]), hi.max(q[2]))
            });
        if hi - lo < 1e-4 {
            return None;
        }
        0.5 * (lo + hi)
    };
    let side = p[2] > mid;
    g.vertices
        .iter()
        .enumerate()
        .filter(|(_, q)| (q[2] > mid) != side)
        .map(|(i, q)| {
            let d = (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
            (d, i as u32)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, i)| i)
}

/// An area-uniform random point of the garment, as the nearest vertex of the triangle it
/// falls in.
pub fn random_surface_vertex(g: &Garment, rng: &mut ChaCha8Rng) -> u32 {
    let area = |t: &[u32; 3]| triangle_area(&g.vertices, *t);
    let total: f64 = g.faces.iter().map(area).sum();
    let mut r = rng.random_range(0.0..total);
    let mut tri = g.faces[g.faces.len() - 1];
    for t in &g.faces {
        let a = area(t);
        if r < a {
            tri = *t;
            break;
        }
        r -= a;
    }
    // Barycentric sample; the largest coordinate names the nearest corner's region.
    let (s, t): (f64, f64) = (rng.random(), rng.random());
    let (s, t) = if s + t > 1.0 {
        (1.0 - s, 1.0 - t)
    } else {
        (s, t)
    };
    let b = [1.0 - s - t, s, t];
    let k = (0..3).max_by(|&i, &j| b[i].total_cmp(&b[j])).unwrap();
    tri[k]
}

/// Distance between two points of the flat garment, metres, taken to the nearest symmetric
/// image of `a`: the templates lie with their centre line on x = 0 and the two layers stacked
/// along z, so the left/right image is (−x, y) and the front/back image is the same (x, y);
/// the labels cover one quarter of the garment (paper §III-C). Measured in the flat plane.
pub fn symmetric_distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dy = a[1] - b[1];
    let dx = (a[0] - b[0]).abs().min((a[0] + b[0]).abs());
    (dx * dx + dy * dy).sqrt()
}

/// The fraction of the garment's area (flat, both layers) farther than `radius_m` from every
/// grasp point label under the symmetry — by each triangle's centroid: where a random grasp
/// can land that no estimate among the labels places within `radius_m`.
pub fn area_beyond_labels(g: &Garment, radius_m: f64) -> f64 {
    let labels = &g.geometry.flat;
    let (mut total, mut beyond) = (0.0, 0.0);
    for t in &g.faces {
        let area = triangle_area(&g.vertices, *t);
        let p = |i: u32| g.vertices[i as usize].map(|c| c as f64);
        let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
        let centroid = [0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0);
        let near = labels
            .iter()
            .map(|q| symmetric_distance(centroid, *q))
            .fold(f64::INFINITY, f64::min);
        total += area;
        if near > radius_m {
            beyond += area;
        }
    }
    if total > 0.0 { beyond / total } else { 0.0 }
}

/// The grasp point label nearest a flat-garment point (under the symmetry).
pub fn nearest_label(label_points: &[[f64; 3]], p: [f64; 3]) -> u32 {
    label_points
        .iter()
        .enumerate()
        .map(|(i, q)| (symmetric_distance(p, *q), i as u32 + 1))
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, l)| l)
        .unwrap_or(1)
}

/// A drape's start and scene ([`Variation::sample_pose`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    /// Turn of the hanging start about the jaws' axis, degrees.
    pub start_roll_deg: f64,
    /// Turn of the scene about the vertical, degrees.
    pub yaw_deg: f64,
    /// Curvature of the start's curl, 1/m, and the direction of its arc, degrees from the
    /// vertical.
    pub start_curl: f64,
    pub start_curl_axis_deg: f64,
    /// Tilt of the gripper off the vertical and the direction of its axis, degrees.
    pub tilt_deg: f64,
    pub tilt_axis_deg: f64,
}

/// Where a shard's grasp really was, and what was drawn for it (the shard's `grasp` metadata).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraspTruth {
    /// A random point of the garment, not a label (its `label` is then the nearest label).
    pub random: bool,
    /// Which drape of this grasp (0-based).
    pub drape: u32,
    /// The held vertex of this garment instance's mesh.
    pub vertex: u32,
    /// The grasp point on the flat garment, metres (the held vertex's rest position).
    pub point: [f64; 3],
    /// This garment instance's grasp point labels on the flat garment, metres (id − 1 order).
    pub label_points: Vec<[f64; 3]>,
    /// Whether the grasp landed on the other layer.
    pub other_layer: bool,
    pub proportions: Proportions,
    /// Bending stiffness relative to the material preset.
    pub bend_factor: f64,
    pub start_roll_deg: f64,
    pub yaw_deg: f64,
    /// The start's curl, 1/m, and its direction, degrees (0 in datasets without one).
    #[serde(default)]
    pub start_curl: f64,
    #[serde(default)]
    pub start_curl_axis_deg: f64,
    /// The gripper's tilt off the vertical and its axis, degrees (0 in datasets without one).
    #[serde(default)]
    pub tilt_deg: f64,
    #[serde(default)]
    pub tilt_axis_deg: f64,
    /// The grasp site this shard was held at (0-based, `--grasps dense`), `None` otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub site: Option<u32>,
    /// The layer and sewing-pattern panel the grasp point lies on (where known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layer: Option<crate::dataset::surface::Layer>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub panel: Option<String>,
    /// The grasp point relative to this garment instance's flat extent
    /// ([`crate::dataset::surface::Extent::to_unit`]): where it lies on any garment of the category.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<[f64; 3]>,
    /// Where in its family's cube the garment was drawn, and from which region.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub family: Option<CubeDraw>,
    /// The cloth drawn for the drape (`None`: the category's preset, perturbed as
    /// `perturb_material` and `bend_factor` say).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cloth: Option<ClothDraw>,
    /// The size the garment would be sold as (its configured size moved by its grade).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<cloth_sim::Size>,
    /// The garment instance the grasp was on, for scoring on its surface: set where the
    /// truth is read (from the dataset's configuration, or a `truth.json` entry), not stored.
    #[serde(skip)]
    pub instance: Option<crate::dataset::surface::Instance>,
}

impl GraspTruth {
    /// Flat-garment distance (cm, nearest symmetric image) from the true grasp point to
    /// label `label`'s point on this garment; `None` for an unknown label.
    pub fn distance_to_label_cm(&self, label: u32) -> Option<f64> {
        let q = self.label_points.get((label as usize).checked_sub(1)?)?;
        Some(100.0 * symmetric_distance(self.point, *q))
    }
}

/// Random camera poses around `target`: distance `radius` × U[0.85, 1.25], elevation
/// U[−15°, 45°], any azimuth, the aim off the target by up to 3 cm per axis, and the camera
/// rolled by up to ±5° about its optical axis (a hand-placed or robot-mounted sensor).
pub fn random_views(
    n: usize,
    radius: f64,
    target: [f64; 3],
    rng: &mut ChaCha8Rng,
) -> Result<Vec<View>> {
    (0..n)
        .map(|_| {
            let dist = radius * rng.random_range(0.85..=1.25);
            let el = rng.random_range(-15.0f64..=45.0).to_radians();
            let az_deg = rng.random_range(0.0f64..360.0);
            let az = az_deg.to_radians();
            let aim = [
                target[0] + rng.random_range(-0.03..=0.03),
                target[1] + rng.random_range(-0.03..=0.03),
                target[2] + rng.random_range(-0.03..=0.03),
            ];
            let roll = rng.random_range(-5.0f64..=5.0).to_radians();
            let eye = [
                aim[0] + dist * el.cos() * az.cos(),
                aim[1] + dist * el.cos() * az.sin(),
                aim[2] + dist * el.sin(),
            ];
            let (r, t) = depth_render::look_at(eye, aim)?;
            // Roll about the optical axis: the camera's x and y axes (R's first two columns)
            // turn about its z axis.
            let (sn, cs) = roll.sin_cos();
            let mut rr = r;
            for row in &mut rr {
                let (x, y) = (row[0], row[1]);
                row[0] = cs * x + sn * y;
                row[1] = -sn * x + cs * y;
            }
            Ok(View {
                world_from_camera: (rr, t),
                height_group: 0,
                azimuth_deg: az_deg,
                elevation_deg: el.to_degrees(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn symmetric_distance_takes_the_mirror_image() {
        // A point on the left sleeve is as far from a right-sleeve label as its mirror image.
        let a = [-0.30, 0.40, 0.0025];
        let b = [0.30, 0.40, -0.0025];
        assert!(symmetric_distance(a, b) < 1e-12);
        assert!((symmetric_distance([0.1, 0.0, 0.0], [0.4, 0.4, 0.0]) - 0.5).abs() < 1e-12);
        assert_eq!(
            nearest_label(&[[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]], [-0.19, 0.0, 0.0]),
            2
        );
    }

    /// The paper's labels reach every part of the sweater and the shorts within 15 cm, not the
    /// jeans' lower legs (a quarter of their area); a radius beyond the garment leaves nothing.
    #[test]
    fn the_labels_reach_all_but_the_jeans_lower_legs() {
        for (name, lo, hi) in [
            ("sweater", 0.0, 0.0),
            ("shorts", 0.0, 0.0),
            ("jeans", 0.2, 0.3),
        ] {
            let g = cloth_sim::garment::template(name, cloth_sim::Size::M, 0.03).unwrap();
            let f = area_beyond_labels(&g, 0.15);
            assert!((lo..=hi).contains(&f), "{name}: {f}");
            assert_eq!(area_beyond_labels(&g, 2.0), 0.0);
            assert!(area_beyond_labels(&g, 0.0) > 0.9, "{name}");
        }
    }

    #[test]
    fn grasps_stay_within_the_radius_and_the_other_layer_is_across() {
        let g = cloth_sim::garment::template("shorts", cloth_sim::Size::M, 0.03).unwrap();
        let l = g.label(13).unwrap().vertex;
        let v = Variation {
            grasp_radius_m: 0.06,
            ..Variation::none()
        };
        let dist = SurfaceGraph::new(&g.vertices, &g.faces).dijkstra(l);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut seen = std::collections::BTreeSet::new();
        for _ in 0..200 {
            let (s, other) = v.sample_grasp_vertex(&g, l, &mut rng);
            assert!(!other);
            assert!(dist[s as usize] <= 0.06 + 1e-12);
            seen.insert(s);
        }
        assert!(seen.len() > 5, "the radius should offer several vertices");
        let o = other_layer_vertex(&g, l).unwrap();
        let (p, q) = (g.vertices[l as usize], g.vertices[o as usize]);
        assert!(p[2] * q[2] < 0.0, "{p:?} {q:?}: not across the layers");
        assert!(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() < 0.03);
    }

    #[test]
    fn settings_change_a_preset_and_bad_ones_are_named() {
        let v = Variation::test()
            .with_settings(&[
                "bend_range=6".into(),
                "tilt_deg = 0".into(),
                "capture=false".into(),
            ])
            .unwrap();
        assert_eq!(v.bend_range, 6.0);
        assert_eq!(v.tilt_deg, 0.0);
        assert!(!v.capture);
        assert_eq!(v.grasp_radius_m, Variation::test().grasp_radius_m);
        for (s, needle) in [
            ("bend=6", "no variation field `bend`"),
            ("bend_range", "KEY=VALUE"),
            ("capture=1", "takes a value like"),
            ("tilt_deg=x", "not a number"),
            ("tilt_deg=75", "tilt_deg"),
            ("drapes_per_label=0.5", "vary-set"),
        ] {
            let e = Variation::train().with_settings(&[s.into()]).unwrap_err();
            assert!(e.to_string().contains(needle), "{s}: {e}");
        }
    }

    #[test]
    fn held_out_garments_and_cloths_lie_beyond_the_training_box_in_every_coordinate() {
        let train = Variation::train();
        let test = Variation::test();
        assert_eq!((train.family, train.cloth), (test.family, test.cloth));
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let b = Variation::TRAINING_BOX;
        for c in cloth_sim::Category::ALL {
            let preset = cloth_sim::material::preset_for(c);
            for _ in 0..50 {
                let (f, _) = train.sample_family(c, &mut rng).unwrap().unwrap();
                assert_eq!(f.region, Region::Inside);
                assert!(f.u.iter().all(|u| u.abs() <= b), "{f:?}");
                let k = train
                    .sample_cloth(c, &preset, 0.003, &mut rng)
                    .unwrap()
                    .unwrap();
                assert_eq!(k.region, Region::Inside);
                assert!(k.u.iter().all(|u| u.abs() <= b), "{k:?}");
            }
        }
        let (mut outside, n) = (0, 400);
        for _ in 0..n {
            let (f, p) = test
                .sample_family(cloth_sim::Category::Jeans, &mut rng)
                .unwrap()
                .unwrap();
            p.validate().unwrap();
            match f.region {
                Region::Outside => {
                    outside += 1;
                    assert!(f.u.iter().all(|u| u.abs() > b && u.abs() <= 1.0), "{f:?}");
                }
                Region::Inside => assert!(f.u.iter().all(|u| u.abs() <= b), "{f:?}"),
            }
        }
        // Half held out: 200 of 400 within ±4 standard deviations (±40).
        assert!((160..=240).contains(&outside), "{outside} of {n}");
        // Nothing is drawn (and the generator's draws stay those of older datasets) where
        // neither the family, the cloth nor held-out drapes vary.
        let none = Variation::none();
        let (mut a, b2) = (ChaCha8Rng::seed_from_u64(3), ChaCha8Rng::seed_from_u64(3));
        assert!(
            none.sample_family(cloth_sim::Category::Jeans, &mut a)
                .unwrap()
                .is_none()
        );
        let preset = cloth_sim::material::preset_for(cloth_sim::Category::Jeans);
        assert!(
            none.sample_cloth(cloth_sim::Category::Jeans, &preset, 0.003, &mut a)
                .unwrap()
                .is_none()
        );
        assert_eq!(a, b2);
        // A shell needs room outside the box.
        let bad = Variation {
            family: 1.0,
            ..Variation::test()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("family") && e.contains("held_out"), "{e}");
    }

    #[test]
    fn the_tilt_is_drawn_last_and_within_its_range() {
        let mut a = ChaCha8Rng::seed_from_u64(5);
        let mut b = ChaCha8Rng::seed_from_u64(5);
        let tilted = Variation::train();
        let level = Variation {
            tilt_deg: 0.0,
            ..Variation::train()
        };
        let (p, q) = (tilted.sample_pose(&mut a), level.sample_pose(&mut b));
        // Everything drawn before the tilt is what a variation without one draws.
        assert_eq!(
            (
                p.start_roll_deg,
                p.yaw_deg,
                p.start_curl,
                p.start_curl_axis_deg
            ),
            (
                q.start_roll_deg,
                q.yaw_deg,
                q.start_curl,
                q.start_curl_axis_deg
            )
        );
        assert_eq!((q.tilt_deg, q.tilt_axis_deg), (0.0, 0.0));
        for _ in 0..100 {
            let p = tilted.sample_pose(&mut a);
            assert!((0.0..=15.0).contains(&p.tilt_deg) && (0.0..360.0).contains(&p.tilt_axis_deg));
        }
    }

    #[test]
    fn random_views_keep_their_ranges_and_are_proper_rotations() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let target = [0.0, 0.0, -0.4];
        for v in random_views(50, 1.5, target, &mut rng).unwrap() {
            let p = v.position();
            let d = ((p[0] - target[0]).powi(2)
                + (p[1] - target[1]).powi(2)
                + (p[2] - target[2]).powi(2))
            .sqrt();
            assert!((1.5 * 0.85 - 0.06..=1.5 * 1.25 + 0.06).contains(&d), "{d}");
            let r = v.world_from_camera.0;
            let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
                - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
                + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
            assert!((det - 1.0).abs() < 1e-9);
        }
    }
}
