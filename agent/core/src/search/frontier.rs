//! Nearest-frontier exploration (Yamauchi 1997, as ROS's `explore_lite` of m-explore does it):
//! the baseline strategy of the search (SPEC §15) for a chair in a place it does not know.
//!
//! **Frontier cells.** A cell of the map built so far is a frontier cell when it is *free*
//! (occupancy `0`, [`OCCUPANCY_FREE`]) and one of its 4 neighbours is *unknown* (`-1`,
//! [`OCCUPANCY_UNKNOWN`]). Outside the grid counts as unknown: the online map's extent is only
//! as far as the scans reached, and the world goes on beyond it. Occupied and scale-mode values
//! (1–100) are neither free nor unknown. Frontier cells are clustered 8-connected; a cluster
//! of fewer than `min_frontier_cells` cells is left out (explore_lite's `min_frontier_size`).
//!
//! **The goal of a frontier.** The frontier itself, and often its centroid, lies where the chair
//! cannot stand: next to unknown space (which the costmap makes lethal with
//! `unknown_is_lethal`, or unknown, 255, which no footprint may cover), inside the inflation
//! of a wall, or, for a curved frontier, out in the unknown. explore_lite hands the planner the
//! frontier's cell nearest the robot and lets it plan into unknown space; autonomous driving here
//! needs a pose it can stop at. So the goal is the free cell *nearest the frontier* — the
//! geodesic distance through free map cells (8-connected, no corner cutting) from the
//! frontier's cells, at most `goal_search_radius_m` — where
//! - the planner's field from the chair is finite (it is on the reachable part of the field),
//!   and
//! - the chair's footprint, facing the frontier's centroid, fits: its footprint cost on the
//!   master costmap is below [`INSCRIBED`], off the map counting as [`LETHAL`] (as the
//!   emergency layer counts it). So no cell under it is inscribed, lethal or unknown.
//!
//! Cells equally near the frontier are taken cheapest first by the field (then by index), so a
//! wide frontier is approached at its near end. The chair faces the centroid from there (when
//! the goal is on the centroid, it faces the frontier's first cell), so the laser looks into
//! what is unknown. A frontier with no such cell — behind a gap too narrow for the footprint,
//! in a room the chair cannot reach — is left out, as is one whose goal lies within
//! `blacklist_radius_m` of a blacklisted point (goals the caller gave up on).
//!
//! **Order.** Frontiers are ranked by explore_lite's cost `distance_weight · cost_m −
//! gain_weight · size_m` (`size_m` = cells × resolution), ties by the frontier's first cell;
//! with the default `gain_weight = 0` that is nearest first by the planner's cost, not by
//! straight-line distance. `cost_m` is the field of [`CostField::compute`] from the chair at the
//! goal's cell (the weights are per cell, so it is the cost of the path either way).
//!
//! [`nearest_frontier`] skips the goal search of frontiers that cannot come first: a goal lies
//! within `goal_search_radius_m` of its frontier's cells, so its cost is at least the field's
//! cheapest weight times the straight-line distance from the chair to the frontier less that
//! radius; frontiers are searched in the order of that bound and the search stops when the
//! best found beats the next bound. The result is `frontiers(..).first()`, exactly.
//!
//! Pure; one pass over the map plus a bounded search per frontier, with its buffers allocated
//! once per call, not per cell. The planner's field from the chair (a full Dijkstra over the
//! costmap) is the dominant cost: pass one already computed to [`frontiers_in_field`].

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::sync::Arc;

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use crate::config::{Config, ConfigError, check};
use crate::costmap::footprint_cost::footprint_cost_with_outside;
use crate::costmap::{Costmap, INSCRIBED, LETHAL};
use crate::footprint::Footprint;
use crate::geometry::Pose;
use crate::map::{GridGeometry, OCCUPANCY_FREE, OCCUPANCY_UNKNOWN, OccupancyGrid};
use crate::planner::config::PlannerConfig;
use crate::planner::field::{CostField, CostWeights};
use crate::planner::search::SearchGrid;

/// `[search.frontier]` as written. Omitted keys take the defaults below.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawFrontierConfig {
    /// a frontier of fewer cells is left out; default 10 (0.5 m on the mapper's 5 cm grid, as
    /// explore_lite's `min_frontier_size`)
    pub min_frontier_cells: usize,
    /// how far from its frontier (through free cells) a frontier's goal may lie, m; default 2.0
    /// (the padded chair fits 0.9 m from unknown space with the default inflation)
    pub goal_search_radius_m: f64,
    /// a frontier whose goal lies within this distance of a blacklisted point is left out, m;
    /// default 0.5
    pub blacklist_radius_m: f64,
    /// weight of the planner's cost to the goal in the ranking (explore_lite's
    /// `potential_scale`), per m; default 1.0
    pub distance_weight: f64,
    /// weight of the frontier's size (cells × resolution) in the ranking (explore_lite's
    /// `gain_scale`), per m; default 0.0: nearest first
    pub gain_weight: f64,
}

