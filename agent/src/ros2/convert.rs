//! ROS 2 messages ⇄ the agent's inputs and outputs. Pure functions, tested without a network;
//! every refusal says what was wrong.
//!
//! - `/joy` → the stick, through [`JoyMapping`] (which axes, their signs and scales, an
//!   optional enable button);
//! - `/scan` → [`ScanInput`], with REP 117's meanings: `+inf` no return within range (the beam
//!   clears), `-inf` too close to measure (a return at `range_min`), NaN and values outside
//!   `[range_min, range_max]` invalid (neither mark nor clear); a laser mounted upside down
//!   or scanning clockwise is turned into the counter-clockwise scan the core expects;
//! - `/odom` with TF's `map → odom` → the pose in the map and the measured velocity;
//! - `/map` → the core's grid (the values are Nav2's, read by the core's static layer as
//!   Nav2 reads them);
//! - and back, for the simulated base: the command, a scan, the map.

use thiserror::Error;
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::map::{GridGeometry, OccupancyGrid};
use wheelchair_core::sensing::joystick::Joystick;
use wheelchair_core::sensing::scan::LaserScan;
use wheelchair_ros2::msg;
use wheelchair_ros2::tf::{Planar, Transform3};
use wheelchair_schemas::bus::OdometryMsg;

use super::config::JoyMapping;
use crate::runtime::inputs::ScanInput;

/// More beams than any laser has (the `[laser] beams` bound).
pub const MAX_BEAMS: usize = 100_000;

/// More cells than a building's map needs (5000 × 5000: 250 m square at 5 cm).
pub const MAX_MAP_CELLS: usize = 25_000_000;

/// A message the agent cannot use.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum InputError {
    #[error("{len} axes, and ros2.joy_{which}_axis is {axis}")]
    MissingAxis {
        which: &'static str,
        axis: usize,
        len: usize,
    },
    #[error("{len} buttons, and ros2.joy_enable_button is {button}")]
    MissingButton { button: usize, len: usize },
    #[error("scan with {0} beams: must have 1 to {MAX_BEAMS}")]
    BeamCount(usize),
    #[error("scan: {field} = {value} is not usable")]
    ScanField { field: &'static str, value: f64 },
    #[error("odometry: the pose or velocity is not finite, or the orientation has no length")]
    Odometry,
    #[error("map: {0}")]
    Map(String),
}

/// The stick that `/joy` describes.
pub fn joystick(joy: &msg::Joy, mapping: &JoyMapping) -> Result<Joystick, InputError> {
    let axis = |which, axis: usize| {
        joy.axes
            .get(axis)
            .map(|&v| f64::from(v))
            .ok_or(InputError::MissingAxis {
                which,
                axis,
                len: joy.axes.len(),
            })
    };
    let forward = axis("forward", mapping.forward_axis)? * mapping.forward_scale;
    let turn = axis("turn", mapping.turn_axis)? * mapping.turn_scale;
    if let Some(button) = mapping.enable_button {
        let held = joy.buttons.get(button).ok_or(InputError::MissingButton {
            button,
            len: joy.buttons.len(),
        })?;
        if *held == 0 {
            return Ok(Joystick::CENTERED);
        }
    }
    Ok(Joystick::new(forward, turn).sanitized())
}

/// The `/joy` message that reads as `stick` through `mapping` (the simulated base's driver).
pub fn joy_msg(stick: Joystick, mapping: &JoyMapping, header: msg::Header) -> msg::Joy {
    let n = mapping.forward_axis.max(mapping.turn_axis) + 1;
    let mut axes = vec![0.0f32; n];
    axes[mapping.forward_axis] = (stick.forward / mapping.forward_scale) as f32;
    axes[mapping.turn_axis] = (stick.turn / mapping.turn_scale) as f32;
    let buttons = match mapping.enable_button {
        Some(b) => {
            let mut buttons = vec![0; b + 1];
            buttons[b] = 1;
            buttons
        }
        None => Vec::new(),
    };
    msg::Joy {
        header,
        axes,
        buttons,
    }
}

