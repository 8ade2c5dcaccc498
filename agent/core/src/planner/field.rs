//! The cost-to-go field of one goal over a costmap (SPEC §5), and what the prediction reads
//! from it: the geodesic cost at a point (`d_trans`, SPEC §6), reachability (indeterminate
//! goals), the steepest-descent path, its targets and the look-ahead target.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use nalgebra::Point2;

use super::config::PlannerConfig;
use super::path::{self, GridPath};
use super::repair::{Neighbourhoods, RepairStats, WriteLog, repair_with_weights};
use super::search::{SearchGrid, cost_to_go};
use super::targets::{pose_along, targets_along};
use crate::costmap::{Costmap, INSCRIBED, LETHAL, MAX_INFLATED, NO_INFORMATION};
use crate::geometry::Pose;
use crate::prediction::goal_value::GoalField;

/// Cost per metre of entering a cell, by its Nav2 cost: `1 + w_cost · cost/252` for 0–252,
/// impassable (`None`) for inscribed 253 and lethal 254, `unknown_factor` for 255 (or
/// impassable when unknown cells are). With a [`Clearance`](super::config::Clearance) the
/// inflated costs above its
/// [`max_passable_cost`](super::config::Clearance::max_passable_cost) are impassable too:
/// with 253 they make the *band* round the obstacles where a chair may stand but the search
/// does not pass ([`BAND_REACH_CELLS`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostWeights {
    table: [Option<f64>; 256],
    /// the largest passable weight (read on every `value_at`, so kept, not recomputed)
    max_weight: f64,
    /// the smallest passable weight
    min_weight: f64,
}

impl CostWeights {
    /// The weights of `config` on a grid of `resolution_m` (the clearance's band depends on it).
    pub fn new(config: &PlannerConfig, resolution_m: f64) -> Self {
        let max_passable = config
            .clearance
            .map_or(MAX_INFLATED, |c| c.max_passable_cost(resolution_m));
        let mut table = [None; 256];
        for (cost, slot) in table.iter_mut().enumerate() {
            *slot = match cost as u8 {
                c @ 0..=MAX_INFLATED if c <= max_passable => {
                    Some(1.0 + config.w_cost * f64::from(c) / 252.0)
                }
                0..=MAX_INFLATED | INSCRIBED | LETHAL => None,
                NO_INFORMATION => config.unknown_factor,
            };
        }
        let max_weight = table.iter().flatten().fold(1.0, |a: f64, &b| a.max(b));
        let min_weight = table
            .iter()
            .flatten()
            .fold(max_weight, |a: f64, &b| a.min(b));
        Self {
            table,
            max_weight,
            min_weight,
        }
    }

    /// The weight of a Nav2 cost, `None` if a cell of that cost is impassable.
    pub fn of_cost(&self, cost: u8) -> Option<f64> {
        self.table[usize::from(cost)]
    }

    /// Whether a cell of this cost lies in the band round the obstacles: impassable, but
    /// neither an obstacle nor unknown.
    pub fn is_band(&self, cost: u8) -> bool {
        cost != LETHAL && cost != NO_INFORMATION && self.of_cost(cost).is_none()
    }

    /// The largest weight of a passable cost.
    pub fn max_weight(&self) -> f64 {
        self.max_weight
    }

    /// The weight of each cost as a plain number, 0 for an impassable cost.
    pub(crate) fn numbers(&self) -> [f64; 256] {
        self.table.map(|w| super::search::usable(w).unwrap_or(0.0))
    }

    /// The smallest weight of a passable cost.
    pub fn min_weight(&self) -> f64 {
        self.min_weight
    }
}

/// The cost-to-go field of one goal, with the costmap snapshot it was computed on.
///
/// Values are `f64` metres-equivalent (a free cell costs its length; see [`CostWeights`]),
/// one per cell, `f64::INFINITY` where the goal cannot be reached (impassable cells, closed
/// rooms, outside the grid). The search is [`cost_to_go`]: exact 8-connected Dijkstra without
/// corner cutting — a diagonal move needs both cells beside it passable, in the costmap as in
/// the octile mode, since a chair cannot squeeze between two diagonal obstacles either.
/// A goal in an impassable cell or outside the grid gives an all-infinite field.
#[derive(Debug, Clone)]
pub struct CostField {
    costmap: Arc<Costmap>,
    weights: CostWeights,
    config: PlannerConfig,
    goal: Pose,
    values_m: Vec<f64>,
    lineage: Lineage,
}

/// Where a field's values came from, so that the field it was repaired from can be brought up
/// to date by copying the cells the repair wrote ([`CostField::repaired_reusing`]).
#[derive(Debug, Clone)]
struct Lineage {
    /// unique among the fields of this process
    id: u64,
    /// the field this one was repaired from, and the cells whose values may differ from it
    parent: Option<(u64, Vec<u32>)>,
}

impl Lineage {
    fn new(parent: Option<(u64, Vec<u32>)>) -> Self {
        static NEXT_ID: AtomicU64 = AtomicU64::new(0);
        Self {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            parent,
        }
    }
}

impl CostField {
    /// Computes the field of `goal` over `costmap`. Pure and synchronous: the runtime runs it
    /// off the control tick.
    pub fn compute(costmap: Arc<Costmap>, goal: Pose, config: &PlannerConfig) -> Self {
        let weights = CostWeights::new(config, costmap.geometry.resolution_m);
        let grid = search_grid(&costmap);
        let values_m = match goal_index(&costmap, &weights, &goal) {
            Some(g) => cost_to_go(grid, g, cell_weight(&costmap, &weights)),
            None => vec![f64::INFINITY; grid.cell_count()],
        };
        Self {
            costmap,
            weights,
            config: *config,
            goal,
            values_m,
            lineage: Lineage::new(None),
        }
    }

