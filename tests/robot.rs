//! A robot's view of a hanging garment: another camera's intrinsics, a lab around the garment,
//! and the answer in the camera's frame.
//!
//! The scenes are real drapes (cloth_sim) held by the gripper, rendered by `depth_render`'s
//! reference rasterizer through a Kinect-like camera (640 × 480, 525 px) and a RealSense
//! D435-like one (848 × 480, 87° horizontal field of view), with the Kinect noise model. The
//! oracles are the renderer's own object mask (the clean mask), the drape's vertices projected
//! analytically, and the answers on the Kinect frames.

use cloth_sim::Gripper;
use depth_render::{
    Backend, DepthFrame, Intrinsics, KinectConfig, Mesh, RenderConfig, Renderer, SensorModel, View,
    look_at, synthetic::cuboid,
};
use drape::pipeline::camera::Pinhole;
use drape::pipeline::input::{DepthImage, FrameCamera};
use drape::pipeline::segment::{SceneHint, SegmentConfig, segment_scene};
use drape::pipeline::view;
use std::sync::OnceLock;

type Arrays = (Vec<[f32; 3]>, Vec<[u32; 3]>);

fn kinect() -> Intrinsics {
    Intrinsics::default()
}

/// 848 × 480 with an 87° horizontal field of view: fx = 424 / tan(43.5°).
fn realsense() -> Intrinsics {
    let f = 424.0 / 43.5f64.to_radians().tan();
    Intrinsics {
        width: 848,
        height: 480,
        fx: f,
        fy: f,
        cx: 423.5,
        cy: 239.5,
    }
}

/// A garment hanging at rest from a grasp point label, held at the origin, with its gripper.
struct Hanging {
    garment: Arrays,
    gripper: Vec<Arrays>,
    lowest_z: f32,
}

fn hanging(name: &str, label: u32) -> Hanging {
    let g = cloth_sim::garment::template(name, cloth_sim::Size::M, 0.04).unwrap();
    let gripper = Gripper::default_two_finger();
    let d = cloth_sim::drape(&g, label, &gripper, &cloth_sim::DrapeConfig::default()).unwrap();
    let meshes = gripper.visual_meshes_at(d.tool_pose());
    let lowest_z = d
        .vertices
        .iter()
        .map(|v| v[2])
        .fold(f32::INFINITY, f32::min);
    Hanging {
        garment: (d.vertices, d.faces),
        gripper: meshes,
        lowest_z,
    }
}

fn sweater() -> &'static Hanging {
    static H: OnceLock<Hanging> = OnceLock::new();
    H.get_or_init(|| hanging("sweater", 1))
}

fn jeans() -> &'static Hanging {
    static H: OnceLock<Hanging> = OnceLock::new();
    H.get_or_init(|| hanging("jeans", 9))
}

/// The meshes turned by `yaw` about the vertical through the grasp point.
fn turned(m: &Arrays, yaw: f64) -> Arrays {
    let (s, c) = yaw.sin_cos();
    let v =
        m.0.iter()
            .map(|p| {
                let (x, y) = (p[0] as f64, p[1] as f64);
                [(c * x - s * y) as f32, (s * x + c * y) as f32, p[2]]
            })
            .collect();
    (v, m.1.clone())
}

/// The fixed camera: `dist` m in front of the garment (−y), at height `z`, aimed at the
/// garment's middle.
fn camera_at(dist: f64, z: f64) -> View {
    View {
        world_from_camera: look_at([0.0, -dist, z], [0.0, 0.0, -0.6]).unwrap(),
        height_group: 0,
        azimuth_deg: 0.0,
        elevation_deg: 0.0,
    }
}

/// A level camera `dist` m in front of the garment.
fn camera(dist: f64) -> View {
    camera_at(dist, -0.6)
}

/// The camera-frame direction of world vector `d`.
fn dir_to_camera(v: &View, d: [f64; 3]) -> [f64; 3] {
    let (r, _) = v.world_from_camera;
    [0, 1, 2].map(|i| r[0][i] * d[0] + r[1][i] * d[1] + r[2][i] * d[2])
}

