//! The controller's side of planning: the cost-to-go fields are recomputed off the tick
//! ([`crate::planner::schedule`]) and read back per goal, and the path the chair plans is read
//! down one of them ([`Controller::planned_path`]).

use super::{Controller, PlannedFields, PlanningRequest};
use crate::geometry::Pose;
use crate::planner::{CostField, GoalId, GridPath};
use crate::supervisor::Mode;

pub use wheelchair_schemas::bus::PathKind;

/// The path the chair plans from where it is (SPEC §11 `path`): the steepest descent of one
/// goal's field ([`CostField::path_from`], smoothed as the config says), the same path the
/// targets of prediction and autonomous driving's pursuit are read from.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPath {
    /// the goal it leads to
    pub goal: String,
    pub kind: PathKind,
    pub path: GridPath,
}

impl Controller {
    /// The newest installed cost-to-go field of a goal, if it matches the goal's pose.
    pub fn field(&self, id: &str) -> Option<&CostField> {
        let i = self.goals.index_of(id)?;
        self.current_field(i)
    }

    fn current_field(&self, i: usize) -> Option<&CostField> {
        let key = *self.goal_keys.get(i)?;
        let goal = self.goals.goals().get(i)?;
        self.replanner
            .fields()
            .get(GoalId(key))
            .filter(|f| f.goal() == goal.pose)
    }

    /// The path from `pose` down the field of the goal autonomous driving follows, or in every
    /// other mode of the most probable reachable goal (the tick's `predicted_goal`). `None`
    /// when there is no such goal, its field for the goal's current pose has not arrived yet,
    /// or the goal cannot be reached from `pose`.
    ///
    /// Not part of [`Controller::step`]: a whole path costs more than the tick needs (the
    /// tick walks only the first metres of each), so the caller asks at the rate it
    /// publishes.
    pub fn planned_path(&self, pose: &Pose) -> Option<PlannedPath> {
        let (i, kind) = match self.supervisor.mode() {
            Mode::Autonomous { goal } => (self.goals.index_of(goal)?, PathKind::Followed),
            _ => (self.tracker.belief().most_probable()?, PathKind::Predicted),
        };
        let path = self.current_field(i)?.path_from(pose)?;
        Some(PlannedPath {
            goal: self.goals.goals().get(i)?.id.clone(),
            kind,
            path,
        })
    }

    /// The fields to compute next ([`crate::planner::schedule`]): when the goals changed since
    /// the last request, or the costmap did (with a scan) and `planner.replan_period_s` has
    /// passed — by default at once, so the fields, repaired rather than recomputed, follow
    /// every scan. Run it off the tick and hand the result to [`Controller::install_fields`].
    pub fn planning_request(&mut self, now_s: f64) -> Option<PlanningRequest> {
        let period_s = self.config.planner.replan_period_s;
        let mut goals: Vec<crate::planner::Goal> = self
            .goals
            .goals()
            .iter()
            .zip(&self.goal_keys)
            .map(|(g, &k)| crate::planner::Goal {
                id: GoalId(k),
                pose: g.pose,
            })
            .collect();
        // explore mode's next pose, planned with the goals (and repaired with every scan)
        goals.extend(self.search_goal());
        let version = self
            .goals
            .version()
            .wrapping_add(self.search_goal_version << 32);
        self.replanner.request(
            now_s,
            goals,
            version,
            self.costmap.master(),
            self.costmap.version(),
            &self.config.planner,
            period_s,
        )
    }

    /// Installs fields computed from a [`PlanningRequest`]; older results than the installed
    /// ones are ignored.
    pub fn install_fields(&mut self, planned: PlannedFields) {
        self.replanner.install(planned);
    }
}