impl Default for RawFrontierConfig {
    fn default() -> Self {
        Self {
            min_frontier_cells: 10,
            goal_search_radius_m: 2.0,
            blacklist_radius_m: 0.5,
            distance_weight: 1.0,
            gain_weight: 0.0,
        }
    }
}

/// Validated `[search.frontier]` settings (see [`RawFrontierConfig`] for each key), with the
/// footprint the goals must fit.
#[derive(Debug, Clone)]
pub struct FrontierConfig {
    pub min_frontier_cells: usize,
    pub goal_search_radius_m: f64,
    pub blacklist_radius_m: f64,
    pub distance_weight: f64,
    pub gain_weight: f64,
    /// the footprint a goal must fit: the padded one ([`Config::padded_footprint`]), which
    /// autonomous driving and the emergency layer check
    pub footprint: Footprint,
}

impl Default for FrontierConfig {
    /// The defaults of [`RawFrontierConfig`] with the default configuration's padded footprint.
    fn default() -> Self {
        match Self::from_raw(
            &RawFrontierConfig::default(),
            Config::default().padded_footprint(),
        ) {
            Ok(config) => config,
            Err(e) => panic!("the built-in frontier defaults are invalid: {e}"),
        }
    }
}

impl FrontierConfig {
    /// Checks every value; the error names the key as `search.frontier.<key>`.
    pub fn from_raw(raw: &RawFrontierConfig, footprint: Footprint) -> Result<Self, ConfigError> {
        let cells = raw.min_frontier_cells;
        check(
            "search.frontier.min_frontier_cells",
            cells as f64,
            "an integer in [1, 1000000]",
            (1..=1_000_000).contains(&cells),
        )?;
        let radius = raw.goal_search_radius_m;
        check(
            "search.frontier.goal_search_radius_m",
            radius,
            "in (0, 20] m",
            radius > 0.0 && radius <= 20.0,
        )?;
        let blacklist = raw.blacklist_radius_m;
        check(
            "search.frontier.blacklist_radius_m",
            blacklist,
            "in [0, 100] m",
            (0.0..=100.0).contains(&blacklist),
        )?;
        let distance = raw.distance_weight;
        check(
            "search.frontier.distance_weight",
            distance,
            "in [0, 1000]",
            (0.0..=1000.0).contains(&distance),
        )?;
        let gain = raw.gain_weight;
        check(
            "search.frontier.gain_weight",
            gain,
            "in [0, 1000], and not 0 when distance_weight is",
            (0.0..=1000.0).contains(&gain) && (gain > 0.0 || distance > 0.0),
        )?;
        Ok(Self {
            min_frontier_cells: cells,
            goal_search_radius_m: radius,
            blacklist_radius_m: blacklist,
            distance_weight: distance,
            gain_weight: gain,
            footprint,
        })
    }

    /// A frontier's rank (lower first): `distance_weight · cost_m − gain_weight · size_m`, its
    /// size being its cells × `resolution_m` (the map's).
    pub fn score(&self, frontier: &Frontier, resolution_m: f64) -> f64 {
        self.score_of(frontier.cost_m, frontier.cells.len(), resolution_m)
    }

    fn score_of(&self, cost_m: f64, cells: usize, resolution_m: f64) -> f64 {
        self.distance_weight * cost_m - self.gain_weight * cells as f64 * resolution_m
    }
}

/// One frontier: a cluster of frontier cells and the pose to drive to for it.
#[derive(Debug, Clone, PartialEq)]
pub struct Frontier {
    /// the frontier's cells (free cells of the map with an unknown 4-neighbour), grid indices
    /// of the map, ascending
    pub cells: Vec<usize>,
    /// centroid of the cells' centres, world frame
    pub centroid: Point2<f64>,
    /// a reachable pose to drive to: the chair's footprint fits there on the costmap, facing
    /// the frontier's centroid (see the module docs)
    pub goal: Pose,
    /// the planner's cost (metres of the field) from the chair to `goal`
    pub cost_m: f64,
}

/// All frontiers of `map` (the map built so far: -1 unknown, 0..100 occupancy as in
/// [`OccupancyGrid`]), clustered 8-connected, reachable from `from` over the `costmap` with the
/// planner's cell weights, best first (nearest first by the planner's cost with the default
/// weights); frontiers too small or whose goal is within `blacklist_radius_m` of a blacklisted
/// point are left out. See the module docs for the goals and the order.
pub fn frontiers(
    map: &OccupancyGrid,
    costmap: Arc<Costmap>,
    from: &Pose,
    planner: &PlannerConfig,
    config: &FrontierConfig,
    blacklist: &[Point2<f64>],
) -> Vec<Frontier> {
    let field = CostField::compute(costmap, *from, planner);
    frontiers_in_field(map, &field, config, blacklist)
}

