//! The batch job behind `drape generate`: for every (garment, grasp point label) shard, drape
//! the garment to rest ([`cloth_sim`]), photograph it from every view with the gripper in the
//! scene ([`depth_render`]), apply the sensor model, and write the shard ([`crate::dataset`]).
//!
//! Shards run in parallel; each is written under a temporary name and renamed when complete,
//! so a killed run leaves only finished shards, and a rerun skips them and redoes the rest. The
//! manifest records the generation config and the drape's solver revision: a rerun with
//! another config, or by a build that drapes differently, is refused unless forced, so a
//! dataset never mixes two configurations or two solvers' drapes. Every random choice (material
//! perturbation, sensor noise) is seeded from the dataset seed and the shard's identity, so the
//! same seed gives identical files whatever the number of jobs.
//!
//! A run is three phases, [`prepare`] (under the dataset's lock), [`make_planned_shard`] for each
//! shard (in any process) and [`finish`], so that a coordinator that runs the shards elsewhere
//! (the Python `drape.distributed`, on Ray) writes what [`generate`] writes.

use crate::dataset::{self, Manifest, ManifestShard, ShardMeta, ViewRecord};
use crate::error::{Error, IoContext, Result};
use crate::limits::MAX_VIEWS;
use crate::progress::Phase;
pub use crate::progress::Progress;
use crate::variation::{self, GraspSpec, GraspTruth, Variation};
use cloth_sim::{Garment, Size, gripper::Gripper, sim};
use depth_render::{DepthFrame, Intrinsics, Mesh, RenderConfig, Renderer, SensorModel, View};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::fs;
use std::path::Path;
use std::sync::Mutex;

/// Which views each shard holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ViewSpec {
    /// The 90-camera dome (height groups 1–5).
    Dome,
    /// A camera at fixed height while the garment turns about the vertical axis: N views a turn.
    Rotate(usize),
    /// N cameras at random poses around the garment ([`variation::random_views`]).
    Random(usize),
}

impl std::str::FromStr for ViewSpec {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let bad = |m: &str| Error::InvalidParameter {
            field: "views".into(),
            value: s.into(),
            requirement: m.into(),
        };
        let count = |n: &str| match n.parse::<usize>() {
            Ok(n) if (1..=MAX_VIEWS).contains(&n) => Ok(n),
            _ => Err(bad(&format!("N must lie in 1..={MAX_VIEWS}"))),
        };
        match s {
            "dome" => Ok(ViewSpec::Dome),
            _ => {
                if let Some(n) = s.strip_prefix("rotate:") {
                    Ok(ViewSpec::Rotate(count(n)?))
                } else if let Some(n) = s.strip_prefix("random:") {
                    Ok(ViewSpec::Random(count(n)?))
                } else {
                    Err(bad("expected `dome`, `rotate:N` or `random:N`"))
                }
            }
        }
    }
}

/// Everything that determines a dataset's content.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerateConfig {
    pub garments: Vec<String>,
    /// Grasp point labels to drape; `None` = every label of each garment.
    pub labels: Option<Vec<u32>>,
    pub size: Size,
    /// Target mesh edge length, metres.
    pub edge_length: f32,
    pub views: ViewSpec,
    /// `ideal` or `kinect`.
    pub sensor: String,
    pub seed: u64,
    /// Relative perturbation of stiffness and density, uniform in ±this (0 = the presets).
    pub perturb_material: f64,
    pub drape: sim::DrapeConfig,
    pub intrinsics: Intrinsics,
    pub dome: depth_render::DomeConfig,
    pub rotation: depth_render::RotationConfig,
    /// Where the gripper closes: the labels, or random points of the garment.
    #[serde(default)]
    pub grasps: GraspSpec,
    /// What varies from drape to drape ([`variation`]).
    #[serde(default)]
    pub variation: Variation,
    /// Cameras to draw from, one per shard (uniformly, seeded by the shard), so that a model
    /// is trained for more than one camera; empty: every shard through `intrinsics`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cameras: Vec<Intrinsics>,
}

/// Most cameras a dataset draws from.
pub const MAX_CAMERAS: usize = 16;

impl Default for GenerateConfig {
    fn default() -> Self {
        Self {
            garments: vec!["sweater".into(), "jeans".into(), "shorts".into()],
            labels: None,
            size: Size::M,
            edge_length: cloth_sim::garment::DEFAULT_EDGE_LENGTH,
            views: ViewSpec::Dome,
            sensor: "ideal".into(),
            seed: 0,
            perturb_material: 0.0,
            drape: sim::DrapeConfig::default(),
            intrinsics: Intrinsics::default(),
            dome: depth_render::DomeConfig::default(),
            rotation: depth_render::RotationConfig::default(),
            grasps: GraspSpec::Labels,
            variation: Variation::none(),
            cameras: Vec::new(),
        }
    }
}

impl GenerateConfig {
    /// Checks the options that reach an allocation or a draw before any work.
    pub fn validate(&self) -> Result<()> {
        self.sensor_model()?;
        self.variation.validate()?;
        crate::limits::check_generate(self)
    }

    /// The camera shard `key` is rendered through: drawn from `cameras` by its own seed
    /// (the variation's draws stay as they are), else `intrinsics`.
    fn shard_camera(&self, key: &[u8]) -> Intrinsics {
        if self.cameras.is_empty() {
            return self.intrinsics;
        }
        let k = fnv(&[b"camera", &self.seed.to_le_bytes(), key]) % self.cameras.len() as u64;
        self.cameras[k as usize]
    }

