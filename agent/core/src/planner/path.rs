//! Paths down a cost-to-go field: the grid descent, and its cost-aware smoothing.
//!
//! Both are generic over the same `weight` closure as [`cost_to_go`](super::search::cost_to_go)
//! and work in continuous grid coordinates (cells; the centre of cell `(x, y)` is
//! `(x + 0.5, y + 0.5)`). [`GridPath`] is the map-frame polyline that the targets are read from.

use nalgebra::Point2;

use super::search::SearchGrid;
use crate::geometry::floor_to_i64;

/// Steepest descent from `start` down `values` (a field from
/// [`cost_to_go`](super::search::cost_to_go) with the same `grid` and `weight`): each step takes
/// the allowed move (8-connected, no corner cutting) that minimises
/// `values[next] + length_m × weight(next)`, the Bellman argmin, so the step costs summed
/// along the path equal `values[start]`. Ties go to the first move in
/// [`SearchGrid::moves`] order (orthogonal before diagonal).
///
/// Stops at the goal (value 0), or once the summed step lengths reach `max_length_m`
/// (`f64::INFINITY` for the whole path). Returns the visited cells, `start` first; `None` if
/// `start` is outside the grid or unreachable. Never enters an impassable cell, and terminates:
/// every step lowers the value strictly, and the walk is also capped at one visit per cell.
pub fn descend<W>(
    grid: SearchGrid,
    values: &[f64],
    start: usize,
    weight: W,
    max_length_m: f64,
) -> Option<Vec<usize>>
where
    W: Fn(usize) -> Option<f64>,
{
    descend_toward(grid, values, start, weight, max_length_m, None)
}

/// [`descend`], with ties between moves of equal cost (to within a relative 1e-9) going to the
/// move whose next cell lies closest to the straight line from `start` to `goal` (grid
/// coordinates), when given. On an 8-connected field ties are everywhere in open space — every
/// staircase of straight and diagonal moves between two cells costs the same — and taking the
/// straight moves first would run a path to a goal at 66° straight for half its length before
/// turning diagonal: its first metres, and the look-ahead targets read from them, would point
/// 24° off. Breaking ties toward the line keeps the staircase on it, as Bresenham's line does,
/// and smoothing then straightens it.
pub fn descend_toward<W>(
    grid: SearchGrid,
    values: &[f64],
    start: usize,
    weight: W,
    max_length_m: f64,
    goal: Option<(f64, f64)>,
) -> Option<Vec<usize>>
where
    W: Fn(usize) -> Option<f64>,
{
    let value = |i: usize| values.get(i).copied().unwrap_or(f64::INFINITY);
    if !value(start).is_finite() {
        return None;
    }
    let (sx, sy) = cell_center(grid, start);
    // the line's direction and length, once: ties are broken on every step
    let line = goal.map(|(gx, gy)| {
        let (dx, dy) = (gx - sx, gy - sy);
        (dx, dy, dx.hypot(dy).max(1e-12))
    });
    let off_line = |i: usize| -> f64 {
        line.map_or(0.0, |(dx, dy, length)| {
            let (x, y) = cell_center(grid, i);
            ((dx * (y - sy) - dy * (x - sx)) / length).abs()
        })
    };
    let mut cells = vec![start];
    let mut current = start;
    let mut length_m = 0.0;
    while value(current) > 0.0 && length_m < max_length_m && cells.len() <= grid.cell_count() {
        let here = value(current);
        let mut best: Option<(usize, f64, f64)> = None;
        for (next, step_m) in grid.moves(current, |i| weight(i).is_some()) {
            let Some(w) = weight(next) else { continue };
            let through = value(next) + step_m * w;
            if value(next) >= here {
                continue;
            }
            let better = match best {
                None => true,
                Some((b, b_through, _)) => {
                    let tie = (through - b_through).abs() <= 1e-9 * b_through.abs().max(1.0);
                    if tie {
                        goal.is_some() && off_line(next) < off_line(b)
                    } else {
                        through < b_through
                    }
                }
            };
            if better {
                best = Some((next, through, step_m));
            }
        }
        // A finite, non-zero value always has a lower neighbour; a field from another grid
        // may not, and then the path ends where it is.
        let (next, _, step_m) = best?;
        cells.push(next);
        length_m += step_m;
        current = next;
    }
    Some(cells)
}

