//! Incremental repair of a cost-to-go field when the weights of a few cells changed (a person
//! walking, a door closing): the raise and lower waves of dynamic Dijkstra (Lau, Sprunk &
//! Burgard 2010; Koenig & Likhachev's D* Lite without a start), so the fields follow every scan
//! at a fraction of a full [`cost_to_go`].
//!
//! **Exactness.** The result is equal, bit for bit and infinities included, to [`cost_to_go`]
//! on the new weights. Both produce the unique fixed point of
//!
//! ```text
//! v(goal) = 0,   v(c) = min over the moves c → n of  v(n) + step(n),   ∞ if impassable,
//! ```
//!
//! where `step(n)` is [`step_costs`] of `n`'s weight (the one expression the search adds) and
//! the moves are the search's (8-connected, no corner cutting). The fixed point is unique in
//! floating point too, because every step strictly increases a value (`v + step > v` whenever
//! `step` exceeds `v`'s rounding unit — on a 5 cm grid up to values of about 10⁹ m). The
//! repair keeps two invariants and stops when no edge can be improved, which is that fixed
//! point:
//!
//! - *supported*: every finite cell but the goal has a move `c → n` with
//!   `v(n) + step(n) ≤ v(c)`;
//! - *no improvable edge outside the queue*: `v(c) ≤ v(n) + step(n)` for every move whose
//!   target `n` is not waiting in the queue.
//!
//! **Raise wave.** Starting from the cells whose weight rose (or that closed) and their 8
//! neighbours (a changed cell is entered from its neighbours, and as the side cell of a
//! diagonal it allows or forbids the diagonal moves between its orthogonal neighbours), every
//! finite cell that is no longer
//! supported — its weight rose, it became impassable, a side cell closed, or the cell it
//! descended to was cleared — is cleared to infinity, and the neighbours it may have supported
//! (`v(c) + step(c) ≤ v(p)`) are checked in turn.
//!
//! **Re-seed and lower wave.** Every cleared cell, and every cell whose weight fell (or that
//! opened) and its neighbours, then takes the best of its neighbours' values plus the step
//! (valid neighbours re-seed the cleared region; cells next to a cell whose weight fell
//! improve; no other cell can, since a rise only makes moves dearer), and the improved cells
//! propagate their decreases as Dijkstra does, in one priority queue ordered by value: the
//! search's circular bucket queue, with lazy deletion of outdated entries, fed the seeds in
//! order of value as its buckets come up.
//!
//! A repair whose raise wave clears more than [`MAX_RAISED_FRACTION`] of the grid stops and
//! recomputes the field from scratch, which is then faster.

use super::search::{SearchGrid, cost_to_go, step_costs, usable};

/// The raise wave gives up and the field is recomputed once more than this fraction of the
/// grid's cells has been cleared. A repair costs about 85 ns per cleared cell (raise, re-seed,
/// lower), the full search about 16 ns per grid cell (willow_garage: 5.5 ms for 344 k cells;
/// `benches/repair.rs`, `benches/planner.rs`): beyond a fifth of the grid the repair is no
/// faster, and giving up there costs at most half as much again as the search alone.
pub const MAX_RAISED_FRACTION: f64 = 0.2;

/// What one repair did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RepairStats {
    /// cells whose weight changed (as given)
    pub changed: usize,
    /// cells cleared to infinity by the raise wave
    pub raised: usize,
    /// cells expanded by the lower wave
    pub expanded: usize,
    /// whether the field was recomputed from scratch instead (see the [module docs](self))
    pub recomputed: bool,
    /// whether the values were repaired in the buffer of the field they came from rather than
    /// in a copy ([`super::field::CostField::repaired_reusing`])
    pub recycled: bool,
}

/// Repairs `values`, the exact [`cost_to_go`] field of `goal` under `old_weight`, which differs
/// from `weight` only in the cells listed in `changed`, into the exact field under `weight`
/// (see the [module docs](self)). `changed` may hold repeats and cells whose weight did not change;
/// cells outside the grid are ignored. A cell whose weight changed but is not listed breaks the
/// result: list every one (a superset is fine).
///
/// `weight_range` is the least and the greatest weight a passable cell may have: it sizes the
/// queue's buckets, so only the speed depends on it (a wrong range still gives the exact field).
///
/// Impassable goal now: all infinite. Goal impassable before (its value is not 0) or `values`
/// of the wrong length: recomputed from scratch.
///
/// Cost: about the number of cells whose value changes, times two queue operations and three
/// scans of a cell's neighbourhood (about 85 ns a cell on willow_garage); no allocation
/// proportional to the grid but a bit per cell.
pub fn repair_cost_to_go<W, V>(
    grid: SearchGrid,
    goal: usize,
    values: &mut Vec<f64>,
    changed: &[usize],
    old_weight: V,
    weight: W,
    weight_range: (f64, f64),
) -> RepairStats
where
    V: Fn(usize) -> Option<f64>,
    W: Fn(usize) -> Option<f64>,
{
    let old_weight_of = |i: usize| usable(old_weight(i)).unwrap_or(0.0);
    let weight_of = |i: usize| usable(weight(i)).unwrap_or(0.0);
    let starts = Neighbourhoods::new(grid, changed, &old_weight_of, &weight_of);
    repair_with_weights(
        grid,
        goal,
        values,
        &starts,
        weight_of,
        weight_range,
        &mut WriteLog::default(),
    )
}

