//! Each goal as one tick sees it, computed once and shared by prediction, assistance and
//! autonomous driving: no field yet for its current pose, unreachable from the chair
//! (indeterminate, SPEC §5), or reachable with its targets (SPEC §6 multi-target: the
//! look-ahead target and the farther ones the chair can see, [`GoalField::targets_ahead`]).
//!
//! Walking a path for every goal on every tick is the costly part of a tick, and the targets
//! move little while the chair moves a few centimetres: they are kept per goal and found again
//! once the chair has moved [`TARGET_REFRESH_M`] or new fields were installed. So that no tick
//! walks every goal's path at once (new fields arrive with every scan, and the chair crosses
//! the refresh distance for all goals on the same tick), at most [`REFRESHES_PER_TICK`] goals
//! are refreshed per tick, the stalest first; the others keep their targets a few ticks more,
//! unless the chair has moved [`TARGET_STALE_M`] since they were found, which is refreshed
//! whatever the count. What depends on the chair's exact pose (`d_trans`, the rotation
//! reference) is evaluated on every tick.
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
/// At most this many goals have their targets found again on one tick (beyond it, only those
/// past [`TARGET_STALE_M`]): with 8 goals, each is refreshed within 4 ticks (80 ms at 50 Hz).
pub const REFRESHES_PER_TICK: usize = 2;
/// Targets found this far from the chair's position are refreshed on this tick whatever
/// [`REFRESHES_PER_TICK`] says, m (4 ticks at 1.2 m/s is ~0.1 m).
pub const TARGET_STALE_M: f64 = 0.25;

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
    /// the goal pose the targets lead to
    goal: Pose,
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
        let refresh = self.refreshed_now(goals, fields_sequence, pose);
        goals
            .iter()
            .map(|&(key, goal)| {
                let Some(field) = fields.get(GoalId(key)).filter(|f| f.goal() == goal) else {
                    return GoalState::Unplanned;
                };
                if !field.value_at(pose.position()).is_finite() {
                    return GoalState::Unreachable;
                }
                let targets = self.targets(
                    key,
                    field,
                    fields_sequence,
                    planner,
                    pose,
                    refresh.contains(&key),
                );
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

    /// The goals whose targets are found again on this tick: every goal with none kept, kept
    /// for another goal pose, or kept from [`TARGET_STALE_M`] away; then, up to
    /// [`REFRESHES_PER_TICK`] in all, the stalest of those due (found on older fields first,
    /// then the farthest moved past [`TARGET_REFRESH_M`]).
    fn refreshed_now(&self, goals: &[(u32, Pose)], fields_sequence: u64, pose: &Pose) -> Vec<u32> {
        let here = pose.position();
        let mut must = Vec::new();
        let mut due = Vec::new();
        for &(key, goal) in goals {
            let Some(e) = self.entries.iter().find(|e| e.key == key) else {
                must.push(key);
                continue;
            };
            let moved_m = (e.from - here).norm();
            let older_fields = e.fields_sequence != fields_sequence;
            // a non-finite move (a pose with NaN) counts as stale
            let stale = moved_m.is_nan() || moved_m >= TARGET_STALE_M;
            if e.goal != goal || stale {
                must.push(key);
            } else if older_fields || moved_m >= TARGET_REFRESH_M {
                due.push((older_fields, moved_m, key));
            }
        }
        due.sort_by(|a, b| b.0.cmp(&a.0).then(b.1.total_cmp(&a.1)).then(a.2.cmp(&b.2)));
        let room = REFRESHES_PER_TICK.saturating_sub(must.len());
        must.extend(due.into_iter().take(room).map(|(_, _, key)| key));
        must
    }

    /// The kept targets of `key`, or found again when `refresh` (or when none are kept).
    fn targets(
        &mut self,
        key: u32,
        field: &CostField,
        fields_sequence: u64,
        planner: &PlannerConfig,
        pose: &Pose,
        refresh: bool,
    ) -> Vec<Pose> {
        let here = pose.position();
        if !refresh && let Some(e) = self.entries.iter().find(|e| e.key == key) {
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
            goal: field.goal(),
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    use crate::costmap::{Costmap, FREE};
    use crate::map::GridGeometry;
    use crate::planner::Goal;

    /// Eight goals around a 6 m open room.
    fn eight_goals() -> (Vec<(u32, Pose)>, Arc<Costmap>) {
        let geometry = GridGeometry {
            width: 60,
            height: 60,
            resolution_m: 0.1,
            origin: Pose::new(0.0, 0.0, 0.0),
        };
        let goals = (0..8)
            .map(|k| {
                let a = std::f64::consts::TAU * f64::from(k) / 8.0;
                (k, Pose::new(3.0 + 2.5 * a.cos(), 3.0 + 2.5 * a.sin(), a))
            })
            .collect();
        (goals, Arc::new(Costmap::filled(geometry, FREE)))
    }

    fn fields(goals: &[(u32, Pose)], map: &Arc<Costmap>, version: u64) -> FieldSet {
        let goals: Vec<Goal> = goals
            .iter()
            .map(|&(key, pose)| Goal {
                id: GoalId(key),
                pose,
            })
            .collect();
        FieldSet::compute(&goals, map, version, &PlannerConfig::default())
    }

    fn on_sequence(cache: &TargetCache, sequence: u64) -> usize {
        cache
            .entries
            .iter()
            .filter(|e| e.fields_sequence == sequence)
            .count()
    }

    #[test]
    fn new_fields_refresh_a_few_goals_per_tick_and_every_goal_within_four() {
        let (goals, map) = eight_goals();
        let (first, second) = (fields(&goals, &map, 1), fields(&goals, &map, 2));
        let (prediction, planner) = (PredictionConfig::default(), PlannerConfig::default());
        let pose = Pose::new(3.0, 3.0, 0.0);
        let mut cache = TargetCache::default();
        let states = cache.states(&goals, &first, 1, &prediction, &planner, &pose, false);
        assert!(states.iter().all(|s| s.values().is_some()));
        assert_eq!(
            on_sequence(&cache, 1),
            8,
            "no targets kept: all found at once"
        );

        for tick in 1..=4 {
            cache.states(&goals, &second, 2, &prediction, &planner, &pose, false);
            assert_eq!(on_sequence(&cache, 2), REFRESHES_PER_TICK * tick);
        }
        assert_eq!(on_sequence(&cache, 2), 8);
    }

    #[test]
    fn a_moved_goal_or_a_long_move_refreshes_at_once() {
        let (mut goals, map) = eight_goals();
        let (prediction, planner) = (PredictionConfig::default(), PlannerConfig::default());
        let first = fields(&goals, &map, 1);
        let pose = Pose::new(3.0, 3.0, 0.0);
        let mut cache = TargetCache::default();
        cache.states(&goals, &first, 1, &prediction, &planner, &pose, false);

        // moved past the refresh distance but not the stale one: two per tick
        let near = Pose::new(3.1, 3.0, 0.0);
        cache.states(&goals, &first, 1, &prediction, &planner, &near, false);
        let at_near = |c: &TargetCache| {
            c.entries
                .iter()
                .filter(|e| e.from == near.position())
                .count()
        };
        assert_eq!(at_near(&cache), REFRESHES_PER_TICK);

        // past the stale distance: every goal at once
        let far = Pose::new(3.1 + TARGET_STALE_M + 0.01, 3.0, 0.0);
        cache.states(&goals, &first, 1, &prediction, &planner, &far, false);
        assert!(cache.entries.iter().all(|e| e.from == far.position()));

        // a goal moved (new fields for it) is refreshed on the first tick its field is there,
        // whatever else is due
        goals[5].1 = Pose::new(1.0, 1.0, 0.0);
        let moved = fields(&goals, &map, 2);
        cache.states(&goals, &moved, 2, &prediction, &planner, &far, false);
        let goal_5 = cache.entries.iter().find(|e| e.key == 5).expect("kept");
        assert_eq!(goal_5.goal, goals[5].1);
        assert_eq!(on_sequence(&cache, 2), 1 + (REFRESHES_PER_TICK - 1));
    }
}