/// The camera-frame coordinates of world point `p`.
fn to_camera(v: &View, p: [f64; 3]) -> [f64; 3] {
    let (r, t) = v.world_from_camera;
    let d = [p[0] - t[0], p[1] - t[1], p[2] - t[2]];
    [0, 1, 2].map(|i| r[0][i] * d[0] + r[1][i] * d[1] + r[2][i] * d[2])
}

/// The lab around the garment: an arm carrying the gripper from above, a table under the
/// garment, the floor, a wall behind and a person-sized box beside it, nearer the camera.
fn lab(lowest_z: f32) -> Vec<Arrays> {
    let m = |o: depth_render::synthetic::OwnedMesh| (o.vertices, o.faces);
    // The arm above the gripper, then the room with the table 12 cm below the hem.
    let mut scene = vec![m(cuboid([0.0, 0.0, 0.36], [0.035, 0.035, 0.3]))];
    scene.extend(
        depth_render::synthetic::lab(lowest_z as f64 - 0.12)
            .into_iter()
            .map(m),
    );
    scene
}

/// Renders the meshes (garment first, the only object when `garment` is set) through `intr`,
/// with the Kinect noise model seeded `seed`.
fn render(
    garment: Option<&Arrays>,
    others: &[Arrays],
    v: &View,
    intr: &Intrinsics,
    seed: u64,
) -> DepthFrame {
    let renderer = Renderer::new(&RenderConfig {
        backend: Backend::Reference,
        ..Default::default()
    })
    .unwrap();
    let mut meshes: Vec<Mesh> = Vec::new();
    if let Some((vs, fs)) = garment {
        meshes.push(Mesh {
            vertices: vs,
            faces: fs,
            is_object: true,
        });
    }
    for (vs, fs) in others {
        meshes.push(Mesh {
            vertices: vs,
            faces: fs,
            is_object: false,
        });
    }
    let mut f = renderer.render(&meshes, &[*v], intr).unwrap().remove(0);
    if seed > 0 {
        SensorModel::Kinect(KinectConfig::default())
            .apply(&mut f, intr, seed)
            .unwrap();
    }
    f
}

fn image(f: &DepthFrame, intr: &Intrinsics, source: &str) -> DepthImage {
    let mut d = DepthImage::new(f.width, f.height, f.depth.clone(), source);
    d.camera = Some(FrameCamera {
        pinhole: Pinhole::from(intr),
        source: "test camera".into(),
    });
    d
}

fn iou(a: &[u8], b: &[u8]) -> f64 {
    let (mut i, mut u) = (0usize, 0usize);
    for (x, y) in a.iter().zip(b) {
        i += (*x != 0 && *y != 0) as usize;
        u += (*x != 0 || *y != 0) as usize;
    }
    if u == 0 { 1.0 } else { i as f64 / u as f64 }
}

/// The renderer's garment mask where the sensor returned a depth: what a perfect segmentation
/// of the frame finds.
fn clean_mask(f: &DepthFrame) -> Vec<u8> {
    f.mask
        .iter()
        .zip(&f.depth)
        .map(|(&m, d)| if m != 0 && d.is_finite() { 255 } else { 0 })
        .collect()
}

/// Metric extent (height, width, √area, metres) of a frame's garment, by the path recognition
/// takes: its mask cropped and resized, the extent brought to the frame's focal length.
fn metric_extent(f: &DepthFrame, cam: &Pinhole) -> [f32; 3] {
    let mut c = view::crop_and_resize(f.width, f.height, &f.depth, &f.mask, 8, 96).unwrap();
    let focal = c.to_one_focal(cam);
    c.metric_extent(focal)
}

