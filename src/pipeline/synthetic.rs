//! Small synthetic datasets in the real on-disk format, for tests, benchmarks and smoke runs
//! where draping garments (minutes per shard) is too slow.
//!
//! These are **stand-ins, not draped garments**: each (garment, grasp point label) shard shows
//! [`depth_render::synthetic::folded_cloth`] sized by the garment's category and deformed by the
//! label's flat-garment position (sideways swing ∝ x, length and fold phase ∝ y), so that nearby
//! labels look alike and the pipeline has a real, continuous signal to learn. Views are a
//! reduced dome (height groups 1–5) or the rotating capture, rendered with the reference
//! rasterizer at a reduced resolution, with the Kinect model when asked. The garments' geometry
//! tables are the built-in templates', so every protocol (ranks, distances) runs unchanged.

use crate::dataset::generate::{GenerateConfig, ViewSpec};
use crate::dataset::{self, Manifest, ManifestShard, ShardMeta};
use crate::error::Result;
use depth_render::{
    Backend, DomeConfig, Intrinsics, RenderConfig, Renderer, RotationConfig, SensorModel,
};
use rand::{Rng, SeedableRng};
use std::path::Path;

/// What to synthesise.
#[derive(Clone, Debug)]
pub struct SyntheticConfig {
    pub garments: Vec<String>,
    pub labels: Vec<u32>,
    /// `Dome` uses `dome_cameras` per ring; `Rotate(n)` n views.
    pub views: ViewSpec,
    pub dome_cameras: Vec<u32>,
    pub kinect: bool,
    /// Random ± this relative change of the stand-in's width and length per shard.
    pub perturb: f64,
    pub seed: u64,
    /// Image width; height is ¾ of it, focal length scaled from the Kinect's 525 px at 640.
    pub width: u32,
}

impl Default for SyntheticConfig {
    fn default() -> Self {
        Self {
            garments: vec!["sweater".into(), "jeans".into(), "shorts".into()],
            labels: vec![1, 2, 3],
            views: ViewSpec::Dome,
            dome_cameras: vec![2, 2, 4, 2, 2],
            kinect: false,
            perturb: 0.0,
            seed: 0,
            width: 160,
        }
    }
}

