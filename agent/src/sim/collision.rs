//! True collisions and clearance, measured with the *unpadded* footprint (SPEC §9: the "gap").
//!
//! - **Collision**: the footprint polygon overlaps the interior of a solid map cell (see
//!   [`super::solid_map`]) or a pedestrian disc. Exact: polygon against cell squares, polygon
//!   against discs; merely touching does not count.
//! - **Clearance**: the distance from the footprint to the nearest solid cell, pedestrian or the
//!   edge of the grid, capped at [`CLEARANCE_CAP_M`]. Exact (vertex–edge distances between the
//!   convex footprint and cell squares); it only visits the solid cells that border free space,
//!   bucket ring by bucket ring outward from the chair, and stops as soon as no farther ring can
//!   hold anything nearer, so it costs microseconds near walls and stays bounded in open space.

use nalgebra::Point2;
use wheelchair_core::footprint::Footprint;
use wheelchair_core::geometry::Pose;
use wheelchair_core::map::world::polygon_overlaps_box;

use super::pedestrians::Disc;
use super::solid_map::SolidMap;

/// Clearances beyond this are reported as this, metres. 2 m is well beyond anything the safety
/// layers react to (the inflation radius is 0.55 m), and the search it bounds runs on every
/// tick: in an open room a 5 m cap made it the simulator's costliest step.
pub const CLEARANCE_CAP_M: f64 = 2.0;

/// What the footprint touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contact {
    Map,
    Pedestrian,
}

impl Contact {
    pub fn as_str(self) -> &'static str {
        match self {
            Contact::Map => "map",
            Contact::Pedestrian => "pedestrian",
        }
    }
}

/// The footprint's vertices at `pose`, in the map's grid frame.
pub fn footprint_in_grid(map: &SolidMap, footprint: &Footprint, pose: &Pose) -> Vec<Point2<f64>> {
    footprint
        .vertices_at(pose)
        .map(|p| map.to_grid_frame(p))
        .collect()
}

/// Whether the footprint at `pose` overlaps a solid cell or a pedestrian (map first).
pub fn contact(
    map: &SolidMap,
    footprint: &Footprint,
    pose: &Pose,
    pedestrians: &[Disc],
) -> Option<Contact> {
    let polygon = footprint_in_grid(map, footprint, pose);
    if overlaps_map(map, &polygon) {
        return Some(Contact::Map);
    }
    pedestrians
        .iter()
        .any(|d| {
            let centre = map.to_grid_frame(d.centre);
            point_polygon_distance(&polygon, centre) < d.radius_m
        })
        .then_some(Contact::Pedestrian)
}

/// Whether a grid-frame convex polygon overlaps the interior of a solid cell or leaves the grid.
pub fn overlaps_map(map: &SolidMap, polygon: &[Point2<f64>]) -> bool {
    let r = map.resolution_m();
    let (min, max) = bounds(polygon);
    let (ix0, iy0) = ((min.x / r).floor() as i64, (min.y / r).floor() as i64);
    let (ix1, iy1) = ((max.x / r).ceil() as i64 - 1, (max.y / r).ceil() as i64 - 1);
    for iy in iy0..=iy1 {
        for ix in ix0..=ix1 {
            if map.is_solid(ix, iy) {
                let lo = Point2::new(ix as f64 * r, iy as f64 * r);
                let hi = Point2::new(lo.x + r, lo.y + r);
                if polygon_overlaps_box(polygon, lo, hi) {
                    return true;
                }
            }
        }
    }
    false
}

/// Gap between the footprint at `pose` and the nearest obstacle, capped at
/// [`CLEARANCE_CAP_M`]; `0` when in contact.
pub fn clearance_m(
    map: &SolidMap,
    footprint: &Footprint,
    pose: &Pose,
    pedestrians: &[Disc],
) -> f64 {
    let polygon = footprint_in_grid(map, footprint, pose);
    if overlaps_map(map, &polygon) {
        return 0.0;
    }
    let mut best = CLEARANCE_CAP_M;
    for d in pedestrians {
        let centre = map.to_grid_frame(d.centre);
        best = best.min((point_polygon_distance(&polygon, centre) - d.radius_m).max(0.0));
    }
    // the edge of the grid (outside is solid)
    let (w, h) = map.extent_m();
    for v in &polygon {
        best = best.min(v.x.min(w - v.x).min(v.y).min(h - v.y).max(0.0));
    }
    let (min, max) = bounds(&polygon);
    let r = map.resolution_m();
    for ring in 0.. {
        if map.ring_lower_bound_m(ring) >= best {
            break;
        }
        let inside = map.for_ring_cells(min, max, ring, |ix, iy| {
            let lo = Point2::new(ix as f64 * r, iy as f64 * r);
            let hi = Point2::new(lo.x + r, lo.y + r);
            if box_gap_lower_bound(min, max, lo, hi) >= best + PRUNE_SLACK_M {
                // cannot be nearer: `best` would stay as it is
                return;
            }
            best = best.min(polygon_box_distance(&polygon, lo, hi));
        });
        if !inside {
            break;
        }
    }
    best
}

