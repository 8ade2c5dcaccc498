//! The line-oriented JSON recording of a run (SPEC §17): one object per line, tick lines and
//! event lines in time order, and a summary as the last line.
//!
//! Units: seconds, metres, radians; poses are `[x, y, theta]` in the map frame, commands and
//! velocities `[v, w]` (m/s, rad/s), joystick axes `[forward, turn]` in [−1, 1].
//!
//! A tick line describes one control tick at time `t`: the state the controller saw (`pose`,
//! `velocity`, `joystick`), what it decided (`cmd_*`, `intervention`, `reason`, `safe_pose`,
//! `collision_pose`), the clearance at `pose`, and whether the chair made contact with an
//! obstacle while it executed `cmd_safe` over the tick that followed (`collision`).

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How strongly the emergency layer or a fail-safe changed the command on a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum InterventionKind {
    /// the command passed unchanged
    #[default]
    None,
    /// the command was scaled down
    Slow,
    /// the command was replaced by zero
    Stop,
}

/// What a simulated user was doing on a tick (the user model of `agent/src/sim/user/`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UserAction {
    /// driving toward its goal along its own path
    Driving,
    /// at its goal: the stick centred
    Arrived,
    /// the chair would not move for a while: backing off, turning toward the goal
    BackingOff,
    /// … then turning on the spot toward its way
    Turning,
    /// the chair pulled the wrong way for a while: pushing harder against it
    Fighting,
    /// tired of fighting: the stick let go for a moment
    LettingGo,
    /// leaving a goal it reached facing a wall or furniture: backing out
    LeavingGoal,
}

impl UserAction {
    /// part of a fight episode (the `fights` metric)
    pub fn is_fight(self) -> bool {
        matches!(self, UserAction::Fighting | UserAction::LettingGo)
    }

    /// part of a stall recovery (the `stalls` metric)
    pub fn is_stall(self) -> bool {
        matches!(self, UserAction::BackingOff | UserAction::Turning)
    }
}

/// One control tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TickRecord {
    /// time of the tick on the (virtual) clock, s
    pub t: f64,
    /// tick number, counted by the controller from 1
    pub tick: u64,
    /// `manual` | `collaborative` | `autonomous`
    pub mode: String,
    /// the pose the controller saw, `[x, y, theta]`
    pub pose: [f64; 3],
    /// the velocity the controller saw, `[v, w]`
    pub velocity: [f64; 2],
    /// the joystick as the tick used it (zero when stale), `[forward, turn]`
    pub joystick: [f64; 2],
    /// `D(u)`, `[v, w]`
    pub cmd_user: [f64; 2],
    /// after the mode supervisor, `[v, w]`
    pub cmd_assisted: [f64; 2],
    /// sent to the motors, `[v, w]`
    pub cmd_safe: [f64; 2],
    /// per goal id: probability, or `null` when the goal is indeterminate
    pub belief: BTreeMap<String, Option<f64>>,
    pub intervention: InterventionKind,
    /// why the command was changed (`null` when it was not), in the controller's vocabulary
    pub reason: Option<String>,
    /// the chair touched an obstacle while executing this tick's command
    pub collision: bool,
    /// gap between the unpadded footprint at `pose` and the nearest obstacle, m (capped; see
    /// the simulator's docs)
    pub clearance_m: f64,
    /// the emergency layer's safe pose, when it found a collision on the commanded arc
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub safe_pose: Option<[f64; 3]>,
    /// the first forward-simulated pose in collision
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub collision_pose: Option<[f64; 3]>,
    /// whether the simulated user attended to driving on this tick (`false`: on the secondary
    /// task); absent when the driver is not a simulated user
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attending: Option<bool>,
    /// collaborative ticks with input: the arbitration's authority over the goals, [0, 1]
    /// (`docs/arbitration.md`); absent otherwise
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub authority: Option<f64>,
    /// collaborative ticks with input: the user's unsteadiness, [0, 1]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unsteadiness: Option<f64>,
    /// an escape manoeuvre moved a stalled chair on this tick
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub escaping: bool,
    /// what the simulated user was doing; absent when the driver is not a simulated user
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub user_action: Option<UserAction>,
    /// the goal the simulated user was heading for (it changes on a tour or a change of
    /// mind); absent when the driver is not a simulated user
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub user_goal: Option<String>,
}

/// One event line: `{"t": s, "event": "<kind>", ...details}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct EventRecord {
    /// time of the event, s
    pub t: f64,
    #[serde(flatten)]
    pub kind: EventKind,
}

