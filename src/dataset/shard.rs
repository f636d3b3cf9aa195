//! Datasets on disk: one MCAP file per (garment, grasp point label) shard, plus a manifest.
//!
//! A shard holds every view of one drape as a depth sensor would publish it, in ROS 2 CDR with
//! `ros2msg` schemas, chunked and zstd-compressed, so rosbag2, Foxglove and the official MCAP
//! readers open it directly:
//!
//! | topic | type | content |
//! |---|---|---|
//! | `/camera/depth/image` | `sensor_msgs/msg/Image` | `32FC1`, metres, NaN = no return (REP 117) |
//! | `/camera/depth/mask` | `sensor_msgs/msg/Image` | `mono8`, 255 on the garment |
//! | `/camera/depth/camera_info` | `sensor_msgs/msg/CameraInfo` | pinhole intrinsics |
//! | `/camera/pose` | `geometry_msgs/msg/PoseStamped` | world ← camera optical frame, frame `world` |
//!
//! View *i* is stamped `i / 30` s, so a shard replays as a 30 Hz stream. Metadata record
//! `drape.shard` holds garment, category, label, material, size, sensor model, seed and drape
//! statistics; `drape.views` maps each view index to its height group and azimuth. The draped
//! mesh travels as the attachment `drape.ply`.
//!
//! Files are written to a temporary name and renamed when complete, so a killed run never leaves
//! a half-written shard under a final name; a failed write (a full disk) removes its temporary
//! file. Every read checks all of a shard's CRCs first ([`crate::dataset::integrity`]), and
//! [`super::Dataset::shards`] also the SHA-256 its manifest recorded, so a damaged shard is refused,
//! named, before any of it is used.

use crate::dataset::ros2::{CameraInfo, Header, Image, PoseStamped, schema};
use crate::error::{Error, IoContext, Result};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs;
use std::io::BufWriter;
use std::path::Path;

pub const TOPIC_DEPTH: &str = "/camera/depth/image";
pub const TOPIC_MASK: &str = "/camera/depth/mask";
pub const TOPIC_INFO: &str = "/camera/depth/camera_info";
pub const TOPIC_POSE: &str = "/camera/pose";
const VIEW_PERIOD_NS: u64 = 1_000_000_000 / 30;

/// Pinhole intrinsics of a view: the renderer's, so a shard carries exactly what was rendered.
pub use depth_render::Intrinsics as Pinhole;

/// One view of a shard, as plain arrays.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewRecord {
    pub intrinsics: Pinhole,
    /// Row-major depth, metres, NaN where the sensor has no return.
    pub depth: Vec<f32>,
    /// Row-major object mask, 255 on the garment.
    pub mask: Vec<u8>,
    /// Camera optical frame in the world: position (m) and unit quaternion (x, y, z, w).
    pub position: [f64; 3],
    pub orientation: [f64; 4],
    /// Height group 1–5 on the dome (top to bottom), 0 for the rotating capture.
    pub height_group: u8,
    pub azimuth_deg: f64,
}

/// What a shard says about itself (the `drape.shard` metadata record).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardMeta {
    pub garment: String,
    pub category: String,
    pub label: u32,
    pub size: String,
    /// Material parameters as JSON.
    pub material: String,
    pub sensor: String,
    pub seed: u64,
    /// Drape statistics as JSON.
    pub drape_stats: String,
    pub code_version: String,
    /// Where the grasp really was and what was drawn for it
    /// ([`GraspTruth`](crate::dataset::variation::GraspTruth) as JSON); absent in older shards.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp: Option<String>,
    /// The file name the shard was made as: a copy under another name (one shard put in
    /// another's place) says so. Absent in older and synthetic shards.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard_file: Option<String>,
    /// SHA-256 of the generation configuration that made it
    /// ([`config_digest`](crate::dataset::generate::config_digest)); absent in older and synthetic shards.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub config_sha256: Option<String>,
}