/// Where a repair's two waves start, from the cells whose weight changed: the cells whose weight
/// rose (or that closed) and their 8 neighbours start the raise wave — a changed cell is entered
/// from its neighbours, and as the side cell of a diagonal it allows or forbids the diagonal
/// moves between its orthogonal neighbours, so theirs is the right-hand side that may have
/// risen —; the cells whose weight fell (or that opened) and their neighbours, whose right-hand
/// side may have fallen, are re-seeded. Each cell once, in the order met.
///
/// It depends on the grid, the change and the weights before and after, not on the goal: the
/// fields of one set repaired over the same change share one ([`super::field_set`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(crate) struct Neighbourhoods {
    /// how many cells were listed as changed (repeats and unchanged cells included)
    pub listed: usize,
    /// the cells that start the raise wave
    pub rising: Vec<usize>,
    /// the cells that are re-seeded
    pub falling: Vec<usize>,
}

impl Neighbourhoods {
    /// The neighbourhoods of the cells listed in `changed` (repeats, unchanged cells and cells
    /// outside the grid are fine), with the weights as [`repair_with_weights`] takes them.
    pub(crate) fn new<E, F>(
        grid: SearchGrid,
        changed: &[usize],
        old_weight_of: &E,
        weight_of: &F,
    ) -> Self
    where
        E: Fn(usize) -> f64,
        F: Fn(usize) -> f64,
    {
        let cell_count = grid.cell_count();
        // a bit per cell: cheaper than sorting nine times the changes
        let dearer = |c: usize| ordered(weight_of(c)) > ordered(old_weight_of(c));
        let cheaper = |c: usize| ordered(weight_of(c)) < ordered(old_weight_of(c));
        let listed = changed.iter().copied().filter(|&c| c < cell_count);
        Self {
            listed: changed.len(),
            rising: around_each(grid, listed.clone().filter(|&c| dearer(c)), changed.len()),
            falling: around_each(grid, listed.filter(|&c| cheaper(c)), changed.len()),
        }
    }
}

/// The cells a repair wrote, in the order written (repeats kept): every cell whose value may
/// differ from before, unless the repair replaced the whole field (`complete` false). With it a
/// copy of the values from before the repair is brought up to date by copying those cells
/// rather than the grid ([`super::field::CostField::repaired_reusing`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct WriteLog {
    pub cells: Vec<u32>,
    pub complete: bool,
}

impl Default for WriteLog {
    fn default() -> Self {
        Self {
            cells: Vec::new(),
            complete: true,
        }
    }
}

impl WriteLog {
    fn wrote(&mut self, cell: usize) {
        if self.complete {
            match u32::try_from(cell) {
                Ok(c) => self.cells.push(c),
                Err(_) => self.everything(),
            }
        }
    }

    fn everything(&mut self) {
        self.complete = false;
        self.cells = Vec::new();
    }
}

