//! The ROS 2 messages the wheelchair exchanges, field for field as their `.msg` files define
//! them (ROS names, ROS units: metres, radians, seconds), with their CDR encoding and their
//! RIHS01 type hashes (REP 2016).
//!
//! Each message implements [`Message`]: `Msg::decode(bytes) -> Result<Msg, CdrError>` reads a
//! whole payload (header included) and never panics or allocates more than the payload
//! holds; `msg.encode()` writes one. The golden-byte tests (`tests/golden.rs`) check both
//! directions against payloads and hashes computed by an independent implementation (the
//! `rosbags` Python package).

use crate::cdr::{CdrError, CdrReader, CdrWriter};

/// A message type as rmw_zenoh names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MessageType {
    /// `package/msg/Name`, e.g. `sensor_msgs/msg/LaserScan`
    pub name: &'static str,
    /// the RIHS01 hash of its type description, `RIHS01_` and 64 hex digits
    pub hash: &'static str,
}

impl MessageType {
    /// The DDS-style name that rmw_zenoh puts in keys and tokens:
    /// `sensor_msgs/msg/LaserScan` → `sensor_msgs::msg::dds_::LaserScan_`.
    pub fn dds_name(&self) -> String {
        match self.name.rsplit_once('/') {
            Some((namespace, short)) => {
                format!("{}::dds_::{short}_", namespace.replace('/', "::"))
            }
            None => format!("{}_", self.name),
        }
    }
}

/// A ROS 2 message with its CDR encoding.
pub trait Message: Sized {
    const TYPE: MessageType;

    /// Writes the fields (after the encapsulation header).
    fn write(&self, w: &mut CdrWriter);

    /// Reads the fields (after the encapsulation header).
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError>;

    /// The CDR payload, encapsulation header included.
    fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.write(&mut w);
        w.finish()
    }

    /// Reads a whole CDR payload.
    fn decode(bytes: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(bytes)?;
        Self::read(&mut r)
    }
}

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds (on the publisher's clock).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// From nanoseconds since the epoch (saturating at the ends of the `i32` range).
    pub fn from_nanos(ns: i64) -> Self {
        let sec = ns.div_euclid(1_000_000_000);
        let nanosec = ns.rem_euclid(1_000_000_000) as u32;
        match i32::try_from(sec) {
            Ok(sec) => Self { sec, nanosec },
            Err(_) if sec < 0 => Self {
                sec: i32::MIN,
                nanosec: 0,
            },
            Err(_) => Self {
                sec: i32::MAX,
                nanosec: 999_999_999,
            },
        }
    }

    /// Nanoseconds since the epoch.
    pub fn as_nanos(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }

    /// Whether the stamp was left unset (all zero), as simple publishers do.
    pub fn is_zero(&self) -> bool {
        self.sec == 0 && self.nanosec == 0
    }

    fn write(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            sec: r.i32("stamp.sec")?,
            nanosec: r.u32("stamp.nanosec")?,
        })
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Header {
    fn write(&self, w: &mut CdrWriter) {
        self.stamp.write(w);
        w.string(&self.frame_id);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            stamp: Time::read(r)?,
            frame_id: r.string("header.frame_id")?,
        })
    }
}

/// `geometry_msgs/msg/Vector3` (also the layout of `Point`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Vector3 {
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }

    fn write(&self, w: &mut CdrWriter) {
        w.f64(self.x);
        w.f64(self.y);
        w.f64(self.z);
    }

    fn read(r: &mut CdrReader<'_>, what: &'static str) -> Result<Self, CdrError> {
        Ok(Self {
            x: r.f64(what)?,
            y: r.f64(what)?,
            z: r.f64(what)?,
        })
    }
}

/// `geometry_msgs/msg/Quaternion` (x, y, z, w; identity is w = 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Quaternion {
    pub const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// A rotation of `yaw_rad` about z.
    pub fn from_yaw(yaw_rad: f64) -> Self {
        let (s, c) = (yaw_rad / 2.0).sin_cos();
        Self {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }

    fn write(&self, w: &mut CdrWriter) {
        w.f64(self.x);
        w.f64(self.y);
        w.f64(self.z);
        w.f64(self.w);
    }

    fn read(r: &mut CdrReader<'_>, what: &'static str) -> Result<Self, CdrError> {
        Ok(Self {
            x: r.f64(what)?,
            y: r.f64(what)?,
            z: r.f64(what)?,
            w: r.f64(what)?,
        })
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

impl Pose {
    fn write(&self, w: &mut CdrWriter) {
        self.position.write(w);
        self.orientation.write(w);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            position: Vector3::read(r, "pose.position")?,
            orientation: Quaternion::read(r, "pose.orientation")?,
        })
    }
}

/// `geometry_msgs/msg/Twist`: `linear` in m/s, `angular` in rad/s, in the child frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