impl ShardMeta {
    fn to_map(&self) -> BTreeMap<String, String> {
        let v = serde_json::to_value(self).expect("ShardMeta serialises");
        v.as_object()
            .unwrap()
            .iter()
            .map(|(k, v)| {
                (
                    k.clone(),
                    v.as_str()
                        .map(str::to_owned)
                        .unwrap_or_else(|| v.to_string()),
                )
            })
            .collect()
    }
    fn from_map(path: &Path, m: &BTreeMap<String, String>) -> Result<Self> {
        let get = |k: &str| {
            m.get(k).cloned().ok_or_else(|| Error::Dataset {
                path: path.into(),
                message: format!("metadata drape.shard lacks field {k:?}"),
            })
        };
        let num = |k: &str| -> Result<u64> {
            let s = get(k)?;
            s.parse().map_err(|_| Error::Dataset {
                path: path.into(),
                message: format!("metadata drape.shard field {k:?} = {s:?} is not an integer"),
            })
        };
        Ok(Self {
            garment: get("garment")?,
            category: get("category")?,
            label: num("label")? as u32,
            size: get("size")?,
            material: get("material")?,
            sensor: get("sensor")?,
            seed: num("seed")?,
            drape_stats: get("drape_stats")?,
            code_version: get("code_version")?,
            grasp: m.get("grasp").cloned(),
            shard_file: m.get("shard_file").cloned(),
            config_sha256: m.get("config_sha256").cloned(),
        })
    }
}

/// A shard read back: its metadata, views and draped mesh.
#[derive(Clone, Debug)]
pub struct Shard {
    pub meta: ShardMeta,
    pub views: Vec<ViewRecord>,
    /// The draped mesh as PLY bytes, if the shard carries it.
    pub mesh_ply: Option<Vec<u8>>,
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, then a rename.
/// On any error the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    envelope::write_atomic(path, bytes).at(path)
}

/// Runs `write`, removing `tmp` if it fails (a full disk left `.NAME.partial` files behind).
pub fn removing_on_error<T>(tmp: &Path, write: impl FnOnce() -> Result<T>) -> Result<T> {
    let r = write();
    if r.is_err() {
        let _ = fs::remove_file(tmp);
    }
    r
}

/// Writes one shard atomically.
pub fn write_shard(
    path: &Path,
    meta: &ShardMeta,
    views: &[ViewRecord],
    mesh_ply: Option<&[u8]>,
) -> Result<()> {
    let tmp = envelope::partial_path(path);
    removing_on_error(&tmp, || write_shard_to(path, &tmp, meta, views, mesh_ply))
}

fn write_shard_to(
    path: &Path,
    tmp: &Path,
    meta: &ShardMeta,
    views: &[ViewRecord],
    mesh_ply: Option<&[u8]>,
) -> Result<()> {
    let mcap_err = |source| Error::Mcap {
        path: path.into(),
        source,
    };
    {
        let file = fs::File::create(tmp).at(tmp)?;
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("ros2")
            .chunk_size(Some(4 << 20))
            // One thread per shard: generation already runs shards in parallel.
            .compression_threads(0);
        let mut w = opts.create(BufWriter::new(file)).map_err(mcap_err)?;
        let channel = |w: &mut mcap::Writer<_>, topic: &str, ty: &str| -> Result<u16> {
            let def = schema(ty).expect("known message type");
            let sid = w
                .add_schema(ty, "ros2msg", def.as_bytes())
                .map_err(mcap_err)?;
            w.add_channel(sid, topic, "cdr", &BTreeMap::new())
                .map_err(mcap_err)
        };
        let c_depth = channel(&mut w, TOPIC_DEPTH, "sensor_msgs/msg/Image")?;
        let c_mask = channel(&mut w, TOPIC_MASK, "sensor_msgs/msg/Image")?;
        let c_info = channel(&mut w, TOPIC_INFO, "sensor_msgs/msg/CameraInfo")?;
        let c_pose = channel(&mut w, TOPIC_POSE, "geometry_msgs/msg/PoseStamped")?;
        let mut view_meta = BTreeMap::new();
        for (i, v) in views.iter().enumerate() {
            let t = i as u64 * VIEW_PERIOD_NS;
            let messages = view_messages(i, v, t)?;
            for (ch, data) in [c_depth, c_mask, c_info, c_pose].into_iter().zip(messages) {
                let h = mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: i as u32,
                    log_time: t,
                    publish_time: t,
                };
                w.write_to_known_channel(&h, &data).map_err(mcap_err)?;
            }
            view_meta.insert(
                format!("{i:03}"),
                serde_json::json!({"height_group": v.height_group, "azimuth_deg": v.azimuth_deg})
                    .to_string(),
            );
        }
        w.write_metadata(&mcap::records::Metadata {
            name: "drape.shard".into(),
            metadata: meta.to_map(),
        })
        .map_err(mcap_err)?;
        w.write_metadata(&mcap::records::Metadata {
            name: "drape.views".into(),
            metadata: view_meta,
        })
        .map_err(mcap_err)?;
        if let Some(ply) = mesh_ply {
            w.attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: "drape.ply".into(),
                media_type: "application/x-ply".into(),
                data: Cow::Borrowed(ply),
            })
            .map_err(mcap_err)?;
        }
        w.finish().map_err(mcap_err)?;
        // BufWriter's drop swallows a failed final flush (a full disk): flush it here.
        w.into_inner()
            .into_inner()
            .map_err(|e| e.into_error())
            .at(tmp)?
            .sync_all()
            .at(tmp)?;
    }
    fs::rename(tmp, path).at(path)
}