/// [`repair_cost_to_go`] with the weights as plain numbers: `weight_of(i)` (and the
/// weights before the change, which `starts` was made from: [`Neighbourhoods::new`]) is the
/// finite weight `> 0` of a passable cell, `0.0` for an impassable one (for the costmap a table
/// lookup, cheaper in the inner loops than the `Option` and its checks). Every value written
/// is logged in `log`.
pub(crate) fn repair_with_weights<F>(
    grid: SearchGrid,
    goal: usize,
    values: &mut Vec<f64>,
    starts: &Neighbourhoods,
    weight_of: F,
    weight_range: (f64, f64),
    log: &mut WriteLog,
) -> RepairStats
where
    F: Fn(usize) -> f64,
{
    let cell_count = grid.cell_count();
    let weight = |i: usize| Some(weight_of(i)).filter(|&w| w > 0.0);
    let mut stats = RepairStats {
        changed: starts.listed,
        ..RepairStats::default()
    };
    let grid_is_valid = grid.cell_size_m.is_finite() && grid.cell_size_m > 0.0;
    if !grid_is_valid || goal >= cell_count || weight(goal).is_none() {
        // cost_to_go's answer in every one of these cases
        values.clear();
        values.resize(cell_count, f64::INFINITY);
        log.everything();
        return stats;
    }
    if values.len() != cell_count || values.get(goal) != Some(&0.0) {
        *values = cost_to_go(grid, goal, weight);
        log.everything();
        stats.recomputed = true;
        return stats;
    }
    let cell_size_m = grid.cell_size_m;
    // The cells whose right-hand side may have risen start the raise wave; those whose
    // right-hand side may have fallen are re-seeded ([`Neighbourhoods`]).
    let falling = &starts.falling;

    // Raise wave: clear every cell that lost its support, and check the cells it supported.
    let raise_limit = (cell_count as f64 * MAX_RAISED_FRACTION) as usize;
    let mut raised: Vec<usize> = Vec::new();
    let mut pending: Vec<usize> = starts.rising.clone();
    while let Some(c) = pending.pop() {
        let value = values[c];
        if c == goal || value == f64::INFINITY {
            continue;
        }
        let w = weight_of(c);
        if w > 0.0 && best_through(grid, c, value, value, values, &weight_of) <= value {
            continue;
        }
        values[c] = f64::INFINITY;
        log.wrote(c);
        raised.push(c);
        if raised.len() > raise_limit {
            *values = cost_to_go(grid, goal, weight);
            log.everything();
            stats.raised = raised.len();
            stats.recomputed = true;
            return stats;
        }
        // An impassable cell supports nothing (the checks above never count it), and the
        // cells it supported before are its neighbours, checked as affected cells. A passable
        // one may have supported a neighbour `p` iff `v(c) + step(c) ≤ v(p)`.
        if w > 0.0 {
            let (orth, diag) = step_costs(cell_size_m, w);
            let (orthogonal, diagonals) = around(grid, c);
            let corners = diagonals.map(|(p, _, _)| p);
            for (cells, step) in [(orthogonal, orth), (corners, diag)] {
                for p in cells {
                    if p != OUTSIDE && values[p] != f64::INFINITY && value + step <= values[p] {
                        pending.push(p);
                    }
                }
            }
        }
    }
    stats.raised = raised.len();

    // Re-seed from the valid neighbours, take the decreases at the changed cells (all read
    // before any is written, so the seeds are the boundary's, not a sweep's), ...
    let mut seeds: Vec<(f64, usize)> = Vec::new();
    for &c in falling.iter().chain(&raised) {
        if c == goal || weight_of(c) <= 0.0 {
            continue;
        }
        let best = best_through(grid, c, values[c], f64::NEG_INFINITY, values, &weight_of);
        if best < values[c] {
            seeds.push((best, c));
        }
    }
    for &(best, c) in &seeds {
        values[c] = values[c].min(best);
        log.wrote(c);
    }
    // ... and propagate them (lower wave) in order of value, as the search relaxes.
    seeds.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let mut queue = BucketQueue::new(cell_size_m, weight_range);
    let mut next_seed = 0;
    loop {
        if queue.is_empty() {
            match seeds.get(next_seed) {
                Some(&(value, _)) => queue.skip_to(value),
                None => break,
            }
        }
        while let Some(&(value, c)) = seeds.get(next_seed).filter(|s| queue.is_due(s.0)) {
            queue.push(value, c);
            next_seed += 1;
        }
        while let Some((value, c)) = queue.pop_current() {
            if value > values[c] {
                continue; // outdated: lowered again since
            }
            stats.expanded += 1;
            let (orth, diag) = step_costs(cell_size_m, weight_of(c));
            let (orthogonal, diagonals) = around(grid, c);
            // the orthogonal neighbours' passability, which the diagonals' side cells share
            let open = orthogonal.map(|p| p != OUTSIDE && weight_of(p) > 0.0);
            for (p, is_open) in orthogonal.into_iter().zip(open) {
                let candidate = value + orth;
                if is_open && candidate < values[p] {
                    values[p] = candidate;
                    log.wrote(p);
                    queue.push(candidate, p);
                }
            }
            // corners in `around`'s order: NE (E, N), NW (W, N), SE (E, S), SW (W, S)
            let sides_open = [
                open[0] && open[2],
                open[1] && open[2],
                open[0] && open[3],
                open[1] && open[3],
            ];
            for ((p, _, _), sides_open) in diagonals.into_iter().zip(sides_open) {
                let candidate = value + diag;
                if sides_open && candidate < values[p] && weight_of(p) > 0.0 {
                    values[p] = candidate;
                    log.wrote(p);
                    queue.push(candidate, p);
                }
            }
        }
        queue.advance();
    }
    stats
}