    pub fn sensor_model(&self) -> Result<SensorModel> {
        match self.sensor.as_str() {
            "ideal" => Ok(SensorModel::Ideal),
            "kinect" => Ok(SensorModel::Kinect(Default::default())),
            s => Err(Error::InvalidParameter {
                field: "sensor".into(),
                value: s.into(),
                requirement: "expected `ideal` or `kinect`".into(),
            }),
        }
    }
}

/// What happened to each shard.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GenerateReport {
    pub written: usize,
    pub skipped: usize,
    pub not_at_rest: Vec<String>,
    /// Finished shards found damaged on resuming, and rewritten: file and what was wrong.
    pub rewritten: Vec<(String, String)>,
}

impl GenerateReport {
    /// What a run did, for a person: the shards written and kept, then a warning line for each
    /// shard rewritten because it was damaged and one for the drapes not at rest.
    pub fn describe(&self, out: &Path, seconds: f64) -> String {
        let mut s = format!(
            "{}: {} shards written, {} already complete, in {seconds:.1} s",
            out.display(),
            self.written,
            self.skipped
        );
        for (file, why) in &self.rewritten {
            s += &format!("\nwarning: rewrote {file}, which was damaged: {why}");
        }
        if !self.not_at_rest.is_empty() {
            s += &format!(
                "\nwarning: {} drapes hit the step budget before rest: {}",
                self.not_at_rest.len(),
                self.not_at_rest.join(", ")
            );
        }
        s
    }
}

/// A stable 64-bit hash (FNV-1a) for per-shard seeds; std's hasher is not stable across releases.
fn fnv(parts: &[&[u8]]) -> u64 {
    let mut h = envelope::Fnv1a64::default();
    for p in parts {
        // A separator byte after each part, so ("ab", "c") and ("a", "bc") differ.
        h.update(p).update(&[0xff]);
    }
    h.finish()
}

pub fn shard_file(garment: &str, label: u32) -> String {
    format!("{garment}_{label:03}.mcap")
}

/// One shard: a garment (index into the config's list), where it is held, and which drape.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct ShardId {
    pub garment: usize,
    pub grasp: Grasp,
    /// 0-based drape of this grasp (`Variation::drapes_per_label`).
    pub drape: u32,
}

/// Where one shard's gripper closes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Grasp {
    /// At (or near, by the variation's grasp radius) this grasp point label.
    Label(u32),
    /// The k-th random point of the garment (0-based).
    Random(u32),
    /// The k-th grasp site of the garment (0-based, [`crate::surface::Surface::sites`]).
    Site(u32),
}

impl ShardId {
    /// The shard's file name: `GARMENT_LLL.mcap` for one drape per label (the paper's layout),
    /// `GARMENT_LLL-DD.mcap` for several, `GARMENT_rKKKK[-DD].mcap` for random grasps.
    pub fn file(&self, garment: &str, drapes_per_label: u32) -> String {
        let stem = match self.grasp {
            Grasp::Label(l) => format!("{garment}_{l:03}"),
            Grasp::Random(k) => format!("{garment}_r{k:04}"),
            Grasp::Site(k) => format!("{garment}_s{k:04}"),
        };
        if drapes_per_label > 1 {
            format!("{stem}-{:02}.mcap", self.drape)
        } else {
            format!("{stem}.mcap")
        }
    }

    /// Bytes that name the shard in its seeds.
    fn key(&self, garment: &str) -> Vec<u8> {
        let mut k = garment.as_bytes().to_vec();
        match self.grasp {
            Grasp::Label(l) => k.extend_from_slice(&l.to_le_bytes()),
            Grasp::Random(r) => {
                k.push(b'r');
                k.extend_from_slice(&r.to_le_bytes());
            }
            Grasp::Site(r) => {
                k.push(b's');
                k.extend_from_slice(&r.to_le_bytes());
            }
        }
        // Drape 0 keeps the seeds a one-drape dataset had.
        if self.drape > 0 {
            k.push(b'd');
            k.extend_from_slice(&self.drape.to_le_bytes());
        }
        k
    }
}

/// Whether a `--garments` entry names a garment file (`PATH.obj`, with its labels in
/// `PATH.labels.json` beside it, as `drape garments --export` writes them) rather than a
/// built-in template.
pub fn is_garment_file(spec: &str) -> bool {
    spec.ends_with(".obj") || spec.contains('/') || spec.contains(std::path::MAIN_SEPARATOR)
}

/// The garment a `--garments` entry names: a built-in template at the config's size, mesh
/// resolution and `proportions`, or a user's OBJ + labels file (used as it is: its
/// proportions cannot be varied).
pub fn load_garment(
    spec: &str,
    cfg: &GenerateConfig,
    proportions: &cloth_sim::garment::templates::Proportions,
) -> Result<Garment> {
    if is_garment_file(spec) {
        let obj = Path::new(spec);
        let stem = spec.strip_suffix(".obj").unwrap_or(spec);
        let labels = std::path::PathBuf::from(format!("{stem}.labels.json"));
        return Ok(cloth_sim::garment::io::load(obj, &labels)?);
    }
    Ok(cloth_sim::garment::build(
        spec,
        &cloth_sim::garment::TemplateConfig {
            size: cfg.size,
            edge_length: cfg.edge_length,
            proportions: *proportions,
            ..Default::default()
        },
    )?)
}

