//! Recognition results as an MCAP file a robot's tools read beside the recording: Foxglove's
//! `foxglove.SceneUpdate` (the grasp point as a sphere with the answer as text, in the camera's
//! frame) and `foxglove.ImageAnnotations` (the grasp point and the segmented garment's outline
//! on the depth image), ROS 2 `geometry_msgs/msg/PointStamped`s of the grasp point and the
//! regrasp target (when one was asked for), and the whole answer on a `drape.Recognition`
//! topic. The regrasp target is drawn beside the grasp point in blue.
//!
//! | topic | schema | encoding |
//! |---|---|---|
//! | [`TOPIC_SCENE`] | `foxglove.SceneUpdate` (JSON Schema) | `json` |
//! | [`TOPIC_ANNOTATIONS`] | `foxglove.ImageAnnotations` (JSON Schema) | `json` |
//! | [`TOPIC_GRASP`] | `geometry_msgs/msg/PointStamped` (`ros2msg`) | `cdr` |
//! | [`TOPIC_REGRASP`] | `geometry_msgs/msg/PointStamped` (`ros2msg`) | `cdr` |
//! | [`TOPIC_RESULT`] | `drape.Recognition` (JSON Schema) | `json` |
//!
//! Each answer is logged at the time stamp of the frame it is about (the input message's, or
//! 1/30 s per frame for files without one), so that Foxglove lines it up with the recording.
//! The JSON Schemas embedded here describe the fields drape writes, in Foxglove's JSON
//! encoding (times as `{sec, nsec}`, enums as integers).

use super::input::DepthImage;
use super::recognize::Recognition;
use crate::dataset::ros2::{Header, PointStamped};
use crate::error::{Error, IoContext, Result};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

pub const TOPIC_SCENE: &str = "/drape/scene";
pub const TOPIC_ANNOTATIONS: &str = "/drape/annotations";
pub const TOPIC_GRASP: &str = "/drape/grasp_point";
pub const TOPIC_REGRASP: &str = "/drape/regrasp_target";
pub const TOPIC_RESULT: &str = "/drape/recognition";

/// The frame id of frames that came without one.
pub const DEFAULT_FRAME: &str = "camera_depth_optical_frame";

/// The most outline vertices written per answer.
const MAX_OUTLINE: usize = 256;

/// Writes answers to a results MCAP file, one set of messages per answer.
pub struct ResultsWriter {
    path: PathBuf,
    w: mcap::Writer<BufWriter<std::fs::File>>,
    scene: u16,
    annotations: u16,
    grasp: u16,
    regrasp: u16,
    result: u16,
    sequence: u32,
}

fn mcap_err(path: &Path) -> impl Fn(mcap::McapError) -> Error + '_ {
    move |source| Error::Mcap {
        path: path.into(),
        source,
    }
}

impl ResultsWriter {
    /// Creates (or replaces) `path`.
    pub fn create(path: &Path) -> Result<Self> {
        let file = std::fs::File::create(path).at(path)?;
        let e = mcap_err(path);
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .create(BufWriter::new(file))
            .map_err(&e)?;
        let mut json_channel = |name: &str, schema: Value, topic: &str| -> Result<u16> {
            let s = serde_json::to_vec(&schema).expect("a JSON value serialises");
            let id = w.add_schema(name, "jsonschema", &s).map_err(&e)?;
            w.add_channel(id, topic, "json", &BTreeMap::new())
                .map_err(&e)
        };
        let scene = json_channel("foxglove.SceneUpdate", scene_update_schema(), TOPIC_SCENE)?;
        let annotations = json_channel(
            "foxglove.ImageAnnotations",
            image_annotations_schema(),
            TOPIC_ANNOTATIONS,
        )?;
        let result = json_channel("drape.Recognition", recognition_schema(), TOPIC_RESULT)?;
        let ty = "geometry_msgs/msg/PointStamped";
        let def = crate::dataset::ros2::schema(ty).expect("a known message");
        let id = w.add_schema(ty, "ros2msg", def.as_bytes()).map_err(&e)?;
        let grasp = w
            .add_channel(id, TOPIC_GRASP, "cdr", &BTreeMap::new())
            .map_err(&e)?;
        let regrasp = w
            .add_channel(id, TOPIC_REGRASP, "cdr", &BTreeMap::new())
            .map_err(&e)?;
        Ok(Self {
            path: path.into(),
            w,
            scene,
            annotations,
            grasp,
            regrasp,
            result,
            sequence: 0,
        })
    }