#[test]
fn the_same_drape_through_two_cameras_has_the_same_metric_extent() {
    let h = sweater();
    // Far enough for the whole garment to be in both fields of view.
    let v = camera(2.2);
    let (k, r) = (kinect(), realsense());
    let mut worst = 0.0f32;
    for yaw in [0.0f64, 50.0, 100.0, 150.0] {
        let g = turned(&h.garment, yaw.to_radians());
        let fk = render(Some(&g), &h.gripper, &v, &k, 0);
        let fr = render(Some(&g), &h.gripper, &v, &r, 0);
        let ek = metric_extent(&fk, &Pinhole::from(&k));
        let er = metric_extent(&fr, &Pinhole::from(&r));
        // The assumed intrinsics of a frame that comes without: a Kinect's, scaled to 848 px.
        let ea = metric_extent(&fr, &Pinhole::assumed(848, 480));
        for i in 0..3 {
            let rel = (er[i] / ek[i] - 1.0).abs();
            worst = worst.max(rel);
            assert!(
                rel < 0.02,
                "yaw {yaw}: extent {i} {} (RealSense) vs {} (Kinect)",
                er[i],
                ek[i]
            );
            // Without them the garment comes out at fx / 695.6 px of its size: the cue this
            // test exists for.
            let assumed = ea[i] / ek[i];
            assert!(
                (assumed - (r.fx / 695.625) as f32).abs() < 0.03,
                "yaw {yaw}: {assumed}"
            );
        }
    }
    eprintln!(
        "metric extent, RealSense-like vs Kinect-like: largest difference {:.2} %",
        100.0 * worst
    );
}

/// Segments every frame of a garment turned through a full circle in the lab; returns the IoU
/// with the clean mask of each, with and without the gripper's position.
/// Per frame, the IoU with the clean mask: with the gripper's position, without it (the
/// nearest object), and without it with the hold found in the frame.
fn lab_frames(h: &Hanging, frames: usize, seed: u64) -> Vec<(f64, f64, f64)> {
    // A robot's head camera, looking down at the garment (about 10°).
    let v = camera_at(2.2, -0.2);
    let intr = realsense();
    let cam = Pinhole::from(&intr);
    let clutter = lab(h.lowest_z);
    let gripper = to_camera(&v, [0.0, 0.0, 0.0]);
    // Gravity, as the robot's TF tree gives it.
    let down = Some(dir_to_camera(&v, [0.0, 0.0, -1.0]));
    let cfg = SegmentConfig::default();
    (0..frames)
        .map(|i| {
            let yaw = (i as f64 * 360.0 / frames as f64).to_radians();
            let g = turned(&h.garment, yaw);
            let grip: Vec<Arrays> = h.gripper.iter().map(|m| turned(m, yaw)).collect();
            let others: Vec<Arrays> = grip.iter().chain(&clutter).cloned().collect();
            let f = render(Some(&g), &others, &v, &intr, seed + i as u64);
            let clean = clean_mask(&f);
            let held = SceneHint {
                gripper: Some(gripper),
                down,
            };
            let q = segment_scene(f.width, f.height, &f.depth, &cam, &held, &cfg)
                .map_or(0.0, |m| iou(&m, &clean));
            let free = SceneHint {
                gripper: None,
                down,
            };
            let q0 = segment_scene(f.width, f.height, &f.depth, &cam, &free, &cfg)
                .map_or(0.0, |m| iou(&m, &clean));
            let found = SegmentConfig {
                hold_from_frame: true,
                ..cfg.clone()
            };
            let qf = segment_scene(f.width, f.height, &f.depth, &cam, &free, &found)
                .map_or(0.0, |m| iou(&m, &clean));
            (q, q0, qf)
        })
        .collect()
}

