//! The newest inputs that arrived over Zenoh (`input/*`) or ROS 2 ([`crate::ros2`]), handed
//! from the subscribers' callbacks to the tick through `watch` channels: the callback
//! overwrites, the tick reads the newest without waiting. Each value is stamped with its
//! arrival on the agent's monotonic clock; the tick turns that into an age, so a robot's clock
//! never has to agree with the agent's.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use tokio::sync::watch;
use wheelchair_core::controller::JoystickSample;
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::sensing::joystick::Joystick;
use wheelchair_core::sensing::scan::LaserScan;
use wheelchair_schemas::bus::{DetectionMsg, JoystickMsg, OdometryMsg, ScanInputMsg};

use crate::bus::telemetry::JoystickTrace;

/// A laser scan as the tick takes it, from `input/scan` or `/scan`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanInput {
    /// bearing of the first beam in the sensor frame, rad
    pub angle_min_rad: f64,
    /// angle between consecutive beams, rad
    pub angle_increment_rad: f64,
    /// beyond this a return is "no hit", m
    pub range_max_m: f64,
    /// one range per beam, m: `+∞` no hit (clears the costmap along the beam), NaN an invalid
    /// reading (neither marks nor clears)
    pub ranges_m: Vec<f64>,
    /// the sensor's pose in the chair frame when the source knows it (ROS 2's TF); `None`
    /// uses `[laser] mount`
    pub mount: Option<Pose>,
}

impl From<ScanInputMsg> for ScanInput {
    /// `null` ranges are "no hit".
    fn from(m: ScanInputMsg) -> Self {
        Self {
            angle_min_rad: m.angle_min_rad,
            angle_increment_rad: m.angle_increment_rad,
            range_max_m: m.range_max_m,
            ranges_m: m
                .ranges_m
                .iter()
                .map(|r| r.unwrap_or(f64::INFINITY))
                .collect(),
            mount: None,
        }
    }
}

/// A message and when it arrived.
#[derive(Debug, Clone)]
pub struct Arrived<T> {
    pub msg: T,
    pub at: Instant,
}

/// The writing side, held by the subscribers.
#[derive(Debug, Clone)]
pub struct InputSenders {
    pub joystick: Arc<watch::Sender<Option<Arrived<JoystickMsg>>>>,
    pub odometry: Arc<watch::Sender<Option<Arrived<OdometryMsg>>>>,
    pub scan: Arc<watch::Sender<Option<Arrived<ScanInput>>>>,
    /// `input/detection`: a real chair's object detector
    pub detection: Arc<watch::Sender<Option<Arrived<DetectionMsg>>>>,
    /// messages that did not parse
    pub invalid: Arc<AtomicU64>,
}

/// The reading side, held by the tick.
#[derive(Debug)]
pub struct InputBoard {
    joystick: watch::Receiver<Option<Arrived<JoystickMsg>>>,
    odometry: watch::Receiver<Option<Arrived<OdometryMsg>>>,
    scan: watch::Receiver<Option<Arrived<ScanInput>>>,
    detection: watch::Receiver<Option<Arrived<DetectionMsg>>>,
    pub invalid: Arc<AtomicU64>,
}

/// A new pair of ends.
pub fn input_channels() -> (InputSenders, InputBoard) {
    let (joystick, joystick_rx) = watch::channel(None);
    let (odometry, odometry_rx) = watch::channel(None);
    let (scan, scan_rx) = watch::channel(None);
    let (detection, detection_rx) = watch::channel(None);
    let invalid = Arc::new(AtomicU64::new(0));
    (
        InputSenders {
            joystick: Arc::new(joystick),
            odometry: Arc::new(odometry),
            scan: Arc::new(scan),
            detection: Arc::new(detection),
            invalid: Arc::clone(&invalid),
        },
        InputBoard {
            joystick: joystick_rx,
            odometry: odometry_rx,
            scan: scan_rx,
            detection: detection_rx,
            invalid,
        },
    )
}

