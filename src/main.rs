//! The `drape` command line: garments, drape, generate, preview, train, eval, recognize, demo.

use clap::{Parser, Subcommand};
use cloth_sim::{Size, garment, gripper::Gripper, sim};
use drape::generate::{GenerateConfig, Progress, ViewSpec, generate};
use drape::pipeline::{self, Model, PipelineConfig};
use drape::{Error, Result, dataset, preview};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Parser)]
#[command(name = "drape", version, about = "Recognise a hanging garment's category and grasp point from depth images, learned from simulation", long_about = None)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// List the built-in garment templates (labels, sizes, mesh), or export them as OBJ + labels JSON.
    Garments {
        /// Write each template as NAME.obj + NAME.labels.json into this directory.
        #[arg(long)]
        export: Option<PathBuf>,
        /// Garment size (S, M or L).
        #[arg(long, default_value = "M", value_parser = parse_size)]
        size: Size,
        /// Target mesh edge length in metres.
        #[arg(long, default_value_t = 0.015)]
        edge_length: f32,
    },
    /// Hang one garment from one grasp point label until it is at rest (one drape); write PLY,
    /// OBJ and statistics. `drape drape` is the old name.
    #[command(alias = "drape")]
    Hang {
        /// A built-in garment (see `drape garments`), or a garment file `PATH.obj` with its
        /// labels in `PATH.labels.json` beside it.
        #[arg(long)]
        garment: String,
        /// The grasp point label to hold it by (1-based, as on the paper's label pads).
        #[arg(long)]
        label: u32,
        /// Output directory (created if needed).
        #[arg(long, default_value = "out/drape")]
        out: PathBuf,
        #[arg(long, default_value = "M", value_parser = parse_size)]
        size: Size,
        #[arg(long, default_value_t = 0.015)]
        edge_length: f32,
        /// Largest number of simulation steps before giving up on rest.
        #[arg(long)]
        max_steps: Option<usize>,
        /// Edge–edge contacts between every two edges: no layer crossings, at 2.3–3.3 times
        /// the drape's cost per step (default: only the garment's boundary edges).
        #[arg(long)]
        all_edge_pairs: bool,
    },
    /// Generate a dataset: every (garment, grasp point label) draped and photographed, one MCAP shard each.
    ///
    /// Resumable: finished shards are kept and skipped on a rerun; a changed configuration, or a
    /// dataset begun by a build whose drapes differ (another solver revision), is refused
    /// unless --force. The same --seed gives identical files.
    Generate {
        /// Comma-separated garments: built-in names, or garment files `PATH.obj` (labels in
        /// `PATH.labels.json` beside it, as `drape garments --export` writes them).
        #[arg(long, default_value = "sweater,jeans,shorts", value_delimiter = ',')]
        garments: Vec<String>,
        /// Output dataset directory.
        #[arg(long)]
        out: PathBuf,
        /// Grasp point labels, e.g. `1,5,10-20` (default: all labels of each garment).
        #[arg(long)]
        labels: Option<String>,
        /// `dome` (90 cameras, height groups 1–5), `rotate:N` (fixed camera, N views per turn)
        /// or `random:N` (N cameras at random distances, elevations, azimuths and rolls).
        #[arg(long, default_value = "dome")]
        views: String,
        /// `labels` (one grasp per grasp point label) or `random:N` (N grasps at random points
        /// anywhere on each garment, scored by the distance to the true grasp point).
        #[arg(long, default_value = "labels")]
        grasps: String,
        /// What varies from drape to drape: `none` (the paper: only the drape's seed), `train`
        /// (grasps within 3 cm of the label and on either layer, turned and curled starts, any
        /// yaw, proportions ±8 %, bending ×1/3–3) or `test` (wider: 5 cm, ±12 %, ×1/4–4, random
        /// capture start, Kinect noise ±30 %). Recorded in every shard's metadata.
        #[arg(long, default_value = "none")]
        vary: String,
        /// Drapes per grasp, each a different sample of the variation.
        #[arg(long)]
        drapes_per_label: Option<u32>,
        /// Sensor model: `ideal` or `kinect`.
        #[arg(long, default_value = "ideal")]
        sensor: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Perturb stiffness and density by up to ± this fraction per shard (e.g. 0.3).
        #[arg(long, default_value_t = 0.0)]
        perturb_material: f64,
        #[arg(long, default_value = "M", value_parser = parse_size)]
        size: Size,
        /// Mesh edge length of the drapes, metres (0.03 drapes about 4× faster than the default).
        #[arg(long, default_value_t = 0.015)]
        edge_length: f32,
        /// Parallel shards (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Regenerate even if the directory holds a dataset of another configuration or solver
        /// revision.
        #[arg(long)]
        force: bool,
        /// Renderer: auto, wgpu or reference.
        #[arg(long, default_value = "auto")]
        backend: String,
        /// Edge–edge contacts between every two edges: no layer crossings, at 2.3–3.3 times
        /// the drape's cost per step (default: only the garment's boundary edges).
        #[arg(long)]
        all_edge_pairs: bool,
    },
    /// Write a PNG contact sheet of a shard's views (depth colour-mapped, height groups labelled).
    Preview {
        shard: PathBuf,
        /// Output PNG (default: the shard's name with .png).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Tile width in pixels.
        #[arg(long, default_value_t = 160)]
        tile: u32,
    },
    /// Train the two-layer model on a dataset: dense SIFT, online codebook, sparse codes, pyramid pooling, SVMs.
    Train {
        /// Dataset directory (from `drape generate`).
        #[arg(long)]
        data: PathBuf,
        /// Model file to write.
        #[arg(long, default_value = "model.drape")]
        out: PathBuf,
        /// A JSON file with the pipeline configuration (fields not given keep their defaults).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Seed of descriptor sampling, dictionary learning and the SVMs.
        #[arg(long)]
        seed: Option<u64>,
        /// Codebook size k.
        #[arg(long)]
        codebook_size: Option<usize>,
        /// Lasso λ (½‖x − Dᵀw‖² + λ‖w‖₁).
        #[arg(long)]
        lambda: Option<f32>,
        /// Dense SIFT step, pixels of the resized crop.
        #[arg(long)]
        step: Option<usize>,
        /// Dense SIFT bin size, pixels.
        #[arg(long)]
        bin: Option<usize>,
        /// Longer side of the resized crop, pixels.
        #[arg(long)]
        crop_size: Option<usize>,
        /// Train on these height groups only, e.g. `2,3,4` (default: all).
        #[arg(long, value_delimiter = ',')]
        groups: Option<Vec<u8>>,
        /// Use the small, fast configuration (k = 64, 64-pixel crops).
        #[arg(long)]
        small: bool,
    },
    /// Choose the hyperparameters on a validation set: for each Lasso λ the codebook and
    /// features are computed once, then each metric-extent weight and vote threshold is
    /// scored by the fraction of validation grasps within 15 cm (mean over garments). Writes
    /// the winner as a `--config` file for `drape train` and a Markdown table of every
    /// candidate beside it. The test set takes no part.
    Select {
        /// Training dataset.
        #[arg(long)]
        data: PathBuf,
        /// Validation set(s), disjoint from the training and test sets (repeatable).
        #[arg(long, required = true)]
        validation: Vec<PathBuf>,
        /// Configuration file to write (the Markdown table goes beside it, `.md`).
        #[arg(long, default_value = "chosen.json")]
        out: PathBuf,
        /// Base configuration (JSON, as for `drape train --config`).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Start from the small test configuration.
        #[arg(long)]
        small: bool,
        /// Lasso λ values to try.
        #[arg(long, value_delimiter = ',', default_value = "0.15,0.3")]
        lambda: Vec<f32>,
        /// Metric-extent weights to try (0 = without the garment's metric size).
        #[arg(long, value_delimiter = ',', default_value = "0,1,3")]
        metric_weight: Vec<f32>,
        /// Vote thresholds to try.
        #[arg(long, value_delimiter = ',', default_value = "0.5,0.6,0.7")]
        vote_threshold: Vec<f64>,
    },
    /// Evaluate a model: Table I (leave-one-grasp-point-out rank), Table II (category accuracy, discard rate), Table III, Fig. 7, confusion matrices; one Markdown report.
    Eval {
        #[arg(long)]
        model: PathBuf,
        /// Simulated dataset for Table I (normally the training set).
        #[arg(long)]
        data: PathBuf,
        /// Separate test set for Tables II, III and Fig. 7 (default: --data, flagged in the
        /// report): a dataset from `drape generate`, or a directory with a `truth.json` and
        /// depth frames (see the README). Repeat to score several as one test set (e.g. the
        /// label grasps and the random-point grasps).
        #[arg(long)]
        test: Vec<PathBuf>,
        /// Score the model as trained only (Tables II, III, Fig. 7): no Table I and no
        /// classifiers retrained on subsets of the training views — the quick scoring of a
        /// validation set. --data is then not read.
        #[arg(long)]
        model_only: bool,
        /// Report directory.
        #[arg(long, default_value = "out/report")]
        out: PathBuf,
    },
    /// Recognise a hanging garment's category and grasp point from depth images.
    ///
    /// INPUT: a depth .npy (float32 metres or uint16 millimetres), a 16-bit PNG (millimetres),
    /// a directory of them (one grasp), or an MCAP file with a sensor_msgs/msg/Image depth topic
    /// (16UC1 or 32FC1). The garment is segmented as the nearest connected object.
    Recognize {
        #[arg(long)]
        model: PathBuf,
        input: PathBuf,
        /// Depth topic of an MCAP input.
        #[arg(long, default_value = dataset::TOPIC_DEPTH)]
        topic: String,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// The README's main job: generate a small real dataset and an unseen noisy test set, train, evaluate, write the report.
    Demo {
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Grasp point labels per garment, spread evenly over labels 1–25 (every paper garment
        /// has at least 25).
        #[arg(long, default_value_t = 6)]
        labels: u32,
        /// Mesh edge length of the drapes, metres (the garments' default is 0.015; 0.03 drapes
        /// 4× fewer vertices and keeps the demo within minutes on two cores).
        #[arg(long, default_value_t = 0.03)]
        edge_length: f32,
        /// Views per turn of the rotating test capture (Kinect model, perturbed material, another seed).
        #[arg(long, default_value_t = 30)]
        test_views: usize,
        /// Also write PNG contact sheets of the training shards.
        #[arg(long)]
        previews: bool,
        /// Use synthetic stand-in shapes instead of draped garments (seconds instead of about a
        /// minute on 2 cores; see `drape::pipeline::synthetic`): a 12-camera dome at 320 × 240.
        #[arg(long)]
        synthetic: bool,
    },
}

/// Errors of any stage, printed with their causes by `main`.
type CliResult<T> = std::result::Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn pipeline_err(e: pipeline::PipelineError) -> Box<dyn std::error::Error + Send + Sync> {
    match e {
        // The root package's own errors keep their type (and their causes).
        pipeline::PipelineError::Drape(e) => Box::new(e),
        e => Box::new(e),
    }
}

fn run_train(data: &Path, out: &Path, cfg: &PipelineConfig) -> CliResult<Model> {
    // Before training, not after it: an unwritable --out wasted the whole run.
    drape::config_check::output_file(out)?;
    let model = pipeline::train::train(data, cfg, true).map_err(pipeline_err)?;
    model.save(out).map_err(pipeline_err)?;
    let t = &model.training;
    println!(
        "{}: trained on {} views of {} shards ({} skipped) in {:.1} s (sample {:.1} s, codebook {:.1} s, features {:.1} s, SVMs {:.1} s)",
        out.display(),
        t.views,
        t.shards,
        t.views_skipped,
        t.seconds_total,
        t.seconds_sift_sample,
        t.seconds_codebook,
        t.seconds_features,
        t.seconds_svm
    );
    Ok(model)
}

fn run_eval(
    model_path: &Path,
    data: &Path,
    test: &[PathBuf],
    model_only: bool,
    out: &Path,
) -> CliResult<PathBuf> {
    let model = Model::load(model_path).map_err(pipeline_err)?;
    let t = Instant::now();
    let mut sets = Vec::new();
    for p in test {
        sets.push(if pipeline::external::is_external(p) {
            pipeline::external::external_features(p, &model).map_err(pipeline_err)?
        } else {
            pipeline::train::dataset_features(p, &model, true)
                .map_err(pipeline_err)?
                .1
        });
    }
    let test_names = if test.is_empty() {
        data.display().to_string()
    } else {
        test.iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join("`, `")
    };
    let ev = if model_only {
        if sets.is_empty() {
            return Err(Error::Invalid {
                field: "model-only",
                value: "set".into(),
                message: "needs at least one --test set".into(),
            }
            .into());
        }
        pipeline::eval::evaluate_model(&model, &pipeline::eval::concat(sets))
            .map_err(pipeline_err)?
    } else {
        let (_, train) =
            pipeline::train::dataset_features(data, &model, true).map_err(pipeline_err)?;
        let unseen = !sets.is_empty();
        let testf = if unseen {
            pipeline::eval::concat(sets)
        } else {
            train.clone()
        };
        pipeline::eval::evaluate(&model, &train, &testf, unseen, true).map_err(pipeline_err)?
    };
    let report =
        pipeline::report::write_report(out, &model, &ev, model_path, data, Path::new(&test_names))
            .map_err(pipeline_err)?;
    println!("evaluation in {:.1} s", t.elapsed().as_secs_f64());
    print!("{}", summary(&model, &ev));
    println!("report: {}", report.display());
    Ok(report)
}

fn summary(model: &Model, ev: &pipeline::eval::Evaluation) -> String {
    let mut s = String::new();
    for g in &model.garments {
        let best = ev
            .table1
            .iter()
            .filter(|c| c.garment == g.name)
            .min_by(|a, b| a.mean_rank.total_cmp(&b.mean_rank));
        if let Some(b) = best {
            s += &format!(
                "Table I  {:<8} best rank {:.2} ({})\n",
                g.name, b.mean_rank, b.group
            );
        }
    }
    for r in &ev.test {
        let pairs: Vec<_> = r
            .trials
            .iter()
            .map(|t| (t.true_category, t.category))
            .collect();
        let (a, d, _, _) = pipeline::eval::category_accuracy(&pairs);
        let dist: Vec<Option<f64>> = r.trials.iter().map(|t| t.score_cm()).collect();
        let w = pipeline::eval::cumulative_within(&dist, &[15.0])[0];
        s += &format!(
            "Table II {:<14} category accuracy {:.1} %, discarded {:.1} %, within 15 cm {:.1} %\n",
            r.group,
            100.0 * a,
            100.0 * d,
            100.0 * w
        );
    }
    s
}

fn parse_size(s: &str) -> std::result::Result<Size, String> {
    match s.to_ascii_uppercase().as_str() {
        "S" => Ok(Size::S),
        "M" => Ok(Size::M),
        "L" => Ok(Size::L),
        _ => Err(format!("size {s:?} is not S, M or L")),
    }
}

fn parse_labels(s: &str) -> std::result::Result<Vec<u32>, String> {
    let mut out = Vec::new();
    for part in s.split(',').filter(|p| !p.is_empty()) {
        let num = |t: &str| {
            t.trim()
                .parse::<u32>()
                .map_err(|_| format!("label {t:?} in {s:?} is not a number"))
        };
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (num(a)?, num(b)?);
                if a > b {
                    return Err(format!("label range {part:?} is empty"));
                }
                // Checked before the range is expanded: `1-4294967295` asked for 17 GB.
                if b > drape::limits::MAX_LABEL {
                    return Err(format!(
                        "label range {part:?} goes past the largest label, {}",
                        drape::limits::MAX_LABEL
                    ));
                }
                out.extend(a..=b);
            }
            None => out.push(num(part)?),
        }
    }
    Ok(out)
}

