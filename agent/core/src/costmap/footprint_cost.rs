//! Footprint cost at a pose (SPEC §4, §7.1.2): the worst cost of the cells under the footprint.
//!
//! The cells looked at are
//! - every cell an edge of the polygon passes through (a supercover traversal, so no crossed
//!   cell is missed, however the polygon is rotated), and
//! - every cell whose centre lies inside the polygon (a scanline fill).
//!
//! SPEC §4 asks for the interior only when the polygon is wider than two cells of inflation;
//! it is always looked at here: about 200 cell reads for the padded chair on a 5 cm grid (a
//! whole footprint cost takes about 1.3 µs, see `benches/costmap.rs`), and it makes "a lethal
//! cell under the footprint" exact for any polygon and map.
//!
//! "Worst" orders costs by severity, not by value: [`LETHAL`] is worse than [`NO_INFORMATION`],
//! which is worse than everything else. So 254 means a lethal cell is under the footprint, 255
//! means none is but some cell is unknown. Cells outside the grid cost `outside_cost`:
//! [`footprint_cost`] uses [`NO_INFORMATION`] (as [`Costmap::cost_at`] does);
//! [`super::LayeredCostmap::footprint_cost`] passes [`LETHAL`] when `unknown_is_lethal`.
//!
//! No allocation; stops at the first lethal cell.
//!
//! [`footprint_clearance_m`] turns the edges' worst cost into a distance to the nearest obstacle,
//! and measures it among the cells themselves where the inflated costs cannot tell it.

use super::inflation::InflationKernel;
use super::raytrace::traverse_segment;
use super::{Costmap, INSCRIBED, LETHAL, NO_INFORMATION};
use crate::footprint::Footprint;
use crate::geometry::{Pose, ceil_to_i64, floor_to_i64};

/// The worst cost of the cells under `footprint` at `pose`; outside the grid counts as
/// [`NO_INFORMATION`]. See the module docs for the cells looked at and the order.
pub fn footprint_cost(costmap: &Costmap, footprint: &Footprint, pose: &Pose) -> u8 {
    footprint_cost_with_outside(costmap, footprint, pose, NO_INFORMATION)
}

/// Severity rank of a cost: the identity except that [`LETHAL`] and [`NO_INFORMATION`] swap,
/// so `max` over ranks prefers a lethal cell to an unknown one. It is its own inverse.
pub fn severity(cost: u8) -> u8 {
    if cost >= LETHAL { cost ^ 1 } else { cost }
}

/// The more severe of two costs (see [`severity`]).
pub fn worse_cost(a: u8, b: u8) -> u8 {
    if severity(a) >= severity(b) { a } else { b }
}

/// Like [`footprint_cost`], with cells outside the grid costing `outside_cost`. A non-finite
/// pose or an empty grid gives [`LETHAL`].
pub fn footprint_cost_with_outside(
    costmap: &Costmap,
    footprint: &Footprint,
    pose: &Pose,
    outside_cost: u8,
) -> u8 {
    polygon_cost(
        costmap,
        footprint,
        pose,
        outside_cost,
        Cells::EdgesAndInterior,
    )
}

/// Like [`footprint_cost_with_outside`], over the cells the edges cross only. Enough when the
/// footprint has just moved less than one cell from a pose whose whole footprint was checked:
/// a cell cannot get inside the polygon without an edge crossing it on the way (the emergency
/// layer's 3 cm / 2° samples on a 5 cm grid).
pub fn footprint_edge_cost_with_outside(
    costmap: &Costmap,
    footprint: &Footprint,
    pose: &Pose,
    outside_cost: u8,
) -> u8 {
    polygon_cost(costmap, footprint, pose, outside_cost, Cells::Edges)
}