impl Twist {
    /// A planar command: `v` forward, `w` counter-clockwise.
    pub const fn planar(v_mps: f64, w_radps: f64) -> Self {
        Self {
            linear: Vector3::new(v_mps, 0.0, 0.0),
            angular: Vector3::new(0.0, 0.0, w_radps),
        }
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            linear: Vector3::read(r, "twist.linear")?,
            angular: Vector3::read(r, "twist.angular")?,
        })
    }
}

impl Message for Twist {
    const TYPE: MessageType = MessageType {
        name: "geometry_msgs/msg/Twist",
        hash: "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
    };

    fn write(&self, w: &mut CdrWriter) {
        self.linear.write(w);
        self.angular.write(w);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Self::read_fields(r)
    }
}

/// `geometry_msgs/msg/TwistStamped` (what Jazzy's `diff_drive_controller` subscribes).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TwistStamped {
    pub header: Header,
    pub twist: Twist,
}

impl Message for TwistStamped {
    const TYPE: MessageType = MessageType {
        name: "geometry_msgs/msg/TwistStamped",
        hash: "RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64",
    };

    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        self.twist.write(w);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            twist: Twist::read_fields(r)?,
        })
    }
}

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    /// row-major 6×6 over (x, y, z, rot x, rot y, rot z)
    pub covariance: [f64; 36],
}

impl Default for PoseWithCovariance {
    fn default() -> Self {
        Self {
            pose: Pose::default(),
            covariance: [0.0; 36],
        }
    }
}

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    pub covariance: [f64; 36],
}

impl Default for TwistWithCovariance {
    fn default() -> Self {
        Self {
            twist: Twist::default(),
            covariance: [0.0; 36],
        }
    }
}

/// `nav_msgs/msg/Odometry`: the pose of `child_frame_id` in `header.frame_id` (REP 105: the
/// base in `odom`), and its velocity in `child_frame_id`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}

impl Message for Odometry {
    const TYPE: MessageType = MessageType {
        name: "nav_msgs/msg/Odometry",
        hash: "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
    };

    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.string(&self.child_frame_id);
        self.pose.pose.write(w);
        w.f64_array(&self.pose.covariance);
        self.twist.twist.write(w);
        w.f64_array(&self.twist.covariance);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        let header = Header::read(r)?;
        let child_frame_id = r.string("child_frame_id")?;
        let pose = Pose::read(r)?;
        let pose_covariance = r.f64_array("pose.covariance")?;
        let twist = Twist::read_fields(r)?;
        let twist_covariance = r.f64_array("twist.covariance")?;
        Ok(Self {
            header,
            child_frame_id,
            pose: PoseWithCovariance {
                pose,
                covariance: pose_covariance,
            },
            twist: TwistWithCovariance {
                twist,
                covariance: twist_covariance,
            },
        })
    }
}

/// `sensor_msgs/msg/LaserScan`. Ranges follow REP 117: `+inf` no return within range, `-inf`
/// too close to measure, NaN an invalid reading.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LaserScan {
    pub header: Header,
    pub angle_min: f32,
    pub angle_max: f32,
    pub angle_increment: f32,
    pub time_increment: f32,
    pub scan_time: f32,
    pub range_min: f32,
    pub range_max: f32,
    pub ranges: Vec<f32>,
    pub intensities: Vec<f32>,
}

impl Message for LaserScan {
    const TYPE: MessageType = MessageType {
        name: "sensor_msgs/msg/LaserScan",
        hash: "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828",
    };

    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        for v in [
            self.angle_min,
            self.angle_max,
            self.angle_increment,
            self.time_increment,
            self.scan_time,
            self.range_min,
            self.range_max,
        ] {
            w.f32(v);
        }
        w.f32_sequence(&self.ranges);
        w.f32_sequence(&self.intensities);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            angle_min: r.f32("angle_min")?,
            angle_max: r.f32("angle_max")?,
            angle_increment: r.f32("angle_increment")?,
            time_increment: r.f32("time_increment")?,
            scan_time: r.f32("scan_time")?,
            range_min: r.f32("range_min")?,
            range_max: r.f32("range_max")?,
            ranges: r.f32_sequence("ranges")?,
            intensities: r.f32_sequence("intensities")?,
        })
    }
}

/// `sensor_msgs/msg/Joy`: axes in [-1, 1] (a stick pushed left or up reads positive with the
/// usual drivers), buttons 0 or 1.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Joy {
    pub header: Header,
    pub axes: Vec<f32>,
    pub buttons: Vec<i32>,
}

impl Message for Joy {
    const TYPE: MessageType = MessageType {
        name: "sensor_msgs/msg/Joy",
        hash: "RIHS01_0d356c79cad3401e35ffeb75a96a96e08be3ef896b8b83841d73e890989372c5",
    };

    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.f32_sequence(&self.axes);
        w.i32_sequence(&self.buttons);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            axes: r.f32_sequence("axes")?,
            buttons: r.i32_sequence("buttons")?,
        })
    }
}

