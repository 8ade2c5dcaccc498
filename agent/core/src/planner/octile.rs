//! The plain octile grid of path-finding benchmarks: passable or blocked cells, orthogonal
//! moves cost 1 and diagonal moves √2, no corner cutting. It runs the same search as the
//! costmap planner ([`cost_to_go`]), with every passable cell weighing 1 per cell.

use super::path::descend;
use super::search::{SearchGrid, cost_to_go};

/// A grid of passable and blocked cells, row-major (`index = y · width + x`), in whatever row
/// order its source uses (MovingAI maps: row 0 at the top).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OctileGrid {
    pub width: usize,
    pub height: usize,
    /// one flag per cell
    pub passable: Vec<bool>,
}

impl OctileGrid {
    /// The grid for the search: unit cells.
    pub fn search_grid(&self) -> SearchGrid {
        SearchGrid {
            width: self.width,
            height: self.height,
            cell_size_m: 1.0,
        }
    }

    /// The row-major index of `(x, y)`, or `None` outside the grid.
    pub fn index(&self, x: usize, y: usize) -> Option<usize> {
        self.search_grid().index(x, y)
    }

    /// Whether cell `i` exists and is passable.
    pub fn is_passable(&self, i: usize) -> bool {
        self.passable.get(i).copied().unwrap_or(false)
    }

    /// The step weight of entering cell `i`: 1 if passable, `None` if not.
    pub fn weight(&self, i: usize) -> Option<f64> {
        self.is_passable(i).then_some(1.0)
    }

    /// The octile distance from every cell to `goal` (infinite where unreachable).
    pub fn distance_field(&self, goal: (usize, usize)) -> Vec<f64> {
        match self.index(goal.0, goal.1) {
            Some(g) => cost_to_go(self.search_grid(), g, |i| self.weight(i)),
            None => vec![f64::INFINITY; self.width * self.height],
        }
    }

    /// The octile distance between two cells, infinite if no path joins them.
    pub fn distance(&self, start: (usize, usize), goal: (usize, usize)) -> f64 {
        let field = self.distance_field(goal);
        self.index(start.0, start.1)
            .and_then(|s| field.get(s).copied())
            .unwrap_or(f64::INFINITY)
    }

    /// A shortest path from `start` down `field` (from [`Self::distance_field`]), as cell
    /// indices from `start` to the goal; `None` if unreachable.
    pub fn path(&self, field: &[f64], start: (usize, usize)) -> Option<Vec<usize>> {
        let s = self.index(start.0, start.1)?;
        descend(
            self.search_grid(),
            field,
            s,
            |i| self.weight(i),
            f64::INFINITY,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::SQRT_2;

    fn grid(rows: &[&str]) -> OctileGrid {
        OctileGrid {
            width: rows[0].len(),
            height: rows.len(),
            passable: rows
                .iter()
                .flat_map(|r| r.chars().map(|c| c == '.'))
                .collect(),
        }
    }

    #[test]
    fn unit_and_diagonal_steps() {
        let g = grid(&["....", "....", "...."]);
        // (0,0) → (3,2): 1 straight + 2 diagonals
        assert!((g.distance((0, 0), (3, 2)) - (1.0 + 2.0 * SQRT_2)).abs() < 1e-12);
    }

    #[test]
    fn no_corner_cutting_around_a_block() {
        // . @
        // . .   (0,1) → (1,0)... with (1,0) blocked: the diagonal (0,0) → (1,1) is refused
        let g = grid(&[".@", ".."]);
        // from (0,0) to (1,1): the direct diagonal passes the blocked (1,0): 2 unit steps
        assert!((g.distance((0, 0), (1, 1)) - 2.0).abs() < 1e-12);
        let field = g.distance_field((1, 1));
        let path = g.path(&field, (0, 0)).expect("reachable");
        assert_eq!(path, vec![0, 2, 3]);
    }
}
