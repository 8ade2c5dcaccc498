//! The fields of a set of goals over one costmap snapshot. Updating them is the caller's
//! decision (SPEC §5: when the goals or the costmap change, at the laser rate, never on the
//! tick): [`FieldSet::recompute`] is pure and synchronous, and the set is plain data
//! (`Send + Sync`), so the runtime can build the next set on another thread and swap it in.
//!
//! **Repair or recompute.** A goal's field is kept when its pose, the config and the costmap
//! version are unchanged; *repaired* ([`CostField::repaired`], exact) when only the costmap
//! changed; computed from scratch when the goal is new or moved, the config changed, the grid's
//! geometry changed (a new map), or more than [`MAX_REPAIR_CHANGED_FRACTION`] of the cells
//! changed weight, where a repair would not be faster. What changed is found by comparing the
//! previous snapshot with the new one ([`Costmap::differing_cells`]), once per set: that holds
//! however many scans the planner missed while it was busy.

use std::collections::BTreeMap;
use std::sync::Arc;

use super::config::PlannerConfig;
use super::field::{CostField, CostWeights, changed_weights, neighbourhoods};
use super::repair::Neighbourhoods;
use crate::costmap::Costmap;
use crate::geometry::Pose;

/// Above this fraction of the grid's cells changing weight at once, fields are recomputed
/// rather than repaired: a repair costs at least its changed cells' neighbourhoods, and a
/// change that large (a new costmap, the first scan's marks) moves most of the field anyway.
pub const MAX_REPAIR_CHANGED_FRACTION: f64 = 0.1;

/// A goal's identity, stable while the user moves or renames it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct GoalId(pub u32);

/// A goal pose with its identity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    pub id: GoalId,
    pub pose: Pose,
}

/// How the fields of a set were obtained from the previous set, one count per goal.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FieldSetWork {
    /// kept as they were (same goal, config and costmap version)
    pub reused: usize,
    /// repaired incrementally (only the costmap changed)
    pub repaired: usize,
    /// computed from scratch
    pub computed: usize,
    /// of the repaired ones, those repaired in the buffer of the spare set rather than a copy
    /// ([`FieldSet::recompute_reusing`])
    pub recycled: usize,
}

/// Fields for a set of goals, all computed on one costmap version.
#[derive(Debug, Clone, Default)]
pub struct FieldSet {
    costmap_version: Option<u64>,
    config: Option<PlannerConfig>,
    fields: BTreeMap<GoalId, Arc<CostField>>,
    work: FieldSetWork,
}

impl FieldSet {
    /// The fields of `goals` over `costmap`, which the caller numbers `costmap_version`.
    pub fn compute(
        goals: &[Goal],
        costmap: &Arc<Costmap>,
        costmap_version: u64,
        config: &PlannerConfig,
    ) -> Self {
        Self::default().recompute(goals, costmap, costmap_version, config)
    }

    /// The fields of `goals` over `costmap`, from the fields of `self`: kept when goal pose,
    /// costmap version and config are unchanged, repaired when only the costmap changed,
    /// computed otherwise (see the [module docs](self)); goals no longer listed are dropped.
    /// The result is the same as [`FieldSet::compute`] in every case.
    pub fn recompute(
        &self,
        goals: &[Goal],
        costmap: &Arc<Costmap>,
        costmap_version: u64,
        config: &PlannerConfig,
    ) -> Self {
        self.recompute_reusing(FieldSet::default(), goals, costmap, costmap_version, config)
    }

