//! Depth images from a real sensor: `.npy`, PNG16, a directory of them, or an MCAP recording —
//! with the camera's intrinsics and the message's frame id and time stamp where the source has
//! them.
//!
//! **Units.** `.npy` `float32`/`float64` arrays are metres; `uint16` arrays and 16-bit PNGs are
//! millimetres (the TUM RGB-D / Kinect convention); in MCAP `sensor_msgs/msg/Image`, `32FC1` is
//! metres and `16UC1` millimetres (REP 117). Zero, NaN and negative values are "no return".
//!
//! **Intrinsics** ([`super::camera`]). An MCAP recording's `sensor_msgs/msg/CameraInfo` on the
//! topic beside the image topic (`…/camera_info`), or on the topic [`ReadOptions::camera_info`]
//! names, gives each image the intrinsics of the CameraInfo logged nearest before it (the first
//! one for images logged before any). Plain files take them from [`ReadOptions::intrinsics`]
//! (`--intrinsics fx,fy,cx,cy` or a calibration file), which also overrides a recording's.
//! A frame left without is recognised with assumed intrinsics, and the answer says so.
//!
//! **Segmentation** ([`super::segment`]) is used when the input carries no object mask.
//!
//! **Other resolutions** need no reprojection: the crop is resized to a fixed size before dense
//! SIFT ([`super::view`]), and depth intensities use a metric mapping centred on the garment's
//! median depth; the metric extent divides by the frame's own focal lengths.

use super::camera::{Calibration, MIN_SIDE, Pinhole};
pub use super::segment::{SegmentConfig, segment};
use crate::dataset::ros2::{CameraInfo, Image};
use crate::error::{Error, IoContext, Result, input_err};
use std::path::{Path, PathBuf};

/// One depth frame in metres (NaN = no return), with an object mask when the source has one.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthImage {
    pub width: usize,
    pub height: usize,
    pub depth: Vec<f32>,
    pub mask: Option<Vec<u8>>,
    /// File (and message index) it came from.
    pub source: String,
    /// The camera's intrinsics, when the source gave them.
    pub camera: Option<FrameCamera>,
    /// The message's frame id and time stamp (ROS inputs).
    pub stamp: Option<Stamp>,
    /// Where the gripper holds the garment, camera frame, metres, when known.
    pub gripper: Option<[f64; 3]>,
    /// What the recording's TF tree says of this frame's camera.
    pub tf: Option<FrameTf>,
}

/// A frame's camera in the recording's TF tree.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameTf {
    /// Gravity in the camera frame: the tree root's −z (REP 103: z up).
    pub down: [f64; 3],
    /// The frame answers are also given in, and the transform from the camera frame to it.
    pub target: Option<(String, super::tf::Rigid)>,
}

/// A frame's intrinsics and where they came from.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FrameCamera {
    #[serde(flatten)]
    pub pinhole: Pinhole,
    /// `"CameraInfo on TOPIC"`, `"--intrinsics"` or the calibration file's path.
    pub source: String,
}

/// The `std_msgs/Header` of the message a frame came from.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Stamp {
    pub frame_id: String,
    /// Nanoseconds since the epoch (`sec · 10⁹ + nanosec`).
    pub stamp_ns: i64,
}

impl Stamp {
    fn of(h: &crate::dataset::ros2::Header) -> Self {
        Self {
            frame_id: h.frame_id.clone(),
            stamp_ns: h.sec as i64 * 1_000_000_000 + h.nanosec as i64,
        }
    }
}

/// How INPUT is read: the topics of an MCAP recording and intrinsics given by hand.
#[derive(Clone, Debug, Default)]
pub struct ReadOptions {
    /// The depth image topic of an MCAP input.
    pub topic: String,
    /// The CameraInfo topic (default: `camera_info` beside the image topic; a named topic must
    /// be in the recording).
    pub camera_info: Option<String>,
    /// Intrinsics for every frame, with where they came from (overrides a recording's).
    pub intrinsics: Option<(Calibration, String)>,
    /// The TF frame of the gripper's jaws in a recording with `/tf`: the gripper's position
    /// in each image's frame at its time.
    pub gripper_frame: Option<String>,
    /// A TF frame to give the answer in as well (the robot's base).
    pub target_frame: Option<String>,
}