/// The best of [`frontiers`] (`frontiers(..).first()`, without searching the goals of frontiers
/// that cannot come first; see the module docs).
pub fn nearest_frontier(
    map: &OccupancyGrid,
    costmap: Arc<Costmap>,
    from: &Pose,
    planner: &PlannerConfig,
    config: &FrontierConfig,
    blacklist: &[Point2<f64>],
) -> Option<Frontier> {
    let field = CostField::compute(costmap, *from, planner);
    nearest_frontier_in_field(map, &field, config, blacklist)
}

/// [`frontiers`] with the planner's field from the chair already computed: `field` is
/// [`CostField::compute`] of the costmap with the chair's pose as its goal (its costmap is the
/// one the goals' footprints are checked on).
pub fn frontiers_in_field(
    map: &OccupancyGrid,
    field: &CostField,
    config: &FrontierConfig,
    blacklist: &[Point2<f64>],
) -> Vec<Frontier> {
    let Some(mut search) = Search::new(map, field, config, blacklist) else {
        return Vec::new();
    };
    let clusters = search.clusters();
    let mut found: Vec<(f64, Frontier)> = clusters
        .into_iter()
        .filter_map(|cells| search.frontier(cells))
        .map(|f| (config.score(&f, map.geometry.resolution_m), f))
        .collect();
    found.sort_by(|a, b| rank(a.0, &a.1, b.0, &b.1));
    found.into_iter().map(|(_, f)| f).collect()
}

/// [`nearest_frontier`] with the planner's field from the chair already computed (see
/// [`frontiers_in_field`]).
pub fn nearest_frontier_in_field(
    map: &OccupancyGrid,
    field: &CostField,
    config: &FrontierConfig,
    blacklist: &[Point2<f64>],
) -> Option<Frontier> {
    let mut search = Search::new(map, field, config, blacklist)?;
    let resolution_m = map.geometry.resolution_m;
    let mut bounded: Vec<(f64, Vec<usize>)> = search
        .clusters()
        .into_iter()
        .map(|cells| {
            let bound = search.cost_bound(&cells);
            (config.score_of(bound, cells.len(), resolution_m), cells)
        })
        .collect();
    // by bound, then by first cell (the ranking's tie-break)
    bounded.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1[0].cmp(&b.1[0])));
    let mut best: Option<(f64, Frontier)> = None;
    for (bound, cells) in bounded {
        if best.as_ref().is_some_and(|(score, _)| bound > *score) {
            break;
        }
        if let Some(f) = search.frontier(cells) {
            let score = config.score(&f, resolution_m);
            let better = best
                .as_ref()
                .is_none_or(|(s, b)| rank(score, &f, *s, b) == Ordering::Less);
            if better {
                best = Some((score, f));
            }
        }
    }
    best.map(|(_, f)| f)
}

/// The ranking: by score, then by first cell.
fn rank(score_a: f64, a: &Frontier, score_b: f64, b: &Frontier) -> Ordering {
    score_a
        .total_cmp(&score_b)
        .then(a.cells.first().cmp(&b.cells.first()))
}

/// The work of one call: the map, the field, and buffers reused from frontier to frontier.
struct Search<'a> {
    map: &'a OccupancyGrid,
    field: &'a CostField,
    config: &'a FrontierConfig,
    blacklist: &'a [Point2<f64>],
    grid: SearchGrid,
    /// the field's value by map cell index, when the field's costmap has the map's geometry
    same_geometry: bool,
    /// the chair's position (the field's goal)
    from: Point2<f64>,
    /// the field's cheapest weight per metre
    min_weight: f64,
    /// goal search: the distance from the frontier of each cell, valid where `stamp` is the
    /// frontier's number
    distance_m: Vec<f64>,
    stamp: Vec<u32>,
    round: u32,
    heap: BinaryHeap<Queued>,
}

impl<'a> Search<'a> {
    /// `None` when nothing can be reached: the chair's own cell has no finite field.
    fn new(
        map: &'a OccupancyGrid,
        field: &'a CostField,
        config: &'a FrontierConfig,
        blacklist: &'a [Point2<f64>],
    ) -> Option<Self> {
        let from = field.goal().position();
        let g = map.geometry;
        if !field.cell_value_at(from).is_finite() || g.cell_count() == 0 {
            return None;
        }
        Some(Self {
            map,
            field,
            config,
            blacklist,
            grid: SearchGrid {
                width: g.width,
                height: g.height,
                cell_size_m: g.resolution_m,
            },
            same_geometry: field.costmap().geometry == g,
            from,
            min_weight: CostWeights::new(field.config(), field.costmap().geometry.resolution_m)
                .min_weight(),
            distance_m: vec![f64::INFINITY; g.cell_count()],
            stamp: vec![0; g.cell_count()],
            round: 0,
            heap: BinaryHeap::new(),
        })
    }

    fn geometry(&self) -> &GridGeometry {
        &self.map.geometry
    }