/// The cost of the straight segment `a → b` (grid coordinates): the sum over the cells it
/// crosses of `length inside the cell (m) × weight(cell)`, or `None` if it touches an
/// impassable or out-of-grid cell. A segment through a cell corner also needs both cells beside
/// the corner passable (the grid's no-corner-cutting rule).
pub fn segment_cost<W>(grid: SearchGrid, a: (f64, f64), b: (f64, f64), weight: W) -> Option<f64>
where
    W: Fn(usize) -> Option<f64>,
{
    let cell = |x: i64, y: i64| -> Option<f64> {
        let (x, y) = (usize::try_from(x).ok()?, usize::try_from(y).ok()?);
        weight(grid.index(x, y)?)
    };
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    // not `hypot`: its overflow care costs a fifth of a short segment's walk, and grid
    // coordinates are far from overflowing
    let length_m = (dx * dx + dy * dy).sqrt() * grid.cell_size_m;
    if !(length_m.is_finite() && a.0.is_finite() && a.1.is_finite()) {
        return None;
    }
    let (mut cx, mut cy) = (floor_to_i64(a.0), floor_to_i64(a.1));
    let axis = |d: f64, start: f64, c: i64| -> (i64, f64, f64) {
        if d > 0.0 {
            (1, (c as f64 + 1.0 - start) / d, 1.0 / d)
        } else if d < 0.0 {
            (-1, (start - c as f64) / -d, -1.0 / d)
        } else {
            (0, f64::INFINITY, f64::INFINITY)
        }
    };
    let (sx, mut tx, delta_x) = axis(dx, a.0, cx);
    let (sy, mut ty, delta_y) = axis(dy, a.1, cy);
    const CORNER_EPS: f64 = 1e-12;
    let mut t = 0.0;
    let mut cost = 0.0;
    let max_cells = (dx.abs() + dy.abs()).ceil() as usize + 3;
    for _ in 0..max_cells {
        let w = cell(cx, cy)?;
        let t_next = tx.min(ty).min(1.0);
        cost += (t_next - t) * length_m * w;
        if t_next >= 1.0 {
            return Some(cost);
        }
        if (tx - ty).abs() <= CORNER_EPS {
            cell(cx + sx, cy)?;
            cell(cx, cy + sy)?;
            cx += sx;
            cy += sy;
            t = tx;
            tx += delta_x;
            ty += delta_y;
        } else if tx < ty {
            cx += sx;
            t = tx;
            tx += delta_x;
        } else {
            cy += sy;
            t = ty;
            ty += delta_y;
        }
    }
    Some(cost)
}

/// How many vertices ahead [`smooth`] looks for a shortcut; bounds its cost per vertex.
pub const SMOOTHING_WINDOW: usize = 64;

/// Shortens a polyline (grid coordinates) by line of sight: from each kept vertex, jump to a
/// vertex at most [`SMOOTHING_WINDOW`] ahead whose straight segment is passable
/// ([`segment_cost`]) and costs no more than the polyline it replaces. The vertex is found by a
/// galloping search (2, 4, 8, … vertices ahead until one fails, then bisection between the last
/// that passed and the first that failed): the farthest one that passes when passing is
/// monotone along the window, as it is in open space and along a wall; about `2·log₂(window)`
/// segment tests instead of one per vertex, each as long as the shortcut. The result keeps the
/// first and last points, never crosses an impassable cell, and costs no more than the input.
/// A polyline with an impassable segment is returned unchanged.
pub fn smooth<W>(grid: SearchGrid, points: &[(f64, f64)], weight: W) -> Vec<(f64, f64)>
where
    W: Fn(usize) -> Option<f64>,
{
    let mut prefix = Vec::with_capacity(points.len());
    let mut total = 0.0;
    prefix.push(0.0);
    for pair in points.windows(2) {
        let Some(c) = segment_cost(grid, pair[0], pair[1], &weight) else {
            return points.to_vec();
        };
        total += c;
        prefix.push(total);
    }
    let Some(&first) = points.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut i = 0;
    while i + 1 < points.len() {
        let shortcut = |j: usize| {
            let replaced = prefix[j] - prefix[i];
            segment_cost(grid, points[i], points[j], &weight)
                .is_some_and(|c| c <= replaced * (1.0 + 1e-9) + 1e-12)
        };
        // `good` passes (the next vertex always does); `bad` fails, or is past the window
        let end = points.len().min(i + SMOOTHING_WINDOW + 1);
        let (mut good, mut bad) = (i + 1, end);
        let mut step = 1;
        while good + step < end {
            if shortcut(good + step) {
                good += step;
                step *= 2;
            } else {
                bad = good + step;
                break;
            }
        }
        if bad == end && good + 1 < end {
            // the gallop jumped past the window's last vertex without failing: try it
            if shortcut(end - 1) {
                good = end - 1;
            } else {
                bad = end - 1;
            }
        }
        while bad - good > 1 {
            let mid = good + (bad - good) / 2;
            if shortcut(mid) {
                good = mid;
            } else {
                bad = mid;
            }
        }
        out.push(points[good]);
        i = good;
    }
    out
}

/// The grid coordinates of a cell's centre.
pub fn cell_center(grid: SearchGrid, index: usize) -> (f64, f64) {
    let (x, y) = (index % grid.width.max(1), index / grid.width.max(1));
    (x as f64 + 0.5, y as f64 + 0.5)
}