/// View `i`'s four messages at time `t`, encoded: depth image, mask, camera info, camera pose.
fn view_messages(i: usize, v: &ViewRecord, t: u64) -> Result<[Vec<u8>; 4]> {
    let (wd, ht) = (v.intrinsics.width, v.intrinsics.height);
    let n = (wd * ht) as usize;
    if v.depth.len() != n || v.mask.len() != n {
        return Err(Error::invalid(
            "view.depth",
            format!("{} depth / {} mask values", v.depth.len(), v.mask.len()),
            format!("view {i} must hold {wd}×{ht} = {n} pixels"),
        ));
    }
    let header = Header::at(t, "camera_depth_optical_frame");
    let depth = Image {
        header: header.clone(),
        height: ht,
        width: wd,
        encoding: "32FC1".into(),
        is_bigendian: 0,
        step: wd * 4,
        data: v.depth.iter().flat_map(|d| d.to_le_bytes()).collect(),
    };
    let mask = Image {
        header: header.clone(),
        height: ht,
        width: wd,
        encoding: "mono8".into(),
        is_bigendian: 0,
        step: wd,
        data: v.mask.clone(),
    };
    let p = v.intrinsics;
    let info = CameraInfo::pinhole(header, wd, ht, p.fx, p.fy, p.cx, p.cy);
    let pose = PoseStamped {
        header: Header::at(t, "world"),
        position: v.position,
        orientation: v.orientation,
    };
    Ok([depth.encode(), mask.encode(), info.encode(), pose.encode()])
}

/// Every metadata record of an MCAP file in memory, by name, with its summary.
type Metadata = BTreeMap<String, BTreeMap<String, String>>;

fn metadata_records(path: &Path, buf: &[u8]) -> Result<(mcap::Summary, Metadata)> {
    let mcap_err = |source| Error::Mcap {
        path: path.into(),
        source,
    };
    let summary = mcap::Summary::read(buf)
        .map_err(mcap_err)?
        .ok_or_else(|| Error::Dataset {
            path: path.into(),
            message: "no summary section".into(),
        })?;
    let mut metas = BTreeMap::new();
    for idx in &summary.metadata_indexes {
        let m = mcap::read::metadata(buf, idx).map_err(mcap_err)?;
        metas.insert(m.name.clone(), m.metadata);
    }
    Ok((summary, metas))
}

fn shard_meta_of(path: &Path, metas: &Metadata) -> Result<ShardMeta> {
    let m = metas.get("drape.shard").ok_or_else(|| Error::Dataset {
        path: path.into(),
        message: "no drape.shard metadata record".into(),
    })?;
    ShardMeta::from_map(path, m)
}

/// A shard's own metadata from its bytes (already checked), without decoding its views.
pub fn shard_meta(path: &Path, buf: &[u8]) -> Result<ShardMeta> {
    shard_meta_of(path, &metadata_records(path, buf)?.1)
}

