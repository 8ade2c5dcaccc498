//! The sector detector of the object search (SPEC §15, thesis §5.7's virtual detector): what
//! it sees from a pose — the cells within its range and field of view that no occupied cell of
//! a map hides — and the simulated detection of an object from the true map, with the random
//! draw supplied by the caller so that the simulator stays deterministic.
//!
//! The belief's Bayes update ([`super::belief`]) and the simulated truth use the same
//! [`visible_cells`], so on a known map the model the chair reasons with is exactly the world.

use nalgebra::Point2;

use super::config::DetectorConfig;
use crate::costmap::raytrace::traverse_segment;
use crate::geometry::Pose;
use crate::map::{GridGeometry, OccupancyGrid};

/// Whether an occupancy value hides what lies behind it: an occupied cell as the static layer
/// reads it (≥ 100, or another negative value than unknown's −1). Unknown cells do not: the
/// detector sees into space the map has not yet recorded.
pub fn is_occluding(value: i8) -> bool {
    value != -1 && (value as u8) >= 100
}

/// One observation of the detector: where it looked from and whether it reported the object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// when the observation was made, s
    pub stamp_s: f64,
    /// the detector's pose in the map frame (the chair's, the detector looks along its heading)
    pub pose: Pose,
    /// whether the detector reported the object
    pub detected: bool,
}

/// The angular step of a fan of rays that leaves no gap wider than `cell_m` at `range_m`.
pub(crate) fn ray_step_rad(cell_m: f64, range_m: f64) -> f64 {
    0.9 * cell_m / range_m.max(cell_m)
}

/// Casts one ray from `from` at `angle` up to `range_m` over the cells of `map`, calling
/// `visit(ix, iy, index)` for each cell it passes through before the first occluding one (which
/// is not visited). Stops at the edge of the grid.
pub(crate) fn cast_ray(
    map: &OccupancyGrid,
    from: Point2<f64>,
    angle: f64,
    range_m: f64,
    mut visit: impl FnMut(usize, usize, usize),
) {
    let g = &map.geometry;
    let to = Point2::new(
        from.x + range_m * angle.cos(),
        from.y + range_m * angle.sin(),
    );
    let (x0, y0) = g.grid_coords(from);
    let (x1, y1) = g.grid_coords(to);
    traverse_segment(x0, y0, x1, y1, |cx, cy| {
        if cx < 0 || cy < 0 || cx as usize >= g.width || cy as usize >= g.height {
            return false;
        }
        let (cx, cy) = (cx as usize, cy as usize);
        let i = g.index(cx, cy);
        if is_occluding(map.data[i]) {
            return false;
        }
        visit(cx, cy, i);
        true
    });
}

/// The cells of `map` (row-major indices, ascending, each once) the detector sees from `pose`:
/// a fan of rays over its field of view, one every [`ray_step_rad`] of a cell at full range,
/// each ending at its first occluding cell or at the range.
pub fn visible_cells(detector: &DetectorConfig, map: &OccupancyGrid, pose: &Pose) -> Vec<usize> {
    let mut cells = Vec::new();
    if !pose.is_finite() {
        return cells;
    }
    let step = ray_step_rad(map.geometry.resolution_m, detector.range_m);
    let fov = detector.fov_rad.min(std::f64::consts::TAU);
    let rays = (fov / step).ceil().max(1.0) as usize;
    // a full turn: rays every `fov / rays`, the last one short of the first; a sector: both edges
    let (first, spacing) = if fov >= std::f64::consts::TAU - 1e-9 {
        (pose.theta, fov / rays as f64)
    } else {
        (pose.theta - fov / 2.0, fov / rays as f64)
    };
    let count = if fov >= std::f64::consts::TAU - 1e-9 {
        rays
    } else {
        rays + 1
    };
    let from = pose.position();
    for k in 0..count {
        let angle = first + spacing * k as f64;
        cast_ray(map, from, angle, detector.range_m, |_, _, i| cells.push(i));
    }
    cells.sort_unstable();
    cells.dedup();
    cells
}

/// The cell of a point, as a row-major index.
pub fn cell_index(geometry: &GridGeometry, point: Point2<f64>) -> Option<usize> {
    geometry
        .cell_of(point)
        .map(|(ix, iy)| geometry.index(ix, iy))
}

