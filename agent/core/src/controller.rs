//! One control tick as one pure function (STYLE 2): [`Controller::step`].
//!
//! ```text
//! joystick ─► watchdogs ─► D(u) ─► supervisor ─► fail-safe limits ─► emergency layer ─► sanitise ─► cmd_safe
//! scan ─────► costmap (obstacle layer) + laser points ───────────────────┘
//! ```
//!
//! The controller owns what must persist between ticks (costmap, newest scan, last decision)
//! and nothing else: time arrives as `Inputs::now_s`, and everything it decides leaves as data
//! in [`Outputs`]. The same tick runs in unit tests, the simulator and on a robot.

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::costmap::LayeredCostmap;
use crate::geometry::{Pose, Twist};
use crate::map::OccupancyGrid;
use crate::safety::collision::{LaserPoints, Obstacles};
use crate::safety::emergency::{
    EmergencyDecision, EmergencyLayer, Intervention, InterventionReason,
};
use crate::safety::failsafe::{JoystickHealth, Watchdogs, sanitize_command};
use crate::sensing::joystick::{Joystick, manual_command};
use crate::sensing::scan::LaserScan;

/// A joystick reading and when it was taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JoystickSample {
    pub stamp_s: f64,
    pub axes: Joystick,
}

/// Everything the tick needs, read at the start of the tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Inputs {
    /// controller clock, seconds (the simulator's virtual clock, or the robot's monotonic clock)
    pub now_s: f64,
    /// the newest joystick reading, if any has ever arrived
    pub joystick: Option<JoystickSample>,
    /// a scan that arrived since the previous tick, if any (a scan no newer than the last one
    /// used is ignored, so a frozen driver re-sending old data goes stale)
    pub scan: Option<LaserScan>,
    /// the chair's pose in the map frame
    pub pose: Pose,
    /// the chair's measured velocity
    pub velocity: Twist,
}

/// Something that happened on a tick and that every client should see.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum ControllerEvent {
    /// the safety decision changed (published only on change)
    Intervention {
        intervention: Intervention,
        reason: Option<InterventionReason>,
        /// the reason in plain words
        message: String,
    },
    /// a watchdog changed state
    Watchdog { watchdogs: Watchdogs },
}

/// Everything the tick decided.
#[derive(Debug, Clone, PartialEq)]
pub struct Outputs {
    pub tick: u64,
    /// the joystick as the tick used it (centred when stale)
    pub joystick: Joystick,
    /// `D(u)`: the user's command
    pub cmd_user: Twist,
    /// the command after the mode supervisor (equal to `cmd_user` in manual mode)
    pub cmd_assisted: Twist,
    /// the command sent to the motors: finite and within the limits
    pub cmd_safe: Twist,
    /// the strongest intervention of all safety rules on this tick, and its reason
    pub intervention: Intervention,
    pub reason: Option<InterventionReason>,
    pub watchdogs: Watchdogs,
    /// what the emergency layer simulated and decided
    pub emergency: EmergencyDecision,
    /// changes worth telling people about
    pub events: Vec<ControllerEvent>,
}

/// The onboard controller: owns the costmap and safety state between ticks.
#[derive(Debug)]
pub struct Controller {
    config: Config,
    costmap: LayeredCostmap,
    emergency: EmergencyLayer,
    laser_points: LaserPoints,
    last_scan_stamp_s: Option<f64>,
    tick: u64,
    last_safety: (Intervention, Option<InterventionReason>),
    last_watchdogs: Option<Watchdogs>,
}

impl Controller {
    pub fn new(config: Config, map: &OccupancyGrid) -> Self {
        let costmap = LayeredCostmap::new(map, &config.costmap, &config.robot.footprint);
        let emergency = EmergencyLayer::new(
            config.emergency,
            config.padded_footprint(),
            config.failsafe.creep_speed_mps,
        );
        Self {
            config,
            costmap,
            emergency,
            laser_points: LaserPoints::default(),
            last_scan_stamp_s: None,
            tick: 0,
            last_safety: (Intervention::None, None),
            last_watchdogs: None,
        }
    }

    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The layered costmap as of the last tick.
    pub fn costmap(&self) -> &LayeredCostmap {
        &self.costmap
    }

    /// Runs one tick.
    pub fn step(&mut self, inputs: &Inputs) -> Outputs {
        self.tick += 1;
        let config = &self.config;
        if let Some(scan) = &inputs.scan {
            let is_newer = self
                .last_scan_stamp_s
                .is_none_or(|last| scan.stamp_s > last);
            if is_newer && scan.stamp_s.is_finite() {
                self.costmap.update_scan(scan);
                self.laser_points = LaserPoints::new(scan.hit_points());
                self.last_scan_stamp_s = Some(scan.stamp_s);
            }
        }

        let watchdogs = Watchdogs::assess(
            &config.failsafe,
            inputs.now_s,
            inputs.joystick.map(|j| j.stamp_s),
            self.last_scan_stamp_s,
        );
        let joystick = match (watchdogs.joystick, inputs.joystick) {
            (JoystickHealth::Fresh, Some(sample)) => sample.axes.sanitized(),
            _ => Joystick::CENTERED,
        };
        let cmd_user = manual_command(joystick, config.joystick_dead_band, &config.robot.limits);
        // The mode supervisor (collaborative, autonomous) arrives with goal prediction.
        let cmd_assisted = cmd_user;

        let (limited, failsafe_intervention) =
            watchdogs.speed_limit(&config.failsafe).apply(cmd_assisted);
        let failsafe_reason = watchdogs.speed_limit(&config.failsafe).reason;

        let odometry_is_valid = inputs.pose.is_finite() && inputs.velocity.is_finite();
        let emergency = if odometry_is_valid {
            let obstacles = Obstacles {
                costmap: self.costmap.master(),
                laser_points: &self.laser_points,
                unknown_is_lethal: config.costmap.unknown_is_lethal,
            };
            self.emergency.check(
                &obstacles,
                &inputs.pose,
                inputs.velocity,
                limited,
                config.tick_s(),
            )
        } else {
            EmergencyDecision {
                command: Twist::ZERO,
                intervention: Intervention::Stop,
                reason: Some(InterventionReason::InvalidCommand),
                ..EmergencyDecision::default()
            }
        };
        let (cmd_safe, was_sanitized) = sanitize_command(emergency.command, &config.robot.limits);

        // The strongest intervention wins; on a tie, the stage nearest the motors names it.
        let mut safety = (
            failsafe_intervention,
            failsafe_reason.filter(|_| failsafe_intervention != Intervention::None),
        );
        if emergency.intervention >= safety.0 && emergency.intervention != Intervention::None {
            safety = (emergency.intervention, emergency.reason);
        }
        if was_sanitized && safety.0 == Intervention::None {
            safety = (Intervention::Slow, Some(InterventionReason::InvalidCommand));
        }

        let mut events = Vec::new();
        if safety != self.last_safety {
            events.push(ControllerEvent::Intervention {
                intervention: safety.0,
                reason: safety.1,
                message: safety
                    .1
                    .map_or("no intervention", |r| r.describe())
                    .to_string(),
            });
            self.last_safety = safety;
        }
        if self.last_watchdogs != Some(watchdogs) {
            events.push(ControllerEvent::Watchdog { watchdogs });
            self.last_watchdogs = Some(watchdogs);
        }

        Outputs {
            tick: self.tick,
            joystick,
            cmd_user,
            cmd_assisted,
            cmd_safe,
            intervention: safety.0,
            reason: safety.1,
            watchdogs,
            emergency,
            events,
        }
    }
}