impl ReadOptions {
    /// Reading `topic` with the recording's own CameraInfo.
    pub fn topic(topic: &str) -> Self {
        Self {
            topic: topic.into(),
            ..Self::default()
        }
    }
}

impl DepthImage {
    /// A frame without intrinsics, header or gripper position.
    pub fn new(width: usize, height: usize, depth: Vec<f32>, source: impl Into<String>) -> Self {
        Self {
            width,
            height,
            depth,
            mask: None,
            source: source.into(),
            camera: None,
            stamp: None,
            gripper: None,
            tf: None,
        }
    }

    /// The frame's intrinsics, or those assumed for it ([`Pinhole::assumed`]) and `true`.
    pub fn pinhole(&self) -> (Pinhole, bool) {
        match &self.camera {
            Some(c) => (c.pinhole, false),
            None => (Pinhole::assumed(self.width, self.height), true),
        }
    }
}

/// Why a frame shows nothing: an all-inf image is named as such, not as "all NaN".
pub const NO_VALID_DEPTH: &str =
    "no pixel has a valid depth (each is NaN, infinite, zero or negative)";

impl DepthImage {
    /// Checks the size and that some depth is valid.
    pub fn validate(&self) -> Result<()> {
        self.validate_shape()?;
        if !self.has_valid_depth() {
            return Err(input_err(&self.source, NO_VALID_DEPTH));
        }
        Ok(())
    }

    /// Whether any pixel has a depth (finite and positive).
    pub fn has_valid_depth(&self) -> bool {
        self.depth.iter().any(|d| d.is_finite() && *d > 0.0)
    }

    /// Checks the size only: a frame of the right size without any valid depth is one a
    /// recording may contain (the sensor saw nothing), skipped like a frame without a garment.
    pub fn validate_shape(&self) -> Result<()> {
        if self.width < MIN_SIDE || self.height < MIN_SIDE {
            return Err(input_err(
                &self.source,
                format!(
                    "image is {} × {} pixels; at least {MIN_SIDE} × {MIN_SIDE} are needed",
                    self.width, self.height
                ),
            ));
        }
        if self.depth.len() != self.width * self.height {
            return Err(input_err(
                &self.source,
                format!(
                    "{} depth values for a {} × {} image",
                    self.depth.len(),
                    self.width,
                    self.height
                ),
            ));
        }
        Ok(())
    }
}

/// The size of the largest `.npy` header read (numpy writes a few hundred bytes).
const MAX_NPY_HEADER: usize = 1 << 16;

/// What a `.npy` header says: element type, shape and where the data starts.
struct NpyHeader {
    descr: String,
    width: usize,
    height: usize,
    start: usize,
}

/// Parses a `.npy` header from the file's first bytes (`head`), checking the shape against
/// the pixel limit before any data is looked at.
fn npy_header(head: &[u8], path: &Path) -> Result<NpyHeader> {
    let bad = |r: String| input_err(path, r);
    if head.len() < 10 || &head[..6] != b"\x93NUMPY" {
        return Err(bad("not a .npy file (no \\x93NUMPY magic)".into()));
    }
    let (hlen, start) = match head[6] {
        1 => (u16::from_le_bytes([head[8], head[9]]) as usize, 10),
        2 | 3 if head.len() >= 12 => (
            u32::from_le_bytes([head[8], head[9], head[10], head[11]]) as usize,
            12,
        ),
        2 | 3 => return Err(bad("truncated .npy header".into())),
        v => return Err(bad(format!(".npy format version {v} is not 1, 2 or 3"))),
    };
    if hlen > MAX_NPY_HEADER {
        return Err(bad(format!(
            "the .npy header declares {hlen} bytes; the limit is {MAX_NPY_HEADER}"
        )));
    }
    let header = std::str::from_utf8(
        head.get(start..start + hlen)
            .ok_or_else(|| bad("truncated .npy header".into()))?,
    )
    .map_err(|_| bad("the .npy header is not text".into()))?;
    let field = |key: &str| -> Option<&str> {
        let at = header.find(&format!("'{key}'"))? + key.len() + 2;
        Some(header[at..].trim_start().strip_prefix(':')?.trim_start())
    };
    let descr = field("descr")
        .and_then(|s| s.strip_prefix('\''))
        .and_then(|s| s.split('\'').next())
        .ok_or_else(|| bad("no 'descr' in the .npy header".into()))?;
    if field("fortran_order").is_some_and(|s| s.starts_with("True")) {
        return Err(bad(
            "Fortran-ordered arrays are not supported; save with np.ascontiguousarray".into(),
        ));
    }
    let shape_s = field("shape")
        .and_then(|s| s.strip_prefix('('))
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| bad("no 'shape' in the .npy header".into()))?;
    let shape: Vec<usize> = shape_s
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| bad(format!("shape ({shape_s}) is not a tuple of integers")))?;
    let [height, width] = shape[..] else {
        return Err(bad(format!(
            "array has shape ({shape_s}); a depth image is 2-D (height, width)"
        )));
    };
    // Checked: a product that wrapped around read as a tiny image.
    crate::config_check::pixels(width, height).map_err(bad)?;
    Ok(NpyHeader {
        descr: descr.to_string(),
        width,
        height,
        start: start + hlen,
    })
}

