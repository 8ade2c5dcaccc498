//! One control tick as one pure function (STYLE 2): [`Controller::step`], the pipeline of
//! `ARCHITECTURE.md`. Each stage's logic lives in its own module; this file holds the
//! orchestration and what persists between ticks (costmap, goals, belief, mode, newest fields,
//! the state of assistance and autonomous driving, the episode of interventions).
//!
//! ```text
//! scan ─► costmap (obstacle layer) + laser points
//! joystick ─► watchdogs ─► D(u) ─► goals seen once (prediction::view) ─► belief (prediction::tracker)
//!   ─► reach tracking ─► supervisor: who drives ─┬─ manual: D(u)
//!                                                ├─ collaborative: assistance (arbitration, feasible argmin, escape)
//!                                                ├─ autonomous: autonomy (regulated pursuit, approach, docking)
//!                                                └─ stopped: braking ramp
//!   ─► fail-safe limits ─► emergency layer ─► sanitise ─► cmd_safe; episodes of interventions ─► events
//! ```
//!
//! Time arrives as `Inputs::now_s`, cost-to-go fields arrive through
//! [`Controller::install_fields`] when the caller has run a [`PlanningRequest`] off the tick,
//! and everything decided leaves as data in [`Outputs`].

mod driving;
mod explore;
mod io;
mod mapping;
mod planning;
mod requests;

use std::sync::Arc;

pub use crate::planner::schedule::{PlannedFields, PlanningRequest};
pub use io::{ControllerEvent, GoalBelief, Inputs, JoystickSample, Outputs};
pub use mapping::{MapInstalled, MapUpdateError};
pub use planning::{PathKind, PlannedPath};

use crate::assistance::{Assistance, Assisted};
use crate::autonomy::{Autonomy, Leg};
use crate::config::Config;
use crate::costmap::LayeredCostmap;
use crate::geometry::{Pose, Twist};
use crate::goals::GoalSet;
use crate::map::OccupancyGrid;
use crate::planner::schedule::Replanner;
use crate::prediction::{GoalTracker, Reachability, TargetCache};
use crate::safety::collision::{LaserPoints, Obstacles};
use crate::safety::emergency::{
    ArcMemo, EmergencyDecision, EmergencyLayer, Intervention, InterventionReason,
};
use crate::safety::episodes::InterventionEpisodes;
use crate::safety::failsafe::{JoystickHealth, Watchdogs, sanitize_command};
use crate::sensing::joystick::{Joystick, manual_command};
use crate::sensing::scan::LaserScan;
use crate::supervisor::{Decision, GoalsView, Mode, ReachTracker, Supervisor, braking_command};

/// The onboard controller.
#[derive(Debug)]
pub struct Controller {
    config: Config,
    costmap: LayeredCostmap,
    laser_points: LaserPoints,
    last_scan_stamp_s: Option<f64>,
    tick: u64,

    goals: GoalSet,
    /// the planner's key of each goal, in goal-set order (stable across moves)
    goal_keys: Vec<u32>,
    next_goal_key: u32,
    tracker: GoalTracker,
    reach: Vec<ReachTracker>,
    replanner: Replanner,
    targets: TargetCache,

    supervisor: Supervisor,
    assistance: Assistance,
    autonomy: Autonomy,
    emergency: EmergencyLayer,
    episodes: InterventionEpisodes,
    /// the strongest intervention of the previous tick (assistance's clearance boost)
    last_intervention: Intervention,
    last_watchdogs: Option<Watchdogs>,
    pending_events: Vec<ControllerEvent>,