    /// This field on a newer `costmap`, repaired incrementally from these values rather than
    /// recomputed ([`super::repair`]): exactly equal to [`CostField::compute`] on `costmap`
    /// with this field's goal and config. `changed` lists the cells whose weight may differ
    /// between this field's costmap and `costmap` — every one of them, a superset is fine (see
    /// [`CostField::changed_cells`]). A costmap of another geometry is computed from scratch.
    pub fn repaired(&self, costmap: Arc<Costmap>, changed: &[usize]) -> (Self, RepairStats) {
        self.repaired_reusing(None, costmap, changed)
    }

    /// [`CostField::repaired`], writing into the values of `spare` rather than a copy of this
    /// field's, when `spare` is the field this one was repaired from: the cells that repair
    /// wrote are copied over and the rest already agree, so no copy of the whole grid is made
    /// (the planning thread hands back the fields the tick has let go of). Any other `spare` is
    /// dropped and the values are copied; the result is the same either way.
    pub fn repaired_reusing(
        &self,
        spare: Option<CostField>,
        costmap: Arc<Costmap>,
        changed: &[usize],
    ) -> (Self, RepairStats) {
        let around = neighbourhoods(&self.costmap, &costmap, &self.weights, changed);
        self.repaired_around(spare, costmap, &around)
    }

    /// [`CostField::repaired_reusing`] with the neighbourhoods of the change already found
    /// ([`neighbourhoods`] of this field's costmap, `costmap`, this field's weights and the
    /// changed cells): the fields of one set share them.
    pub(crate) fn repaired_around(
        &self,
        spare: Option<CostField>,
        costmap: Arc<Costmap>,
        around: &Neighbourhoods,
    ) -> (Self, RepairStats) {
        let changed_count = around.listed;
        if costmap.geometry != self.costmap.geometry {
            let stats = RepairStats {
                changed: changed_count,
                recomputed: true,
                ..RepairStats::default()
            };
            return (Self::compute(costmap, self.goal, &self.config), stats);
        }
        let grid = search_grid(&costmap);
        let (mut values_m, recycled) = self.values_to_repair(spare);
        let mut log = WriteLog::default();
        let stats = match goal_index(&costmap, &self.weights, &self.goal) {
            Some(g) => {
                let table = self.weights.numbers();
                repair_with_weights(
                    grid,
                    g,
                    &mut values_m,
                    around,
                    |i| weight_in(&table, &costmap, i),
                    (self.weights.min_weight(), self.weights.max_weight()),
                    &mut log,
                )
            }
            // outside the grid: all infinite before and after
            None => RepairStats::default(),
        };
        let stats = RepairStats { recycled, ..stats };
        let parent = log.complete.then_some((self.lineage.id, log.cells));
        let field = Self {
            costmap,
            weights: self.weights,
            config: self.config,
            goal: self.goal,
            values_m,
            lineage: Lineage::new(parent),
        };
        (field, stats)
    }

    /// This field's values in a buffer of its own: `spare`'s brought up to date when it is the
    /// field this one was repaired from (and `true`), else a copy.
    fn values_to_repair(&self, spare: Option<CostField>) -> (Vec<f64>, bool) {
        match (spare, &self.lineage.parent) {
            (Some(spare), Some((parent, written)))
                if spare.lineage.id == *parent && spare.values_m.len() == self.values_m.len() =>
            {
                let mut values = spare.values_m;
                for &c in written {
                    let c = c as usize;
                    if let (Some(to), Some(&from)) = (values.get_mut(c), self.values_m.get(c)) {
                        *to = from;
                    }
                }
                (values, true)
            }
            _ => (self.values_m.clone(), false),
        }
    }

    /// The cells whose weight differs between this field's costmap and `costmap`, ascending:
    /// what [`CostField::repaired`] needs. `None` when the geometry differs.
    pub fn changed_cells(&self, costmap: &Costmap) -> Option<Vec<usize>> {
        changed_weights(&self.costmap, costmap, &self.weights)
    }

    /// The costmap snapshot the field was computed on, shared with the other fields of its set.
    pub fn costmap_snapshot(&self) -> &Arc<Costmap> {
        &self.costmap
    }

    pub fn goal(&self) -> Pose {
        self.goal
    }

    pub fn costmap(&self) -> &Costmap {
        &self.costmap
    }

    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    /// One value per cell, row-major, row 0 at the bottom (the costmap's layout).
    pub fn values_m(&self) -> &[f64] {
        &self.values_m
    }

    /// The value of cell `(ix, iy)`, infinite outside the grid.
    pub fn cell_value(&self, ix: usize, iy: usize) -> f64 {
        let g = &self.costmap.geometry;
        if ix >= g.width || iy >= g.height {
            return f64::INFINITY;
        }
        self.values_m
            .get(g.index(ix, iy))
            .copied()
            .unwrap_or(f64::INFINITY)
    }

    /// The value of the cell containing a map-frame point, infinite outside the grid. A cell of
    /// the band round the obstacles takes the value of its way out ([`Self::entry`]).
    pub fn cell_value_at(&self, point_in_world: Point2<f64>) -> f64 {
        match self.costmap.geometry.cell_of(point_in_world) {
            Some((ix, iy)) => self.entry(self.costmap.geometry.index(ix, iy)).1,
            None => f64::INFINITY,
        }
    }

    /// Where a chair whose axle is in `cell` reads the field, and the value there: the cell
    /// itself, unless its value is infinite because it lies in the band round the obstacles,
    /// where the chair may stand (see [`BAND_REACH_CELLS`]) but the search does not pass. There
    /// the way out is the passable cell near it of least value plus the straight distance to
    /// it at the largest weight, and the value is that sum. Infinite when there is no such
    /// cell: the band is deeper than a chair with clear padding can be.
    fn entry(&self, cell: usize) -> (usize, f64) {
        let own = self.values_m.get(cell).copied().unwrap_or(f64::INFINITY);
        if own.is_finite() {
            return (cell, own);
        }
        let weight = self.weights.max_weight();
        let value = |n: usize| self.values_m.get(n).copied().unwrap_or(f64::INFINITY);
        band_exit(&self.costmap, &self.weights, cell, |n, d| {
            value(n) + d * weight
        })
        .unwrap_or((cell, own))
    }