/// A ROS scan as the tick takes it; `mount` is the laser in the chair frame from TF (`None`:
/// `[laser] mount`, which is then assumed level and upright).
pub fn scan(scan: &msg::LaserScan, mount: Option<Planar>) -> Result<ScanInput, InputError> {
    let n = scan.ranges.len();
    if n == 0 || n > MAX_BEAMS {
        return Err(InputError::BeamCount(n));
    }
    let field = |field, value: f32| {
        let value = f64::from(value);
        if value.is_finite() {
            Ok(value)
        } else {
            Err(InputError::ScanField { field, value })
        }
    };
    let mut angle_min = field("angle_min", scan.angle_min)?;
    let mut increment = field("angle_increment", scan.angle_increment)?;
    let range_max = field("range_max", scan.range_max)?;
    if range_max <= 0.0 {
        return Err(InputError::ScanField {
            field: "range_max",
            value: range_max,
        });
    }
    if n > 1 && increment == 0.0 {
        return Err(InputError::ScanField {
            field: "angle_increment",
            value: 0.0,
        });
    }
    let range_min = f64::from(scan.range_min);
    let range_min = if range_min.is_finite() && range_min > 0.0 {
        range_min
    } else {
        0.0
    };
    let mut ranges: Vec<f64> = scan
        .ranges
        .iter()
        .map(|&r| {
            let r = f64::from(r);
            if r == f64::INFINITY {
                f64::INFINITY
            } else if r == f64::NEG_INFINITY {
                if range_min > 0.0 { range_min } else { f64::NAN }
            } else if r >= range_min && r <= range_max {
                r
            } else {
                f64::NAN
            }
        })
        .collect();
    // an upside-down laser: its beams sweep the other way seen from above
    if mount.is_some_and(|m| m.upside_down) {
        angle_min = -angle_min;
        increment = -increment;
    }
    // the core's scans run counter-clockwise
    if increment < 0.0 {
        angle_min += increment * (n - 1) as f64;
        increment = -increment;
        ranges.reverse();
    }
    Ok(ScanInput {
        angle_min_rad: angle_min,
        angle_increment_rad: increment,
        range_max_m: range_max,
        ranges_m: ranges,
        mount: mount.map(|m| Pose::new(m.x, m.y, m.yaw_rad)),
    })
}

/// The pose in the map frame and the velocity of an odometry message, given the transform
/// from its frame (`header.frame_id`, usually `odom`) to the map.
pub fn odometry(
    odom: &msg::Odometry,
    map_from_frame: &Transform3,
) -> Result<OdometryMsg, InputError> {
    let pose = &odom.pose.pose;
    let frame_from_base =
        Transform3::from_parts(pose.position, pose.orientation).ok_or(InputError::Odometry)?;
    let p = map_from_frame.then(&frame_from_base).planar();
    let twist = &odom.twist.twist;
    let out = OdometryMsg {
        pose: [p.x, p.y, p.yaw_rad],
        velocity: [twist.linear.x, twist.angular.z],
    };
    if out.pose.iter().chain(&out.velocity).all(|v| v.is_finite()) {
        Ok(out)
    } else {
        Err(InputError::Odometry)
    }
}