/// How far beyond the best distance so far a cell's cheap lower bound must lie for the cell to
/// be skipped, m: far more than the rounding of either computation, so a skipped cell could
/// never have lowered the clearance, and the result is the same as without skipping.
const PRUNE_SLACK_M: f64 = 1e-9;

/// A lower bound of the distance between anything inside the box `[min, max]` and the box
/// `[lo, hi]`: the larger of the gaps along x and along y (0 when they overlap).
fn box_gap_lower_bound(
    min: Point2<f64>,
    max: Point2<f64>,
    lo: Point2<f64>,
    hi: Point2<f64>,
) -> f64 {
    let gap_x = (lo.x - max.x).max(min.x - hi.x).max(0.0);
    let gap_y = (lo.y - max.y).max(min.y - hi.y).max(0.0);
    gap_x.max(gap_y)
}

fn bounds(polygon: &[Point2<f64>]) -> (Point2<f64>, Point2<f64>) {
    let mut min = Point2::new(f64::INFINITY, f64::INFINITY);
    let mut max = Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in polygon {
        min = Point2::new(min.x.min(p.x), min.y.min(p.y));
        max = Point2::new(max.x.max(p.x), max.y.max(p.y));
    }
    (min, max)
}

/// Distance from a point to a segment.
pub fn point_segment_distance(p: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> f64 {
    let ab = b - a;
    let length_sq = ab.norm_squared();
    let s = if length_sq > 0.0 {
        ((p - a).dot(&ab) / length_sq).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * s)).norm()
}

/// Distance from a point to a convex polygon (counter-clockwise), `0` inside.
pub fn point_polygon_distance(polygon: &[Point2<f64>], p: Point2<f64>) -> f64 {
    let n = polygon.len();
    let mut inside = true;
    let mut best = f64::INFINITY;
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        let (e, q) = (b - a, p - a);
        if e.x * q.y - e.y * q.x < 0.0 {
            inside = false;
        }
        best = best.min(point_segment_distance(p, a, b));
    }
    if inside { 0.0 } else { best }
}

/// Distance from a point to an axis-aligned box, `0` inside.
fn point_box_distance(p: Point2<f64>, lo: Point2<f64>, hi: Point2<f64>) -> f64 {
    let dx = (lo.x - p.x).max(0.0).max(p.x - hi.x);
    let dy = (lo.y - p.y).max(0.0).max(p.y - hi.y);
    dx.hypot(dy)
}

