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

use crate::dataset::{self, Manifest, ManifestShard, ShardMeta, ViewRecord};
use crate::error::{Error, IoContext, Result};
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
}

impl std::str::FromStr for ViewSpec {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let bad = |m: &str| Error::Invalid {
            field: "views",
            value: s.into(),
            message: m.into(),
        };
        match s {
            "dome" => Ok(ViewSpec::Dome),
            _ => match s.strip_prefix("rotate:") {
                Some(n) => match n.parse::<usize>() {
                    Ok(n) if n > 0 => Ok(ViewSpec::Rotate(n)),
                    _ => Err(bad("rotate:N needs N ≥ 1 views per turn")),
                },
                None => Err(bad("expected `dome` or `rotate:N`")),
            },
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
}

impl Default for GenerateConfig {
    fn default() -> Self {
        Self {
            garments: vec!["sweater".into(), "jeans".into(), "shorts".into()],
            labels: None,
            size: Size::M,
            edge_length: 0.015,
            views: ViewSpec::Dome,
            sensor: "ideal".into(),
            seed: 0,
            perturb_material: 0.0,
            drape: sim::DrapeConfig::default(),
            intrinsics: Intrinsics::default(),
            dome: depth_render::DomeConfig::default(),
            rotation: depth_render::RotationConfig::default(),
        }
    }
}

impl GenerateConfig {
    pub fn sensor_model(&self) -> Result<SensorModel> {
        match self.sensor.as_str() {
            "ideal" => Ok(SensorModel::Ideal),
            "kinect" => Ok(SensorModel::Kinect(Default::default())),
            s => Err(Error::Invalid {
                field: "sensor",
                value: s.into(),
                message: "expected `ideal` or `kinect`".into(),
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

/// Progress events, for a progress bar.
pub enum Progress<'a> {
    Planned { shards: usize, skipped: usize },
    Stage { shard: &'a str, stage: &'static str },
    Done { shard: &'a str },
}

/// A stable 64-bit hash (FNV-1a) for per-shard seeds; std's hasher is not stable across releases.
fn fnv(parts: &[&[u8]]) -> u64 {
    let mut h = 0xcbf29ce484222325u64;
    for p in parts {
        for &b in *p {
            h = (h ^ b as u64).wrapping_mul(0x100000001b3);
        }
        h = (h ^ 0xff).wrapping_mul(0x100000001b3);
    }
    h
}

pub fn shard_file(garment: &str, label: u32) -> String {
    format!("{garment}_{label:03}.mcap")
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

/// One shard: drape, render, sense. Returns the views, metadata and PLY bytes.
pub fn make_shard(
    garment: &Garment,
    label: u32,
    cfg: &GenerateConfig,
    gripper: &Gripper,
    renderer: &Renderer,
    mut stage: impl FnMut(&'static str),
) -> Result<(ShardMeta, Vec<ViewRecord>, Vec<u8>, bool)> {
    let g = perturbed(garment, cfg, label);
    stage("drape");
    let drape = sim::drape(&g, label, gripper, &cfg.drape)?;
    stage("render");
    // Aim the cameras at the middle of the hanging garment.
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for v in &drape.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k] as f64);
            hi[k] = hi[k].max(v[k] as f64);
        }
    }
    let target = [
        (lo[0] + hi[0]) / 2.0,
        (lo[1] + hi[1]) / 2.0,
        (lo[2] + hi[2]) / 2.0,
    ];
    let views: Vec<View> = match cfg.views {
        ViewSpec::Dome => depth_render::dome(&cfg.dome, target)?,
        ViewSpec::Rotate(n) => {
            // The garment turns about the vertical axis through the grasp point (the origin).
            let rc = depth_render::RotationConfig {
                views_per_turn: n as u32,
                ..cfg.rotation.clone()
            };
            depth_render::rotation_capture(&rc, [0.0, 0.0, target[2]])?
        }
    };
    let grip_meshes = gripper.visual_meshes_at(drape.yaw);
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
    let mut frames: Vec<DepthFrame> = renderer.render(&meshes, &views, &cfg.intrinsics)?;
    stage("sensor");
    let sensor = cfg.sensor_model()?;
    let base = fnv(&[
        b"sensor",
        &cfg.seed.to_le_bytes(),
        g.name.as_bytes(),
        &label.to_le_bytes(),
    ]);
    for (i, f) in frames.iter_mut().enumerate() {
        sensor.apply(f, &cfg.intrinsics, base.wrapping_add(i as u64))?;
    }
    let records = view_records(frames, &views, &cfg.intrinsics);
    let meta = ShardMeta {
        garment: g.name.clone(),
        category: serde_json::to_value(g.category)
            .unwrap()
            .as_str()
            .unwrap_or_default()
            .to_string(),
        label,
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

/// What a dataset records as the code that made it: the crate version and the drape's
/// [`sim::SOLVER_REVISION`], which changes with the drapes (the crate version need not).
pub fn code_version() -> String {
    format!(
        "{} (drape solver revision {})",
        env!("CARGO_PKG_VERSION"),
        sim::SOLVER_REVISION
    )
}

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

/// Generates (or resumes) the dataset in `out`.
pub fn generate(
    out: &Path,
    cfg: &GenerateConfig,
    force: bool,
    jobs: usize,
    render: &RenderConfig,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<GenerateReport> {
    cfg.sensor_model()?;
    crate::limits::check_generate(cfg)?;
    fs::create_dir_all(out).at(out)?;
    // Held until this function returns: one writer per dataset.
    let _lock = crate::lock::DatasetLock::acquire(out)?;
    let manifest_path = out.join(dataset::MANIFEST);
    let recorded = dataset::read_manifest(&manifest_path)
        .map(|m| crate::integrity::recorded_hashes(&m))
        .unwrap_or_default();
    let config_json = serde_json::to_value(cfg).expect("config serialises");
    let code = code_version();
    if manifest_path.exists() {
        let old = dataset::read_manifest(&manifest_path)?;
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
        .map(|name| cloth_sim::garment::template(name, cfg.size, cfg.edge_length))
        .collect::<Result<_, _>>()?;
    let mut plan: Vec<(&Garment, u32)> = Vec::new();
    for g in &garments {
        let labels: Vec<u32> = match &cfg.labels {
            Some(l) => l.clone(),
            None => g.labels.iter().map(|l| l.id).collect(),
        };
        for l in labels {
            g.label(l)?;
            plan.push((g, l));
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
    let mut todo = Vec::new();
    let mut skipped = 0;
    let mut rewritten = Vec::new();
    for &(g, l) in &plan {
        let file = shard_file(&g.name, l);
        let path = out.join(&file);
        if path.exists() && !force {
            // Every CRC, and the hash a complete manifest recorded: a damaged shard is redone.
            match crate::integrity::existing_shard(&path, recorded.get(&file).map(|s| s.as_str()))?
            {
                crate::integrity::ShardState::Intact => {
                    skipped += 1;
                    continue;
                }
                crate::integrity::ShardState::Damaged(why) => rewritten.push((file, why)),
            }
        }
        todo.push((g, l));
    }
    let mut manifest = Manifest {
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
    progress(Progress::Planned {
        shards: plan.len(),
        skipped,
    });

    let gripper = Gripper::default_two_finger();
    let renderer = Renderer::new(render)?;
    let not_at_rest = Mutex::new(Vec::new());
    // Longest first, then each worker takes the next shard as it frees up (greedy LPT): a
    // sweater drapes several times longer than a pair of shorts, and rayon's halving of the
    // list left one worker finishing sweaters alone at the end. The drape's cost grows with
    // the garment's vertex count.
    todo.sort_by_key(|&(g, _)| std::cmp::Reverse(g.vertices.len()));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Mutex<Option<Result<()>>>> = todo.iter().map(|_| Mutex::new(None)).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .expect("thread pool");
    pool.scope(|s| {
        for _ in 0..jobs.max(1) {
            s.spawn(|_| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(&(g, l)) = todo.get(k) else { break };
                    let run = || -> Result<()> {
                        let name = shard_file(&g.name, l);
                        let (meta, views, ply, rest) =
                            make_shard(g, l, cfg, &gripper, &renderer, |s| {
                                progress(Progress::Stage {
                                    shard: &name,
                                    stage: s,
                                })
                            })?;
                        progress(Progress::Stage {
                            shard: &name,
                            stage: "write",
                        });
                        dataset::write_shard(&out.join(&name), &meta, &views, Some(&ply))?;
                        if !rest {
                            not_at_rest.lock().unwrap().push(name.clone());
                        }
                        progress(Progress::Done { shard: &name });
                        Ok(())
                    };
                    *results[k].lock().unwrap() = Some(run());
                }
            });
        }
    });
    let results: Vec<Result<()>> = results
        .into_iter()
        .map(|r| r.into_inner().unwrap().expect("every shard was run"))
        .collect();
    let written = results.iter().filter(|r| r.is_ok()).count();
    if let Some(e) = results.into_iter().find_map(|r| r.err()) {
        return Err(e);
    }
    let n_views = match cfg.views {
        ViewSpec::Dome => cfg.dome.ring_cameras.iter().map(|&n| n as usize).sum(),
        ViewSpec::Rotate(n) => n * cfg.rotation.turns as usize,
    };
    manifest.shards = plan
        .iter()
        .map(|&(g, l)| ManifestShard {
            file: shard_file(&g.name, l),
            garment: g.name.clone(),
            category: serde_json::to_value(g.category)
                .unwrap()
                .as_str()
                .unwrap_or_default()
                .to_string(),
            label: l,
            views: n_views,
            sha256: None,
        })
        .collect();
    crate::integrity::record_hashes(out, &mut manifest)?;
    manifest.complete = true;
    dataset::write_atomic(
        &manifest_path,
        serde_json::to_string_pretty(&manifest).unwrap().as_bytes(),
    )?;
    let mut not_at_rest = not_at_rest.into_inner().unwrap();
    not_at_rest.sort();
    Ok(GenerateReport {
        written,
        skipped,
        not_at_rest,
        rewritten,
    })
}
