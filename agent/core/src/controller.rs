//! One control tick as one pure function (STYLE 2): [`Controller::step`].
//! (being written)

use crate::config::Config;
use crate::geometry::{Pose, Twist};
use crate::map::OccupancyGrid;
use crate::safety::emergency::{EmergencyDecision, Intervention};
use crate::sensing::joystick::Joystick;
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
    /// a scan that arrived since the previous tick, if any
    pub scan: Option<LaserScan>,
    /// the chair's pose in the map frame
    pub pose: Pose,
    /// the chair's measured velocity
    pub velocity: Twist,
}

/// Everything the tick decided.
#[derive(Debug, Clone, PartialEq)]
pub struct Outputs {
    pub tick: u64,
    /// the joystick as the tick used it (zero when stale)
    pub joystick: Joystick,
    /// `D(u)`: the user's command
    pub cmd_user: Twist,
    /// the command after the mode supervisor (equal to `cmd_user` in manual mode)
    pub cmd_assisted: Twist,
    /// the command sent to the motors
    pub cmd_safe: Twist,
    pub intervention: Intervention,
    pub emergency: EmergencyDecision,
}

/// The onboard controller: owns the costmap and safety state between ticks.
#[derive(Debug)]
pub struct Controller {
    config: Config,
    tick: u64,
}

impl Controller {
    pub fn new(config: Config, map: &OccupancyGrid) -> Self {
        let _ = map;
        Self { config, tick: 0 }
    }

    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Runs one tick.
    pub fn step(&mut self, inputs: &Inputs) -> Outputs {
        self.tick += 1;
        let _ = inputs;
        Outputs {
            tick: self.tick,
            joystick: Joystick::CENTERED,
            cmd_user: Twist::ZERO,
            cmd_assisted: Twist::ZERO,
            cmd_safe: Twist::ZERO,
            intervention: Intervention::None,
            emergency: EmergencyDecision::default(),
        }
    }
}