    /// The cost to go from a map-frame point (`d_trans`, SPEC §6): bilinear between the four
    /// cell centres around the point, so it changes smoothly as the chair moves. In the
    /// band round the obstacles it is [`Self::cell_value_at`]. It is infinite when that is;
    /// corners that are infinite, or differ from that cell by more than one diagonal step could
    /// (they lie across an obstacle), are left out and the remaining weights renormalised.
    pub fn value_at(&self, point_in_world: Point2<f64>) -> f64 {
        let g = &self.costmap.geometry;
        let (gx, gy) = g.grid_coords(point_in_world);
        let Some((ix, iy)) = g.cell_of_grid_coords(gx, gy) else {
            return f64::INFINITY;
        };
        let cell = g.index(ix, iy);
        let (read_from, own) = self.entry(cell);
        if read_from != cell || !own.is_finite() {
            // in the band (or unreachable): the corners around lie in it too
            return own;
        }
        let max_step = std::f64::consts::SQRT_2 * g.resolution_m * self.weights.max_weight();
        let (u, v) = (gx - 0.5, gy - 0.5);
        let (x0, y0) = (u.floor(), v.floor());
        let (fx, fy) = (u - x0, v - y0);
        let mut sum = 0.0;
        let mut weight_sum = 0.0;
        for (dx, dy, w) in [
            (0.0, 0.0, (1.0 - fx) * (1.0 - fy)),
            (1.0, 0.0, fx * (1.0 - fy)),
            (0.0, 1.0, (1.0 - fx) * fy),
            (1.0, 1.0, fx * fy),
        ] {
            let (cx, cy) = (x0 + dx, y0 + dy);
            if cx < 0.0 || cy < 0.0 {
                continue;
            }
            let value = self.cell_value(cx as usize, cy as usize);
            if value.is_finite() && (value - own).abs() <= max_step * (1.0 + 1e-9) {
                sum += w * value;
                weight_sum += w;
            }
        }
        if weight_sum > 0.0 {
            sum / weight_sum
        } else {
            own
        }
    }

    /// Whether the goal can be reached from `pose`: the field is finite at the chair's cell.
    /// A goal that is not is *indeterminate* (SPEC §5).
    pub fn is_reachable_from(&self, pose: &Pose) -> bool {
        self.cell_value_at(pose.position()).is_finite()
    }

    /// The steepest-descent path from `pose` to the goal ([`path::descend`]), starting at the
    /// chair's position and ending at the goal's, smoothed when the config says so
    /// ([`path::smooth`]). `None` when the goal is unreachable from `pose`.
    pub fn path_from(&self, pose: &Pose) -> Option<GridPath> {
        self.path_up_to(pose, f64::INFINITY, self.config.smooth_paths)
    }

    /// The targets along [`Self::path_from`] every `target_spacing_m`, the last being the goal
    /// pose (SPEC §5, §6.4.6). `None` when the goal is unreachable from `pose`.
    pub fn targets_from(&self, pose: &Pose) -> Option<Vec<Pose>> {
        let path = self.path_from(pose)?;
        Some(targets_along(
            &path.points,
            self.config.target_spacing_m,
            self.goal,
        ))
    }

    /// The pose `distance_m` ahead of `pose` along its path to the goal, heading along the path;
    /// the goal pose itself when the path is shorter. Only the first `distance_m` or so of the
    /// path is walked (and smoothed, when the config says so: an unsmoothed grid path's
    /// zig-zag moves the target sideways by a cell and its bearing by a few degrees), so this
    /// is cheap enough for every goal on every tick. `None` when the goal is unreachable from
    /// `pose`.
    pub fn lookahead_target(&self, pose: &Pose, distance_m: f64) -> Option<Pose> {
        let resolution_m = self.costmap.geometry.resolution_m;
        // a grid path is at most 8 % longer than the straight line it stands for
        let walk_m = 1.2 * distance_m.max(0.0) + 3.0 * resolution_m;
        let path = self.path_up_to(pose, walk_m, self.config.smooth_paths)?;
        if path.reaches_goal && path.length_m() <= distance_m {
            return Some(self.goal);
        }
        pose_along(&path.points, distance_m).or(Some(self.goal))
    }

    /// The look-ahead target `first_m` ahead along the path, then up to `count − 1` more every
    /// `spacing_m` beyond it, each in the chair's line of sight (the straight segment from the
    /// chair crosses no impassable cell), ending at the goal pose when the path does. Only the
    /// first `first_m + (count − 1)·spacing_m` or so of the path is walked. Empty when the goal
    /// is unreachable from `pose`.
    pub fn targets_ahead(
        &self,
        pose: &Pose,
        first_m: f64,
        spacing_m: f64,
        count: usize,
    ) -> Vec<Pose> {
        let resolution_m = self.costmap.geometry.resolution_m;
        let spacing_m = spacing_m.max(resolution_m);
        let reach_m = first_m.max(0.0) + spacing_m * count.saturating_sub(1) as f64;
        let walk_m = 1.2 * reach_m + 3.0 * resolution_m;
        let Some(path) = self.path_up_to(pose, walk_m, self.config.smooth_paths) else {
            return Vec::new();
        };
        let length_m = path.length_m();
        let geometry = &self.costmap.geometry;
        let grid = search_grid(&self.costmap);
        let weight = cell_weight(&self.costmap, &self.weights);
        // sight is taken from the chair, or from its way out of the band
        let from = match self.start_cells(pose) {
            Some((own, start)) if start != own => path::cell_center(grid, start),
            _ => geometry.grid_coords(pose.position()),
        };
        let mut targets = Vec::with_capacity(count);
        for k in 0..count {
            let s_m = first_m + spacing_m * k as f64;
            let (target, is_last) = if path.reaches_goal && s_m >= length_m {
                (self.goal, true)
            } else {
                match pose_along(&path.points, s_m) {
                    Some(p) => (p, false),
                    None => (self.goal, true),
                }
            };
            let to = geometry.grid_coords(target.position());
            if k > 0 && path::segment_cost(grid, from, to, &weight).is_none() {
                break;
            }
            targets.push(target);
            if is_last {
                break;
            }
        }
        targets
    }