/// Writes a synthetic dataset (manifest + one MCAP shard per garment and label) into `out`.
pub fn write_dataset(out: &Path, cfg: &SyntheticConfig) -> Result<()> {
    let views = match cfg.views {
        ViewSpec::Dome => cfg.dome_cameras.iter().map(|&n| n as usize).sum(),
        ViewSpec::Rotate(n) | ViewSpec::Random(n) => n,
    };
    // Before anything is made: a shard's views are held in memory until it is written.
    crate::config_check::check_views(views, cfg.width as usize, cfg.width as usize * 3 / 4)?;
    std::fs::create_dir_all(out).map_err(|source| crate::Error::Io {
        path: out.into(),
        source,
    })?;
    let scale = cfg.width as f64 / 640.0;
    let intr = Intrinsics {
        width: cfg.width,
        height: cfg.width * 3 / 4,
        fx: 525.0 * scale,
        fy: 525.0 * scale,
        cx: (cfg.width as f64 - 1.0) / 2.0,
        cy: (cfg.width as f64 * 0.75 - 1.0) / 2.0,
    };
    let renderer = Renderer::new(&RenderConfig {
        backend: Backend::Reference,
        ..Default::default()
    })?;
    let mut shards = Vec::new();
    for name in &cfg.garments {
        let g = cloth_sim::garment::template(
            name,
            cloth_sim::Size::M,
            cloth_sim::garment::DEFAULT_EDGE_LENGTH,
        )?;
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &g.geometry.flat {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        for &label in &cfg.labels {
            shards.push(write_shard(
                out,
                cfg,
                &renderer,
                &intr,
                name,
                &g,
                (lo, hi),
                label,
            )?);
        }
    }
    write_manifest(out, cfg, intr, shards)
}

/// One stand-in shard: a folded cloth whose proportions and lean follow where `label` lies on
/// the garment's flat extent (`lo`–`hi`), photographed as the configuration says.
#[allow(clippy::too_many_arguments)] // the dataset's fixed context, then the shard's own
fn write_shard(
    out: &Path,
    cfg: &SyntheticConfig,
    renderer: &Renderer,
    intr: &Intrinsics,
    name: &str,
    g: &cloth_sim::Garment,
    (lo, hi): ([f64; 2], [f64; 2]),
    label: u32,
) -> Result<ManifestShard> {
    let (width, length) = match name {
        "sweater" => (0.55, 0.65),
        "jeans" => (0.35, 0.95),
        "shorts" => (0.45, 0.45),
        _ => (0.5, 0.6),
    };
    g.label(label)?;
    let p = g.geometry.flat[label as usize - 1];
    let u = [
        (p[0] - lo[0]) / (hi[0] - lo[0]).max(1e-9) - 0.5,
        (p[1] - lo[1]) / (hi[1] - lo[1]).max(1e-9) - 0.5,
    ];
    let mut rng =
        rand_chacha::ChaCha8Rng::seed_from_u64(cfg.seed ^ (label as u64) << 8 ^ name.len() as u64);
    let mut jitter = || {
        if cfg.perturb > 0.0 {
            1.0 + rng.random_range(-cfg.perturb..=cfg.perturb)
        } else {
            1.0
        }
    };
    let (w, l) = (width * jitter(), length * (1.0 + 0.4 * u[1]) * jitter());
    let mut mesh = depth_render::synthetic::folded_cloth(41, w, l);
    for v in &mut mesh.vertices {
        let t = (-v[2] as f64 / l).clamp(0.0, 1.0);
        v[0] += (0.35 * u[0] * l * t) as f32;
        v[1] += (0.08 * u[1] * (std::f64::consts::PI * t).sin()) as f32;
    }
    let target = [0.0, 0.0, -l / 2.0];
    let views = match cfg.views {
        ViewSpec::Dome => depth_render::dome(
            &DomeConfig {
                ring_cameras: cfg.dome_cameras.clone(),
                ..Default::default()
            },
            target,
        )?,
        ViewSpec::Rotate(n) => depth_render::rotation_capture(
            &RotationConfig {
                views_per_turn: n as u32,
                ..Default::default()
            },
            target,
        )?,
        ViewSpec::Random(n) => crate::dataset::variation::random_views(n, 1.5, target, &mut rng)?,
    };
    let mut frames = renderer.render(&[mesh.as_mesh(true)], &views, intr)?;
    if cfg.kinect {
        let s = SensorModel::Kinect(Default::default());
        for (i, f) in frames.iter_mut().enumerate() {
            s.apply(
                f,
                intr,
                cfg.seed
                    .wrapping_mul(1000)
                    .wrapping_add(i as u64 + 7 * label as u64),
            )?;
        }
    }
    let records = crate::dataset::generate::view_records(frames, &views, intr);
    let meta = ShardMeta {
        garment: name.to_string(),
        category: g.category.name().into(),
        label,
        size: "M".into(),
        material: "{}".into(),
        sensor: if cfg.kinect { "kinect" } else { "ideal" }.into(),
        seed: cfg.seed,
        drape_stats: "{\"synthetic\":true}".into(),
        code_version: env!("CARGO_PKG_VERSION").into(),
        grasp: None,
        shard_file: None,
        config_sha256: None,
    };
    let file = crate::dataset::generate::shard_file(name, label);
    dataset::write_shard(&out.join(&file), &meta, &records, None)?;
    Ok(ManifestShard {
        file,
        garment: name.to_string(),
        category: g.category.name().into(),
        label,
        views: records.len(),
        sha256: None,
        drape: None,
    })
}

/// The manifest of a synthetic dataset: a generation config that says what it holds (so that
/// training reads it as it reads a drape's), every shard's hash, complete.
fn write_manifest(
    out: &Path,
    cfg: &SyntheticConfig,
    intr: Intrinsics,
    shards: Vec<ManifestShard>,
) -> Result<()> {
    let gen_cfg = GenerateConfig {
        garments: cfg.garments.clone(),
        labels: Some(cfg.labels.clone()),
        views: cfg.views.clone(),
        sensor: if cfg.kinect { "kinect" } else { "ideal" }.into(),
        seed: cfg.seed,
        intrinsics: intr,
        ..Default::default()
    };
    let mut manifest = Manifest {
        format: dataset::MANIFEST_FORMAT,
        code_version: env!("CARGO_PKG_VERSION").into(),
        config: serde_json::to_value(&gen_cfg).unwrap(),
        shards,
        complete: true,
    };
    crate::dataset::integrity::record_hashes(out, &mut manifest)?;
    dataset::write_atomic(
        &out.join(dataset::MANIFEST),
        serde_json::to_string_pretty(&manifest).unwrap().as_bytes(),
    )?;
    Ok(())
}
