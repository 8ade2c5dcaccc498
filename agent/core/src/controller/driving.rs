//! The glue between the supervisor's decision and whoever drives: reach tracking, assistance
//! over the goals it serves, autonomous driving toward one goal.

use super::{Controller, ControllerEvent, obstacles};
use crate::assistance::{Assisted, GoalTerm, Situation};
use crate::autonomy::{Arrival, Drive, Driven, Leg};
use crate::geometry::{Pose, Twist};
use crate::planner::{CostField, FieldSet, GoalId};
use crate::prediction::GoalState;
use crate::safety::emergency::{ArcMemo, Intervention};
use crate::supervisor::{Mode, ReachRule};

impl Controller {
    /// Reach tracking (SPEC §7) of every goal but the one autonomous driving is heading for
    /// (autonomous driving says itself when it has arrived).
    pub(super) fn track_reach(&mut self, pose: &Pose) {
        let a = &self.config.assistance;
        let rule = ReachRule {
            position_m: a.reached_position_m,
            heading_rad: a.reached_heading_rad,
            closest_approach_m: a.closest_approach_m,
            rearm_distance_m: a.rearm_distance_m,
        };
        let driving_to = match self.supervisor.mode() {
            Mode::Autonomous { goal } => self.goals.index_of(goal),
            _ => None,
        };
        for (i, goal) in self.goals.goals().iter().enumerate() {
            if Some(i) != driving_to && self.reach[i].update(&rule, pose, &goal.pose) {
                self.pending_events.push(ControllerEvent::GoalReached {
                    id: goal.id.clone(),
                });
            }
        }
    }

    /// Collaborative driving: assistance over the goals that are reachable and not reached.
    pub(super) fn assist(
        &mut self,
        states: &[GoalState<'_>],
        now_s: f64,
        pose: &Pose,
        velocity: Twist,
        cmd_user: Twist,
        arcs: &ArcMemo,
    ) -> Assisted {
        let terms: Vec<GoalTerm<'_, '_, CostField>> = states
            .iter()
            .enumerate()
            .filter(|(i, _)| !self.reach[*i].is_reached())
            .filter_map(|(i, state)| {
                Some(GoalTerm {
                    belief: self.tracker.belief().probability(i)?,
                    candidates: state.values()?,
                })
            })
            .collect();
        let obstacles = obstacles(&self.costmap, &self.laser_points, &self.config);
        let situation = Situation {
            now_s,
            tick_s: self.config.tick_s(),
            pose: *pose,
            velocity,
            user: cmd_user,
            goals: &terms,
            limits: &self.config.robot.limits,
            step_s: self.config.prediction.step_s,
            after_intervention: self.last_intervention != Intervention::None,
            costmap: self.costmap.master(),
            world: &obstacles,
            emergency: &self.emergency,
            arcs,
        };
        self.assistance.command(&situation)
    }

    /// Autonomous driving toward goal `i`; waits (zero) until its field for the goal's
    /// current pose has arrived.
    pub(super) fn drive_to(
        &mut self,
        i: usize,
        fields: &FieldSet,
        now_s: f64,
        pose: &Pose,
        velocity: Twist,
        arcs: &ArcMemo,
    ) -> (Twist, Option<Leg>) {
        let (Some(goal), Some(&key)) = (self.goals.goals().get(i), self.goal_keys.get(i)) else {
            return (Twist::ZERO, None);
        };
        let goal = goal.pose;
        let Some(field) = fields.get(GoalId(key)).filter(|f| f.goal() == goal) else {
            return (Twist::ZERO, None);
        };
        let arrival = Arrival::of(&self.config.autonomy);
        let driven = self.drive_along(now_s, pose, velocity, field, arrival, arcs);
        if driven.arrived && !self.reach[i].is_reached() {
            self.reach[i].set_reached();
            let id = self.goals.goals()[i].id.clone();
            self.pending_events
                .push(ControllerEvent::GoalReached { id });
        }
        (driven.command, Some(driven.leg))
    }

    /// One tick of autonomous driving down `field` toward its goal, against this tick's
    /// obstacles: a goal's leg ([`Controller::drive_to`]) or explore mode's next pose.
    pub(super) fn drive_along(
        &mut self,
        now_s: f64,
        pose: &Pose,
        velocity: Twist,
        field: &CostField,
        arrival: Arrival,
        arcs: &ArcMemo,
    ) -> Driven {
        let obstacles = obstacles(&self.costmap, &self.laser_points, &self.config);
        let drive = Drive {
            now_s,
            tick_s: self.config.tick_s(),
            pose: *pose,
            velocity,
            goal: field.goal(),
            field,
            costmap: self.costmap.master(),
            inflation: self.costmap.inflation(),
            limits: &self.config.robot.limits,
            world: &obstacles,
            emergency: &self.emergency,
            arcs,
            arrival,
        };
        self.autonomy.drive(&drive)
    }
}
