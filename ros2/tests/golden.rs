//! Golden bytes: every message type encoded and decoded against payloads that an independent
//! implementation wrote (the `rosbags` Python package, by `tests/ros2/make_fixtures.py`), the
//! type hashes against rosbags' RIHS01 hashes, and rmw_zenoh's attachment against
//! eclipse-zenoh's zenoh-ext serializer. The messages below are the script's, field for field.

use std::path::PathBuf;

use wheelchair_ros2::cdr::CdrError;
use wheelchair_ros2::msg::*;
use wheelchair_ros2::rmw_zenoh::Attachment;

fn fixture(name: &str) -> Vec<u8> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn header(sec: i32, nanosec: u32, frame: &str) -> Header {
    Header {
        stamp: Time { sec, nanosec },
        frame_id: frame.into(),
    }
}

fn quaternion(z: f64, w: f64) -> Quaternion {
    Quaternion {
        x: 0.0,
        y: 0.0,
        z,
        w,
    }
}

/// Encodes `msg` to exactly the fixture's bytes, and decodes the fixture to a message that
/// encodes to them again and satisfies `check` (NaN ranges make `==` useless on scans).
fn both_ways<M: Message + std::fmt::Debug>(name: &str, msg: &M, check: impl Fn(&M) -> bool) {
    let golden = fixture(&format!("{name}.cdr"));
    let encoded = msg.encode();
    assert_eq!(
        encoded, golden,
        "{name}: our encoding (left) differs from rosbags' (right)"
    );
    let decoded = M::decode(&golden).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(check(&decoded), "{name}: decoded {decoded:?}");
    assert_eq!(decoded.encode(), golden, "{name}: decode ∘ encode");
}

#[test]
fn twist() {
    let msg = Twist::planar(0.5, 0.25);
    both_ways("twist", &msg, |m| *m == msg);
}

#[test]
fn twist_stamped() {
    let msg = TwistStamped {
        header: header(1_700_000_000, 123_456_789, "base_link"),
        twist: Twist::planar(0.3, -0.4),
    };
    both_ways("twist_stamped", &msg, |m| *m == msg);
}

fn scan() -> LaserScan {
    LaserScan {
        header: header(12, 500_000_000, "laser_frame"),
        angle_min: -std::f64::consts::PI as f32,
        angle_max: std::f64::consts::PI as f32,
        angle_increment: (std::f64::consts::PI / 4.0) as f32,
        time_increment: 0.0001,
        scan_time: 0.1,
        range_min: 0.05,
        range_max: 8.0,
        ranges: vec![
            1.5,
            f32::INFINITY,
            f32::NAN,
            f32::NEG_INFINITY,
            0.25,
            8.0,
            3.0,
            2.0,
        ],
        intensities: vec![100.0, 0.0, 0.0, 0.0, 50.5, 1.0, 2.0, 3.0],
    }
}

#[test]
fn laser_scan() {
    let msg = scan();
    both_ways("laser_scan", &msg, |m| {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        m.header == msg.header
            && m.angle_increment == msg.angle_increment
            && m.range_max == msg.range_max
            && bits(&m.ranges) == bits(&msg.ranges)
            && m.intensities == msg.intensities
    });
    let empty = LaserScan::default();
    both_ways("laser_scan_empty", &empty, |m| *m == empty);
}

#[test]
fn odometry() {
    let msg = Odometry {
        header: header(5, 6, "odom"),
        child_frame_id: "base_link".into(),
        pose: PoseWithCovariance {
            pose: Pose {
                position: Vector3::new(1.25, -2.5, 0.0),
                orientation: quaternion(0.6, 0.8),
            },
            covariance: std::array::from_fn(|i| i as f64 * 0.01),
        },
        twist: TwistWithCovariance {
            twist: Twist::planar(0.4, 0.1),
            // `-i * 0.5` in Python: the integer negation keeps 0.0 positive (a sign bit differs)
            covariance: std::array::from_fn(|i| -(i as i64) as f64 * 0.5),
        },
    };
    both_ways("odometry", &msg, |m| *m == msg);
}

#[test]
fn joy() {
    let msg = Joy {
        header: header(7, 8, "joy"),
        axes: vec![0.0, 1.0, -0.5, 0.25],
        buttons: vec![0, 1, 0, 0, 1],
    };
    both_ways("joy", &msg, |m| *m == msg);
}

#[test]
fn tf_message() {
    let msg = TfMessage {
        transforms: vec![
            TransformStamped {
                header: header(100, 200, "map"),
                child_frame_id: "odom".into(),
                transform: Transform {
                    translation: Vector3::new(1.0, 2.0, 0.0),
                    rotation: quaternion(0.28, 0.96),
                },
            },
            TransformStamped {
                header: header(101, 201, "odom"),
                child_frame_id: "base_link".into(),
                transform: Transform {
                    translation: Vector3::new(-0.5, 0.25, 0.1),
                    rotation: Quaternion {
                        x: 0.1,
                        y: 0.2,
                        z: 0.3,
                        w: 0.9,
                    },
                },
            },
        ],
    };
    both_ways("tf_message", &msg, |m| *m == msg);
}

#[test]
fn occupancy_grid() {
    let msg = OccupancyGrid {
        header: header(9, 10, "map"),
        info: MapMetaData {
            map_load_time: Time { sec: 1, nanosec: 2 },
            resolution: 0.05,
            width: 4,
            height: 3,
            origin: Pose {
                position: Vector3::new(-1.0, -2.0, 0.0),
                orientation: quaternion(0.0, 1.0),
            },
        },
        data: vec![0, 100, -1, 50, 0, 0, 100, 100, -1, -1, 0, 25],
    };
    both_ways("occupancy_grid", &msg, |m| *m == msg);
}

#[test]
fn type_hashes_are_rosbags_rihs01() {
    let text = String::from_utf8(fixture("hashes.txt")).expect("utf-8");
    let ours = [
        Twist::TYPE,
        TwistStamped::TYPE,
        LaserScan::TYPE,
        Odometry::TYPE,
        Joy::TYPE,
        TfMessage::TYPE,
        OccupancyGrid::TYPE,
    ];
    let theirs: Vec<(&str, &str)> = text.lines().filter_map(|l| l.split_once(' ')).collect();
    assert_eq!(theirs.len(), ours.len(), "{text}");
    for ty in ours {
        let hash = theirs
            .iter()
            .find(|(name, _)| *name == ty.name)
            .map(|(_, h)| *h)
            .unwrap_or_else(|| panic!("{} is not in hashes.txt", ty.name));
        assert_eq!(ty.hash, hash, "{}", ty.name);
    }
}

#[test]
fn attachment_matches_zenoh_ext() {
    let golden = fixture("attachment.bin");
    let ours = Attachment {
        sequence_number: 7,
        source_timestamp_ns: 1_700_000_000_123_456_789,
        gid: std::array::from_fn(|i| 0xA0 + i as u8),
    };
    assert_eq!(ours.encode().as_slice(), golden.as_slice());
    assert_eq!(Attachment::decode(&golden), Ok(ours));
}

#[test]
fn a_big_endian_payload_is_refused_by_name() {
    let golden = fixture("laser_scan_big_endian.cdr");
    assert_eq!(&golden[..2], &[0, 0], "rosbags wrote a big-endian header");
    assert_eq!(LaserScan::decode(&golden), Err(CdrError::BigEndian));
}
