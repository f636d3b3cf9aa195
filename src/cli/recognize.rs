//! `drape recognize`: one grasp's frames → category, grasp point and where it is held.

use super::CliResult;
use drape::dataset;
use drape::pipeline::camera::{Calibration, parse_intrinsics, read_calibration};
use drape::pipeline::input::{
    DepthImage, FrameCamera, ReadOptions, read_input_with, read_npy_from,
};
use drape::pipeline::recognize::{Recognition, Recognizer};
use drape::pipeline::results::ResultsWriter;
use drape::pipeline::{self, Model};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The model file `drape train` wrote.
    #[arg(long)]
    model: PathBuf,
    /// A depth .npy / PNG16, a directory of them, or an MCAP recording.
    input: PathBuf,
    /// Depth image topic of an MCAP input (sensor_msgs/msg/Image, 16UC1 or 32FC1).
    #[arg(long, default_value = dataset::TOPIC_DEPTH)]
    topic: String,
    /// CameraInfo topic of an MCAP input (sensor_msgs/msg/CameraInfo); default: `camera_info`
    /// beside the image topic, used when present. A topic named here must be in the recording.
    #[arg(long, value_name = "TOPIC")]
    camera_info: Option<String>,
    /// The depth camera's intrinsics for every frame: `fx,fy,cx,cy` in pixels, or a file — a ROS
    /// camera_calibration YAML (image_width, image_height, camera_matrix) or a CameraInfo-like
    /// JSON (width, height, k). Overrides an MCAP recording's CameraInfo. Without any, a
    /// Kinect v1's are assumed (525 px at 640 px wide, scaled to the width) and the answer says
    /// so (`intrinsics_assumed`): the garment's metric size, one of the model's cues, is then
    /// off by the ratio of the true focal length to the assumed one.
    #[arg(long, value_name = "FX,FY,CX,CY|FILE")]
    intrinsics: Option<String>,
    /// Where the gripper holds the garment (its jaws' centre), camera frame (x right, y down,
    /// z forward), metres: the garment is then what hangs below it, and the gripper and arm
    /// above it are cut away.
    #[arg(long, value_name = "X,Y,Z")]
    gripper_xyz: Option<String>,
    /// The TF frame of the gripper's jaws in an MCAP recording with /tf (tf2_msgs/msg/TFMessage):
    /// its position in each image's frame, at the image's time, is --gripper-xyz for that
    /// frame (a moving gripper). The TF tree's root also gives gravity (its −z).
    #[arg(long, value_name = "FRAME")]
    gripper_frame: Option<String>,
    /// Without --gripper-xyz or --gripper-frame, look for where the garment is held in each
    /// frame — the topmost object that hangs, below the narrow reach of an arm and gripper —
    /// and segment it as if the gripper were there (else the nearest object is the garment,
    /// which in a cluttered scene is often something else). Measured on a cluttered lab: 25 of
    /// 48 frames within 5 % IoU of the clean mask, against 0 for the nearest object and 48
    /// with the gripper's position.
    #[arg(long)]
    hold_from_frame: bool,
    /// A TF frame (the robot's base) in which the answer's grasp point is also given
    /// (`grasp_in_camera.target_xyz`).
    #[arg(long, value_name = "FRAME")]
    target_frame: Option<String>,
    /// A regrasp target to locate in each answer: `label:N` (grasp point label N of the
    /// recognised garment) or `X,Y[,front|back]` (metres on its flat garment, the frame of
    /// `drape garments --export` at the model's size and edge length). The answer's `regrasp`
    /// gives its pixel, its camera-frame point (and in --target-frame) and whether the camera
    /// sees it: the hanging shape of a training drape held near the estimated grasp point,
    /// turned about the vertical to fit the frame. Give the gripper's position
    /// (--gripper-xyz, --gripper-frame) where you can: it pins the shape's hold; without it
    /// the shape's place is fitted too, less reliably (a garment seen edge-on).
    #[arg(long, value_name = "label:N|X,Y[,front|back]")]
    regrasp: Option<String>,
    /// Print JSON instead of text (with --each: one JSON object a line).
    #[arg(long)]
    json: bool,
    /// Write the answers as an MCAP file to open beside the recording in Foxglove:
    /// foxglove.SceneUpdate on /drape/scene (the grasp point in the camera frame),
    /// foxglove.ImageAnnotations on /drape/annotations (grasp point and the segmented outline
    /// on the depth image), geometry_msgs/msg/PointStamped on /drape/grasp_point (and the
    /// regrasp target's on /drape/regrasp_target) and the whole answer on /drape/recognition,
    /// each at the time stamp of the frame it is about.
    #[arg(long, value_name = "FILE.mcap")]
    out: Option<PathBuf>,
    /// Answer every frame on its own, as a robot loop does (a live camera, a recording of
    /// several grasps), instead of voting all frames of INPUT as one grasp. INPUT `-` reads a
    /// stream of .npy frames from standard input (each a complete .npy file, back to back) and
    /// answers each as it arrives.
    #[arg(long)]
    each: bool,
}

