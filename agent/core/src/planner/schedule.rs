//! When the cost-to-go fields are recomputed (SPEC §5): at once when the goals change, at most
//! every `period_s` when only the costmap does (people moving), and never on the tick: a
//! [`PlanningRequest`] is handed out, run wherever the caller likes ([`PlanningRequest::run`]
//! is pure and may take tens of milliseconds on a large map), and its result installed with
//! [`Replanner::install`]. Older results than the installed ones are ignored.

use std::sync::Arc;

use super::config::PlannerConfig;
use super::field_set::{FieldSet, Goal};
use crate::costmap::Costmap;

/// The work of one recomputation of the cost-to-go fields, to run off the tick.
#[derive(Debug, Clone)]
pub struct PlanningRequest {
    sequence: u64,
    goals: Vec<Goal>,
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

/// The newest installed fields and the bookkeeping of the requests.
#[derive(Debug, Clone, Default)]
pub struct Replanner {
    fields: Arc<FieldSet>,
    installed_sequence: u64,
    requested_sequence: u64,
    /// goals version, costmap version and time of the last request
    last_request: Option<(u64, u64, f64)>,
}

impl Replanner {
    /// The newest installed fields.
    pub fn fields(&self) -> &Arc<FieldSet> {
        &self.fields
    }

    /// The sequence number of the installed fields (0 before any): changes with every install.
    pub fn installed_sequence(&self) -> u64 {
        self.installed_sequence
    }

    /// The recomputation due at `now_s`, if any: the goals changed since the last request, or
    /// the costmap did and `period_s` has passed. No goals, no work.
    #[allow(clippy::too_many_arguments)]
    pub fn request(
        &mut self,
        now_s: f64,
        goals: Vec<Goal>,
        goals_version: u64,
        costmap: &Costmap,
        costmap_version: u64,
        config: &PlannerConfig,
        period_s: f64,
    ) -> Option<PlanningRequest> {
        let due = match self.last_request {
            None => true,
            Some((g, c, at)) => {
                g != goals_version || (c != costmap_version && now_s - at >= period_s - 1e-9)
            }
        };
        if !due || goals.is_empty() {
            return None;
        }
        self.last_request = Some((goals_version, costmap_version, now_s));
        self.requested_sequence += 1;
        Some(PlanningRequest {
            sequence: self.requested_sequence,
            goals,
            costmap: Arc::new(costmap.clone()),
            costmap_version,
            config: *config,
            previous: Arc::clone(&self.fields),
        })
    }

    /// Installs fields computed from a request; older results than the installed ones are
    /// ignored.
    pub fn install(&mut self, planned: PlannedFields) {
        if planned.sequence > self.installed_sequence {
            self.installed_sequence = planned.sequence;
            self.fields = Arc::new(planned.fields);
        }
    }
}
