//! The live path's time per frame, by stage, on one core: every frame of a robot recording
//! (as `examples/robot_recording.rs` writes one) recognised on its own, the gripper's position
//! from TF, as `drape recognize --each --gripper-frame gripper` does after reading the file.
//!
//! `cargo run --release --example live_timing -- MODEL RECORDING.mcap [REPEATS]`

use drape::pipeline::Model;
use drape::pipeline::input::{ReadOptions, read_input_with};
use drape::pipeline::recognize::Recognizer;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [model, rec, ..] = &args[..] else {
        return Err("usage: live_timing MODEL RECORDING.mcap [REPEATS]".into());
    };
    let repeats: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(3);
    let m = Model::load(model.as_ref())?;
    let opts = ReadOptions {
        topic: "/camera/depth/image_rect_raw".into(),
        gripper_frame: Some("gripper".into()),
        ..Default::default()
    };
    let frames = read_input_with(rec.as_ref(), &opts)?;
    let r = Recognizer::new(&m)?;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let mut whole = Vec::new();
    let mut stages = [0.0f64; 5];
    pool.install(|| -> Result<(), drape::Error> {
        for _ in 0..repeats {
            for f in &frames {
                let s = Instant::now();
                let (_, t) = r.recognize(std::slice::from_ref(f))?;
                whole.push(s.elapsed().as_secs_f64());
                for (acc, d) in stages
                    .iter_mut()
                    .zip([t.segment, t.crop, t.sift, t.encode, t.pool])
                {
                    *acc += d.as_secs_f64();
                }
            }
        }
        Ok(())
    })?;
    whole.sort_by(f64::total_cmp);
    let n = whole.len() as f64;
    println!(
        "{} frames of {}×{}: median {:.1} ms per frame (segment {:.1}, crop {:.1}, sift {:.1}, encode {:.1}, pool {:.1} ms mean; the rest classification)",
        whole.len(),
        frames[0].width,
        frames[0].height,
        1e3 * whole[whole.len() / 2],
        1e3 * stages[0] / n,
        1e3 * stages[1] / n,
        1e3 * stages[2] / n,
        1e3 * stages[3] / n,
        1e3 * stages[4] / n
    );
    Ok(())
}
