//! Writes the benchmark scene (a 5,041-vertex folded cloth and the 90 dome cameras) to a
//! directory for `benches/open3d_compare.py`, and times this crate's backends on it.
//!
//! `cargo run --release -p depth_render --example bench_scene -- OUT_DIR [REPEATS [BACKEND]]`
//!
//! Files: `mesh.json` (counts), `vertices.f32` (n × 3 little-endian f32), `faces.u32`
//! (m × 3 little-endian u32), `cameras.json` (intrinsics and world_from_camera per view),
//! `depth_<backend>.f32` (the first 6 views, 6 × 480 × 640 f32, NaN = no return),
//! `timings.json` (seconds for 90 views, best of REPEATS, per backend: `render` with fresh
//! frames, and `render_into` reusing the same 90 frames).

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use depth_render::synthetic::{OwnedMesh, folded_cloth};
use depth_render::*;

type Res<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// The scene's files for the Open3D side: counts, vertices, faces, cameras.
fn write_scene(out: &Path, cloth: &OwnedMesh, intr: &Intrinsics, views: &[View]) -> Res<()> {
    std::fs::write(
        out.join("mesh.json"),
        format!(
            "{{\"vertices\": {}, \"faces\": {}}}",
            cloth.vertices.len(),
            cloth.faces.len()
        ),
    )?;
    std::fs::write(
        out.join("vertices.f32"),
        bytemuck::cast_slice(&cloth.vertices),
    )?;
    std::fs::write(out.join("faces.u32"), bytemuck::cast_slice(&cloth.faces))?;
    let cams = serde_json::json!({ "intrinsics": intr, "views": views });
    std::fs::write(out.join("cameras.json"), serde_json::to_string(&cams)?)?;
    Ok(())
}

/// The backends to time: the reference rasterizer, wgpu on Vulkan and on GL.
fn candidates() -> Vec<(String, RenderConfig)> {
    let mut candidates: Vec<(String, RenderConfig)> = vec![(
        "reference".into(),
        RenderConfig {
            backend: Backend::Reference,
            ..RenderConfig::default()
        },
    )];
    for (name, api) in [
        ("wgpu_vulkan", WgpuBackends::Vulkan),
        ("wgpu_gl", WgpuBackends::Gl),
    ] {
        candidates.push((
            name.into(),
            RenderConfig {
                backend: Backend::Wgpu,
                wgpu_backends: api,
                ..RenderConfig::default()
            },
        ));
    }
    candidates
}

/// One backend's frames (from a warm-up call) and its best times of `repeats` calls of
/// `render` (fresh frames) and `render_into` (the same frames reused); checks that both give
/// the same bits.
fn time_backend(
    name: &str,
    r: &Renderer,
    meshes: &[Mesh],
    views: &[View],
    intr: &Intrinsics,
    repeats: usize,
) -> Res<(Vec<DepthFrame>, f64, f64)> {
    let first = r.render(meshes, views, intr)?; // warm-up: buffers, pipeline, caches
    // `render`: fresh frames every call (as a one-off caller, or Open3D, gets them).
    let mut best = f64::INFINITY;
    for _ in 0..repeats {
        let t = Instant::now();
        let frames = r.render(meshes, views, intr)?;
        best = best.min(t.elapsed().as_secs_f64());
        std::hint::black_box(frames); // freed outside the timing, as on the Open3D side
    }
    // `render_into`: the same 90 frames reused call after call (dataset generation).
    let mut frames = first.clone();
    let mut best_into = f64::INFINITY;
    for _ in 0..repeats {
        let t = Instant::now();
        r.render_into(meshes, views, intr, &mut frames)?;
        best_into = best_into.min(t.elapsed().as_secs_f64());
        std::hint::black_box(&mut frames);
    }
    let same = frames.iter().zip(&first).all(|(a, b)| {
        a.mask == b.mask
            && a.depth
                .iter()
                .zip(&b.depth)
                .all(|(x, y)| x.to_bits() == y.to_bits())
    });
    assert!(same, "{name}: render_into differs from render");
    Ok((first, best, best_into))
}

/// The Kinect model on the same 90 frames (its cost adds to every dataset view), seconds.
fn time_kinect(first: &[DepthFrame], intr: &Intrinsics) -> Res<f64> {
    let kinect = SensorModel::Kinect(KinectConfig::default());
    let mut frames = first.to_vec();
    let t = Instant::now();
    for (k, f) in frames.iter_mut().enumerate() {
        kinect.apply(f, intr, k as u64)?;
    }
    Ok(t.elapsed().as_secs_f64())
}

fn main() -> Res<()> {
    let mut args = std::env::args().skip(1);
    let out = std::path::PathBuf::from(
        args.next()
            .ok_or("usage: bench_scene OUT_DIR [REPEATS [BACKEND]]")?,
    );
    let repeats: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(5);
    let only: Option<String> = args.next();
    std::fs::create_dir_all(&out)?;
    let cloth = folded_cloth(71, 0.6, 0.9);
    let intr = Intrinsics::default();
    let views = dome(&DomeConfig::default(), [0.0, 0.0, -0.45])?;
    write_scene(&out, &cloth, &intr, &views)?;

    let meshes = [cloth.as_mesh(true)];
    let mut timings = serde_json::Map::new();
    for (name, cfg) in candidates() {
        if only.as_ref().is_some_and(|o| !name.contains(o.as_str())) {
            continue;
        }
        let r = match Renderer::new(&cfg) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{name}: unavailable ({e})");
                continue;
            }
        };
        let (first, best, best_into) = time_backend(&name, &r, &meshes, &views, &intr, repeats)?;
        eprintln!(
            "{name} [{}]: 90 views in {best:.4} s (render), {best_into:.4} s (render_into)",
            r.description()
        );
        timings.insert(
            name.clone(),
            serde_json::json!({
                "seconds_90_views": best,
                "seconds_90_views_render_into": best_into,
                "device": r.description(),
            }),
        );
        if name == "reference" {
            let s = time_kinect(&first, &intr)?;
            eprintln!("kinect sensor model: 90 frames in {s:.4} s");
            timings.insert(
                "kinect_sensor_model".into(),
                serde_json::json!({ "seconds_90_frames": s }),
            );
        }
        let mut f = std::fs::File::create(out.join(format!("depth_{name}.f32")))?;
        for frame in &first[..6] {
            f.write_all(bytemuck::cast_slice(&frame.depth))?;
        }
    }
    std::fs::write(
        out.join("timings.json"),
        serde_json::to_string_pretty(&timings)?,
    )?;
    Ok(())
}