    /// The cell of `pose`, and the cell its path starts from: the same one, or its way out of
    /// the band ([`Self::entry`]). `None` outside the grid.
    fn start_cells(&self, pose: &Pose) -> Option<(usize, usize)> {
        let geometry = &self.costmap.geometry;
        let (ix, iy) = geometry.cell_of(pose.position())?;
        let own = geometry.index(ix, iy);
        Some((own, self.entry(own).0))
    }

    fn path_up_to(&self, pose: &Pose, max_length_m: f64, smoothed: bool) -> Option<GridPath> {
        let costmap = &*self.costmap;
        let geometry = &costmap.geometry;
        let grid = search_grid(costmap);
        let (own, start) = self.start_cells(pose)?;
        let weight = cell_weight(costmap, &self.weights);
        let cells = path::descend_toward(
            grid,
            &self.values_m,
            start,
            &weight,
            max_length_m,
            Some(geometry.grid_coords(self.goal.position())),
        )?;
        let reaches_goal = cells
            .last()
            .is_some_and(|&c| self.values_m.get(c) == Some(&0.0));
        let mut points: Vec<(f64, f64)> =
            cells.iter().map(|&c| path::cell_center(grid, c)).collect();
        let from = geometry.grid_coords(pose.position());
        if start == own {
            if let Some(first) = points.first_mut() {
                *first = from;
            }
        } else {
            points.insert(0, from);
        }
        if reaches_goal {
            let goal = geometry.grid_coords(self.goal.position());
            if points.len() == 1 {
                points.push(goal);
            } else if let Some(last) = points.last_mut() {
                *last = goal;
            }
        }
        if smoothed {
            points = path::smooth(grid, &points, &weight);
        }
        let to_world = |(gx, gy): (f64, f64)| {
            geometry.origin.point_in_world(Point2::new(
                gx * geometry.resolution_m,
                gy * geometry.resolution_m,
            ))
        };
        Some(GridPath {
            points: points.into_iter().map(to_world).collect(),
            reaches_goal,
        })
    }
}

/// What goal prediction reads from a field (SPEC §6): `distance_m` is [`CostField::value_at`]
/// (`d_trans`), `lookahead_target` is [`CostField::lookahead_target`].
impl GoalField for CostField {
    fn goal(&self) -> Pose {
        self.goal
    }

    fn distance_m(&self, point: Point2<f64>) -> f64 {
        self.value_at(point)
    }

    fn lookahead_target(&self, pose: &Pose, distance_m: f64) -> Option<Pose> {
        CostField::lookahead_target(self, pose, distance_m)
    }

    fn targets_ahead(&self, pose: &Pose, first_m: f64, spacing_m: f64, count: usize) -> Vec<Pose> {
        CostField::targets_ahead(self, pose, first_m, spacing_m, count)
    }
}

fn search_grid(costmap: &Costmap) -> SearchGrid {
    SearchGrid {
        width: costmap.geometry.width,
        height: costmap.geometry.height,
        cell_size_m: costmap.geometry.resolution_m,
    }
}

/// The cells whose weight under `weights` differs between `old` and `new`, ascending; `None`
/// when the geometry differs.
pub(crate) fn changed_weights(
    old: &Costmap,
    new: &Costmap,
    weights: &CostWeights,
) -> Option<Vec<usize>> {
    let mut cells = old.differing_cells(new)?;
    cells.retain(|&i| {
        let weight = |map: &Costmap| map.cells.get(i).and_then(|&c| weights.of_cost(c));
        weight(old) != weight(new)
    });
    Some(cells)
}

/// Where a repair from `old` to `new` starts ([`Neighbourhoods`]), for the cells `changed`
/// (every cell whose weight differs, a superset is fine), with the weights of `weights`.
/// Empty when the geometry differs (the fields are then computed from scratch).
pub(crate) fn neighbourhoods(
    old: &Costmap,
    new: &Costmap,
    weights: &CostWeights,
    changed: &[usize],
) -> Neighbourhoods {
    if old.geometry != new.geometry {
        return Neighbourhoods {
            listed: changed.len(),
            ..Neighbourhoods::default()
        };
    }
    let table = weights.numbers();
    Neighbourhoods::new(
        search_grid(new),
        changed,
        &|i| weight_in(&table, old, i),
        &|i| weight_in(&table, new, i),
    )
}

/// The weight of cell `i` of `costmap` under `table` ([`CostWeights::numbers`]): `0.0` for an
/// impassable cell or one outside the grid.
fn weight_in(table: &[f64; 256], costmap: &Costmap, i: usize) -> f64 {
    costmap.cells.get(i).map_or(0.0, |&c| table[usize::from(c)])
}

/// The cell a field's search starts from: the goal's own cell, or, when that lies in the
/// band round the obstacles ([`band_exit`]), the passable cell nearest it. A goal may lie
/// there: a docking goal with its padding touching the furniture, or the chair's own pose for
/// a search from the chair. `None` outside the grid.
fn goal_index(costmap: &Costmap, weights: &CostWeights, goal: &Pose) -> Option<usize> {
    let geometry = &costmap.geometry;
    let (ix, iy) = geometry.cell_of(goal.position())?;
    let cell = geometry.index(ix, iy);
    Some(band_exit(costmap, weights, cell, |_, d| d).map_or(cell, |(exit, _)| exit))
}

