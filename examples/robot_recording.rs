//! A synthetic robot recording, as a ROS 2 robot would log one: a RealSense-D435-like depth
//! camera (848 × 480, 87° horizontal field of view) looking down at a garment that the robot's
//! gripper holds and turns in front of it, in a lab (the arm above the gripper, a table, the
//! floor, a wall behind, a person-sized box beside), with the Kinect noise model.
//!
//! Topics: `/camera/depth/image_rect_raw` (`sensor_msgs/msg/Image`, 32FC1), `/camera/depth/
//! camera_info` (`sensor_msgs/msg/CameraInfo`), `/tf` (`world` → `gripper`, moving) and
//! `/tf_static` (`world` → `camera_depth_optical_frame`).
//!
//! `cargo run --release --example robot_recording -- OUT.mcap [FRAMES] [GARMENT] [LABEL]`
//! (defaults: 12 frames, the sweater held at label 1). The truth (garment, label, per frame the
//! hold and every grasp point label's position with its symmetric images on the drape, in the
//! world frame) is printed as JSON on stdout.

use cloth_sim::Gripper;
use depth_render::{
    Backend, KinectConfig, Mesh, RenderConfig, Renderer, SensorModel, View, look_at,
    synthetic::cuboid,
};
use drape::pipeline::camera::parse_camera;
use drape::ros2::{CameraInfo, Header, Image, TfMessage, TransformStamped, schema};
use std::collections::BTreeMap;

type Arrays = (Vec<[f32; 3]>, Vec<[u32; 3]>);
const CAMERA_FRAME: &str = "camera_depth_optical_frame";

/// The meshes turned by `yaw` about the vertical through the hold, then moved to `at`.
fn placed(m: &Arrays, yaw: f64, at: [f64; 3]) -> Arrays {
    let (s, c) = yaw.sin_cos();
    let v =
        m.0.iter()
            .map(|p| {
                let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
                [
                    (c * x - s * y + at[0]) as f32,
                    (s * x + c * y + at[1]) as f32,
                    (z + at[2]) as f32,
                ]
            })
            .collect();
    (v, m.1.clone())
}

/// Unit quaternion (x, y, z, w) of a proper rotation matrix (Shepperd's method).
fn quaternion(r: &[[f64; 3]; 3]) -> [f64; 4] {
    let tr = r[0][0] + r[1][1] + r[2][2];
    if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        [
            (r[2][1] - r[1][2]) / s,
            (r[0][2] - r[2][0]) / s,
            (r[1][0] - r[0][1]) / s,
            0.25 * s,
        ]
    } else if r[0][0] > r[1][1] && r[0][0] > r[2][2] {
        let s = (1.0 + r[0][0] - r[1][1] - r[2][2]).sqrt() * 2.0;
        [
            0.25 * s,
            (r[0][1] + r[1][0]) / s,
            (r[0][2] + r[2][0]) / s,
            (r[2][1] - r[1][2]) / s,
        ]
    } else if r[1][1] > r[2][2] {
        let s = (1.0 + r[1][1] - r[0][0] - r[2][2]).sqrt() * 2.0;
        [
            (r[0][1] + r[1][0]) / s,
            0.25 * s,
            (r[1][2] + r[2][1]) / s,
            (r[0][2] - r[2][0]) / s,
        ]
    } else {
        let s = (1.0 + r[2][2] - r[0][0] - r[1][1]).sqrt() * 2.0;
        [
            (r[0][2] + r[2][0]) / s,
            (r[1][2] + r[2][1]) / s,
            0.25 * s,
            (r[1][0] - r[0][1]) / s,
        ]
    }
}

fn owned(o: depth_render::synthetic::OwnedMesh) -> Arrays {
    (o.vertices, o.faces)
}

/// The lab around the garment: a table just below its hem, the floor, a wall behind it and a
/// person-sized box beside it.
fn room(lowest: f64) -> Vec<Arrays> {
    depth_render::synthetic::lab(lowest - 0.12)
        .into_iter()
        .map(owned)
        .collect()
}

/// What the camera sees: the draped garment and the gripper (moved together), the arm above
/// the gripper, the room.
struct Scene<'a> {
    cloth: &'a Arrays,
    gripper: &'a [Arrays],
    room: &'a [Arrays],
}

impl Scene<'_> {
    /// One frame with the garment turned by `yaw` and held at `hold`, with Kinect noise.
    fn frame(
        &self,
        renderer: &Renderer,
        view: &View,
        intr: &depth_render::Intrinsics,
        yaw: f64,
        hold: [f64; 3],
        seed: u64,
    ) -> Result<depth_render::DepthFrame, Box<dyn std::error::Error>> {
        let arm = owned(cuboid(
            [hold[0], hold[1], hold[2] + 0.36],
            [0.035, 0.035, 0.3],
        ));
        let mut scene: Vec<Arrays> = vec![placed(self.cloth, yaw, hold)];
        scene.extend(self.gripper.iter().map(|g| placed(g, yaw, hold)));
        scene.push(arm);
        scene.extend(self.room.iter().cloned());
        let meshes: Vec<Mesh> = scene
            .iter()
            .enumerate()
            .map(|(k, (v, f))| Mesh {
                vertices: v,
                faces: f,
                is_object: k == 0,
            })
            .collect();
        let mut f = renderer.render(&meshes, &[*view], intr)?.remove(0);
        SensorModel::Kinect(KinectConfig::default()).apply(&mut f, intr, seed)?;
        Ok(f)
    }
}