    /// [`FieldSet::recompute`], repairing into the buffers of `spare` (the set `self` was
    /// recomputed from, once nobody else holds it) instead of copies of `self`'s values: see
    /// [`CostField::repaired_reusing`]. A field of `spare` still shared, or not the one a field
    /// of `self` was repaired from, is dropped; the result is the same either way.
    pub fn recompute_reusing(
        &self,
        mut spare: FieldSet,
        goals: &[Goal],
        costmap: &Arc<Costmap>,
        costmap_version: u64,
        config: &PlannerConfig,
    ) -> Self {
        let same_config = self.config.as_ref() == Some(config);
        let same_snapshot = same_config && self.costmap_version == Some(costmap_version);
        let mut changes = Changes::new(costmap, config);
        let mut work = FieldSetWork::default();
        let mut fields = BTreeMap::new();
        for goal in goals {
            let previous = self
                .fields
                .get(&goal.id)
                .filter(|f| same_config && f.goal() == goal.pose);
            let changed = match previous {
                Some(f) if !same_snapshot => changes.since(f.costmap_snapshot()),
                _ => None,
            };
            let field = match (previous, changed) {
                (Some(f), _) if same_snapshot => {
                    work.reused += 1;
                    Arc::clone(f)
                }
                (Some(f), Some(changed)) => {
                    let buffer =
                        (spare.fields.remove(&goal.id)).and_then(|s| Arc::try_unwrap(s).ok());
                    let (field, stats) = f.repaired_around(buffer, Arc::clone(costmap), changed);
                    if stats.recomputed {
                        work.computed += 1;
                    } else {
                        work.repaired += 1;
                    }
                    work.recycled += usize::from(stats.recycled);
                    Arc::new(field)
                }
                _ => {
                    work.computed += 1;
                    Arc::new(CostField::compute(Arc::clone(costmap), goal.pose, config))
                }
            };
            fields.insert(goal.id, field);
        }
        Self {
            costmap_version: Some(costmap_version),
            config: Some(*config),
            fields,
            work,
        }
    }

    /// How this set was obtained from the one it was recomputed from.
    pub fn work(&self) -> FieldSetWork {
        self.work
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

/// The cells whose weight changed between earlier snapshots and the new costmap, and where a
/// repair over that change starts ([`Neighbourhoods`]: the same for every goal), each
/// comparison made once; `None` for a snapshot of another geometry or too large a change.
struct Changes<'a> {
    costmap: &'a Costmap,
    weights: CostWeights,
    limit: usize,
    known: Vec<(Arc<Costmap>, Option<Neighbourhoods>)>,
}

impl<'a> Changes<'a> {
    fn new(costmap: &'a Costmap, config: &PlannerConfig) -> Self {
        Self {
            costmap,
            weights: CostWeights::new(config, costmap.geometry.resolution_m),
            limit: (costmap.cells.len() as f64 * MAX_REPAIR_CHANGED_FRACTION) as usize,
            known: Vec::new(),
        }
    }

    fn since(&mut self, snapshot: &Arc<Costmap>) -> Option<&Neighbourhoods> {
        let index = match self
            .known
            .iter()
            .position(|(m, _)| Arc::ptr_eq(m, snapshot))
        {
            Some(i) => i,
            None => {
                let around = changed_weights(snapshot, self.costmap, &self.weights)
                    .filter(|c| c.len() <= self.limit)
                    .map(|c| neighbourhoods(snapshot, self.costmap, &self.weights, &c));
                self.known.push((Arc::clone(snapshot), around));
                self.known.len() - 1
            }
        };
        self.known.get(index).and_then(|(_, c)| c.as_ref())
    }
}

#[cfg(test)]
pub(crate) mod tests {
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
        let map = Arc::new(open_map());
        let set = FieldSet::compute(&goals(), &map, 3, &config);
        assert_eq!(set.len(), 2);
        assert!(set.is_current(&goals(), 3, &config));
        assert!(!set.is_current(&goals(), 4, &config));

        // same snapshot: the very same fields are kept
        let again = set.recompute(&goals(), &map, 3, &config);
        let (a, b) = (set.fields.get(&GoalId(1)), again.fields.get(&GoalId(1)));
        assert!(matches!((a, b), (Some(a), Some(b)) if Arc::ptr_eq(a, b)));

        // a wall closes goal 7 in: a new version recomputes both
        let mut walled = open_map();
        for i in 0..10 {
            walled.cells[walled.geometry.index(6, i)] = LETHAL;
        }
        let walled = Arc::new(walled);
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