fn backend(s: &str) -> Result<depth_render::RenderConfig> {
    let backend = match s {
        "auto" => depth_render::Backend::Auto,
        "wgpu" => depth_render::Backend::Wgpu,
        "reference" => depth_render::Backend::Reference,
        _ => {
            return Err(Error::Invalid {
                field: "backend",
                value: s.into(),
                message: "expected auto, wgpu or reference".into(),
            });
        }
    };
    Ok(depth_render::RenderConfig {
        backend,
        ..Default::default()
    })
}

fn bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>10} [{bar:40}] {pos}/{len} {msg} ({elapsed}, eta {eta})",
        )
        .unwrap()
        .progress_chars("=> "),
    );
    pb.set_prefix(what.to_string());
    pb
}

fn run_generate(
    out: &Path,
    cfg: &GenerateConfig,
    force: bool,
    jobs: usize,
    render: &depth_render::RenderConfig,
) -> Result<()> {
    let pb = bar(0, "shards");
    let t = Instant::now();
    let report = generate(out, cfg, force, jobs, render, &|p| match p {
        Progress::Planned { shards, skipped } => {
            pb.set_length(shards as u64);
            pb.set_position(skipped as u64);
            if skipped > 0 {
                pb.println(format!(
                    "resuming: {skipped} of {shards} shards already complete"
                ));
            }
        }
        Progress::Stage { shard, stage } => pb.set_message(format!("{shard}: {stage}")),
        Progress::Done { .. } => pb.inc(1),
    })?;
    pb.finish_with_message("done");
    println!(
        "{}: {} shards written, {} already complete, in {:.1} s",
        out.display(),
        report.written,
        report.skipped,
        t.elapsed().as_secs_f64()
    );
    for (file, why) in &report.rewritten {
        println!("warning: rewrote {file}, which was damaged: {why}");
    }
    if !report.not_at_rest.is_empty() {
        println!(
            "warning: {} drapes hit the step budget before rest: {}",
            report.not_at_rest.len(),
            report.not_at_rest.join(", ")
        );
    }
    Ok(())
}

