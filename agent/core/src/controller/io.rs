//! What one tick takes in and gives out: [`Inputs`], [`Outputs`] and the [`ControllerEvent`]s
//! every client should see.

use serde::{Deserialize, Serialize};

use crate::assistance::Assisted;
use crate::autonomy::Leg;
use crate::geometry::{Pose, Twist};
use crate::safety::emergency::{EmergencyDecision, Intervention, InterventionReason};
use crate::safety::episodes::EpisodeEvent;
use crate::safety::failsafe::Watchdogs;
use crate::sensing::joystick::Joystick;
use crate::sensing::scan::LaserScan;
use crate::supervisor::{Mode, ModeCause};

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
    /// the chair's pose: in the map frame, or in the odometry frame once a correction
    /// `map ← odom` is installed ([`super::Controller::install_map`])
    pub pose: Pose,
    /// the chair's measured velocity
    pub velocity: Twist,
}

/// Something that happened and that every client should see.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum ControllerEvent {
    /// an episode of interventions started, grew stronger or has a new reason
    /// ([`crate::safety::episodes`])
    Intervention {
        intervention: Intervention,
        reason: Option<InterventionReason>,
        /// the reason in plain words
        message: String,
    },
    /// the episode ended: no intervention for `emergency.episode_hold_s`
    InterventionEnded {
        /// the strongest intervention of the episode, and its reason
        intervention: Intervention,
        reason: Option<InterventionReason>,
        duration_s: f64,
        message: String,
    },
    /// a watchdog changed state
    Watchdog { watchdogs: Watchdogs },
    /// the mode changed
    ModeChanged {
        from: String,
        to: String,
        goal: Option<String>,
        cause: ModeCause,
    },
    /// a goal was added, moved or removed
    GoalsChanged { op: String, id: String },
    /// the chair reached a goal
    GoalReached { id: String },
    /// a goal cannot be reached from where the chair is (no belief mass)
    GoalIndeterminate { id: String },
    /// a goal that was indeterminate can be reached again
    GoalReachable { id: String },
    /// a request was refused; nothing changed
    RequestRejected { request: String, error: String },
    /// explore mode found the object ([`crate::search`]); the chair stops
    ObjectFound {
        /// the chair's pose at the detection
        pose: Pose,
        /// the object's estimated position
        object: [f64; 2],
        /// the belief within the detector's view
        belief: f64,
        stamp_s: f64,
    },
    /// explore mode chose its next pose
    SearchPose { pose: Pose, reward: f64, value: f64 },
    /// explore mode gave a pose up
    SearchPoseGivenUp { pose: Pose, why: String },
    /// explore mode has nothing left to see; the chair stops
    SearchExhausted,
}

/// One goal's line in the outputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalBelief {
    pub id: String,
    /// `None` for an indeterminate goal
    pub probability: Option<f64>,
    pub reached: bool,
}

/// Everything the tick decided.
#[derive(Debug, Clone, PartialEq)]
pub struct Outputs {
    pub tick: u64,
    /// the chair's pose as the tick used it, in the map frame: the input pose, placed with the
    /// installed correction `map ← odom` when the map is built as the chair drives
    /// ([`super::Controller::install_map`])
    pub pose: Pose,
    pub mode: Mode,
    /// the joystick as the tick used it (centred when stale)
    pub joystick: Joystick,
    /// `D(u)`: the user's command
    pub cmd_user: Twist,
    /// the command after the mode supervisor and assistance
    pub cmd_assisted: Twist,
    /// the command sent to the motors: finite and within the limits
    pub cmd_safe: Twist,
    /// the strongest intervention of all safety rules on this tick, and its reason
    pub intervention: Intervention,
    pub reason: Option<InterventionReason>,
    pub watchdogs: Watchdogs,
    /// what the emergency layer simulated and decided
    pub emergency: EmergencyDecision,
    /// per goal, in goal-set order
    pub belief: Vec<GoalBelief>,
    /// the most probable reachable goal
    pub predicted_goal: Option<String>,
    /// what assistance chose and why (collaborative ticks with input only)
    pub assisted: Option<Assisted>,
    /// the autonomous leg under way (autonomous ticks only)
    pub leg: Option<Leg>,
    /// changes worth telling people about, including those caused by requests since the
    /// previous tick
    pub events: Vec<ControllerEvent>,
}

impl From<EpisodeEvent> for ControllerEvent {
    fn from(episode: EpisodeEvent) -> Self {
        match episode {
            EpisodeEvent::Intervened {
                intervention,
                reason,
            } => ControllerEvent::Intervention {
                intervention,
                reason,
                message: reason.map_or("intervention", |r| r.describe()).to_string(),
            },
            EpisodeEvent::Ended {
                strongest,
                reason,
                duration_s,
            } => ControllerEvent::InterventionEnded {
                intervention: strongest,
                reason,
                duration_s,
                message: "no intervention: driving freely again".into(),
            },
        }
    }
}