/// The garment of a shard with its material perturbed as the config says, seeded per shard.
pub fn perturbed(garment: &Garment, cfg: &GenerateConfig, label: u32) -> Garment {
    let mut g = garment.clone();
    if cfg.perturb_material > 0.0 {
        let seed = fnv(&[
            b"material",
            &cfg.seed.to_le_bytes(),
            g.name.as_bytes(),
            &label.to_le_bytes(),
        ]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let p = cfg.perturb_material;
        let mut f = || 1.0 + rng.random_range(-p..=p);
        // Compliance is inverse stiffness: ±p on stiffness scales compliance by 1/(1 ± p).
        g.material.stretch_compliance /= f();
        g.material.bend_compliance /= f();
        g.material.density *= f();
    }
    g
}

/// Camera rotation (world ← optical, row-major) as a unit quaternion (x, y, z, w).
fn quaternion(r: &[[f64; 3]; 3]) -> [f64; 4] {
    let m = Matrix3::from_fn(|i, j| r[i][j]);
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    [q.i, q.j, q.k, q.w]
}

/// The shard records of rendered frames: each with its intrinsics and its view's camera pose
/// and height group.
pub(crate) fn view_records(
    frames: Vec<DepthFrame>,
    views: &[View],
    intr: &Intrinsics,
) -> Vec<ViewRecord> {
    frames
        .into_iter()
        .zip(views)
        .map(|(f, v)| ViewRecord {
            intrinsics: *intr,
            depth: f.depth,
            mask: f.mask,
            position: v.world_from_camera.1,
            orientation: quaternion(&v.world_from_camera.0),
            height_group: v.height_group,
            azimuth_deg: v.azimuth_deg,
        })
        .collect()
}

/// One shard held at grasp point label `label` (the first drape): drape, render, sense.
/// Returns the views, metadata and PLY bytes.
pub fn make_shard(
    garment: &Garment,
    label: u32,
    cfg: &GenerateConfig,
    gripper: &Gripper,
    renderer: &Renderer,
    stage: impl FnMut(&'static str),
) -> Result<(ShardMeta, Vec<ViewRecord>, Vec<u8>, bool)> {
    let id = ShardId {
        garment: 0,
        grasp: Grasp::Label(label),
        drape: 0,
    };
    make_shard_at(garment, &garment.name, id, cfg, gripper, renderer, stage)
}

/// What a shard draws before its drape ([`variation`]): the garment instance in its cloth,
/// the grasp on it and the start, and the truth that records them.
struct Drawn {
    garment: Garment,
    vertex: u32,
    label: u32,
    pose: variation::Pose,
    thickness: f64,
    truth: GraspTruth,
}

/// The garment of a shard: its cut drawn from the family (a template is rebuilt at the drawn
/// proportions), its cloth, then its start and its grasp — in this order from `rng` (the
/// family and the cloth draw nothing where they do not vary: older datasets keep their
/// bytes).
fn draw_shard(
    garment: &Garment,
    spec: &str,
    id: ShardId,
    cfg: &GenerateConfig,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Result<Drawn> {
    let var = &cfg.variation;
    let key = id.key(&garment.name);
    let (basic, bend_factor) = var.sample_garment(rng);
    let family = if is_garment_file(spec) {
        None
    } else {
        var.sample_family(garment.category, rng)?
    };
    let proportions = match &family {
        Some((_, p)) => basic.then(p),
        None => basic,
    };
    let instance = if proportions != Default::default() && !is_garment_file(spec) {
        load_garment(spec, cfg, &proportions)?
    } else {
        garment.clone()
    };
    // Material perturbation is seeded by the label (drape 0 of a one-drape dataset draws what
    // it always drew); other drapes and random grasps by their own key.
    let material_key = match id.grasp {
        Grasp::Label(l) if id.drape == 0 => l,
        _ => fnv(&[&key]) as u32,
    };
    let mut g = perturbed(&instance, cfg, material_key);
    g.material.bend_compliance /= bend_factor;
    let cloth = var.sample_cloth(g.category, &g.material, cfg.drape.thickness, rng)?;
    if let Some(c) = &cloth {
        g.material = c.material.clone();
    }
    let pose = var.sample_pose(rng);
    let (vertex, other_layer, label) = match id.grasp {
        Grasp::Label(l) => {
            let (v, o) = var.sample_grasp_vertex(&g, g.label(l)?.vertex, rng);
            (v, o, l)
        }
        Grasp::Random(_) => {
            let v = variation::random_surface_vertex(&g, rng);
            let p = g.vertices[v as usize].map(|c| c as f64);
            (v, false, variation::nearest_label(&g.geometry.flat, p))
        }
        Grasp::Site(k) => {
            let site = site_vertex(garment, &g, k, cfg)?;
            let (v, o) = var.sample_grasp_vertex(&g, site, rng);
            let p = g.vertices[v as usize].map(|c| c as f64);
            (v, o, variation::nearest_label(&g.geometry.flat, p))
        }
    };
    let point = g.vertices[vertex as usize].map(|c| c as f64);
    let extent = crate::surface::Extent::of(&g)?;
    let truth = GraspTruth {
        random: matches!(id.grasp, Grasp::Random(_)),
        drape: id.drape,
        vertex,
        point,
        label_points: g.geometry.flat.clone(),
        other_layer,
        proportions,
        bend_factor,
        start_roll_deg: pose.start_roll_deg,
        yaw_deg: pose.yaw_deg,
        start_curl: pose.start_curl,
        start_curl_axis_deg: pose.start_curl_axis_deg,
        tilt_deg: pose.tilt_deg,
        tilt_axis_deg: pose.tilt_axis_deg,
        site: match id.grasp {
            Grasp::Site(k) => Some(k),
            _ => None,
        },
        layer: Some(extent.layer(point)),
        unit: Some(extent.to_unit(point)),
        panel: if is_garment_file(spec) {
            None
        } else {
            let tc = cloth_sim::garment::TemplateConfig {
                size: cfg.size,
                edge_length: cfg.edge_length,
                proportions,
                ..Default::default()
            };
            cloth_sim::garment::panel_at(g.category, &tc, point, cfg.edge_length as f64)
        },
        family: family.map(|(d, _)| d),
        size: Some(instance.size.nearest(proportions.grade)),
        cloth: cloth.clone(),
        instance: None,
    };
    Ok(Drawn {
        thickness: cloth.as_ref().map_or(cfg.drape.thickness, |c| c.thickness),
        garment: g,
        vertex,
        label,
        pose,
        truth,
    })
}

/// The drape turned by `yaw_deg` about the vertical through the hold — the same drape, seen
/// from elsewhere (gravity is symmetric about the vertical) — and the middle of its bounding
/// box, where the cameras aim.
fn turn_scene(drape: &mut sim::Drape, yaw_deg: f64) -> [f64; 3] {
    let turn = yaw_deg.to_radians();
    if turn != 0.0 {
        let (sn, cs) = turn.sin_cos();
        for v in &mut drape.vertices {
            let (x, y) = (v[0] as f64, v[1] as f64);
            v[0] = (cs * x - sn * y) as f32;
            v[1] = (sn * x + cs * y) as f32;
        }
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for v in &drape.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k] as f64);
            hi[k] = hi[k].max(v[k] as f64);
        }
    }
    [0, 1, 2].map(|k| (lo[k] + hi[k]) / 2.0)
}