    /// A 8 m × 6 m room on a 10 cm grid with a wall across it that has a 1 m door, through the
    /// costmap stack the controller uses (inflation included).
    pub(crate) fn room_costmap() -> crate::costmap::LayeredCostmap {
        use crate::map::{OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OccupancyGrid};
        let geometry = GridGeometry {
            width: 80,
            height: 60,
            resolution_m: 0.1,
            origin: Pose::new(0.0, 0.0, 0.0),
        };
        let mut grid = OccupancyGrid::filled(geometry, OCCUPANCY_FREE);
        for i in 0..80 {
            for (x, y) in [(i, 0), (i, 59), (0, i.min(59)), (79, i.min(59))] {
                grid.data[geometry.index(x, y)] = OCCUPANCY_OCCUPIED;
            }
        }
        for y in (0..60).filter(|y| !(25..35).contains(y)) {
            grid.data[geometry.index(40, y)] = OCCUPANCY_OCCUPIED;
        }
        let config = crate::config::Config::default();
        crate::costmap::LayeredCostmap::new(&grid, &config.costmap, &config.robot.footprint)
    }

    /// A scan from `(1, 3)` facing +x that sees a 0.4 m wide person at `person_x` m ahead
    /// (no return otherwise), taken at `stamp_s`.
    pub(crate) fn person_scan(person_x: f64, stamp_s: f64) -> crate::sensing::scan::LaserScan {
        let beams = 360;
        let increment = std::f64::consts::TAU / beams as f64;
        let ranges = (0..beams)
            .map(|k| {
                let bearing = -std::f64::consts::PI + increment * k as f64;
                let lateral = person_x * bearing.tan();
                let ahead = bearing.abs() < std::f64::consts::FRAC_PI_2;
                if ahead && lateral.abs() <= 0.2 {
                    person_x / bearing.cos()
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        crate::sensing::scan::LaserScan {
            stamp_s,
            sensor_pose: Pose::new(1.0, 3.0, 0.0),
            angle_min_rad: -std::f64::consts::PI,
            angle_increment_rad: increment,
            range_max_m: 8.0,
            ranges,
        }
    }

    pub(crate) fn room_goals() -> Vec<Goal> {
        [(0.5, 0.5), (7.5, 5.5), (7.0, 1.0), (2.0, 5.0)]
            .iter()
            .enumerate()
            .map(|(k, &(x, y))| Goal {
                id: GoalId(k as u32),
                pose: Pose::new(x, y, 0.0),
            })
            .collect()
    }

    pub(crate) fn assert_same_fields(a: &FieldSet, b: &FieldSet) {
        assert_eq!(a.len(), b.len());
        for ((ia, fa), (ib, fb)) in a.iter().zip(b.iter()) {
            assert_eq!(ia, ib);
            assert_eq!(fa.goal(), fb.goal());
            assert_eq!(fa.costmap(), fb.costmap());
            let same = fa
                .values_m()
                .iter()
                .zip(fb.values_m())
                .all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(same, "goal {ia:?}: the repaired field differs");
        }
    }

    #[test]
    fn repaired_sets_equal_recomputed_sets_while_a_person_walks_through_the_door() {
        let config = PlannerConfig::default();
        let goals = room_goals();
        let mut costmap = room_costmap();
        let snapshot = |c: &crate::costmap::LayeredCostmap| Arc::new(c.master().clone());
        let mut set = FieldSet::compute(&goals, &snapshot(&costmap), costmap.version(), &config);
        let mut repaired = 0;
        // the person walks up to the door and through it, then out of sight
        let walk: Vec<f64> = (0..30).map(|k| 1.0 + 0.12 * k as f64).collect();
        for (k, &x) in walk.iter().enumerate() {
            let before = costmap.version();
            costmap.update_scan(&person_scan(x, 0.1 * k as f64));
            if costmap.version() == before {
                continue;
            }
            let map = snapshot(&costmap);
            let next = set.recompute(&goals, &map, costmap.version(), &config);
            let full = FieldSet::compute(&goals, &map, costmap.version(), &config);
            assert_same_fields(&next, &full);
            repaired += next.work().repaired;
            assert_eq!(next.work().repaired + next.work().computed, goals.len());
            set = next;
        }
        // the person closing the door off cuts half the room off: those fields are recomputed
        assert!(
            repaired >= walk.len() * goals.len() / 2,
            "{repaired} fields repaired"
        );

        // several scans later (the planner was busy): one repair covers them all
        let old = set.clone();
        for k in 0..3 {
            costmap.update_scan(&person_scan(4.6 + 0.2 * k as f64, 4.0 + 0.1 * k as f64));
        }
        let map = snapshot(&costmap);
        let next = old.recompute(&goals, &map, costmap.version(), &config);
        assert_eq!(next.work().repaired, goals.len());
        assert_same_fields(
            &next,
            &FieldSet::compute(&goals, &map, costmap.version(), &config),
        );
    }

    /// The planning thread's way: each repair writes into the buffers of the set before the
    /// current one (what the tick let go of), brought up to date by the cells the last repair
    /// wrote. Every set equals the full recomputation, and the buffers are in fact reused.
    #[test]
    fn repairs_into_the_retired_sets_buffers_equal_recomputed_sets() {
        let config = PlannerConfig::default();
        let goals = room_goals();
        let mut costmap = room_costmap();
        let snapshot = |c: &crate::costmap::LayeredCostmap| Arc::new(c.master().clone());
        let mut set = FieldSet::compute(&goals, &snapshot(&costmap), costmap.version(), &config);
        let mut spare = FieldSet::default();
        let (mut repaired, mut recycled) = (0, 0);
        for k in 0..30 {
            let before = costmap.version();
            costmap.update_scan(&person_scan(1.0 + 0.12 * k as f64, 0.1 * k as f64));
            if costmap.version() == before {
                continue;
            }
            let map = snapshot(&costmap);
            let next = set.recompute_reusing(spare, &goals, &map, costmap.version(), &config);
            assert_same_fields(
                &next,
                &FieldSet::compute(&goals, &map, costmap.version(), &config),
            );
            repaired += next.work().repaired;
            recycled += next.work().recycled;
            spare = std::mem::replace(&mut set, next);
        }
        // every repair but those right after a recomputation (whose spare is no parent)
        assert!(
            recycled * 4 >= repaired * 3 && repaired > goals.len() * 10,
            "{recycled} of {repaired} repairs recycled a buffer"
        );
        // a spare still shared is not written into
        let shared = set.clone();
        costmap.update_scan(&person_scan(2.0, 9.0));
        let map = snapshot(&costmap);
        let next = set.recompute_reusing(shared.clone(), &goals, &map, costmap.version(), &config);
        assert_eq!(next.work().recycled, 0);
        assert_same_fields(&set, &shared);
    }

    #[test]
    fn what_is_repaired_what_is_recomputed() {
        let config = PlannerConfig::default();
        let goals = room_goals();
        let mut costmap = room_costmap();
        let map = Arc::new(costmap.master().clone());
        let set = FieldSet::compute(&goals, &map, costmap.version(), &config);
        assert_eq!(set.work().computed, goals.len());
        // the same version: kept as they are
        let same = set.recompute(&goals, &map, costmap.version(), &config);
        assert_eq!(same.work().reused, goals.len());

        costmap.update_scan(&person_scan(1.2, 0.0));
        let map = Arc::new(costmap.master().clone());
        let version = costmap.version();
        // one goal moved: that one from scratch, the others repaired
        let mut moved = goals.clone();
        moved[1].pose = Pose::new(6.5, 4.5, 0.0);
        let next = set.recompute(&moved, &map, version, &config);
        assert_eq!((next.work().repaired, next.work().computed), (3, 1));
        assert_same_fields(&next, &FieldSet::compute(&moved, &map, version, &config));
        // another config: all from scratch
        let heavier = PlannerConfig {
            w_cost: 2.0,
            ..config
        };
        let next = set.recompute(&goals, &map, version, &heavier);
        assert_eq!(next.work().computed, goals.len());
        // more than a tenth of the cells changed (a costmap reset): from scratch
        let mut reset = (*map).clone();
        let tenth = reset.cells.len() / 10 + 1;
        for cost in reset.cells.iter_mut().filter(|c| **c == FREE).take(tenth) {
            *cost = 100;
        }
        let reset = Arc::new(reset);
        let next = set.recompute(&goals, &reset, version + 1, &config);
        assert_eq!(next.work().computed, goals.len());
        assert_same_fields(
            &next,
            &FieldSet::compute(&goals, &reset, version + 1, &config),
        );
        // another map: from scratch
        let other = Arc::new(open_map());
        let next = set.recompute(&goals, &other, version + 2, &config);
        assert_eq!(next.work().computed, goals.len());
    }
}
