//! The "no garment" answer: a model trained on real drapes answers no category, with the reason,
//! for a wall filling the frame, boxes seen face-on, an empty scene and a
//! garment merged with the wall behind it, while it still names a category for held-out drapes
//! of its garments (another seed, varied garments, the Kinect model, segmented without masks).

use depth_render::{
    Backend, DepthFrame, Intrinsics, Mesh, RenderConfig, Renderer, View, look_at,
    synthetic::{cuboid, plane},
};
use drape::dataset::Dataset;
use drape::generate::{GenerateConfig, ViewSpec, generate};
use drape::pipeline::input::DepthImage;
use drape::pipeline::range::STATS;
use drape::pipeline::recognize::{Recognition, Recognizer};
use drape::pipeline::train::{dataset_features, train};
use drape::pipeline::{Model, PipelineConfig};
use drape::progress::Progress;
use drape::variation::Variation;

/// Vertices and triangles.
type Arrays = cloth_sim::obj::Mesh;
use std::path::PathBuf;

const W: u32 = 320;
const H: u32 = 240;

fn intrinsics() -> Intrinsics {
    // A Kinect's 525 px focal length at 640 px, scaled: what recognition assumes for frames
    // without intrinsics.
    let f = 525.0 * W as f64 / 640.0;
    Intrinsics {
        width: W,
        height: H,
        fx: f,
        fy: f,
        cx: (W as f64 - 1.0) / 2.0,
        cy: (H as f64 - 1.0) / 2.0,
    }
}

fn config(seed: u64, views: ViewSpec, variation: Variation) -> GenerateConfig {
    GenerateConfig {
        labels: Some(vec![1, 8, 15]),
        edge_length: 0.04,
        views,
        sensor: "kinect".into(),
        seed,
        intrinsics: intrinsics(),
        variation,
        ..Default::default()
    }
}

fn render() -> RenderConfig {
    RenderConfig {
        backend: Backend::Reference,
        ..Default::default()
    }
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("drape-nogarment-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

fn image(f: &DepthFrame, source: &str) -> DepthImage {
    DepthImage {
        width: f.width,
        height: f.height,
        depth: f.depth.clone(),
        mask: None,
        source: source.into(),
        camera: None,
        stamp: None,
        gripper: None,
        tf: None,
    }
}

/// Frames of a scene of meshes seen by `n` cameras 1.5 m away, around it at ± 30°, with the
/// Kinect model.
fn scene(meshes: &[Arrays], n: usize, name: &str) -> Vec<DepthImage> {
    let renderer = Renderer::new(&render()).unwrap();
    let m: Vec<Mesh> = meshes
        .iter()
        .map(|(v, f)| Mesh {
            vertices: v,
            faces: f,
            is_object: true,
        })
        .collect();
    let views: Vec<View> = (0..n)
        .map(|i| {
            let a = (i as f64 / (n.max(2) - 1) as f64 - 0.5) * 60f64.to_radians();
            let eye = [1.5 * a.sin(), -1.5 * a.cos(), 1.0];
            View {
                world_from_camera: look_at(eye, [0.0, 0.0, 1.0]).unwrap(),
                height_group: 0,
                azimuth_deg: a.to_degrees(),
                elevation_deg: 0.0,
            }
        })
        .collect();
    let mut frames = renderer.render(&m, &views, &intrinsics()).unwrap();
    let kinect = config(0, ViewSpec::Dome, Variation::none())
        .sensor_model()
        .unwrap();
    frames
        .iter_mut()
        .enumerate()
        .map(|(i, f)| {
            kinect.apply(f, &intrinsics(), i as u64).unwrap();
            image(f, &format!("{name}[{i}]"))
        })
        .collect()
}

fn mesh(m: depth_render::synthetic::OwnedMesh) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    (m.vertices, m.faces)
}

/// A box rotated by `yaw` about the vertical and `pitch` about the camera's x axis.
fn turned_box(half: [f64; 3], yaw: f64, pitch: f64) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let (v, f) = mesh(cuboid([0.0, 0.0, 0.0], half));
    let (sy, cy, sp, cp) = (yaw.sin(), yaw.cos(), pitch.sin(), pitch.cos());
    let v = v
        .into_iter()
        .map(|p| {
            let [x, y, z] = p.map(|c| c as f64);
            let (x, y) = (cy * x - sy * y, sy * x + cy * y);
            let (y, z) = (cp * y - sp * z, sp * y + cp * z);
            [x as f32, (y + 0.1) as f32, (z + 1.0) as f32]
        })
        .collect();
    (v, f)
}

fn no_garment(r: &Recognition) -> bool {
    r.category.is_none()
        && r.reason
            .as_deref()
            .is_some_and(|s| s.starts_with("no garment"))
}

fn trained() -> (Model, PathBuf) {
    let train_dir = scratch("train");
    let cfg = config(
        21,
        ViewSpec::Rotate(16),
        Variation {
            drapes_per_label: 2,
            ..Variation::train()
        },
    );
    generate(&train_dir, &cfg, false, 2, &render(), Progress::NONE).unwrap();
    let model = train(&train_dir, &PipelineConfig::small(), Progress::NONE).unwrap();
    (model, train_dir)
}