/// The shard's camera views around `target` (the rotating capture's start drawn from `rng`
/// where the variation says so; random poses likewise).
fn shard_views(
    cfg: &GenerateConfig,
    target: [f64; 3],
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Result<Vec<View>> {
    Ok(match cfg.views {
        ViewSpec::Dome => depth_render::dome(&cfg.dome, target)?,
        ViewSpec::Rotate(n) => {
            // The garment turns about the vertical axis through the grasp point (the origin).
            let mut rc = depth_render::RotationConfig {
                views_per_turn: n as u32,
                ..cfg.rotation.clone()
            };
            if cfg.variation.capture {
                rc.start_azimuth_deg = rng.random_range(0.0..360.0);
            }
            depth_render::rotation_capture(&rc, [0.0, 0.0, target[2]])?
        }
        ViewSpec::Random(n) => variation::random_views(n, cfg.dome.radius_m, target, rng)?,
    })
}

/// One shard: the garment instance and grasp drawn for it ([`draw_shard`]), drape, render,
/// sense. `spec` is the garment's `--garments` entry (a template is rebuilt at the drawn
/// proportions); `garment` is that entry at the template's proportions.
pub fn make_shard_at(
    garment: &Garment,
    spec: &str,
    id: ShardId,
    cfg: &GenerateConfig,
    gripper: &Gripper,
    renderer: &Renderer,
    mut stage: impl FnMut(&'static str),
) -> Result<(ShardMeta, Vec<ViewRecord>, Vec<u8>, bool)> {
    let key = id.key(&garment.name);
    let var = &cfg.variation;
    let mut rng =
        rand_chacha::ChaCha8Rng::seed_from_u64(fnv(&[b"variation", &cfg.seed.to_le_bytes(), &key]));
    // Draws in a fixed order: garment, family, cloth, pose, grasp, capture, sensor.
    let drawn = draw_shard(garment, spec, id, cfg, &mut rng)?;
    let (g, pose) = (&drawn.garment, drawn.pose);
    let drape_cfg = sim::DrapeConfig {
        seed: fnv(&[b"drape", &cfg.seed.to_le_bytes(), &key]),
        start_roll_deg: pose.start_roll_deg,
        start_curl: pose.start_curl,
        start_curl_axis_deg: pose.start_curl_axis_deg,
        gripper_tilt_deg: pose.tilt_deg,
        gripper_tilt_axis_deg: pose.tilt_axis_deg,
        thickness: drawn.thickness,
        ..cfg.drape.clone()
    };
    stage("drape");
    let mut drape = sim::drape_at(g, drawn.vertex, gripper, &drape_cfg, |_| {})?;
    drape.label_id = drawn.label;
    stage("render");
    let target = turn_scene(&mut drape, pose.yaw_deg);
    let views = shard_views(cfg, target, &mut rng)?;
    let grip_meshes = gripper.visual_meshes_at(cloth_sim::ToolPose {
        yaw: drape.yaw + pose.yaw_deg.to_radians(),
        ..drape.tool_pose()
    });
    let mut meshes = vec![Mesh {
        vertices: &drape.vertices,
        faces: &drape.faces,
        is_object: true,
    }];
    for (v, f) in &grip_meshes {
        meshes.push(Mesh {
            vertices: v,
            faces: f,
            is_object: false,
        });
    }
    let intrinsics = cfg.shard_camera(&key);
    let mut frames: Vec<DepthFrame> = renderer.render(&meshes, &views, &intrinsics)?;
    stage("sensor");
    let sensor = match cfg.sensor_model()? {
        SensorModel::Kinect(k) if var.sensor > 0.0 => {
            SensorModel::Kinect(var.sample_kinect(&k, &mut rng))
        }
        s => s,
    };
    let base = match id.grasp {
        Grasp::Label(l) if id.drape == 0 => fnv(&[
            b"sensor",
            &cfg.seed.to_le_bytes(),
            g.name.as_bytes(),
            &l.to_le_bytes(),
        ]),
        _ => fnv(&[b"sensor", &cfg.seed.to_le_bytes(), &key]),
    };
    for (i, f) in frames.iter_mut().enumerate() {
        sensor.apply(f, &intrinsics, base.wrapping_add(i as u64))?;
    }
    let records = view_records(frames, &views, &intrinsics);
    let meta = ShardMeta {
        garment: g.name.clone(),
        category: g.category.name().to_string(),
        label: drawn.label,
        size: format!("{:?}", g.size),
        material: serde_json::to_string(&g.material).unwrap(),
        sensor: cfg.sensor.clone(),
        seed: cfg.seed,
        // Wall time is left out: the same seed must give identical files.
        drape_stats: serde_json::to_string(&sim::DrapeStats {
            wall_seconds: 0.0,
            ..drape.stats.clone()
        })
        .unwrap(),
        code_version: code_version(),
        grasp: Some(serde_json::to_string(&drawn.truth).expect("grasp truth serialises")),
        shard_file: Some(id.file(&garment.name, var.drapes_per_label)),
        config_sha256: Some(config_digest(cfg)),
    };
    Ok((
        meta,
        records,
        {
            let mut ply = Vec::new();
            drape
                .write_ply_to(&mut ply)
                .expect("writing to memory cannot fail");
            ply
        },
        drape.stats.rest_reached,
    ))
}

/// The vertex of garment instance `g` at grasp site `k` of its template `template`: the
/// site's place on the template carried to the instance by the flat layouts' extents
/// ([`crate::surface`]).
fn site_vertex(template: &Garment, g: &Garment, k: u32, cfg: &GenerateConfig) -> Result<u32> {
    let spacing = cfg
        .grasps
        .site_spacing_m()
        .unwrap_or(variation::DEFAULT_SITE_SPACING_M);
    let t = crate::surface::Surface::new(template)?;
    let sites = t.sites(spacing)?;
    let site = *sites
        .get(k as usize)
        .ok_or_else(|| Error::InvalidParameter {
            field: "grasp site".into(),
            value: k.to_string(),
            requirement: format!("below {} sites of {}", sites.len(), template.name),
        })?;
    let s = crate::surface::Surface::new(g)?;
    Ok(s.nearest_vertex(t.extent.map_to(t.point(site), &s.extent)))
}

/// What a dataset records as the code that made it: the crate version and the drape's
/// [`sim::SOLVER_REVISION`], which changes with the drapes (the crate version need not).
pub fn code_version() -> String {
    format!(
        "{} (drape solver revision {}, generator revision {GENERATOR_REVISION})",
        env!("CARGO_PKG_VERSION"),
        sim::SOLVER_REVISION
    )
}

/// The revision of what the generator draws and records around the drape (grasp, seeds,
/// capture, metadata): bumped with every change that alters a shard's bytes for the same
/// configuration. 2: the dataset seed reaches the drape, the variation, the grasp truth.
/// 3: the start's curl. 4: the drape's layer crossings in its statistics and the manifest.
/// 5: the gripper's tilt (the presets tilt it). 6: each shard records the file it was made as
/// and its configuration's digest (what a resumed run checks it against), and its grasp truth
/// the grasp point's layer, panel and place on its garment (and, for `--grasps dense`, its
/// site). 7: the garment's family point, its cloth and its size in the grasp truth.
pub const GENERATOR_REVISION: u32 = 7;

/// Whether `out` holds a dataset begun by a build whose drapes differ (another
/// [`code_version`]), which [`generate`] refuses to resume unless forced.
pub fn made_by_another_build(out: &Path) -> bool {
    dataset::read_manifest(&out.join(dataset::MANIFEST))
        .is_ok_and(|m| m.code_version != code_version())
}

/// First field where two configs differ, for a readable refusal.
fn first_difference(
    old: &serde_json::Value,
    new: &serde_json::Value,
    prefix: &str,
) -> Option<(String, String, String)> {
    match (old, new) {
        (serde_json::Value::Object(a), serde_json::Value::Object(b)) => {
            let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| {
                let (x, y) = (
                    a.get(k).unwrap_or(&serde_json::Value::Null),
                    b.get(k).unwrap_or(&serde_json::Value::Null),
                );
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                first_difference(x, y, &p)
            })
        }
        _ if old != new => Some((prefix.to_string(), old.to_string(), new.to_string())),
        _ => None,
    }
}

/// Generates (or resumes) the dataset in `out`: [`prepare`], [`make_planned_shard`] for every
/// shard of the plan's `todo` on `jobs` threads, [`finish`]. A distributed run calls the same
/// three phases (the shards in other processes), so it writes the same bytes.
pub fn generate(
    out: &Path,
    cfg: &GenerateConfig,
    force: bool,
    jobs: usize,
    render: &RenderConfig,
    progress: Progress<'_>,
) -> Result<GenerateReport> {
    cfg.validate()?;
    let jobs = crate::limits::check_jobs(jobs)?;
    fs::create_dir_all(out).at(out)?;
    // Held until this function returns: one writer per dataset.
    let lock = crate::lock::DatasetLock::acquire(out)?;
    let (plan, garments) = prepare_loaded(&lock, cfg, force)?;
    // Phase "shards": one unit a shard, those kept from an earlier run done at once; the
    // message names the shard and its stage (drape, render, write).
    let phase = progress.phase("shards", plan.shards.len() as u64);
    phase.set_done(plan.skipped as u64);
    if plan.skipped > 0 {
        phase.note(&format!(
            "resuming: {} of {} shards already complete",
            plan.skipped,
            plan.shards.len()
        ));
    }
    let gripper = Gripper::default_two_finger();
    let renderer = Renderer::new(render)?;
    let todo = &plan.todo;
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Mutex<Option<Result<ShardOutcome>>>> =
        todo.iter().map(|_| Mutex::new(None)).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::Threads {
            threads: jobs,
            reason: e.to_string(),
        })?;
    pool.scope(|s| {
        for _ in 0..jobs {
            s.spawn(|_| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(shard) = todo.get(k) else { break };
                    let r = write_planned(
                        out,
                        cfg,
                        shard,
                        &garments[shard.id.garment],
                        &gripper,
                        &renderer,
                        Some(&phase),
                    );
                    // A slot is written once, by its one worker: never poisoned in use.
                    *results[k].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                }
            });
        }
    });
    let mut outcomes = Vec::with_capacity(todo.len());
    let mut first_error = None;
    for r in results {
        match r.into_inner().unwrap_or_else(|e| e.into_inner()) {
            Some(Ok(o)) => outcomes.push(o),
            Some(Err(e)) => {
                first_error.get_or_insert(e);
            }
            // A worker that ended without its result: `finish` names the shard as not written.
            None => {}
        }
    }
    if let Some(e) = first_error {
        return Err(e);
    }
    finish(&lock, cfg, &plan, &outcomes)
}