/// A circular bucket queue over values (Dial's, as [`cost_to_go`] uses): buckets one cheapest
/// step wide, as many as the dearest step spans, so everything relaxed from the current bucket
/// lands ahead of it within the ring. Within a bucket the order is arbitrary; an entry that
/// lands behind the current bucket (rounding, or a wrong `weight_range`) goes into the current
/// one. Neither costs exactness: the repair converges to the fixed point in any order.
struct BucketQueue {
    /// 1 / bucket width
    per_width: f64,
    ring: Vec<Vec<(f64, usize)>>,
    /// `ring.len() - 1`, the ring's length being a power of two
    mask: u64,
    current: u64,
    queued: usize,
}

impl BucketQueue {
    fn new(cell_size_m: f64, (least, greatest): (f64, f64)) -> Self {
        let max_step = std::f64::consts::SQRT_2 * cell_size_m * greatest.max(least);
        let width = (cell_size_m * least).max(max_step / (super::search::MAX_BUCKETS - 2) as f64);
        let width = if width.is_finite() && width > 0.0 {
            width
        } else {
            cell_size_m
        };
        let spanned = ((max_step / width).ceil() as usize).clamp(1, super::search::MAX_BUCKETS);
        let ring_len = (spanned + 2).next_power_of_two();
        Self {
            per_width: 1.0 / width,
            ring: vec![Vec::new(); ring_len],
            mask: ring_len as u64 - 1,
            current: 0,
            queued: 0,
        }
    }

    fn bucket(&self, value: f64) -> u64 {
        (value * self.per_width) as u64
    }

    fn is_empty(&self) -> bool {
        self.queued == 0
    }

    /// Whether a value belongs to the current bucket or an earlier one.
    fn is_due(&self, value: f64) -> bool {
        self.bucket(value) <= self.current
    }

    /// Moves an empty queue on to the bucket of `value`.
    fn skip_to(&mut self, value: f64) {
        self.current = self.current.max(self.bucket(value));
    }

    fn push(&mut self, value: f64, cell: usize) {
        let bucket = self.bucket(value).max(self.current);
        if let Some(b) = self.ring.get_mut((bucket & self.mask) as usize) {
            b.push((value, cell));
            self.queued += 1;
        }
    }

    /// An entry of the current bucket, if any is left.
    fn pop_current(&mut self) -> Option<(f64, usize)> {
        let entry = self
            .ring
            .get_mut((self.current & self.mask) as usize)?
            .pop()?;
        self.queued -= 1;
        Some(entry)
    }

    fn advance(&mut self) {
        self.current += 1;
    }
}

/// A weight ordered as passing costs it: an impassable cell (`0.0`) above every weight.
fn ordered(weight: f64) -> f64 {
    if weight > 0.0 { weight } else { f64::INFINITY }
}

/// The given cells and their up to 8 neighbours inside the grid, each once, in the order met.
fn around_each(grid: SearchGrid, cells: impl Iterator<Item = usize>, hint: usize) -> Vec<usize> {
    let mut seen = vec![0u64; grid.cell_count().div_ceil(64)];
    let mut out = Vec::with_capacity(hint * 9);
    for c in cells {
        for cell in std::iter::once(c).chain(neighbours(grid, c)) {
            let (word, bit) = (cell / 64, 1u64 << (cell % 64));
            if seen[word] & bit == 0 {
                seen[word] |= bit;
                out.push(cell);
            }
        }
    }
    out
}

/// The up to 8 cells around `c` inside the grid.
fn neighbours(grid: SearchGrid, c: usize) -> impl Iterator<Item = usize> {
    let (orthogonal, diagonals) = around(grid, c);
    orthogonal
        .into_iter()
        .chain(diagonals.map(|(n, _, _)| n))
        .filter(|&n| n != OUTSIDE)
}

/// No cell: a neighbour outside the grid.
const OUTSIDE: usize = usize::MAX;

/// The cells around `c`: the orthogonal ones (east, west, north, south) and the diagonal ones
/// with the two side cells a move to them passes between; [`OUTSIDE`] beyond the grid.
#[inline]
fn around(grid: SearchGrid, c: usize) -> ([usize; 4], [(usize, usize, usize); 4]) {
    let (w, h) = (grid.width, grid.height);
    let (x, y) = (c % w, c / w);
    if x > 0 && x + 1 < w && y > 0 && y + 1 < h {
        // an interior cell (nearly all of them): every neighbour exists, no checks
        return (
            [c + 1, c - 1, c + w, c - w],
            [
                (c + w + 1, c + 1, c + w),
                (c + w - 1, c - 1, c + w),
                (c + 1 - w, c + 1, c - w),
                (c - w - 1, c - 1, c - w),
            ],
        );
    }
    let east = if x + 1 < w { c + 1 } else { OUTSIDE };
    let west = if x > 0 { c - 1 } else { OUTSIDE };
    let north = if y + 1 < h { c + w } else { OUTSIDE };
    let south = if y > 0 { c - w } else { OUTSIDE };
    let corner = |a: usize, b: usize, n: usize| {
        if a == OUTSIDE || b == OUTSIDE {
            (OUTSIDE, a, b)
        } else {
            (n, a, b)
        }
    };
    (
        [east, west, north, south],
        [
            corner(east, north, c + w + 1),
            corner(west, north, (c + w).wrapping_sub(1)),
            corner(east, south, (c + 1).wrapping_sub(w)),
            corner(west, south, c.wrapping_sub(w + 1)),
        ],
    )
}

