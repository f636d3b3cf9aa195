//! The last two phases of a run: one planned shard made and written atomically (in any process
//! that sees the dataset directory), then the manifest written from every shard's outcome.

use super::*;

/// What making one shard gave: its file, whether its drape came to rest, and how it ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardOutcome {
    pub file: String,
    pub rest_reached: bool,
    /// `None` from a coordinator that did not pass it on: [`finish`] reads it from the shard.
    #[serde(default)]
    pub drape: Option<dataset::DrapeRecord>,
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
    let spec = cfg.garments.get(shard.id.garment).ok_or_else(|| {
        Error::invalid(
            "shard",
            format!("{shard:?}"),
            format!(
                "garment index out of range: the config has {} garments",
                cfg.garments.len()
            ),
        )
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
pub(super) fn write_planned(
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
        return Err(Error::invalid(
            "shard",
            shard.file.clone(),
            format!("this config names that shard {name}"),
        ));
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
    lock: &crate::dataset::lock::DatasetLock,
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
    crate::dataset::integrity::record_hashes(out, &mut manifest)?;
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