/// Reads a `.npy` depth array (2-D, C order; `<f4`/`<f8` metres, `<u2` millimetres).
pub fn read_npy(path: &Path) -> Result<DepthImage> {
    let bytes = crate::dataset::integrity::read_regular(path, crate::limits::MAX_IMAGE_FILE_BYTES)?;
    decode_npy(&bytes, path, path.display().to_string())
}

/// Reads the next `.npy` array of a stream of them (complete files back to back, as
/// `np.save` writes them one after another to one file object); `None` at the stream's end.
/// The header's shape is checked against the pixel limit before the data is read.
pub fn read_npy_from(r: &mut impl std::io::Read, source: &str) -> Result<Option<DepthImage>> {
    let path = Path::new(source);
    let mut head = vec![0u8; 10];
    let mut got = 0;
    while got < 10 {
        match r.read(&mut head[got..]).at(path)? {
            0 if got == 0 => return Ok(None),
            0 => return Err(input_err(path, "the stream ends inside a .npy header")),
            n => got += n,
        }
    }
    let extra = match head[6] {
        2 | 3 => 2,
        _ => 0,
    };
    let mut rest = vec![0u8; extra];
    r.read_exact(&mut rest).at(path)?;
    head.extend_from_slice(&rest);
    let hlen = if extra == 0 {
        u16::from_le_bytes([head[8], head[9]]) as usize
    } else {
        u32::from_le_bytes([head[8], head[9], head[10], head[11]]) as usize
    };
    if hlen > MAX_NPY_HEADER {
        return Err(input_err(
            path,
            format!("the .npy header declares {hlen} bytes; the limit is {MAX_NPY_HEADER}"),
        ));
    }
    let mut h = vec![0u8; hlen];
    r.read_exact(&mut h).at(path)?;
    head.extend_from_slice(&h);
    let hdr = npy_header(&head, path)?;
    let item = match hdr.descr.as_str() {
        "<f4" | "=f4" => 4,
        "<f8" | "=f8" => 8,
        "<u2" | "=u2" => 2,
        _ => 1,
    };
    let mut data = vec![0u8; hdr.width * hdr.height * item];
    r.read_exact(&mut data)
        .map_err(|_| input_err(path, "the stream ends inside a .npy array"))?;
    head.extend_from_slice(&data);
    decode_npy(&head, path, source.to_string()).map(Some)
}

/// Decodes a whole `.npy` file's bytes.
fn decode_npy(bytes: &[u8], path: &Path, source: String) -> Result<DepthImage> {
    let NpyHeader {
        descr,
        width,
        height,
        start,
    } = npy_header(bytes, path)?;
    let data = &bytes[start..];
    let n = width * height;
    let depth: Vec<f32> = match descr.as_str() {
        "<f4" | "=f4" => check_len(data, n * 4, path)?
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect(),
        "<f8" | "=f8" => check_len(data, n * 8, path)?
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f32)
            .collect(),
        "<u2" | "=u2" => check_len(data, n * 2, path)?
            .chunks_exact(2)
            .map(|b| mm(u16::from_le_bytes([b[0], b[1]])))
            .collect(),
        d => {
            return Err(input_err(
                path,
                format!(
                    "dtype {d:?} is not float32/float64 (metres) or uint16 (millimetres), little-endian"
                ),
            ));
        }
    };
    let depth = depth
        .into_iter()
        .map(|d| {
            if d.is_finite() && d > 0.0 {
                d
            } else {
                f32::NAN
            }
        })
        .collect();
    Ok(DepthImage {
        width,
        height,
        depth,
        mask: None,
        source,
        camera: None,
        stamp: None,
        gripper: None,
        tf: None,
    })
}

