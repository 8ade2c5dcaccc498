//! Inflation layer: costs that fall off with the distance to the nearest lethal cell.
//!
//! Follows Nav2's `InflationLayer` (`nav2_costmap_2d/plugins/inflation_layer.cpp`):
//! - distances are Euclidean, in cells, between cell centres: `hypot(dx, dy)`;
//! - the inflation radius in cells is `ceil(inflation_radius_m / resolution_m)`
//!   (`Costmap2D::cellDistance`), and a cell is inflated when its distance is ≤ that radius;
//!   unlike Nav2, a quotient within 1e-9 of an integer is taken as that integer, so
//!   `1.1 m / 0.1 m = 11.000000000000002` gives 11 cells, not 12;
//! - `computeCost`: distance 0 → [`LETHAL`], `d·res ≤ r_ins` → [`INSCRIBED`], else
//!   `⌊252 · exp(−k · (d·res − r_ins))⌋` with `k` the cost scaling factor;
//! - seeds are the [`LETHAL`] cells only (`inflate_around_unknown: false`), and a
//!   [`NO_INFORMATION`] cell takes the inflated cost only when it is ≥ [`INSCRIBED`]
//!   (`inflate_unknown: false`); every other cell takes `max(old, inflated)`.
//!
//! Nav2 finds the nearest obstacle with a brushfire over 4-neighbours, which is close to but not
//! always the exact nearest one. Here the distance is the exact Euclidean distance transform
//! (Felzenszwalb & Huttenlocher, 2012) on integer squared cell distances, and the cost comes from
//! a table indexed by the squared distance, like Nav2's `cached_costs_`. Scratch buffers live in
//! [`Inflater`] and are reused: no allocation per cell, none per call once warmed up.

use super::{Costmap, FREE, INSCRIBED, LETHAL, MAX_INFLATED, NO_INFORMATION};

/// A world distance in whole cells, rounded up as Nav2's `cellDistance` does (with a 1e-9
/// tolerance for floating-point quotients that should be integers). Non-finite or negative → 0.
pub fn cell_distance(distance_m: f64, resolution_m: f64) -> usize {
    let cells = distance_m / resolution_m;
    if !(cells.is_finite() && cells > 0.0) {
        return 0;
    }
    (cells - 1e-9).ceil().max(0.0) as usize
}

/// The cost of each squared cell distance up to the inflation radius.
#[derive(Debug, Clone, PartialEq)]
pub struct InflationKernel {
    resolution_m: f64,
    inscribed_radius_m: f64,
    cost_scaling_factor: f64,
    radius_cells: usize,
    /// cost at squared distance `d²` (cells²), for `d² ≤ radius_cells²`
    cost_by_squared_cells: Vec<u8>,
    /// [`InflationKernel::clearance_m`] of each cost
    clearance_by_cost: Vec<f64>,
}

impl InflationKernel {
    /// The kernel for a grid of `resolution_m`, a robot of `inscribed_radius_m`, inflating to
    /// `inflation_radius_m` with decay rate `cost_scaling_factor` (1/m).
    pub fn new(
        resolution_m: f64,
        inscribed_radius_m: f64,
        inflation_radius_m: f64,
        cost_scaling_factor: f64,
    ) -> Self {
        let radius_cells = cell_distance(inflation_radius_m, resolution_m);
        let mut kernel = Self {
            resolution_m,
            inscribed_radius_m,
            cost_scaling_factor,
            radius_cells,
            cost_by_squared_cells: Vec::new(),
            clearance_by_cost: Vec::new(),
        };
        kernel.cost_by_squared_cells = (0..=radius_cells * radius_cells)
            .map(|d2| kernel.cost_at_distance_cells((d2 as f64).sqrt()))
            .collect();
        // beyond the table every squared distance costs 0, the nearest at r² + 1
        let beyond_cells = ((radius_cells * radius_cells + 1) as f64).sqrt();
        kernel.clearance_by_cost = (0..=u8::MAX)
            .map(|cost| match cost {
                LETHAL | NO_INFORMATION => 0.0,
                _ => {
                    let nearest_cells = (kernel.cost_by_squared_cells.iter())
                        .position(|&c| c <= cost)
                        .map_or(beyond_cells, |d2| (d2 as f64).sqrt());
                    nearest_cells * resolution_m
                }
            })
            .collect();
        kernel
    }

