//! Malformed payloads: refused with an error that names the problem, never a panic, never an
//! allocation larger than the payload. Starts from rosbags' golden payloads and breaks them.

use std::path::PathBuf;

use proptest::prelude::*;
use wheelchair_ros2::cdr::CdrError;
use wheelchair_ros2::msg::*;

fn fixture(name: &str) -> Vec<u8> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Offset of the `ranges` count in the golden scan: header (4), stamp (8), frame_id "laser_frame"
/// (4 + 12), seven `f32` (28).
const RANGES_COUNT_AT: usize = 4 + 8 + 4 + 12 + 28;

#[test]
fn a_truncated_laser_scan_is_refused_at_every_length() {
    let golden = fixture("laser_scan.cdr");
    for len in 0..golden.len() {
        match LaserScan::decode(&golden[..len]) {
            Err(
                CdrError::Truncated { .. } | CdrError::NoHeader { .. } | CdrError::TooLong { .. },
            ) => {}
            other => panic!("{len} of {} bytes: {other:?}", golden.len()),
        }
    }
}

#[test]
fn a_ranges_count_of_four_billion_is_refused_without_allocating() {
    let mut bytes = fixture("laser_scan.cdr");
    assert_eq!(
        bytes[RANGES_COUNT_AT..RANGES_COUNT_AT + 4],
        8u32.to_le_bytes(),
        "the fixture's layout changed"
    );
    bytes[RANGES_COUNT_AT..RANGES_COUNT_AT + 4].copy_from_slice(&4_000_000_000u32.to_le_bytes());
    let err = LaserScan::decode(&bytes).expect_err("refused");
    assert!(
        matches!(
            err,
            CdrError::TooLong {
                what: "ranges",
                count: 4_000_000_000,
                ..
            }
        ),
        "{err:?}"
    );
    assert!(
        err.to_string().contains("`ranges`: 4000000000 elements"),
        "{err}"
    );
}

#[test]
fn nan_ranges_decode_as_nan() {
    // REP 117: NaN is an invalid reading, not a malformed message; what it means for the
    // costmap is decided where scans become the core's (the agent's ros2::convert)
    let scan = LaserScan::decode(&fixture("laser_scan.cdr")).expect("decodes");
    assert!(scan.ranges[2].is_nan());
    assert_eq!(scan.ranges[3], f32::NEG_INFINITY);
}

#[test]
fn every_type_refuses_a_big_endian_header() {
    for name in [
        "twist",
        "twist_stamped",
        "laser_scan",
        "odometry",
        "joy",
        "tf_message",
        "occupancy_grid",
    ] {
        let mut bytes = fixture(&format!("{name}.cdr"));
        bytes[1] = 0;
        let refused = match name {
            "twist" => Twist::decode(&bytes).err(),
            "twist_stamped" => TwistStamped::decode(&bytes).err(),
            "laser_scan" => LaserScan::decode(&bytes).err(),
            "odometry" => Odometry::decode(&bytes).err(),
            "joy" => Joy::decode(&bytes).err(),
            "tf_message" => TfMessage::decode(&bytes).err(),
            _ => OccupancyGrid::decode(&bytes).err(),
        };
        assert_eq!(refused, Some(CdrError::BigEndian), "{name}");
    }
}

/// Decodes `bytes` as every type; returns how many decoded. Must never panic.
fn decode_all(bytes: &[u8]) -> usize {
    let mut ok = 0;
    ok += usize::from(Twist::decode(bytes).is_ok());
    ok += usize::from(TwistStamped::decode(bytes).is_ok());
    ok += usize::from(LaserScan::decode(bytes).is_ok());
    ok += usize::from(Odometry::decode(bytes).is_ok());
    ok += usize::from(Joy::decode(bytes).is_ok());
    if let Ok(tf) = TfMessage::decode(bytes) {
        // no more transforms than the payload could hold
        assert!(tf.transforms.len() * 72 <= bytes.len());
        ok += 1;
    }
    if let Ok(grid) = OccupancyGrid::decode(bytes) {
        assert!(grid.data.len() <= bytes.len());
        ok += 1;
    }
    ok
}

fn goldens() -> Vec<Vec<u8>> {
    [
        "twist",
        "twist_stamped",
        "laser_scan",
        "laser_scan_empty",
        "odometry",
        "joy",
        "tf_message",
        "occupancy_grid",
    ]
    .iter()
    .map(|n| fixture(&format!("{n}.cdr")))
    .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Any golden payload with bytes overwritten, cut or extended: decoded or refused.
    #[test]
    fn mutated_payloads_never_panic(
        which in 0usize..8,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6),
        cut in any::<prop::sample::Index>(),
        tail in proptest::collection::vec(any::<u8>(), 0..8),
    ) {
        let mut bytes = goldens()[which].clone();
        for (at, value) in edits {
            let i = at.index(bytes.len());
            bytes[i] = value;
        }
        bytes.truncate(cut.index(bytes.len() + 1));
        bytes.extend(tail);
        decode_all(&bytes);
    }

    /// Random bytes behind a valid header.
    #[test]
    fn random_payloads_never_panic(body in proptest::collection::vec(any::<u8>(), 0..256)) {
        let mut bytes = vec![0, 1, 0, 0];
        bytes.extend(body);
        decode_all(&bytes);
    }
}
