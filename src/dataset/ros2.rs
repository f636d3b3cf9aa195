//! ROS 2 messages in CDR, the encoding MCAP's `ros2msg` profile uses.
//!
//! A small serializer and parser for exactly the messages drape writes and reads
//! (`sensor_msgs/msg/Image`, `sensor_msgs/msg/CameraInfo`, `geometry_msgs/msg/PoseStamped`,
//! `geometry_msgs/msg/PointStamped`, `tf2_msgs/msg/TFMessage`),
//! following OMG XCDR1 as ROS 2's rmw implementations emit it: a 4-byte encapsulation header
//! (`00 01 00 00`, little-endian CDR), then each primitive aligned to its own size relative to
//! the end of that header; strings as a u32 length that counts the trailing NUL, then the bytes
//! and the NUL; sequences as a u32 count then the elements; fixed arrays without a count.
//! No maintained CDR crate covers `ros2msg` schemas without a ROS install, so these ~200 lines
//! are written out and tested against the official Python reader (`mcap-ros2-support`).

use thiserror::Error;

/// A CDR payload that could not be parsed.
#[derive(Debug, Error, PartialEq)]
pub enum CdrError {
    #[error("CDR payload truncated at byte {offset} reading {what}")]
    Truncated { offset: usize, what: &'static str },
    #[error("CDR encapsulation {0:02x?} is not little-endian CDR (00 01)")]
    Encapsulation([u8; 2]),
    #[error("CDR string at byte {offset} is not valid UTF-8 or lacks its NUL")]
    BadString { offset: usize },
    #[error("CDR sequence of {count} {what}: the limit is {limit}")]
    TooMany {
        what: &'static str,
        count: u32,
        limit: u32,
    },
}

/// Little-endian CDR writer.
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    pub fn new() -> Self {
        Self {
            buf: vec![0x00, 0x01, 0x00, 0x00],
        }
    }
    fn align(&mut self, n: usize) {
        // Alignment is relative to the first byte after the encapsulation header.
        while !(self.buf.len() - 4).is_multiple_of(n) {
            self.buf.push(0);
        }
    }
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    pub fn bytes(&mut self, b: &[u8]) {
        self.u32(b.len() as u32);
        self.buf.extend_from_slice(b);
    }
    pub fn f64_seq(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        for &x in v {
            self.f64(x);
        }
    }
    pub fn f64_array(&mut self, v: &[f64]) {
        for &x in v {
            self.f64(x);
        }
    }
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Little-endian CDR reader over one payload.
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    pub fn new(buf: &'a [u8]) -> Result<Self, CdrError> {
        if buf.len() < 4 {
            return Err(CdrError::Truncated {
                offset: 0,
                what: "encapsulation header",
            });
        }
        if buf[0] != 0x00 || buf[1] != 0x01 {
            return Err(CdrError::Encapsulation([buf[0], buf[1]]));
        }
        Ok(Self { buf, pos: 4 })
    }
    fn align(&mut self, n: usize) {
        while !(self.pos - 4).is_multiple_of(n) {
            self.pos += 1;
        }
    }
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], CdrError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.buf.len());
        let end = end.ok_or(CdrError::Truncated {
            offset: self.pos,
            what,
        })?;
        let s = &self.buf[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    pub fn u8(&mut self) -> Result<u8, CdrError> {
        Ok(self.take(1, "u8")?[0])
    }
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        self.align(4);
        Ok(u32::from_le_bytes(self.take(4, "u32")?.try_into().unwrap()))
    }
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        self.align(4);
        Ok(i32::from_le_bytes(self.take(4, "i32")?.try_into().unwrap()))
    }
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        self.align(8);
        Ok(f64::from_le_bytes(self.take(8, "f64")?.try_into().unwrap()))
    }
    pub fn string(&mut self) -> Result<String, CdrError> {
        let n = self.u32()? as usize;
        let at = self.pos;
        let raw = self.take(n, "string")?;
        match raw.split_last() {
            Some((0, s)) => std::str::from_utf8(s)
                .map(str::to_owned)
                .map_err(|_| CdrError::BadString { offset: at }),
            None => Ok(String::new()),
            _ => Err(CdrError::BadString { offset: at }),
        }
    }
    pub fn bytes(&mut self) -> Result<&'a [u8], CdrError> {
        let n = self.u32()? as usize;
        self.take(n, "byte sequence")
    }
    pub fn f64_seq(&mut self) -> Result<Vec<f64>, CdrError> {
        let n = self.u32()? as usize;
        (0..n).map(|_| self.f64()).collect()
    }
    pub fn f64_array<const N: usize>(&mut self) -> Result<[f64; N], CdrError> {
        let mut out = [0.0; N];
        for x in &mut out {
            *x = self.f64()?;
        }
        Ok(out)
    }
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Header {
    pub sec: i32,
    pub nanosec: u32,
    pub frame_id: String,
}