fn run(cli: Cli) -> CliResult<()> {
    match cli.cmd {
        Cmd::Garments {
            export,
            size,
            edge_length,
        } => {
            println!(
                "{:<10} {:<9} {:>6} {:>9} {:>9} {:>10}",
                "garment", "category", "labels", "vertices", "faces", "max dist"
            );
            for info in garment::catalogue() {
                let g = garment::template(info.name, size, edge_length)?;
                println!(
                    "{:<10} {:<9} {:>6} {:>9} {:>9} {:>7.1} cm",
                    g.name,
                    format!("{:?}", g.category).to_lowercase(),
                    g.labels.len(),
                    g.vertices.len(),
                    g.faces.len(),
                    g.max_label_distance_cm()
                );
                if let Some(dir) = &export {
                    std::fs::create_dir_all(dir).map_err(|source| Error::Io {
                        path: dir.clone(),
                        source,
                    })?;
                    let (obj, labels) = garment::io::export(&g, dir)?;
                    println!("           → {} + {}", obj.display(), labels.display());
                }
            }
        }
        Cmd::Hang {
            garment: name,
            label,
            out,
            size,
            edge_length,
            max_steps,
            all_edge_pairs,
        } => {
            let g = drape::generate::load_garment(
                &name,
                &GenerateConfig {
                    size,
                    edge_length,
                    ..Default::default()
                },
                &Default::default(),
            )?;
            let name = g.name.clone();
            g.label(label)?;
            let mut cfg = sim::DrapeConfig {
                all_edge_pairs,
                ..sim::DrapeConfig::default()
            };
            if let Some(m) = max_steps {
                cfg.max_steps = m;
            }
            std::fs::create_dir_all(&out).map_err(|source| Error::Io {
                path: out.clone(),
                source,
            })?;
            let pb = bar(cfg.max_steps as u64, "drape");
            let t = Instant::now();
            let d = sim::drape_with_progress(
                &g,
                label,
                &Gripper::default_two_finger(),
                &cfg,
                |s: &sim::StepInfo| {
                    pb.set_position(s.step as u64);
                    pb.set_message(format!("max speed {:.2} mm/s", s.max_speed * 1e3));
                },
            )?;
            pb.finish_and_clear();
            let stem = out.join(format!("{name}_{label:03}"));
            d.write_ply(&stem.with_extension("ply"))?;
            d.write_obj(&stem.with_extension("obj"))?;
            let stats = serde_json::to_string_pretty(&d.stats).unwrap();
            dataset::write_atomic(&stem.with_extension("json"), stats.as_bytes())?;
            println!(
                "{name} #{label}: {} after {} steps ({:.2} s simulated, {:.2} s wall), max strain {:.2} %, mean {:.2} %",
                if d.stats.rest_reached {
                    "at rest"
                } else {
                    "NOT at rest (step budget)"
                },
                d.stats.steps,
                d.stats.simulated_seconds,
                t.elapsed().as_secs_f64(),
                d.stats.max_strain * 100.0,
                d.stats.mean_strain * 100.0
            );
            println!("wrote {}.{{ply,obj,json}}", stem.display());
        }
        Cmd::Generate {
            garments,
            out,
            labels,
            views,
            grasps,
            vary,
            drapes_per_label,
            sensor,
            seed,
            perturb_material,
            size,
            edge_length,
            jobs,
            force,
            backend: b,
            all_edge_pairs,
        } => {
            let mut variation = drape::variation::Variation::preset(&vary)?;
            if let Some(n) = drapes_per_label {
                variation.drapes_per_label = n;
            }
            let labels = match labels {
                Some(l) => Some(parse_labels(&l).map_err(|m| Error::Invalid {
                    field: "labels",
                    value: l.clone(),
                    message: m,
                })?),
                None => None,
            };
            let cfg = GenerateConfig {
                garments,
                labels,
                size,
                edge_length,
                views: views.parse::<ViewSpec>()?,
                grasps: grasps.parse()?,
                variation,
                sensor,
                seed,
                perturb_material,
                drape: sim::DrapeConfig {
                    all_edge_pairs,
                    ..sim::DrapeConfig::default()
                },
                ..Default::default()
            };
            let jobs = jobs.unwrap_or_else(|| {
                std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1)
            });
            run_generate(&out, &cfg, force, jobs, &backend(&b)?)?;
        }
        Cmd::Preview { shard, out, tile } => {
            let s = dataset::read_shard(&shard)?;
            let out = out.unwrap_or_else(|| shard.with_extension("png"));
            preview::write_preview(&s, &out, tile)?;
            println!(
                "wrote {} ({} views of {} #{})",
                out.display(),
                s.views.len(),
                s.meta.garment,
                s.meta.label
            );
        }
        Cmd::Train {
            data,
            out,
            config,
            seed,
            codebook_size,
            lambda,
            step,
            bin,
            crop_size,
            groups,
            small,
        } => {
            let cfg = pipeline::train::TrainOptions {
                config,
                small,
                seed,
                codebook_size,
                lambda,
                step,
                bin,
                crop_size,
                groups,
            }
            .config()
            .map_err(pipeline_err)?;
            run_train(&data, &out, &cfg)?;
        }
        Cmd::Select {
            data,
            validation,
            out,
            config,
            small,
            lambda,
            metric_weight,
            vote_threshold,
        } => {
            let base = pipeline::train::TrainOptions {
                config,
                small,
                ..Default::default()
            }
            .config()
            .map_err(pipeline_err)?;
            let grid = pipeline::select::Grid {
                lambda,
                metric_weight,
                vote_threshold,
            };
            let t = Instant::now();
            let sel = pipeline::select::select(&data, &validation, &base, &grid, true)
                .map_err(pipeline_err)?;
            dataset::write_atomic(
                &out,
                serde_json::to_string_pretty(&sel.config)
                    .unwrap()
                    .as_bytes(),
            )?;
            let md = out.with_extension("md");
            dataset::write_atomic(
                &md,
                pipeline::select::markdown(&sel, &data, &validation).as_bytes(),
            )?;
            let b = &sel.candidates[sel.best];
            println!(
                "chosen in {:.1} s: λ = {}, metric weight {}, vote threshold {} (within 15 cm {:.1} %, accuracy {:.1} %, discarded {:.1} % on validation)",
                t.elapsed().as_secs_f64(),
                b.lambda,
                b.metric_weight,
                b.vote_threshold,
                100.0 * b.score,
                100.0 * b.accuracy,
                100.0 * b.discarded
            );
            println!("config: {} (table: {})", out.display(), md.display());
        }
        Cmd::Eval {
            model,
            data,
            test,
            model_only,
            out,
        } => {
            run_eval(&model, &data, &test, model_only, &out)?;
        }
        Cmd::Recognize {
            model,
            input,
            topic,
            json,
        } => {
            let m = Model::load(&model).map_err(pipeline_err)?;
            let frames = pipeline::input::read_input(&input, &topic).map_err(pipeline_err)?;
            let r = pipeline::recognize::Recognizer::new(&m).map_err(pipeline_err)?;
            let (rec, _) = r.recognize(&frames).map_err(pipeline_err)?;
            for s in &rec.skipped {
                eprintln!("warning: skipped {s}");
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&rec).unwrap());
            } else {
                println!("{}: {}", input.display(), rec.text());
            }
        }
        Cmd::Demo {
            out,
            labels,
            edge_length,
            test_views,
            previews,
            synthetic,
        } => {
            let t0 = Instant::now();
            let jobs = std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1);
            let data = out.join("dataset");
            let test = out.join("test");
            if synthetic {
                use pipeline::synthetic::{SyntheticConfig, write_dataset};
                let labels: Vec<u32> = (1..=labels).collect();
                println!(
                    "1/4 synthetic training set: 3 garments × {} labels × 12 dome views",
                    labels.len()
                );
                let base = SyntheticConfig {
                    labels,
                    width: 320,
                    ..Default::default()
                };
                write_dataset(
                    &data,
                    &SyntheticConfig {
                        seed: 1,
                        ..base.clone()
                    },
                )
                .map_err(pipeline_err)?;
                println!(
                    "2/4 synthetic unseen test set: seed 2, shape ± 10 %, Kinect noise, rotating capture of {test_views} views"
                );
                write_dataset(
                    &test,
                    &SyntheticConfig {
                        seed: 2,
                        perturb: 0.1,
                        kinect: true,
                        views: ViewSpec::Rotate(test_views),
                        ..base
                    },
                )
                .map_err(pipeline_err)?;
                println!("3/4 training");
                let model_path = out.join("model.drape");
                run_train(&data, &model_path, &PipelineConfig::default())?;
                println!("4/4 evaluation");
                let report = run_eval(
                    &model_path,
                    &data,
                    std::slice::from_ref(&test),
                    false,
                    &out.join("report"),
                )?;
                println!(
                    "demo complete in {:.1} s: report {}",
                    t0.elapsed().as_secs_f64(),
                    report.display()
                );
                return Ok(());
            }
            let picked = spread_labels(labels, 25);
            // Three disjoint sets, as the paper-scale experiment makes them: training drapes
            // varied as `--vary train` (seed 1), a validation set and a test set varied wider
            // (`--vary test`, seeds 2 and 3, Kinect noise, rotating and random-pose captures),
            // the test set with grasps at random points besides the labels.
            let cfg = GenerateConfig {
                labels: Some(picked.clone()),
                edge_length,
                seed: 1,
                sensor: "kinect".into(),
                variation: drape::variation::Variation::train(),
                ..Default::default()
            };
            println!(
                "1/5 training set: {} garments × labels {picked:?} × 90 dome views (Kinect sensor, {:.1} cm mesh, varied drapes)",
                cfg.garments.len(),
                edge_length * 100.0
            );
            // The demo's own datasets are regenerated when an older build made them (resuming
            // would be refused: their drapes differ).
            let stale = |dir: &Path| {
                let stale = drape::generate::made_by_another_build(dir);
                if stale {
                    println!(
                        "   ({} was made by another build: regenerating it)",
                        dir.display()
                    );
                }
                stale
            };
            run_generate(&data, &cfg, stale(&data), jobs, &backend("auto")?)?;
            let held_out = |seed: u64, views: ViewSpec, grasps| GenerateConfig {
                labels: Some(picked.clone()),
                edge_length,
                seed,
                sensor: "kinect".into(),
                views,
                grasps,
                variation: drape::variation::Variation::test(),
                ..Default::default()
            };
            let val = out.join("validation");
            println!(
                "2/5 validation set: seed 2, wider variation, Kinect noise (varied), rotating capture of {test_views} views"
            );
            run_generate(
                &val,
                &held_out(2, ViewSpec::Rotate(test_views), Default::default()),
                stale(&val),
                jobs,
                &backend("auto")?,
            )?;
            let test_random = out.join("test-random");
            println!(
                "3/5 test set: seed 3, {test_views} random camera poses; label grasps and 2 random-point grasps per garment"
            );
            run_generate(
                &test,
                &held_out(3, ViewSpec::Random(test_views), Default::default()),
                stale(&test),
                jobs,
                &backend("auto")?,
            )?;
            run_generate(
                &test_random,
                &held_out(
                    4,
                    ViewSpec::Random(test_views),
                    drape::variation::GraspSpec::Random(2),
                ),
                stale(&test_random),
                jobs,
                &backend("auto")?,
            )?;
            if previews {
                let ds = dataset::Dataset::open(&data)?;
                for (entry, shard) in ds.manifest.shards.iter().zip(ds.shards()) {
                    let png = out.join(entry.file.replace(".mcap", ".png"));
                    preview::write_preview(&shard?, &png, 128)?;
                }
            }
            println!("4/5 training, and scoring on the validation set");
            let model_path = out.join("model.drape");
            let pcfg = PipelineConfig::default();
            run_train(&data, &model_path, &pcfg)?;
            run_eval(
                &model_path,
                &data,
                std::slice::from_ref(&val),
                true,
                &out.join("validation-report"),
            )?;
            println!("5/5 evaluation on the test set");
            let report = run_eval(
                &model_path,
                &data,
                &[test.clone(), test_random.clone()],
                false,
                &out.join("report"),
            )?;
            println!(
                "demo complete in {:.1} s: report {}",
                t0.elapsed().as_secs_f64(),
                report.display()
            );
        }
    }
    Ok(())
}

