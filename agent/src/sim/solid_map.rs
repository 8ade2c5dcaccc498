//! The simulator's ground truth of what is solid in the map.
//!
//! A cell is solid when it is occupied (value ≥ [`SOLID_THRESHOLD`], i.e. `100` in a trinary map
//! and ≥ 50 % in a `scale` map) or unknown (`-1`); everything outside the grid is solid too. The
//! laser, the collision test and the clearance all use this one predicate.
//!
//! Geometry is done in the grid frame (metres, axes along the grid), where cell `(ix, iy)` is
//! the square `[ix·r, (ix+1)·r) × [iy·r, (iy+1)·r)`; map-frame points are moved into it with
//! [`SolidMap::to_grid_frame`]. Distances are the same in both frames.
//!
//! Built once per map, it also holds each cell's Chebyshev distance (in cells) to the nearest
//! solid cell or the outside of the grid, which lets the laser skip free space
//! ([`SolidMap::free_cells_around`]).

use nalgebra::Point2;
use wheelchair_core::map::{GridGeometry, OccupancyGrid};

/// Occupancy values at or above this are solid.
pub const SOLID_THRESHOLD: i8 = 50;

/// Edge of a bucket of the boundary-cell index, in cells.
const BUCKET_CELLS: usize = 16;

/// Solid cells of a grid, with an index of the solid cells that border free space.
#[derive(Debug, Clone)]
pub struct SolidMap {
    geometry: GridGeometry,
    solid: Vec<bool>,
    /// per cell, the Chebyshev distance in cells to the nearest solid cell or outside cell
    /// (0 for a solid cell), capped at `u16::MAX`
    free_cells: Vec<u16>,
    /// per bucket, the solid cells with a non-solid 4-neighbour inside the grid
    buckets: Vec<Vec<(u32, u32)>>,
    buckets_x: usize,
    buckets_y: usize,
}

impl SolidMap {
    pub fn new(grid: &OccupancyGrid) -> Self {
        let geometry = grid.geometry;
        let solid: Vec<bool> = grid
            .data
            .iter()
            .map(|&v| !(0..SOLID_THRESHOLD).contains(&v))
            .collect();
        let buckets_x = geometry.width.div_ceil(BUCKET_CELLS).max(1);
        let buckets_y = geometry.height.div_ceil(BUCKET_CELLS).max(1);
        let free_cells = chessboard_distances(&solid, geometry.width, geometry.height);
        let mut map = Self {
            geometry,
            solid,
            free_cells,
            buckets: vec![Vec::new(); buckets_x * buckets_y],
            buckets_x,
            buckets_y,
        };
        for iy in 0..geometry.height {
            for ix in 0..geometry.width {
                let (x, y) = (ix as i64, iy as i64);
                if !map.is_solid(x, y) {
                    continue;
                }
                let borders_free = [(1, 0), (-1, 0), (0, 1), (0, -1)]
                    .into_iter()
                    .any(|(dx, dy)| map.is_inside(x + dx, y + dy) && !map.is_solid(x + dx, y + dy));
                if borders_free {
                    let b = (iy / BUCKET_CELLS) * buckets_x + ix / BUCKET_CELLS;
                    if let Some(bucket) = map.buckets.get_mut(b) {
                        bucket.push((ix as u32, iy as u32));
                    }
                }
            }
        }
        map
    }

    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    pub fn resolution_m(&self) -> f64 {
        self.geometry.resolution_m
    }

    /// Whether a cell index lies in the grid.
    pub fn is_inside(&self, ix: i64, iy: i64) -> bool {
        ix >= 0
            && iy >= 0
            && (ix as usize) < self.geometry.width
            && (iy as usize) < self.geometry.height
    }

    /// Whether a cell is solid; outside the grid is solid.
    pub fn is_solid(&self, ix: i64, iy: i64) -> bool {
        if !self.is_inside(ix, iy) {
            return true;
        }
        self.solid
            .get(iy as usize * self.geometry.width + ix as usize)
            .copied()
            .unwrap_or(true)
    }

    /// The Chebyshev distance in cells from cell `(ix, iy)` to the nearest solid cell, counting
    /// the outside of the grid as solid: `0` for a solid cell and for any cell outside. Every
    /// cell whose index differs from `(ix, iy)` by less than this on both axes is free.
    pub fn free_cells_around(&self, ix: i64, iy: i64) -> u16 {
        if !self.is_inside(ix, iy) {
            return 0;
        }
        self.free_cells
            .get(iy as usize * self.geometry.width + ix as usize)
            .copied()
            .unwrap_or(0)
    }

    /// A map-frame point in the grid frame (metres).
    pub fn to_grid_frame(&self, point_in_world: Point2<f64>) -> Point2<f64> {
        self.geometry.origin.point_in_chair(point_in_world)
    }

    /// A map-frame direction angle in the grid frame.
    pub fn angle_in_grid_frame(&self, angle_in_world_rad: f64) -> f64 {
        angle_in_world_rad - self.geometry.origin.theta
    }

    /// Size of the grid in the grid frame, metres.
    pub fn extent_m(&self) -> (f64, f64) {
        self.geometry.size_m()
    }