/// How far, in cells, a field reaches into the band round the obstacles ([`CostWeights`]). The
/// band is where the padded footprint's axle would be too near an obstacle, but distances run
/// between cell centres, so a chair standing with its padding clear of every obstacle can still
/// have its axle's cell inside it: by up to the rounding at both ends, half a cell's diagonal
/// each, and half a cell more (see
/// [`Clearance::max_passable_cost`](super::config::Clearance::max_passable_cost)). Two cells
/// out, the distance has grown by more than that; and no passable cell lies two cells across an
/// obstacle from a band cell, since the band is wider than that.
const BAND_REACH_CELLS: usize = 2;

/// For a cell of the band ([`CostWeights::is_band`]), the passable cell within
/// [`BAND_REACH_CELLS`] of least `score` (given the cell and its distance in metres; an
/// infinite score rules it out), with that score; ties go to the lower index. `None` for any
/// other cell, or when no cell near scores finite.
fn band_exit(
    costmap: &Costmap,
    weights: &CostWeights,
    cell: usize,
    score: impl Fn(usize, f64) -> f64,
) -> Option<(usize, f64)> {
    let geometry = &costmap.geometry;
    if !costmap.cells.get(cell).is_some_and(|&c| weights.is_band(c)) {
        return None;
    }
    let (ix, iy) = geometry.cell(cell);
    let reach = BAND_REACH_CELLS;
    let mut best: Option<(usize, f64)> = None;
    for y in iy.saturating_sub(reach)..(iy + reach + 1).min(geometry.height) {
        for x in ix.saturating_sub(reach)..(ix + reach + 1).min(geometry.width) {
            let n = geometry.index(x, y);
            if costmap
                .cells
                .get(n)
                .and_then(|&c| weights.of_cost(c))
                .is_none()
            {
                continue;
            }
            let distance_m = f64::from(x.abs_diff(ix).pow(2) as u32 + y.abs_diff(iy).pow(2) as u32)
                .sqrt()
                * geometry.resolution_m;
            let s = score(n, distance_m);
            if s.is_finite() && best.is_none_or(|(_, b)| s < b) {
                best = Some((n, s));
            }
        }
    }
    best
}