/// A depth image file's width and height from its header alone (`.npy` or PNG), each checked
/// against the pixel limit: what a directory's frames will need, known before any is decoded.
pub fn frame_dimensions(path: &Path) -> Result<(usize, usize)> {
    crate::dataset::integrity::regular_file(path)?;
    if has_extension(path, "npy") {
        use std::io::Read;
        let mut head = Vec::new();
        std::fs::File::open(path)
            .at(path)?
            .take((12 + MAX_NPY_HEADER) as u64)
            .read_to_end(&mut head)
            .at(path)?;
        let h = npy_header(&head, path)?;
        return Ok((h.width, h.height));
    }
    png_dimensions(path)
}

/// A PNG's width and height from its header (IHDR), checked against the pixel limit.
fn png_dimensions(path: &Path) -> Result<(usize, usize)> {
    let (w, h) = image::ImageReader::open(path)
        .at(path)?
        .with_guessed_format()
        .at(path)?
        .into_dimensions()
        .map_err(|e| input_err(path, format!("not a readable PNG: {e}")))?;
    let (w, h) = (w as usize, h as usize);
    crate::config_check::pixels(w, h).map_err(|m| input_err(path, m))?;
    Ok((w, h))
}

fn check_len<'a>(data: &'a [u8], need: usize, path: &Path) -> Result<&'a [u8]> {
    if data.len() < need {
        return Err(input_err(
            path,
            format!(
                "{} data bytes for an array needing {need} (truncated?)",
                data.len()
            ),
        ));
    }
    Ok(&data[..need])
}

fn mm(v: u16) -> f32 {
    if v == 0 { f32::NAN } else { v as f32 / 1000.0 }
}

/// Reads a 16-bit grayscale PNG in millimetres.
pub fn read_png16(path: &Path) -> Result<DepthImage> {
    let md = crate::dataset::integrity::regular_file(path)?;
    if md.len() > crate::limits::MAX_IMAGE_FILE_BYTES {
        return Err(input_err(
            path,
            format!(
                "{} bytes; the limit for a depth image file is {}",
                md.len(),
                crate::limits::MAX_IMAGE_FILE_BYTES
            ),
        ));
    }
    // The header's size is checked before any pixel is decoded.
    png_dimensions(path)?;
    let img = image::open(path).map_err(|e| input_err(path, format!("not a readable PNG: {e}")))?;
    match img {
        image::DynamicImage::ImageLuma16(g) => {
            let (w, h) = g.dimensions();
            Ok(DepthImage {
                width: w as usize,
                height: h as usize,
                depth: g.into_raw().into_iter().map(mm).collect(),
                mask: None,
                source: path.display().to_string(),
                camera: None,
                stamp: None,
                gripper: None,
                tf: None,
            })
        }
        other => Err(input_err(
            path,
            format!(
                "PNG colour type {:?}; a depth PNG is 16-bit grayscale in millimetres",
                other.color()
            ),
        )),
    }
}

/// Decodes one `sensor_msgs/msg/Image` depth message.
pub fn decode_depth_message(img: &Image, source: &str) -> Result<DepthImage> {
    let (w, h, step) = (img.width as usize, img.height as usize, img.step as usize);
    crate::config_check::pixels(w, h).map_err(|m| input_err(source, m))?;
    let bpp = match img.encoding.as_str() {
        "16UC1" | "mono16" => 2,
        "32FC1" => 4,
        e => {
            return Err(input_err(
                source,
                format!(
                    "image encoding {e:?} is not a depth encoding (16UC1 millimetres or 32FC1 metres)"
                ),
            ));
        }
    };
    if step < w * bpp || img.data.len() < step * h.saturating_sub(1) + w * bpp {
        return Err(input_err(
            source,
            format!(
                "{} data bytes with step {step} for a {w} × {h} {} image",
                img.data.len(),
                img.encoding
            ),
        ));
    }
    let be = img.is_bigendian != 0;
    let mut depth = Vec::with_capacity(w * h);
    for y in 0..h {
        let row = &img.data[y * step..y * step + w * bpp];
        for b in row.chunks_exact(bpp) {
            depth.push(if bpp == 2 {
                mm(if be {
                    u16::from_be_bytes([b[0], b[1]])
                } else {
                    u16::from_le_bytes([b[0], b[1]])
                })
            } else {
                let a: [u8; 4] = b.try_into().unwrap();
                let d = if be {
                    f32::from_be_bytes(a)
                } else {
                    f32::from_le_bytes(a)
                };
                if d.is_finite() && d > 0.0 {
                    d
                } else {
                    f32::NAN
                }
            });
        }
    }
    Ok(DepthImage {
        width: w,
        height: h,
        depth,
        mask: None,
        source: source.into(),
        camera: None,
        stamp: Some(Stamp::of(&img.header)),
        gripper: None,
        tf: None,
    })
}

