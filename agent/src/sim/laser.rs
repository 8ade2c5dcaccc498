//! The virtual laser: a planar scan cast exactly against the solid map (grid DDA, Amanatides &
//! Woo) and the pedestrians (ray–disc intersection), from the sensor's mount on the chair
//! (`Config.laser`: beams, range, field of view, mount pose).
//!
//! Beams are spread evenly over the field of view, centred on the sensor's x axis; a full circle
//! has no duplicated beam at ±π. A beam that hits nothing within range reports
//! `f64::INFINITY`. Ranges are exact distances to the first solid cell's face (or the disc),
//! with no noise. The chair does not see itself.

use nalgebra::{Point2, Vector2};
use wheelchair_core::config::LaserConfig;
use wheelchair_core::geometry::Pose;
use wheelchair_core::sensing::scan::LaserScan;

use super::pedestrians::Disc;
use super::solid_map::SolidMap;

/// The simulated scanner.
#[derive(Debug, Clone)]
pub struct Laser {
    config: LaserConfig,
    angle_min_rad: f64,
    angle_increment_rad: f64,
}

impl Laser {
    pub fn new(config: LaserConfig) -> Self {
        let full_circle = config.field_of_view_rad >= std::f64::consts::TAU - 1e-9;
        let gaps = if full_circle {
            config.beams as f64
        } else {
            (config.beams.max(2) - 1) as f64
        };
        Self {
            config,
            angle_min_rad: -0.5 * config.field_of_view_rad,
            angle_increment_rad: config.field_of_view_rad / gaps,
        }
    }

    /// A scan taken at `stamp_s` with the chair at `chair_pose`.
    pub fn scan(
        &self,
        map: &SolidMap,
        chair_pose: &Pose,
        pedestrians: &[Disc],
        stamp_s: f64,
    ) -> LaserScan {
        let sensor_pose = compose(chair_pose, &self.config.mount);
        let origin = sensor_pose.position();
        let range_m = self.config.range_m;
        // only the pedestrians that a beam could reach
        let near: Vec<Disc> = pedestrians
            .iter()
            .filter(|d| (d.centre - origin).norm() <= range_m + d.radius_m)
            .copied()
            .collect();
        let ranges = (0..self.config.beams)
            .map(|i| {
                let angle =
                    sensor_pose.theta + self.angle_min_rad + self.angle_increment_rad * i as f64;
                let mut hit = cast_ray(map, origin, angle, range_m);
                if near.is_empty() {
                    return hit.unwrap_or(f64::INFINITY);
                }
                let direction = Vector2::new(angle.cos(), angle.sin());
                for d in &near {
                    if let Some(t) = ray_disc(origin, direction, d)
                        && t <= range_m
                        && hit.is_none_or(|h| t < h)
                    {
                        hit = Some(t);
                    }
                }
                hit.unwrap_or(f64::INFINITY)
            })
            .collect();
        LaserScan {
            stamp_s,
            sensor_pose,
            angle_min_rad: self.angle_min_rad,
            angle_increment_rad: self.angle_increment_rad,
            range_max_m: range_m,
            ranges,
        }
    }
}

/// `outer ∘ inner`: the map-frame pose of a frame given in the chair frame.
fn compose(outer: &Pose, inner: &Pose) -> Pose {
    let p = outer.point_in_world(inner.position());
    Pose::new(
        p.x,
        p.y,
        wheelchair_core::geometry::normalize_angle(outer.theta + inner.theta),
    )
}

/// Fewest free cells around the current cell (Chebyshev) for which [`cast_ray`] skips ahead
/// instead of stepping cell by cell: with `n` free cells it skips `n − SKIP_MARGIN_CELLS`
/// cells' length (module docs of [`cast_ray`]), so at least one.
const SKIP_MIN_FREE_CELLS: u16 = 3;
/// What a skip keeps short of the free distance, in cells: the current point may be anywhere
/// in its cell (half a diagonal), and the farthest cell the skipped segment touches may reach
/// half a diagonal beyond the segment; 2 > √2 leaves room for rounding.
const SKIP_MARGIN_CELLS: u16 = 2;