/// `geometry_msgs/msg/Transform`: where the child frame sits in the parent frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`: `header.frame_id` is the parent, `child_frame_id`
/// the child.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}

/// Bytes a `TransformStamped` takes at the least (empty frame names): for the count check.
const MIN_TRANSFORM_STAMPED_BYTES: usize = 4 + 4 + 4 + 4 + 7 * 8;

/// `tf2_msgs/msg/TFMessage` (`/tf`, `/tf_static`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TfMessage {
    pub transforms: Vec<TransformStamped>,
}

impl Message for TfMessage {
    const TYPE: MessageType = MessageType {
        name: "tf2_msgs/msg/TFMessage",
        hash: "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    };

    fn write(&self, w: &mut CdrWriter) {
        w.sequence_len(self.transforms.len());
        for t in &self.transforms {
            t.header.write(w);
            w.string(&t.child_frame_id);
            t.transform.translation.write(w);
            t.transform.rotation.write(w);
        }
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        let n = r.sequence_len("transforms", MIN_TRANSFORM_STAMPED_BYTES)?;
        let mut transforms = Vec::with_capacity(n);
        for _ in 0..n {
            let header = Header::read(r)?;
            let child_frame_id = r.string("child_frame_id")?;
            let translation = Vector3::read(r, "transform.translation")?;
            let rotation = Quaternion::read(r, "transform.rotation")?;
            transforms.push(TransformStamped {
                header,
                child_frame_id,
                transform: Transform {
                    translation,
                    rotation,
                },
            });
        }
        Ok(Self { transforms })
    }
}

/// `nav_msgs/msg/MapMetaData`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MapMetaData {
    pub map_load_time: Time,
    /// m per cell
    pub resolution: f32,
    pub width: u32,
    pub height: u32,
    /// the pose of cell (0, 0)'s lower-left corner in the map frame
    pub origin: Pose,
}

/// `nav_msgs/msg/OccupancyGrid`: `data` row-major from cell (0, 0), -1 unknown, 0–100 the
/// probability of occupancy in percent.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OccupancyGrid {
    pub header: Header,
    pub info: MapMetaData,
    pub data: Vec<i8>,
}

impl Message for OccupancyGrid {
    const TYPE: MessageType = MessageType {
        name: "nav_msgs/msg/OccupancyGrid",
        hash: "RIHS01_8d348150c12913a31ee0ec170fbf25089e4745d17035792a1ba94d6f0bc0cfc7",
    };

    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        self.info.map_load_time.write(w);
        w.f32(self.info.resolution);
        w.u32(self.info.width);
        w.u32(self.info.height);
        self.info.origin.write(w);
        w.i8_sequence(&self.data);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        let header = Header::read(r)?;
        let map_load_time = Time::read(r)?;
        let info = MapMetaData {
            map_load_time,
            resolution: r.f32("info.resolution")?,
            width: r.u32("info.width")?,
            height: r.u32("info.height")?,
            origin: Pose::read(r)?,
        };
        Ok(Self {
            header,
            info,
            data: r.i8_sequence("data")?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dds_names_follow_rmw_zenoh() {
        assert_eq!(
            LaserScan::TYPE.dds_name(),
            "sensor_msgs::msg::dds_::LaserScan_"
        );
        assert_eq!(
            TfMessage::TYPE.dds_name(),
            "tf2_msgs::msg::dds_::TFMessage_"
        );
    }

    #[test]
    fn time_from_nanos_splits_and_saturates() {
        assert_eq!(
            Time::from_nanos(1_500_000_000),
            Time {
                sec: 1,
                nanosec: 500_000_000
            }
        );
        assert_eq!(Time::from_nanos(-1).as_nanos(), -1);
        assert_eq!(Time::from_nanos(i64::MAX).sec, i32::MAX);
    }

    #[test]
    fn twist_is_52_bytes() {
        let bytes = Twist::planar(0.5, 0.25).encode();
        assert_eq!(bytes.len(), 52);
        assert_eq!(Twist::decode(&bytes), Ok(Twist::planar(0.5, 0.25)));
    }

    #[test]
    fn a_truncated_message_is_refused_at_every_length() {
        let scan = LaserScan {
            header: Header {
                stamp: Time { sec: 3, nanosec: 4 },
                frame_id: "laser".into(),
            },
            ranges: vec![1.0, f32::NAN, f32::INFINITY],
            intensities: vec![5.0],
            ..LaserScan::default()
        };
        let bytes = scan.encode();
        for len in 0..bytes.len() {
            assert!(
                LaserScan::decode(&bytes[..len]).is_err(),
                "{len} of {} bytes decoded",
                bytes.len()
            );
        }
        let back = LaserScan::decode(&bytes).expect("whole");
        assert_eq!(back.ranges.len(), 3);
        assert!(back.ranges[1].is_nan());
    }
}
