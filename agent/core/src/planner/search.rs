//! The cost-to-go search: Dijkstra from a goal cell over an 8-connected grid, generic over the
//! cost of entering a cell (STYLE 5), so the costmap planner and the plain octile benchmark grid
//! run the same code.
//!
//! **Model.** Moving from a cell to one of its 8 neighbours costs
//! `length_m × weight(neighbour)`: `length_m` is the cell size (orthogonal move) or
//! `√2 ×` the cell size (diagonal move) and `weight` is the cost per metre of *entering* the
//! neighbour. A cell whose weight is `None` is impassable: it is never entered, never left, and
//! its value is `f64::INFINITY`. A diagonal move is allowed only when both cells beside it (the
//! two orthogonal neighbours it passes between) are passable: no corner cutting.
//!
//! **Queue.** Values are `f64` metres-equivalent. The queue is a circular bucket queue (Dial's
//! algorithm generalised to real costs) with bucket width `Δ` = the cheapest orthogonal step:
//! anything relaxed from a value in bucket `k` lands in bucket `k + 1` or later, so the cells
//! of one bucket can be settled in any order and the result is the exact Dijkstra field. A
//! cell improved after it was expanded (possible only through rounding, or when the weight
//! ratio is so large that `Δ` had to be widened, see [`MAX_BUCKETS`]) is simply expanded again,
//! which keeps the result exact. Ties are not broken in any particular order.

/// The largest number of buckets the queue uses. With `max/min` weight ratios above about
/// `MAX_BUCKETS / √2` the bucket width grows beyond the cheapest step, and the search becomes
/// label-correcting within a bucket: still exact, a little slower.
pub const MAX_BUCKETS: usize = 4096;

/// The shape of a grid to search: cells are row-major, `index = y · width + x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchGrid {
    pub width: usize,
    pub height: usize,
    /// edge length of one square cell, metres (1.0 for unit-cost benchmark grids)
    pub cell_size_m: f64,
}

impl SearchGrid {
    pub fn cell_count(&self) -> usize {
        self.width * self.height
    }

    /// The row-major index of `(x, y)`, or `None` outside the grid.
    pub fn index(&self, x: usize, y: usize) -> Option<usize> {
        (x < self.width && y < self.height).then_some(y * self.width + x)
    }

    /// The 8 moves out of `index` that the search allows, as `(neighbour, length_m)`, given
    /// which cells are passable. Empty if `index` is outside the grid or impassable.
    /// The same rule the search uses (no corner cutting), for callers that walk the field.
    pub fn moves<P>(&self, index: usize, is_passable: P) -> impl Iterator<Item = (usize, f64)>
    where
        P: Fn(usize) -> bool,
    {
        let mut out = [(0usize, 0.0f64); 8];
        let mut count = 0;
        if index < self.cell_count() && is_passable(index) {
            let (x, y) = (index % self.width, index / self.width);
            let step_m = self.cell_size_m;
            let diag_m = std::f64::consts::SQRT_2 * step_m;
            let open = |dx: isize, dy: isize| -> Option<usize> {
                let nx = x.checked_add_signed(dx)?;
                let ny = y.checked_add_signed(dy)?;
                let n = self.index(nx, ny)?;
                is_passable(n).then_some(n)
            };
            let east = open(1, 0);
            let west = open(-1, 0);
            let north = open(0, 1);
            let south = open(0, -1);
            for n in [east, west, north, south].into_iter().flatten() {
                out[count] = (n, step_m);
                count += 1;
            }
            let diagonals = [
                (east.is_some() && north.is_some(), 1, 1),
                (west.is_some() && north.is_some(), -1, 1),
                (east.is_some() && south.is_some(), 1, -1),
                (west.is_some() && south.is_some(), -1, -1),
            ];
            for (sides_open, dx, dy) in diagonals {
                if let Some(n) = open(dx, dy).filter(|_| sides_open) {
                    out[count] = (n, diag_m);
                    count += 1;
                }
            }
        }
        out.into_iter().take(count)
    }
}

/// The costs of an orthogonal and of a diagonal step into a cell of weight `weight`, for cells
/// of `cell_size_m`. The one place these products are formed: the search and the incremental
/// repair ([`super::repair`]) add exactly these numbers to a neighbour's value, so their fields
/// agree to the bit.
#[inline]
pub(crate) fn step_costs(cell_size_m: f64, weight: f64) -> (f64, f64) {
    (
        cell_size_m * weight,
        std::f64::consts::SQRT_2 * cell_size_m * weight,
    )
}

/// A weight as the search reads it: `None` (impassable) unless finite and `> 0`.
#[inline]
pub(crate) fn usable(weight: Option<f64>) -> Option<f64> {
    weight.filter(|w| w.is_finite() && *w > 0.0)
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    index: usize,
    value: f64,
}

