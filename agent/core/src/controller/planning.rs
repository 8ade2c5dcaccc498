//! The controller's side of planning: the cost-to-go fields are recomputed off the tick
//! ([`crate::planner::schedule`]) and read back per goal.

use super::{Controller, PlannedFields, PlanningRequest};
use crate::planner::{CostField, GoalId};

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

    /// The fields to compute next ([`crate::planner::schedule`]): when the goals changed since
    /// the last request, or the costmap did (with a scan) and `planner.replan_period_s` has
    /// passed — by default at once, so the fields, repaired rather than recomputed, follow
    /// every scan. Run it off the tick and hand the result to [`Controller::install_fields`].
    pub fn planning_request(&mut self, now_s: f64) -> Option<PlanningRequest> {
        let period_s = self.config.planner.replan_period_s;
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
        self.replanner.request(
            now_s,
            goals,
            self.goals.version(),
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
