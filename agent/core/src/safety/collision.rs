//! Collision queries for the emergency layer (SPEC §4, last item).
//!
//! A pose is in collision when the footprint's cost is lethal (or unknown, when unknown space
//! counts as an obstacle), or when a current laser point lies inside the footprint polygon
//! (exact test with parry2d). [`CollisionWorld`] is the one question the emergency layer asks,
//! so it can be tested against hand-made worlds, with the margins a clear pose leaves before the
//! next pose along an arc needs asking again: one for the map ([`Obstacles::margin_after_clear`])
//! and one for the laser points ([`LaserPoints::clearance`]), each kept on its own.

use nalgebra::Point2;

use crate::costmap::footprint_cost::{
    footprint_cost_with_outside, footprint_edge_cost_with_outside,
};
use crate::costmap::inflation::InflationKernel;
use crate::costmap::{Costmap, LETHAL, NO_INFORMATION};
use crate::footprint::Footprint;
use crate::geometry::Pose;

/// Anything the emergency layer can ask "is the footprint at this pose in collision?".
pub trait CollisionWorld {
    fn is_in_collision(&self, footprint: &Footprint, pose: &Pose) -> bool;

    /// The same question for a pose less than one map cell (and 2°) from a pose that was
    /// clear: an implementation may skip what cannot have changed in between (the interior
    /// of the footprint on a grid). `Some(margin_m)` when clear: the footprint may then move
    /// by up to `margin_m` (translation plus rotation times its circumscribed radius) and stay
    /// clear of every obstacle [`CollisionWorld::is_in_collision_within_margin`] leaves out.
    /// `None` when in collision.
    fn margin_after_clear(&self, footprint: &Footprint, pose: &Pose) -> Option<f64> {
        (!self.is_in_collision(footprint, pose)).then_some(0.0)
    }

    /// For a pose within the margin of a pose that [`CollisionWorld::margin_after_clear`]
    /// found clear: the obstacles the margin does not cover.
    fn is_in_collision_within_margin(&self, footprint: &Footprint, pose: &Pose) -> bool {
        self.is_in_collision(footprint, pose)
    }

    /// [`CollisionWorld::margin_after_clear`] with a second margin for the obstacles that one
    /// leaves out ([`Margins::points_m`]): within it, they cannot reach the footprint either.
    /// The default has none (`points_m = 0`), so that every pose within the first margin asks
    /// [`CollisionWorld::points_margin_within_map_margin`].
    fn margins_after_clear(&self, footprint: &Footprint, pose: &Pose) -> Option<Margins> {
        self.margin_after_clear(footprint, pose)
            .map(|map_m| Margins {
                map_m,
                points_m: 0.0,
            })
    }

    /// For a pose within the map margin of a clear pose (and beyond its points margin): the
    /// obstacles the map margin leaves out, with their margin from this pose when clear
    /// (`None` when in collision). The default is
    /// [`CollisionWorld::is_in_collision_within_margin`], with no margin.
    fn points_margin_within_map_margin(&self, footprint: &Footprint, pose: &Pose) -> Option<f64> {
        (!self.is_in_collision_within_margin(footprint, pose)).then_some(0.0)
    }

    /// For a pose within the points margin of a clear pose and beyond its map margin: the
    /// obstacles the map margin covers, with that margin from this pose when clear (`None`
    /// when in collision). Asked only of worlds that report a points margin; the default asks
    /// everything ([`CollisionWorld::margin_after_clear`]).
    fn map_margin_within_points_margin(&self, footprint: &Footprint, pose: &Pose) -> Option<f64> {
        self.margin_after_clear(footprint, pose)
    }
}

/// How far the footprint may move from a clear pose (translation plus rotation times its
/// circumscribed radius, strictly less) before each kind of obstacle can matter again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margins {
    /// what [`CollisionWorld::margin_after_clear`] covers: the map, for [`Obstacles`]
    pub map_m: f64,
    /// what it leaves out: the laser points, for [`Obstacles`]
    pub points_m: f64,
}

/// Laser returns in the map frame, bucketed in a uniform grid so that a footprint only looks
/// at the points near it.
#[derive(Debug, Clone, Default)]
pub struct LaserPoints {
    bucket_m: f64,
    min_x: f64,
    min_y: f64,
    columns: usize,
    rows: usize,
    /// `starts[b]..starts[b + 1]` indexes `points` for bucket `b`
    starts: Vec<u32>,
    points: Vec<Point2<f64>>,
}