    /// Writes the answer `rec` about `frame` (the frame whose outline and time stamp go with it;
    /// `mask` its garment mask) as the `index`-th answer of the file.
    pub fn write(
        &mut self,
        rec: &Recognition,
        frame: Option<&DepthImage>,
        mask: Option<&[u8]>,
        index: usize,
    ) -> Result<()> {
        let t_ns = frame
            .and_then(|f| f.stamp.as_ref())
            .map(|s| s.stamp_ns.max(0) as u64)
            .unwrap_or(index as u64 * 1_000_000_000 / 30);
        let frame_id = frame
            .and_then(|f| f.stamp.as_ref())
            .map(|s| s.frame_id.clone())
            .filter(|s| !s.is_empty())
            .unwrap_or_else(|| DEFAULT_FRAME.into());
        let outline = match (frame, mask) {
            (Some(f), Some(m)) => outline(f.width, f.height, m),
            _ => Vec::new(),
        };
        let scene = scene_update(rec, t_ns, &frame_id);
        let ann = image_annotations(rec, t_ns, &outline);
        let result = serde_json::to_vec(rec).expect("an answer serialises");
        let mut put = |ch: u16, data: &[u8], seq: u32| -> Result<()> {
            let h = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: seq,
                log_time: t_ns,
                publish_time: t_ns,
            };
            self.w
                .write_to_known_channel(&h, data)
                .map_err(mcap_err(&self.path))
        };
        let seq = self.sequence;
        put(self.scene, &serde_json::to_vec(&scene).unwrap(), seq)?;
        put(self.annotations, &serde_json::to_vec(&ann).unwrap(), seq)?;
        put(self.result, &result, seq)?;
        let points = [
            (self.grasp, rec.grasp_in_camera.as_ref()),
            (self.regrasp, rec.regrasp.as_ref().map(|t| &t.located)),
        ];
        for (ch, p) in points {
            if let Some(p) = p {
                let msg = PointStamped {
                    header: Header::at(t_ns, &frame_id),
                    point: p.camera_xyz,
                };
                put(ch, &msg.encode(), seq)?;
            }
        }
        self.sequence += 1;
        Ok(())
    }

    /// Finishes the file (summary, index and footer) and flushes it.
    pub fn finish(mut self) -> Result<()> {
        self.w.finish().map_err(mcap_err(&self.path))?;
        // BufWriter's drop swallows a failed final flush (a full disk): flush it here.
        use std::io::Write;
        let mut inner = self.w.into_inner();
        inner.flush().at(&self.path)
    }
}

fn time(t_ns: u64) -> Value {
    json!({"sec": t_ns / 1_000_000_000, "nsec": t_ns % 1_000_000_000})
}