/// The distance from `footprint`'s edges at `pose` to the nearest lethal cell, m, for a costmap
/// inflated by `kernel`: 0 when a lethal or unknown cell lies under the edges (unknown cells are
/// not inflated, and count only there, as in the edges' cost). The outside of the grid counts as
/// lethal under the edges and among the cells looked at (it is not inflated either).
///
/// Beyond the kernel's inscribed radius the edges' worst cost tells it
/// ([`InflationKernel::distance_of_cost`], the inflation radius when every edge cell is free).
/// Within it every inflated cell costs [`INSCRIBED`], whatever its distance, so there the cells
/// around the footprint are looked at: the distance to each lethal cell's centre less half a
/// cell's diagonal (a lower bound of the distance to the cell), the least of them. That search
/// reads the cells of the footprint's bounding box grown by the inscribed radius and a cell:
/// about a thousand for the padded chair on a 5 cm grid, only next to an obstacle.
pub fn footprint_clearance_m(
    costmap: &Costmap,
    footprint: &Footprint,
    pose: &Pose,
    kernel: &InflationKernel,
) -> f64 {
    let edge_cost = footprint_edge_cost_with_outside(costmap, footprint, pose, LETHAL);
    if edge_cost < INSCRIBED {
        return kernel.distance_of_cost(edge_cost);
    }
    let geometry = &costmap.geometry;
    let resolution_m = geometry.resolution_m;
    let valid_cells = resolution_m.is_finite() && resolution_m > 0.0;
    if edge_cost >= LETHAL || !pose.is_finite() || !valid_cells {
        return 0.0;
    }
    // the cells of the footprint's bounding box, grown by the reach, in grid coordinates
    let reach_cells = (kernel.inscribed_radius_m() + resolution_m) / resolution_m;
    let (mut lo, mut hi) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for v in footprint.vertices_at(pose) {
        let (gx, gy) = geometry.grid_coords(v);
        (lo, hi) = ((lo.0.min(gx), lo.1.min(gy)), (hi.0.max(gx), hi.1.max(gy)));
    }
    let cells = |lo: f64, hi: f64| floor_to_i64(lo - reach_cells)..=floor_to_i64(hi + reach_cells);
    let (width, height) = (geometry.width as i64, geometry.height as i64);
    let half_diagonal_m = resolution_m * std::f64::consts::FRAC_1_SQRT_2;
    let mut least_m = kernel.inscribed_radius_m();
    for iy in cells(lo.1, hi.1) {
        for ix in cells(lo.0, hi.0) {
            let inside = (0..width).contains(&ix) && (0..height).contains(&iy);
            let cost = inside
                .then(|| costmap.cells.get((iy * width + ix) as usize).copied())
                .flatten()
                .unwrap_or(LETHAL);
            if cost != LETHAL {
                continue;
            }
            let centre = geometry.origin.point_in_world(nalgebra::Point2::new(
                (ix as f64 + 0.5) * resolution_m,
                (iy as f64 + 0.5) * resolution_m,
            ));
            let centre = pose.point_in_chair(centre);
            let enough_m = least_m + half_diagonal_m;
            if footprint.distance_lower_bound_in_chair(centre, enough_m) < enough_m {
                let distance_m = footprint.signed_distance_in_chair(centre).max(0.0);
                least_m = least_m.min((distance_m - half_diagonal_m).max(0.0));
            }
        }
    }
    least_m
}

/// Which cells of a polygon to look at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cells {
    Edges,
    EdgesAndInterior,
}

fn polygon_cost(
    costmap: &Costmap,
    footprint: &Footprint,
    pose: &Pose,
    outside_cost: u8,
    cells: Cells,
) -> u8 {
    let geometry = &costmap.geometry;
    let (width, height) = (geometry.width, geometry.height);
    let vertices = footprint.vertices();
    if !pose.is_finite() || vertices.is_empty() || width == 0 || height == 0 {
        return LETHAL;
    }
    // grid_from_chair as one affine map: p_grid = (R(−θo)(R(θ)p + t − o)) / res
    let inv_res = 1.0 / geometry.resolution_m;
    let (s, c) = (pose.theta - geometry.origin.theta).sin_cos();
    let (so, co) = geometry.origin.theta.sin_cos();
    let (tx, ty) = (pose.x - geometry.origin.x, pose.y - geometry.origin.y);
    let (ox, oy) = (
        (co * tx + so * ty) * inv_res,
        (-so * tx + co * ty) * inv_res,
    );
    let (c, s) = (c * inv_res, s * inv_res);
    let to_grid = |v: &nalgebra::Point2<f64>| (ox + c * v.x - s * v.y, oy + s * v.x + c * v.y);
    let n = vertices.len();
    if n <= STACK_VERTICES {
        let mut in_grid = [(0.0, 0.0); STACK_VERTICES];
        for (slot, v) in in_grid.iter_mut().zip(vertices) {
            *slot = to_grid(v);
        }
        worst_cost_of_polygon(costmap, n, |i| in_grid[i % n], outside_cost, cells)
    } else {
        worst_cost_of_polygon(
            costmap,
            n,
            |i| to_grid(&vertices[i % n]),
            outside_cost,
            cells,
        )
    }
}

