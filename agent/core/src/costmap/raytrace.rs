//! Supercover traversal of a segment over grid cells (Amanatides & Woo, 1987).
//!
//! Works in continuous grid coordinates (cell `(i, j)` covers `[i, i+1) × [j, j+1)`), so it is
//! exact for segments that start and end anywhere inside cells, and never skips a cell the
//! segment passes through. Where the segment goes exactly through a cell corner, both cells
//! beside the corner are visited too (the segment touches them). Cells may be outside any grid:
//! coordinates are signed and the caller decides what an outside cell means.

use crate::geometry::floor_to_i64;

/// Visits every cell the segment from `(x0, y0)` to `(x1, y1)` (grid coordinates) passes
/// through, in order from the start cell to the end cell. `visit` returns `false` to stop early.
/// Returns `false` when stopped early. Non-finite input visits nothing and returns `true`.
pub fn traverse_segment(
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
    mut visit: impl FnMut(i64, i64) -> bool,
) -> bool {
    if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
        return true;
    }
    let mut cx = floor_to_i64(x0);
    let mut cy = floor_to_i64(y0);
    let end_x = floor_to_i64(x1);
    let end_y = floor_to_i64(y1);
    let dx = x1 - x0;
    let dy = y1 - y0;
    let step_x: i64 = if end_x > cx { 1 } else { -1 };
    let step_y: i64 = if end_y > cy { 1 } else { -1 };
    let mut remaining_x = (end_x - cx).unsigned_abs();
    let mut remaining_y = (end_y - cy).unsigned_abs();
    // Parameter t ∈ [0, 1] along the segment at which the next vertical / horizontal cell
    // boundary is crossed, and the increment of t per cell.
    let (mut t_max_x, t_delta_x) = boundary_params(x0, dx, cx, step_x, remaining_x);
    let (mut t_max_y, t_delta_y) = boundary_params(y0, dy, cy, step_y, remaining_y);

    if !visit(cx, cy) {
        return false;
    }
    while remaining_x > 0 || remaining_y > 0 {
        let take_x = remaining_y == 0 || (remaining_x > 0 && t_max_x < t_max_y);
        let take_y = remaining_x == 0 || (remaining_y > 0 && t_max_y < t_max_x);
        if take_x {
            cx += step_x;
            t_max_x += t_delta_x;
            remaining_x -= 1;
        } else if take_y {
            cy += step_y;
            t_max_y += t_delta_y;
            remaining_y -= 1;
        } else {
            // Exactly through a corner: the two cells beside it are touched too.
            if !visit(cx + step_x, cy) || !visit(cx, cy + step_y) {
                return false;
            }
            cx += step_x;
            cy += step_y;
            t_max_x += t_delta_x;
            t_max_y += t_delta_y;
            remaining_x -= 1;
            remaining_y -= 1;
        }
        if !visit(cx, cy) {
            return false;
        }
    }
    true
}

/// `(t of the first boundary crossing, t per cell)` along one axis.
fn boundary_params(p0: f64, d: f64, cell: i64, step: i64, remaining: u64) -> (f64, f64) {
    if remaining == 0 || d == 0.0 {
        return (f64::INFINITY, f64::INFINITY);
    }
    let boundary = if step > 0 { cell + 1 } else { cell } as f64;
    ((boundary - p0) / d, 1.0 / d.abs())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn cells(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<(i64, i64)> {
        let mut out = Vec::new();
        traverse_segment(x0, y0, x1, y1, |x, y| {
            out.push((x, y));
            true
        });
        out
    }

    #[test]
    fn horizontal_and_single_cell() {
        assert_eq!(
            cells(0.5, 0.5, 3.2, 0.7),
            vec![(0, 0), (1, 0), (2, 0), (3, 0)]
        );
        assert_eq!(cells(0.1, 0.1, 0.9, 0.9), vec![(0, 0)]);
        assert_eq!(cells(-0.5, 0.5, -2.5, 0.5), vec![(-1, 0), (-2, 0), (-3, 0)]);
    }

    #[test]
    fn diagonal_through_corners_visits_both_neighbours() {
        assert_eq!(
            cells(0.5, 0.5, 1.5, 1.5),
            vec![(0, 0), (1, 0), (0, 1), (1, 1)]
        );
    }

    #[test]
    fn shallow_line_visits_every_crossed_cell() {
        // y = 0.2 + 0.3 x from x = 0.2 to x = 4.8 crosses y = 1 at x = 2.67.
        let c = cells(0.2, 0.26, 4.8, 1.64);
        assert_eq!(c, vec![(0, 0), (1, 0), (2, 0), (2, 1), (3, 1), (4, 1)]);
    }

    #[test]
    fn early_stop() {
        let mut n = 0;
        let finished = traverse_segment(0.5, 0.5, 9.5, 0.5, |_, _| {
            n += 1;
            n < 3
        });
        assert!(!finished);
        assert_eq!(n, 3);
    }

    proptest! {
        /// Every sampled point of the segment lies in a visited cell, the walk is 4- or
        /// 8-connected, and it ends in the end cell.
        #[test]
        fn covers_every_point(x0 in -20.0..20.0f64, y0 in -20.0..20.0f64,
                              x1 in -20.0..20.0f64, y1 in -20.0..20.0f64) {
            let c = cells(x0, y0, x1, y1);
            prop_assert_eq!(c.first().copied(), Some((x0.floor() as i64, y0.floor() as i64)));
            prop_assert_eq!(c.last().copied(), Some((x1.floor() as i64, y1.floor() as i64)));
            for w in c.windows(2) {
                prop_assert!((w[0].0 - w[1].0).abs() <= 1 && (w[0].1 - w[1].1).abs() <= 1);
            }
            for k in 0..=400 {
                let t = k as f64 / 400.0;
                let (px, py) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
                let cell = (px.floor() as i64, py.floor() as i64);
                // a sample within 1e-9 of a boundary may round either way
                let near_edge = (px - px.round()).abs() < 1e-9 || (py - py.round()).abs() < 1e-9;
                prop_assert!(near_edge || c.contains(&cell), "missed {:?} at t={}", cell, t);
            }
        }
    }
}