/// The CameraInfo topic beside an image topic: `/camera/depth/image_rect_raw` →
/// `/camera/depth/camera_info`.
pub fn sibling_camera_info(topic: &str) -> String {
    match topic.rsplit_once('/') {
        Some((parent, _)) => format!("{parent}/camera_info"),
        None => "camera_info".into(),
    }
}

/// Reads every depth image on `topic` of an MCAP file (ROS 2 CDR), in log-time order, each with
/// the intrinsics of the recording's CameraInfo beside it.
pub fn read_mcap(path: &Path, topic: &str) -> Result<Vec<DepthImage>> {
    read_mcap_with(path, &ReadOptions::topic(topic))
}

/// The schema name of a channel, for messages.
fn schema_name<'a>(c: &'a mcap::Channel<'_>) -> &'a str {
    c.schema
        .as_ref()
        .map(|s| s.name.as_str())
        .unwrap_or("no schema")
}

/// Checks that `topic` carries ROS 2 CDR messages of type `want`.
fn check_channel(path: &Path, c: &mcap::Channel<'_>, want: &str) -> Result<()> {
    if let Some(s) = &c.schema
        && s.name != want
    {
        return Err(input_err(
            path,
            format!("topic {} carries {}, not {want}", c.topic, s.name),
        ));
    }
    if c.message_encoding != "cdr" {
        return Err(input_err(
            path,
            format!(
                "topic {} is encoded as {:?}, not ROS 2 CDR",
                c.topic, c.message_encoding
            ),
        ));
    }
    Ok(())
}

/// Gives frame `f` (logged at `t`) its gripper position, gravity and target frame from the
/// recording's TF tree, when it has one.
fn place_in_tree(
    f: &mut DepthImage,
    tree: &super::tf::TfTree,
    t: u64,
    opts: &ReadOptions,
) -> Result<()> {
    if tree.is_empty() {
        if opts.gripper_frame.is_some() || opts.target_frame.is_some() {
            return Err(input_err(
                &f.source,
                "--gripper-frame / --target-frame need a TF tree: the recording has no /tf or /tf_static",
            ));
        }
        return Ok(());
    }
    let cam = f
        .stamp
        .as_ref()
        .map(|s| s.frame_id.clone())
        .unwrap_or_default();
    let missing = |frame: &str| {
        input_err(
            &f.source,
            format!(
                "TF has no transform between the image's frame {cam:?} and {frame:?} at {t} ns"
            ),
        )
    };
    if let Some(g) = &opts.gripper_frame {
        let r = tree.lookup(&cam, g, t).ok_or_else(|| missing(g))?;
        f.gripper = Some(r.apply([0.0; 3]));
    }
    let target = match &opts.target_frame {
        Some(name) => Some((
            name.clone(),
            tree.lookup(name, &cam, t).ok_or_else(|| missing(name))?,
        )),
        None => None,
    };
    // Gravity: the root's −z, wherever the camera's chain ends.
    let down = tree
        .root_of(&cam, t)
        .map(|to_root| to_root.inverse().rotate([0.0, 0.0, -1.0]));
    if let Some(down) = down {
        f.tf = Some(FrameTf { down, target });
    }
    Ok(())
}