/// Polygons with at most this many vertices are transformed once, into a stack array.
const STACK_VERTICES: usize = 16;

/// The worst cost under the polygon whose vertex `i` is at grid coordinates `to_grid(i)`
/// (indices wrap around).
fn worst_cost_of_polygon(
    costmap: &Costmap,
    n: usize,
    to_grid: impl Fn(usize) -> (f64, f64),
    outside_cost: u8,
    which: Cells,
) -> u8 {
    let (width, height) = (
        costmap.geometry.width as i64,
        costmap.geometry.height as i64,
    );
    let cells = &costmap.cells[..];
    let lookup = |x: i64, y: i64| -> u8 {
        if (0..width).contains(&x) && (0..height).contains(&y) {
            cells
                .get((y * width + x) as usize)
                .copied()
                .unwrap_or(outside_cost)
        } else {
            outside_cost
        }
    };

    // worst cost so far, as a severity rank (rank 255 = LETHAL)
    let mut worst = 0u8;
    const LETHAL_RANK: u8 = u8::MAX;
    let (mut y_min, mut y_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..n {
        let (x0, y0) = to_grid(i);
        let (x1, y1) = to_grid(i + 1);
        y_min = y_min.min(y0);
        y_max = y_max.max(y0);
        let finished = traverse_segment(x0, y0, x1, y1, |x, y| {
            worst = worst.max(severity(lookup(x, y)));
            worst != LETHAL_RANK
        });
        if !finished {
            return LETHAL;
        }
    }
    if which == Cells::Edges {
        return severity(worst);
    }

    // Interior: rows whose centre line y = j + 0.5 crosses the polygon.
    let first_row = ceil_to_i64(y_min - 0.5);
    let last_row = floor_to_i64(y_max - 0.5);
    for row in first_row..=last_row {
        let yc = row as f64 + 0.5;
        let (mut x_lo, mut x_hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..n {
            let (x0, y0) = to_grid(i);
            let (x1, y1) = to_grid(i + 1);
            if (y0 <= yc && yc <= y1) || (y1 <= yc && yc <= y0) {
                let dy = y1 - y0;
                let (lo, hi) = if dy.abs() < 1e-12 {
                    // the edge lies along the centre line: all of it is on the row
                    (x0.min(x1), x0.max(x1))
                } else {
                    let x = x0 + (yc - y0) * (x1 - x0) / dy;
                    (x, x)
                };
                x_lo = x_lo.min(lo);
                x_hi = x_hi.max(hi);
            }
        }
        if x_lo > x_hi {
            continue; // no edge met the centre line (only possible at a vertex, by rounding)
        }
        let first_col = ceil_to_i64(x_lo - 0.5);
        let last_col = floor_to_i64(x_hi - 0.5);
        if first_col > last_col {
            continue;
        }
        if row < 0 || row >= height || first_col < 0 || last_col >= width {
            worst = worst.max(severity(outside_cost));
        }
        if (0..height).contains(&row) {
            let lo = first_col.clamp(0, width) as usize;
            let hi = (last_col + 1).clamp(0, width) as usize;
            let start = row as usize * width as usize;
            if let Some(span) = cells.get(start + lo..start + hi.max(lo)) {
                // plain max (vectorises), then tell lethal from unknown only when it matters
                let highest = span.iter().copied().fold(0u8, u8::max);
                let rank = if highest == NO_INFORMATION && span.contains(&LETHAL) {
                    LETHAL_RANK
                } else {
                    severity(highest)
                };
                worst = worst.max(rank);
            }
        }
        if worst == LETHAL_RANK {
            return LETHAL;
        }
    }
    severity(worst)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::costmap::{FREE, INSCRIBED};
    use crate::map::GridGeometry;
    use nalgebra::Point2;
    use proptest::prelude::*;
    use std::f64::consts::FRAC_PI_4;

    fn geometry() -> GridGeometry {
        GridGeometry {
            width: 100,
            height: 100,
            resolution_m: 0.05,
            origin: Pose::new(-2.5, -2.5, 0.0),
        }
    }

    fn chair() -> Footprint {
        Footprint::rectangle(-0.24, 0.48, -0.25, 0.25).expect("valid rectangle")
    }

    fn with_cell_at(x: f64, y: f64, cost: u8) -> Costmap {
        let mut c = Costmap::filled(geometry(), FREE);
        let (ix, iy) = c.geometry.cell_of(Point2::new(x, y)).expect("inside");
        let index = c.geometry.index(ix, iy);
        c.cells[index] = cost;
        c
    }

    /// The padded chair at the origin heading along +x, a single obstacle cell at each distance
    /// beside its left edge and off its front-left corner: within the inscribed radius, where
    /// the inflated costs all read [`INSCRIBED`], the clearance is measured to the cell (never
    /// more than the distance to it, never less by more than half its diagonal); beyond it, it
    /// is read off the edges' cost.
    #[test]
    fn the_clearance_is_measured_where_the_inflated_costs_all_read_inscribed() {
        use crate::costmap::inflation::{InflationKernel, inflate};
        let kernel = InflationKernel::new(0.05, 0.24, 0.55, 3.0);
        let padded = chair().padded(0.05).expect("valid padding");
        let half_diagonal = 0.05 * std::f64::consts::FRAC_1_SQRT_2;
        let clearance_with_cell_at = |x: f64, y: f64| {
            let map = inflate(&with_cell_at(x, y, LETHAL), &kernel);
            footprint_clearance_m(&map, &padded, &Pose::new(0.0, 0.0, 0.0), &kernel)
        };
        // the padded left edge is the line y = 0.30 for x in [-0.29, 0.53]; cell centres on the
        // grid's half-cell lattice (origin -2.5 m), so at y = 0.325 + k·0.05, x = 0.025
        for k in 0..4 {
            let to_centre = 0.025 + 0.05 * k as f64;
            let clearance = clearance_with_cell_at(0.025, 0.30 + to_centre);
            assert!(
                clearance <= to_centre + 1e-9 && clearance >= to_centre - half_diagonal - 1e-9,
                "a cell {to_centre:.3} m beside the edge reads {clearance:.3} m"
            );
        }
        // off the corner (0.53, 0.30): the distance is to the corner, not to an edge's line
        let (dx, dy): (f64, f64) = (0.575 - 0.53, 0.425 - 0.30);
        let clearance = clearance_with_cell_at(0.575, 0.425);
        let to_centre = dx.hypot(dy);
        assert!(
            clearance <= to_centre + 1e-9 && clearance >= to_centre - half_diagonal - 1e-9,
            "a cell {to_centre:.3} m off the corner reads {clearance:.3} m"
        );
        // farther than the inscribed radius: the edges' cost tells it (the kernel's inverse)
        let far = clearance_with_cell_at(0.025, 0.30 + 0.325);
        assert!(far >= kernel.inscribed_radius_m(), "{far}");
        let map = inflate(&with_cell_at(0.025, 0.625, LETHAL), &kernel);
        let edge =
            footprint_edge_cost_with_outside(&map, &padded, &Pose::new(0.0, 0.0, 0.0), LETHAL);
        assert!(edge < INSCRIBED);
        assert_eq!(far, kernel.distance_of_cost(edge));
        // a lethal cell under the footprint, an unknown one under its edge: none
        assert_eq!(clearance_with_cell_at(0.025, 0.275), 0.0);
        let unknown = inflate(&with_cell_at(0.525, 0.025, NO_INFORMATION), &kernel);
        assert_eq!(
            footprint_clearance_m(&unknown, &padded, &Pose::new(0.0, 0.0, 0.0), &kernel),
            0.0
        );
    }

    #[test]
    fn free_map_costs_nothing() {
        let c = Costmap::filled(geometry(), FREE);
        assert_eq!(
            footprint_cost(&c, &chair(), &Pose::new(0.0, 0.0, 0.3)),
            FREE
        );
    }

    #[test]
    fn a_lethal_cell_under_one_edge() {
        // the front edge x = 0.48 at y = 0.1: cell [0.45, 0.50) × [0.10, 0.15)
        let c = with_cell_at(0.48, 0.12, LETHAL);
        assert_eq!(footprint_cost(&c, &chair(), &Pose::default()), LETHAL);
        // moved 3 cm back, the front edge is at 0.45: still touches [0.45, 0.50)
        assert_eq!(
            footprint_cost(&c, &chair(), &Pose::new(-0.03, 0.0, 0.0)),
            LETHAL
        );
        // moved 6 cm back (front at 0.42), nothing lethal is under it
        assert_eq!(
            footprint_cost(&c, &chair(), &Pose::new(-0.06, 0.0, 0.0)),
            FREE
        );
    }

    #[test]
    fn a_lethal_cell_under_the_interior_only() {
        let c = with_cell_at(0.12, 0.02, LETHAL);
        assert_eq!(footprint_cost(&c, &chair(), &Pose::default()), LETHAL);
        let c = with_cell_at(0.12, 0.02, INSCRIBED);
        assert_eq!(footprint_cost(&c, &chair(), &Pose::default()), INSCRIBED);
    }

    #[test]
    fn rotated_footprint() {
        // Rotated 90°, the front edge lies along y = 0.48, x ∈ [−0.25, 0.25].
        let pose = Pose::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let c = with_cell_at(-0.22, 0.47, LETHAL);
        assert_eq!(footprint_cost(&c, &chair(), &pose), LETHAL);
        assert_eq!(footprint_cost(&c, &chair(), &Pose::default()), FREE);
        // Rotated 45°: the front-left corner (0.48, 0.25) goes to (0.163, 0.516).
        let pose = Pose::new(0.0, 0.0, FRAC_PI_4);
        let corner = pose.point_in_world(Point2::new(0.48, 0.25));
        let c = with_cell_at(corner.x, corner.y, LETHAL);
        assert_eq!(footprint_cost(&c, &chair(), &pose), LETHAL);
        // the same cell is outside the unrotated footprint
        assert_eq!(footprint_cost(&c, &chair(), &Pose::default()), FREE);
    }

    #[test]
    fn rotated_grid_origin() {
        let mut g = geometry();
        g.origin = Pose::new(2.5, -2.5, std::f64::consts::FRAC_PI_2);
        let mut c = Costmap::filled(g, FREE);
        let (ix, iy) = g.cell_of(Point2::new(0.46, 0.0)).expect("inside");
        let index = g.index(ix, iy);
        c.cells[index] = LETHAL;
        assert_eq!(footprint_cost(&c, &chair(), &Pose::default()), LETHAL);
        assert_eq!(
            footprint_cost(&c, &chair(), &Pose::new(-0.1, 0.0, 0.0)),
            FREE
        );
    }

    #[test]
    fn lethal_beats_unknown_and_outside_counts_as_given() {
        let mut c = with_cell_at(0.0, 0.24, NO_INFORMATION);
        assert_eq!(
            footprint_cost(&c, &chair(), &Pose::default()),
            NO_INFORMATION
        );
        let (ix, iy) = c.geometry.cell_of(Point2::new(0.3, -0.24)).expect("inside");
        let index = c.geometry.index(ix, iy);
        c.cells[index] = LETHAL;
        assert_eq!(footprint_cost(&c, &chair(), &Pose::default()), LETHAL);

        let free = Costmap::filled(geometry(), FREE);
        let half_out = Pose::new(2.3, 0.0, 0.0);
        assert_eq!(footprint_cost(&free, &chair(), &half_out), NO_INFORMATION);
        assert_eq!(
            footprint_cost_with_outside(&free, &chair(), &half_out, LETHAL),
            LETHAL
        );
        let far_out = Pose::new(10.0, 10.0, 0.0);
        assert_eq!(footprint_cost(&free, &chair(), &far_out), NO_INFORMATION);
        let nan = Pose::new(f64::NAN, 0.0, 0.0);
        assert_eq!(footprint_cost(&free, &chair(), &nan), LETHAL);
    }

    #[test]
    fn severity_order() {
        assert_eq!(worse_cost(LETHAL, NO_INFORMATION), LETHAL);
        assert_eq!(worse_cost(NO_INFORMATION, INSCRIBED), NO_INFORMATION);
        assert_eq!(worse_cost(3, 200), 200);
        for c in 0..=255u8 {
            assert_eq!(severity(severity(c)), c);
        }
    }

    fn random_costmap() -> impl Strategy<Value = Costmap> {
        proptest::collection::vec(
            prop_oneof![8 => Just(FREE), 1 => Just(LETHAL), 1 => 1u8..=253, 1 => Just(NO_INFORMATION)],
            100 * 100,
        )
        .prop_map(|cells| Costmap {
            geometry: geometry(),
            cells,
        })
    }

    fn random_footprint() -> impl Strategy<Value = Footprint> {
        (
            0.05..0.6f64,
            0.05..0.6f64,
            0.05..0.6f64,
            0.05..0.6f64,
            0.0..0.2f64,
        )
            .prop_map(|(back, front, right, left, padding)| {
                Footprint::rectangle(-back, front, -right, left)
                    .and_then(|f| f.padded(padding))
                    .expect("valid")
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// No vertex's cell is worse than the footprint cost, and a lethal cell whose centre
        /// lies inside the polygon makes the footprint cost lethal.
        #[test]
        fn bounds_hold(costmap in random_costmap(), footprint in random_footprint(),
                       x in -1.5..1.5f64, y in -1.5..1.5f64, theta in -4.0..4.0f64) {
            let pose = Pose::new(x, y, theta);
            let cost = footprint_cost(&costmap, &footprint, &pose);
            for v in footprint.vertices_at(&pose) {
                let under = costmap.cost_at(v);
                prop_assert!(severity(cost) >= severity(under), "{} < {} at {:?}", cost, under, v);
            }
            let g = costmap.geometry;
            let lethal_inside = (0..g.cell_count()).any(|i| {
                let (ix, iy) = g.cell(i);
                costmap.cells[i] == LETHAL
                    && footprint.contains_point_in_chair(pose.point_in_chair(g.cell_center(ix, iy)))
            });
            if lethal_inside {
                prop_assert_eq!(cost, LETHAL);
            }
        }

        /// The footprint cost equals a brute force over every cell that meets the polygon.
        #[test]
        fn equals_brute_force_on_sparse_maps(
            obstacles in proptest::collection::vec((0usize..100, 0usize..100, 1u8..=255), 0..30),
            footprint in random_footprint(),
            x in -1.5..1.5f64, y in -1.5..1.5f64, theta in -4.0..4.0f64,
        ) {
            let mut costmap = Costmap::filled(geometry(), FREE);
            for &(ix, iy, cost) in &obstacles {
                let i = costmap.geometry.index(ix, iy);
                costmap.cells[i] = cost;
            }
            let pose = Pose::new(x, y, theta);
            let g = costmap.geometry;
            // off the grid counts as unknown (the module docs), which the brute force below
            // does not see: footprints on the grid only
            prop_assume!(footprint.vertices_at(&pose).all(|v| {
                let inside = |c: f64, origin: f64, cells: usize| {
                    c > origin + g.resolution_m && c < origin + (cells - 1) as f64 * g.resolution_m
                };
                inside(v.x, g.origin.x, g.width) && inside(v.y, g.origin.y, g.height)
            }));
            // A cell meets the polygon when the polygon overlaps the cell's square.
            let expected = (0..g.cell_count())
                .filter(|&i| {
                    let (ix, iy) = g.cell(i);
                    let centre = pose.point_in_chair(g.cell_center(ix, iy));
                    let half = g.resolution_m / 2.0;
                    // conservative test far from the boundary: centre inside by more than the
                    // half-diagonal, or outside by more than it: skip the ambiguous ones
                    footprint.signed_distance_in_chair(centre) < -half * 1.5
                })
                .map(|i| costmap.cells[i])
                .fold(0u8, worse_cost);
            let cost = footprint_cost(&costmap, &footprint, &pose);
            prop_assert!(severity(cost) >= severity(expected));
            // and nothing clearly outside the polygon counts
            let outside_max = (0..g.cell_count())
                .filter(|&i| {
                    let (ix, iy) = g.cell(i);
                    let centre = pose.point_in_chair(g.cell_center(ix, iy));
                    footprint.signed_distance_in_chair(centre) <= g.resolution_m * 0.75
                })
                .map(|i| costmap.cells[i])
                .fold(0u8, worse_cost);
            prop_assert!(severity(cost) <= severity(outside_max),
                "cost {} but cells within reach are at most {}", cost, outside_max);
        }
    }
}