/// Edge length of one bucket: about half a footprint, so a footprint touches a few buckets.
const BUCKET_M: f64 = 0.25;

/// [`Obstacles`] looks this far beyond the footprint for laser points when it bounds their
/// clearance (the most its points margin can be), m: ten of the emergency layer's 3 cm poses,
/// for about one more bucket to read on each side.
pub const POINTS_CLEARANCE_CAP_M: f64 = 0.3;

/// What [`Obstacles`] takes off a laser point clearance before it trusts it as a margin, m:
/// far more than the rounding of the bound and of the motion between poses.
const CLEARANCE_SLACK_M: f64 = 1e-6;

impl LaserPoints {
    /// Buckets the finite points; non-finite points are dropped.
    pub fn new(points: impl IntoIterator<Item = Point2<f64>>) -> Self {
        let points: Vec<Point2<f64>> = points
            .into_iter()
            .filter(|p| p.x.is_finite() && p.y.is_finite())
            .collect();
        if points.is_empty() {
            return Self::default();
        }
        let (mut min_x, mut min_y) = (f64::INFINITY, f64::INFINITY);
        let (mut max_x, mut max_y) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in &points {
            min_x = min_x.min(p.x);
            min_y = min_y.min(p.y);
            max_x = max_x.max(p.x);
            max_y = max_y.max(p.y);
        }
        // Far-away points (a scan is a few tens of metres wide at most) keep the grid small;
        // a pathological spread falls back to coarser buckets.
        let span = (max_x - min_x).max(max_y - min_y);
        let bucket_m = BUCKET_M.max(span / 512.0);
        let columns = ((max_x - min_x) / bucket_m).floor() as usize + 1;
        let rows = ((max_y - min_y) / bucket_m).floor() as usize + 1;
        let mut this = Self {
            bucket_m,
            min_x,
            min_y,
            columns,
            rows,
            starts: vec![0; columns * rows + 1],
            points: Vec::with_capacity(points.len()),
        };
        let bucket_of: Vec<usize> = points.iter().map(|p| this.bucket_index(*p)).collect();
        for &b in &bucket_of {
            this.starts[b + 1] += 1;
        }
        for b in 0..columns * rows {
            this.starts[b + 1] += this.starts[b];
        }
        let mut fill: Vec<u32> = this.starts.clone();
        this.points = vec![Point2::origin(); points.len()];
        for (p, &b) in points.iter().zip(&bucket_of) {
            this.points[fill[b] as usize] = *p;
            fill[b] += 1;
        }
        this
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    pub fn iter(&self) -> impl Iterator<Item = &Point2<f64>> {
        self.points.iter()
    }

    fn bucket_index(&self, p: Point2<f64>) -> usize {
        // non-negative (the minimum is over these points): the cast truncates, the floor
        let c = (((p.x - self.min_x) / self.bucket_m) as usize).min(self.columns - 1);
        let r = (((p.y - self.min_y) / self.bucket_m) as usize).min(self.rows - 1);
        r * self.columns + c
    }

    /// Whether any point lies inside (or on) `footprint` placed at `pose`.
    pub fn any_inside(&self, footprint: &Footprint, pose: &Pose) -> bool {
        if self.points.is_empty() {
            return false;
        }
        let reach = footprint.circumscribed_radius_m();
        let reach_sq = reach * reach;
        let inscribed_sq = footprint.inscribed_radius_m().powi(2);
        // the bucket's floor, which is below 0 or past `count` exactly when the quotient is;
        // the cast of a non-negative quotient truncates, which is the floor
        let to_bucket = |v: f64, min: f64, count: usize| -> Option<usize> {
            let b = (v - min) / self.bucket_m;
            if b < 0.0 {
                Some(0)
            } else if b >= count as f64 {
                None
            } else {
                Some(b as usize)
            }
        };
        let below = |v: f64, min: f64| v - min < 0.0;
        // the chair frame once, for the first point that needs the exact test
        let mut in_chair = None;
        // Buckets overlapping the footprint's bounding circle.
        if below(pose.x + reach, self.min_x) || below(pose.y + reach, self.min_y) {
            return false;
        }
        let (Some(c0), Some(r0)) = (
            to_bucket(pose.x - reach, self.min_x, self.columns),
            to_bucket(pose.y - reach, self.min_y, self.rows),
        ) else {
            return false;
        };
        let c1 = to_bucket(pose.x + reach, self.min_x, self.columns).unwrap_or(self.columns - 1);
        let r1 = to_bucket(pose.y + reach, self.min_y, self.rows).unwrap_or(self.rows - 1);
        for r in r0..=r1 {
            let first = r * self.columns + c0;
            let last = r * self.columns + c1;
            let (Some(&from), Some(&to)) = (self.starts.get(first), self.starts.get(last + 1))
            else {
                continue;
            };
            for p in self.points.get(from as usize..to as usize).unwrap_or(&[]) {
                let d_sq = (p.x - pose.x).powi(2) + (p.y - pose.y).powi(2);
                if d_sq > reach_sq {
                    continue;
                }
                if d_sq < inscribed_sq {
                    return true;
                }
                let frame = in_chair.get_or_insert_with(|| pose.chair_frame());
                if footprint.contains_point_in_chair(frame.point(*p)) {
                    return true;
                }
            }
        }
        false
    }
}

impl LaserPoints {
    /// `None` when a point lies inside (or on) `footprint` placed at `pose` — exactly when
    /// [`LaserPoints::any_inside`] says so, by the same tests —, else a lower bound of the
    /// distance from the footprint to the nearest point, at most `cap_m`: each point within
    /// `cap_m` of the footprint's bounding circle bounds it by
    /// [`Footprint::distance_lower_bound_in_chair`] (or its distance beyond that circle, when
    /// larger); the points farther away are farther than `cap_m`.
    pub fn clearance(&self, footprint: &Footprint, pose: &Pose, cap_m: f64) -> Option<f64> {
        if self.points.is_empty() {
            return Some(cap_m);
        }
        let reach = footprint.circumscribed_radius_m();
        let reach_sq = reach * reach;
        let inscribed_sq = footprint.inscribed_radius_m().powi(2);
        let outer = reach + cap_m;
        let outer_sq = outer * outer;
        let to_bucket = |v: f64, min: f64, count: usize| -> Option<usize> {
            let b = (v - min) / self.bucket_m;
            if b < 0.0 {
                Some(0)
            } else if b >= count as f64 {
                None
            } else {
                Some(b as usize)
            }
        };
        let below = |v: f64, min: f64| v - min < 0.0;
        if below(pose.x + outer, self.min_x) || below(pose.y + outer, self.min_y) {
            return Some(cap_m);
        }
        let (Some(c0), Some(r0)) = (
            to_bucket(pose.x - outer, self.min_x, self.columns),
            to_bucket(pose.y - outer, self.min_y, self.rows),
        ) else {
            return Some(cap_m);
        };
        let c1 = to_bucket(pose.x + outer, self.min_x, self.columns).unwrap_or(self.columns - 1);
        let r1 = to_bucket(pose.y + outer, self.min_y, self.rows).unwrap_or(self.rows - 1);
        let frame = pose.chair_frame();
        let mut clear_m = cap_m;
        // a point farther than `reach + clear_m` from the pose cannot lower the bound: the
        // squared distance within which points are looked at shrinks with it, never below
        // `reach` (the points any_inside looks at)
        let mut limit_sq = outer_sq;
        for r in r0..=r1 {
            let first = r * self.columns + c0;
            let last = r * self.columns + c1;
            let (Some(&from), Some(&to)) = (self.starts.get(first), self.starts.get(last + 1))
            else {
                continue;
            };
            for p in self.points.get(from as usize..to as usize).unwrap_or(&[]) {
                let d_sq = (p.x - pose.x).powi(2) + (p.y - pose.y).powi(2);
                if d_sq > limit_sq {
                    continue;
                }
                let bound = if d_sq <= reach_sq {
                    // any_inside's tests, for the points it looks at (those within reach)
                    if d_sq < inscribed_sq {
                        return None;
                    }
                    let in_chair = frame.point(*p);
                    if footprint.contains_point_in_chair(in_chair) {
                        return None;
                    }
                    footprint.distance_lower_bound_in_chair(in_chair, clear_m)
                } else {
                    let in_chair = frame.point(*p);
                    let bound = footprint.distance_lower_bound_in_chair(in_chair, clear_m);
                    if bound >= clear_m {
                        continue;
                    }
                    bound.max(d_sq.sqrt() - reach)
                };
                if bound < clear_m {
                    clear_m = bound;
                    limit_sq = (reach + clear_m.max(0.0)).powi(2).max(reach_sq);
                }
            }
        }
        Some(clear_m)
    }
}

/// The obstacles one tick knows: the master costmap and the newest laser points.
#[derive(Debug, Clone, Copy)]
pub struct Obstacles<'a> {
    pub costmap: &'a Costmap,
    pub laser_points: &'a LaserPoints,
    /// whether [`NO_INFORMATION`] cells count as obstacles
    pub unknown_is_lethal: bool,
    /// the kernel `costmap` was inflated with: a cell's cost bounds its distance to the nearest
    /// lethal cell ([`InflationKernel::clearance_m`])
    pub inflation: &'a InflationKernel,
}