/// [`read_mcap`] with the CameraInfo topic and intrinsics of `opts`.
pub fn read_mcap_with(path: &Path, opts: &ReadOptions) -> Result<Vec<DepthImage>> {
    let topic = opts.topic.as_str();
    let info_topic = opts
        .camera_info
        .clone()
        .unwrap_or_else(|| sibling_camera_info(topic));
    let buf = crate::dataset::integrity::read_regular(path, crate::limits::MAX_SHARD_BYTES)?;
    // Every CRC and declared size first: the message stream would allocate whatever size a
    // damaged chunk header declares.
    crate::dataset::integrity::verify_mcap(&buf)
        .map_err(|e| input_err(path, format!("not a readable MCAP file: {e}")))?;
    let stream = mcap::MessageStream::new(&buf)
        .map_err(|e| input_err(path, format!("not a readable MCAP file: {e}")))?;
    let mut topics = std::collections::BTreeSet::new();
    let mut out: Vec<(u64, DepthImage)> = Vec::new();
    let mut infos: Vec<(u64, Calibration)> = Vec::new();
    let mut tree = super::tf::TfTree::default();
    let mut pixels = 0usize;
    for (i, m) in stream.enumerate() {
        let m = m.map_err(|e| input_err(path, format!("MCAP message {i}: {e}")))?;
        if m.channel.topic == "/tf" || m.channel.topic == "/tf_static" {
            read_tf(path, &m, i, &mut tree)?;
            continue;
        }
        if m.channel.topic == info_topic {
            read_camera_info(path, &m, &mut infos)?;
            continue;
        }
        if m.channel.topic != topic {
            topics.insert(format!("{} ({})", m.channel.topic, schema_name(&m.channel)));
            continue;
        }
        check_channel(path, &m.channel, "sensor_msgs/msg/Image")?;
        let source = format!("{}#{topic}[{}]", path.display(), out.len());
        if out.len() == crate::limits::MAX_FRAMES {
            return Err(input_err(
                path,
                format!(
                    "more than {0} depth images on topic {topic}; the limit for one grasp is {0} frames",
                    crate::limits::MAX_FRAMES
                ),
            ));
        }
        let img = Image::decode(&m.data)
            .map_err(|e| input_err(&source, format!("bad sensor_msgs/msg/Image: {e}")))?;
        // The message's own size first: decoding allocates its pixels.
        pixels += (img.width as usize).saturating_mul(img.height as usize);
        if pixels > crate::limits::MAX_INPUT_PIXELS {
            return Err(input_err(
                &source,
                format!(
                    "the frames up to this one hold {pixels} pixels; the limit for one grasp is {}",
                    crate::limits::MAX_INPUT_PIXELS
                ),
            ));
        }
        out.push((m.log_time, decode_depth_message(&img, &source)?));
    }
    if out.is_empty() {
        return Err(input_err(
            path,
            format!(
                "no message on topic {topic}; topics in the file: {}",
                if topics.is_empty() {
                    "none".into()
                } else {
                    topics.into_iter().collect::<Vec<_>>().join(", ")
                }
            ),
        ));
    }
    if infos.is_empty() && opts.camera_info.is_some() && opts.intrinsics.is_none() {
        return Err(input_err(
            path,
            format!(
                "no message on the CameraInfo topic {info_topic}; topics in the file: {}",
                topics.into_iter().collect::<Vec<_>>().join(", ")
            ),
        ));
    }
    out.sort_by_key(|(t, _)| *t);
    infos.sort_by_key(|(t, _)| *t);
    tree.finish();
    let mut frames = Vec::with_capacity(out.len());
    for (t, mut f) in out {
        place_in_tree(&mut f, &tree, t, opts)?;
        // The CameraInfo logged last at or before the image, else the first after it.
        let at = infos.partition_point(|(ti, _)| *ti <= t);
        if let Some((_, cal)) = infos.get(at.saturating_sub(1)) {
            let src = format!("CameraInfo on {info_topic}");
            cal.check_frame(&src, &f.source, f.width, f.height)?;
            f.camera = Some(FrameCamera {
                pinhole: cal.pinhole,
                source: src,
            });
        }
        frames.push(f);
    }
    Ok(frames)
}