/// What happened; serialised as `"event": "<snake_case name>"` beside its fields.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum EventKind {
    /// the run started
    Start {
        scenario: String,
        seed: u64,
        mode: String,
        /// the goal the driver means: the simulated user's goal, else the success goal, else
        /// the autonomous goal (SPEC §14 prediction accuracy)
        #[serde(default, skip_serializing_if = "Option::is_none")]
        goal: Option<String>,
        /// shortest collision-free path from the start to `goal`, m (SPEC §14 time ratio)
        #[serde(default, skip_serializing_if = "Option::is_none")]
        optimal_path_m: Option<f64>,
        /// the speed `T_optimal` assumes (the chair's top forward speed), m/s
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_speed_mps: Option<f64>,
        /// radial joystick dead band, normalised deflection
        #[serde(default, skip_serializing_if = "Option::is_none")]
        dead_band: Option<f64>,
    },
    /// an episode of interventions started, grew stronger, or has a new reason (interventions
    /// that end and start again within `emergency.episode_hold_s` are one episode)
    Intervention {
        intervention: InterventionKind,
        reason: Option<String>,
        /// the reason in plain words
        message: String,
    },
    /// the episode of interventions ended (none for `emergency.episode_hold_s`)
    InterventionEnded {
        /// the strongest intervention of the episode, and its reason
        intervention: InterventionKind,
        reason: Option<String>,
        /// from its first intervening tick to its last, s
        duration_s: f64,
        message: String,
    },
    /// a watchdog changed state (`fresh` | `stale` | `lost`)
    Watchdog { joystick: String, laser: String },
    /// the mode changed (`cause`: `request` | `take_over` | `stop` | `goal_lost` |
    /// `object_found`)
    ModeChanged {
        from: String,
        to: String,
        goal: Option<String>,
        cause: String,
    },
    /// a goal was added, moved or removed (`op`: `add` | `move` | `remove`)
    GoalsChanged { op: String, id: String },
    /// the chair reached a goal
    GoalReached { id: String },
    /// a goal cannot be reached from where the chair is: it has no belief mass
    GoalIndeterminate { id: String },
    /// an indeterminate goal can be reached again
    GoalReachable { id: String },
    /// a request was refused and changed nothing
    RequestRejected { request: String, error: String },
    /// explore mode: the object was detected with the belief within the detector's view above
    /// `search.found_threshold`; the chair brakes to rest (the mode goes to `stopped`)
    ObjectFound {
        /// the chair's pose at the detection
        pose: [f64; 3],
        /// the object's estimated position (the belief-weighted centre of the view)
        object: [f64; 2],
        /// the belief within the view
        belief: f64,
        /// the detection's time, s
        stamp_s: f64,
    },
    /// explore mode: the next pose the chair drives to, with its reward (expected detection)
    /// and value
    SearchPose {
        pose: [f64; 3],
        reward: f64,
        value: f64,
    },
    /// explore mode: a pose given up (`why`: `unreachable` | `not reached in time` |
    /// `no progress`: the chair came no nearer by half a metre along the way for
    /// `search.progress_timeout_s` | `cannot turn there`: it arrived but could not turn to the
    /// pose's heading | `cannot get nearer`: its final approach was blocked short of the pose)
    SearchPoseGivenUp { pose: [f64; 3], why: String },
    /// explore mode: no reachable pose sees any belief; the chair stops without the object
    SearchExhausted {},
    /// a control request that named who sent it (`"by"` in its body, as the dashboard does
    /// for its signed-in user) was answered: the agent's own audit trail
    ControlRequest {
        /// `ctl/goals` | `ctl/mode` | `ctl/stop`
        request: String,
        by: String,
        /// the body as received
        body: serde_json::Value,
        ok: bool,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        error: Option<String>,
    },
    /// the agent restored its goal set from its goals file at start (`--goals-file`): it
    /// replaced the configured goals; `refused` says which stored goals the map no longer allows
    GoalsRestored {
        file: String,
        goals: usize,
        refused: Vec<String>,
    },
    /// the goals file could not be used: it was renamed to `kept_as`, and the agent started
    /// with the configured goals
    GoalsFileUnusable {
        file: String,
        error: String,
        kept_as: String,
    },
    /// the chair came into contact with an obstacle (`map` or `pedestrian`)
    Collision { pose: [f64; 3], obstacle: String },
    /// a scripted fault began (`joystick_dropout` | `laser_dropout` | `laser_freeze`)
    FaultStart { fault: String },
    /// a scripted fault ended
    FaultEnd { fault: String },
    /// the success criterion was met
    Success { goal: String },
    /// the run ended (`success` | `duration`)
    End { reason: String },
    /// a recorded session began (`ctl/session`, or automatically); `driver` is a pseudonym
    SessionStarted {
        id: String,
        driver: Option<String>,
        purpose: String,
    },
    /// the recorded session ended (`reason`: `request` | `new_session` | `agent_stopped`)
    SessionEnded { id: String, reason: String },
}

