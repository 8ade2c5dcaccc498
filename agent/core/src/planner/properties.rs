//! Property tests of the search and the descent over random grids (STYLE 11).

use proptest::prelude::*;

use super::config::PlannerConfig;
use super::field::CostWeights;
use super::octile::OctileGrid;
use super::path::{cell_center, descend, descend_toward, segment_cost, smooth};
use super::search::{SearchGrid, cost_to_go};

/// A random Nav2 cost: mostly free, some inflated, some inscribed, lethal or unknown.
fn cost() -> impl Strategy<Value = u8> {
    prop_oneof![
        6 => Just(0u8),
        3 => 1u8..=252,
        1 => Just(253u8),
        2 => Just(254u8),
        1 => Just(255u8),
    ]
}

fn costmap_case() -> impl Strategy<Value = (usize, usize, Vec<u8>, usize, usize, f64, bool)> {
    (1usize..16, 1usize..16).prop_flat_map(|(w, h)| {
        (
            Just(w),
            Just(h),
            proptest::collection::vec(cost(), w * h),
            0..w * h,
            0..w * h,
            0.0f64..5.0,
            any::<bool>(),
        )
    })
}

proptest! {
    /// Bellman optimality: every reachable cell's value is the least, over its allowed moves,
    /// of the neighbour's value plus the step cost (1e-9); impassable cells are infinite;
    /// the goal is 0; a cell with no finite neighbour is infinite. And the descent from any
    /// reachable cell stays on passable cells, ends at the goal and sums to the value.
    #[test]
    fn field_satisfies_bellman_and_descent_sums_to_it(
        (width, height, cells, goal, start, w_cost, unknown_passable) in costmap_case()
    ) {
        let config = PlannerConfig {
            w_cost,
            unknown_factor: unknown_passable.then_some(2.5),
            ..PlannerConfig::default()
        };
        let weights = CostWeights::new(&config, 0.05);
        let grid = SearchGrid { width, height, cell_size_m: 0.05 };
        let weight = |i: usize| cells.get(i).and_then(|&c| weights.of_cost(c));
        let values = cost_to_go(grid, goal, weight);
        let goal_open = weight(goal).is_some();
        for (i, &v) in values.iter().enumerate() {
            prop_assert!(v >= 0.0);
            if weight(i).is_none() {
                prop_assert!(v.is_infinite(), "impassable cell {i} has {v}");
                continue;
            }
            if i == goal {
                prop_assert!(v == 0.0);
                continue;
            }
            let best = grid
                .moves(i, |j| weight(j).is_some())
                .filter_map(|(n, len)| Some(values[n] + len * weight(n)?))
                .fold(f64::INFINITY, f64::min);
            if best.is_finite() {
                prop_assert!((v - best).abs() < 1e-9, "cell {i}: {v} vs {best}");
            } else {
                prop_assert!(v.is_infinite(), "cell {i}: {v} but no finite neighbour");
            }
        }
        if !goal_open {
            prop_assert!(values.iter().all(|v| v.is_infinite()));
        }
        if values[start].is_finite() {
            let path = descend(grid, &values, start, weight, f64::INFINITY);
            prop_assert!(path.is_some());
            let path = path.unwrap_or_default();
            prop_assert_eq!(path.last().copied(), Some(goal));
            let mut sum = 0.0;
            for pair in path.windows(2) {
                let step = grid.moves(pair[0], |j| weight(j).is_some()).find(|m| m.0 == pair[1]);
                prop_assert!(step.is_some(), "illegal step {:?}", pair);
                let (n, len) = step.unwrap_or_default();
                sum += len * weight(n).unwrap_or(f64::NAN);
            }
            prop_assert!((sum - values[start]).abs() < 1e-9, "{sum} vs {}", values[start]);
        }
    }

    /// Octile mode: the descent path's length equals the field value at its start (1e-9),
    /// distances are symmetric, and paths only cross passable cells without cutting corners.
    #[test]
    fn octile_path_length_equals_the_field(
        (width, height, passable, goal, start) in (2usize..24, 2usize..24).prop_flat_map(|(w, h)| (
            Just(w), Just(h),
            proptest::collection::vec(proptest::bool::weighted(0.7), w * h),
            0..w * h, 0..w * h,
        ))
    ) {
        let grid = OctileGrid { width, height, passable };
        let g = (goal % width, goal / width);
        let s = (start % width, start / width);
        let field = grid.distance_field(g);
        let there = field[start];
        let back = grid.distance(g, s);
        let both_infinite = there.is_infinite() && back.is_infinite();
        prop_assert!(both_infinite || (there - back).abs() < 1e-9, "{there} vs {back}");
        if let Some(path) = grid.path(&field, s) {
            prop_assert!(there.is_finite());
            let mut walked = 0.0;
            for pair in path.windows(2) {
                let step = grid
                    .search_grid()
                    .moves(pair[0], |i| grid.is_passable(i))
                    .find(|m| m.0 == pair[1]);
                prop_assert!(step.is_some(), "illegal step {:?}", pair);
                walked += step.map_or(f64::NAN, |m| m.1);
            }
            prop_assert!((walked - there).abs() < 1e-9, "{walked} vs {there}");
            prop_assert_eq!(path.last().copied(), Some(goal));
        } else {
            prop_assert!(there.is_infinite());
        }
    }

    /// Smoothing the descent from any reachable cell (up to 40×40, so paths run past the
    /// smoothing window): the first and last points are kept, every kept point is one of the
    /// path's, in order, every segment is passable, and the smoothed path costs no more than the
    /// staircase it replaces.
    #[test]
    fn smoothing_keeps_the_ends_and_passability_and_never_costs_more(
        (width, height, cells, goal, start) in (2usize..40, 2usize..40).prop_flat_map(|(w, h)| (
            Just(w), Just(h),
            proptest::collection::vec(cost(), w * h),
            0..w * h, 0..w * h,
        ))
    ) {
        let weights = CostWeights::new(&PlannerConfig::default(), 0.05);
        let grid = SearchGrid { width, height, cell_size_m: 0.05 };
        let weight = |i: usize| cells.get(i).and_then(|&c| weights.of_cost(c));
        let values = cost_to_go(grid, goal, weight);
        prop_assume!(values[start].is_finite());
        let goal_xy = cell_center(grid, goal);
        let path = descend_toward(grid, &values, start, weight, f64::INFINITY, Some(goal_xy));
        let points: Vec<(f64, f64)> =
            path.unwrap_or_default().iter().map(|&c| cell_center(grid, c)).collect();
        let cost_of = |pts: &[(f64, f64)]| -> Option<f64> {
            pts.windows(2).map(|p| segment_cost(grid, p[0], p[1], weight)).sum()
        };
        let before = cost_of(&points);
        prop_assert!(before.is_some(), "the descent's own segments are passable");
        let smoothed = smooth(grid, &points, weight);
        prop_assert_eq!(smoothed.first(), points.first());
        prop_assert_eq!(smoothed.last(), points.last());
        let mut from = 0;
        for p in &smoothed {
            let found = points[from..].iter().position(|q| q == p);
            prop_assert!(found.is_some(), "{p:?} is not a later point of the path");
            from += found.unwrap_or_default();
        }
        let after = cost_of(&smoothed);
        prop_assert!(after.is_some(), "a smoothed segment crosses an impassable cell");
        let (before, after) = (before.unwrap_or_default(), after.unwrap_or_default());
        prop_assert!(after <= before * (1.0 + 1e-6) + 1e-9, "{after} > {before}");
    }
}