impl Header {
    /// A header stamped `t_ns` nanoseconds after the epoch.
    pub fn at(t_ns: u64, frame_id: &str) -> Self {
        Self {
            sec: (t_ns / 1_000_000_000) as i32,
            nanosec: (t_ns % 1_000_000_000) as u32,
            frame_id: frame_id.into(),
        }
    }
    fn write(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
        w.string(&self.frame_id);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(Self {
            sec: r.i32()?,
            nanosec: r.u32()?,
            frame_id: r.string()?,
        })
    }
}

/// `sensor_msgs/msg/Image`.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Image {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    /// `32FC1` (metres), `16UC1` (millimetres) or `mono8`.
    pub encoding: String,
    pub is_bigendian: u8,
    pub step: u32,
    pub data: Vec<u8>,
}

impl Image {
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.header.write(&mut w);
        w.u32(self.height);
        w.u32(self.width);
        w.string(&self.encoding);
        w.u8(self.is_bigendian);
        w.u32(self.step);
        w.bytes(&self.data);
        w.finish()
    }
    pub fn decode(buf: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(buf)?;
        Ok(Self {
            header: Header::read(&mut r)?,
            height: r.u32()?,
            width: r.u32()?,
            encoding: r.string()?,
            is_bigendian: r.u8()?,
            step: r.u32()?,
            data: r.bytes()?.to_vec(),
        })
    }
}

/// `sensor_msgs/msg/CameraInfo` (plumb-bob model, no distortion for simulated views).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct CameraInfo {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub distortion_model: String,
    pub d: Vec<f64>,
    pub k: [f64; 9],
    pub r: [f64; 9],
    pub p: [f64; 12],
    pub binning_x: u32,
    pub binning_y: u32,
    /// x_offset, y_offset, height, width; do_rectify.
    pub roi: ([u32; 4], bool),
}

impl CameraInfo {
    /// A pinhole camera with focal lengths and principal point, no distortion.
    pub fn pinhole(
        header: Header,
        width: u32,
        height: u32,
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
    ) -> Self {
        Self {
            header,
            height,
            width,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
            k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
            binning_x: 0,
            binning_y: 0,
            roi: ([0; 4], false),
        }
    }
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.header.write(&mut w);
        w.u32(self.height);
        w.u32(self.width);
        w.string(&self.distortion_model);
        w.f64_seq(&self.d);
        w.f64_array(&self.k);
        w.f64_array(&self.r);
        w.f64_array(&self.p);
        w.u32(self.binning_x);
        w.u32(self.binning_y);
        for v in self.roi.0 {
            w.u32(v);
        }
        w.u8(self.roi.1 as u8);
        w.finish()
    }
    pub fn decode(buf: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(buf)?;
        Ok(Self {
            header: Header::read(&mut r)?,
            height: r.u32()?,
            width: r.u32()?,
            distortion_model: r.string()?,
            d: r.f64_seq()?,
            k: r.f64_array()?,
            r: r.f64_array()?,
            p: r.f64_array()?,
            binning_x: r.u32()?,
            binning_y: r.u32()?,
            roi: ([r.u32()?, r.u32()?, r.u32()?, r.u32()?], r.u8()? != 0),
        })
    }
}

/// `geometry_msgs/msg/PoseStamped`: position and unit quaternion (x, y, z, w).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PoseStamped {
    pub header: Header,
    pub position: [f64; 3],
    pub orientation: [f64; 4],
}

impl PoseStamped {
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.header.write(&mut w);
        w.f64_array(&self.position);
        w.f64_array(&self.orientation);
        w.finish()
    }
    pub fn decode(buf: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(buf)?;
        Ok(Self {
            header: Header::read(&mut r)?,
            position: r.f64_array()?,
            orientation: r.f64_array()?,
        })
    }
}

/// `geometry_msgs/msg/PointStamped`: a point in a frame.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PointStamped {
    pub header: Header,
    pub point: [f64; 3],
}

impl PointStamped {
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.header.write(&mut w);
        w.f64_array(&self.point);
        w.finish()
    }
    pub fn decode(buf: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(buf)?;
        Ok(Self {
            header: Header::read(&mut r)?,
            point: r.f64_array()?,
        })
    }
}

/// One `geometry_msgs/msg/TransformStamped`: `child_frame_id`'s pose in `header.frame_id`,
/// translation (m) and unit quaternion (x, y, z, w).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub translation: [f64; 3],
    pub rotation: [f64; 4],
}

/// The most transforms one `tf2_msgs/msg/TFMessage` may hold here (a robot's tree has tens).
pub const MAX_TRANSFORMS: u32 = 4096;