impl Obstacles<'_> {
    fn is_blocking(&self, cost: u8) -> bool {
        cost == LETHAL || (self.unknown_is_lethal && cost == NO_INFORMATION)
    }
}

impl Obstacles<'_> {
    /// The map's margin at a pose (see [`Obstacles::margin_after_clear`]), `None` when its
    /// edges are on a blocking cell.
    fn map_margin(&self, footprint: &Footprint, pose: &Pose) -> Option<f64> {
        let cost = footprint_edge_cost_with_outside(self.costmap, footprint, pose, LETHAL);
        if self.is_blocking(cost) {
            return None;
        }
        let g = &self.costmap.geometry;
        let clear_m = self.inflation.clearance_m(cost) - std::f64::consts::SQRT_2 * g.resolution_m;
        if clear_m <= 0.0 {
            return Some(0.0);
        }
        let to_border_m = footprint
            .vertices_at(pose)
            .map(|v| {
                let (gx, gy) = g.grid_coords(v);
                let (w, h) = (g.width as f64, g.height as f64);
                gx.min(gy).min(w - gx).min(h - gy) * g.resolution_m
            })
            .fold(f64::INFINITY, f64::min);
        Some(clear_m.min(to_border_m).max(0.0))
    }

    /// The laser points' margin at a pose: their clearance ([`LaserPoints::clearance`], capped
    /// at [`POINTS_CLEARANCE_CAP_M`]) less a micrometre for rounding; `None` when a point is
    /// inside the footprint.
    fn points_margin(&self, footprint: &Footprint, pose: &Pose) -> Option<f64> {
        self.laser_points
            .clearance(footprint, pose, POINTS_CLEARANCE_CAP_M)
            .map(|c| (c - CLEARANCE_SLACK_M).max(0.0))
    }
}