fn colour(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

/// The answer in words, for the scene's label.
fn caption(rec: &Recognition) -> String {
    match &rec.category {
        Some(c) => format!(
            "{c} ({:.0} %), label {}",
            100.0 * rec.vote_share,
            rec.label
                .map(|l| l.to_string())
                .unwrap_or_else(|| "-".into())
        ),
        None => rec.reason.clone().unwrap_or_else(|| "undecided".into()),
    }
}

/// The regrasp target in words, for its label.
fn regrasp_caption(t: &super::shape::RegraspTarget) -> String {
    format!(
        "regrasp {} ({})",
        t.target,
        if t.visible { "visible" } else { "hidden" }
    )
}

/// One `foxglove.SceneUpdate`: entity `drape` in the camera's frame, a sphere at the grasp
/// point and the answer as text above it, the regrasp target likewise in blue; no grasp
/// point, no primitives.
fn scene_update(rec: &Recognition, t_ns: u64, frame_id: &str) -> Value {
    let pose = |p: [f64; 3]| {
        json!({"position": {"x": p[0], "y": p[1], "z": p[2]},
               "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}})
    };
    let (mut spheres, mut texts) = match &rec.grasp_in_camera {
        Some(g) => {
            let p = g.camera_xyz;
            (
                vec![
                    json!({"pose": pose(p), "size": {"x": 0.04, "y": 0.04, "z": 0.04},
                            "color": colour(1.0, 0.3, 0.1, 0.9)}),
                ],
                // Above the point: the optical frame's y runs down.
                vec![
                    json!({"pose": pose([p[0], p[1] - 0.06, p[2]]), "billboard": true,
                            "font_size": 14.0, "scale_invariant": true,
                            "color": colour(1.0, 1.0, 1.0, 1.0), "text": caption(rec)}),
                ],
            )
        }
        None => (Vec::new(), Vec::new()),
    };
    if let Some(t) = &rec.regrasp {
        let p = t.located.camera_xyz;
        spheres.push(
            json!({"pose": pose(p), "size": {"x": 0.04, "y": 0.04, "z": 0.04},
                            "color": colour(0.2, 0.5, 1.0, 0.9)}),
        );
        texts.push(
            json!({"pose": pose([p[0], p[1] - 0.06, p[2]]), "billboard": true,
                          "font_size": 14.0, "scale_invariant": true,
                          "color": colour(0.6, 0.8, 1.0, 1.0), "text": regrasp_caption(t)}),
        );
    }
    let metadata: Vec<Value> = [
        ("category", rec.category.clone().unwrap_or_default()),
        (
            "label",
            rec.label.map(|l| l.to_string()).unwrap_or_default(),
        ),
        ("reason", rec.reason.clone().unwrap_or_default()),
    ]
    .into_iter()
    .map(|(k, v)| json!({"key": k, "value": v}))
    .collect();
    json!({
        "deletions": [],
        "entities": [{
            "timestamp": time(t_ns),
            "frame_id": frame_id,
            "id": "drape",
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": false,
            "metadata": metadata,
            "arrows": [], "cubes": [], "spheres": spheres, "cylinders": [], "lines": [],
            "triangles": [], "texts": texts, "models": []
        }]
    })
}

/// One `foxglove.ImageAnnotations`: the garment's outline (a closed line), a circle at the
/// grasp point's pixel and the answer as text beside it.
fn image_annotations(rec: &Recognition, t_ns: u64, outline: &[[f64; 2]]) -> Value {
    let pt = |p: [f64; 2]| json!({"x": p[0], "y": p[1]});
    let mut points = Vec::new();
    if outline.len() >= 3 {
        points.push(json!({
            "timestamp": time(t_ns),
            // LINE_LOOP
            "type": 2,
            "points": outline.iter().map(|&p| pt(p)).collect::<Vec<_>>(),
            "outline_color": colour(0.1, 0.9, 0.3, 1.0),
            "outline_colors": [],
            "fill_color": colour(0.1, 0.9, 0.3, 0.15),
            "thickness": 2.0
        }));
    }
    let (mut circles, mut texts) = match &rec.grasp_in_camera {
        Some(g) => (
            vec![json!({
                "timestamp": time(t_ns), "position": pt(g.pixel), "diameter": 12.0,
                "thickness": 3.0, "fill_color": colour(1.0, 0.3, 0.1, 0.5),
                "outline_color": colour(1.0, 0.3, 0.1, 1.0)
            })],
            vec![json!({
                "timestamp": time(t_ns), "position": pt([g.pixel[0] + 10.0, g.pixel[1]]),
                "text": caption(rec), "font_size": 14.0,
                "text_color": colour(1.0, 1.0, 1.0, 1.0),
                "background_color": colour(0.0, 0.0, 0.0, 0.6)
            })],
        ),
        None => (Vec::new(), Vec::new()),
    };
    if let Some(t) = &rec.regrasp {
        let q = t.located.pixel;
        circles.push(json!({
            "timestamp": time(t_ns), "position": pt(q), "diameter": 12.0,
            "thickness": 3.0, "fill_color": colour(0.2, 0.5, 1.0, 0.5),
            "outline_color": colour(0.2, 0.5, 1.0, 1.0)
        }));
        texts.push(json!({
            "timestamp": time(t_ns), "position": pt([q[0] + 10.0, q[1]]),
            "text": regrasp_caption(t), "font_size": 14.0,
            "text_color": colour(0.6, 0.8, 1.0, 1.0),
            "background_color": colour(0.0, 0.0, 0.0, 0.6)
        }));
    }
    json!({"circles": circles, "points": points, "texts": texts})
}

/// The outer boundary of the largest 8-connected region of `mask`, traced clockwise (Moore
/// neighbour tracing) through pixel centres, thinned to at most `MAX_OUTLINE` vertices.
pub fn outline(width: usize, height: usize, mask: &[u8]) -> Vec<[f64; 2]> {
    if mask.len() != width * height {
        return Vec::new();
    }
    let on = |x: isize, y: isize| {
        x >= 0
            && y >= 0
            && (x as usize) < width
            && (y as usize) < height
            && mask[y as usize * width + x as usize] != 0
    };
    // The start: the first pixel of the garment in row-major order, entered from the west.
    let Some(start) = mask.iter().position(|&m| m != 0) else {
        return Vec::new();
    };
    let s = ((start % width) as isize, (start / width) as isize);
    // The 8 neighbours clockwise from west (image y down).
    const DIRS: [(isize, isize); 8] = [
        (-1, 0),
        (-1, -1),
        (0, -1),
        (1, -1),
        (1, 0),
        (1, 1),
        (0, 1),
        (-1, 1),
    ];
    let mut out = vec![s];
    let (mut cur, mut from) = (s, 0usize);
    // Each boundary pixel is entered at most once per direction.
    for _ in 0..8 * width * height {
        let next = (0..8)
            .map(|k| (from + k) % 8)
            .find(|&d| on(cur.0 + DIRS[d].0, cur.1 + DIRS[d].1));
        let Some(d) = next else { break };
        cur = (cur.0 + DIRS[d].0, cur.1 + DIRS[d].1);
        // Resume the search from the neighbour after the one we came from.
        from = (d + 5) % 8;
        if cur == s {
            break;
        }
        out.push(cur);
    }
    let step = out.len().div_ceil(MAX_OUTLINE).max(1);
    out.iter()
        .step_by(step)
        .map(|&(x, y)| [x as f64, y as f64])
        .collect()
}

/// JSON Schema of the fields of `foxglove.SceneUpdate` drape writes.
fn scene_update_schema() -> Value {
    let num = json!({"type": "number"});
    let vec3 = json!({"type": "object", "properties": {"x": num, "y": num, "z": num}});
    let quat = json!({"type": "object", "properties": {"x": num, "y": num, "z": num, "w": num}});
    let colour = json!({"type": "object", "properties": {"r": num, "g": num, "b": num, "a": num}});
    let pose = json!({"type": "object", "properties": {"position": vec3, "orientation": quat}});
    let time = json!({"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}}});
    let any_list = json!({"type": "array"});
    json!({
        "title": "foxglove.SceneUpdate",
        "description": "An update to the entities displayed in a 3D scene",
        "type": "object",
        "properties": {
            "deletions": any_list,
            "entities": {"type": "array", "items": {
                "type": "object",
                "properties": {
                    "timestamp": time, "frame_id": {"type": "string"}, "id": {"type": "string"},
                    "lifetime": time, "frame_locked": {"type": "boolean"},
                    "metadata": {"type": "array", "items": {"type": "object", "properties": {
                        "key": {"type": "string"}, "value": {"type": "string"}}}},
                    "arrows": any_list, "cubes": any_list, "cylinders": any_list,
                    "lines": any_list, "triangles": any_list, "models": any_list,
                    "spheres": {"type": "array", "items": {"type": "object", "properties": {
                        "pose": pose, "size": vec3, "color": colour}}},
                    "texts": {"type": "array", "items": {"type": "object", "properties": {
                        "pose": pose, "billboard": {"type": "boolean"}, "font_size": num,
                        "scale_invariant": {"type": "boolean"}, "color": colour,
                        "text": {"type": "string"}}}}
                }
            }}
        }
    })
}

/// JSON Schema of the fields of `foxglove.ImageAnnotations` drape writes.
fn image_annotations_schema() -> Value {
    let num = json!({"type": "number"});
    let p2 = json!({"type": "object", "properties": {"x": num, "y": num}});
    let colour = json!({"type": "object", "properties": {"r": num, "g": num, "b": num, "a": num}});
    let time = json!({"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}}});
    json!({
        "title": "foxglove.ImageAnnotations",
        "description": "Array of annotations for a 2D image",
        "type": "object",
        "properties": {
            "circles": {"type": "array", "items": {"type": "object", "properties": {
                "timestamp": time, "position": p2, "diameter": num, "thickness": num,
                "fill_color": colour, "outline_color": colour}}},
            "points": {"type": "array", "items": {"type": "object", "properties": {
                "timestamp": time, "type": {"type": "integer", "enum": [0, 1, 2, 3, 4]},
                "points": {"type": "array", "items": p2}, "outline_color": colour,
                "outline_colors": {"type": "array", "items": colour}, "fill_color": colour,
                "thickness": num}}},
            "texts": {"type": "array", "items": {"type": "object", "properties": {
                "timestamp": time, "position": p2, "text": {"type": "string"},
                "font_size": num, "text_color": colour, "background_color": colour}}}
        }
    })
}

/// JSON Schema of `drape recognize --json`'s answer (its top-level fields).
fn recognition_schema() -> Value {
    let opt = |t: &str| json!({"type": [t, "null"]});
    let xyz = json!({"type": ["array", "null"], "items": {"type": "number"}, "minItems": 3, "maxItems": 3});
    // Apart: one json! literal of the whole schema passes the macro's recursion limit.
    let regrasp = json!({"type": ["object", "null"], "properties": {
        "target": {"type": "string"}, "flat_xyz": xyz, "visible": {"type": "boolean"},
        "located": {"type": "object"}, "images": {"type": "array"},
        "yaw_deg": {"type": "number"}, "mirrored": {"type": "boolean"},
        "scale": {"type": "number"}, "fit_cm": {"type": "number"},
        "shape": {"type": "string"}}});
    json!({
        "title": "drape.Recognition",
        "description": "drape's answer for one grasp: category, grasp point label, grasp point and where it is held in the camera frame",
        "type": "object",
        "required": ["category", "vote_share", "label", "frames", "frames_used", "reason",
                     "intrinsics_assumed", "grasp_in_camera"],
        "properties": {
            "category": opt("string"), "garment": opt("string"),
            "vote_share": {"type": "number", "minimum": 0, "maximum": 1},
            "label": opt("integer"), "flat_xyz": xyz, "estimate_xyz": xyz,
            "kept_labels": {"type": "array", "items": {"type": "integer"}},
            "point": opt("object"), "point_nearest_label": opt("integer"),
            "point_nearest_label_xyz": xyz, "point_frame": opt("string"),
            "frames": {"type": "integer", "minimum": 0},
            "frames_used": {"type": "integer", "minimum": 0},
            "frame_categories": {"type": "array", "items": {"type": "string"}},
            "frame_labels": {"type": "array", "items": {"type": "integer"}},
            "skipped": {"type": "array", "items": {"type": "string"}},
            "reason": opt("string"),
            "intrinsics": {"type": ["object", "null"], "properties": {
                "fx": {"type": "number"}, "fy": {"type": "number"},
                "cx": {"type": "number"}, "cy": {"type": "number"}}},
            "intrinsics_source": {"type": "string"},
            "intrinsics_assumed": {"type": "boolean"},
            "stamp": {"type": ["object", "null"], "properties": {
                "frame_id": {"type": "string"}, "stamp_ns": {"type": "integer"}}},
            "grasp_in_camera": {"type": ["object", "null"], "properties": {
                "pixel": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
                "camera_xyz": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
                "frame_id": opt("string"), "stamp_ns": opt("integer"),
                "method": {"type": "string"}}},
            "regrasp": regrasp,
            "regrasp_unavailable": opt("string")
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_outline_of_a_rectangle_runs_round_its_border() {
        let (w, h) = (12, 9);
        let mut m = vec![0u8; w * h];
        for y in 2..7 {
            for x in 3..10 {
                m[y * w + x] = 255;
            }
        }
        let o = outline(w, h, &m);
        // Every border pixel once: 2 · (7 + 5) − 4.
        assert_eq!(o.len(), 20);
        for p in &o {
            let (x, y) = (p[0] as usize, p[1] as usize);
            assert!(m[y * w + x] != 0);
            assert!(x == 3 || x == 9 || y == 2 || y == 6, "{p:?} is inside");
        }
        assert!(outline(w, h, &vec![0; w * h]).is_empty());
    }
}