/// Distance between a convex polygon and a box that do not overlap: for disjoint convex shapes
/// the nearest pair always involves a vertex of one of them.
fn polygon_box_distance(polygon: &[Point2<f64>], lo: Point2<f64>, hi: Point2<f64>) -> f64 {
    let from_polygon = polygon
        .iter()
        .map(|&v| point_box_distance(v, lo, hi))
        .fold(f64::INFINITY, f64::min);
    let corners = [lo, Point2::new(hi.x, lo.y), hi, Point2::new(lo.x, hi.y)];
    corners
        .iter()
        .map(|&c| point_polygon_distance(polygon, c))
        .fold(from_polygon, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use wheelchair_core::map::world::{BoxSpec, WorldSpec, rasterize};

    fn room(walls: Vec<[[f64; 2]; 2]>, boxes: Vec<BoxSpec>) -> SolidMap {
        let spec = WorldSpec {
            size_m: [10.0, 6.0],
            resolution_m: 0.05,
            walls,
            boxes,
            polygons: vec![],
            wall_thickness_m: 0.1,
        };
        SolidMap::new(&rasterize(&spec).expect("valid"))
    }

    fn chair() -> Footprint {
        Footprint::rectangle(-0.24, 0.48, -0.25, 0.25).expect("valid")
    }

    #[test]
    fn clearance_to_a_wall_ahead_is_exact() {
        // wall face at x = 4.95 (wall x ∈ [4.95, 5.05])
        let map = room(vec![[[5.0, 1.0], [5.0, 5.0]]], vec![]);
        let pose = Pose::new(4.0, 3.0, 0.0);
        // front at 4.48 → gap 0.47
        let gap = clearance_m(&map, &chair(), &pose, &[]);
        assert!((gap - 0.47).abs() < 1e-9, "gap {gap}");
        assert_eq!(contact(&map, &chair(), &pose, &[]), None);
        let short = Pose::new(4.47 - 1e-7, 3.0, 0.0);
        assert_eq!(contact(&map, &chair(), &short, &[]), None);
        // 1 µm into the wall's first cell is a contact (conservative)
        let into = Pose::new(4.47 + 1e-6, 3.0, 0.0);
        assert_eq!(contact(&map, &chair(), &into, &[]), Some(Contact::Map));
        assert!(clearance_m(&map, &chair(), &into, &[]).abs() < 1e-12);
    }

    #[test]
    fn rotated_corner_strikes_a_wall_beside_the_chair() {
        // wall face at y = 3.45; the chair's left side at y = 3.25 (0.2 m gap)
        let map = room(vec![[[1.0, 3.5], [9.0, 3.5]]], vec![]);
        let pose = Pose::new(5.0, 3.0, 0.0);
        let gap = clearance_m(&map, &chair(), &pose, &[]);
        assert!((gap - 0.2).abs() < 1e-9, "gap {gap}");
        // turned 45° the front-left corner (0.48, 0.25) reaches y = 3 + 0.516
        let turned = Pose::new(5.0, 3.0, std::f64::consts::FRAC_PI_4);
        assert_eq!(contact(&map, &chair(), &turned, &[]), Some(Contact::Map));
    }

    #[test]
    fn rotated_box_distance_is_vertex_to_edge() {
        // a box rotated 45° with its corner pointing at the chair's front edge
        let half_diag = 0.5 * 2f64.sqrt() * 0.4;
        let map = room(
            vec![],
            vec![BoxSpec {
                center: [5.0 + half_diag, 3.0],
                size: [0.4, 0.4],
                yaw: std::f64::consts::FRAC_PI_4,
            }],
        );
        // the corner at x = 5.0 lies in the cell [5.0, 5.05): the nearest solid cell face is 5.0
        let pose = Pose::new(4.0, 3.0, 0.0);
        let gap = clearance_m(&map, &chair(), &pose, &[]);
        assert!((gap - 0.52).abs() < 1e-9, "gap {gap}");
    }

    #[test]
    fn pedestrian_contact_and_clearance() {
        let map = room(vec![], vec![]);
        let pose = Pose::new(5.0, 3.0, 0.0);
        let near = [Disc {
            centre: Point2::new(5.48 + 0.25 + 0.3, 3.0),
            radius_m: 0.25,
        }];
        assert!((clearance_m(&map, &chair(), &pose, &near) - 0.3).abs() < 1e-9);
        assert_eq!(contact(&map, &chair(), &pose, &near), None);
        let on = [Disc {
            centre: Point2::new(5.0, 3.0 + 0.25 + 0.2),
            radius_m: 0.25,
        }];
        assert_eq!(
            contact(&map, &chair(), &pose, &on),
            Some(Contact::Pedestrian)
        );
        // diagonal to the corner (0.48, 0.25)
        let corner = [Disc {
            centre: Point2::new(5.48 + 0.3, 3.25 + 0.4),
            radius_m: 0.25,
        }];
        assert!((clearance_m(&map, &chair(), &pose, &corner) - 0.25).abs() < 1e-9);
    }

    #[test]
    fn open_space_clearance_is_capped_and_brute_force_agrees() {
        let spec = WorldSpec {
            size_m: [30.0, 30.0],
            resolution_m: 0.1,
            walls: vec![],
            boxes: vec![BoxSpec {
                center: [12.0, 13.0],
                size: [1.0, 0.5],
                yaw: 0.3,
            }],
            polygons: vec![],
            wall_thickness_m: 0.1,
        };
        let grid = rasterize(&spec).expect("valid");
        let map = SolidMap::new(&grid);
        let far = Pose::new(22.0, 22.0, 0.0);
        assert!((clearance_m(&map, &chair(), &far, &[]) - CLEARANCE_CAP_M).abs() < 1e-12);
        // brute force over every solid cell at a few poses
        for pose in [
            Pose::new(10.0, 11.0, 0.4),
            Pose::new(14.0, 13.0, 2.0),
            Pose::new(1.0, 1.0, 0.0),
        ] {
            let polygon = footprint_in_grid(&map, &chair(), &pose);
            let mut brute = CLEARANCE_CAP_M;
            for iy in 0..grid.geometry.height {
                for ix in 0..grid.geometry.width {
                    if map.is_solid(ix as i64, iy as i64) {
                        let lo = Point2::new(ix as f64 * 0.1, iy as f64 * 0.1);
                        let hi = Point2::new(lo.x + 0.1, lo.y + 0.1);
                        brute = brute.min(polygon_box_distance(&polygon, lo, hi));
                    }
                }
            }
            let fast = clearance_m(&map, &chair(), &pose, &[]);
            assert!((fast - brute).abs() < 1e-9, "{pose:?}: {fast} vs {brute}");
        }
    }
}