/// The draped mesh of a shard (its `drape.ply` attachment), after checking every CRC in the
/// file and, when given, its SHA-256; `None` when the shard carries no mesh. The views are not
/// decoded.
pub fn read_shard_mesh(path: &Path, sha256: Option<&str>) -> Result<Option<Vec<u8>>> {
    let buf = crate::dataset::integrity::read_regular(path, crate::limits::MAX_SHARD_BYTES)?;
    crate::dataset::integrity::check_shard_bytes(path, &buf, sha256)?;
    let (summary, _) = metadata_records(path, &buf)?;
    for idx in &summary.attachment_indexes {
        if idx.name == "drape.ply" {
            let a = mcap::read::attachment(&buf, idx).map_err(|source| Error::Mcap {
                path: path.into(),
                source,
            })?;
            return Ok(Some(a.data.into_owned()));
        }
    }
    Ok(None)
}

/// The vertex positions of a drape's PLY (the binary little-endian layout that
/// `cloth_sim::Drape::write_ply_to` writes: x, y, z float and a uint label per vertex),
/// metres in the shard's world frame. `expected` is the garment instance's vertex count: a
/// file that claims another is refused before anything is read from it.
pub fn drape_vertices(path: &Path, ply: &[u8], expected: usize) -> Result<Vec<[f32; 3]>> {
    let bad = |message: String| Error::Dataset {
        path: path.into(),
        message: format!("drape.ply: {message}"),
    };
    const END: &[u8] = b"end_header\n";
    let head_len = ply
        .windows(END.len())
        .take(4096)
        .position(|w| w == END)
        .ok_or_else(|| bad("no end_header within its first 4 KiB".into()))?;
    let head = std::str::from_utf8(&ply[..head_len])
        .map_err(|_| bad("a header that is not text".into()))?;
    if !head.starts_with("ply\nformat binary_little_endian 1.0\n") {
        return Err(bad("not a binary little-endian PLY".into()));
    }
    let n: usize = head
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .and_then(|v| v.trim().parse().ok())
        .ok_or_else(|| bad("no vertex count".into()))?;
    if n != expected {
        return Err(bad(format!(
            "{n} vertices where the garment instance has {expected}"
        )));
    }
    const STRIDE: usize = 16;
    let body = &ply[head_len + END.len()..];
    if body.len() < n * STRIDE {
        return Err(bad(format!(
            "{} bytes of vertices for {n} vertices of {STRIDE} bytes",
            body.len()
        )));
    }
    let f = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let v: Vec<[f32; 3]> = body[..n * STRIDE]
        .chunks_exact(STRIDE)
        .map(|c| [f(&c[0..4]), f(&c[4..8]), f(&c[8..12])])
        .collect();
    if v.iter().flatten().any(|c| !c.is_finite()) {
        return Err(bad("a vertex that is not finite".into()));
    }
    Ok(v)
}

/// Reads a whole shard back, after checking every CRC in it.
pub fn read_shard(path: &Path) -> Result<Shard> {
    read_shard_checked(path, None)
}