    fn is_free(&self, i: usize) -> bool {
        self.map.data.get(i) == Some(&OCCUPANCY_FREE)
    }

    /// The clusters of frontier cells (8-connected) of at least `min_frontier_cells` cells,
    /// each ascending, in the order of their first cells.
    fn clusters(&self) -> Vec<Vec<usize>> {
        let (w, h) = (self.grid.width, self.grid.height);
        let data = &self.map.data;
        let unknown = |x: usize, y: usize, dx: isize, dy: isize| -> bool {
            match (x.checked_add_signed(dx), y.checked_add_signed(dy)) {
                (Some(nx), Some(ny)) if nx < w && ny < h => {
                    data.get(ny * w + nx) == Some(&OCCUPANCY_UNKNOWN)
                }
                _ => true, // outside the grid is unknown
            }
        };
        // 0: not a frontier cell, 1: one not yet clustered, 2: clustered
        let mut mark: Vec<u8> = data
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let (x, y) = (i % w, i / w);
                let frontier = v == OCCUPANCY_FREE
                    && (unknown(x, y, 1, 0)
                        || unknown(x, y, -1, 0)
                        || unknown(x, y, 0, 1)
                        || unknown(x, y, 0, -1));
                u8::from(frontier)
            })
            .collect();
        let mut clusters = Vec::new();
        let mut stack = Vec::new();
        for start in 0..mark.len() {
            if mark[start] != 1 {
                continue;
            }
            mark[start] = 2;
            stack.push(start);
            let mut cells = Vec::new();
            while let Some(i) = stack.pop() {
                cells.push(i);
                let (x, y) = (i % w, i / w);
                for (dx, dy) in NEIGHBOURS_8 {
                    if let (Some(nx), Some(ny)) =
                        (x.checked_add_signed(dx), y.checked_add_signed(dy))
                        && nx < w
                        && ny < h
                        && let Some(m @ 1) = mark.get_mut(ny * w + nx)
                    {
                        *m = 2;
                        stack.push(ny * w + nx);
                    }
                }
            }
            if cells.len() >= self.config.min_frontier_cells {
                cells.sort_unstable();
                clusters.push(cells);
            }
        }
        clusters
    }

    /// A lower bound of the cost of any goal of the frontier of `cells` (module docs).
    fn cost_bound(&self, cells: &[usize]) -> f64 {
        let g = self.geometry();
        let nearest_m = cells
            .iter()
            .map(|&i| {
                let (x, y) = g.cell(i);
                (g.cell_center(x, y) - self.from).norm()
            })
            .fold(f64::INFINITY, f64::min);
        // the goal's centre is within the radius of a frontier cell's centre, the field is read
        // in the costmap cell around it, and the chair is within half a cell diagonal of its own
        // cell's centre (0.75 > √2/2, for rounding)
        let costmap_resolution_m = self.field.costmap().geometry.resolution_m;
        let slack_m =
            self.config.goal_search_radius_m + 0.75 * (g.resolution_m + 2.0 * costmap_resolution_m);
        (self.min_weight * (nearest_m - slack_m)).max(0.0) * (1.0 - 1e-9)
    }

    /// The field's value at a map cell.
    fn field_at(&self, i: usize) -> f64 {
        if self.same_geometry {
            self.field
                .values_m()
                .get(i)
                .copied()
                .unwrap_or(f64::INFINITY)
        } else {
            let (x, y) = self.geometry().cell(i);
            self.field.cell_value_at(self.geometry().cell_center(x, y))
        }
    }

    /// The frontier of `cells`, with its goal; `None` when it has no goal or the goal is
    /// blacklisted.
    fn frontier(&mut self, cells: Vec<usize>) -> Option<Frontier> {
        let g = *self.geometry();
        let sum = cells.iter().fold(nalgebra::Vector2::zeros(), |s, &i| {
            let (x, y) = g.cell(i);
            s + g.cell_center(x, y).coords
        });
        let centroid = Point2::from(sum / cells.len() as f64);
        let first = {
            let (x, y) = g.cell(cells[0]);
            g.cell_center(x, y)
        };
        let (goal, cost_m) = self.goal_near(&cells, centroid, first)?;
        let blacklisted = self
            .blacklist
            .iter()
            .any(|b| (b - goal.position()).norm() <= self.config.blacklist_radius_m);
        (!blacklisted).then_some(Frontier {
            cells,
            centroid,
            goal,
            cost_m,
        })
    }

    /// The goal of the frontier of `cells` and its field value: the nearest free cell (through
    /// free cells, within the radius) with a finite field where the footprint facing
    /// `centroid` fits (module docs).
    fn goal_near(
        &mut self,
        cells: &[usize],
        centroid: Point2<f64>,
        first: Point2<f64>,
    ) -> Option<(Pose, f64)> {
        self.round += 1;
        let round = self.round;
        self.heap.clear();
        for &i in cells {
            if let (Some(d), Some(s)) = (self.distance_m.get_mut(i), self.stamp.get_mut(i)) {
                *d = 0.0;
                *s = round;
            }
            let field_m = self.field_at(i);
            self.heap.push(Queued {
                distance_m: 0.0,
                field_m,
                index: i,
            });
        }
        let g = *self.geometry();
        let costmap = self.field.costmap();
        let radius_m = self.config.goal_search_radius_m * (1.0 + 1e-9);
        while let Some(q) = self.heap.pop() {
            let i = q.index;
            if self.stamp.get(i) != Some(&round) || q.distance_m > self.distance_m[i] {
                continue; // stale
            }
            if q.field_m.is_finite() {
                let (x, y) = g.cell(i);
                let at = g.cell_center(x, y);
                // the footprint contains the axle centre: a cell under it can be no worse
                if costmap.cost_at(at) < INSCRIBED {
                    let pose = facing(at, centroid, first);
                    let cost =
                        footprint_cost_with_outside(costmap, &self.config.footprint, &pose, LETHAL);
                    if cost < INSCRIBED {
                        return Some((pose, q.field_m));
                    }
                }
            }
            let map = self.map;
            let free = |n: usize| map.data.get(n) == Some(&OCCUPANCY_FREE);
            for (n, step_m) in self.grid.moves(i, free) {
                let d = q.distance_m + step_m;
                if d > radius_m {
                    continue;
                }
                let seen = self.stamp[n] == round;
                if !seen || d < self.distance_m[n] {
                    self.stamp[n] = round;
                    self.distance_m[n] = d;
                    let field_m = self.field_at(n);
                    self.heap.push(Queued {
                        distance_m: d,
                        field_m,
                        index: n,
                    });
                }
            }
        }
        debug_assert!(cells.iter().all(|&i| self.is_free(i)));
        None
    }
}

