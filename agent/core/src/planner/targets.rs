//! Targets (SPEC §5, thesis §6.4.6): poses along a path every `spacing_m`, each heading along
//! the path's tangent, the last one the goal pose with its own orientation.

use nalgebra::Point2;

use crate::geometry::Pose;

/// The pose at arc length `s_m` along a polyline, heading along the segment that contains it
/// (the outgoing one at a vertex; zero-length segments are skipped). Past the end it is the
/// last point with the last segment's heading; before the start, the first point. `None` when
/// the polyline has no segment of non-zero length.
pub fn pose_along(points: &[Point2<f64>], s_m: f64) -> Option<Pose> {
    let mut walked_m = 0.0;
    let mut last: Option<Pose> = None;
    for pair in points.windows(2) {
        let d = pair[1] - pair[0];
        let len_m = d.norm();
        if len_m <= 0.0 {
            continue;
        }
        let theta = d.y.atan2(d.x);
        if s_m < walked_m + len_m {
            let along = (s_m - walked_m).max(0.0) / len_m;
            let p = pair[0] + d * along;
            return Some(Pose::new(p.x, p.y, theta));
        }
        walked_m += len_m;
        last = Some(Pose::new(pair[1].x, pair[1].y, theta));
    }
    last
}

/// Targets along a polyline from the chair to the goal: one at every `spacing_m` of arc length
/// strictly before the end, then `goal` itself (its position and orientation). `spacing_m`
/// must be `> 0` (a non-positive or non-finite spacing gives only the goal).
///
/// ```
/// use nalgebra::Point2;
/// use wheelchair_core::Pose;
/// use wheelchair_core::planner::targets::targets_along;
///
/// // 2 m east then 1 m north; targets at 0.9 m, 1.8 m (heading east), 2.7 m (heading north)
/// let path = [Point2::new(0.0, 0.0), Point2::new(2.0, 0.0), Point2::new(2.0, 1.0)];
/// let goal = Pose::new(2.0, 1.0, 3.0);
/// let targets = targets_along(&path, 0.9, goal);
/// assert_eq!(targets.len(), 4);
/// assert!((targets[1].x - 1.8).abs() < 1e-12 && targets[1].theta.abs() < 1e-12);
/// assert!((targets[2].y - 0.7).abs() < 1e-12);
/// assert!((targets[2].theta - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// assert_eq!(targets[3], goal);
/// ```
pub fn targets_along(points: &[Point2<f64>], spacing_m: f64, goal: Pose) -> Vec<Pose> {
    let mut targets = Vec::new();
    if spacing_m.is_finite() && spacing_m > 0.0 {
        let total_m: f64 = points.windows(2).map(|p| (p[1] - p[0]).norm()).sum();
        let mut k = 1usize;
        while (k as f64) * spacing_m < total_m {
            if let Some(pose) = pose_along(points, k as f64 * spacing_m) {
                targets.push(pose);
            }
            k += 1;
        }
    }
    targets.push(goal);
    targets
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_4;

    #[test]
    fn targets_are_spaced_along_a_diagonal_with_its_heading() {
        // a 45° line of length 2√2 ≈ 2.83 m: targets at 0.9, 1.8, 2.7 m, then the goal
        let path = [Point2::new(0.0, 0.0), Point2::new(2.0, 2.0)];
        let goal = Pose::new(2.0, 2.0, -1.0);
        let t = targets_along(&path, 0.9, goal);
        assert_eq!(t.len(), 4);
        for (k, target) in t.iter().take(3).enumerate() {
            let s = 0.9 * (k + 1) as f64;
            assert!((target.x - s / 2f64.sqrt()).abs() < 1e-12);
            assert!((target.y - s / 2f64.sqrt()).abs() < 1e-12);
            assert!((target.theta - FRAC_PI_4).abs() < 1e-12);
        }
        assert_eq!(t[3], goal);
    }

    #[test]
    fn a_short_or_degenerate_path_gives_only_the_goal() {
        let goal = Pose::new(0.5, 0.0, 1.0);
        let short = [Point2::new(0.0, 0.0), Point2::new(0.5, 0.0)];
        assert_eq!(targets_along(&short, 0.9, goal), vec![goal]);
        assert_eq!(
            targets_along(&[Point2::new(0.5, 0.0)], 0.9, goal),
            vec![goal]
        );
        assert_eq!(pose_along(&[Point2::new(0.5, 0.0)], 0.0), None);
    }

    #[test]
    fn pose_along_clamps_past_the_end_and_skips_repeated_points() {
        let path = [
            Point2::new(0.0, 0.0),
            Point2::new(0.0, 0.0),
            Point2::new(0.0, 1.0),
        ];
        let end = pose_along(&path, 5.0).expect("one segment");
        assert!((end.y - 1.0).abs() < 1e-12);
        assert!((end.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let start = pose_along(&path, -1.0).expect("one segment");
        assert!(start.y.abs() < 1e-12);
    }
}
