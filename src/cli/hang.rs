//! `drape hang` (formerly `drape drape`): one garment held at one grasp point label, draped to
//! rest, written as PLY, OBJ and statistics.

use super::{CliResult, bar, parse_size};
use cloth_sim::{Size, gripper::Gripper, sim};
use drape::generate::GenerateConfig;
use drape::{Error, dataset};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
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
    #[arg(long, value_parser = super::parse_f32, default_value_t = cloth_sim::garment::DEFAULT_EDGE_LENGTH)]
    edge_length: f32,
    /// Largest number of simulation steps before giving up on rest.
    #[arg(long)]
    max_steps: Option<usize>,
    /// Edge–edge contacts between every two edges: no layer crossings, at 2.3–3.3 times
    /// the drape's cost per step (default: only the garment's boundary edges).
    #[arg(long)]
    all_edge_pairs: bool,
    /// Tilt of the gripper's approach direction off the vertical, degrees (0–60).
    #[arg(long, value_parser = super::parse_f64, default_value_t = 0.0)]
    tilt: f64,
    /// Direction of the tilt's horizontal axis, degrees from the jaws' closing axis (0 leans
    /// the gripper in the garment's plane, 90 towards one of its layers).
    #[arg(long, value_parser = super::parse_f64, default_value_t = 0.0)]
    tilt_axis: f64,
}

pub fn run(a: Args) -> CliResult<()> {
    let label = a.label;
    let g = drape::generate::load_garment(
        &a.garment,
        &GenerateConfig {
            size: a.size,
            edge_length: a.edge_length,
            ..Default::default()
        },
        &Default::default(),
    )?;
    let name = g.name.clone();
    g.label(label)?;
    let mut cfg = sim::DrapeConfig {
        all_edge_pairs: a.all_edge_pairs,
        gripper_tilt_deg: a.tilt,
        gripper_tilt_axis_deg: a.tilt_axis,
        ..sim::DrapeConfig::default()
    };
    if let Some(m) = a.max_steps {
        cfg.max_steps = m;
    }
    let out = a.out;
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
    Ok(())
}