/// `tf2_msgs/msg/TFMessage`: a list of transforms.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TfMessage {
    pub transforms: Vec<TransformStamped>,
}

impl TfMessage {
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        w.u32(self.transforms.len() as u32);
        for t in &self.transforms {
            t.header.write(&mut w);
            w.string(&t.child_frame_id);
            w.f64_array(&t.translation);
            w.f64_array(&t.rotation);
        }
        w.finish()
    }
    pub fn decode(buf: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(buf)?;
        let n = r.u32()?;
        if n > MAX_TRANSFORMS {
            return Err(CdrError::TooMany {
                what: "transforms",
                count: n,
                limit: MAX_TRANSFORMS,
            });
        }
        let mut transforms = Vec::with_capacity(n as usize);
        for _ in 0..n {
            transforms.push(TransformStamped {
                header: Header::read(&mut r)?,
                child_frame_id: r.string()?,
                translation: r.f64_array()?,
                rotation: r.f64_array()?,
            });
        }
        Ok(Self { transforms })
    }
}

const SEP: &str =
    "================================================================================\n";

const HEADER_DEF: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const TIME_DEF: &str = "int32 sec\nuint32 nanosec\n";

/// The `ros2msg` schema text of a message: its definition, then each dependency after a
/// separator line and `MSG: pkg/Type`, the form rosbag2 writes and the MCAP readers parse.
pub fn schema(name: &str) -> Option<String> {
    let deps = |main: &str, deps: &[(&str, &str)]| {
        let mut s = main.to_string();
        for (n, d) in deps {
            s.push_str(SEP);
            s.push_str(&format!("MSG: {n}\n{d}"));
        }
        s
    };
    let header = [
        ("std_msgs/Header", HEADER_DEF),
        ("builtin_interfaces/Time", TIME_DEF),
    ];
    Some(match name {
        "sensor_msgs/msg/Image" => deps(
            "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n",
            &header,
        ),
        "sensor_msgs/msg/CameraInfo" => deps(
            "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nsensor_msgs/RegionOfInterest roi\n",
            &[
                header[0],
                header[1],
                (
                    "sensor_msgs/RegionOfInterest",
                    "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
                ),
            ],
        ),
        "geometry_msgs/msg/PoseStamped" => deps(
            "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
            &[
                header[0],
                header[1],
                (
                    "geometry_msgs/Pose",
                    "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
                ),
                ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
                (
                    "geometry_msgs/Quaternion",
                    "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
                ),
            ],
        ),
        "geometry_msgs/msg/PointStamped" => deps(
            "std_msgs/Header header\ngeometry_msgs/Point point\n",
            &[
                header[0],
                header[1],
                ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
            ],
        ),
        "tf2_msgs/msg/TFMessage" => deps(
            "geometry_msgs/TransformStamped[] transforms\n",
            &[
                (
                    "geometry_msgs/TransformStamped",
                    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
                ),
                header[0],
                header[1],
                (
                    "geometry_msgs/Transform",
                    "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
                ),
                ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
                (
                    "geometry_msgs/Quaternion",
                    "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
                ),
            ],
        ),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_round_trip_and_alignment() {
        let img = Image {
            header: Header::at(1_500_000_123, "camera"),
            height: 2,
            width: 3,
            encoding: "32FC1".into(),
            is_bigendian: 0,
            step: 12,
            data: (0..24).collect(),
        };
        let b = img.encode();
        // header(4) sec(4) nanosec(4) len(4) "camera\0"(7) pad(1) height(4) ...
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        assert_eq!(u32::from_le_bytes(b[12..16].try_into().unwrap()), 7);
        assert_eq!(Image::decode(&b).unwrap(), img);
    }

    #[test]
    fn camera_info_and_pose_round_trip() {
        let ci = CameraInfo::pinhole(Header::at(7, "cam"), 640, 480, 525.0, 525.0, 319.5, 239.5);
        assert_eq!(CameraInfo::decode(&ci.encode()).unwrap(), ci);
        let p = PoseStamped {
            header: Header::at(9, "world"),
            position: [1.0, 2.0, 3.0],
            orientation: [0.0, 0.0, 0.0, 1.0],
        };
        assert_eq!(PoseStamped::decode(&p.encode()).unwrap(), p);
    }

    #[test]
    fn truncated_payload_is_an_error() {
        let b = PoseStamped::default().encode();
        assert!(matches!(
            PoseStamped::decode(&b[..b.len() - 3]),
            Err(CdrError::Truncated { .. })
        ));
        assert!(matches!(
            Image::decode(&[1, 0, 0, 0]),
            Err(CdrError::Encapsulation(_))
        ));
    }
}