/// A `/tf` or `/tf_static` message (message `i` of the file) added to the TF tree.
fn read_tf(
    path: &Path,
    m: &mcap::Message<'_>,
    i: usize,
    tree: &mut super::tf::TfTree,
) -> Result<()> {
    check_channel(path, &m.channel, "tf2_msgs/msg/TFMessage")?;
    let src = format!("{}#{}[{i}]", path.display(), m.channel.topic);
    let msg = crate::dataset::ros2::TfMessage::decode(&m.data)
        .map_err(|e| input_err(&src, format!("bad tf2_msgs/msg/TFMessage: {e}")))?;
    for t in &msg.transforms {
        tree.add(m.log_time, t, m.channel.topic == "/tf_static")
            .map_err(|e| input_err(&src, e))?;
    }
    Ok(())
}

/// A CameraInfo message read as a calibration, stamped with its log time.
fn read_camera_info(
    path: &Path,
    m: &mcap::Message<'_>,
    infos: &mut Vec<(u64, Calibration)>,
) -> Result<()> {
    check_channel(path, &m.channel, "sensor_msgs/msg/CameraInfo")?;
    let src = format!("{}#{}[{}]", path.display(), m.channel.topic, infos.len());
    if infos.len() == crate::limits::MAX_FRAMES {
        return Err(input_err(
            &src,
            format!(
                "more than {} CameraInfo messages; the limit is one per frame",
                crate::limits::MAX_FRAMES
            ),
        ));
    }
    let info = CameraInfo::decode(&m.data)
        .map_err(|e| input_err(&src, format!("bad sensor_msgs/msg/CameraInfo: {e}")))?;
    let cal = super::camera::from_camera_info(&info).map_err(|e| input_err(&src, e))?;
    infos.push((m.log_time, cal));
    Ok(())
}

/// Whether `p`'s extension is `ext` (any case).
fn has_extension(p: &Path, ext: &str) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

fn is_image(p: &Path) -> bool {
    has_extension(p, "npy") || has_extension(p, "png")
}

/// Reads INPUT: one `.npy` / `.png`, an `.mcap` (with `topic`), or a directory of `.npy`/`.png`
/// files (sorted by name). The frames of one INPUT are one grasp.
pub fn read_input(path: &Path, topic: &str) -> Result<Vec<DepthImage>> {
    read_input_with(path, &ReadOptions::topic(topic))
}

/// [`read_input`] with the CameraInfo topic and intrinsics of `opts`.
pub fn read_input_with(path: &Path, opts: &ReadOptions) -> Result<Vec<DepthImage>> {
    let mut frames = if path.is_dir() {
        read_directory(path)?
    } else {
        read_file(path, opts)?
    };
    // One frame must be usable; of several, those without any valid depth are skipped (with a
    // warning) by recognition, like those without a garment in range.
    match &frames[..] {
        [f] => f.validate()?,
        _ => {
            for f in &frames {
                f.validate_shape()?;
            }
        }
    }
    if let Some((cal, src)) = &opts.intrinsics {
        for f in &mut frames {
            cal.check_frame(src, &f.source, f.width, f.height)?;
            f.camera = Some(FrameCamera {
                pinhole: cal.pinhole,
                source: src.clone(),
            });
        }
    }
    Ok(frames)
}

/// The frames of a directory, one file at a time: the frame count and every file's header
/// are checked against [`MAX_FRAMES`](crate::limits::MAX_FRAMES) and
/// [`MAX_INPUT_PIXELS`](crate::limits::MAX_INPUT_PIXELS) before any frame is decoded.
fn read_directory(path: &Path) -> Result<Vec<DepthImage>> {
    use crate::limits::{MAX_FRAMES, MAX_INPUT_PIXELS};
    let mut files: Vec<PathBuf> = Vec::new();
    for e in std::fs::read_dir(path).at(path)? {
        let p = e.at(path)?.path();
        if p.is_file() && is_image(&p) {
            files.push(p);
            if files.len() > MAX_FRAMES {
                return Err(input_err(
                    path,
                    format!(
                        "more than {MAX_FRAMES} depth images; the limit for one grasp is {MAX_FRAMES} frames"
                    ),
                ));
            }
        }
    }
    files.sort();
    if files.is_empty() {
        return Err(input_err(
            path,
            "the directory holds no .npy or .png depth image",
        ));
    }
    let mut total = 0usize;
    for f in &files {
        let (w, h) = frame_dimensions(f)?;
        total += w * h;
        if total > MAX_INPUT_PIXELS {
            return Err(input_err(
                f,
                format!(
                    "the frames up to this one hold {total} pixels; the limit for one grasp is {MAX_INPUT_PIXELS}"
                ),
            ));
        }
    }
    files
        .iter()
        .map(|f| {
            if has_extension(f, "npy") {
                read_npy(f)
            } else {
                read_png16(f)
            }
        })
        .collect()
}