/// `--intrinsics`' value: four numbers, else a calibration file.
fn intrinsics(v: &str) -> CliResult<(Calibration, String)> {
    let p = Path::new(v);
    if p.is_file() {
        return Ok((read_calibration(p)?, p.display().to_string()));
    }
    if v.split(',').count() != 4 {
        return Err(format!(
            "--intrinsics {v:?}: neither a file nor four comma-separated numbers fx,fy,cx,cy"
        )
        .into());
    }
    let pinhole = parse_intrinsics(v)?;
    Ok((
        Calibration {
            pinhole,
            size: None,
        },
        "--intrinsics".into(),
    ))
}

/// `--gripper-xyz`' value.
pub fn parse_xyz(flag: &str, v: &str) -> CliResult<[f64; 3]> {
    let parts: Vec<&str> = v.split(',').map(str::trim).collect();
    let nums: Vec<f64> = parts
        .iter()
        .map(|s| s.parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{flag} {v:?}: not three comma-separated numbers x,y,z (metres)"))?;
    match nums[..] {
        [x, y, z] if nums.iter().all(|c| c.is_finite() && c.abs() <= 100.0) => Ok([x, y, z]),
        _ => Err(format!(
            "{flag} {v:?}: expected three finite numbers x,y,z within ±100 m, got {}",
            parts.len()
        )
        .into()),
    }
}

/// Prints one answer (and the note on assumed intrinsics, once).
fn report(a: &Args, label: &str, rec: &Recognition, noted: &mut bool) {
    for s in &rec.skipped {
        eprintln!("warning: skipped {s}");
    }
    if rec.intrinsics_assumed && !*noted {
        *noted = true;
        eprintln!(
            "note: no intrinsics for {} — {} (give --intrinsics, or a CameraInfo topic for MCAP)",
            a.input.display(),
            rec.intrinsics_source
        );
    }
    if a.json && a.each {
        println!("{}", serde_json::to_string(rec).unwrap());
    } else if a.json {
        println!("{}", serde_json::to_string_pretty(rec).unwrap());
    } else {
        println!("{label}: {}", rec.text());
    }
}

/// Recognises `frames` as one grasp, or each alone with `--each`, writing each answer.
fn answer(
    a: &Args,
    r: &Recognizer,
    frames: &[DepthImage],
    out: &mut Option<ResultsWriter>,
    index: &mut usize,
    noted: &mut bool,
) -> CliResult<()> {
    let groups: Vec<&[DepthImage]> = if a.each {
        frames.chunks(1).collect()
    } else {
        vec![frames]
    };
    let regrasp = a
        .regrasp
        .as_deref()
        .map(drape::pipeline::shape::TargetSpec::parse)
        .transpose()?;
    for g in groups {
        let (rec, _) = r.recognize_with(g, regrasp.as_ref())?;
        let label = if a.each {
            g[0].source.clone()
        } else {
            a.input.display().to_string()
        };
        report(a, &label, &rec, noted);
        if let Some(w) = out {
            // The frame the answer is about: the last one a garment was found in.
            let f = g.iter().rev().find(|f| r.mask(f).is_ok()).or(g.last());
            let mask = f.and_then(|f| r.mask(f).ok());
            w.write(&rec, f, mask.as_deref(), *index)?;
        }
        *index += 1;
    }
    Ok(())
}

/// Frames from standard input: complete .npy files back to back, each answered as it arrives.
fn stdin_stream(
    a: &Args,
    r: &Recognizer,
    gripper: Option<[f64; 3]>,
    cal: &Option<(Calibration, String)>,
    out: &mut Option<ResultsWriter>,
) -> CliResult<()> {
    let mut input = std::io::stdin().lock();
    let (mut index, mut noted) = (0usize, false);
    while let Some(mut f) = read_npy_from(&mut input, &format!("stdin[{index}]"))? {
        f.gripper = gripper;
        if let Some((c, src)) = cal {
            c.check_frame(src, &f.source, f.width, f.height)?;
            f.camera = Some(FrameCamera {
                pinhole: c.pinhole,
                source: src.clone(),
            });
        }
        answer(a, r, std::slice::from_ref(&f), out, &mut index, &mut noted)?;
    }
    Ok(())
}

pub fn run(a: Args) -> CliResult<()> {
    let m = Model::load(&a.model)?;
    let opts = ReadOptions {
        topic: a.topic.clone(),
        camera_info: a.camera_info.clone(),
        intrinsics: a.intrinsics.as_deref().map(intrinsics).transpose()?,
        gripper_frame: a.gripper_frame.clone(),
        target_frame: a.target_frame.clone(),
    };
    let gripper = a
        .gripper_xyz
        .as_deref()
        .map(|v| parse_xyz("--gripper-xyz", v))
        .transpose()?;
    let mut r = pipeline::recognize::Recognizer::new(&m)?;
    r.segment.hold_from_frame = a.hold_from_frame;
    let mut out = a.out.as_deref().map(ResultsWriter::create).transpose()?;
    if a.input.as_os_str() == "-" {
        if !a.each {
            return Err("INPUT - (a stream on standard input) needs --each".into());
        }
        stdin_stream(&a, &r, gripper, &opts.intrinsics, &mut out)?;
    } else {
        let mut frames = read_input_with(&a.input, &opts)?;
        for f in &mut frames {
            f.gripper = gripper.or(f.gripper);
        }
        let (mut index, mut noted) = (0usize, false);
        answer(&a, &r, &frames, &mut out, &mut index, &mut noted)?;
    }
    if let Some(w) = out {
        w.finish()?;
    }
    Ok(())
}