/// The cost-to-go field of one goal cell: for every cell, the least cost of a move sequence
/// from that cell to `goal`, `f64::INFINITY` where no sequence exists.
///
/// `weight(i)` is the cost per metre of entering cell `i`, `None` if `i` is impassable; see the
/// [module docs](self) for the move model.
///
/// Preconditions: every `Some(w)` is finite and `> 0` (a weight that is not is treated as
/// impassable), `grid.cell_size_m` is finite and `> 0` (otherwise every value is infinite),
/// and `weight` is a pure function of the index (it is called several times per cell).
/// An impassable or out-of-grid `goal` gives an all-infinite field.
///
/// Cost: `O(cells)` time for bounded weight ratios; `8 · cells` bytes for the result and as
/// much again, temporarily, for the weights.
///
/// ```
/// use wheelchair_core::planner::search::{SearchGrid, cost_to_go};
///
/// // 3 × 2 cells of 0.5 m, the middle bottom cell blocked, the goal bottom-left:
/// //   . . .
/// //   G # .
/// let grid = SearchGrid { width: 3, height: 2, cell_size_m: 0.5 };
/// let blocked = grid.index(1, 0);
/// let field = cost_to_go(grid, 0, |i| (Some(i) != blocked).then_some(1.0));
///
/// assert_eq!(field[0], 0.0);
/// assert_eq!(field[3], 0.5); // straight up-down
/// // (1,1) → (0,0) would cut the corner of the blocked cell: go (1,1) → (0,1) → (0,0)
/// assert_eq!(field[4], 1.0);
/// // (2,0) → (2,1) → (1,1) → (0,1) → (0,0); the diagonal (2,0) → (1,1) also cuts that corner
/// assert_eq!(field[2], 2.0);
/// assert!(field[1].is_infinite()); // the blocked cell itself
/// ```
pub fn cost_to_go<W>(grid: SearchGrid, goal: usize, weight: W) -> Vec<f64>
where
    W: Fn(usize) -> Option<f64>,
{
    let cell_count = grid.cell_count();
    let mut values = vec![f64::INFINITY; cell_count];
    let weight = |i: usize| usable(weight(i));
    if !(grid.cell_size_m.is_finite() && grid.cell_size_m > 0.0) || goal >= cell_count {
        return values;
    }
    if weight(goal).is_none() {
        return values;
    }

    // Bucket width and ring size from the weight range.
    // One pass over the cells: the weight range, and the weights in a dense array (0 for an
    // impassable cell) so the search reads one number per neighbour.
    let (mut weight_min, mut weight_max) = (f64::INFINITY, 0.0f64);
    let dense: Vec<f64> = (0..cell_count)
        .map(|i| match weight(i) {
            Some(w) => {
                weight_min = weight_min.min(w);
                weight_max = weight_max.max(w);
                w
            }
            None => 0.0,
        })
        .collect();
    let max_step = std::f64::consts::SQRT_2 * grid.cell_size_m * weight_max;
    let bucket_width = (grid.cell_size_m * weight_min).max(max_step / (MAX_BUCKETS - 2) as f64);
    let ring_len = (max_step / bucket_width).ceil() as usize + 2;
    let mut ring: Vec<Vec<Entry>> = vec![Vec::new(); ring_len];
    let bucket_of = |value: f64| (value / bucket_width) as u64;

    let (width, height) = (grid.width, grid.height);
    let is_passable = |i: usize| dense.get(i).is_some_and(|&w| w > 0.0);
    values[goal] = 0.0;
    ring[0].push(Entry {
        index: goal,
        value: 0.0,
    });
    let mut queued = 1usize;
    let mut current: u64 = 0;

    while queued > 0 {
        let slot = (current % ring_len as u64) as usize;
        while let Some(entry) = ring.get_mut(slot).and_then(Vec::pop) {
            queued -= 1;
            let n = entry.index;
            if entry.value > values[n] {
                continue; // stale: improved since it was queued
            }
            let w = dense.get(n).copied().unwrap_or(0.0);
            if w <= 0.0 {
                continue;
            }
            let (orth_step, diag_step) = step_costs(grid.cell_size_m, w);
            let (orth, diag) = (entry.value + orth_step, entry.value + diag_step);
            let (x, y) = (n % width, n / width);

            let east = (x + 1 < width).then(|| n + 1).filter(|&c| is_passable(c));
            let west = (x > 0).then(|| n - 1).filter(|&c| is_passable(c));
            let north = (y + 1 < height)
                .then(|| n + width)
                .filter(|&c| is_passable(c));
            let south = (y > 0).then(|| n - width).filter(|&c| is_passable(c));
            let mut relax = |c: usize, value: f64| {
                if value < values[c] {
                    values[c] = value;
                    let bucket = bucket_of(value).max(current);
                    let slot = (bucket % ring_len as u64) as usize;
                    if let Some(b) = ring.get_mut(slot) {
                        b.push(Entry { index: c, value });
                        queued += 1;
                    }
                }
            };
            for c in [east, west, north, south].into_iter().flatten() {
                relax(c, orth);
            }
            // A diagonal neighbour shares its two side cells with `n`'s orthogonal neighbours.
            let diagonals = [
                (east.is_some() && north.is_some(), n + width + 1),
                (
                    west.is_some() && north.is_some(),
                    (n + width).wrapping_sub(1),
                ),
                (
                    east.is_some() && south.is_some(),
                    (n + 1).wrapping_sub(width),
                ),
                (west.is_some() && south.is_some(), n.wrapping_sub(width + 1)),
            ];
            for (sides_open, c) in diagonals {
                if sides_open && is_passable(c) {
                    relax(c, diag);
                }
            }
        }
        current += 1;
    }
    values
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::SQRT_2;

    fn open_grid(width: usize, height: usize) -> SearchGrid {
        SearchGrid {
            width,
            height,
            cell_size_m: 1.0,
        }
    }

    #[test]
    fn open_grid_gives_octile_distances() {
        let grid = open_grid(5, 4);
        let field = cost_to_go(grid, 0, |_| Some(1.0));
        for y in 0..4 {
            for x in 0..5 {
                // octile distance: max(dx,dy) − min(dx,dy) straight + min(dx,dy) diagonal
                let (lo, hi) = (x.min(y) as f64, x.max(y) as f64);
                let expected = (hi - lo) + SQRT_2 * lo;
                let got = field[y * 5 + x];
                assert!(
                    (got - expected).abs() < 1e-12,
                    "({x},{y}): {got} vs {expected}"
                );
            }
        }
    }

    #[test]
    fn weights_scale_the_cost_of_entering_a_cell() {
        // 3×1, cell 0.1 m, goal at x = 0, cell 1 weighs 2, cell 2 weighs 3.
        // value(1) = 0.1 × w(0) = 0.1; value(2) = value(1) + 0.1 × w(1) = 0.1 + 0.2 = 0.3
        let grid = SearchGrid {
            width: 3,
            height: 1,
            cell_size_m: 0.1,
        };
        let w = [1.0, 2.0, 3.0];
        let field = cost_to_go(grid, 0, |i| w.get(i).copied());
        assert!((field[1] - 0.1).abs() < 1e-12);
        assert!((field[2] - 0.3).abs() < 1e-12);
    }

    #[test]
    fn impassable_goal_and_bad_weights_give_infinite_fields() {
        let grid = open_grid(3, 3);
        assert!(
            cost_to_go(grid, 4, |_| None)
                .iter()
                .all(|v| v.is_infinite())
        );
        assert!(
            cost_to_go(grid, 99, |_| Some(1.0))
                .iter()
                .all(|v| v.is_infinite())
        );
        let nan_middle = cost_to_go(grid, 0, |i| Some(if i == 4 { f64::NAN } else { 1.0 }));
        assert!(nan_middle[4].is_infinite());
        // The middle (1,1) is blocked, so every diagonal touches it: (2,2) goes round the
        // edge in 4 unit steps, (2,2)→(2,1)→(2,0)→(1,0)→(0,0).
        assert!((nan_middle[8] - 4.0).abs() < 1e-12, "{}", nan_middle[8]);
    }

    #[test]
    fn huge_weight_ratio_still_exact() {
        // ratio 1e6 forces wide buckets (label-correcting); compare with hand arithmetic.
        let grid = open_grid(4, 1);
        let w = [1.0, 1e6, 1e-3 + 1.0, 1.0];
        let field = cost_to_go(grid, 0, |i| w.get(i).copied());
        assert!((field[1] - 1.0).abs() < 1e-9);
        assert!((field[2] - (1.0 + 1e6)).abs() < 1e-6);
        assert!((field[3] - (1.0 + 1e6 + 1.001)).abs() < 1e-6);
    }

    #[test]
    fn moves_follow_the_no_corner_cutting_rule() {
        // . #
        // . .     from (0,0): east, north; diagonal (1,1) is blocked itself
        let grid = open_grid(2, 2);
        let moves: Vec<_> = grid.moves(0, |i| i != 3).collect();
        assert_eq!(moves, vec![(1, 1.0), (2, 1.0)]);
        // . .
        // . #     from (0,0): the diagonal (1,1) passes the blocked (1,0): not allowed
        let moves: Vec<_> = grid.moves(0, |i| i != 1).collect();
        assert_eq!(moves, vec![(2, 1.0)]);
        let all: Vec<_> = grid.moves(0, |_| true).collect();
        assert_eq!(all, vec![(1, 1.0), (2, 1.0), (3, SQRT_2)]);
    }
}