    /// How far a cell of `cost` in a costmap inflated by this kernel is at least from every
    /// lethal cell, m (centre to centre): the least distance at which the kernel gives `cost`
    /// or less. A lower bound, whatever else raised the cell (a master cell is the maximum of
    /// its layers and the inflation), since the kernel only falls with the distance. 0 for a
    /// lethal or unknown cell (an unknown cell keeps no inflated cost below [`INSCRIBED`]).
    pub fn clearance_m(&self, cost: u8) -> f64 {
        self.clearance_by_cost
            .get(usize::from(cost))
            .copied()
            .unwrap_or(0.0)
    }

    /// The robot's inscribed radius the kernel inflates for, m: every cell nearer a lethal cell
    /// costs [`INSCRIBED`] or more, whatever its distance.
    pub fn inscribed_radius_m(&self) -> f64 {
        self.inscribed_radius_m
    }

    /// The inflation radius in cells.
    pub fn radius_cells(&self) -> usize {
        self.radius_cells
    }

    /// Nav2's `computeCost`: the cost of a cell `distance_cells` (cell centre to cell centre)
    /// from the nearest lethal cell, ignoring the inflation radius.
    pub fn cost_at_distance_cells(&self, distance_cells: f64) -> u8 {
        let distance_m = distance_cells * self.resolution_m;
        if distance_cells == 0.0 {
            LETHAL
        } else if distance_m <= self.inscribed_radius_m {
            INSCRIBED
        } else {
            decayed_cost(
                distance_m,
                self.inscribed_radius_m,
                self.cost_scaling_factor,
            )
        }
    }

    /// The distance to the nearest lethal cell that a cell of `cost` is at, m: the inverse of
    /// the inflation function (an upper bound, since costs are rounded down), 0 for a lethal
    /// or unknown cell, one cell for an inscribed one (which may be anywhere within the
    /// inscribed radius: [`super::footprint_cost::footprint_clearance_m`] measures it there), and
    /// the inflation radius for a free one (it is at least that far).
    pub fn distance_of_cost(&self, cost: u8) -> f64 {
        match cost {
            FREE => self.radius_cells as f64 * self.resolution_m,
            LETHAL | NO_INFORMATION => 0.0,
            INSCRIBED => self.resolution_m,
            c => {
                let factor = f64::from(c) / f64::from(MAX_INFLATED);
                self.inscribed_radius_m - factor.ln() / self.cost_scaling_factor.max(1e-9)
            }
        }
    }

    /// The inflated cost at squared cell distance `squared_cells`: 0 beyond the radius.
    pub fn cost_at_squared_cells(&self, squared_cells: u64) -> u8 {
        usize::try_from(squared_cells)
            .ok()
            .and_then(|i| self.cost_by_squared_cells.get(i))
            .copied()
            .unwrap_or(0)
    }
}

/// Nav2's inflated cost beyond the inscribed radius: `252·exp(−k (d − r_ins))`, rounded down,
/// of a cell `distance_m` from the nearest lethal cell (centre to centre).
pub fn decayed_cost(distance_m: f64, inscribed_radius_m: f64, cost_scaling_factor: f64) -> u8 {
    let factor = (-cost_scaling_factor * (distance_m - inscribed_radius_m)).exp();
    (f64::from(MAX_INFLATED) * factor) as u8
}

/// Nav2's rule for writing an inflated cost over a master cell (`inflate_unknown: false`).
pub fn combine_inflated(old: u8, inflated: u8) -> u8 {
    if old == NO_INFORMATION {
        if inflated >= INSCRIBED {
            inflated
        } else {
            NO_INFORMATION
        }
    } else {
        old.max(inflated)
    }
}

/// Runs the inflation over row-major cost buffers, reusing its scratch memory between calls.
#[derive(Debug, Clone)]
pub struct Inflater {
    kernel: InflationKernel,
    /// per cell: vertical distance (cells) to the nearest seed in its column, capped at r + 1
    column_distance: Vec<u32>,
    /// lower-envelope scratch for one row: parabola apexes, their heights, and boundaries
    apex_x: Vec<i64>,
    apex_height: Vec<i64>,
    boundary: Vec<f64>,
}

impl Inflater {
    /// An inflater with empty scratch buffers.
    pub fn new(kernel: InflationKernel) -> Self {
        Self {
            kernel,
            column_distance: Vec::new(),
            apex_x: Vec::new(),
            apex_height: Vec::new(),
            boundary: Vec::new(),
        }
    }

    /// The cost kernel.
    pub fn kernel(&self) -> &InflationKernel {
        &self.kernel
    }