/// A pose at `at` facing `centroid`, or `first` when `at` is on the centroid.
fn facing(at: Point2<f64>, centroid: Point2<f64>, first: Point2<f64>) -> Pose {
    let toward = [centroid - at, first - at]
        .into_iter()
        .find(|d| d.norm() > 1e-9)
        .map_or(0.0, |d| d.y.atan2(d.x));
    Pose::new(at.x, at.y, toward)
}

const NEIGHBOURS_8: [(isize, isize); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (-1, 1),
    (1, -1),
    (-1, -1),
];

/// A cell in the goal search's queue: nearest the frontier first, then cheapest by the field,
/// then lowest index (so the result does not depend on the heap's order).
#[derive(Debug, Clone, Copy)]
struct Queued {
    distance_m: f64,
    field_m: f64,
    index: usize,
}

impl Queued {
    fn key(&self) -> (f64, f64, usize) {
        (self.distance_m, self.field_m, self.index)
    }
}

impl PartialEq for Queued {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Queued {}

impl PartialOrd for Queued {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Queued {
    /// Reversed, so that the max-heap pops the smallest key.
    fn cmp(&self, other: &Self) -> Ordering {
        let (a, b) = (self.key(), other.key());
        b.0.total_cmp(&a.0)
            .then(b.1.total_cmp(&a.1))
            .then(b.2.cmp(&a.2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::costmap::LayeredCostmap;
    use crate::geometry::angle_diff;
    use crate::map::OCCUPANCY_OCCUPIED;
    use proptest::prelude::*;

    const RES: f64 = 0.05;

    /// A `w × h` map of 5 cm cells at the origin, each cell's value from `value(x, y)`, and its
    /// master costmap with the default configuration (`unknown_is_lethal` as given).
    fn world(
        w: usize,
        h: usize,
        unknown_is_lethal: bool,
        value: impl Fn(usize, usize) -> i8,
    ) -> (OccupancyGrid, Arc<Costmap>) {
        let geometry = GridGeometry {
            width: w,
            height: h,
            resolution_m: RES,
            origin: Pose::default(),
        };
        let data = (0..w * h).map(|i| value(i % w, i / w)).collect();
        let map = OccupancyGrid { geometry, data };
        let config = Config::default();
        let costmap = crate::config::CostmapConfig {
            unknown_is_lethal,
            ..config.costmap
        };
        let layered = LayeredCostmap::new(&map, &costmap, &config.robot.footprint);
        (map, Arc::new(layered.master().clone()))
    }

    fn walled(w: usize, h: usize, x: usize, y: usize) -> bool {
        x == 0 || y == 0 || x == w - 1 || y == h - 1
    }

    fn at(x: f64, y: f64) -> Pose {
        Pose::new(x, y, 0.0)
    }

    fn find(map: &OccupancyGrid, costmap: &Arc<Costmap>, from: Pose) -> Vec<Frontier> {
        let config = FrontierConfig::default();
        frontiers(
            map,
            costmap.clone(),
            &from,
            &PlannerConfig::default(),
            &config,
            &[],
        )
    }

    /// What every goal must be: on the reachable field, the padded footprint fitting (below
    /// inscribed, off the map lethal), facing the centroid, cost_m the field's value there.
    fn assert_goal_is_sound(f: &Frontier, costmap: &Arc<Costmap>, from: Pose) {
        let field = CostField::compute(costmap.clone(), from, &PlannerConfig::default());
        let footprint = Config::default().padded_footprint();
        let cost = footprint_cost_with_outside(costmap, &footprint, &f.goal, LETHAL);
        assert!(cost < INSCRIBED, "footprint cost {cost} at {:?}", f.goal);
        assert_eq!(f.cost_m, field.cell_value_at(f.goal.position()));
        assert!(f.cost_m.is_finite());
        let d = f.centroid - f.goal.position();
        assert!(
            angle_diff(f.goal.theta, d.y.atan2(d.x)).abs() < 1e-9,
            "{f:?}"
        );
    }

    /// 4 m × 3 m inside walls; the left half known free, the right half unknown.
    fn half_room(unknown_is_lethal: bool) -> (OccupancyGrid, Arc<Costmap>) {
        let (w, h) = (80, 60);
        world(w, h, unknown_is_lethal, |x, y| {
            if walled(w, h, x, y) {
                OCCUPANCY_OCCUPIED
            } else if x < 40 {
                OCCUPANCY_FREE
            } else {
                OCCUPANCY_UNKNOWN
            }
        })
    }

    #[test]
    fn a_half_known_room_has_one_frontier_at_the_boundary() {
        for unknown_is_lethal in [true, false] {
            let (map, costmap) = half_room(unknown_is_lethal);
            let from = at(0.5, 1.5);
            let found = find(&map, &costmap, from);
            assert_eq!(found.len(), 1, "unknown_is_lethal {unknown_is_lethal}");
            let f = &found[0];
            // the column x = 39, rows 1..=58 (rows 0 and 59 are walls)
            let expected: Vec<usize> = (1..59).map(|y| y * 80 + 39).collect();
            assert_eq!(f.cells, expected);
            assert!((f.centroid.x - 1.975).abs() < 1e-9 && (f.centroid.y - 1.5).abs() < 1e-9);
            assert_goal_is_sound(f, &costmap, from);
            // in the known half, as near the frontier as the footprint allows: its nose (0.53 m
            // ahead, padded) and the inflation keep it off the unknown by less than a metre
            assert!(f.goal.x < 2.0 && f.goal.x > 2.0 - 1.2, "{:?}", f.goal);
            let nearest = nearest_frontier(
                &map,
                costmap.clone(),
                &from,
                &PlannerConfig::default(),
                &FrontierConfig::default(),
                &[],
            );
            assert_eq!(nearest.as_ref(), Some(f));
        }
    }

    /// 5 m × 4 m inside walls, split at y = 2 m by a wall from the west wall to x = 3.5 m.
    /// An unknown patch north of the wall, near the chair in a straight line but a long way
    /// round; another south, farther in a straight line but on the chair's side.
    fn split_room() -> (OccupancyGrid, Arc<Costmap>) {
        let (w, h) = (100, 80);
        world(w, h, true, |x, y| {
            if walled(w, h, x, y) || (y == 40 && x < 70) {
                OCCUPANCY_OCCUPIED
            } else if (5..20).contains(&x) && (55..70).contains(&y)
                || (60..75).contains(&x) && (4..30).contains(&y)
            {
                OCCUPANCY_UNKNOWN
            } else {
                OCCUPANCY_FREE
            }
        })
    }

    #[test]
    fn frontiers_come_nearest_first_by_path_cost_not_straight_line() {
        let (map, costmap) = split_room();
        let from = at(0.6, 1.6);
        let found = find(&map, &costmap, from);
        assert_eq!(found.len(), 2, "{found:?}");
        let (south, north) = (&found[0], &found[1]);
        assert!(
            south.centroid.y < 2.0 && north.centroid.y > 2.0,
            "{found:?}"
        );
        // the north one is nearer in a straight line
        let to = |p: Point2<f64>| (p - from.position()).norm();
        assert!(to(north.centroid) < to(south.centroid));
        assert!(south.cost_m < north.cost_m);
        for f in &found {
            assert_goal_is_sound(f, &costmap, from);
            // a ring round the unknown patch: its centroid is in the patch, where the chair
            // cannot go (lethal, unknown being lethal here)
            assert_eq!(costmap.cost_at(f.centroid), LETHAL);
        }
        let nearest = nearest_frontier(
            &map,
            costmap.clone(),
            &from,
            &PlannerConfig::default(),
            &FrontierConfig::default(),
            &[],
        );
        assert_eq!(nearest.as_ref(), Some(south));
        // from the north side, the order turns round
        let found = find(&map, &costmap, at(0.6, 2.4));
        assert!(found.len() == 2 && found[0].centroid.y > 2.0, "{found:?}");
    }

    /// 5 m × 3 m inside walls with a wall at x = 2.5 m; a gap of `gap_cells` in it; beyond it,
    /// unknown from x = 4 m.
    fn gap_room(gap_cells: usize) -> (OccupancyGrid, Arc<Costmap>) {
        let (w, h) = (100, 60);
        world(w, h, true, |x, y| {
            let in_gap = (30..30 + gap_cells).contains(&y);
            if walled(w, h, x, y) || (x == 50 && !in_gap) {
                OCCUPANCY_OCCUPIED
            } else if x >= 80 {
                OCCUPANCY_UNKNOWN
            } else {
                OCCUPANCY_FREE
            }
        })
    }

    #[test]
    fn a_frontier_behind_a_gap_too_narrow_for_the_chair_is_left_out() {
        let from = at(0.8, 1.5);
        // 0.4 m: narrower than the chair (0.6 m padded); its inscribed cells close it
        let (map, costmap) = gap_room(8);
        assert!(find(&map, &costmap, from).is_empty());
        let nearest = nearest_frontier(
            &map,
            costmap,
            &from,
            &PlannerConfig::default(),
            &FrontierConfig::default(),
            &[],
        );
        assert_eq!(nearest, None);
        // 1.0 m: the chair passes
        let (map, costmap) = gap_room(20);
        let found = find(&map, &costmap, from);
        assert_eq!(found.len(), 1);
        assert!(found[0].goal.x > 2.5);
        assert_goal_is_sound(&found[0], &costmap, from);
    }

    #[test]
    fn a_frontier_whose_goal_is_blacklisted_is_left_out() {
        let (map, costmap) = half_room(true);
        let from = at(0.5, 1.5);
        let planner = PlannerConfig::default();
        let config = FrontierConfig::default();
        let goal = find(&map, &costmap, from)[0].goal.position();
        let with = |blacklist: &[Point2<f64>]| {
            frontiers(&map, costmap.clone(), &from, &planner, &config, blacklist)
        };
        assert!(with(&[goal]).is_empty());
        // within the radius (0.5 m) and just beyond it
        assert!(with(&[goal + nalgebra::Vector2::new(0.0, 0.49)]).is_empty());
        assert_eq!(with(&[goal + nalgebra::Vector2::new(0.0, 0.51)]).len(), 1);
        let nearest = nearest_frontier(&map, costmap.clone(), &from, &planner, &config, &[goal]);
        assert_eq!(nearest, None);
    }

    #[test]
    fn a_fully_known_map_has_no_frontier_and_the_grid_edge_is_one() {
        let (w, h) = (60, 40);
        let (map, costmap) = world(w, h, true, |x, y| {
            if walled(w, h, x, y) {
                OCCUPANCY_OCCUPIED
            } else {
                OCCUPANCY_FREE
            }
        });
        assert!(find(&map, &costmap, at(1.5, 1.0)).is_empty());
        // without the east wall, the free cells on the grid's edge border the unknown world
        let (map, costmap) = world(w, h, true, |x, y| {
            if walled(w, h, x, y) && x != w - 1 {
                OCCUPANCY_OCCUPIED
            } else {
                OCCUPANCY_FREE
            }
        });
        let found = find(&map, &costmap, at(1.5, 1.0));
        assert_eq!(found.len(), 1);
        assert!(found[0].cells.iter().all(|&i| i % w == w - 1));
    }

    #[test]
    fn small_frontiers_are_left_out() {
        // a 2 × 2 unknown patch in an open room: 8 frontier cells round it
        let (w, h) = (60, 60);
        let (map, costmap) = world(w, h, true, |x, y| {
            if walled(w, h, x, y) {
                OCCUPANCY_OCCUPIED
            } else if (30..32).contains(&x) && (30..32).contains(&y) {
                OCCUPANCY_UNKNOWN
            } else {
                OCCUPANCY_FREE
            }
        });
        let from = at(0.6, 0.6);
        assert!(find(&map, &costmap, from).is_empty(), "10 cells by default");
        let raw = RawFrontierConfig {
            min_frontier_cells: 8,
            ..RawFrontierConfig::default()
        };
        let config = FrontierConfig::from_raw(&raw, Config::default().padded_footprint());
        let config = config.expect("valid");
        let found = frontiers(
            &map,
            costmap,
            &from,
            &PlannerConfig::default(),
            &config,
            &[],
        );
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].cells.len(), 8);
    }

    #[test]
    fn bad_values_name_their_key() {
        let footprint = Config::default().padded_footprint();
        let refused = |raw: RawFrontierConfig| {
            FrontierConfig::from_raw(&raw, footprint.clone())
                .expect_err("refused")
                .to_string()
        };
        let d = RawFrontierConfig::default;
        let e = refused(RawFrontierConfig {
            min_frontier_cells: 0,
            ..d()
        });
        assert!(e.contains("search.frontier.min_frontier_cells"), "{e}");
        let e = refused(RawFrontierConfig {
            goal_search_radius_m: f64::NAN,
            ..d()
        });
        assert!(e.contains("search.frontier.goal_search_radius_m"), "{e}");
        let e = refused(RawFrontierConfig {
            blacklist_radius_m: -1.0,
            ..d()
        });
        assert!(
            e.contains("search.frontier.blacklist_radius_m") && e.contains("-1"),
            "{e}"
        );
        let e = refused(RawFrontierConfig {
            distance_weight: 1e9,
            ..d()
        });
        assert!(e.contains("search.frontier.distance_weight"), "{e}");
        let e = refused(RawFrontierConfig {
            distance_weight: 0.0,
            gain_weight: 0.0,
            ..d()
        });
        assert!(e.contains("search.frontier.gain_weight"), "{e}");
        assert!(FrontierConfig::from_raw(&d(), footprint).is_ok());
    }

    #[test]
    fn the_gain_weight_prefers_larger_frontiers() {
        // the split room from the north: the north patch's frontier (15 × 15 cells round) is
        // the nearer, the south one's (15 × 26) the larger
        let (map, costmap) = split_room();
        let from = at(0.6, 2.4);
        let planner = PlannerConfig::default();
        let nearest_first = find(&map, &costmap, from);
        assert!(nearest_first[0].centroid.y > 2.0);
        assert!(nearest_first[0].cells.len() < nearest_first[1].cells.len());
        let raw = RawFrontierConfig {
            distance_weight: 0.01,
            gain_weight: 1.0,
            ..RawFrontierConfig::default()
        };
        let config = FrontierConfig::from_raw(&raw, Config::default().padded_footprint());
        let config = config.expect("valid");
        let found = frontiers(&map, costmap.clone(), &from, &planner, &config, &[]);
        assert_eq!(found.len(), 2);
        assert_eq!(found[0], nearest_first[1]);
        let nearest = nearest_frontier(&map, costmap, &from, &planner, &config, &[]);
        assert_eq!(nearest.as_ref(), found.first());
    }

    /// A rectangle of cells `(x, y, width, height)` set to a value.
    type Patch = (usize, usize, usize, usize, i8);

    /// Random rooms: walls, unknown patches and a chair somewhere free.
    fn random_room() -> impl Strategy<Value = (Vec<Patch>, usize, usize)> {
        let patch = (
            1usize..59,
            1usize..59,
            1usize..25,
            1usize..25,
            prop_oneof![Just(OCCUPANCY_UNKNOWN), Just(OCCUPANCY_OCCUPIED)],
        );
        (
            proptest::collection::vec(patch, 1..8),
            2usize..58,
            2usize..58,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// `nearest_frontier` is `frontiers(..).first()` whatever the weights; every frontier
        /// cell is free with an unknown 4-neighbour; every goal is sound.
        #[test]
        fn nearest_is_the_first_and_every_frontier_is_sound(
            (patches, cx, cy) in random_room(),
            gain in prop_oneof![Just(0.0), 0.0..2.0f64],
            unknown_is_lethal in any::<bool>(),
        ) {
            let (w, h) = (60, 60);
            let (map, costmap) = world(w, h, unknown_is_lethal, |x, y| {
                let mut v = if walled(w, h, x, y) { OCCUPANCY_OCCUPIED } else { OCCUPANCY_FREE };
                for &(px, py, pw, ph, value) in &patches {
                    if (px..px + pw).contains(&x) && (py..py + ph).contains(&y) {
                        v = value;
                    }
                }
                v
            });
            let from = at((cx as f64 + 0.5) * RES, (cy as f64 + 0.5) * RES);
            let raw = RawFrontierConfig { gain_weight: gain, min_frontier_cells: 3,
                                          ..RawFrontierConfig::default() };
            let config = FrontierConfig::from_raw(&raw, Config::default().padded_footprint())
                .expect("valid");
            let planner = PlannerConfig::default();
            let found = frontiers(&map, costmap.clone(), &from, &planner, &config, &[]);
            let nearest = nearest_frontier(&map, costmap.clone(), &from, &planner, &config, &[]);
            prop_assert_eq!(nearest.as_ref(), found.first());
            for pair in found.windows(2) {
                prop_assert!(config.score(&pair[0], RES) <= config.score(&pair[1], RES));
            }
            for f in &found {
                prop_assert!(f.cells.len() >= 3);
                for &i in &f.cells {
                    let (x, y) = (i % w, i / w);
                    prop_assert_eq!(map.data[i], OCCUPANCY_FREE);
                    let unknown = [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().any(|&(dx, dy)| {
                        map.get((x as isize + dx) as usize, (y as isize + dy) as usize)
                            .is_none_or(|v| v == OCCUPANCY_UNKNOWN)
                    });
                    prop_assert!(unknown, "cell {} has no unknown neighbour", i);
                }
                assert_goal_is_sound(f, &costmap, from);
            }
        }
    }
}