#[test]
fn a_cluttered_lab_is_segmented_like_the_clean_garment() {
    let mut all = Vec::new();
    for (name, h) in [("sweater", sweater()), ("jeans", jeans())] {
        let q = lab_frames(h, 24, 100);
        let within = |k: fn(&(f64, f64, f64)) -> f64| q.iter().filter(|x| k(x) >= 0.95).count();
        let (good, good0, goodf) = (within(|x| x.0), within(|x| x.1), within(|x| x.2));
        let worst = q.iter().map(|x| x.0).fold(1.0, f64::min);
        eprintln!(
            "segmentation ({name}): {good} of {} cluttered frames within 5 % IoU of the clean mask with the gripper's position (worst {worst:.3}); without it {good0} (the nearest object), {goodf} (the hold found in the frame)",
            q.len()
        );
        all.extend(q);
    }
    let within = |k: fn(&(f64, f64, f64)) -> f64| all.iter().filter(|x| k(x) >= 0.95).count();
    let (good, good0, goodf) = (within(|x| x.0), within(|x| x.1), within(|x| x.2));
    assert!(
        good * 100 >= 95 * all.len(),
        "{good} of {} frames",
        all.len()
    );
    // Without the gripper's position the nearest object is often the box beside the garment:
    // the scene tells the two rules apart. The hold found in the frame (the topmost object that
    // hangs, below the arm) gets about half of them.
    assert!(
        good0 < good && goodf > good0 && goodf * 3 >= all.len(),
        "{good0} (nearest), {goodf} (hold found) of {} frames without the gripper",
        all.len()
    );

    // The same lab with the gripper holding nothing.
    let h = sweater();
    let v = camera_at(2.2, -0.2);
    let intr = realsense();
    let clutter = lab(h.lowest_z);
    let hint = SceneHint {
        gripper: Some(to_camera(&v, [0.0, 0.0, 0.0])),
        down: Some(dir_to_camera(&v, [0.0, 0.0, -1.0])),
    };
    for i in 0..6u64 {
        let grip: Vec<Arrays> = h.gripper.iter().map(|m| turned(m, i as f64)).collect();
        let others: Vec<Arrays> = grip.iter().chain(&clutter).cloned().collect();
        let f = render(None, &others, &v, &intr, 200 + i);
        let why = segment_scene(
            f.width,
            f.height,
            &f.depth,
            &Pinhole::from(&intr),
            &hint,
            &SegmentConfig::default(),
        )
        .unwrap_err();
        assert!(why.contains("nothing hangs from the gripper"), "{why}");
    }
}