/// The least `v(n) + step(n)` over the search's moves out of the passable cell `c` (no corner
/// cutting), counting only neighbours below `bound` (a neighbour at or above it cannot give
/// less than `bound`): `bound` or more when none does. `weight_of` is 0 for an impassable cell.
/// It may stop early with any value `≤ enough` once one move gives that (the raise wave only
/// asks whether some move supports the cell); `enough = -∞` looks at every move.
#[inline]
fn best_through<F>(
    grid: SearchGrid,
    c: usize,
    bound: f64,
    enough: f64,
    values: &[f64],
    weight_of: &F,
) -> f64
where
    F: Fn(usize) -> f64,
{
    let cell_size_m = grid.cell_size_m;
    let mut best = f64::INFINITY;
    let (orthogonal, diagonals) = around(grid, c);
    // the orthogonal neighbours' passability, which the diagonals' side cells share (each
    // weight read once)
    let mut open = [false; 4];
    for (n, is_open) in orthogonal.into_iter().zip(&mut open) {
        if n != OUTSIDE {
            let w = weight_of(n);
            *is_open = w > 0.0;
            if *is_open && values[n] < bound {
                best = best.min(values[n] + step_costs(cell_size_m, w).0);
            }
        }
    }
    if best <= enough {
        return best;
    }
    // corners in `around`'s order: NE (E, N), NW (W, N), SE (E, S), SW (W, S); a corner whose
    // two side cells are open lies inside the grid
    let sides_open = [
        open[0] && open[2],
        open[1] && open[2],
        open[0] && open[3],
        open[1] && open[3],
    ];
    for ((n, _, _), sides_open) in diagonals.into_iter().zip(sides_open) {
        if sides_open && values[n] < bound {
            let w = weight_of(n);
            if w > 0.0 {
                best = best.min(values[n] + step_costs(cell_size_m, w).1);
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::costmap::{FREE, INSCRIBED, LETHAL, NO_INFORMATION};
    use crate::planner::PlannerConfig;
    use crate::planner::field::CostWeights;
    use proptest::prelude::*;

    /// A grid of Nav2 costs and the weights the planner gives them.
    #[derive(Debug, Clone)]
    struct Case {
        grid: SearchGrid,
        cells: Vec<u8>,
        /// the cells before the last [`Case::set`] (the weights a repair starts from)
        before_set: Vec<u8>,
        weights: CostWeights,
    }

    impl Case {
        fn new(width: usize, height: usize, cells: Vec<u8>, config: &PlannerConfig) -> Self {
            let grid = SearchGrid {
                width,
                height,
                cell_size_m: 0.05,
            };
            Self {
                grid,
                before_set: cells.clone(),
                cells,
                weights: CostWeights::new(config, grid.cell_size_m),
            }
        }

        /// From rows written top row first: `.` free, `#` lethal, `i` inscribed, `?` unknown,
        /// digits 1–9 the inflated cost `digit × 28`.
        fn from_rows(rows: &[&str]) -> Self {
            let (width, height) = (rows[0].len(), rows.len());
            let mut cells = vec![FREE; width * height];
            for (row, text) in rows.iter().enumerate() {
                for (x, ch) in text.chars().enumerate() {
                    cells[(height - 1 - row) * width + x] = cost_of(ch);
                }
            }
            Self::new(width, height, cells, &PlannerConfig::default())
        }

        fn weight(&self) -> impl Fn(usize) -> Option<f64> + '_ {
            |i| self.cells.get(i).and_then(|&c| self.weights.of_cost(c))
        }

        fn weight_before_set(&self) -> impl Fn(usize) -> Option<f64> + '_ {
            |i| {
                self.before_set
                    .get(i)
                    .and_then(|&c| self.weights.of_cost(c))
            }
        }

        fn range(&self) -> (f64, f64) {
            (self.weights.min_weight(), self.weights.max_weight())
        }

        fn full(&self, goal: usize) -> Vec<f64> {
            cost_to_go(self.grid, goal, self.weight())
        }

        fn index(&self, x: usize, y: usize) -> usize {
            y * self.grid.width + x
        }

        /// Sets cells and returns those whose weight changed.
        fn set(&mut self, cells: &[(usize, usize)], cost: u8) -> Vec<usize> {
            let before = self.clone();
            self.before_set = self.cells.clone();
            for &(x, y) in cells {
                let i = self.index(x, y);
                self.cells[i] = cost;
            }
            self.changed_since(&before)
        }

        fn changed_since(&self, before: &Case) -> Vec<usize> {
            (0..self.cells.len())
                .filter(|&i| before.weight()(i) != self.weight()(i))
                .collect()
        }

        /// Repairs `values` for the current cells and checks it against a full search.
        fn repair_and_check(
            &self,
            goal: usize,
            values: &mut Vec<f64>,
            changed: &[usize],
        ) -> RepairStats {
            let stats = repair_cost_to_go(
                self.grid,
                goal,
                values,
                changed,
                self.weight_before_set(),
                self.weight(),
                self.range(),
            );
            assert_same(values, &self.full(goal));
            stats
        }
    }

    fn cost_of(ch: char) -> u8 {
        match ch {
            '#' => LETHAL,
            'i' => INSCRIBED,
            '?' => NO_INFORMATION,
            d @ '1'..='9' => (d as u8 - b'0') * 28,
            _ => FREE,
        }
    }

    /// Bitwise equality on every cell (infinities included), naming the first difference.
    fn first_difference(repaired: &[f64], full: &[f64]) -> Option<String> {
        if repaired.len() != full.len() {
            return Some(format!("{} vs {} cells", repaired.len(), full.len()));
        }
        let (i, (a, b)) = repaired
            .iter()
            .zip(full)
            .enumerate()
            .find(|(_, (a, b))| a.to_bits() != b.to_bits())?;
        Some(format!("cell {i}: repaired {a:?}, full {b:?}"))
    }

    fn assert_same(repaired: &[f64], full: &[f64]) {
        if let Some(d) = first_difference(repaired, full) {
            panic!("{d}");
        }
    }

    #[test]
    fn a_wall_across_the_corridor_raises_the_far_side_and_reopening_restores_it() {
        let mut case = Case::from_rows(&["##########", "G.........", "##########"]);
        let goal = case.index(0, 1);
        let original = case.full(goal);
        let mut values = original.clone();
        let changed = case.set(&[(4, 1)], LETHAL);
        let stats = case.repair_and_check(goal, &mut values, &changed);
        assert!(values[case.index(9, 1)].is_infinite());
        assert_eq!(values[case.index(3, 1)], original[case.index(3, 1)]);
        // (4,1) itself and the 5 cells beyond it
        assert_eq!(stats.raised, 6);
        assert!(!stats.recomputed);
        let changed = case.set(&[(4, 1)], FREE);
        let stats = case.repair_and_check(goal, &mut values, &changed);
        assert_same(&values, &original);
        assert_eq!((stats.raised, stats.expanded), (0, 6));
    }

    #[test]
    fn a_cleared_obstacle_lowers_the_values_behind_it() {
        let mut case = Case::from_rows(&["......", ".####.", "G#..#.", ".####.", "......"]);
        let goal = case.index(0, 2);
        let mut values = case.full(goal);
        assert!(values[case.index(2, 2)].is_infinite(), "the box is closed");
        let before = values[case.index(5, 2)];
        let changed = case.set(&[(1, 2)], FREE);
        let stats = case.repair_and_check(goal, &mut values, &changed);
        assert!(values[case.index(2, 2)].is_finite());
        assert!(values[case.index(5, 2)] == before, "still round the box");
        assert_eq!(stats.raised, 0);
        // a weight that falls lowers the cells whose path enters it
        let changed = case.set(&[(0, 3)], FREE);
        assert!(changed.is_empty(), "it was free already");
        let mut heavy = Case::from_rows(&[".....", "G9999", "....."]);
        let goal = heavy.index(0, 1);
        let mut values = heavy.full(goal);
        let changed = heavy.set(&[(1, 1), (2, 1), (3, 1)], FREE);
        let stats = heavy.repair_and_check(goal, &mut values, &changed);
        assert!(stats.expanded > 0 && stats.raised == 0);
    }

    #[test]
    fn a_side_cell_closing_forbids_the_diagonal_past_it() {
        // G .      the goal bottom-left; (1,1) reaches it by the diagonal, past (1,0) and (0,1)
        // . .
        let mut case = Case::from_rows(&["..", "G."]);
        let goal = case.index(0, 0);
        let mut values = case.full(goal);
        assert_eq!(values[case.index(1, 1)], std::f64::consts::SQRT_2 * 0.05);
        // only the side cell (1,0) closes: (1,1) must go round by (0,1), two straight steps
        let changed = case.set(&[(1, 0)], LETHAL);
        assert_eq!(changed, vec![case.index(1, 0)]);
        case.repair_and_check(goal, &mut values, &changed);
        assert_eq!(values[case.index(1, 1)], 0.05 + 0.05);
        // and reopening it allows the diagonal again
        let changed = case.set(&[(1, 0)], FREE);
        case.repair_and_check(goal, &mut values, &changed);
        assert_eq!(values[case.index(1, 1)], std::f64::consts::SQRT_2 * 0.05);
    }

    #[test]
    fn a_blocked_goal_empties_the_field_and_reopening_refills_it() {
        let mut case = Case::from_rows(&["....", ".G..", "...."]);
        let goal = case.index(1, 1);
        let original = case.full(goal);
        let mut values = original.clone();
        let changed = case.set(&[(1, 1)], INSCRIBED);
        case.repair_and_check(goal, &mut values, &changed);
        assert!(values.iter().all(|v| v.is_infinite()));
        let changed = case.set(&[(1, 1)], FREE);
        let stats = case.repair_and_check(goal, &mut values, &changed);
        assert!(
            stats.recomputed,
            "an empty field has nothing to repair from"
        );
        assert_same(&values, &original);
    }

    #[test]
    fn changes_at_the_border_and_odd_change_lists() {
        let mut case = Case::from_rows(&["G....", ".....", "....."]);
        let goal = case.index(0, 2);
        let mut values = case.full(goal);
        let corners = [(4, 0), (4, 2), (0, 0)];
        let changed = case.set(&corners, LETHAL);
        case.repair_and_check(goal, &mut values, &changed);
        // repeats, cells whose weight did not change and cells outside the grid are harmless
        let changed = case.set(&[(4, 0)], FREE);
        let noisy: Vec<usize> = changed
            .iter()
            .copied()
            .chain(changed.iter().copied())
            .chain([1, 2, 3, 10_000])
            .collect();
        case.repair_and_check(goal, &mut values, &noisy);
    }

    #[test]
    fn a_field_of_the_wrong_length_is_recomputed() {
        let case = Case::from_rows(&["G..", "..."]);
        let mut values = vec![0.0; 2];
        let stats = case.repair_and_check(0, &mut values, &[]);
        assert!(stats.recomputed);
    }

    #[test]
    fn a_raise_over_most_of_the_grid_falls_back_to_the_search() {
        // the goal in a corner, then a wall right beside it cuts off almost every cell
        let rows: Vec<String> = (0..20).map(|_| ".".repeat(20)).collect();
        let rows: Vec<&str> = rows.iter().map(String::as_str).collect();
        let mut case = Case::from_rows(&rows);
        let goal = case.index(0, 0);
        let mut values = case.full(goal);
        let wall: Vec<(usize, usize)> = (0..20).map(|y| (2, y)).collect();
        let changed = case.set(&wall, LETHAL);
        let stats = case.repair_and_check(goal, &mut values, &changed);
        assert!(stats.recomputed, "{stats:?}");
        // a small raise does not
        let mut values = case.full(goal);
        let changed = case.set(&[(0, 5)], LETHAL);
        let stats = case.repair_and_check(goal, &mut values, &changed);
        assert!(!stats.recomputed && stats.raised > 0, "{stats:?}");
    }

    /// A random Nav2 cost: mostly free, some inflated, some inscribed, lethal or unknown.
    fn cost() -> impl Strategy<Value = u8> {
        prop_oneof![
            6 => Just(FREE),
            3 => 1u8..=252,
            1 => Just(INSCRIBED),
            2 => Just(LETHAL),
            1 => Just(NO_INFORMATION),
        ]
    }

    /// One costmap change.
    #[derive(Debug, Clone)]
    enum Change {
        /// a window set to one cost (raise or lower, depending on what was there)
        Fill {
            x: usize,
            y: usize,
            w: usize,
            h: usize,
            cost: u8,
        },
        /// a window of random costs (mixed)
        Mixed {
            x: usize,
            y: usize,
            w: usize,
            costs: Vec<u8>,
        },
        /// the goal cell blocked (`true`) or freed
        Goal(bool),
        /// a full row or column wall (closes regions off) or its removal
        Wall { column: bool, at: usize, cost: u8 },
        /// a window against the grid's edge (which edge by `side`)
        Border {
            side: u8,
            along: usize,
            depth: usize,
            cost: u8,
        },
    }

    fn change() -> impl Strategy<Value = Change> {
        let n = 0usize..40;
        prop_oneof![
            4 => (n.clone(), n.clone(), 1usize..6, 1usize..6, cost())
                .prop_map(|(x, y, w, h, cost)| Change::Fill { x, y, w, h, cost }),
            3 => (n.clone(), n.clone(), 1usize..6, proptest::collection::vec(cost(), 1..30))
                .prop_map(|(x, y, w, costs)| Change::Mixed { x, y, w, costs }),
            1 => any::<bool>().prop_map(Change::Goal),
            2 => (any::<bool>(), n.clone(), prop_oneof![Just(LETHAL), Just(FREE), cost()])
                .prop_map(|(column, at, cost)| Change::Wall { column, at, cost }),
            2 => (0u8..4, n, 1usize..3, cost())
                .prop_map(|(side, along, depth, cost)| Change::Border { side, along, depth, cost }),
        ]
    }

    impl Case {
        /// Applies a change; returns the cells it wrote (a superset of those whose weight
        /// changed).
        fn apply(&mut self, change: &Change, goal: usize) -> Vec<usize> {
            let (width, height) = (self.grid.width, self.grid.height);
            let mut written = Vec::new();
            let mut put = |case: &mut Case, x: usize, y: usize, cost: u8| {
                if x < width && y < height {
                    let i = case.index(x, y);
                    case.cells[i] = cost;
                    written.push(i);
                }
            };
            match *change {
                Change::Fill { x, y, w, h, cost } => {
                    let (x, y) = (x % width, y % height);
                    for yy in y..y + h {
                        for xx in x..x + w {
                            put(self, xx, yy, cost);
                        }
                    }
                }
                Change::Mixed { x, y, w, ref costs } => {
                    let (x, y) = (x % width, y % height);
                    for (k, &cost) in costs.iter().enumerate() {
                        put(self, x + k % w, y + k / w, cost);
                    }
                }
                Change::Goal(blocked) => {
                    let cost = if blocked { LETHAL } else { FREE };
                    put(self, goal % width, goal / width, cost);
                }
                Change::Wall { column, at, cost } => {
                    if column {
                        for y in 0..height {
                            put(self, at % width, y, cost);
                        }
                    } else {
                        for x in 0..width {
                            put(self, x, at % height, cost);
                        }
                    }
                }
                Change::Border {
                    side,
                    along,
                    depth,
                    cost,
                } => {
                    for d in 0..depth {
                        for k in 0..3 {
                            let (x, y) = match side {
                                0 => (d, along + k),
                                1 => (width.saturating_sub(1 + d), along + k),
                                2 => (along + k, d),
                                _ => (along + k, height.saturating_sub(1 + d)),
                            };
                            put(self, x % width, y % height, cost);
                        }
                    }
                }
            }
            written
        }
    }

    fn scenario() -> impl Strategy<Value = (Case, usize, Vec<Change>, bool, u8)> {
        (1usize..24, 1usize..24, 0.0f64..5.0, any::<bool>()).prop_flat_map(
            |(w, h, w_cost, unknown_passable)| {
                let config = PlannerConfig {
                    w_cost,
                    unknown_factor: unknown_passable.then_some(2.5),
                    ..PlannerConfig::default()
                };
                (
                    proptest::collection::vec(cost(), w * h)
                        .prop_map(move |cells| Case::new(w, h, cells, &config)),
                    0..w * h,
                    proptest::collection::vec(change(), 1..8),
                    any::<bool>(),
                    0u8..4,
                )
            },
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        /// After every change of a random sequence (raise, lower, mixed, goal blocked and
        /// freed, walls closing regions off and opening them, changes at the border), the
        /// field repaired from the previous repaired field equals the full search on the new
        /// costs, bit for bit on every cell. `exact_lists` tells the repair only the cells whose
        /// weight changed; otherwise every cell the change wrote (a superset). One case in two
        /// gives the queue a wrong weight range (too narrow, too wide, inverted), which may
        /// only cost speed.
        #[test]
        fn repaired_field_equals_the_full_search(
            (mut case, goal, changes, exact_lists, range) in scenario()
        ) {
            let range = match range {
                0 | 1 => case.range(),
                2 => (1.0, 1.0),
                _ => (50.0, 0.01),
            };
            let mut values = case.full(goal);
            for (step, change) in changes.iter().enumerate() {
                let before = case.clone();
                let written = case.apply(change, goal);
                let changed = if exact_lists { case.changed_since(&before) } else { written };
                repair_cost_to_go(
                    case.grid,
                    goal,
                    &mut values,
                    &changed,
                    before.weight(),
                    case.weight(),
                    range,
                );
                let full = case.full(goal);
                let difference = first_difference(&values, &full);
                prop_assert!(difference.is_none(), "step {} ({:?}): {:?}", step, change, difference);
            }
        }
    }
}