    /// Inflates a `width × height` row-major buffer in place: seeds are its [`LETHAL`] cells;
    /// every cell within the radius of one gets [`combine_inflated`] of its cost and the kernel
    /// cost of its exact distance. Does nothing when `cells.len() != width · height`.
    pub fn inflate_in_place(&mut self, cells: &mut [u8], width: usize, height: usize) {
        if width.checked_mul(height) != Some(cells.len()) || cells.is_empty() {
            return;
        }
        let r = self.kernel.radius_cells;
        let cap = u32::try_from(r + 1).unwrap_or(u32::MAX);
        let r2 = (r as i64) * (r as i64);

        // Column pass, as two row-major sweeps: distance to the nearest seed above and below.
        self.column_distance.clear();
        self.column_distance.resize(cells.len(), cap);
        let col = &mut self.column_distance[..];
        for (&c, d) in cells[..width].iter().zip(col[..width].iter_mut()) {
            *d = if c == LETHAL { 0 } else { cap };
        }
        for y in 1..height {
            let (above, here) = col.split_at_mut(y * width);
            let above = &above[(y - 1) * width..];
            let row = &cells[y * width..(y + 1) * width];
            for ((d, &a), &c) in here[..width].iter_mut().zip(above).zip(row) {
                *d = if c == LETHAL { 0 } else { (a + 1).min(cap) };
            }
        }
        for y in (0..height.saturating_sub(1)).rev() {
            let (here, below) = col.split_at_mut((y + 1) * width);
            let here = &mut here[y * width..];
            for (d, &b) in here.iter_mut().zip(&below[..width]) {
                *d = (*d).min(b + 1);
            }
        }

        // Row pass: lower envelope of the parabolas (x − q)² + g(q)² over the columns q whose
        // seed is within the radius (the others can only give distances beyond it).
        for y in 0..height {
            let g_row = &self.column_distance[y * width..(y + 1) * width];
            if g_row.iter().all(|&g| g >= cap) {
                continue;
            }
            self.apex_x.clear();
            self.apex_height.clear();
            self.boundary.clear();
            for (q, &g) in g_row.iter().enumerate() {
                if g >= cap {
                    continue;
                }
                let q = q as i64;
                let h = i64::from(g) * i64::from(g);
                // Where parabola q starts to undercut the envelope; pop the parabolas it hides.
                // The first parabola starts at −∞, so it is never popped.
                let mut start = f64::NEG_INFINITY;
                while let (Some(&p), Some(&hp), Some(&bp)) = (
                    self.apex_x.last(),
                    self.apex_height.last(),
                    self.boundary.last(),
                ) {
                    let s = ((h + q * q) - (hp + p * p)) as f64 / (2 * (q - p)) as f64;
                    if s <= bp {
                        self.apex_x.pop();
                        self.apex_height.pop();
                        self.boundary.pop();
                    } else {
                        start = s;
                        break;
                    }
                }
                self.apex_x.push(q);
                self.apex_height.push(h);
                self.boundary.push(start);
            }
            // boundary[k] is where parabola k starts to be the lowest; boundary[0] = −∞.
            let row = &mut cells[y * width..(y + 1) * width];
            let mut k = 0usize;
            let n = self.apex_x.len();
            for (x, cell) in row.iter_mut().enumerate() {
                let xf = x as f64;
                while k + 1 < n && self.boundary.get(k + 1).is_some_and(|&b| b < xf) {
                    k += 1;
                }
                let (Some(&p), Some(&hp)) = (self.apex_x.get(k), self.apex_height.get(k)) else {
                    break;
                };
                let dx = x as i64 - p;
                let d2 = dx * dx + hp;
                if d2 <= r2 {
                    *cell = combine_inflated(*cell, self.kernel.cost_at_squared_cells(d2 as u64));
                }
            }
        }
    }
}

