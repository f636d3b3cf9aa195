//! The `drape` command line, one file per command: each holds its clap `Args` and its `run`.
//! Commands print progress and results; the work is the library's.

mod demo;
mod eval;
mod garments;
mod generate;
mod hang;
mod preview;
mod recognize;
mod select;
mod train;

use clap::{Parser, Subcommand};
use cloth_sim::Size;
use drape::progress::{Event, Progress};
use indicatif::{ProgressBar, ProgressStyle};
use std::sync::Mutex;

#[derive(Parser)]
#[command(name = "drape", version, about = "Recognise a hanging garment's category and grasp point from depth images, learned from simulation", long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// List the built-in garment templates (labels, sizes, mesh), or export them as OBJ + labels JSON.
    Garments(garments::Args),
    /// Hang one garment from one grasp point label until it is at rest (one drape); write PLY,
    /// OBJ and statistics. `drape drape` is the old name.
    #[command(alias = "drape")]
    Hang(hang::Args),
    /// Generate a dataset: every (garment, grasp point label) draped and photographed, one MCAP shard each.
    ///
    /// Resumable: finished shards are kept and skipped on a rerun; a changed configuration, or a
    /// dataset begun by a build whose drapes differ (another solver revision), is refused
    /// unless --force. The same --seed gives identical files.
    Generate(generate::Args),
    /// Write a PNG contact sheet of a shard's views (depth colour-mapped, height groups labelled).
    Preview(preview::Args),
    /// Train the two-layer model on a dataset: dense SIFT, online codebook, sparse codes, pyramid pooling, SVMs.
    Train(train::Args),
    /// Choose the hyperparameters on a validation set: for each Lasso λ the codebook and
    /// features are computed once, then each metric-extent weight, vote threshold, grasp
    /// estimate (label, continuous, point) and grasp-site spacing is scored by the fraction of
    /// validation grasps within 15 cm along the cloth (mean over garments). Writes the winner
    /// as a `--config` file for `drape train`, with the grasp point estimator's uncertainty
    /// radius calibrated on the same validation grasps (the split-conformal 90 % quantile of its errors), and a Markdown
    /// table of every candidate beside it. The test set takes no part.
    Select(select::Args),
    /// Evaluate a model: Table I (leave-one-grasp-point-out rank), Table II (category accuracy, discard rate), Table III, Fig. 7, confusion matrices; one Markdown report.
    Eval(eval::Args),
    /// Recognise a hanging garment's category and grasp point from depth images.
    ///
    /// INPUT: a depth .npy (float32 metres or uint16 millimetres), a 16-bit PNG (millimetres),
    /// a directory of them (one grasp), or an MCAP file with a sensor_msgs/msg/Image depth topic
    /// (16UC1 or 32FC1) and, beside it, the camera's sensor_msgs/msg/CameraInfo. The garment
    /// is segmented as what hangs below the gripper (--gripper-xyz), else as the nearest
    /// connected object, once floor and table planes are removed.
    ///
    /// The answer: the category, the paper's grasp point label (`flat_xyz`), Algorithm 1's
    /// mean of the labels it kept (`estimate_xyz`), and — for models trained with a grasp
    /// point estimator — `point`: a point of the whole garment with its vertex, layer, panel,
    /// uncertainty radius and alternatives. Every coordinate is in the model garment's flat
    /// frame: the mesh `drape garments --export DIR --size SIZE --edge-length EDGE` writes at
    /// the model's size and edge length (metres; x across from the centre line, y up from the
    /// hem, front layer at z > 0; `vertex` indexes that OBJ), folded into the quarter x ≥ 0 on
    /// the front layer — a grasp there and one at its mirror image look alike.
    /// `grasp_in_camera` is where the garment is held in the camera's optical frame (metres),
    /// with the input message's frame id and time stamp.
    Recognize(recognize::Args),
    /// The README's main job: generate a small real dataset and an unseen noisy test set, train, evaluate, write the report.
    Demo(demo::Args),
}

/// Errors of any stage, printed with their causes by `main`.
pub type CliResult<T> = std::result::Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// Runs the command.
pub fn run(cli: Cli) -> CliResult<()> {
    match cli.cmd {
        Cmd::Garments(a) => garments::run(a),
        Cmd::Hang(a) => hang::run(a),
        Cmd::Generate(a) => generate::run(a),
        Cmd::Preview(a) => preview::run(a),
        Cmd::Train(a) => train::run(a),
        Cmd::Select(a) => select::run(a),
        Cmd::Eval(a) => eval::run(a),
        Cmd::Recognize(a) => recognize::run(a),
        Cmd::Demo(a) => demo::run(a),
    }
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

/// Runs `f` with its progress drawn as bars on stderr, one per phase (a spinner for a phase
/// that is not counted); notes are printed on stdout.
fn with_bars<T>(f: impl FnOnce(Progress<'_>) -> T) -> T {
    let bars: Mutex<Vec<(&'static str, ProgressBar)>> = Mutex::new(Vec::new());
    let draw = |e: Event<'_>| {
        let mut bars = bars.lock().unwrap_or_else(|e| e.into_inner());
        match e {
            Event::Begin { phase, total } => {
                let pb = bar(total, phase);
                if total == 0 {
                    pb.enable_steady_tick(std::time::Duration::from_millis(200));
                }
                bars.push((phase, pb));
            }
            Event::Advance {
                phase,
                done,
                message,
            } => {
                if let Some((_, pb)) = bars.iter().rev().find(|(p, _)| *p == phase) {
                    pb.set_position(done);
                    if let Some(m) = message {
                        pb.set_message(m.to_string());
                    }
                }
            }
            // On stdout, with the bars (on stderr, when it is a terminal) out of the way.
            Event::Note(line) => match bars.last() {
                Some((_, pb)) => pb.suspend(|| println!("{line}")),
                None => println!("{line}"),
            },
            Event::End { phase } => {
                if let Some(i) = bars.iter().rposition(|(p, _)| *p == phase) {
                    bars.remove(i).1.finish_and_clear();
                }
            }
        }
    };
    f(Progress::new(&draw))
}

fn parse_size(s: &str) -> std::result::Result<Size, String> {
    Size::from_name(s).ok_or_else(|| format!("size {s:?} is not XS, S, M, L or XL"))
}

/// A finite number: `1e400` parses to infinity, which validation would then report as
/// `inf`, not as the value given.
fn parse_f64(s: &str) -> std::result::Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{s} is not a finite number"))
    }
}

/// A finite single-precision number: `1e300` would round to infinity.
fn parse_f32(s: &str) -> std::result::Result<f32, String> {
    let v = parse_f64(s)?;
    if v.abs() > f32::MAX as f64 {
        return Err(format!(
            "{s} is beyond the largest single-precision value, {:e}",
            f32::MAX
        ));
    }
    Ok(v as f32)
}

/// Grasp point labels, e.g. `1,5,10-20`.
#[derive(Clone, Debug)]
struct Labels(Vec<u32>);

fn parse_labels(s: &str) -> std::result::Result<Labels, String> {
    let mut out = Vec::new();
    for part in s.split(',') {
        // `1,,2` is a typo, not the list `1,2`.
        if part.trim().is_empty() {
            return Err(format!("an empty item in the label list {s:?}"));
        }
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
    Ok(Labels(out))
}
