//! `drape generate`: a dataset, resumable, with progress.

use super::{CliResult, Labels, parse_labels, parse_size, with_bars};
use clap::ValueEnum;
use cloth_sim::{Size, sim};
use drape::generate::{GenerateConfig, ViewSpec};
use drape::pipeline::run::generate_noted;
use drape::variation::{GraspSpec, Variation};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Comma-separated garments: built-in names, or garment files `PATH.obj` (labels in
    /// `PATH.labels.json` beside it, as `drape garments --export` writes them).
    #[arg(long, default_value = "sweater,jeans,shorts", value_delimiter = ',')]
    garments: Vec<String>,
    /// Output dataset directory.
    #[arg(long)]
    out: PathBuf,
    /// Grasp point labels, e.g. `1,5,10-20` (default: all labels of each garment).
    #[arg(long, value_parser = parse_labels)]
    labels: Option<Labels>,
    /// `dome` (90 cameras, height groups 1–5), `rotate:N` (fixed camera, N views per turn)
    /// or `random:N` (N cameras at random distances, elevations, azimuths and rolls).
    #[arg(long, default_value = "dome", value_parser = |s: &str| s.parse::<ViewSpec>())]
    views: ViewSpec,
    /// `labels` (one grasp per grasp point label), `random:N` (N grasps at random points
    /// anywhere on each garment, scored by the distance to the true grasp point) or
    /// `dense[:SPACING]` (one grasp per grasp site: sites over the whole garment, folded by
    /// its symmetries, SPACING metres apart along the cloth, default 0.08 — the training
    /// grasps of the grasp point estimator); `labels+dense[:SPACING]` makes both.
    #[arg(long, default_value = "labels", value_parser = |s: &str| s.parse::<GraspSpec>())]
    grasps: GraspSpec,
    /// What varies from drape to drape. Recorded in every shard's metadata.
    #[arg(long, value_enum, default_value_t = Vary::None)]
    vary: Vary,
    /// Change the preset's ranges: comma-separated `KEY=VALUE` (e.g.
    /// `--vary-set bend_range=6,tilt_deg=0`). Keys: drapes_per_label, grasp_radius_m,
    /// other_layer, start_roll_deg, start_curl (1/m), yaw_deg, tilt_deg, family (the box
    /// of the garment family's cube, 0–1), cloth (the box of the cloth's cube, 0–1),
    /// held_out (the share of garments, and of cloths, drawn outside their boxes),
    /// proportions, bend_range, capture (true/false), sensor. Recorded in the manifest
    /// like the preset.
    #[arg(long, value_delimiter = ',', value_name = "KEY=VALUE")]
    vary_set: Vec<String>,
    /// Drapes per grasp, each a different sample of the variation.
    #[arg(long)]
    drapes_per_label: Option<u32>,
    /// Sensor model.
    #[arg(long, value_enum, default_value_t = Sensor::Ideal)]
    sensor: Sensor,
    /// The depth camera every view is rendered through: kinect (640 × 480, 525 px), d435
    /// (RealSense D435: 848 × 480, 87° horizontal field of view), azure-nfov (Azure Kinect
    /// narrow mode: 640 × 576, 75°), or W,H,FX,FY,CX,CY in pixels. Recorded in every view's
    /// CameraInfo; training uses each view's own focal length. Given more than once
    /// (`--camera kinect --camera d435`), each shard draws one of them (seeded by the shard),
    /// so that a model is trained for more than one camera.
    #[arg(long, default_value = "kinect", value_parser = parse_camera)]
    camera: Vec<depth_render::Intrinsics>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Perturb stiffness and density by up to ± this fraction per shard (e.g. 0.3).
    #[arg(long, value_parser = super::parse_f64, default_value_t = 0.0)]
    perturb_material: f64,
    #[arg(long, default_value = "M", value_parser = parse_size)]
    size: Size,
    /// Mesh edge length of the drapes, metres (0.03 drapes about 4× faster than the default).
    #[arg(long, value_parser = super::parse_f32, default_value_t = cloth_sim::garment::DEFAULT_EDGE_LENGTH)]
    edge_length: f32,
    /// Parallel shards, 1 ..= 256 (default: all cores, at most 256).
    #[arg(long, value_parser = parse_jobs)]
    jobs: Option<usize>,
    /// Regenerate every shard, even if the directory holds a dataset of another configuration
    /// or solver revision, or a manifest that cannot be read. (To keep the shards instead,
    /// remove manifest.json: a resumed run rebuilds it, checking each shard's own metadata
    /// against the configuration and rewriting those that differ.)
    #[arg(long)]
    force: bool,
    /// Renderer.
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    backend: Backend,
    /// Edge–edge contacts between every two edges: no layer crossings, at 2.3–3.3 times
    /// the drape's cost per step (default: only the garment's boundary edges).
    #[arg(long)]
    all_edge_pairs: bool,
}

