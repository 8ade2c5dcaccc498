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
                let direction = Vector2::new(angle.cos(), angle.sin());
                let mut hit = cast_ray(map, origin, angle, range_m);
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

/// Distance along a map-frame ray to the first solid cell (outside the grid is solid), or
/// `None` beyond `max_range_m`. A ray starting in a solid cell hits at 0.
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
    use wheelchair_core::config::Config;
    use wheelchair_core::map::world::{WorldSpec, rasterize};
    use wheelchair_core::map::{GridGeometry, OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OccupancyGrid};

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
