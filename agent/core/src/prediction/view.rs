//! Each goal as one tick sees it, computed once and shared by prediction, assistance and
//! autonomous driving: no field yet for its current pose, unreachable from the chair
//! (indeterminate, SPEC §5), or reachable with its targets (SPEC §6 multi-target: the
//! look-ahead target and the farther ones the chair can see, [`GoalField::targets_ahead`]).
//!
//! Walking a path for every goal on every tick is the costly part of a tick, and the targets
//! move little while the chair moves a few centimetres: they are kept per goal and found again
//! once the chair has moved [`TARGET_REFRESH_M`] or new fields were installed. What depends on
//! the chair's exact pose (`d_trans`, the rotation reference) is evaluated on every tick.
//!
//! [`GoalField::targets_ahead`]: super::GoalField::targets_ahead

use nalgebra::Point2;

use super::PredictionConfig;
use super::goal_value::GoalValue;
use crate::geometry::Pose;
use crate::planner::{CostField, FieldSet, GoalId, PlannerConfig};

/// At most this many targets per goal.
pub const MAX_TARGETS: usize = 3;
/// A goal's targets are found again once the chair has moved this far, m.
pub const TARGET_REFRESH_M: f64 = 0.05;

/// A goal as one tick sees it.
#[derive(Debug, Clone)]
pub enum GoalState<'f> {
    /// no cost-to-go field for its current pose yet
    Unplanned,
    /// its field is infinite at the chair: indeterminate
    Unreachable,
    /// one value per target (at least one)
    Reachable(Vec<GoalValue<'f, CostField>>),
}

impl<'f> GoalState<'f> {
    /// The goal's values, one per target, when it is reachable.
    pub fn values(&self) -> Option<&[GoalValue<'f, CostField>]> {
        match self {
            GoalState::Reachable(v) => Some(v),
            _ => None,
        }
    }
}

#[derive(Debug, Clone)]
struct Cached {
    key: u32,
    fields_sequence: u64,
    from: Point2<f64>,
    targets: Vec<Pose>,
}

/// The targets of each goal, kept between ticks.
#[derive(Debug, Clone, Default)]
pub struct TargetCache {
    entries: Vec<Cached>,
}

impl TargetCache {
    /// Each goal of `goals` (planner key and pose, in goal-set order) as seen from `pose`, with
    /// the rotation terms measuring the chair's back when `backing` (see [`GoalValue::backing`]).
    /// `fields_sequence` numbers the installed `fields`.
    #[allow(clippy::too_many_arguments)]
    pub fn states<'f>(
        &mut self,
        goals: &[(u32, Pose)],
        fields: &'f FieldSet,
        fields_sequence: u64,
        prediction: &'f PredictionConfig,
        planner: &PlannerConfig,
        pose: &Pose,
        backing: bool,
    ) -> Vec<GoalState<'f>> {
        self.entries
            .retain(|e| goals.iter().any(|(k, _)| *k == e.key));
        goals
            .iter()
            .map(|&(key, goal)| {
                let Some(field) = fields.get(GoalId(key)).filter(|f| f.goal() == goal) else {
                    return GoalState::Unplanned;
                };
                if !field.value_at(pose.position()).is_finite() {
                    return GoalState::Unreachable;
                }
                let targets = self.targets(key, field, fields_sequence, planner, pose);
                let values: Vec<_> = targets
                    .iter()
                    .filter_map(|t| GoalValue::with_target(field, prediction, pose, *t))
                    .map(|v| v.backing(backing))
                    .collect();
                if values.is_empty() {
                    GoalState::Unreachable
                } else {
                    GoalState::Reachable(values)
                }
            })
            .collect()
    }

    fn targets(
        &mut self,
        key: u32,
        field: &CostField,
        fields_sequence: u64,
        planner: &PlannerConfig,
        pose: &Pose,
    ) -> Vec<Pose> {
        let here = pose.position();
        let fresh = |e: &Cached| {
            e.fields_sequence == fields_sequence && (e.from - here).norm() < TARGET_REFRESH_M
        };
        if let Some(e) = self.entries.iter().find(|e| e.key == key && fresh(e)) {
            return e.targets.clone();
        }
        let targets = field.targets_ahead(
            pose,
            planner.lookahead_m,
            planner.target_spacing_m,
            MAX_TARGETS,
        );
        let entry = Cached {
            key,
            fields_sequence,
            from: here,
            targets: targets.clone(),
        };
        match self.entries.iter_mut().find(|e| e.key == key) {
            Some(e) => *e = entry,
            None => self.entries.push(entry),
        }
        targets
    }
}