    /// Boundary cells in the buckets overlapping the grid-frame box `[min, max]` grown by
    /// `ring` buckets, visiting only the buckets on that ring (Chebyshev distance `ring` from
    /// the box's buckets). Returns `false` when the ring lies wholly outside the grid.
    pub fn for_ring_cells(
        &self,
        min: Point2<f64>,
        max: Point2<f64>,
        ring: usize,
        mut visit: impl FnMut(u32, u32),
    ) -> bool {
        let bucket_m = BUCKET_CELLS as f64 * self.geometry.resolution_m;
        let to_bucket = |v: f64| (v / bucket_m).floor() as i64;
        let (bx0, by0) = (to_bucket(min.x), to_bucket(min.y));
        let (bx1, by1) = (to_bucket(max.x), to_bucket(max.y));
        let r = ring as i64;
        let (x0, x1, y0, y1) = (bx0 - r, bx1 + r, by0 - r, by1 + r);
        let (nx, ny) = (self.buckets_x as i64, self.buckets_y as i64);
        if x1 < 0 || y1 < 0 || x0 >= nx || y0 >= ny {
            return false;
        }
        let mut visit_bucket = |bx: i64, by: i64| {
            if bx >= 0
                && by >= 0
                && bx < nx
                && by < ny
                && let Some(bucket) = self.buckets.get((by * nx + bx) as usize)
            {
                for &(ix, iy) in bucket {
                    visit(ix, iy);
                }
            }
        };
        if r == 0 {
            for by in y0..=y1 {
                for bx in x0..=x1 {
                    visit_bucket(bx, by);
                }
            }
        } else {
            for bx in x0..=x1 {
                visit_bucket(bx, y0);
                visit_bucket(bx, y1);
            }
            for by in (y0 + 1)..y1 {
                visit_bucket(x0, by);
                visit_bucket(x1, by);
            }
        }
        true
    }

    /// Distance that every cell on ring `ring` keeps from the box the ring was built around.
    pub fn ring_lower_bound_m(&self, ring: usize) -> f64 {
        ring.saturating_sub(1) as f64 * BUCKET_CELLS as f64 * self.geometry.resolution_m
    }
}

/// The chessboard distance transform of a `width × height` row-major solid mask, the cells
/// beyond the grid's edge counting as solid: per cell, `min` over solid cells of
/// `max(|Δx|, |Δy|)`. Two raster passes over the 8-neighbourhood (Rosenfeld & Pfaltz), which are
/// exact for this metric; seeded with the distance to the outside, which is itself a valid
/// chessboard distance field, so the passes only lower it where a solid cell is nearer.
fn chessboard_distances(solid: &[bool], width: usize, height: usize) -> Vec<u16> {
    let mut d: Vec<u16> = (0..width * height)
        .map(|i| {
            let (ix, iy) = (i % width, i / width);
            if solid.get(i).copied().unwrap_or(true) {
                return 0;
            }
            let to_outside = (ix + 1).min(iy + 1).min(width - ix).min(height - iy);
            u16::try_from(to_outside).unwrap_or(u16::MAX)
        })
        .collect();
    let at = |d: &[u16], ix: usize, iy: usize| d.get(iy * width + ix).copied().unwrap_or(0);
    // forward: the neighbours already visited are left, up-left, up, up-right
    for iy in 0..height {
        for ix in 0..width {
            let mut best = at(&d, ix, iy);
            if ix > 0 {
                best = best.min(at(&d, ix - 1, iy).saturating_add(1));
            }
            if iy > 0 {
                best = best.min(at(&d, ix, iy - 1).saturating_add(1));
                if ix > 0 {
                    best = best.min(at(&d, ix - 1, iy - 1).saturating_add(1));
                }
                if ix + 1 < width {
                    best = best.min(at(&d, ix + 1, iy - 1).saturating_add(1));
                }
            }
            if let Some(cell) = d.get_mut(iy * width + ix) {
                *cell = best;
            }
        }
    }
    // backward: right, down-right, down, down-left
    for iy in (0..height).rev() {
        for ix in (0..width).rev() {
            let mut best = at(&d, ix, iy);
            if ix + 1 < width {
                best = best.min(at(&d, ix + 1, iy).saturating_add(1));
            }
            if iy + 1 < height {
                best = best.min(at(&d, ix, iy + 1).saturating_add(1));
                if ix + 1 < width {
                    best = best.min(at(&d, ix + 1, iy + 1).saturating_add(1));
                }
                if ix > 0 {
                    best = best.min(at(&d, ix - 1, iy + 1).saturating_add(1));
                }
            }
            if let Some(cell) = d.get_mut(iy * width + ix) {
                *cell = best;
            }
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use wheelchair_core::geometry::Pose;
    use wheelchair_core::map::{OCCUPANCY_FREE, OCCUPANCY_OCCUPIED};

    /// The distance by definition: the nearest solid cell or cell just outside the grid.
    fn brute_force(map: &SolidMap, ix: i64, iy: i64) -> u16 {
        let (w, h) = (map.geometry.width as i64, map.geometry.height as i64);
        let mut best = i64::MAX;
        for y in -1..=h {
            for x in -1..=w {
                if map.is_solid(x, y) {
                    best = best.min((x - ix).abs().max((y - iy).abs()));
                }
            }
        }
        best as u16
    }

    proptest! {
        #[test]
        fn free_cells_around_is_the_chessboard_distance_to_solid_or_outside(
            width in 1usize..24,
            height in 1usize..24,
            density in 0.0f64..0.3,
            seed in any::<u64>(),
        ) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let geometry = GridGeometry { width, height, resolution_m: 0.1, origin: Pose::default() };
            let mut grid = OccupancyGrid::filled(geometry, OCCUPANCY_FREE);
            for v in &mut grid.data {
                if rng.random_bool(density) {
                    *v = OCCUPANCY_OCCUPIED;
                }
            }
            let map = SolidMap::new(&grid);
            for iy in 0..height as i64 {
                for ix in 0..width as i64 {
                    prop_assert_eq!(map.free_cells_around(ix, iy), brute_force(&map, ix, iy));
                }
            }
            prop_assert_eq!(map.free_cells_around(-1, 0), 0);
            prop_assert_eq!(map.free_cells_around(0, height as i64), 0);
        }
    }
}