#[test]
fn walls_boxes_and_empty_scenes_are_no_garment_and_held_out_drapes_are_garments() {
    let (model, train_dir) = trained();
    assert_eq!(model.range.bounds.len(), STATS.len());
    assert!(model.range.views >= 3 * 3 * 2 * 16 * 9 / 10);
    let r = Recognizer::new(&model).unwrap();

    // Held-out drapes: another seed, the test variation, a rotating capture at a random start.
    let test_dir = scratch("test");
    generate(
        &test_dir,
        &config(22, ViewSpec::Rotate(8), Variation::test()),
        false,
        2,
        &render(),
        Progress::NONE,
    )
    .unwrap();
    let ds = Dataset::open(&test_dir).unwrap();
    let mut rejected = Vec::new();
    let mut grasps = 0;
    for shard in ds.shards() {
        let shard = shard.unwrap();
        let frames: Vec<DepthImage> = shard
            .views
            .iter()
            .enumerate()
            .map(|(i, v)| DepthImage {
                width: v.intrinsics.width as usize,
                height: v.intrinsics.height as usize,
                depth: v.depth.clone(),
                mask: None,
                source: format!("{}/{}[{i}]", shard.meta.garment, shard.meta.label),
                camera: None,
                stamp: None,
                gripper: None,
                tf: None,
            })
            .collect();
        let (rec, _) = r.recognize(&frames).unwrap();
        grasps += 1;
        if no_garment(&rec) {
            rejected.push(rec.reason.unwrap());
        }
    }
    assert_eq!(grasps, 9);
    assert!(
        rejected.is_empty(),
        "held-out garments called no garment: {rejected:#?}"
    );
    // The evaluation's count of the same (from the renderer's masks, not segmentation).
    let (_, fs) = dataset_features(&test_dir, &model, Progress::NONE).unwrap();
    let sc = drape::pipeline::eval::screen(&model.range, &fs).unwrap();
    assert_eq!((sc.grasps, sc.no_garment, sc.views), (9, 0, fs.len()));

    // A wall filling the frame, 1.5 m away.
    let wall = mesh(plane(
        [-3.0, 0.0, -2.0],
        [6.0, 0.0, 0.0],
        [0.0, 0.0, 6.0],
        8,
    ));
    // Boxes face-on, of a garment's size and smaller, turned a little. (A garment-sized box
    // turned to show three faces is not told apart: its outline is as convex and compact as
    // the most compact views of the shorts, at the Kinect's ragged edges.)
    let cases: Vec<(&str, Vec<Arrays>)> = vec![
        ("wall", vec![wall.clone()]),
        ("box face-on", vec![turned_box([0.25, 0.2, 0.3], 0.0, 0.0)]),
        ("small box", vec![turned_box([0.1, 0.1, 0.12], 0.3, 0.2)]),
    ];
    for (name, meshes) in &cases {
        let (rec, _) = r.recognize(&scene(meshes, 5, name)).unwrap();
        assert!(no_garment(&rec), "{name}: {rec:?}");
        assert!(rec.label.is_none() && rec.garment.is_none(), "{name}");
    }
    // An empty scene: nothing nearer than a far wall at 6 m.
    let far = mesh(plane(
        [-9.0, 6.0, -5.0],
        [18.0, 0.0, 0.0],
        [0.0, 0.0, 12.0],
        4,
    ));
    let (rec, _) = r.recognize(&scene(&[far], 3, "empty")).unwrap();
    assert!(no_garment(&rec) && rec.frames_used == 0, "{rec:?}");
    // (The Kinect model returns nothing beyond its range: no valid depth at all.)
    assert!(rec.reason.unwrap().contains("no pixel has a valid depth"));

    // A garment pressed against a wall: a held-out view cut by a wall at the garment's median
    // depth (what lies behind it is hidden), the wall filling the rest of the frame, so that
    // segmentation finds one object.
    let shard = ds.shards().next().unwrap().unwrap();
    let frames: Vec<DepthImage> = shard
        .views
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let mut z: Vec<f32> = v
                .depth
                .iter()
                .zip(&v.mask)
                .filter(|(d, m)| **m != 0 && d.is_finite())
                .map(|(d, _)| *d)
                .collect();
            z.sort_by(f32::total_cmp);
            let wall = z[z.len() / 2];
            DepthImage {
                width: v.intrinsics.width as usize,
                height: v.intrinsics.height as usize,
                depth: v
                    .depth
                    .iter()
                    .zip(&v.mask)
                    .map(|(&d, &m)| {
                        if m != 0 && d.is_finite() {
                            d.min(wall)
                        } else {
                            wall
                        }
                    })
                    .collect(),
                mask: None,
                source: format!("against a wall[{i}]"),
                camera: None,
                stamp: None,
                gripper: None,
                tf: None,
            }
        })
        .collect();
    let (rec, _) = r.recognize(&frames).unwrap();
    assert!(no_garment(&rec), "{rec:?}");

    // The text says so too.
    assert!(rec.text().starts_with("no garment"), "{}", rec.text());
    for d in [train_dir, test_dir] {
        std::fs::remove_dir_all(d).ok();
    }
}