fn cell_weight<'a>(
    costmap: &'a Costmap,
    weights: &'a CostWeights,
) -> impl Fn(usize) -> Option<f64> + 'a {
    move |i| costmap.cells.get(i).and_then(|&c| weights.of_cost(c))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::costmap::FREE;
    use crate::map::GridGeometry;
    use std::f64::consts::SQRT_2;

    /// A costmap from rows written top row first, as a map reads: `.` free, `#` lethal,
    /// `i` inscribed, `?` unknown, digits 1–9 the inflated cost `digit × 28`.
    fn costmap(rows: &[&str], resolution_m: f64) -> Arc<Costmap> {
        let height = rows.len();
        let width = rows.first().map_or(0, |r| r.len());
        let geometry = GridGeometry {
            width,
            height,
            resolution_m,
            origin: Pose::new(0.0, 0.0, 0.0),
        };
        let mut map = Costmap::filled(geometry, FREE);
        for (row, text) in rows.iter().enumerate() {
            let iy = height - 1 - row;
            for (ix, ch) in text.chars().enumerate() {
                map.cells[geometry.index(ix, iy)] = match ch {
                    '#' => LETHAL,
                    'i' => INSCRIBED,
                    '?' => NO_INFORMATION,
                    d @ '1'..='9' => (d as u8 - b'0') * 28,
                    _ => FREE,
                };
            }
        }
        Arc::new(map)
    }

    fn centre(map: &Costmap, ix: usize, iy: usize) -> Pose {
        let c = map.geometry.cell_center(ix, iy);
        Pose::new(c.x, c.y, 0.0)
    }

    #[test]
    fn straight_and_diagonal_steps_cost_their_length() {
        let map = costmap(&["....", "....", "...."], 0.05);
        let field = CostField::compute(map.clone(), centre(&map, 0, 0), &PlannerConfig::default());
        // 3 cells east: 3 × 0.05
        assert!((field.cell_value(3, 0) - 0.15).abs() < 1e-12);
        // (2,2): 2 diagonals, 2 × √2 × 0.05
        assert!((field.cell_value(2, 2) - 0.1 * SQRT_2).abs() < 1e-12);
        // (3,2): 1 straight + 2 diagonals
        assert!((field.cell_value(3, 2) - (0.05 + 0.1 * SQRT_2)).abs() < 1e-12);
    }

    #[test]
    fn inflated_cost_weighs_the_step_into_it() {
        // top row (iy = 1) free, bottom row (iy = 0): free, 252, free; cells of 0.1 m.
        let map = costmap(&["...", ".9."], 0.1);
        let field = CostField::compute(map.clone(), centre(&map, 0, 0), &PlannerConfig::default());
        // goal (0,0). (1,0) → (0,0) enters a free cell: 0.1
        assert!((field.cell_value(1, 0) - 0.1).abs() < 1e-12);
        // (2,0): through (1,0) = 0.1 × (1 + 252/252) + 0.1 = 0.3; over the top
        // (2,0) → (1,1) → (0,0) = 2 × 0.1√2 ≈ 0.283 (the diagonals pass the 252 cell, which is
        // passable, so they are allowed): the cheaper one wins
        assert!((field.cell_value(2, 0) - 0.2 * SQRT_2).abs() < 1e-12);
        let heavy = PlannerConfig {
            w_cost: 3.0,
            ..PlannerConfig::default()
        };
        let field = CostField::compute(map.clone(), centre(&map, 2, 0), &heavy);
        // w_cost = 3, goal (2,0). From (0,0): through (1,0) = 0.1 × (1 + 3) + 0.1 = 0.5,
        // over the top (0,0) → (1,1) → (2,0) = 2 × 0.1√2 ≈ 0.283
        assert!((field.cell_value(0, 0) - 0.2 * SQRT_2).abs() < 1e-12);
        // (1,1): one diagonal, 0.1√2 (down into (1,0) first would cost 0.4 + 0.1)
        assert!((field.cell_value(1, 1) - 0.1 * SQRT_2).abs() < 1e-12);
        // (1,0): leaving a costly cell is free of its cost, (1,0) → (2,0) = 0.1
        assert!((field.cell_value(1, 0) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn weighted_corridor_value_is_the_hand_sum() {
        // one row, goal at the left; cells 1..3 cost 28·k (k = 1..3). With w_cost = 1,
        // value(x) = Σ_{j<x} 0.1 × (1 + cost(j)/252), entering cell j on the way to 0:
        // value(4) = 0.1·(1) [enter 0] + 0.1·(1 + 28/252) + 0.1·(1 + 56/252) + 0.1·(1 + 84/252)
        let map = costmap(&[".123."], 0.1);
        let field = CostField::compute(map.clone(), centre(&map, 0, 0), &PlannerConfig::default());
        let expected = 0.1
            + 0.1 * (1.0 + 28.0 / 252.0)
            + 0.1 * (1.0 + 56.0 / 252.0)
            + 0.1 * (1.0 + 84.0 / 252.0);
        assert!((field.cell_value(4, 0) - expected).abs() < 1e-12);
    }

    #[test]
    fn inscribed_and_lethal_cells_are_impassable() {
        // a wall of inscribed cells with one lethal: the right side is cut off
        let map = costmap(&["..i..", "..#..", "..i.."], 0.1);
        let field = CostField::compute(map.clone(), centre(&map, 0, 1), &PlannerConfig::default());
        assert!(field.cell_value(4, 1).is_infinite());
        assert!(field.cell_value(2, 0).is_infinite());
        assert!(!field.is_reachable_from(&centre(&map, 3, 2)));
        assert!(field.is_reachable_from(&centre(&map, 1, 2)));
    }

    #[test]
    fn unknown_cells_pay_the_penalty_or_block() {
        // goal (0,0), unknown (1,0), free (2,0); height 1 so no way round.
        // passable: value(2) = 0.1 × 3.0 [enter (1,0)] + 0.1 [enter (0,0)] = 0.4
        let map = costmap(&[".?."], 0.1);
        let field = CostField::compute(map.clone(), centre(&map, 0, 0), &PlannerConfig::default());
        assert!((field.cell_value(2, 0) - 0.4).abs() < 1e-12);
        let blocking = PlannerConfig {
            unknown_factor: None,
            ..PlannerConfig::default()
        };
        let field = CostField::compute(map.clone(), centre(&map, 0, 0), &blocking);
        assert!(field.cell_value(2, 0).is_infinite());
    }

    #[test]
    fn no_corner_cutting_between_diagonal_obstacles() {
        // G # .
        // # . .    the goal top-left; its only open neighbour (1,1) is diagonal, past the two
        // . . .    lethal cells beside it: cutting that corner is not allowed, so nothing else
        //          can reach the goal
        let map = costmap(&[".#.", "#..", "..."], 0.1);
        let field = CostField::compute(map.clone(), centre(&map, 0, 2), &PlannerConfig::default());
        assert!(field.cell_value(1, 1).is_infinite());
        assert!(field.cell_value(2, 0).is_infinite());
    }

    #[test]
    fn goal_in_a_closed_room_is_indeterminate() {
        let map = costmap(
            &[
                "........", //
                ".####...", //
                ".#..#...", //
                ".####...", //
                "........",
            ],
            0.1,
        );
        let inside = centre(&map, 2, 2);
        let outside = centre(&map, 6, 0);
        let field = CostField::compute(map.clone(), inside, &PlannerConfig::default());
        assert!(!field.is_reachable_from(&outside));
        assert!(field.is_reachable_from(&centre(&map, 3, 2)));
        assert!(field.path_from(&outside).is_none());
        assert!(field.targets_from(&outside).is_none());
        assert!(field.value_at(outside.position()).is_infinite());
        // a goal outside the grid is indeterminate everywhere
        let off = CostField::compute(
            map.clone(),
            Pose::new(-5.0, 0.0, 0.0),
            &PlannerConfig::default(),
        );
        assert!(off.values_m().iter().all(|v| v.is_infinite()));
    }

    #[test]
    fn value_at_interpolates_between_cell_centres() {
        let map = costmap(&["......"], 0.1);
        let field = CostField::compute(map.clone(), centre(&map, 0, 0), &PlannerConfig::default());
        // halfway between centres of (2,0) and (3,0): (0.2 + 0.3)/2
        let v = field.value_at(Point2::new(0.30, 0.05));
        assert!((v - 0.25).abs() < 1e-12, "{v}");
        let v = field.value_at(Point2::new(0.27, 0.05));
        assert!((v - 0.22).abs() < 1e-12, "{v}");
    }

    fn room() -> Arc<Costmap> {
        costmap(
            &[
                "....................",
                "....................",
                "......###...........",
                "......###...........",
                "......###....111....",
                "......###....151....",
                "......###....111....",
                "........i...........",
                "....................",
                "....................",
            ],
            0.2,
        )
    }

    #[test]
    fn path_descends_to_the_goal_without_entering_blocked_cells() {
        let map = room();
        let goal = Pose::new(3.7, 1.1, 1.0);
        let start = Pose::new(0.3, 1.3, 0.0);
        for smooth_paths in [false, true] {
            let config = PlannerConfig {
                smooth_paths,
                ..PlannerConfig::default()
            };
            let field = CostField::compute(map.clone(), goal, &config);
            let path = field.path_from(&start).expect("reachable");
            assert!(path.reaches_goal);
            let first = path.points[0];
            let last = path.points[path.points.len() - 1];
            assert!((first - start.position()).norm() < 1e-9);
            assert!((last - goal.position()).norm() < 1e-9);
            // sample densely: no point of the path is in an impassable cell
            for pair in path.points.windows(2) {
                for k in 0..=100 {
                    let p = pair[0] + (pair[1] - pair[0]) * (k as f64 / 100.0);
                    let cost = map.cost_at(p);
                    assert!(cost < INSCRIBED, "{p:?} has cost {cost}");
                }
            }
        }
    }

    #[test]
    fn targets_are_every_spacing_along_the_path_and_end_at_the_goal() {
        let map = room();
        let goal = Pose::new(3.7, 1.1, 1.0);
        let start = Pose::new(0.3, 1.3, 0.0);
        let field = CostField::compute(map.clone(), goal, &PlannerConfig::default());
        let path = field.path_from(&start).expect("reachable");
        let targets = field.targets_from(&start).expect("reachable");
        assert_eq!(targets.last(), Some(&goal));
        let expected = (path.length_m() / 0.9).ceil() as usize; // k·0.9 < L, plus the goal
        assert_eq!(targets.len(), expected, "length {}", path.length_m());
        let mut s = 0.0;
        let mut k = 1;
        for pair in path.points.windows(2) {
            let d = pair[1] - pair[0];
            let len = d.norm();
            while k < targets.len() && 0.9 * k as f64 <= s + len {
                let t = targets[k - 1];
                let along = pair[0] + d * ((0.9 * k as f64 - s) / len);
                assert!((t.position() - along).norm() < 1e-9);
                let tangent = d.y.atan2(d.x);
                assert!(crate::geometry::angle_diff(t.theta, tangent).abs() < 1e-9);
                k += 1;
            }
            s += len;
        }
        assert_eq!(k, targets.len());
    }

    #[test]
    fn lookahead_target_is_the_distance_ahead_along_the_path() {
        let map = room();
        let goal = Pose::new(3.7, 1.1, 1.0);
        let start = Pose::new(0.3, 1.3, 0.0);
        let field = CostField::compute(map.clone(), goal, &PlannerConfig::default());
        let path = field.path_from(&start).expect("reachable");
        let ahead = field.lookahead_target(&start, 0.9).expect("reachable");
        let full = pose_along(&path.points, 0.9).expect("long path");
        // the prefix is smoothed on its own, so allow a cell of difference
        assert!(
            (ahead.position() - full.position()).norm() < 0.2,
            "{ahead:?} vs {full:?}"
        );
        // near the goal it is the goal itself, with its orientation
        let near = Pose::new(3.5, 1.1, 0.0);
        assert_eq!(field.lookahead_target(&near, 0.9), Some(goal));
        let far = Pose::new(0.3, 0.3, 0.0);
        let closed = costmap(&["#.#", "###"], 0.1);
        let boxed = CostField::compute(
            closed,
            Pose::new(0.15, 0.15, 0.0),
            &PlannerConfig::default(),
        );
        assert_eq!(boxed.lookahead_target(&far, 0.9), None);
    }

    /// The planner's weights with the default configuration's clearance: on 0.05 m cells the
    /// inflated costs above 201 (`8` in [`costmap`], 224) are the band, `7` (196) is passable.
    fn clearing() -> PlannerConfig {
        crate::config::Config::default().planner
    }

    #[test]
    fn the_planner_passes_the_gaps_the_padded_chair_passes() {
        use crate::costmap::{LayeredCostmap, footprint_cost};
        use crate::map::{OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OccupancyGrid};
        let config = crate::config::Config::default();
        // a 4 m × 3 m room of 0.05 m cells split at x = 2.0 m by a wall one cell thick, with a
        // gap of `cells` cells in it round y = 1.5 m
        let field_across = |cells: usize, planner: &PlannerConfig| {
            let (w, h) = (80, 60);
            let gap = 30 - cells / 2..30 - cells / 2 + cells;
            let data = (0..w * h)
                .map(|i| {
                    let (x, y) = (i % w, i / w);
                    let border = x == 0 || y == 0 || x == w - 1 || y == h - 1;
                    if border || (x == 40 && !gap.contains(&y)) {
                        OCCUPANCY_OCCUPIED
                    } else {
                        OCCUPANCY_FREE
                    }
                })
                .collect();
            let geometry = GridGeometry {
                width: w,
                height: h,
                resolution_m: 0.05,
                origin: Pose::default(),
            };
            let map = OccupancyGrid { geometry, data };
            let layered = LayeredCostmap::new(&map, &config.costmap, &config.robot.footprint);
            let costmap = Arc::new(layered.master().clone());
            let field = CostField::compute(costmap.clone(), Pose::new(1.0, 1.5, 0.0), planner);
            // the padded chair on the gap's centre line, in the wall, facing through it
            let gap_centre = (gap.start + gap.end) as f64 * 0.05 / 2.0;
            let in_gap = Pose::new(2.025, gap_centre, 0.0);
            let fits = footprint_cost(&costmap, &config.padded_footprint(), &in_gap) != LETHAL;
            (field.value_at(Point2::new(3.0, 1.5)).is_finite(), fits)
        };
        // 0.55 m: the padded chair (0.60 m wide) does not fit, and the planner does not pass
        assert_eq!(field_across(11, &clearing()), (false, false));
        // 0.60 m: the padding would touch both sides; the planner does not pass
        assert!(!field_across(12, &clearing()).0);
        // 0.65 m: it fits, and the planner passes
        assert_eq!(field_across(13, &clearing()), (true, true));
        // without the clearance the planner passed 0.45 m, where the padded chair cannot go
        assert_eq!(field_across(9, &PlannerConfig::default()), (true, false));
        assert!(!field_across(8, &PlannerConfig::default()).0);
    }

    /// 0.05 m cells: a wall on the west, the inscribed band, then two columns of the padded
    /// footprint's band, then free floor.
    fn banded_room() -> Arc<Costmap> {
        costmap(
            &[
                "############",
                "#i88.......#",
                "#i88.......#",
                "#i88.......#",
                "############",
            ],
            0.05,
        )
    }

    #[test]
    fn a_chair_standing_in_the_band_reads_the_field_from_its_way_out() {
        let map = banded_room();
        let config = clearing();
        let field = CostField::compute(map.clone(), centre(&map, 10, 2), &config);
        let max_weight = CostWeights::new(&config, 0.05).max_weight();
        assert!(
            field.cell_value(2, 2).is_infinite(),
            "the search does not enter the band"
        );
        // two cells in: the way out is (4, 2), 6 cells from the goal, 2 cells away
        let chair = centre(&map, 2, 2);
        let expected = 0.3 + 0.1 * max_weight;
        assert!((field.value_at(chair.position()) - expected).abs() < 1e-12);
        assert!((field.cell_value_at(chair.position()) - expected).abs() < 1e-12);
        assert!(field.is_reachable_from(&chair));
        let path = field.path_from(&chair).expect("a path out of the band");
        assert!(path.reaches_goal);
        assert!(
            (path.points[0] - chair.position()).norm() < 1e-12,
            "it starts at the chair"
        );
        assert!(!field.targets_ahead(&chair, 0.1, 0.1, 3).is_empty());
        assert!(field.lookahead_target(&chair, 0.2).is_some());
        // one cell in: out by one cell
        let nearer = centre(&map, 3, 2);
        assert!((field.value_at(nearer.position()) - (0.3 + 0.05 * max_weight)).abs() < 1e-12);
        // three cells in, or in the inscribed band: deeper than a chair with clear padding
        // stands, unreachable
        let deep = centre(&map, 1, 2);
        assert!(field.value_at(deep.position()).is_infinite());
        assert!(!field.is_reachable_from(&deep));
        assert!(field.path_from(&deep).is_none());
    }

    #[test]
    fn a_goal_in_the_band_is_reached_from_its_nearest_passable_cell() {
        let map = banded_room();
        let config = clearing();
        let goal = centre(&map, 2, 2);
        let field = CostField::compute(map.clone(), goal, &config);
        // the search starts two cells east of the goal
        assert_eq!(field.cell_value(4, 2), 0.0);
        let chair = centre(&map, 10, 2);
        assert!((field.value_at(chair.position()) - 0.3).abs() < 1e-12);
        let path = field.path_from(&chair).expect("a path to the goal");
        assert!(path.reaches_goal);
        assert!((path.points.last().copied().expect("points") - goal.position()).norm() < 1e-12);
        // the goal's own cell reads as reached from its way out
        assert!(field.value_at(goal.position()).is_finite());

        // repairs equal the recomputation, when the change is far from the goal and when it
        // moves the search's start: (4, 2) joins the band, so the start is (4, 1)
        let mut far = (*map).clone();
        far.cells[far.geometry.index(8, 2)] = LETHAL;
        let mut near = (*map).clone();
        near.cells[near.geometry.index(4, 2)] = 224;
        for changed in [far, near] {
            let changed = Arc::new(changed);
            let cells = field.changed_cells(&changed).expect("same geometry");
            let (repaired, _) = field.repaired(changed.clone(), &cells);
            let computed = CostField::compute(changed, goal, &config);
            assert_eq!(repaired.values_m(), computed.values_m());
        }
        let mut near = (*map).clone();
        near.cells[near.geometry.index(4, 2)] = 224;
        let moved = CostField::compute(Arc::new(near), goal, &config);
        assert_eq!(moved.cell_value(4, 1), 0.0);
        assert!(moved.cell_value(4, 2).is_infinite());
    }

    #[test]
    fn the_clearance_band_follows_the_padding_and_the_cell() {
        let clearance = clearing()
            .clearance
            .expect("the default configuration sets it");
        // padded inscribed radius 0.29 m (0.24 + 0.05) and half a 0.05 m cell: 0.315 m,
        // 0.075 m past the inscribed radius: ⌊252·e^(−3·0.075)⌋
        assert_eq!(clearance.max_passable_cost(0.05), 201);
        // coarser cells, a wider band: 0.34 m, ⌊252·e^(−3·0.1)⌋
        assert_eq!(clearance.max_passable_cost(0.1), 186);
        // no padding and no cell: only the inscribed band
        let none = super::super::config::Clearance {
            required_m: clearance.inscribed_radius_m,
            ..clearance
        };
        assert_eq!(none.max_passable_cost(0.0), MAX_INFLATED);
        let weights = CostWeights::new(&clearing(), 0.05);
        assert!(weights.of_cost(201).is_some() && weights.of_cost(202).is_none());
        assert!(weights.is_band(202) && weights.is_band(INSCRIBED));
        assert!(!weights.is_band(LETHAL) && !weights.is_band(NO_INFORMATION));
    }

    #[test]
    fn serves_prediction_as_a_goal_field() {
        let map = room();
        let goal = Pose::new(3.7, 1.1, 1.0);
        let start = Pose::new(0.3, 1.3, 0.0);
        let field = CostField::compute(map, goal, &PlannerConfig::default());
        let as_goal: &dyn GoalField = &field;
        assert_eq!(as_goal.goal(), goal);
        assert_eq!(
            as_goal.distance_m(start.position()),
            field.value_at(start.position())
        );
        assert_eq!(
            as_goal.lookahead_target(&start, 0.9),
            field.lookahead_target(&start, 0.9)
        );
        // geodesic: round the wall, longer than the straight line
        assert!(as_goal.distance_m(start.position()) > start.distance_to(&goal));
    }
}