    /// the map the static layer holds (updated by [`Controller::install_map`]); the detector's
    /// view is cast over it (occlusion) and the search's belief lives on it
    map: Arc<OccupancyGrid>,
    /// the correction `map ← odom` the input poses are placed with, once one is installed
    map_from_odom: Option<Pose>,
    /// whether the chair builds its map as it drives ([`Controller::building_map`])
    builds_map: bool,
    /// the object search of explore mode
    explorer: crate::search::Explorer,
    /// the pose of the last tick (where a search request plans from)
    last_pose: Option<Pose>,
    /// the map changed since the search's belief last followed it (it follows when explore
    /// mode next uses it: [`Controller::detect`], [`Controller::search_request`])
    search_map_stale: bool,
    /// how many times the map changed since the start (an installed update, a growth for a
    /// goal): what a publisher of the map compares to know it has something new to send
    map_version: u64,
    /// the search's next pose as the planner was last given it, and how many times that changed
    /// (the planner keeps its field beside the goals': `controller/explore.rs`)
    search_goal: Option<Pose>,
    search_goal_version: u64,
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
            costmap,
            emergency,
            laser_points: LaserPoints::default(),
            last_scan_stamp_s: None,
            tick: 0,
            goals: GoalSet::default(),
            goal_keys: Vec::new(),
            next_goal_key: 0,
            tracker: GoalTracker::default(),
            reach: Vec::new(),
            replanner: Replanner::default(),
            targets: TargetCache::default(),
            supervisor: Supervisor::new(config.modes),
            assistance: Assistance::new(config.assistance),
            autonomy: Autonomy::new(config.autonomy),
            episodes: InterventionEpisodes::new(config.emergency.episode_hold_s),
            last_intervention: Intervention::None,
            last_watchdogs: None,
            pending_events: Vec::new(),
            map_from_odom: None,
            builds_map: false,
            explorer: crate::search::Explorer::new(
                config.search,
                crate::search::Strategy::default(),
                map,
            ),
            map: Arc::new(map.clone()),
            last_pose: None,
            search_map_stale: false,
            map_version: 0,
            search_goal: None,
            search_goal_version: 0,
            config,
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
        self.supervisor.mode()
    }

    pub fn goals(&self) -> &GoalSet {
        &self.goals
    }

    fn tell_mode_changes(&mut self) {
        for change in self.supervisor.take_changes() {
            self.pending_events.push(ControllerEvent::ModeChanged {
                from: change.from.into(),
                to: change.to.into(),
                goal: change.goal,
                cause: change.cause,
            });
        }
    }

    /// Runs one tick.
    pub fn step(&mut self, inputs: &Inputs) -> Outputs {
        self.tick += 1;
        let now_s = inputs.now_s;
        let tick_s = self.config.tick_s();
        // with a built map (or a SLAM's), poses come in the odometry frame: placed in the map
        let placed_scan = match (&self.map_from_odom, &inputs.scan) {
            (Some(correction), Some(scan)) => Some(LaserScan {
                sensor_pose: crate::mapping::compose(correction, &scan.sensor_pose),
                ..scan.clone()
            }),
            _ => None,
        };
        self.sense(placed_scan.as_ref().or(inputs.scan.as_ref()));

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
        self.assistance.observe(now_s, joystick, dead_band);
        let (pose, velocity) = (self.in_map_frame(&inputs.pose), inputs.velocity);
        let odometry_is_valid = pose.is_finite() && velocity.is_finite();
        if pose.is_finite() {
            self.last_pose = Some(pose);
        }

        // The arcs the emergency layer simulates on this tick, against this tick's world: the
        // final check below reuses the arc of a command assistance or autonomy assessed.
        let arcs = ArcMemo::default();
        let (cmd_assisted, assisted, leg) = if odometry_is_valid {
            self.drive(now_s, &pose, velocity, cmd_user, informative, &arcs)
        } else {
            (Twist::ZERO, None, None)
        };

        let limit = watchdogs.speed_limit(&self.config.failsafe);
        let (limited, failsafe_intervention) = limit.apply(cmd_assisted);
        let emergency = if odometry_is_valid {
            let obstacles = obstacles(&self.costmap, &self.laser_points, &self.config);
            self.emergency
                .check_with(&obstacles, &pose, velocity, limited, tick_s, &arcs)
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

        let safety = crate::safety::strongest(
            (failsafe_intervention, limit.reason),
            (emergency.intervention, emergency.reason),
            was_sanitized,
        );
        let events = self.tell(now_s, safety, watchdogs);

        let belief = self
            .goals
            .goals()
            .iter()
            .enumerate()
            .map(|(i, g)| GoalBelief {
                id: g.id.clone(),
                probability: self.tracker.belief().probability(i),
                reached: self.reach.get(i).is_some_and(|r| r.is_reached()),
            })
            .collect();
        let predicted_goal = self
            .tracker
            .belief()
            .most_probable()
            .and_then(|i| self.goals.goals().get(i))
            .map(|g| g.id.clone());

        Outputs {
            tick: self.tick,
            pose,
            mode: self.supervisor.mode().clone(),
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
            assisted,
            leg,
            events,
        }
    }

    /// A scan newer than the last one updates the costmap and the laser points.
    fn sense(&mut self, scan: Option<&LaserScan>) {
        let Some(scan) = scan else { return };
        let is_newer = self
            .last_scan_stamp_s
            .is_none_or(|last| scan.stamp_s > last);
        if is_newer && scan.stamp_s.is_finite() {
            self.costmap.update_scan(scan);
            self.laser_points = LaserPoints::new(scan.hit_points());
            self.last_scan_stamp_s = Some(scan.stamp_s);
        }
    }

    /// Prediction, reach tracking and the supervisor's decision, then the command of whoever
    /// drives, before the safety layers.
    fn drive(
        &mut self,
        now_s: f64,
        pose: &Pose,
        velocity: Twist,
        cmd_user: Twist,
        informative: bool,
        arcs: &ArcMemo,
    ) -> (Twist, Option<Assisted>, Option<Leg>) {
        self.autonomy.record(*pose);
        // Each goal is seen once per tick (its targets are the costly part); prediction,
        // assistance and autonomous driving share what was seen.
        let fields = Arc::clone(self.replanner.fields());
        let prediction = self.config.prediction;
        // while the user backs up, the rotation terms measure where the back points
        let backing = cmd_user.v_mps < 0.0;
        let keys: Vec<(u32, Pose)> = self
            .goal_keys
            .iter()
            .zip(self.goals.goals())
            .map(|(&k, g)| (k, g.pose))
            .collect();
        let states = self.targets.states(
            &keys,
            &fields,
            self.replanner.installed_sequence(),
            &prediction,
            &self.config.planner,
            pose,
            backing,
        );
        let tick_s = self.config.tick_s();
        let changes = self.tracker.update(
            &states,
            pose,
            cmd_user,
            informative,
            now_s,
            tick_s,
            &prediction,
        );
        for change in changes {
            let (Reachability::Lost(i) | Reachability::Regained(i)) = change;
            let id = self.goals.goals()[i].id.clone();
            self.pending_events.push(match change {
                Reachability::Lost(_) => ControllerEvent::GoalIndeterminate { id },
                Reachability::Regained(_) => ControllerEvent::GoalReachable { id },
            });
        }
        self.track_reach(pose);

        let view = goals_view(&self.goals, &self.tracker);
        let (decision, took_over) = self.supervisor.decide(now_s, informative, &view);
        if let Some(i) = took_over {
            let p = self.supervisor.config().takeover_belief;
            self.tracker.set_probability(i, p, &prediction);
        }
        self.tell_mode_changes();
        if !matches!(decision, Decision::Drive(_) | Decision::Explore) {
            self.autonomy.reset();
        }
        match decision {
            Decision::User => {
                self.assistance.stand_by(cmd_user);
                (cmd_user, None, None)
            }
            Decision::Release => {
                self.assistance.stand_by(Twist::ZERO);
                (Twist::ZERO, None, None)
            }
            Decision::Brake => {
                let e = &self.config.emergency;
                let braking =
                    braking_command(velocity, e.brake_decel_mps2, e.brake_decel_radps2, tick_s);
                self.assistance.stand_by(braking);
                (braking, None, None)
            }
            Decision::Assist => {
                let assisted = self.assist(&states, now_s, pose, velocity, cmd_user, arcs);
                (assisted.command, Some(assisted), None)
            }
            Decision::Explore => {
                let (command, leg) = self.explore_drive(now_s, pose, velocity, arcs);
                self.assistance.stand_by(command);
                (command, None, leg)
            }
            Decision::Drive(i) => {
                let (command, leg) = self.drive_to(i, &fields, now_s, pose, velocity, arcs);
                self.assistance.stand_by(command);
                (command, None, leg)
            }
        }
    }

    /// The events of this tick: those of requests and of the tick so far, the episodes of
    /// interventions ([`crate::safety::episodes`]) and the watchdogs' changes.
    fn tell(
        &mut self,
        now_s: f64,
        safety: (Intervention, Option<InterventionReason>),
        watchdogs: Watchdogs,
    ) -> Vec<ControllerEvent> {
        let mut events = std::mem::take(&mut self.pending_events);
        self.last_intervention = safety.0;
        if let Some(episode) = self.episodes.update(now_s, safety.0, safety.1) {
            events.push(episode.into());
        }
        if self.last_watchdogs != Some(watchdogs) {
            events.push(ControllerEvent::Watchdog { watchdogs });
            self.last_watchdogs = Some(watchdogs);
        }
        events
    }
}

/// What the supervisor is told of the goals: their ids, which are known to be unreachable, and
/// the most probable.
fn goals_view<'a>(goals: &'a GoalSet, tracker: &GoalTracker) -> GoalsView<'a> {
    GoalsView {
        ids: goals.goals().iter().map(|g| g.id.as_str()).collect(),
        unreachable: (0..goals.goals().len())
            .map(|i| tracker.is_unreachable(i))
            .collect(),
        most_probable: tracker.belief().most_probable(),
    }
}

/// The obstacles of one tick: the master costmap and the newest laser points.
fn obstacles<'a>(
    costmap: &'a LayeredCostmap,
    laser_points: &'a LaserPoints,
    config: &Config,
) -> Obstacles<'a> {
    Obstacles {
        costmap: costmap.master(),
        laser_points,
        unknown_is_lethal: config.costmap.unknown_is_lethal,
        inflation: costmap.inflation(),
    }
}