/// The inflated copy of a costmap (allocates; the layered costmap reuses an [`Inflater`]).
pub fn inflate(costmap: &Costmap, kernel: &InflationKernel) -> Costmap {
    let mut out = costmap.clone();
    Inflater::new(kernel.clone()).inflate_in_place(
        &mut out.cells,
        costmap.geometry.width,
        costmap.geometry.height,
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::costmap::FREE;
    use crate::geometry::Pose;
    use crate::map::GridGeometry;
    use proptest::prelude::*;

    fn geometry(width: usize, height: usize, resolution_m: f64) -> GridGeometry {
        GridGeometry {
            width,
            height,
            resolution_m,
            origin: Pose::default(),
        }
    }

    /// The chair default: r_ins 0.24 m, r_infl 0.55 m, k = 3 /m, on a 5 cm grid.
    fn chair_kernel() -> InflationKernel {
        InflationKernel::new(0.05, 0.24, 0.55, 3.0)
    }

    /// Reference: brute-force nearest lethal cell, same cost and combination rules.
    fn brute_force(costmap: &Costmap, kernel: &InflationKernel) -> Costmap {
        let g = costmap.geometry;
        let seeds: Vec<(i64, i64)> = (0..g.cell_count())
            .filter(|&i| costmap.cells[i] == LETHAL)
            .map(|i| {
                let (x, y) = g.cell(i);
                (x as i64, y as i64)
            })
            .collect();
        let mut out = costmap.clone();
        for i in 0..g.cell_count() {
            let (x, y) = g.cell(i);
            let best = seeds
                .iter()
                .map(|&(sx, sy)| ((x as i64 - sx).pow(2) + (y as i64 - sy).pow(2)) as u64)
                .min();
            if let Some(d2) = best {
                let r = kernel.radius_cells() as u64;
                if d2 <= r * r {
                    out.cells[i] = combine_inflated(out.cells[i], kernel.cost_at_squared_cells(d2));
                }
            }
        }
        out
    }

    #[test]
    fn radius_in_cells_rounds_up_like_nav2() {
        assert_eq!(cell_distance(0.55, 0.05), 11);
        assert_eq!(cell_distance(0.55, 0.10), 6); // 5.5 → 6
        assert_eq!(cell_distance(1.1, 0.1), 11); // 11.000000000000002 → 11, not 12
        assert_eq!(cell_distance(0.0, 0.1), 0);
        assert_eq!(cell_distance(-1.0, 0.1), 0);
    }

    #[test]
    fn exact_costs_at_known_distances() {
        let k = chair_kernel();
        assert_eq!(k.radius_cells(), 11);
        // 0 cells: the obstacle itself
        assert_eq!(k.cost_at_squared_cells(0), LETHAL);
        // 4 cells = 0.20 m ≤ 0.24 m; √23 = 4.796 cells = 0.2398 m ≤ 0.24 m: inscribed
        assert_eq!(k.cost_at_squared_cells(16), INSCRIBED);
        assert_eq!(k.cost_at_squared_cells(23), INSCRIBED);
        // 5 cells = 0.25 m: 252·exp(−3·0.01) = 252·0.970446 = 244.55 → 244
        assert_eq!(k.cost_at_squared_cells(25), 244);
        // (3, 4) is also 5 cells
        assert_eq!(k.cost_at_squared_cells(9 + 16), 244);
        // 8 cells = 0.40 m: 252·exp(−3·0.16) = 252·0.618783 = 155.93 → 155
        assert_eq!(k.cost_at_squared_cells(64), 155);
        // 11 cells = 0.55 m: 252·exp(−3·0.31) = 252·0.394554 = 99.43 → 99
        assert_eq!(k.cost_at_squared_cells(121), 99);
        // √122 = 11.045 cells > 11: beyond the radius
        assert_eq!(k.cost_at_squared_cells(122), FREE);
    }

    #[test]
    fn single_obstacle_inflates_a_disc() {
        let mut c = Costmap::filled(geometry(31, 31, 0.05), FREE);
        c.cells[15 * 31 + 15] = LETHAL;
        let out = inflate(&c, &chair_kernel());
        assert_eq!(out.get(15, 15), Some(LETHAL));
        assert_eq!(out.get(19, 15), Some(INSCRIBED)); // 4 cells
        assert_eq!(out.get(15, 11), Some(INSCRIBED)); // 4 cells, below
        assert_eq!(out.get(20, 15), Some(244)); // 5 cells
        assert_eq!(out.get(18, 19), Some(244)); // (3, 4)
        assert_eq!(out.get(26, 15), Some(99)); // 11 cells
        assert_eq!(out.get(27, 15), Some(FREE)); // 12 cells
        assert_eq!(out.get(23, 23), Some(FREE)); // √128 = 11.3 cells
    }

    #[test]
    fn unknown_cells_take_only_inscribed_or_lethal_costs() {
        let mut c = Costmap::filled(geometry(20, 1, 0.05), NO_INFORMATION);
        c.cells[0] = LETHAL;
        let out = inflate(&c, &chair_kernel());
        assert_eq!(out.cells[0], LETHAL);
        // 1–4 cells: inscribed overrides unknown
        assert!(
            out.cells[1..=4].iter().all(|&v| v == INSCRIBED),
            "{:?}",
            out.cells
        );
        // 5 cells and beyond: an inflated cost does not replace unknown (inflate_unknown false)
        assert!(
            out.cells[5..].iter().all(|&v| v == NO_INFORMATION),
            "{:?}",
            out.cells
        );
        // unknown cells are not seeds
        let only_unknown = Costmap::filled(geometry(5, 5, 0.05), NO_INFORMATION);
        assert_eq!(inflate(&only_unknown, &chair_kernel()), only_unknown);
    }

    #[test]
    fn higher_static_costs_are_kept() {
        let mut c = Costmap::filled(geometry(12, 1, 0.05), 200);
        c.cells[0] = LETHAL;
        let out = inflate(&c, &chair_kernel());
        assert_eq!(out.cells[5], 244);
        assert_eq!(out.cells[8], 200); // 155 < 200
    }

    proptest! {
        /// The distance transform equals a brute-force nearest-obstacle search.
        #[test]
        fn matches_brute_force(
            width in 1usize..40, height in 1usize..40,
            cells in proptest::collection::vec(
                prop_oneof![6 => Just(FREE), 1 => Just(LETHAL), 1 => Just(NO_INFORMATION),
                            1 => 0u8..=253], 1600),
            res in prop_oneof![Just(0.05), Just(0.1), Just(0.025)],
            k in 0.0..10.0f64,
        ) {
            let mut c = Costmap::filled(geometry(width, height, res), FREE);
            c.cells.copy_from_slice(&cells[..width * height]);
            let kernel = InflationKernel::new(res, 0.24, 0.55, k);
            prop_assert_eq!(inflate(&c, &kernel), brute_force(&c, &kernel));
        }

        /// The clearance read off a cell's cost never exceeds its distance to the nearest
        /// lethal cell (what the emergency layer's margins rest on), over random costmaps with
        /// other layers' costs in them and any decay rate; and it is the distance itself for
        /// the kernel's own costs where no two distances share one.
        #[test]
        fn clearance_of_a_cost_is_a_lower_bound_on_the_distance(
            width in 1usize..40, height in 1usize..40,
            cells in proptest::collection::vec(
                prop_oneof![12 => Just(FREE), 1 => Just(LETHAL), 1 => Just(NO_INFORMATION),
                            1 => 0u8..=253], 1600),
            res in prop_oneof![Just(0.05), Just(0.1), Just(0.025)],
            k in 0.0..25.0f64,
        ) {
            let mut c = Costmap::filled(geometry(width, height, res), FREE);
            c.cells.copy_from_slice(&cells[..width * height]);
            let kernel = InflationKernel::new(res, 0.24, 0.55, k);
            let inflated = inflate(&c, &kernel);
            let g = c.geometry;
            let lethal: Vec<(f64, f64)> = (0..g.cell_count())
                .filter(|&i| inflated.cells[i] == LETHAL)
                .map(|i| { let (x, y) = g.cell(i); (x as f64, y as f64) })
                .collect();
            for i in 0..g.cell_count() {
                let (x, y) = g.cell(i);
                let nearest_m = lethal
                    .iter()
                    .map(|&(lx, ly)| (lx - x as f64).hypot(ly - y as f64) * res)
                    .fold(f64::INFINITY, f64::min);
                let clearance_m = kernel.clearance_m(inflated.cells[i]);
                prop_assert!(
                    clearance_m <= nearest_m + 1e-12,
                    "cell {i} of cost {}: clearance {clearance_m} m, nearest lethal {nearest_m} m",
                    inflated.cells[i]
                );
            }
        }
    }

    #[test]
    fn clearance_of_the_chairs_kernel_costs() {
        let kernel = chair_kernel();
        // beyond the radius (11 cells): the nearest squared distance past it, 122
        assert!((kernel.clearance_m(FREE) - 122f64.sqrt() * 0.05).abs() < 1e-12);
        assert_eq!(kernel.clearance_m(LETHAL), 0.0);
        assert_eq!(kernel.clearance_m(NO_INFORMATION), 0.0);
        // inscribed (≤ 0.24 m): any non-lethal cell, one cell away
        assert!((kernel.clearance_m(INSCRIBED) - 0.05).abs() < 1e-12);
        // 8 cells = 0.40 m costs 155 (the test above): a cell of 155 is at least that far
        assert!((kernel.clearance_m(155) - 0.40).abs() < 1e-12);
        // √63 cells costs 157: a cell of 157 may be that close, one of 156 may not
        assert_eq!(kernel.cost_at_squared_cells(63), 157);
        assert!((kernel.clearance_m(157) - 63f64.sqrt() * 0.05).abs() < 1e-12);
        assert!((kernel.clearance_m(156) - 0.40).abs() < 1e-12);
    }
}
