//! One control tick as one pure function (STYLE 2): [`Controller::step`].
//!
//! ```text
//! joystick ─► watchdogs ─► D(u) ─┬─► prediction: belief b(g) ◄── cost-to-go fields (newest finished)
//!                                └─► supervisor (manual / collaborative / autonomous / stopped)
//!                                       └─► assistance: argmin_a Σ b(g) Q_g(x, a, u)
//!                                             └─► fail-safe limits ─► emergency layer ─► sanitise ─► cmd_safe
//! scan ─► costmap (obstacle layer) + laser points ───────────────────────┘
//! ```
//!
//! The controller owns what must persist between ticks (costmap, goals, belief, mode, newest
//! fields, last decision) and nothing else: time arrives as `Inputs::now_s`, cost-to-go fields
//! arrive through [`Controller::install_fields`] when the caller has computed a
//! [`PlanningRequest`] off the tick, and everything decided leaves as data in [`Outputs`].

use std::sync::Arc;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::assistance::candidates::{SpeedRange, dynamic_window};
use crate::assistance::{GoalTerm, Weights, best_command};
use crate::config::Config;
use crate::costmap::footprint_cost::footprint_edge_cost_with_outside;
use crate::costmap::{Costmap, INSCRIBED, LETHAL, LayeredCostmap, NO_INFORMATION};
use crate::geometry::{Pose, Twist};
use crate::goals::{GoalChange, GoalError, GoalSet};
use crate::map::OccupancyGrid;
use crate::planner::{CostField, FieldSet, GoalId, PlannerConfig};
use crate::prediction::{Belief, GoalValue, PredictionConfig, evidence};
use crate::safety::collision::{LaserPoints, Obstacles};
use crate::safety::emergency::{
    EmergencyDecision, EmergencyLayer, Intervention, InterventionReason,
};
use crate::safety::failsafe::{JoystickHealth, Watchdogs, sanitize_command};
use crate::sensing::joystick::{Joystick, manual_command};
use crate::sensing::scan::LaserScan;
use crate::supervisor::{Mode, ModeCause, ReachRule, ReachTracker, TakeOverDetector};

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

/// Something that happened and that every client should see.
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
    /// changes worth telling people about, including those caused by requests since the
    /// previous tick
    pub events: Vec<ControllerEvent>,
}

/// A mode a client may ask for.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum ModeRequest {
    Manual,
    Collaborative,
    /// drive to this goal, or to the most probable one
    Autonomous {
        goal: Option<String>,
    },
}

/// Why a mode request was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModeError {
    #[error("no goal with id {0:?}")]
    UnknownGoal(String),
    #[error("autonomous mode needs a goal and there is none")]
    NoGoal,
    #[error("goal {0:?} cannot be reached from where the chair is")]
    Unreachable(String),
}

/// The work of one recomputation of the cost-to-go fields, to run off the tick
/// ([`PlanningRequest::run`] is pure and may take tens of milliseconds on a large map).
#[derive(Debug, Clone)]
pub struct PlanningRequest {
    sequence: u64,
    goals: Vec<crate::planner::Goal>,
    costmap: Arc<Costmap>,
    costmap_version: u64,
    config: PlannerConfig,
    previous: Arc<FieldSet>,
}

/// The result of a [`PlanningRequest`].
#[derive(Debug, Clone)]
pub struct PlannedFields {
    sequence: u64,
    fields: FieldSet,
}

impl PlanningRequest {
    /// Computes the fields, reusing those of the previous set that are still valid.
    pub fn run(&self) -> PlannedFields {
        PlannedFields {
            sequence: self.sequence,
            fields: self.previous.recompute(
                &self.goals,
                &self.costmap,
                self.costmap_version,
                &self.config,
            ),
        }
    }
}

/// A goal as one tick sees it.
#[derive(Debug, Clone, Copy)]
enum GoalState<'f> {
    /// no cost-to-go field for its current pose yet
    Unplanned,
    /// its field is infinite at the chair: indeterminate
    Unreachable,
    Reachable(GoalValue<'f, CostField>),
}