/// One shard of a [`Plan`]: which, the file it is written to, and its garment's name and
/// category (what the manifest lists).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannedShard {
    pub id: ShardId,
    pub file: String,
    pub garment: String,
    pub category: String,
}

/// What [`prepare`] found and left to do; serialisable, so that a coordinator can hand the
/// shards to other processes ([`make_planned_shard`]) and [`finish`] after them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Every shard of the dataset, in the manifest's order.
    pub shards: Vec<PlannedShard>,
    /// The shards to make, longest first.
    pub todo: Vec<PlannedShard>,
    /// Finished shards kept from an earlier run.
    pub skipped: usize,
    /// Finished shards found damaged, to be rewritten: file and what was wrong.
    pub rewritten: Vec<(String, String)>,
}

/// What making one shard gave: its file, whether its drape came to rest, and how it ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardOutcome {
    pub file: String,
    pub rest_reached: bool,
    /// `None` from a coordinator that did not pass it on: [`finish`] reads it from the shard.
    #[serde(default)]
    pub drape: Option<dataset::DrapeRecord>,
}

/// An invalid manifest refused, with the two ways out: regenerate everything, or rebuild the
/// manifest from the shards, which a resumed run checks one by one against the configuration.
fn unreadable_manifest(e: Error) -> Error {
    let hint = "rerun with --force to regenerate the dataset, or remove manifest.json to rebuild it from the shards (each is checked against the configuration, and a shard that is not the one planned is rewritten)";
    match e {
        Error::Dataset { path, message } => Error::Dataset {
            path,
            message: format!("{message}; {hint}"),
        },
        Error::InvalidParameter {
            field,
            value,
            requirement,
        } => Error::InvalidParameter {
            field,
            value,
            requirement: format!("{requirement}; {hint}"),
        },
        e => e,
    }
}