fn read_file(path: &Path, opts: &ReadOptions) -> Result<Vec<DepthImage>> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("npy") => Ok(vec![read_npy(path)?]),
        Some("png") => Ok(vec![read_png16(path)?]),
        Some("mcap") => read_mcap_with(path, opts),
        _ if !path.exists() => Err(Error::Io {
            path: path.into(),
            source: std::io::Error::from(std::io::ErrorKind::NotFound),
        }),
        _ => Err(input_err(
            path,
            "unknown input type: expected .npy, .png, .mcap or a directory",
        )),
    }
}

/// Writes a depth image (metres) as a `.npy` float32 array — for tests and for exporting views.
pub fn write_npy_f32(path: &Path, width: usize, height: usize, depth: &[f32]) -> Result<()> {
    let mut header =
        format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({height}, {width}), }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    for d in depth {
        bytes.extend_from_slice(&d.to_le_bytes());
    }
    crate::dataset::write_atomic(path, &bytes)
}

/// Writes a depth image (metres) as a 16-bit PNG in millimetres (0 = no return).
pub fn write_png16(path: &Path, width: usize, height: usize, depth: &[f32]) -> Result<()> {
    let px: Vec<u16> = depth
        .iter()
        .map(|&d| {
            if d.is_finite() && d > 0.0 {
                (d * 1000.0).round().min(65535.0) as u16
            } else {
                0
            }
        })
        .collect();
    let img = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(width as u32, height as u32, px)
        .ok_or_else(|| input_err(path, "size mismatch"))?;
    img.save(path)
        .map_err(|e| input_err(path, format!("cannot write PNG: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stream_of_npy_frames_reads_frame_by_frame() {
        let dir = std::env::temp_dir().join(format!("drape-stream-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut stream = Vec::new();
        for k in 0..3 {
            let p = dir.join(format!("{k}.npy"));
            let depth: Vec<f32> = (0..40 * 33).map(|i| 0.5 + (i + k) as f32 * 1e-3).collect();
            write_npy_f32(&p, 40, 33, &depth).unwrap();
            stream.extend(std::fs::read(&p).unwrap());
        }
        let mut r = std::io::Cursor::new(&stream);
        for k in 0..3 {
            let f = read_npy_from(&mut r, &format!("stdin[{k}]"))
                .unwrap()
                .unwrap();
            assert_eq!(
                (f.width, f.height, f.source.as_str()),
                (40, 33, format!("stdin[{k}]").as_str())
            );
            assert_eq!(f.depth[0], 0.5 + k as f32 * 1e-3);
        }
        assert!(read_npy_from(&mut r, "end").unwrap().is_none());
        // A stream cut inside a frame's data or header is an error, not a shorter frame.
        let mut cut = std::io::Cursor::new(&stream[..stream.len() - 7]);
        read_npy_from(&mut cut, "a").unwrap();
        read_npy_from(&mut cut, "b").unwrap();
        assert!(read_npy_from(&mut cut, "c").is_err());
        assert!(read_npy_from(&mut std::io::Cursor::new(&stream[..5]), "d").is_err());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn npy_and_png_round_trip_in_metres() {
        let dir = std::env::temp_dir().join(format!("drape-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (w, h) = (33, 34);
        let depth: Vec<f32> = (0..w * h)
            .map(|i| {
                if i % 5 == 0 {
                    f32::NAN
                } else {
                    0.8 + 0.001 * i as f32
                }
            })
            .collect();
        let p = dir.join("a.npy");
        write_npy_f32(&p, w, h, &depth).unwrap();
        let r = read_npy(&p).unwrap();
        assert_eq!((r.width, r.height), (w, h));
        assert!(
            r.depth
                .iter()
                .zip(&depth)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        let q = dir.join("a.png");
        write_png16(&q, w, h, &depth).unwrap();
        let r = read_png16(&q).unwrap();
        for (a, b) in r.depth.iter().zip(&depth) {
            assert!(a.is_nan() == b.is_nan() && (a.is_nan() || (a - b).abs() <= 0.0005 + 1e-6));
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