/// How often each intervention kind occurred.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InterventionCounts {
    /// episodes: `intervention` events of kind `slow` (repeats within
    /// `emergency.episode_hold_s` are one)
    pub slow: u64,
    /// episodes: `intervention` events of kind `stop` — the hard stops
    pub stop: u64,
    /// ticks with intervention `slow`
    pub slow_ticks: u64,
    /// ticks with intervention `stop`
    pub stop_ticks: u64,
}

/// The outcome of a run and its metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    pub scenario: String,
    pub seed: u64,
    pub mode: String,
    /// the success criterion was met (always `false` without one)
    pub success: bool,
    /// `success` | `duration`
    pub outcome: String,
    /// simulated time when the run ended, s
    pub time_s: f64,
    pub ticks: u64,
    /// contact episodes: contacts less than 1 s apart count once (a chair pressed against an
    /// obstacle touches it on many ticks)
    pub collisions: u64,
    /// ticks with a contact
    pub collision_ticks: u64,
    /// smallest clearance over the run, m
    pub min_clearance_m: f64,
    pub interventions: InterventionCounts,
    /// path length driven by the axle centre, m
    pub distance_m: f64,
    /// pose and velocity at the end of the run
    pub final_pose: [f64; 3],
    pub final_velocity: [f64; 2],
    /// clearance at `final_pose`, m
    pub final_clearance_m: f64,
    /// the metrics of SPEC §14, computed from the run's own ticks (absent in recordings made
    /// before they existed)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metrics: Option<Box<RunMetrics>>,
}

/// The metrics of SPEC §14 of one run (see `wheelchair_core::metrics` for the definitions).
/// Per-axis values are `[forward, turn]`; `null` where a metric does not apply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RunMetrics {
    /// s
    pub time_spent_s: f64,
    /// shortest path length / top speed, s
    pub time_optimal_s: Option<f64>,
    /// `T_optimal / T_spent`
    pub time_ratio: Option<f64>,
    /// contact episodes
    pub collisions: u64,
    pub collision_ticks: u64,
    /// episodes of the `stop` intervention (stop ticks less than 0.5 s apart count once);
    /// 0 in recordings made before it existed
    #[serde(default)]
    pub hard_stops: u64,
    /// episodes of the simulated user fighting a chair that pulled the wrong way; `null`
    /// without a simulated user (and in recordings made before it existed)
    #[serde(default)]
    pub fights: Option<u64>,
    /// episodes of the simulated user recovering from a chair that would not move; `null`
    /// without a simulated user
    #[serde(default)]
    pub stalls: Option<u64>,
    /// departures of the stick from the dead band
    pub inputs: u64,
    pub inputs_per_min: f64,
    /// α of the run's own stick (10 Hz), per axis
    pub alpha_run: [f64; 2],
    /// α that scaled the entropy bins, per axis
    pub alpha: [f64; 2],
    /// `baseline` (the same user's manual run) | `run` (this run)
    pub alpha_source: String,
    /// behavioural entropy per axis, in [0, 1]
    pub entropy: [Option<f64>; 2],
    /// mean of the axes' entropy, %
    pub entropy_pct: Option<f64>,
    /// prediction-error counts in Nakayama's 9 bins, per axis
    pub error_bins: [[u64; 9]; 2],
    /// share of the time on the secondary task
    pub neglect_rate: Option<f64>,
    pub secondary_tasks: Option<u64>,
    pub secondary_tasks_per_min: Option<f64>,
    /// share of ticks whose most probable goal is the true one
    pub prediction_accuracy: Option<f64>,
    /// the same per tenth of the path driven
    pub prediction_accuracy_by_decile: [Option<f64>; 10],
    /// joystick samples at 10 Hz
    pub joystick_samples: usize,
}

/// The last line of a recording: `{"summary": {...}}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SummaryRecord {
    pub summary: Summary,
}