/// `n` labels spread evenly over 1..=max (all of them when n ≥ max).
fn spread_labels(n: u32, max: u32) -> Vec<u32> {
    let n = n.clamp(1, max);
    if n == 1 {
        return vec![1];
    }
    (0..n)
        .map(|i| 1 + (i * (max - 1) + (n - 1) / 2) / (n - 1))
        .collect()
}

/// Mesa's software renderers (llvmpipe, lavapipe) print "XDG_RUNTIME_DIR is invalid or not set"
/// once per adapter probe when the variable is unset, as on a headless batch machine; with one
/// probe per worker thread that noise buried the progress output of `drape generate`. An unset
/// variable is pointed at a private (0700) directory under the temporary directory, the way a
/// desktop login would provide one; a set variable is left alone.
fn provide_runtime_dir() {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt};
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    let Ok(uid) = std::fs::metadata("/proc/self").map(|m| m.uid()) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("drape-runtime-{uid}"));
    let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
    // Only a directory this user owns and nobody else can enter qualifies (what Mesa checks).
    let ok = std::fs::symlink_metadata(&dir)
        .map(|m| m.is_dir() && m.uid() == uid && m.mode() & 0o077 == 0)
        .unwrap_or(false);
    if ok {
        // SAFETY: called first thing in `main`, before any thread exists.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}

fn main() {
    provide_runtime_dir();
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("error: {e}");
        let mut src = e.source();
        while let Some(s) = src {
            eprintln!("  caused by: {s}");
            src = s.source();
        }
        std::process::exit(1);
    }
}