impl InputSenders {
    /// Parses a payload and publishes it to the tick; a payload that does not parse is
    /// counted and dropped (the previous value stays, and goes stale).
    pub fn offer<T: serde::de::DeserializeOwned>(
        &self,
        bytes: &[u8],
        to: &watch::Sender<Option<Arrived<T>>>,
    ) {
        match serde_json::from_slice::<T>(bytes) {
            Ok(msg) => {
                to.send_replace(Some(Arrived {
                    msg,
                    at: Instant::now(),
                }));
            }
            Err(_) => {
                self.invalid.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// As [`InputSenders::offer`] for `input/scan`.
    pub fn offer_scan(&self, bytes: &[u8]) {
        match serde_json::from_slice::<ScanInputMsg>(bytes) {
            Ok(msg) => self.deliver(&self.scan, ScanInput::from(msg)),
            Err(_) => self.reject(),
        }
    }

    /// Hands a decoded message to the tick, stamped now.
    pub fn deliver<T>(&self, to: &watch::Sender<Option<Arrived<T>>>, msg: T) {
        to.send_replace(Some(Arrived {
            msg,
            at: Instant::now(),
        }));
    }

    /// Counts a message that could not be used.
    pub fn reject(&self) {
        self.invalid.fetch_add(1, Ordering::Relaxed);
    }
}

impl InputBoard {
    /// The remote joystick as a sample on the controller clock (`now_s` is the tick's time):
    /// stamped `age` seconds before the tick, so the core's joystick watchdog judges it.
    pub fn joystick(&self, now_s: f64) -> Option<(JoystickSample, JoystickTrace)> {
        let guard = self.joystick.borrow();
        let arrived = guard.as_ref()?;
        let age_s = arrived.at.elapsed().as_secs_f64();
        let sample = JoystickSample {
            stamp_s: now_s - age_s,
            axes: Joystick::new(arrived.msg.forward, arrived.msg.turn),
        };
        Some((
            sample,
            JoystickTrace {
                seq: arrived.msg.seq,
                wait_s: age_s,
            },
        ))
    }

    /// The newest odometry if younger than `timeout_s`; `None` when stale or absent.
    pub fn odometry(&self, timeout_s: f64) -> Option<(Pose, Twist)> {
        let guard = self.odometry.borrow();
        let arrived = guard.as_ref()?;
        if arrived.at.elapsed().as_secs_f64() > timeout_s {
            return None;
        }
        let [x, y, theta] = arrived.msg.pose;
        let [v, w] = arrived.msg.velocity;
        Some((Pose::new(x, y, theta), Twist::new(v, w)))
    }

    /// A detection that arrived since the previous call, as `(stamp on the controller clock,
    /// detected)`: its own stamp when it has one, else when it arrived (`now_s` is the tick's
    /// time, as for the joystick).
    pub fn new_detection(&mut self, now_s: f64) -> Option<(f64, bool)> {
        if !self.detection.has_changed().unwrap_or(false) {
            return None;
        }
        let guard = self.detection.borrow_and_update();
        let arrived = guard.as_ref()?;
        let stamp_s = arrived
            .msg
            .stamp_s
            .unwrap_or_else(|| now_s - arrived.at.elapsed().as_secs_f64());
        Some((stamp_s, arrived.msg.detected))
    }

    /// A scan that arrived since the previous call, from the sensor at its own mount (or
    /// `default_mount`, in the chair frame) on the chair at `pose`.
    pub fn new_scan(&mut self, now_s: f64, pose: &Pose, default_mount: &Pose) -> Option<LaserScan> {
        if !self.scan.has_changed().unwrap_or(false) {
            return None;
        }
        let guard = self.scan.borrow_and_update();
        let arrived = guard.as_ref()?;
        let m = &arrived.msg;
        let mount = m.mount.as_ref().unwrap_or(default_mount);
        let sensor = pose.point_in_world(nalgebra::Point2::new(mount.x, mount.y));
        Some(LaserScan {
            stamp_s: now_s - arrived.at.elapsed().as_secs_f64(),
            sensor_pose: Pose::new(sensor.x, sensor.y, pose.theta + mount.theta),
            angle_min_rad: m.angle_min_rad,
            angle_increment_rad: m.angle_increment_rad,
            range_max_m: m.range_max_m,
            ranges: m.ranges_m.clone(),
        })
    }
}