#[test]
fn the_grasp_point_is_located_in_the_camera_frame() {
    let v = camera(1.5);
    let intr = realsense();
    let mut worst = 0.0f64;
    for (i, (h, yaw)) in [sweater(), jeans()]
        .into_iter()
        .flat_map(|h| (0..6).map(move |k| (h, k as f64 * 60.0)))
        .enumerate()
    {
        let g = turned(&h.garment, yaw.to_radians());
        let grip: Vec<Arrays> = h
            .gripper
            .iter()
            .map(|m| turned(m, yaw.to_radians()))
            .collect();
        let f = render(Some(&g), &grip, &v, &intr, 300 + i as u64);
        let img = image(&f, &intr, "view");
        let m = segment_scene(
            f.width,
            f.height,
            &f.depth,
            &Pinhole::from(&intr),
            &SceneHint::default(),
            &SegmentConfig::default(),
        )
        .unwrap();
        let at = drape::pipeline::locate::grasp_point(&img, &m).unwrap();
        // The truth: the hold at the world origin, in the camera frame.
        let truth = to_camera(&v, [0.0, 0.0, 0.0]);
        let err = (0..3)
            .map(|k| (at.camera_xyz[k] - truth[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        worst = worst.max(err);
        // The top of the segmented object is the top of the gripper holding the garment, which
        // is in view: at most its height (14 cm) above the hold, never below it.
        assert!(
            err < 0.15,
            "frame {i}: {:?} vs {truth:?} ({err:.3} m)",
            at.camera_xyz
        );
        assert!(
            at.camera_xyz[1] <= truth[1] + 0.02,
            "frame {i}: below the hold"
        );
        // With the gripper's position known (the robot's TF tree), the answer is the hold.
        let mut held = img.clone();
        held.gripper = Some(truth);
        let at_held = drape::pipeline::locate::grasp_point(&held, &m).unwrap();
        assert_eq!(at_held.camera_xyz, truth);
        // Its pixel is its projection, analytically.
        let p = Pinhole::from(&intr);
        let uv = [
            p.fx * at.camera_xyz[0] / at.camera_xyz[2] + p.cx,
            p.fy * at.camera_xyz[1] / at.camera_xyz[2] + p.cy,
        ];
        assert!((uv[0] - at.pixel[0]).abs() < 1e-9 && (uv[1] - at.pixel[1]).abs() < 1e-9);
    }
    eprintln!(
        "grasp point without the gripper's position: worst error {:.1} cm (the gripper's top)",
        100.0 * worst
    );
}

/// A model trained on Kinect-like views (320 × 240, the Kinect's focal length scaled), and
/// the frames of one held-out grasp set per camera: the same drapes (one seed), rendered by
/// each camera with the Kinect noise model.
mod accuracy {
    use super::*;
    use drape::dataset::Dataset;
    use drape::generate::{GenerateConfig, ViewSpec, generate};
    use drape::pipeline::recognize::Recognizer;
    use drape::pipeline::train::train;
    use drape::pipeline::{Model, PipelineConfig};
    use drape::progress::Progress;
    use drape::variation::Variation;
    use std::path::PathBuf;

    fn small_kinect() -> Intrinsics {
        let f = 525.0 * 320.0 / 640.0;
        Intrinsics {
            width: 320,
            height: 240,
            fx: f,
            fy: f,
            cx: 159.5,
            cy: 119.5,
        }
    }

    fn config(
        seed: u64,
        views: ViewSpec,
        variation: Variation,
        intr: Intrinsics,
    ) -> GenerateConfig {
        GenerateConfig {
            labels: Some(vec![1, 8, 15]),
            edge_length: 0.04,
            views,
            sensor: "kinect".into(),
            seed,
            intrinsics: intr,
            variation,
            ..Default::default()
        }
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("drape-robot-{name}-{}", std::process::id()));
        std::fs::remove_dir_all(&d).ok();
        d
    }

    fn render_cfg() -> RenderConfig {
        RenderConfig {
            backend: Backend::Reference,
            ..Default::default()
        }
    }

    fn model() -> &'static Model {
        static MODEL: OnceLock<Model> = OnceLock::new();
        MODEL.get_or_init(trained)
    }

    fn trained() -> Model {
        let dir = scratch("train");
        let cfg = config(
            21,
            ViewSpec::Rotate(16),
            Variation {
                drapes_per_label: 2,
                ..Variation::train()
            },
            small_kinect(),
        );
        generate(&dir, &cfg, false, 2, &render_cfg(), Progress::NONE).unwrap();
        let m = train(&dir, &PipelineConfig::small(), Progress::NONE).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        m
    }

    /// The held-out grasps (seed 22: other cuts and cloths, 8 rotating views) rendered
    /// through `intr`, in scratch directory `name`.
    fn held_out(name: &str, intr: Intrinsics) -> (PathBuf, Dataset) {
        let dir = scratch(name);
        generate(
            &dir,
            &config(22, ViewSpec::Rotate(8), Variation::test(), intr),
            false,
            2,
            &render_cfg(),
            Progress::NONE,
        )
        .unwrap();
        let ds = Dataset::open(&dir).unwrap();
        (dir, ds)
    }

    /// A shard's view as a frame (with the camera's intrinsics when `given`).
    fn shard_frame(v: &drape::dataset::ViewRecord, source: &str, given: bool) -> DepthImage {
        let mut d = DepthImage::new(
            v.intrinsics.width as usize,
            v.intrinsics.height as usize,
            v.depth.clone(),
            source,
        );
        if given {
            d.camera = Some(FrameCamera {
                pinhole: Pinhole::from(&v.intrinsics),
                source: "shard".into(),
            });
        }
        d
    }

    /// Each held-out grasp's frames (with the camera's intrinsics when `given`) and category.
    fn grasps(intr: Intrinsics, given: bool) -> Vec<(Vec<DepthImage>, String)> {
        let (dir, ds) = held_out(&format!("test-{}", intr.width), intr);
        let out = ds
            .shards()
            .map(|s| {
                let s = s.unwrap();
                let frames = s
                    .views
                    .iter()
                    .enumerate()
                    .map(|(i, v)| shard_frame(v, &format!("{}[{i}]", s.meta.garment), given))
                    .collect();
                (frames, s.meta.category.clone())
            })
            .collect();
        std::fs::remove_dir_all(&dir).ok();
        out
    }

    /// Category answers of each grasp (None: no category).
    fn answers(r: &Recognizer, g: &[(Vec<DepthImage>, String)]) -> Vec<Option<String>> {
        g.iter()
            .map(|(f, _)| r.recognize(f).unwrap().0.category)
            .collect()
    }

    fn accuracy(a: &[Option<String>], g: &[(Vec<DepthImage>, String)]) -> f64 {
        let right = a
            .iter()
            .zip(g)
            .filter(|(a, (_, c))| a.as_deref() == Some(c.as_str()))
            .count();
        100.0 * right as f64 / g.len() as f64
    }

    #[test]
    fn a_realsense_with_its_camera_info_answers_as_the_kinect_does() {
        let r = Recognizer::new(model()).unwrap();
        let kin = grasps(small_kinect(), true);
        let rs = grasps(realsense(), true);
        let rs_bare = grasps(realsense(), false);
        let (ak, ar, ab) = (answers(&r, &kin), answers(&r, &rs), answers(&r, &rs_bare));
        let same = ak.iter().zip(&ar).filter(|(a, b)| a == b).count();
        eprintln!(
            "category accuracy: Kinect-like {:.1} %, RealSense-like with intrinsics {:.1} % ({same} of {} answers the same), without {:.1} % ({} grasps)",
            accuracy(&ak, &kin),
            accuracy(&ar, &rs),
            ak.len(),
            accuracy(&ab, &rs_bare),
            kin.len()
        );
        assert_eq!(kin.len(), 9);
        // One grasp of nine is 11 points: the two cameras agree on all but at most one.
        assert!(same + 1 >= ak.len(), "{ak:?} vs {ar:?}");
        assert!(accuracy(&ar, &rs) + 12.0 > accuracy(&ak, &kin));
        // The answer says whether it guessed.
        let (bare, _) = r.recognize(&rs_bare[0].0).unwrap();
        let (given, _) = r.recognize(&rs[0].0).unwrap();
        assert!(bare.intrinsics_assumed && !given.intrinsics_assumed);
    }

    /// A held-out grasp's frames as a robot gives them — intrinsics, the gripper's position and
    /// gravity in each camera's frame (the hold is the shard's world origin) — with, per
    /// target label, the camera-frame positions of the label and its symmetric images on the
    /// drape at rest, per frame.
    struct Held {
        frames: Vec<DepthImage>,
        /// `truth[frame][label index]`: the images' camera-frame positions.
        truth: Vec<Vec<Vec<[f64; 3]>>>,
    }

    fn held_grasps(labels: &[u32]) -> Vec<Held> {
        use drape::dataset::shard::drape_vertices;
        use drape::pipeline::input::FrameTf;
        use drape::pipeline::tf::Rigid;
        use drape::surface::{Instance, Surface};
        use drape::variation::GraspTruth;
        let intr = small_kinect();
        let (dir, ds) = held_out("held", intr);
        let out = ds
            .shards()
            .map(|s| {
                let s = s.unwrap();
                let t: GraspTruth = serde_json::from_str(s.meta.grasp.as_deref().unwrap()).unwrap();
                let instance = Instance {
                    spec: s.meta.garment.clone(),
                    size: cloth_sim::Size::M,
                    edge_length: 0.04,
                    proportions: t.proportions,
                };
                let surface = Surface::new(&instance.garment().unwrap()).unwrap();
                let rest = drape_vertices(
                    std::path::Path::new("drape.ply"),
                    s.mesh_ply.as_deref().unwrap(),
                    surface.vertex_count(),
                )
                .unwrap();
                let images: Vec<Vec<u32>> = labels
                    .iter()
                    .map(|&l| surface.images(t.label_points[l as usize - 1]))
                    .collect();
                let (mut frames, mut truth) = (Vec::new(), Vec::new());
                for (i, v) in s.views.iter().enumerate() {
                    let to_cam = Rigid::from_quaternion(v.position, v.orientation)
                        .unwrap()
                        .inverse();
                    let mut d = shard_frame(v, &format!("{}[{i}]", s.meta.garment), true);
                    d.gripper = Some(to_cam.apply([0.0; 3]));
                    d.tf = Some(FrameTf {
                        down: to_cam.rotate([0.0, 0.0, -1.0]),
                        target: None,
                    });
                    frames.push(d);
                    truth.push(
                        images
                            .iter()
                            .map(|im| {
                                im.iter()
                                    .map(|&k| to_cam.apply(rest[k as usize].map(|c| c as f64)))
                                    .collect()
                            })
                            .collect(),
                    );
                }
                Held { frames, truth }
            })
            .collect();
        std::fs::remove_dir_all(&dir).ok();
        out
    }

    #[test]
    fn a_regrasp_target_is_located_near_the_label_on_the_drape() {
        use drape::pipeline::shape::TargetSpec;
        let labels = [1u32, 8, 15];
        let held = held_grasps(&labels);
        let r = Recognizer::new(model()).unwrap();
        let (mut errors, mut visible, mut decided) = (Vec::new(), 0usize, 0usize);
        for (li, &l) in labels.iter().enumerate() {
            let spec = TargetSpec::Label(l);
            for h in &held {
                let (a, _) = r.recognize_with(&h.frames, Some(&spec)).unwrap();
                if a.category.is_none() {
                    assert!(a.regrasp.is_none() && a.regrasp_unavailable.is_some());
                    continue;
                }
                decided += 1;
                let t = a
                    .regrasp
                    .as_ref()
                    .unwrap_or_else(|| panic!("{:?}", a.regrasp_unavailable));
                // The frame it was located in: the one whose gripper the answer holds.
                let g = a.grasp_in_camera.as_ref().unwrap().camera_xyz;
                let fi = h.frames.iter().position(|f| f.gripper == Some(g)).unwrap();
                let e = h.truth[fi][li]
                    .iter()
                    .map(|p| {
                        (0..3)
                            .map(|k| (p[k] - t.located.camera_xyz[k]).powi(2))
                            .sum::<f64>()
                            .sqrt()
                    })
                    .fold(f64::INFINITY, f64::min);
                errors.push(100.0 * e);
                visible += t.visible as usize;
                assert_eq!(t.located.pixel, {
                    let c = h.frames[fi].pinhole().0;
                    let [u, v] = c
                        .project(
                            t.images
                                .iter()
                                .find(|i| i.flat_xyz == t.flat_xyz)
                                .unwrap()
                                .predicted_xyz,
                        )
                        .unwrap();
                    [u, v]
                });
            }
        }
        errors.sort_by(f64::total_cmp);
        let median = errors[errors.len() / 2];
        let within = |cm: f64| {
            100.0 * errors.iter().filter(|&&e| e <= cm).count() as f64 / errors.len() as f64
        };
        eprintln!(
            "regrasp target (labels {labels:?} on {} held-out grasps, {decided} decided): median {median:.1} cm from the label's nearest symmetric image on the drape, {:.0} % within 10 cm, {:.0} % within 20 cm, {visible} of {} visible",
            held.len(),
            within(10.0),
            within(20.0),
            errors.len()
        );
        assert!(
            decided >= 2 * held.len(),
            "{decided} decided of {}",
            3 * held.len()
        );
        assert!(median <= 10.0, "median {median:.1} cm: {errors:?}");
    }
}
