//! The fields of a set of goals over one costmap snapshot. Recomputation is the caller's
//! decision (SPEC §5: when the goals or the costmap change, throttled to the laser rate, never
//! on the tick): [`FieldSet::recompute`] is pure and synchronous, and the set is plain data
//! (`Send + Sync`), so the runtime can build the next set on another thread and swap it in.

use std::collections::BTreeMap;
use std::sync::Arc;

use super::config::PlannerConfig;
use super::field::CostField;
use crate::costmap::Costmap;
use crate::geometry::Pose;

/// A goal's identity, stable while the user moves or renames it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct GoalId(pub u32);

/// A goal pose with its identity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    pub id: GoalId,
    pub pose: Pose,
}

/// Fields for a set of goals, all computed on one costmap version.
#[derive(Debug, Clone, Default)]
pub struct FieldSet {
    costmap_version: Option<u64>,
    config: Option<PlannerConfig>,
    fields: BTreeMap<GoalId, Arc<CostField>>,
}

impl FieldSet {
    /// The fields of `goals` over `costmap`, which the caller numbers `costmap_version`.
    pub fn compute(
        goals: &[Goal],
        costmap: &Costmap,
        costmap_version: u64,
        config: &PlannerConfig,
    ) -> Self {
        Self::default().recompute(goals, costmap, costmap_version, config)
    }

    /// The fields of `goals` over `costmap`, reusing the fields of `self` whose goal pose,
    /// costmap version and config are unchanged; goals no longer listed are dropped.
    pub fn recompute(
        &self,
        goals: &[Goal],
        costmap: &Costmap,
        costmap_version: u64,
        config: &PlannerConfig,
    ) -> Self {
        let same_snapshot =
            self.costmap_version == Some(costmap_version) && self.config.as_ref() == Some(config);
        let mut shared: Option<Arc<Costmap>> = None;
        let mut fields = BTreeMap::new();
        for goal in goals {
            let reusable = self
                .fields
                .get(&goal.id)
                .filter(|f| same_snapshot && f.goal() == goal.pose);
            let field = match reusable {
                Some(f) => Arc::clone(f),
                None => {
                    let map = shared.get_or_insert_with(|| Arc::new(costmap.clone()));
                    Arc::new(CostField::compute(Arc::clone(map), goal.pose, config))
                }
            };
            fields.insert(goal.id, field);
        }
        Self {
            costmap_version: Some(costmap_version),
            config: Some(*config),
            fields,
        }
    }

    /// Whether this set already holds exactly `goals` computed on `costmap_version` with
    /// `config`: if so, a recomputation would change nothing.
    pub fn is_current(&self, goals: &[Goal], costmap_version: u64, config: &PlannerConfig) -> bool {
        self.costmap_version == Some(costmap_version)
            && self.config.as_ref() == Some(config)
            && goals.len() == self.fields.len()
            && goals
                .iter()
                .all(|g| self.fields.get(&g.id).is_some_and(|f| f.goal() == g.pose))
    }

    /// The costmap version the fields were computed on (`None` for an empty, never-computed set).
    pub fn costmap_version(&self) -> Option<u64> {
        self.costmap_version
    }

    pub fn get(&self, id: GoalId) -> Option<&CostField> {
        self.fields.get(&id).map(|f| &**f)
    }

    /// The fields in goal-id order.
    pub fn iter(&self) -> impl Iterator<Item = (GoalId, &CostField)> {
        self.fields.iter().map(|(id, f)| (*id, &**f))
    }

    pub fn len(&self) -> usize {
        self.fields.len()
    }

    pub fn is_empty(&self) -> bool {
        self.fields.is_empty()
    }

    /// The goals that cannot be reached from `pose` (indeterminate, SPEC §5).
    pub fn indeterminate_from(&self, pose: &Pose) -> Vec<GoalId> {
        self.iter()
            .filter(|(_, f)| !f.is_reachable_from(pose))
            .map(|(id, _)| id)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::costmap::{FREE, LETHAL};
    use crate::map::GridGeometry;

    fn open_map() -> Costmap {
        let geometry = GridGeometry {
            width: 10,
            height: 10,
            resolution_m: 0.1,
            origin: Pose::new(0.0, 0.0, 0.0),
        };
        Costmap::filled(geometry, FREE)
    }

    fn goals() -> Vec<Goal> {
        vec![
            Goal {
                id: GoalId(1),
                pose: Pose::new(0.15, 0.15, 0.0),
            },
            Goal {
                id: GoalId(7),
                pose: Pose::new(0.85, 0.85, 0.0),
            },
        ]
    }

    #[test]
    fn fields_are_plain_data() {
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<FieldSet>();
    }

    #[test]
    fn recompute_reuses_unchanged_fields_and_follows_changes() {
        let config = PlannerConfig::default();
        let map = open_map();
        let set = FieldSet::compute(&goals(), &map, 3, &config);
        assert_eq!(set.len(), 2);
        assert!(set.is_current(&goals(), 3, &config));
        assert!(!set.is_current(&goals(), 4, &config));

        // same snapshot: the very same fields are kept
        let again = set.recompute(&goals(), &map, 3, &config);
        let (a, b) = (set.fields.get(&GoalId(1)), again.fields.get(&GoalId(1)));
        assert!(matches!((a, b), (Some(a), Some(b)) if Arc::ptr_eq(a, b)));

        // a wall closes goal 7 in: a new version recomputes both
        let mut walled = map.clone();
        for i in 0..10 {
            walled.cells[walled.geometry.index(6, i)] = LETHAL;
        }
        let next = set.recompute(&goals(), &walled, 4, &config);
        assert_eq!(next.costmap_version(), Some(4));
        assert_eq!(
            next.indeterminate_from(&Pose::new(0.15, 0.45, 0.0)),
            vec![GoalId(7)]
        );

        // a dropped goal disappears
        let fewer = next.recompute(&goals()[..1], &walled, 4, &config);
        assert!(fewer.get(GoalId(7)).is_none() && fewer.get(GoalId(1)).is_some());
    }
}