/// SHA-256 of a generation configuration's JSON, recorded in every shard it makes.
pub fn config_digest(cfg: &GenerateConfig) -> String {
    let json = serde_json::to_value(cfg).expect("config serialises");
    crate::integrity::sha256_hex(json.to_string().as_bytes())
}

/// Why a finished shard's own metadata says it is not the plan's `shard` of `cfg` (whose
/// [`config_digest`] is `digest`), if it does: a valid shard copied over another passes every
/// CRC, and a manifest rebuilt from the files would list it under the wrong grasp.
fn not_the_planned_shard(
    meta: &ShardMeta,
    shard: &PlannedShard,
    cfg: &GenerateConfig,
    digest: &str,
) -> Option<String> {
    let differs = |what: &str, found: &dyn std::fmt::Display, planned: &dyn std::fmt::Display| {
        Some(format!(
            "its own metadata says {what} {found} where the dataset plans {planned}"
        ))
    };
    let unrecorded = "(none recorded)";
    if meta.garment != shard.garment {
        return differs("garment", &meta.garment, &shard.garment);
    }
    if let Grasp::Label(l) = shard.id.grasp
        && meta.label != l
    {
        return differs("label", &meta.label, &l);
    }
    if meta.shard_file.as_deref() != Some(shard.file.as_str()) {
        let made_as = meta.shard_file.as_deref().unwrap_or(unrecorded);
        return differs("it was made as", &made_as, &shard.file);
    }
    if meta.seed != cfg.seed {
        return differs("seed", &meta.seed, &cfg.seed);
    }
    if meta.config_sha256.as_deref() != Some(digest) {
        let found = meta.config_sha256.as_deref().unwrap_or(unrecorded);
        return differs("configuration digest", &found, &digest);
    }
    let code = code_version();
    if meta.code_version != code {
        return differs("code version", &meta.code_version, &code);
    }
    None
}

/// The first phase of [`generate`], run by the holder of the dataset's lock: validates the
/// config, refuses a changed one unless `force`, plans the shards, removes partial files a
/// killed run left, re-verifies finished shards (kept, or redone if damaged) and writes the
/// incomplete manifest.
pub fn prepare(lock: &crate::lock::DatasetLock, cfg: &GenerateConfig, force: bool) -> Result<Plan> {
    Ok(prepare_loaded(lock, cfg, force)?.0)
}