/// The core's grid of a `/map` message.
pub fn grid(map: &msg::OccupancyGrid) -> Result<OccupancyGrid, InputError> {
    let info = &map.info;
    let (width, height) = (info.width as usize, info.height as usize);
    let cells = width.saturating_mul(height);
    if width == 0 || height == 0 || cells > MAX_MAP_CELLS {
        return Err(InputError::Map(format!(
            "{width} × {height} cells: must be 1 to {MAX_MAP_CELLS} cells"
        )));
    }
    if map.data.len() != cells {
        return Err(InputError::Map(format!(
            "{} values for {width} × {height} cells",
            map.data.len()
        )));
    }
    let resolution = f64::from(info.resolution);
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(InputError::Map(format!(
            "resolution {resolution}: must be > 0 m"
        )));
    }
    let origin = Transform3::from_parts(info.origin.position, info.origin.orientation)
        .ok_or_else(|| InputError::Map("the origin is not finite".into()))?
        .planar();
    Ok(OccupancyGrid {
        geometry: GridGeometry {
            width,
            height,
            resolution_m: resolution,
            origin: Pose::new(origin.x, origin.y, origin.yaw_rad),
        },
        data: map.data.clone(),
    })
}

/// A `/map` message of the core's grid (the simulated base's map_server).
pub fn grid_msg(grid: &OccupancyGrid, header: msg::Header) -> msg::OccupancyGrid {
    let g = &grid.geometry;
    msg::OccupancyGrid {
        header: header.clone(),
        info: msg::MapMetaData {
            map_load_time: header.stamp,
            resolution: g.resolution_m as f32,
            width: u32::try_from(g.width).unwrap_or(u32::MAX),
            height: u32::try_from(g.height).unwrap_or(u32::MAX),
            origin: planar_pose(&g.origin),
        },
        data: grid.data.clone(),
    }
}

/// A planar pose as a ROS pose.
pub fn planar_pose(p: &Pose) -> msg::Pose {
    msg::Pose {
        position: msg::Vector3::new(p.x, p.y, 0.0),
        orientation: msg::Quaternion::from_yaw(p.theta),
    }
}

/// A `/scan` message of one of the core's scans (the simulated base's laser driver): no
/// return is `+inf` (REP 117).
pub fn scan_msg(scan: &LaserScan, header: msg::Header, scan_time_s: f64) -> msg::LaserScan {
    let n = scan.ranges.len();
    let angle_max = scan.angle_min_rad + scan.angle_increment_rad * n.saturating_sub(1) as f64;
    msg::LaserScan {
        header,
        angle_min: scan.angle_min_rad as f32,
        angle_max: angle_max as f32,
        angle_increment: scan.angle_increment_rad as f32,
        time_increment: 0.0,
        scan_time: scan_time_s as f32,
        range_min: 0.0,
        range_max: scan.range_max_m as f32,
        ranges: scan
            .ranges
            .iter()
            .map(|&r| {
                if scan.is_hit(r) {
                    r as f32
                } else {
                    f32::INFINITY
                }
            })
            .collect(),
        intensities: Vec::new(),
    }
}

/// The command as a ROS twist.
pub fn twist(cmd: Twist) -> msg::Twist {
    msg::Twist::planar(cmd.v_mps, cmd.w_radps)
}

