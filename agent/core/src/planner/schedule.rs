//! When the cost-to-go fields are updated (SPEC §5): at once when the goals change, with every
//! costmap change (every scan that changed it, people moving) or at most every `period_s`, and
//! never on the tick: a [`PlanningRequest`] is handed out, run wherever the caller likes
//! ([`PlanningRequest::run`] is pure; it repairs the previous fields when only the costmap
//! changed — about 13 ms for 8 goals on willow_garage with a person walking in a corridor —
//! and recomputes them when the goals did, 45 ms there; `benches/repair.rs`), and its result
//! installed with [`Replanner::install`]. Older results than the installed ones are ignored.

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
    /// the set before `previous`, let go of by the tick: its buffers are repaired into
    spare: FieldSet,
}

/// The result of a [`PlanningRequest`].
#[derive(Debug, Clone)]
pub struct PlannedFields {
    sequence: u64,
    fields: FieldSet,
}

impl PlanningRequest {
    /// Computes the fields from the previous set: kept, repaired or recomputed
    /// ([`FieldSet::recompute_reusing`], into the buffers of the set before it).
    pub fn run(self) -> PlannedFields {
        PlannedFields {
            sequence: self.sequence,
            fields: self.previous.recompute_reusing(
                self.spare,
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
    /// the set the installed one replaced, once nobody else holds it: the next request's spare
    retired: Option<FieldSet>,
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

    /// The update due at `now_s`, if any: the goals changed since the last request, or the
    /// costmap did and `period_s` has passed since the last request (0: at once). No goals, no
    /// work.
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
            spare: self.retired.take().unwrap_or_default(),
        })
    }

    /// Installs fields computed from a request; older results than the installed ones are
    /// ignored.
    pub fn install(&mut self, planned: PlannedFields) {
        if planned.sequence > self.installed_sequence {
            self.installed_sequence = planned.sequence;
            let replaced = std::mem::replace(&mut self.fields, Arc::new(planned.fields));
            // still shared when the tick or a request holds it: then the next repair copies
            self.retired = Arc::try_unwrap(replaced).ok();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::field_set::tests::{
        assert_same_fields, person_scan, room_costmap, room_goals,
    };

    #[test]
    fn costmap_changes_are_repaired_at_every_scan_or_throttled() {
        let config = PlannerConfig::default();
        let goals = room_goals();
        let mut costmap = room_costmap();
        let mut replanner = Replanner::default();
        let request = |r: &mut Replanner, now_s: f64, c: &crate::costmap::LayeredCostmap, p| {
            r.request(now_s, goals.clone(), 1, c.master(), c.version(), &config, p)
        };
        let first = request(&mut replanner, 0.0, &costmap, 0.0).expect("the first is due");
        replanner.install(first.run());
        assert_eq!(replanner.fields().work().computed, goals.len());
        assert!(
            request(&mut replanner, 0.05, &costmap, 0.0).is_none(),
            "nothing changed"
        );

        // period 0: every scan that changes the costmap is planned at the next request, by repair
        for k in 1..=4 {
            let now_s = 0.1 * k as f64;
            costmap.update_scan(&person_scan(1.0 + 0.12 * k as f64, now_s));
            let due = request(&mut replanner, now_s, &costmap, 0.0).expect("due at once");
            replanner.install(due.run());
            let fields = replanner.fields();
            assert_eq!(fields.costmap_version(), Some(costmap.version()));
            assert_eq!(fields.work().repaired, goals.len());
            let map = Arc::new(costmap.master().clone());
            let full = FieldSet::compute(&goals, &map, costmap.version(), &config);
            assert_same_fields(fields, &full);
        }

        // a period of 1 s: a change 0.5 s after the last request waits, one after 1 s is due
        costmap.update_scan(&person_scan(2.0, 0.6));
        assert!(request(&mut replanner, 1.0, &costmap, 1.0).is_none());
        assert!(request(&mut replanner, 1.5, &costmap, 1.0).is_some());
        // goals changes are due at once whatever the period
        let moved = replanner.request(
            1.6,
            goals.clone(),
            2,
            costmap.master(),
            costmap.version(),
            &config,
            1.0,
        );
        assert!(moved.is_some());
    }
}