/// Whether the detector at `pose` has the object at `object` in view on the true `map`.
pub fn sees(
    detector: &DetectorConfig,
    map: &OccupancyGrid,
    pose: &Pose,
    object: Point2<f64>,
) -> bool {
    let Some(cell) = cell_index(&map.geometry, object) else {
        return false;
    };
    visible_cells(detector, map, pose)
        .binary_search(&cell)
        .is_ok()
}

/// The simulated detector's report: with the object in view, a detection when `draw <
/// p_detect`; out of view, a false alarm when `draw < p_false_alarm`. `draw` is uniform in
/// `[0, 1)`, from the caller's random stream.
pub fn simulate(
    detector: &DetectorConfig,
    map: &OccupancyGrid,
    pose: &Pose,
    object: Point2<f64>,
    draw: f64,
) -> bool {
    if sees(detector, map, pose, object) {
        draw < detector.p_detect
    } else {
        draw < detector.p_false_alarm
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::OCCUPANCY_OCCUPIED;

    pub(crate) fn room(width: usize, height: usize) -> OccupancyGrid {
        OccupancyGrid::filled(
            GridGeometry {
                width,
                height,
                resolution_m: 0.1,
                origin: Pose::new(0.0, 0.0, 0.0),
            },
            0,
        )
    }

    fn detector() -> DetectorConfig {
        DetectorConfig {
            fov_rad: std::f64::consts::FRAC_PI_2,
            range_m: 2.0,
            p_detect: 0.9,
            p_false_alarm: 0.01,
        }
    }

    #[test]
    fn sees_ahead_within_range_and_field_of_view_only() {
        let map = room(60, 60);
        let pose = Pose::new(3.0, 3.0, 0.0);
        let d = detector();
        assert!(sees(&d, &map, &pose, Point2::new(4.5, 3.0)));
        assert!(
            sees(&d, &map, &pose, Point2::new(4.0, 3.9)),
            "45° off, inside the 90° sector"
        );
        assert!(
            !sees(&d, &map, &pose, Point2::new(5.5, 3.0)),
            "beyond range"
        );
        assert!(!sees(&d, &map, &pose, Point2::new(2.0, 3.0)), "behind");
        assert!(
            !sees(&d, &map, &pose, Point2::new(3.3, 4.5)),
            "outside the sector"
        );
        // every visible cell centre is within range (plus a cell) and the sector
        for i in visible_cells(&d, &map, &pose) {
            let (ix, iy) = map.geometry.cell(i);
            let c = map.geometry.cell_center(ix, iy);
            let (dx, dy) = (c.x - 3.0, c.y - 3.0);
            assert!(dx.hypot(dy) <= 2.0 + 0.15);
            // a ray touched the cell: its centre is within half a diagonal of the sector
            let slack = (0.0708 / dx.hypot(dy)).min(1.0).asin();
            assert!(dy.atan2(dx).abs() <= std::f64::consts::FRAC_PI_4 + slack + 1e-9);
        }
    }

    #[test]
    fn a_wall_hides_what_is_behind_it() {
        let mut map = room(60, 60);
        for iy in 0..60 {
            let i = map.geometry.index(40, iy);
            map.data[i] = OCCUPANCY_OCCUPIED;
        }
        let pose = Pose::new(3.0, 3.0, 0.0);
        let d = detector();
        assert!(sees(&d, &map, &pose, Point2::new(3.9, 3.0)));
        assert!(
            !sees(&d, &map, &pose, Point2::new(4.05, 3.0)),
            "the wall cell itself"
        );
        assert!(
            !sees(&d, &map, &pose, Point2::new(4.5, 3.0)),
            "behind the wall"
        );
        let visible = visible_cells(&d, &map, &pose);
        assert!(visible.iter().all(|&i| map.geometry.cell(i).0 < 40));
    }

    #[test]
    fn simulated_reports_follow_the_draw() {
        let map = room(60, 60);
        let pose = Pose::new(3.0, 3.0, 0.0);
        let d = detector();
        let seen = Point2::new(4.0, 3.0);
        let hidden = Point2::new(1.0, 3.0);
        assert!(simulate(&d, &map, &pose, seen, 0.89));
        assert!(!simulate(&d, &map, &pose, seen, 0.91));
        assert!(simulate(&d, &map, &pose, hidden, 0.005));
        assert!(!simulate(&d, &map, &pose, hidden, 0.02));
    }
}