/// The chair's command in a ROS twist: forward speed and turn rate; `None` when not finite
/// (the sideways, vertical and roll/pitch parts a planar base ignores).
pub fn command(twist: &msg::Twist) -> Option<Twist> {
    let (v, w) = (twist.linear.x, twist.angular.z);
    (v.is_finite() && w.is_finite()).then(|| Twist::new(v, w))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mapping() -> JoyMapping {
        JoyMapping {
            forward_axis: 1,
            turn_axis: 0,
            forward_scale: 1.0,
            turn_scale: 1.0,
            enable_button: None,
        }
    }

    fn joy(axes: &[f32], buttons: &[i32]) -> msg::Joy {
        msg::Joy {
            header: msg::Header::default(),
            axes: axes.to_vec(),
            buttons: buttons.to_vec(),
        }
    }

    #[test]
    fn joy_axes_map_with_their_signs_and_scales() {
        let stick = joystick(&joy(&[0.5, -1.0], &[]), &mapping()).expect("ok");
        assert_eq!(stick, Joystick::new(-1.0, 0.5));
        let flipped = JoyMapping {
            forward_scale: -2.0,
            ..mapping()
        };
        // scaled, then clamped to the stick's range
        let stick = joystick(&joy(&[0.25, -0.3], &[]), &flipped).expect("ok");
        assert!((stick.forward - 0.6).abs() < 1e-6 && (stick.turn - 0.25).abs() < 1e-9);
        let stick = joystick(&joy(&[0.0, 0.9], &[]), &flipped).expect("ok");
        assert_eq!(stick.forward, -1.0);
        // a NaN axis reads centred, never as full deflection
        let stick = joystick(&joy(&[f32::NAN, 0.5], &[]), &mapping()).expect("ok");
        assert_eq!(stick.turn, 0.0);
    }

    #[test]
    fn joy_problems_are_named() {
        let err = joystick(&joy(&[0.5], &[]), &mapping()).expect_err("one axis");
        assert_eq!(err.to_string(), "1 axes, and ros2.joy_forward_axis is 1");
        let guarded = JoyMapping {
            enable_button: Some(4),
            ..mapping()
        };
        assert!(matches!(
            joystick(&joy(&[0.5, 1.0], &[0, 0]), &guarded),
            Err(InputError::MissingButton { button: 4, len: 2 })
        ));
        // released enable button: centred
        let released = joystick(&joy(&[0.5, 1.0], &[0, 0, 0, 0, 0]), &guarded).expect("ok");
        assert_eq!(released, Joystick::CENTERED);
        let held = joystick(&joy(&[0.5, 1.0], &[0, 0, 0, 0, 1]), &guarded).expect("ok");
        assert_eq!(held, Joystick::new(1.0, 0.5));
    }

    #[test]
    fn joy_msg_reads_back_as_the_stick() {
        let m = JoyMapping {
            forward_axis: 4,
            turn_axis: 3,
            forward_scale: -1.0,
            turn_scale: 0.5,
            enable_button: Some(2),
        };
        let stick = Joystick::new(0.75, -0.25);
        let back = joystick(&joy_msg(stick, &m, msg::Header::default()), &m).expect("ok");
        assert!((back.forward - 0.75).abs() < 1e-6 && (back.turn + 0.25).abs() < 1e-6);
    }

    fn ros_scan(ranges: &[f32]) -> msg::LaserScan {
        msg::LaserScan {
            angle_min: -1.0,
            angle_max: 1.0,
            angle_increment: 0.5,
            range_min: 0.1,
            range_max: 10.0,
            ranges: ranges.to_vec(),
            ..msg::LaserScan::default()
        }
    }

    #[test]
    fn rep117_ranges() {
        let s = scan(
            &ros_scan(&[2.0, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, 0.05, 11.0]),
            None,
        )
        .expect("ok");
        assert_eq!(s.ranges_m[0], 2.0);
        assert_eq!(s.ranges_m[1], f64::INFINITY, "no return: clears");
        assert!(
            (s.ranges_m[2] - 0.1).abs() < 1e-6,
            "too close: a return at range_min"
        );
        assert!(s.ranges_m[3].is_nan(), "invalid");
        assert!(s.ranges_m[4].is_nan(), "below range_min: invalid");
        assert!(s.ranges_m[5].is_nan(), "beyond range_max: invalid");
        assert_eq!(s.mount, None);
    }

    #[test]
    fn clockwise_and_upside_down_scans_become_counter_clockwise() {
        let upright = Planar {
            x: 0.2,
            y: 0.0,
            yaw_rad: 0.0,
            upside_down: false,
        };
        // clockwise: 1.0, 0.5, 0.0 rad with ranges 1, 2, 3
        let mut cw = ros_scan(&[1.0, 2.0, 3.0]);
        cw.angle_min = 1.0;
        cw.angle_increment = -0.5;
        let s = scan(&cw, Some(upright)).expect("ok");
        assert_eq!((s.angle_min_rad, s.angle_increment_rad), (0.0, 0.5));
        assert_eq!(s.ranges_m, vec![3.0, 2.0, 1.0]);
        assert_eq!(s.mount, Some(Pose::new(0.2, 0.0, 0.0)));
        // upside down, counter-clockwise in its own frame: clockwise seen from above
        let ccw = ros_scan(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        let flipped = Planar {
            upside_down: true,
            ..upright
        };
        let s = scan(&ccw, Some(flipped)).expect("ok");
        // beams at -1, -0.5, 0, 0.5, 1 in the sensor are at 1, 0.5, 0, -0.5, -1 from above
        assert_eq!((s.angle_min_rad, s.angle_increment_rad), (-1.0, 0.5));
        assert_eq!(s.ranges_m, vec![5.0, 4.0, 3.0, 2.0, 1.0]);
    }

    #[test]
    fn unusable_scans_are_refused() {
        assert_eq!(scan(&ros_scan(&[]), None), Err(InputError::BeamCount(0)));
        let mut s = ros_scan(&[1.0, 2.0]);
        s.angle_increment = f32::NAN;
        assert!(matches!(
            scan(&s, None),
            Err(InputError::ScanField {
                field: "angle_increment",
                ..
            })
        ));
        let mut s = ros_scan(&[1.0, 2.0]);
        s.angle_increment = 0.0;
        assert!(scan(&s, None).is_err());
        let mut s = ros_scan(&[1.0]);
        s.range_max = f32::INFINITY;
        assert!(scan(&s, None).is_err());
        let big = vec![1.0; MAX_BEAMS + 1];
        assert_eq!(
            scan(&ros_scan(&big), None),
            Err(InputError::BeamCount(MAX_BEAMS + 1))
        );
    }

    #[test]
    fn odometry_is_placed_in_the_map() {
        let odom = msg::Odometry {
            pose: msg::PoseWithCovariance {
                pose: planar_pose(&Pose::new(1.0, 0.0, 0.0)),
                ..Default::default()
            },
            twist: msg::TwistWithCovariance {
                twist: msg::Twist::planar(0.4, -0.2),
                ..Default::default()
            },
            ..Default::default()
        };
        let map_from_odom = Transform3::from_planar(2.0, 3.0, std::f64::consts::FRAC_PI_2);
        let m = odometry(&odom, &map_from_odom).expect("ok");
        assert!((m.pose[0] - 2.0).abs() < 1e-9 && (m.pose[1] - 4.0).abs() < 1e-9);
        assert!((m.pose[2] - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert_eq!(m.velocity, [0.4, -0.2]);
        let mut nan = odom.clone();
        nan.twist.twist.linear.x = f64::NAN;
        assert_eq!(odometry(&nan, &map_from_odom), Err(InputError::Odometry));
    }

    #[test]
    fn maps_round_trip_and_bad_maps_are_refused() {
        let grid = OccupancyGrid {
            geometry: GridGeometry {
                width: 3,
                height: 2,
                resolution_m: 0.05,
                origin: Pose::new(-1.0, 2.0, 0.0),
            },
            data: vec![0, 100, -1, 50, 0, 0],
        };
        let m = grid_msg(&grid, msg::Header::default());
        let back = super::grid(&m).expect("ok");
        assert_eq!(back.data, grid.data);
        assert_eq!(back.geometry.width, 3);
        assert!((back.geometry.resolution_m - 0.05).abs() < 1e-7);
        assert!((back.geometry.origin.x + 1.0).abs() < 1e-9);
        let mut short = m.clone();
        short.data.pop();
        assert_eq!(
            super::grid(&short),
            Err(InputError::Map("5 values for 3 × 2 cells".into()))
        );
        let mut huge = m.clone();
        huge.info.width = 100_000;
        huge.info.height = 100_000;
        assert!(matches!(super::grid(&huge), Err(InputError::Map(_))));
        let mut flat = m;
        flat.info.resolution = 0.0;
        assert!(matches!(super::grid(&flat), Err(InputError::Map(_))));
    }
}