/// Reads a whole shard back after checking every CRC in it and, when given, its SHA-256.
pub fn read_shard_checked(path: &Path, sha256: Option<&str>) -> Result<Shard> {
    let buf = crate::dataset::integrity::read_regular(path, crate::limits::MAX_SHARD_BYTES)?;
    crate::dataset::integrity::check_shard_bytes(path, &buf, sha256)?;
    let mcap_err = |source| Error::Mcap {
        path: path.into(),
        source,
    };
    let corrupt = |message: String| Error::Dataset {
        path: path.into(),
        message,
    };
    let (summary, metas) = metadata_records(path, &buf)?;
    let meta = shard_meta_of(path, &metas)?;
    let empty = BTreeMap::new();
    let view_meta = metas.get("drape.views").unwrap_or(&empty);
    let mut mesh_ply = None;
    for idx in &summary.attachment_indexes {
        if idx.name == "drape.ply" {
            mesh_ply = Some(
                mcap::read::attachment(&buf, idx)
                    .map_err(mcap_err)?
                    .data
                    .into_owned(),
            );
        }
    }

    let mut depth: BTreeMap<u32, Image> = BTreeMap::new();
    let mut mask: BTreeMap<u32, Image> = BTreeMap::new();
    let mut info: BTreeMap<u32, CameraInfo> = BTreeMap::new();
    let mut pose: BTreeMap<u32, PoseStamped> = BTreeMap::new();
    for (n, msg) in mcap::MessageStream::new(&buf)
        .map_err(mcap_err)?
        .enumerate()
    {
        let msg = msg.map_err(mcap_err)?;
        let topic = msg.channel.topic.as_str();
        let cdr = |source| Error::Cdr {
            path: path.into(),
            topic: topic.into(),
            index: n,
            source,
        };
        match topic {
            TOPIC_DEPTH => drop(depth.insert(msg.sequence, Image::decode(&msg.data).map_err(cdr)?)),
            TOPIC_MASK => drop(mask.insert(msg.sequence, Image::decode(&msg.data).map_err(cdr)?)),
            TOPIC_INFO => {
                drop(info.insert(msg.sequence, CameraInfo::decode(&msg.data).map_err(cdr)?))
            }
            TOPIC_POSE => {
                drop(pose.insert(msg.sequence, PoseStamped::decode(&msg.data).map_err(cdr)?))
            }
            _ => {}
        }
    }
    let mut views = Vec::with_capacity(depth.len());
    for (seq, d) in depth {
        let missing = |t: &str| corrupt(format!("view {seq} has a depth image but no {t} message"));
        let m = mask.remove(&seq).ok_or_else(|| missing(TOPIC_MASK))?;
        let ci = info.remove(&seq).ok_or_else(|| missing(TOPIC_INFO))?;
        let p = pose.remove(&seq).ok_or_else(|| missing(TOPIC_POSE))?;
        let pixels = d.width as usize * d.height as usize;
        if d.encoding != "32FC1" || d.data.len() != pixels * 4 || m.data.len() != pixels {
            return Err(corrupt(format!(
                "view {seq}: depth encoding {:?} with {} bytes and a mask of {} for {}×{}",
                d.encoding,
                d.data.len(),
                m.data.len(),
                d.width,
                d.height
            )));
        }
        let vm: serde_json::Value = view_meta
            .get(&format!("{seq:03}"))
            .and_then(|s| serde_json::from_str(s).ok())
            .unwrap_or_default();
        views.push(ViewRecord {
            intrinsics: Pinhole {
                width: d.width,
                height: d.height,
                fx: ci.k[0],
                fy: ci.k[4],
                cx: ci.k[2],
                cy: ci.k[5],
            },
            depth: d
                .data
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                .collect(),
            mask: m.data,
            position: p.position,
            orientation: p.orientation,
            height_group: vm["height_group"].as_u64().unwrap_or(0) as u8,
            azimuth_deg: vm["azimuth_deg"].as_f64().unwrap_or(0.0),
        });
    }
    Ok(Shard {
        meta,
        views,
        mesh_ply,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_drape_ply_reads_back_its_vertices_or_is_refused_by_name() {
        let g = cloth_sim::garment::template("towel", cloth_sim::Size::M, 0.05).unwrap();
        let cfg = cloth_sim::DrapeConfig {
            max_steps: 1,
            ..Default::default()
        };
        let d = cloth_sim::drape(&g, 1, &cloth_sim::Gripper::default_two_finger(), &cfg).unwrap();
        let mut good = Vec::new();
        d.write_ply_to(&mut good).unwrap();
        let (p, n) = (Path::new("s.mcap"), d.vertices.len());
        assert_eq!(drape_vertices(p, &good, n).unwrap(), d.vertices);
        let err = |b: &[u8], n: usize| drape_vertices(p, b, n).unwrap_err().to_string();
        let want = format!("{n} vertices where the garment instance has {}", n + 1);
        assert!(err(&good, n + 1).contains(&want));
        let head = good.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        assert!(err(&good[..head + 16 * n - 1], n).contains("bytes of vertices"));
        let ascii = b"ply\nformat ascii 1.0\nend_header\n";
        assert!(err(ascii, n).contains("not a binary little-endian PLY"));
        assert!(err(&[b'x'; 5000], n).contains("no end_header"));
        let mut nan = good.clone();
        nan[head..head + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        let e = err(&nan, n);
        assert!(e.contains("not finite") && e.contains("s.mcap"), "{e}");
    }
}