/// Any line of a recording, for readers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RecordLine {
    Summary(SummaryRecord),
    Event(EventRecord),
    Tick(Box<TickRecord>),
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tick() -> TickRecord {
        TickRecord {
            t: 0.02,
            tick: 2,
            mode: "manual".into(),
            pose: [1.0, 2.0, 0.5],
            velocity: [0.1, 0.0],
            joystick: [1.0, 0.0],
            cmd_user: [1.0, 0.0],
            cmd_assisted: [1.0, 0.0],
            cmd_safe: [0.5, 0.0],
            belief: BTreeMap::new(),
            intervention: InterventionKind::Slow,
            reason: Some("obstacle_ahead".into()),
            collision: false,
            clearance_m: 0.8,
            safe_pose: Some([2.0, 2.0, 0.5]),
            collision_pose: None,
            attending: None,
            authority: None,
            unsteadiness: None,
            escaping: false,
            user_action: None,
            user_goal: None,
        }
    }

    #[test]
    fn tick_line_has_the_spec_fields() {
        let json = serde_json::to_value(tick()).expect("serialises");
        let keys: Vec<&str> = json
            .as_object()
            .expect("object")
            .keys()
            .map(String::as_str)
            .collect();
        for key in [
            "t",
            "tick",
            "mode",
            "pose",
            "velocity",
            "joystick",
            "cmd_user",
            "cmd_assisted",
            "cmd_safe",
            "belief",
            "intervention",
            "reason",
            "collision",
            "clearance_m",
            "safe_pose",
        ] {
            assert!(keys.contains(&key), "missing {key} in {json}");
        }
        assert!(!keys.contains(&"collision_pose"));
        assert!(
            !keys.contains(&"attending"),
            "absent without a simulated user"
        );
        assert_eq!(json["intervention"], "slow");
        assert_eq!(json["belief"], serde_json::json!({}));
    }

    /// Lines written before the metrics existed still read (the new fields are optional).
    #[test]
    fn lines_without_the_metric_fields_read_back() {
        let start: EventRecord = serde_json::from_str(
            r#"{"t":0.0,"event":"start","scenario":"s","seed":1,"mode":"manual"}"#,
        )
        .expect("old start line");
        assert!(matches!(start.kind, EventKind::Start { goal: None, .. }));
        let mut json = serde_json::to_value(tick()).expect("serialises");
        json["attending"] = serde_json::json!(false);
        json["user_action"] = serde_json::json!("letting_go");
        json["user_goal"] = serde_json::json!("door");
        let back: TickRecord = serde_json::from_value(json).expect("parses");
        assert_eq!(back.attending, Some(false));
        assert_eq!(back.user_action, Some(UserAction::LettingGo));
        assert_eq!(back.user_goal.as_deref(), Some("door"));
        // a summary's metrics written before hard stops, fights and stalls were counted
        let old = r#"{"time_spent_s":3.0,"time_optimal_s":null,"time_ratio":null,
            "collisions":0,"collision_ticks":0,"inputs":1,"inputs_per_min":20.0,
            "alpha_run":[0.1,0.1],"alpha":[0.1,0.1],"alpha_source":"run",
            "entropy":[0.5,0.5],"entropy_pct":50.0,"error_bins":[[0,0,0,0,1,0,0,0,0],
            [0,0,0,0,1,0,0,0,0]],"neglect_rate":null,"secondary_tasks":null,
            "secondary_tasks_per_min":null,"prediction_accuracy":null,
            "prediction_accuracy_by_decile":[null,null,null,null,null,null,null,null,null,null],
            "joystick_samples":30}"#;
        let m: RunMetrics = serde_json::from_str(old).expect("old metrics");
        assert_eq!((m.hard_stops, m.fights, m.stalls), (0, None, None));
    }

    #[test]
    fn event_line_is_flat() {
        let e = EventRecord {
            t: 1.5,
            kind: EventKind::Intervention {
                intervention: InterventionKind::Stop,
                reason: Some("cannot_stop_in_time".into()),
                message: "full brake".into(),
            },
        };
        let text = serde_json::to_string(&e).expect("serialises");
        assert_eq!(
            text,
            r#"{"t":1.5,"event":"intervention","intervention":"stop","reason":"cannot_stop_in_time","message":"full brake"}"#
        );
        let back: EventRecord = serde_json::from_str(&text).expect("parses");
        assert_eq!(back, e);
    }

    #[test]
    fn every_line_kind_reads_back() {
        let summary = SummaryRecord {
            summary: Summary {
                scenario: "s".into(),
                seed: 1,
                mode: "manual".into(),
                success: true,
                outcome: "success".into(),
                time_s: 3.0,
                ticks: 150,
                collisions: 0,
                collision_ticks: 0,
                min_clearance_m: 0.1,
                interventions: InterventionCounts::default(),
                distance_m: 2.0,
                final_pose: [0.0; 3],
                final_velocity: [0.0; 2],
                final_clearance_m: 0.2,
                metrics: None,
            },
        };
        let lines = [
            RecordLine::Tick(Box::new(tick())),
            RecordLine::Event(EventRecord {
                t: 0.0,
                kind: EventKind::FaultStart {
                    fault: "laser_freeze".into(),
                },
            }),
            RecordLine::Summary(summary),
        ];
        for line in lines {
            let text = serde_json::to_string(&line).expect("serialises");
            let back: RecordLine = serde_json::from_str(&text).expect("parses");
            assert_eq!(back, line, "{text}");
        }
    }
}