/// [`prepare`], with the config's garments it loaded (at the templates' proportions).
fn prepare_loaded(
    lock: &crate::lock::DatasetLock,
    cfg: &GenerateConfig,
    force: bool,
) -> Result<(Plan, Vec<Garment>)> {
    cfg.validate()?;
    let out = lock.dir();
    let manifest_path = out.join(dataset::MANIFEST);
    let recorded = dataset::read_manifest(&manifest_path)
        .map(|m| crate::integrity::recorded_hashes(&m))
        .unwrap_or_default();
    let config_json = serde_json::to_value(cfg).expect("config serialises");
    let code = code_version();
    let old = match dataset::read_manifest(&manifest_path) {
        Ok(m) => Some(m),
        Err(_) if !manifest_path.exists() => None,
        // Regenerating rewrites every shard and the manifest: an unreadable one is replaced.
        Err(_) if force => None,
        Err(e) => return Err(unreadable_manifest(e)),
    };
    if let Some(old) = old {
        // Another solver revision drapes differently: resuming would mix the two.
        let changed = if old.code_version != code {
            Some(("code_version".into(), old.code_version, code.clone()))
        } else {
            first_difference(&old.config, &config_json, "")
        };
        if let Some((field, old, new)) = changed
            && !force
        {
            return Err(Error::ConfigChanged {
                path: manifest_path,
                field,
                old,
                new,
            });
        }
    }
    let garments: Vec<Garment> = cfg
        .garments
        .iter()
        .map(|spec| load_garment(spec, cfg, &Default::default()))
        .collect::<Result<_, _>>()?;
    let per_label = cfg.variation.drapes_per_label;
    let mut shards: Vec<PlannedShard> = Vec::new();
    for (gi, g) in garments.iter().enumerate() {
        let labels = || -> Result<Vec<Grasp>> {
            Ok(match &cfg.labels {
                Some(l) => {
                    for &id in l {
                        g.label(id)?;
                    }
                    l.iter().map(|&l| Grasp::Label(l)).collect()
                }
                None => g.labels.iter().map(|l| Grasp::Label(l.id)).collect(),
            })
        };
        let sites = |mm: u32| -> Result<Vec<Grasp>> {
            let n = crate::surface::Surface::new(g)?
                .sites(mm as f64 / 1000.0)?
                .len() as u32;
            Ok((0..n).map(Grasp::Site).collect())
        };
        let grasps: Vec<Grasp> = match cfg.grasps {
            GraspSpec::Labels => labels()?,
            GraspSpec::Random(n) => (0..n).map(Grasp::Random).collect(),
            GraspSpec::Dense(mm) => sites(mm)?,
            GraspSpec::LabelsAndDense(mm) => {
                let mut all = labels()?;
                all.extend(sites(mm)?);
                all
            }
        };
        for grasp in grasps {
            for drape in 0..per_label {
                let id = ShardId {
                    garment: gi,
                    grasp,
                    drape,
                };
                shards.push(PlannedShard {
                    id,
                    file: id.file(&g.name, per_label),
                    garment: g.name.clone(),
                    category: g.category.name().to_string(),
                });
            }
        }
    }
    // Remove partial files a killed run left; they are redone.
    for e in fs::read_dir(out).at(out)? {
        let e = e.at(out)?;
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.ends_with(".partial") {
            fs::remove_file(e.path()).at(e.path())?;
        }
    }
    let mut plan = if force {
        Plan {
            todo: shards.clone(),
            shards,
            skipped: 0,
            rewritten: Vec::new(),
        }
    } else {
        left_to_make(out, cfg, shards, &recorded)?
    };
    let manifest = Manifest {
        format: dataset::MANIFEST_FORMAT,
        code_version: code,
        config: config_json,
        shards: Vec::new(),
        complete: false,
    };
    dataset::write_atomic(
        &manifest_path,
        serde_json::to_string_pretty(&manifest).unwrap().as_bytes(),
    )?;
    // Longest first, then each worker takes the next shard as it frees up (greedy LPT): a
    // sweater drapes several times longer than a pair of shorts, and rayon's halving of the
    // list left one worker finishing sweaters alone at the end. The drape's cost grows with
    // the garment's vertex count.
    plan.todo
        .sort_by_key(|s| std::cmp::Reverse(garments[s.id.garment].vertices.len()));
    Ok((plan, garments))
}

/// The plan of `shards` in `out`: those still to make, the finished ones kept and those found
/// damaged (file and why). A finished shard is kept only if every CRC, the hash a complete
/// manifest `recorded` for it, and its own metadata check out.
fn left_to_make(
    out: &Path,
    cfg: &GenerateConfig,
    shards: Vec<PlannedShard>,
    recorded: &std::collections::BTreeMap<String, String>,
) -> Result<Plan> {
    let digest = config_digest(cfg);
    let (mut todo, mut skipped, mut rewritten) = (Vec::new(), 0, Vec::new());
    for shard in &shards {
        let path = out.join(&shard.file);
        if path.exists() {
            match crate::integrity::existing_shard(
                &path,
                recorded.get(&shard.file).map(|s| s.as_str()),
                |meta| not_the_planned_shard(meta, shard, cfg, &digest),
            )? {
                crate::integrity::ShardState::Intact => {
                    skipped += 1;
                    continue;
                }
                crate::integrity::ShardState::Damaged(why) => {
                    rewritten.push((shard.file.clone(), why))
                }
            }
        }
        todo.push(shard.clone());
    }
    Ok(Plan {
        shards,
        todo,
        skipped,
        rewritten,
    })
}