/// One message on channel `ch`, logged and published at `t`.
fn put<W: std::io::Write + std::io::Seek>(
    w: &mut mcap::Writer<W>,
    ch: u16,
    seq: u32,
    t: u64,
    data: &[u8],
) -> Result<(), mcap::McapError> {
    let header = mcap::records::MessageHeader {
        channel_id: ch,
        sequence: seq,
        log_time: t,
        publish_time: t,
    };
    w.write_to_known_channel(&header, data)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = args
        .first()
        .ok_or("usage: robot_recording OUT.mcap [FRAMES] [GARMENT] [LABEL]")?;
    let frames: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(12);
    if !(1..=360).contains(&frames) {
        return Err(format!("FRAMES = {frames} must lie in [1, 360]").into());
    }
    let garment = args.get(2).map(String::as_str).unwrap_or("sweater");
    let label: u32 = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(1);
    let g = cloth_sim::garment::template(garment, cloth_sim::Size::M, 0.04)?;
    let gripper = Gripper::default_two_finger();
    let d = cloth_sim::drape(&g, label, &gripper, &cloth_sim::DrapeConfig::default())?;
    let grip_meshes = gripper.visual_meshes_at(d.tool_pose());
    let cloth: Arrays = (d.vertices.clone(), d.faces.clone());
    let lowest = d
        .vertices
        .iter()
        .map(|v| v[2])
        .fold(f32::INFINITY, f32::min) as f64;
    let intr = parse_camera("d435")?;
    let view = View {
        world_from_camera: look_at([0.0, -2.2, -0.2], [0.0, 0.0, -0.6])?,
        height_group: 0,
        azimuth_deg: 0.0,
        elevation_deg: 0.0,
    };
    let renderer = Renderer::new(&RenderConfig {
        backend: Backend::Reference,
        ..Default::default()
    })?;
    let room = room(lowest);
    // Each label's vertex and its symmetric images: where a regrasp target is, on the drape.
    let surface = drape::surface::Surface::new(&g)?;
    let images: Vec<(u32, Vec<u32>)> = g
        .labels
        .iter()
        .map(|l| (l.id, surface.images(surface.point(l.vertex))))
        .collect();

    let file = std::io::BufWriter::new(std::fs::File::create(out)?);
    let mut w = mcap::WriteOptions::new().profile("ros2").create(file)?;
    let mut channel = |topic: &str, ty: &str| -> Result<u16, mcap::McapError> {
        let id = w.add_schema(ty, "ros2msg", schema(ty).expect("known").as_bytes())?;
        w.add_channel(id, topic, "cdr", &BTreeMap::new())
    };
    let c_img = channel("/camera/depth/image_rect_raw", "sensor_msgs/msg/Image")?;
    let c_info = channel("/camera/depth/camera_info", "sensor_msgs/msg/CameraInfo")?;
    let c_tf = channel("/tf", "tf2_msgs/msg/TFMessage")?;
    let c_static = channel("/tf_static", "tf2_msgs/msg/TFMessage")?;
    let t0: u64 = 1_700_000_000_000_000_000;
    let (r, t) = view.world_from_camera;
    let camera_tf = TfMessage {
        transforms: vec![TransformStamped {
            header: Header::at(t0, "world"),
            child_frame_id: CAMERA_FRAME.into(),
            translation: t,
            rotation: quaternion(&r),
        }],
    };
    put(&mut w, c_static, 0, t0, &camera_tf.encode())?;
    let mut truth = Vec::new();
    for i in 0..frames {
        let tn = t0 + i as u64 * 100_000_000;
        // The robot turns the garment in front of the camera and sways it a little.
        let yaw = (i as f64 * 360.0 / frames as f64).to_radians();
        let hold = [
            0.08 * (i as f64 * 0.7).sin(),
            0.05 * (i as f64 * 0.5).cos(),
            0.02 * (i as f64 * 0.9).sin(),
        ];
        let scene = Scene {
            cloth: &cloth,
            gripper: &grip_meshes,
            room: &room,
        };
        let f = scene.frame(&renderer, &view, &intr, yaw, hold, 1000 + i as u64)?;
        let header = Header::at(tn, CAMERA_FRAME);
        let img = Image {
            header: header.clone(),
            height: intr.height,
            width: intr.width,
            encoding: "32FC1".into(),
            is_bigendian: 0,
            step: intr.width * 4,
            data: f.depth.iter().flat_map(|d| d.to_le_bytes()).collect(),
        };
        let info = CameraInfo::pinhole(
            header,
            intr.width,
            intr.height,
            intr.fx,
            intr.fy,
            intr.cx,
            intr.cy,
        );
        let tf = TfMessage {
            transforms: vec![TransformStamped {
                header: Header::at(tn, "world"),
                child_frame_id: "gripper".into(),
                translation: hold,
                rotation: [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()],
            }],
        };
        let seq = i as u32;
        put(&mut w, c_tf, seq, tn, &tf.encode())?;
        put(&mut w, c_info, seq, tn, &info.encode())?;
        put(&mut w, c_img, seq, tn, &img.encode())?;
        let on_drape = placed(&cloth, yaw, hold).0;
        let labels: BTreeMap<String, Vec<[f32; 3]>> = images
            .iter()
            .map(|(id, im)| {
                (
                    id.to_string(),
                    im.iter().map(|&v| on_drape[v as usize]).collect(),
                )
            })
            .collect();
        truth.push(serde_json::json!({"stamp_ns": tn, "hold_world": hold, "labels_world": labels}));
    }
    w.finish()?;
    println!(
        "{}",
        serde_json::json!({"garment": garment, "label": label, "category": g.category.name(), "frames": truth})
    );
    Ok(())
}