/// The variation presets ([`Variation::preset`]).
#[derive(Clone, Copy, Debug, ValueEnum)]
enum Vary {
    /// The paper: only the drape's seed.
    None,
    /// The same as `none`.
    Paper,
    /// Grasps within 3 cm of the label and on either layer, turned and curled starts, the
    /// gripper tilted up to 15°, any yaw; garments of the category's family (sizes S–L and
    /// their fits and cuts) and cloths of its fabric class from the inner box (0.6) of their
    /// ranges.
    Train,
    /// Wider: 5 cm, tilts up to 30°, random capture start, Kinect noise ±30 %; half the
    /// garments (XS and XL among them) and, independently, half the cloths from outside the
    /// training box (held out), half inside.
    Test,
}

/// The sensor models.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum Sensor {
    /// Exact depth.
    Ideal,
    /// The Kinect v1 noise model (axial and lateral noise, dropouts at edges and grazing angles).
    Kinect,
}

impl Sensor {
    fn name(self) -> &'static str {
        match self {
            Sensor::Ideal => "ideal",
            Sensor::Kinect => "kinect",
        }
    }
}

/// The renderers ([`depth_render::Backend`]).
#[derive(Clone, Copy, Debug, ValueEnum)]
enum Backend {
    /// wgpu on a hardware GPU, else the reference rasterizer.
    Auto,
    /// wgpu on any adapter it finds (GPU or software); an error when there is none.
    Wgpu,
    /// The CPU reference rasterizer.
    Reference,
}

impl Backend {
    fn config(self) -> depth_render::RenderConfig {
        depth_render::RenderConfig {
            backend: match self {
                Backend::Auto => depth_render::Backend::Auto,
                Backend::Wgpu => depth_render::Backend::Wgpu,
                Backend::Reference => depth_render::Backend::Reference,
            },
            ..Default::default()
        }
    }
}

fn parse_jobs(s: &str) -> Result<usize, String> {
    let n: usize = s
        .parse()
        .map_err(|_| format!("{s:?} is not a whole number"))?;
    drape::config_check::check_jobs(n).map_err(|e| e.to_string())
}

fn parse_camera(s: &str) -> Result<depth_render::Intrinsics, String> {
    drape::pipeline::camera::parse_camera(s).map_err(|e| e.to_string())
}

pub fn run(a: Args) -> CliResult<()> {
    let vary = match a.vary {
        Vary::None => "none",
        Vary::Paper => "paper",
        Vary::Train => "train",
        Vary::Test => "test",
    };
    let mut variation = Variation::preset(vary)?.with_settings(&a.vary_set)?;
    if let Some(n) = a.drapes_per_label {
        variation.drapes_per_label = n;
    }
    let cfg = GenerateConfig {
        garments: a.garments,
        labels: a.labels.map(|l| l.0),
        size: a.size,
        edge_length: a.edge_length,
        views: a.views,
        grasps: a.grasps,
        variation,
        sensor: a.sensor.name().into(),
        seed: a.seed,
        perturb_material: a.perturb_material,
        intrinsics: a.camera.first().copied().unwrap_or_default(),
        cameras: if a.camera.len() > 1 {
            a.camera.clone()
        } else {
            Vec::new()
        },
        drape: sim::DrapeConfig {
            all_edge_pairs: a.all_edge_pairs,
            ..sim::DrapeConfig::default()
        },
        ..Default::default()
    };
    let jobs = a.jobs.unwrap_or_else(drape::config_check::all_cores);
    with_bars(|p| generate_noted(p, &a.out, &cfg, a.force, jobs, &a.backend.config()))?;
    Ok(())
}