/// The second phase of [`generate`] for one shard of a [`Plan`], in any process that sees the
/// dataset directory (it takes no lock: the coordinator holds it): loads the shard's garment,
/// drapes, renders, senses and writes the shard (atomically: a temporary file, then a rename).
/// `renderer` may be kept from shard to shard.
pub fn make_planned_shard(
    out: &Path,
    cfg: &GenerateConfig,
    shard: &PlannedShard,
    renderer: &Renderer,
) -> Result<ShardOutcome> {
    cfg.validate()?;
    let spec = cfg
        .garments
        .get(shard.id.garment)
        .ok_or_else(|| Error::InvalidParameter {
            field: "shard".into(),
            value: format!("{shard:?}"),
            requirement: format!(
                "garment index out of range: the config has {} garments",
                cfg.garments.len()
            ),
        })?;
    let garment = load_garment(spec, cfg, &Default::default())?;
    write_planned(
        out,
        cfg,
        shard,
        &garment,
        &Gripper::default_two_finger(),
        renderer,
        None,
    )
}

/// Makes and writes one planned shard; `garment` is its config entry at the template's
/// proportions.
fn write_planned(
    out: &Path,
    cfg: &GenerateConfig,
    shard: &PlannedShard,
    garment: &Garment,
    gripper: &Gripper,
    renderer: &Renderer,
    phase: Option<&Phase<'_>>,
) -> Result<ShardOutcome> {
    let id = shard.id;
    // The file is named by the shard, never taken from the plan as it is: a plan that crossed
    // a process boundary must not write anywhere else.
    let name = id.file(&garment.name, cfg.variation.drapes_per_label);
    if name != shard.file {
        return Err(Error::InvalidParameter {
            field: "shard".into(),
            value: shard.file.clone(),
            requirement: format!("this config names that shard {name}"),
        });
    }
    let (meta, views, ply, rest) = make_shard_at(
        garment,
        &cfg.garments[id.garment],
        id,
        cfg,
        gripper,
        renderer,
        |s| {
            if let Some(p) = phase {
                p.message(&format!("{name}: {s}"))
            }
        },
    )?;
    if let Some(p) = phase {
        p.message(&format!("{name}: write"));
    }
    dataset::write_shard(&out.join(&name), &meta, &views, Some(&ply))?;
    if let Some(p) = phase {
        p.inc();
    }
    Ok(ShardOutcome {
        file: name,
        rest_reached: rest,
        drape: dataset::DrapeRecord::of_meta(&meta),
    })
}

/// The last phase of [`generate`], run by the holder of the lock once every shard of the plan's
/// `todo` is written (`outcomes`, one per shard, in any order): verifies and hashes every shard
/// and writes the manifest, marked complete.
pub fn finish(
    lock: &crate::lock::DatasetLock,
    cfg: &GenerateConfig,
    plan: &Plan,
    outcomes: &[ShardOutcome],
) -> Result<GenerateReport> {
    let out = lock.dir();
    // What each shard made here says of its drape (`None`: a coordinator passed nothing on).
    let made: std::collections::BTreeMap<&str, Option<dataset::DrapeRecord>> = outcomes
        .iter()
        .map(|o| (o.file.as_str(), o.drape))
        .collect();
    let missing: Vec<&str> = plan
        .todo
        .iter()
        .map(|s| s.file.as_str())
        .filter(|f| !made.contains_key(f))
        .collect();
    if !missing.is_empty() {
        return Err(Error::Dataset {
            path: out.into(),
            message: format!(
                "{} shards not written ({}); the manifest is left incomplete",
                missing.len(),
                missing.join(", ")
            ),
        });
    }
    let n_views = match cfg.views {
        ViewSpec::Dome => cfg.dome.ring_cameras.iter().map(|&n| n as usize).sum(),
        ViewSpec::Rotate(n) => n * cfg.rotation.turns as usize,
        ViewSpec::Random(n) => n,
    };
    let mut manifest = Manifest {
        format: dataset::MANIFEST_FORMAT,
        code_version: code_version(),
        config: serde_json::to_value(cfg).expect("config serialises"),
        shards: plan
            .shards
            .iter()
            .map(|s| {
                let made = made.get(s.file.as_str()).copied().flatten();
                // A random grasp's label is the one nearest its point, which only its shard
                // knows; a shard kept from an earlier run says how its drape ended.
                let meta = match (s.id.grasp, made) {
                    (Grasp::Label(_), Some(_)) => None,
                    _ => dataset::read_shard(&out.join(&s.file)).ok().map(|s| s.meta),
                };
                let label = match s.id.grasp {
                    Grasp::Label(l) => l,
                    Grasp::Random(_) | Grasp::Site(_) => {
                        meta.as_ref().map(|m| m.label).unwrap_or(0)
                    }
                };
                ManifestShard {
                    file: s.file.clone(),
                    garment: s.garment.clone(),
                    category: s.category.clone(),
                    label,
                    views: n_views,
                    sha256: None,
                    drape: made.or_else(|| meta.as_ref().and_then(dataset::DrapeRecord::of_meta)),
                }
            })
            .collect(),
        complete: false,
    };
    crate::integrity::record_hashes(out, &mut manifest)?;
    manifest.complete = true;
    dataset::write_atomic(
        &out.join(dataset::MANIFEST),
        serde_json::to_string_pretty(&manifest).unwrap().as_bytes(),
    )?;
    let mut not_at_rest: Vec<String> = outcomes
        .iter()
        .filter(|o| !o.rest_reached)
        .map(|o| o.file.clone())
        .collect();
    not_at_rest.sort();
    Ok(GenerateReport {
        written: outcomes.len(),
        skipped: plan.skipped,
        not_at_rest,
        rewritten: plan.rewritten.clone(),
    })
}