/// Distance along a map-frame ray to the first solid cell (outside the grid is solid), or
/// `None` beyond `max_range_m`. A ray starting in a solid cell hits at 0.
///
/// The result is that of the cell-by-cell traversal (Amanatides & Woo), to the bit: the
/// distance of a hit is the traversal's running sum of per-cell steps, so it is reproduced
/// exactly. Free space is crossed faster by sphere tracing on the map's chessboard distance
/// field ([`SolidMap::free_cells_around`]): with `n` free cells around the current cell, every
/// cell the ray meets over the next `(n − 2)` cell lengths is free (the current point is
/// within half a diagonal of its cell's centre, a cell the segment touches has its centre
/// within half a diagonal of the segment, and a solid centre is at least `n` cells away), so
/// the traversal's state is advanced over that stretch by its running sums alone, without
/// looking at cells. Every skip advances by at least one cell length and is capped at
/// `max_range_m`, so the loop ends; near obstacles it steps exactly as the traversal does.
pub fn cast_ray(
    map: &SolidMap,
    origin_in_world: Point2<f64>,
    angle_in_world_rad: f64,
    max_range_m: f64,
) -> Option<f64> {
    let r = map.resolution_m();
    let o = map.to_grid_frame(origin_in_world);
    let angle = map.angle_in_grid_frame(angle_in_world_rad);
    let (dx, dy) = (angle.cos(), angle.sin());
    // in cell units: position o/r, the ray parameter t stays in metres
    let (gx, gy) = (o.x / r, o.y / r);
    let mut x = Axis::new(gx, dx, r);
    let mut y = Axis::new(gy, dy, r);
    if map.is_solid(x.cell, y.cell) {
        return Some(0.0);
    }
    // ray parameter of the current point, which lies in (the closure of) the current cell
    let mut t_here = 0.0;
    loop {
        let free = map.free_cells_around(x.cell, y.cell);
        if free >= SKIP_MIN_FREE_CELLS {
            let skip_m = f64::from(free - SKIP_MARGIN_CELLS) * r;
            let target = (t_here + skip_m).min(max_range_m);
            // every crossing up to `target` leads into a free cell: take them all
            x.advance_through(target);
            y.advance_through(target);
            if target >= max_range_m {
                // the next crossing is beyond the range and everything before it is free
                return None;
            }
            t_here = target;
            continue;
        }
        // one crossing, the nearer one (y on a tie), as the traversal does
        let t = if x.next_t < y.next_t {
            x.step()
        } else {
            y.step()
        };
        if t > max_range_m {
            return None;
        }
        if map.is_solid(x.cell, y.cell) {
            return Some(t);
        }
        t_here = t;
    }
}

/// One axis of the grid traversal: the current cell index along it, the ray parameter (m) of
/// the next cell boundary it crosses, and the parameter between two such crossings.
#[derive(Debug, Clone, Copy)]
struct Axis {
    cell: i64,
    /// ±1 in the direction of travel, 0 when the ray runs parallel to the axis' boundaries
    step: i64,
    next_t: f64,
    delta_t: f64,
}

impl Axis {
    /// The axis for a ray starting at grid coordinate `g` (cells) with direction component
    /// `d`, on cells of `r` metres. A zero component (either sign) never crosses.
    fn new(g: f64, d: f64, r: f64) -> Self {
        let cell = g.floor() as i64;
        let (step, next_t, delta_t) = if d > 0.0 {
            (1, ((cell + 1) as f64 - g) * r / d, r / d)
        } else if d < 0.0 {
            (-1, (cell as f64 - g) * r / d, -r / d)
        } else {
            (0, f64::INFINITY, f64::INFINITY)
        };
        Self {
            cell,
            step,
            next_t,
            delta_t,
        }
    }

    /// Crosses the next boundary; returns its ray parameter.
    fn step(&mut self) -> f64 {
        self.cell += self.step;
        let t = self.next_t;
        self.next_t += self.delta_t;
        t
    }

    /// Crosses every boundary at a parameter up to `t` (the same running sums as [`Axis::step`]).
    /// Ends: `delta_t ≥ r > 0`, so `next_t` grows past any finite `t`.
    fn advance_through(&mut self, t: f64) {
        while self.next_t <= t {
            self.cell += self.step;
            self.next_t += self.delta_t;
        }
    }
}

