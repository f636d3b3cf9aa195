//! The first phase of a run, under the dataset's lock: what the directory already holds (each
//! finished shard checked against the configuration and its recorded hash), what is left to
//! make, and the refusals of a dataset made by another configuration or another build.

use super::*;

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
    crate::dataset::integrity::sha256_hex(json.to_string().as_bytes())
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
pub fn prepare(
    lock: &crate::dataset::lock::DatasetLock,
    cfg: &GenerateConfig,
    force: bool,
) -> Result<Plan> {
    Ok(prepare_loaded(lock, cfg, force)?.0)
}

/// [`prepare`], with the config's garments it loaded (at the templates' proportions).
pub(super) fn prepare_loaded(
    lock: &crate::dataset::lock::DatasetLock,
    cfg: &GenerateConfig,
    force: bool,
) -> Result<(Plan, Vec<Garment>)> {
    cfg.validate()?;
    let out = lock.dir();
    let manifest_path = out.join(dataset::MANIFEST);
    let recorded = dataset::read_manifest(&manifest_path)
        .map(|m| crate::dataset::integrity::recorded_hashes(&m))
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
    if let Some(old) = old
        && !force
    {
        refuse_changed(&manifest_path, old, &config_json, &code)?;
    }
    let garments: Vec<Garment> = cfg
        .garments
        .iter()
        .map(|spec| load_garment(spec, cfg, &Default::default()))
        .collect::<Result<_, _>>()?;
    let shards = planned_shards(cfg, &garments)?;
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

/// The refusal to resume a dataset whose manifest `old` records another configuration or
/// another build than `config_json` and `code`.
fn refuse_changed(
    manifest_path: &Path,
    old: Manifest,
    config_json: &serde_json::Value,
    code: &str,
) -> Result<()> {
    // Another solver revision drapes differently: resuming would mix the two.
    let changed = if old.code_version != code {
        Some(("code_version".into(), old.code_version, code.to_string()))
    } else {
        first_difference(&old.config, config_json, "")
    };
    match changed {
        Some((field, old, new)) => Err(Error::ConfigChanged {
            path: manifest_path.into(),
            field,
            old,
            new,
        }),
        None => Ok(()),
    }
}

/// Every shard of the configuration, in the manifest's order: per garment, its grasps (labels,
/// random points or grasp sites) times the drapes per grasp.
fn planned_shards(cfg: &GenerateConfig, garments: &[Garment]) -> Result<Vec<PlannedShard>> {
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
            let n = crate::dataset::surface::Surface::new(g)?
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
    Ok(shards)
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
            match crate::dataset::integrity::existing_shard(
                &path,
                recorded.get(&shard.file).map(|s| s.as_str()),
                |meta| not_the_planned_shard(meta, shard, cfg, &digest),
            )? {
                crate::dataset::integrity::ShardState::Intact => {
                    skipped += 1;
                    continue;
                }
                crate::dataset::integrity::ShardState::Damaged(why) => {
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