impl CollisionWorld for Obstacles<'_> {
    fn is_in_collision(&self, footprint: &Footprint, pose: &Pose) -> bool {
        // Off the map is never a place to drive, whatever unknown cells inside it mean.
        self.is_blocking(footprint_cost_with_outside(
            self.costmap,
            footprint,
            pose,
            LETHAL,
        )) || self.laser_points.any_inside(footprint, pose)
    }

    /// Clear edges let the footprint move by their clearance less a cell diagonal, and by no
    /// more than its distance to the map's border (off the map is lethal but not inflated),
    /// before the map can matter again. The clearance is the distance every edge cell is at
    /// least from the nearest lethal cell, read off the worst edge cost through the inflation
    /// kernel ([`InflationKernel::clearance_m`]): an edge point moved by `m` lies in a cell
    /// whose centre is within `m + √2·res` of an edge cell's centre, so that cell cannot be
    /// lethal while `m` is less than the clearance minus `√2·res`. Laser points are not
    /// covered: [`CollisionWorld::margins_after_clear`] gives them a margin of their own.
    fn margin_after_clear(&self, footprint: &Footprint, pose: &Pose) -> Option<f64> {
        let margin = self.map_margin(footprint, pose)?;
        (!self.laser_points.any_inside(footprint, pose)).then_some(margin)
    }

    fn is_in_collision_within_margin(&self, footprint: &Footprint, pose: &Pose) -> bool {
        self.laser_points.any_inside(footprint, pose)
    }

    /// The map's margin ([`Obstacles::margin_after_clear`]) and the laser points' (their
    /// clearance, [`LaserPoints::clearance`]): a footprint point moves by at most the
    /// translation plus the rotation times the circumscribed radius, so no point farther than
    /// that from the footprint can get inside it.
    fn margins_after_clear(&self, footprint: &Footprint, pose: &Pose) -> Option<Margins> {
        let map_m = self.map_margin(footprint, pose)?;
        let points_m = self.points_margin(footprint, pose)?;
        Some(Margins { map_m, points_m })
    }

    fn points_margin_within_map_margin(&self, footprint: &Footprint, pose: &Pose) -> Option<f64> {
        self.points_margin(footprint, pose)
    }

    fn map_margin_within_points_margin(&self, footprint: &Footprint, pose: &Pose) -> Option<f64> {
        self.map_margin(footprint, pose)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn chair() -> Footprint {
        Footprint::rectangle(-0.24, 0.48, -0.25, 0.25).expect("rectangle")
    }

    #[test]
    fn empty_cloud_never_collides() {
        assert!(!LaserPoints::new([]).any_inside(&chair(), &Pose::default()));
    }

    #[test]
    fn point_just_inside_and_just_outside_the_front_edge() {
        let f = chair();
        let pose = Pose::new(1.0, 1.0, std::f64::consts::FRAC_PI_2);
        // facing +y: the front edge is at y = 1.48
        let inside = LaserPoints::new([Point2::new(1.0, 1.479)]);
        let outside = LaserPoints::new([Point2::new(1.0, 1.481)]);
        assert!(inside.any_inside(&f, &pose));
        assert!(!outside.any_inside(&f, &pose));
        let beside = LaserPoints::new([Point2::new(1.26, 1.2)]);
        assert!(!beside.any_inside(&f, &pose));
    }

    #[test]
    fn non_finite_points_are_dropped() {
        let cloud = LaserPoints::new([Point2::new(f64::NAN, 0.0), Point2::new(0.1, 0.0)]);
        assert_eq!(cloud.len(), 1);
    }

    proptest! {
        /// The bucketed query agrees with testing every point exactly.
        #[test]
        fn bucketed_query_matches_brute_force(
            pts in proptest::collection::vec((-4.0..4.0f64, -4.0..4.0f64), 0..200),
            x in -5.0..5.0f64, y in -5.0..5.0f64, th in -3.2..3.2f64,
        ) {
            let f = chair();
            let pose = Pose::new(x, y, th);
            let points: Vec<Point2<f64>> = pts.iter().map(|&(a, b)| Point2::new(a, b)).collect();
            let brute = points.iter().any(|p| f.contains_point_in_chair(pose.point_in_chair(*p)));
            prop_assert_eq!(LaserPoints::new(points).any_inside(&f, &pose), brute);
        }

        /// The same with walls of dense returns around the footprint, as a laser sees them
        /// beside a wall, some crossing it.
        #[test]
        fn bucketed_query_matches_brute_force_beside_walls(
            walls in proptest::collection::vec(
                ((-1.2..1.2f64, -1.2..1.2f64), (-1.2..1.2f64, -1.2..1.2f64), 2usize..300),
                1..4,
            ),
            x in -0.3..0.3f64, y in -0.3..0.3f64, th in -3.2..3.2f64,
        ) {
            let f = chair();
            let pose = Pose::new(x, y, th);
            let points: Vec<Point2<f64>> = walls
                .iter()
                .flat_map(|&((ax, ay), (bx, by), n)| {
                    (0..n).map(move |k| {
                        let t = k as f64 / (n - 1) as f64;
                        Point2::new(ax + t * (bx - ax), ay + t * (by - ay))
                    })
                })
                .collect();
            let brute = points.iter().any(|p| f.contains_point_in_chair(pose.point_in_chair(*p)));
            prop_assert_eq!(LaserPoints::new(points).any_inside(&f, &pose), brute);
        }
    }

    #[test]
    fn a_wall_of_returns_beside_the_chair_is_outside_and_one_across_it_inside() {
        let f = chair();
        let pose = Pose::new(1.0, 1.0, 0.3);
        let wall =
            |offset: f64| {
                LaserPoints::new((0..200).map(|k| {
                    pose.point_in_world(Point2::new(-1.0 + 0.01 * k as f64, 0.25 + offset))
                }))
            };
        assert!(
            !wall(0.001).any_inside(&f, &pose),
            "1 mm beside the left edge"
        );
        assert!(
            wall(-0.001).any_inside(&f, &pose),
            "1 mm inside the left edge"
        );
    }
}
