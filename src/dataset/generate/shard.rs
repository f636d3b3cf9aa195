//! One shard, made: its identity and seeds, the garment instance it drapes (family point, cloth,
//! size), the drape to rest, the scene turned to the capture, every view rendered and sensed.

use super::*;
use crate::dataset::surface::Instance;
pub use crate::dataset::surface::is_garment_file;

/// A stable 64-bit hash (FNV-1a) for per-shard seeds; std's hasher is not stable across releases.
pub(super) fn fnv(parts: &[&[u8]]) -> u64 {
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
    /// The k-th grasp site of the garment (0-based, [`crate::dataset::surface::Surface::sites`]).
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

/// The garment a `--garments` entry names, at the config's size and mesh resolution
/// ([`Instance::garment`]).
pub fn load_garment(
    spec: &str,
    cfg: &GenerateConfig,
    proportions: &cloth_sim::garment::templates::Proportions,
) -> Result<Garment> {
    Instance {
        spec: spec.into(),
        size: cfg.size,
        edge_length: cfg.edge_length,
        proportions: *proportions,
    }
    .garment()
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
    let extent = crate::dataset::surface::Extent::of(&g)?;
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

/// One shard: the garment instance and grasp drawn for it (`draw_shard`), drape, render,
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
/// ([`crate::dataset::surface`]).
fn site_vertex(template: &Garment, g: &Garment, k: u32, cfg: &GenerateConfig) -> Result<u32> {
    let spacing = cfg
        .grasps
        .site_spacing_m()
        .unwrap_or(variation::DEFAULT_SITE_SPACING_M);
    let t = crate::dataset::surface::Surface::new(template)?;
    let sites = t.sites(spacing)?;
    let site = *sites.get(k as usize).ok_or_else(|| {
        Error::invalid(
            "grasp site",
            k,
            format!("below {} sites of {}", sites.len(), template.name),
        )
    })?;
    let s = crate::dataset::surface::Surface::new(g)?;
    Ok(s.nearest_vertex(t.extent.map_to(t.point(site), &s.extent)))
}
