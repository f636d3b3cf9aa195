//! The `drape` command line: garments, drape, generate, preview, demo.

use clap::{Parser, Subcommand};
use cloth_sim::{Size, garment, gripper::Gripper, sim};
use drape::generate::{GenerateConfig, Progress, ViewSpec, generate};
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
    /// Drape one garment from one grasp point label until it is at rest; write PLY, OBJ and statistics.
    Drape {
        /// A built-in garment (see `drape garments`).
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
    },
    /// Generate a dataset: every (garment, grasp point label) draped and photographed, one MCAP shard each.
    ///
    /// Resumable: finished shards are kept and skipped on a rerun; a changed configuration is
    /// refused unless --force. The same --seed gives identical files.
    Generate {
        /// Comma-separated garments.
        #[arg(long, default_value = "sweater,jeans,shorts", value_delimiter = ',')]
        garments: Vec<String>,
        /// Output dataset directory.
        #[arg(long)]
        out: PathBuf,
        /// Grasp point labels, e.g. `1,5,10-20` (default: all labels of each garment).
        #[arg(long, value_parser = parse_labels)]
        labels: Option<Vec<u32>>,
        /// `dome` (90 cameras, height groups 1–5) or `rotate:N` (fixed camera, N views per turn).
        #[arg(long, default_value = "dome")]
        views: String,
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
        /// Parallel shards (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Regenerate even if the directory holds a dataset of another configuration.
        #[arg(long)]
        force: bool,
        /// Renderer: auto, wgpu or reference.
        #[arg(long, default_value = "auto")]
        backend: String,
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
    /// The README's main job: a small real dataset of the built-in garments, with previews.
    Demo {
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Grasp point labels per garment.
        #[arg(long, default_value_t = 3)]
        labels: u32,
    },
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
        let num = |t: &str| t.trim().parse::<u32>().map_err(|_| format!("label {t:?} in {s:?} is not a number"));
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (num(a)?, num(b)?);
                if a > b {
                    return Err(format!("label range {part:?} is empty"));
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
            return Err(Error::Invalid { field: "backend", value: s.into(), message: "expected auto, wgpu or reference".into() });
        }
    };
    Ok(depth_render::RenderConfig { backend, ..Default::default() })
}

fn bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("{prefix:>10} [{bar:40}] {pos}/{len} {msg} ({elapsed}, eta {eta})")
            .unwrap()
            .progress_chars("=> "),
    );
    pb.set_prefix(what.to_string());
    pb
}

fn run_generate(out: &Path, cfg: &GenerateConfig, force: bool, jobs: usize, render: &depth_render::RenderConfig) -> Result<()> {
    let pb = bar(0, "shards");
    let t = Instant::now();
    let report = generate(out, cfg, force, jobs, render, &|p| match p {
        Progress::Planned { shards, skipped } => {
            pb.set_length(shards as u64);
            pb.set_position(skipped as u64);
            if skipped > 0 {
                pb.println(format!("resuming: {skipped} of {shards} shards already complete"));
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
    if !report.not_at_rest.is_empty() {
        println!("warning: {} drapes hit the step budget before rest: {}", report.not_at_rest.len(), report.not_at_rest.join(", "));
    }
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Garments { export, size, edge_length } => {
            println!("{:<10} {:<9} {:>6} {:>9} {:>9} {:>10}", "garment", "category", "labels", "vertices", "faces", "max dist");
            for (name, _) in garment::catalogue() {
                let g = garment::template(name, size, edge_length)?;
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
                    std::fs::create_dir_all(dir).map_err(|source| Error::Io { path: dir.clone(), source })?;
                    let (obj, labels) = garment::io::export(&g, dir)?;
                    println!("           → {} + {}", obj.display(), labels.display());
                }
            }
        }
        Cmd::Drape { garment: name, label, out, size, edge_length, max_steps } => {
            let g = garment::template(&name, size, edge_length)?;
            g.label(label)?;
            let mut cfg = sim::DrapeConfig::default();
            if let Some(m) = max_steps {
                cfg.max_steps = m;
            }
            std::fs::create_dir_all(&out).map_err(|source| Error::Io { path: out.clone(), source })?;
            let pb = bar(cfg.max_steps as u64, "drape");
            let t = Instant::now();
            let d = sim::drape_with_progress(&g, label, &Gripper::default_two_finger(), &cfg, |step, speed| {
                pb.set_position(step as u64);
                pb.set_message(format!("max speed {:.2} mm/s", speed * 1e3));
            })?;
            pb.finish_and_clear();
            let stem = out.join(format!("{name}_{label:03}"));
            d.write_ply(&stem.with_extension("ply"))?;
            d.write_obj(&stem.with_extension("obj"))?;
            let stats = serde_json::to_string_pretty(&d.stats).unwrap();
            dataset::write_atomic(&stem.with_extension("json"), stats.as_bytes())?;
            println!(
                "{name} #{label}: {} after {} steps ({:.2} s simulated, {:.2} s wall), max strain {:.2} %, mean {:.2} %",
                if d.stats.rest_reached { "at rest" } else { "NOT at rest (step budget)" },
                d.stats.steps,
                d.stats.simulated_seconds,
                t.elapsed().as_secs_f64(),
                d.stats.max_strain * 100.0,
                d.stats.mean_strain * 100.0
            );
            println!("wrote {}.{{ply,obj,json}}", stem.display());
        }
        Cmd::Generate { garments, out, labels, views, sensor, seed, perturb_material, size, jobs, force, backend: b } => {
            let cfg = GenerateConfig {
                garments,
                labels,
                size,
                views: views.parse::<ViewSpec>()?,
                sensor,
                seed,
                perturb_material,
                ..Default::default()
            };
            let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
            run_generate(&out, &cfg, force, jobs, &backend(&b)?)?;
        }
        Cmd::Preview { shard, out, tile } => {
            let s = dataset::read_shard(&shard)?;
            let out = out.unwrap_or_else(|| shard.with_extension("png"));
            preview::write_preview(&s, &out, tile)?;
            println!("wrote {} ({} views of {} #{})", out.display(), s.views.len(), s.meta.garment, s.meta.label);
        }
        Cmd::Demo { out, labels } => {
            let data = out.join("dataset");
            let cfg = GenerateConfig { labels: Some((1..=labels).collect()), seed: 1, ..Default::default() };
            let jobs = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
            run_generate(&data, &cfg, true, jobs, &backend("auto")?)?;
            let ds = dataset::Dataset::open(&data)?;
            for (entry, shard) in ds.manifest.shards.iter().zip(ds.shards()) {
                let shard = shard?;
                let png = out.join(entry.file.replace(".mcap", ".png"));
                preview::write_preview(&shard, &png, 128)?;
                println!("preview: {}", png.display());
            }
            println!("demo complete: dataset in {}, previews beside it", data.display());
        }
    }
    Ok(())
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("error: {e}");
        let mut src = std::error::Error::source(&e);
        while let Some(s) = src {
            eprintln!("  caused by: {s}");
            src = s.source();
        }
        std::process::exit(1);
    }
}