/// The onboard controller.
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

    goals: GoalSet,
    /// the planner's key of each goal, in goal-set order (stable across moves)
    goal_keys: Vec<u32>,
    next_goal_key: u32,
    belief: Belief,
    reach: Vec<ReachTracker>,
    /// last known reachability per goal (`None` until its field arrives)
    reachable: Vec<Option<bool>>,
    fields: Arc<FieldSet>,
    installed_sequence: u64,
    requested_sequence: u64,
    last_request: Option<(u64, u64, f64)>,
    mode: Mode,
    takeover: TakeOverDetector,
    last_belief_update_s: Option<f64>,
    /// the previous tick's `cmd_assisted`: the centre of assistance's dynamic window
    last_assisted: Twist,
    pending_events: Vec<ControllerEvent>,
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
            goals: GoalSet::default(),
            goal_keys: Vec::new(),
            next_goal_key: 0,
            belief: Belief::uniform(0),
            reach: Vec::new(),
            reachable: Vec::new(),
            fields: Arc::new(FieldSet::default()),
            installed_sequence: 0,
            requested_sequence: 0,
            last_request: None,
            mode: Mode::Manual,
            takeover: TakeOverDetector::default(),
            last_belief_update_s: None,
            last_assisted: Twist::ZERO,
            pending_events: Vec::new(),
        }
    }

    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The layered costmap as of the last tick.
    pub fn costmap(&self) -> &LayeredCostmap {
        &self.costmap
    }

    pub fn mode(&self) -> &Mode {
        &self.mode
    }

    pub fn goals(&self) -> &GoalSet {
        &self.goals
    }

    /// The newest installed cost-to-go field of a goal, if it matches the goal's pose.
    pub fn field(&self, id: &str) -> Option<&CostField> {
        let i = self.goals.index_of(id)?;
        self.current_field(i)
    }

    fn current_field(&self, i: usize) -> Option<&CostField> {
        let key = *self.goal_keys.get(i)?;
        let goal = self.goals.goals().get(i)?;
        self.fields
            .get(GoalId(key))
            .filter(|f| f.goal() == goal.pose)
    }

    fn reject<T, E: std::fmt::Display>(&mut self, request: String, error: E) -> Result<T, E> {
        self.pending_events.push(ControllerEvent::RequestRejected {
            request,
            error: error.to_string(),
        });
        Err(error)
    }

    /// Refuses a goal pose outside the map or inside (or within the inscribed radius of) an
    /// obstacle in the current costmap.
    fn check_goal_position(&self, id: &str, pose: &Pose) -> Result<(), GoalError> {
        let master = self.costmap.master();
        let Some((ix, iy)) = master.geometry.cell_of(pose.position()) else {
            return Err(GoalError::OutsideMap {
                id: id.to_string(),
                x: pose.x,
                y: pose.y,
            });
        };
        let cost = master.get(ix, iy).unwrap_or(LETHAL);
        let blocked = cost == LETHAL
            || cost == INSCRIBED
            || (cost == NO_INFORMATION && self.config.costmap.unknown_is_lethal);
        if blocked {
            return Err(GoalError::InObstacle {
                id: id.to_string(),
                x: pose.x,
                y: pose.y,
                cost,
            });
        }
        Ok(())
    }

    /// Adds a goal; it starts from the prior. Refused requests change nothing.
    pub fn add_goal(&mut self, id: &str, pose: Pose) -> Result<(), GoalError> {
        let checked = self
            .goals
            .check_add(id, &pose)
            .and_then(|()| self.check_goal_position(id, &pose));
        if let Err(e) = checked {
            return self.reject(format!("add goal {id:?}"), e);
        }
        self.goals.add(id, pose)?;
        self.goal_keys.push(self.next_goal_key);
        self.next_goal_key += 1;
        self.belief.push_goal(&self.config.prediction);
        self.reach.push(ReachTracker::default());
        self.reachable.push(None);
        self.pending_events.push(ControllerEvent::GoalsChanged {
            op: "add".into(),
            id: id.into(),
        });
        Ok(())
    }

    /// Moves a goal; its belief restarts from the prior.
    pub fn move_goal(&mut self, id: &str, pose: Pose) -> Result<(), GoalError> {
        let checked = self
            .goals
            .check_move(id, &pose)
            .and_then(|_| self.check_goal_position(id, &pose));
        if let Err(e) = checked {
            return self.reject(format!("move goal {id:?}"), e);
        }
        if let GoalChange::Moved(i) = self.goals.move_goal(id, pose)? {
            self.belief.reset_goal(i, &self.config.prediction);
            self.reach[i] = ReachTracker::default();
            self.reachable[i] = None;
        }
        self.pending_events.push(ControllerEvent::GoalsChanged {
            op: "move".into(),
            id: id.into(),
        });
        Ok(())
    }

    /// Removes a goal. Removing the autonomous goal stops the chair.
    pub fn remove_goal(&mut self, id: &str) -> Result<(), GoalError> {
        let i = match self.goals.remove(id) {
            Ok(GoalChange::Removed(i)) => i,
            Ok(_) => return Ok(()),
            Err(e) => return self.reject(format!("remove goal {id:?}"), e),
        };
        self.goal_keys.remove(i);
        self.belief.remove_goal(i, &self.config.prediction);
        self.reach.remove(i);
        self.reachable.remove(i);
        self.pending_events.push(ControllerEvent::GoalsChanged {
            op: "remove".into(),
            id: id.into(),
        });
        if matches!(&self.mode, Mode::Autonomous { goal } if goal == id) {
            self.switch_mode(Mode::Stopped, ModeCause::GoalLost);
        }
        Ok(())
    }

    /// Switches mode. Autonomous needs a goal: the one named, or the most probable one.
    pub fn set_mode(&mut self, request: ModeRequest) -> Result<Mode, ModeError> {
        let mode = match request {
            ModeRequest::Manual => Mode::Manual,
            ModeRequest::Collaborative => Mode::Collaborative,
            ModeRequest::Autonomous { goal } => {
                let chosen = match goal {
                    Some(id) => id,
                    None => match self
                        .belief
                        .most_probable()
                        .and_then(|i| self.goals.goals().get(i))
                    {
                        Some(g) => g.id.clone(),
                        None => {
                            let request = "mode autonomous".to_string();
                            return self.reject(request, ModeError::NoGoal);
                        }
                    },
                };
                let Some(i) = self.goals.index_of(&chosen) else {
                    return self.reject(
                        format!("mode autonomous to {chosen:?}"),
                        ModeError::UnknownGoal(chosen),
                    );
                };
                if self.reachable.get(i) == Some(&Some(false)) {
                    return self.reject(
                        format!("mode autonomous to {chosen:?}"),
                        ModeError::Unreachable(chosen),
                    );
                }
                self.reach[i] = ReachTracker::default();
                Mode::Autonomous { goal: chosen }
            }
        };
        self.switch_mode(mode.clone(), ModeCause::Request);
        Ok(mode)
    }

    /// Brings the chair to rest with the braking deceleration and holds it until a mode is
    /// chosen again.
    pub fn stop(&mut self) {
        self.switch_mode(Mode::Stopped, ModeCause::Stop);
    }

    fn switch_mode(&mut self, to: Mode, cause: ModeCause) {
        let goal = match &to {
            Mode::Autonomous { goal } => Some(goal.clone()),
            _ => None,
        };
        self.pending_events.push(ControllerEvent::ModeChanged {
            from: self.mode.name().into(),
            to: to.name().into(),
            goal,
            cause,
        });
        self.takeover.reset();
        self.mode = to;
    }

    /// The fields to compute next, when the goals changed since the last request, or the
    /// costmap did and `planner.replan_period_s` (at least a laser period) has passed. Run it off the tick and hand
    /// the result to [`Controller::install_fields`].
    pub fn planning_request(&mut self, now_s: f64) -> Option<PlanningRequest> {
        let goals_version = self.goals.version();
        let costmap_version = self.costmap.version();
        let period_s = self
            .config
            .planner
            .replan_period_s
            .max(1.0 / self.config.laser.rate_hz);
        let due = match self.last_request {
            None => true,
            Some((g, c, at)) => {
                g != goals_version || (c != costmap_version && now_s - at >= period_s - 1e-9)
            }
        };
        if !due || self.goals.is_empty() {
            return None;
        }
        self.last_request = Some((goals_version, costmap_version, now_s));
        self.requested_sequence += 1;
        let goals = self
            .goals
            .goals()
            .iter()
            .zip(&self.goal_keys)
            .map(|(g, &k)| crate::planner::Goal {
                id: GoalId(k),
                pose: g.pose,
            })
            .collect();
        Some(PlanningRequest {
            sequence: self.requested_sequence,
            goals,
            costmap: Arc::new(self.costmap.master().clone()),
            costmap_version,
            config: self.config.planner,
            previous: Arc::clone(&self.fields),
        })
    }

    /// Installs fields computed from a [`PlanningRequest`]; older results than the installed
    /// ones are ignored.
    pub fn install_fields(&mut self, planned: PlannedFields) {
        if planned.sequence > self.installed_sequence {
            self.installed_sequence = planned.sequence;
            self.fields = Arc::new(planned.fields);
        }
    }

    /// Runs one tick.
    pub fn step(&mut self, inputs: &Inputs) -> Outputs {
        self.tick += 1;
        let now_s = inputs.now_s;
        let tick_s = self.config.tick_s();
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
            &self.config.failsafe,
            now_s,
            inputs.joystick.map(|j| j.stamp_s),
            self.last_scan_stamp_s,
        );
        let joystick = match (watchdogs.joystick, inputs.joystick) {
            (JoystickHealth::Fresh, Some(sample)) => sample.axes.sanitized(),
            _ => Joystick::CENTERED,
        };
        let dead_band = self.config.joystick_dead_band;
        let informative = !joystick.is_in_dead_band(dead_band);
        let cmd_user = manual_command(joystick, dead_band, &self.config.robot.limits);
        let odometry_is_valid = inputs.pose.is_finite() && inputs.velocity.is_finite();
        let pose = inputs.pose;

        let cmd_assisted = if odometry_is_valid {
            // Each goal is evaluated once per tick (its look-ahead target is the costly part);
            // prediction and assistance share the result.
            let fields = Arc::clone(&self.fields);
            let prediction = self.config.prediction;
            // while the user backs up, the rotation terms measure where the back points
            let backing = cmd_user.v_mps < 0.0;
            let states = self.goal_states(&fields, &prediction, &pose, backing);
            self.update_goals(&states, &pose, cmd_user, informative, now_s);
            self.supervise(
                &states,
                &pose,
                inputs.velocity,
                cmd_user,
                informative,
                now_s,
            )
        } else {
            Twist::ZERO
        };
        self.last_assisted = cmd_assisted;

        let limit = watchdogs.speed_limit(&self.config.failsafe);
        let (limited, failsafe_intervention) = limit.apply(cmd_assisted);
        let emergency = if odometry_is_valid {
            let obstacles = Obstacles {
                costmap: self.costmap.master(),
                laser_points: &self.laser_points,
                unknown_is_lethal: self.config.costmap.unknown_is_lethal,
                inflation_radius_m: self.config.costmap.inflation_radius_m,
            };
            self.emergency
                .check(&obstacles, &pose, inputs.velocity, limited, tick_s)
        } else {
            EmergencyDecision {
                command: Twist::ZERO,
                intervention: Intervention::Stop,
                reason: Some(InterventionReason::InvalidCommand),
                ..EmergencyDecision::default()
            }
        };
        let (cmd_safe, was_sanitized) =
            sanitize_command(emergency.command, &self.config.robot.limits);

        // The strongest intervention wins; on a tie, the stage nearest the motors names it.
        let mut safety = (
            failsafe_intervention,
            limit
                .reason
                .filter(|_| failsafe_intervention != Intervention::None),
        );
        if emergency.intervention >= safety.0 && emergency.intervention != Intervention::None {
            safety = (emergency.intervention, emergency.reason);
        }
        if was_sanitized && safety.0 == Intervention::None {
            safety = (Intervention::Slow, Some(InterventionReason::InvalidCommand));
        }

        let mut events = std::mem::take(&mut self.pending_events);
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
        events.append(&mut self.pending_events);

        let belief = self
            .goals
            .goals()
            .iter()
            .enumerate()
            .map(|(i, g)| GoalBelief {
                id: g.id.clone(),
                probability: self.belief.probability(i),
                reached: self.reach.get(i).is_some_and(|r| r.is_reached()),
            })
            .collect();
        let predicted_goal = self
            .belief
            .most_probable()
            .and_then(|i| self.goals.goals().get(i))
            .map(|g| g.id.clone());

        Outputs {
            tick: self.tick,
            mode: self.mode.clone(),
            joystick,
            cmd_user,
            cmd_assisted,
            cmd_safe,
            intervention: safety.0,
            reason: safety.1,
            watchdogs,
            emergency,
            belief,
            predicted_goal,
            events,
        }
    }

    /// Each goal as this tick sees it, in goal-set order.
    fn goal_states<'f>(
        &self,
        fields: &'f FieldSet,
        prediction: &'f PredictionConfig,
        pose: &Pose,
        backing: bool,
    ) -> Vec<GoalState<'f>> {
        self.goals
            .goals()
            .iter()
            .zip(&self.goal_keys)
            .map(|(goal, &key)| {
                let Some(field) = fields.get(GoalId(key)).filter(|f| f.goal() == goal.pose) else {
                    return GoalState::Unplanned;
                };
                match GoalValue::new(field, prediction, pose, self.config.planner.lookahead_m) {
                    Some(value) => GoalState::Reachable(value.backing(backing)),
                    None => GoalState::Unreachable,
                }
            })
            .collect()
    }

    /// Reachability, belief and reach tracking from this tick's pose and input.
    fn update_goals(
        &mut self,
        states: &[GoalState<'_>],
        pose: &Pose,
        cmd_user: Twist,
        informative: bool,
        now_s: f64,
    ) {
        let n = self.goals.len();
        let mut evidences = vec![None; n];
        let mut reachability = vec![true; n];
        let mut changes = Vec::new();
        let prediction = &self.config.prediction;
        for (i, state) in states.iter().enumerate() {
            let is_reachable = match state {
                GoalState::Unplanned => {
                    reachability[i] = self.reachable[i] != Some(false);
                    continue;
                }
                GoalState::Unreachable => false,
                GoalState::Reachable(value) => {
                    evidences[i] = evidence(&[*value], pose, cmd_user, prediction.step_s);
                    true
                }
            };
            reachability[i] = is_reachable;
            if self.reachable[i] != Some(is_reachable)
                && (self.reachable[i].is_some() || !is_reachable)
            {
                changes.push((i, is_reachable));
            }
            self.reachable[i] = Some(is_reachable);
        }
        for (i, is_reachable) in changes {
            let id = self.goals.goals()[i].id.clone();
            self.pending_events.push(if is_reachable {
                ControllerEvent::GoalReachable { id }
            } else {
                ControllerEvent::GoalIndeterminate { id }
            });
        }
        self.belief.set_reachable(&reachability, prediction);
        let elapsed_s = self
            .last_belief_update_s
            .map_or(self.config.tick_s(), |last| now_s - last);
        self.belief
            .update(&evidences, elapsed_s, informative, prediction);
        self.last_belief_update_s = Some(now_s);

        let a = &self.config.assistance;
        let rule = ReachRule {
            position_m: a.reached_position_m,
            heading_rad: a.reached_heading_rad,
            closest_approach_m: a.closest_approach_m,
            rearm_distance_m: a.rearm_distance_m,
        };
        for i in 0..n {
            let goal = self.goals.goals()[i].pose;
            if self.reach[i].update(&rule, pose, &goal) {
                let id = self.goals.goals()[i].id.clone();
                self.pending_events
                    .push(ControllerEvent::GoalReached { id });
            }
        }
    }

    /// The supervisor: who drives, and the command before the safety layers.
    fn supervise(
        &mut self,
        states: &[GoalState<'_>],
        pose: &Pose,
        velocity: Twist,
        cmd_user: Twist,
        informative: bool,
        now_s: f64,
    ) -> Twist {
        if let Mode::Autonomous { goal } = &self.mode {
            let goal = goal.clone();
            let confirm_s = self.config.modes.takeover_confirm_s;
            if self.takeover.update(now_s, informative, confirm_s) {
                if let Some(i) = self.goals.index_of(&goal) {
                    self.belief
                        .favor(i, self.config.modes.takeover_prior, &self.config.prediction);
                }
                self.switch_mode(Mode::Collaborative, ModeCause::TakeOver);
            }
        }
        match self.mode.clone() {
            Mode::Manual => cmd_user,
            Mode::Collaborative if !informative => Twist::ZERO,
            Mode::Collaborative => {
                let terms: Vec<(usize, f64)> = (0..self.goals.len())
                    .filter(|&i| !self.reach[i].is_reached())
                    .filter_map(|i| self.belief.probability(i).map(|p| (i, p)))
                    .collect();
                self.assist(states, pose, cmd_user, &terms, false)
                    .unwrap_or(cmd_user)
            }
            Mode::Autonomous { goal } => {
                let Some(i) = self.goals.index_of(&goal) else {
                    self.switch_mode(Mode::Stopped, ModeCause::GoalLost);
                    return self.braking_command(velocity);
                };
                if self.reachable[i] == Some(false) {
                    self.switch_mode(Mode::Stopped, ModeCause::GoalLost);
                    return self.braking_command(velocity);
                }
                // The chair drives itself: done only within the tolerance (the closest-approach
                // rule is for users who drive past a goal).
                let goal_pose = self.goals.goals()[i].pose;
                let a = &self.config.assistance;
                let arrived = pose.distance_to(&goal_pose) <= a.reached_position_m
                    && crate::geometry::angle_diff(goal_pose.theta, pose.theta).abs()
                        <= a.reached_heading_rad;
                if arrived {
                    return Twist::ZERO;
                }
                let Some(a) = self.assist(states, pose, Twist::ZERO, &[(i, 1.0)], true) else {
                    return Twist::ZERO;
                };
                // approach the goal at a speed it can always stop from gently
                let d = pose.distance_to(&self.goals.goals()[i].pose);
                let cap = (2.0 * self.config.emergency.gentle_decel_mps2 * d).sqrt();
                Twist::new(a.v_mps.min(cap), a.w_radps)
            }
            Mode::Stopped => self.braking_command(velocity),
        }
    }

    /// The belief-weighted argmin over the dynamic window around the previous assisted command
    /// (SPEC §7: "current command ± acceleration limits × tick"; centring it on the measured
    /// velocity instead would let `D(u)`, always a candidate, win by speed alone whenever the
    /// emergency layer has slowed the chair, and assistance would stop steering around the
    /// obstacle). Assistance never drives faster than the user or against the user's direction
    /// of travel; `autonomous` sets `λ = 0` and may reverse to line up with its goal. `None` when no listed goal has a field
    /// yet.
    fn assist(
        &self,
        states: &[GoalState<'_>],
        pose: &Pose,
        user: Twist,
        goals: &[(usize, f64)],
        autonomous: bool,
    ) -> Option<Twist> {
        let prediction = &self.config.prediction;
        let a = &self.config.assistance;
        let values: Vec<(f64, GoalValue<'_, CostField>)> = goals
            .iter()
            .filter_map(|&(i, p)| match states.get(i) {
                Some(GoalState::Reachable(v)) => Some((p, *v)),
                _ => None,
            })
            .collect();
        if values.is_empty() {
            return None;
        }
        let singles: Vec<[GoalValue<'_, CostField>; 1]> =
            values.iter().map(|(_, v)| [*v]).collect();
        let terms: Vec<GoalTerm<'_, '_, CostField>> = values
            .iter()
            .zip(&singles)
            .map(|((p, _), c)| GoalTerm {
                belief: *p,
                candidates: c,
            })
            .collect();
        let boost = if self.last_safety.0 == Intervention::None {
            1.0
        } else {
            1.0 + a.intervention_boost
        };
        let weights = Weights {
            lambda_v: if autonomous { 0.0 } else { a.lambda_v },
            lambda_w: if autonomous { 0.0 } else { a.lambda_w },
            clearance: a.clearance_weight * boost,
            clearance_horizon_s: a.clearance_horizon_s,
            step_s: prediction.step_s,
        };
        let candidates = dynamic_window(
            self.last_assisted,
            user,
            &self.config.robot.limits,
            self.config.tick_s(),
            a.candidates_per_axis,
            if autonomous {
                SpeedRange::full(&self.config.robot.limits)
            } else {
                SpeedRange::of_user(user)
            },
        );
        let master = self.costmap.master();
        let footprint = self.emergency.footprint();
        // The window's candidates end up within a few centimetres of each other after
        // `clearance_horizon_s`: their footprint costs are looked up once per cell and 2° of
        // heading (the first candidate to land there is evaluated exactly).
        let memo = std::cell::RefCell::new(Vec::<((i64, i64, i64), u8)>::with_capacity(16));
        let resolution_m = master.geometry.resolution_m;
        let cost = |p: &Pose| {
            let key = (
                (p.x / resolution_m).round() as i64,
                (p.y / resolution_m).round() as i64,
                (p.theta / 2f64.to_radians()).round() as i64,
            );
            let mut memo = memo.borrow_mut();
            if let Some(&(_, c)) = memo.iter().find(|(k, _)| *k == key) {
                return c;
            }
            let c = footprint_edge_cost_with_outside(master, footprint, p, LETHAL);
            memo.push((key, c));
            c
        };
        best_command(pose, user, &terms, &candidates, &weights, cost).map(|(a, _)| a)
    }

    /// One tick of braking at the emergency layer's braking deceleration, toward rest.
    fn braking_command(&self, velocity: Twist) -> Twist {
        let e = &self.config.emergency;
        let tick_s = self.config.tick_s();
        let toward_zero = |x: f64, step: f64| x.signum() * (x.abs() - step).max(0.0);
        Twist::new(
            toward_zero(velocity.v_mps, e.brake_decel_mps2 * tick_s),
            toward_zero(velocity.w_radps, e.brake_decel_radps2 * tick_s),
        )
    }
}