/// Distance along a unit ray to a disc, `0` from inside it, `None` when it misses.
pub fn ray_disc(origin: Point2<f64>, direction: Vector2<f64>, disc: &Disc) -> Option<f64> {
    let oc = origin - disc.centre;
    let c = oc.norm_squared() - disc.radius_m * disc.radius_m;
    if c <= 0.0 {
        return Some(0.0);
    }
    let b = oc.dot(&direction);
    let discriminant = b * b - c;
    if discriminant < 0.0 {
        return None;
    }
    let t = -b - discriminant.sqrt();
    (t >= 0.0).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use wheelchair_core::config::Config;
    use wheelchair_core::map::world::{WorldSpec, rasterize};
    use wheelchair_core::map::{GridGeometry, OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OccupancyGrid};

    /// The cell-by-cell traversal `cast_ray` must reproduce to the bit: the implementation
    /// before free space was skipped, kept verbatim.
    fn cast_ray_reference(
        map: &SolidMap,
        origin_in_world: Point2<f64>,
        angle_in_world_rad: f64,
        max_range_m: f64,
    ) -> Option<f64> {
        let r = map.resolution_m();
        let o = map.to_grid_frame(origin_in_world);
        let angle = map.angle_in_grid_frame(angle_in_world_rad);
        let (dx, dy) = (angle.cos(), angle.sin());
        let (gx, gy) = (o.x / r, o.y / r);
        let (mut ix, mut iy) = (gx.floor() as i64, gy.floor() as i64);
        if map.is_solid(ix, iy) {
            return Some(0.0);
        }
        let axis = |g: f64, i: i64, d: f64| -> (i64, f64, f64) {
            if d > 0.0 {
                (1, ((i + 1) as f64 - g) * r / d, r / d)
            } else if d < 0.0 {
                (-1, (i as f64 - g) * r / d, -r / d)
            } else {
                (0, f64::INFINITY, f64::INFINITY)
            }
        };
        let (step_x, mut next_x, delta_x) = axis(gx, ix, dx);
        let (step_y, mut next_y, delta_y) = axis(gy, iy, dy);
        loop {
            let t = if next_x < next_y {
                ix += step_x;
                let t = next_x;
                next_x += delta_x;
                t
            } else {
                iy += step_y;
                let t = next_y;
                next_y += delta_y;
                t
            };
            if t > max_range_m {
                return None;
            }
            if map.is_solid(ix, iy) {
                return Some(t);
            }
        }
    }

    /// A random grid: free, with solid cells at `density` and a few solid blocks, so that rays
    /// both cross long free stretches and graze obstacles.
    /// `resolution_m` a power of two makes cell corners exact in both frames.
    fn random_map(
        width: usize,
        height: usize,
        resolution_m: f64,
        density: f64,
        rotation: f64,
        seed: u64,
    ) -> SolidMap {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let geometry = GridGeometry {
            width,
            height,
            resolution_m,
            origin: Pose::new(0.0, 0.0, rotation),
        };
        let mut grid = OccupancyGrid::filled(geometry, OCCUPANCY_FREE);
        for v in &mut grid.data {
            if rng.random_bool(density) {
                *v = OCCUPANCY_OCCUPIED;
            }
        }
        for _ in 0..rng.random_range(0..4) {
            let (x0, y0) = (rng.random_range(0..width), rng.random_range(0..height));
            let (bw, bh) = (rng.random_range(1..12), rng.random_range(1..12));
            for y in y0..(y0 + bh).min(height) {
                for x in x0..(x0 + bw).min(width) {
                    grid.data[y * width + x] = -1;
                }
            }
        }
        SolidMap::new(&grid)
    }

    /// A grid-frame point, in cells, moved to the map frame.
    fn world_point(map: &SolidMap, gx: f64, gy: f64) -> Point2<f64> {
        let r = map.resolution_m();
        map.geometry()
            .origin
            .point_in_world(Point2::new(gx * r, gy * r))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Same hits, to the bit, as the cell-by-cell traversal: random grids, origins
        /// anywhere (cell corners and edges included), any angle or one along an axis or a
        /// diagonal of the grid, ranges short, long and unbounded.
        #[test]
        fn cast_ray_matches_the_cell_by_cell_traversal(
            width in 1usize..160,
            height in 1usize..160,
            resolution_m in prop_oneof![Just(0.05), Just(0.125)],
            density in prop_oneof![Just(0.0), 0.0f64..0.02, 0.0f64..0.3],
            rotation in prop_oneof![Just(0.0), Just(std::f64::consts::FRAC_PI_2), -3.2f64..3.2],
            seed in any::<u64>(),
            origins in prop::collection::vec(
                (0.0f64..1.0, 0.0f64..1.0, 0u8..4, 0u8..4), 1..6),
            angles in prop::collection::vec(prop_oneof![
                (0i32..8).prop_map(|k| f64::from(k) * std::f64::consts::FRAC_PI_4),
                (0i32..8).prop_map(|k| -f64::from(k) * std::f64::consts::FRAC_PI_4),
                Just(-0.0),
                -7.0f64..7.0,
            ], 1..24),
            max_range_m in prop_oneof![Just(f64::INFINITY), Just(8.0), 0.0f64..12.0],
        ) {
            let map = random_map(width, height, resolution_m, density, rotation, seed);
            for &(fx, fy, snap_x, snap_y) in &origins {
                // per axis: 0 anywhere; 1 on a cell boundary (both: a corner); 2 a cell's
                // centre line; 3 anywhere, the grid's outside included
                let place = |f: f64, snap: u8, n: usize| match snap {
                    0 => f * n as f64,
                    1 => (f * n as f64).floor(),
                    2 => (f * n as f64).floor() + 0.5,
                    _ => f * n as f64 * 1.2 - 0.1 * n as f64,
                };
                let (gx, gy) = (place(fx, snap_x, width), place(fy, snap_y, height));
                let origin = world_point(&map, gx, gy);
                for &a in &angles {
                    let angle = a + rotation;
                    let got = cast_ray(&map, origin, angle, max_range_m);
                    let want = cast_ray_reference(&map, origin, angle, max_range_m);
                    prop_assert_eq!(
                        got.map(f64::to_bits), want.map(f64::to_bits),
                        "origin ({}, {}) cells, angle {}: {:?} vs {:?}", gx, gy, angle, got, want
                    );
                }
            }
        }
    }

    #[test]
    fn rays_along_axes_and_diagonals_through_corners_match_the_traversal() {
        // exact corners, axis-aligned and 45° rays, in the grid frame (no rotation) and with
        // -0.0 direction components: the case that once made a block-skipping cast loop
        for resolution_m in [0.05, 0.125] {
            let map = random_map(120, 90, resolution_m, 0.01, 0.0, 7);
            for iy in 0..=90 {
                for ix in (0..=120).step_by(7) {
                    let origin = world_point(&map, f64::from(ix), f64::from(iy));
                    for k in -8..=8 {
                        let angle = f64::from(k) * std::f64::consts::FRAC_PI_4;
                        for range in [0.0, 0.05, 1.0, 8.0, f64::INFINITY] {
                            let got = cast_ray(&map, origin, angle, range);
                            let want = cast_ray_reference(&map, origin, angle, range);
                            assert_eq!(
                                got.map(f64::to_bits),
                                want.map(f64::to_bits),
                                "{ix} {iy} {k}"
                            );
                        }
                    }
                }
            }
        }
    }

    fn room_with_wall_at_x5() -> SolidMap {
        let spec = WorldSpec {
            size_m: [10.0, 6.0],
            resolution_m: 0.05,
            walls: vec![[[5.0, 0.0], [5.0, 6.0]]],
            boxes: vec![],
            polygons: vec![],
            wall_thickness_m: 0.1,
        };
        SolidMap::new(&rasterize(&spec).expect("valid"))
    }

    #[test]
    fn beam_hits_the_wall_face_at_its_exact_distance() {
        let map = room_with_wall_at_x5();
        // wall face at 4.95
        let d = cast_ray(&map, Point2::new(2.0, 3.0), 0.0, 8.0).expect("hit");
        assert!((d - 2.95).abs() < 1e-9, "{d}");
        // 60° up: the face is 2.95 / cos 60° away
        let d = cast_ray(&map, Point2::new(2.0, 0.3), 60f64.to_radians(), 8.0).expect("hit");
        assert!((d - 5.9).abs() < 1e-9, "{d}");
        // backwards to the border's inner face at x = 0.1
        let d = cast_ray(&map, Point2::new(2.0, 3.0), std::f64::consts::PI, 8.0).expect("hit");
        assert!((d - 1.9).abs() < 1e-9, "{d}");
        // beyond range
        assert_eq!(cast_ray(&map, Point2::new(2.0, 3.0), 0.0, 2.9), None);
    }

    #[test]
    fn unknown_and_outside_block_the_beam() {
        let geometry = GridGeometry {
            width: 20,
            height: 1,
            resolution_m: 0.1,
            origin: Pose::new(0.0, 0.0, 0.0),
        };
        let mut grid = OccupancyGrid::filled(geometry, OCCUPANCY_FREE);
        grid.data[10] = -1;
        let map = SolidMap::new(&grid);
        let d = cast_ray(&map, Point2::new(0.05, 0.05), 0.0, 8.0).expect("hit");
        assert!((d - 0.95).abs() < 1e-9);
        // off the end of the grid
        let d = cast_ray(&map, Point2::new(1.55, 0.05), 0.0, 8.0).expect("hit");
        assert!((d - 0.45).abs() < 1e-9);
        grid.data[10] = OCCUPANCY_FREE;
        grid.data[3] = OCCUPANCY_OCCUPIED;
        let map = SolidMap::new(&grid);
        let d = cast_ray(&map, Point2::new(1.05, 0.05), std::f64::consts::PI, 8.0).expect("hit");
        assert!((d - 0.65).abs() < 1e-9);
    }

    #[test]
    fn rotated_grid_origin_is_respected() {
        // a 10 × 10 grid turned 90°: its cells span map x ∈ [−1, 0], y ∈ [0, 1]
        let geometry = GridGeometry {
            width: 10,
            height: 10,
            resolution_m: 0.1,
            origin: Pose::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        };
        let map = SolidMap::new(&OccupancyGrid::filled(geometry, OCCUPANCY_FREE));
        let d = cast_ray(
            &map,
            Point2::new(-0.5, 0.3),
            std::f64::consts::FRAC_PI_2,
            8.0,
        )
        .expect("hit");
        assert!((d - 0.7).abs() < 1e-9, "{d}");
    }

    #[test]
    fn scan_sees_a_pedestrian_in_front_of_the_wall() {
        let map = room_with_wall_at_x5();
        let laser = Laser::new(Config::default().laser);
        let pose = Pose::new(2.0, 3.0, 0.0);
        let walker = [Disc {
            centre: Point2::new(3.0, 3.0),
            radius_m: 0.25,
        }];
        let scan = laser.scan(&map, &pose, &walker, 1.5);
        assert_eq!(scan.ranges.len(), 720);
        assert!((scan.stamp_s - 1.5).abs() < 1e-12);
        // beam 360 points straight ahead (angle_min = −π, 0.5° apart)
        assert!(scan.beam_angle(360).abs() < 1e-12);
        assert!(
            (scan.ranges[360] - 0.75).abs() < 1e-9,
            "{}",
            scan.ranges[360]
        );
        // a beam 30° off misses the disc and hits the wall
        let i = 360 + 60;
        let expected = 2.95 / 30f64.to_radians().cos();
        assert!((scan.ranges[i] - expected).abs() < 1e-9);
        // every beam hits something inside the 10 × 6 room
        assert!(scan.ranges.iter().all(|r| scan.is_hit(*r)));
        // ray–disc from inside and behind
        let d = walker[0];
        assert_eq!(
            ray_disc(Point2::new(3.1, 3.0), Vector2::new(1.0, 0.0), &d),
            Some(0.0)
        );
        assert_eq!(
            ray_disc(Point2::new(4.0, 3.0), Vector2::new(1.0, 0.0), &d),
            None
        );
    }

    #[test]
    fn mount_offset_moves_the_origin() {
        let map = room_with_wall_at_x5();
        let mut config = Config::default().laser;
        config.mount = Pose::new(0.3, 0.0, 0.0);
        let scan = Laser::new(config).scan(&map, &Pose::new(2.0, 3.0, 0.0), &[], 0.0);
        assert!((scan.ranges[360] - 2.65).abs() < 1e-9);
        assert!((scan.sensor_pose.x - 2.3).abs() < 1e-12);
    }
}