/// A path in the map frame: a polyline from the chair to the goal.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPath {
    /// vertices, the start first and the goal last (at least one)
    pub points: Vec<Point2<f64>>,
    /// whether the polyline ends at the goal (false when it was cut at a length)
    pub reaches_goal: bool,
}

impl GridPath {
    /// Total length, metres.
    pub fn length_m(&self) -> f64 {
        self.points.windows(2).map(|p| (p[1] - p[0]).norm()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::super::search::cost_to_go;
    use super::*;

    fn grid(width: usize, height: usize) -> SearchGrid {
        SearchGrid {
            width,
            height,
            cell_size_m: 1.0,
        }
    }

    #[test]
    fn descent_reaches_the_goal_round_a_wall_and_sums_to_the_value() {
        // 5×5, wall at x = 2 for y = 0..=3, goal (4,0), start (0,0)
        //   . . . . .
        //   . . # . .
        //   . . # . .
        //   . . # . .
        //   S . # . G
        let g = grid(5, 5);
        let blocked = |i: usize| i % 5 == 2 && i / 5 <= 3;
        let w = |i: usize| (!blocked(i)).then_some(1.0);
        let values = cost_to_go(g, 4, w);
        let cells = descend(g, &values, 0, w, f64::INFINITY).expect("reachable");
        assert_eq!(cells.last(), Some(&4));
        assert!(cells.iter().all(|&c| !blocked(c)));
        let mut sum = 0.0;
        for pair in cells.windows(2) {
            let (a, b) = (cell_center(g, pair[0]), cell_center(g, pair[1]));
            sum += (a.0 - b.0).hypot(a.1 - b.1);
        }
        assert!((sum - values[0]).abs() < 1e-9, "{sum} vs {}", values[0]);
        // The gap (2,4) can only be entered from (1,4) and left to (3,4): the diagonals
        // (1,3)→(2,4) and (2,4)→(3,3) pass the wall's corner (2,3). So:
        // (0,0)→(1,4): 3 straight + 1 diagonal; (1,4)→(3,4): 2; (3,4)→(4,0): 3 + 1 diagonal.
        assert!((values[0] - (8.0 + 2.0 * std::f64::consts::SQRT_2)).abs() < 1e-9);
    }

    #[test]
    fn descent_of_an_unreachable_start_is_none() {
        let g = grid(3, 1);
        let w = |i: usize| (i != 1).then_some(1.0);
        let values = cost_to_go(g, 0, w);
        assert!(descend(g, &values, 2, w, f64::INFINITY).is_none());
        assert!(descend(g, &values, 9, w, f64::INFINITY).is_none());
    }

    #[test]
    fn segment_cost_integrates_weights_and_refuses_corners() {
        let g = grid(3, 3);
        let w = [1.0, 2.0, 3.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        // along row 0 from x = 0.5 to 2.5: 0.5·1 + 1·2 + 0.5·3 = 4
        let c = segment_cost(g, (0.5, 0.5), (2.5, 0.5), |i| w.get(i).copied());
        assert!((c.expect("open") - 4.0).abs() < 1e-12);
        // diagonal (0.5,0.5)→(1.5,1.5) passes the corner (1,1): needs (1,0) and (0,1)
        let open = segment_cost(g, (0.5, 0.5), (1.5, 1.5), |_| Some(1.0));
        assert!((open.expect("open") - std::f64::consts::SQRT_2).abs() < 1e-12);
        let cut = segment_cost(g, (0.5, 0.5), (1.5, 1.5), |i| (i != 1).then_some(1.0));
        assert_eq!(cut, None);
        assert_eq!(segment_cost(g, (0.5, 0.5), (3.5, 0.5), |_| Some(1.0)), None);
    }

    #[test]
    fn smoothing_straightens_an_open_staircase_but_not_through_walls() {
        let g = grid(6, 3);
        // a staircase (0.5,0.5) → (1.5,1.5) → (2.5,1.5) → (3.5,1.5) → (4.5,1.5) → (5.5,2.5)
        let pts = [
            (0.5, 0.5),
            (1.5, 1.5),
            (2.5, 1.5),
            (3.5, 1.5),
            (4.5, 1.5),
            (5.5, 2.5),
        ];
        let open = smooth(g, &pts, |_| Some(1.0));
        assert_eq!(open, vec![(0.5, 0.5), (5.5, 2.5)]);
        // 3×3 with the centre blocked: an L round it may not be cut through the centre.
        let g = grid(3, 3);
        let blocked = |i: usize| i == 4;
        let l = [(0.5, 0.5), (1.5, 0.5), (2.5, 0.5), (2.5, 1.5), (2.5, 2.5)];
        let kept = smooth(g, &l, |i| (!blocked(i)).then_some(1.0));
        assert_eq!(kept, vec![(0.5, 0.5), (2.5, 0.5), (2.5, 2.5)]);
    }
}
