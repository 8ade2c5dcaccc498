//! Pedestrians: discs walking along polylines at a constant speed, seen by the laser and
//! touched by the chair, but absent from the map the controller is given.
//!
//! Motion is a closed-form function of time (no integration drift, deterministic):
//! - before `start_s` the pedestrian stands at the first point;
//! - then it walks the polyline at `speed_mps`;
//! - `loop = true`: after the last point it walks straight back to the first and goes round
//!   again (the path is closed);
//! - `loop = false`: it stops at the last point and stays there.
//!
//! Pedestrians do not react to the chair: a scenario that wants a near miss places the path
//! so, and the controller must avoid them.

use nalgebra::Point2;

use crate::scenario::PedestrianSpec;

/// A pedestrian at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    pub centre: Point2<f64>,
    pub radius_m: f64,
}

/// One pedestrian's path, with its arc lengths precomputed.
#[derive(Debug, Clone)]
pub struct Pedestrian {
    points: Vec<Point2<f64>>,
    /// arc length at each point; for a loop, one more entry for the way back to the start
    cumulative_m: Vec<f64>,
    speed_mps: f64,
    radius_m: f64,
    looping: bool,
    start_s: f64,
}

impl Pedestrian {
    pub fn new(spec: &PedestrianSpec) -> Self {
        let mut points = spec.path.clone();
        if spec.looping
            && points.len() > 1
            && let Some(&first) = points.first()
        {
            points.push(first);
        }
        let mut cumulative_m = Vec::with_capacity(points.len());
        let mut length = 0.0;
        for (i, p) in points.iter().enumerate() {
            if i > 0 {
                length += (p - points[i - 1]).norm();
            }
            cumulative_m.push(length);
        }
        Self {
            points,
            cumulative_m,
            speed_mps: spec.speed_mps,
            radius_m: spec.radius_m,
            looping: spec.looping,
            start_s: spec.start_s,
        }
    }

    fn length_m(&self) -> f64 {
        self.cumulative_m.last().copied().unwrap_or(0.0)
    }

    /// Where the pedestrian is at time `t_s`.
    pub fn at(&self, t_s: f64) -> Disc {
        let walked = self.speed_mps * (t_s - self.start_s).max(0.0);
        let total = self.length_m();
        let s = if total <= 0.0 {
            0.0
        } else if self.looping {
            walked.rem_euclid(total)
        } else {
            walked.min(total)
        };
        // the segment holding arc length s
        let i = self
            .cumulative_m
            .partition_point(|&c| c <= s)
            .clamp(1, self.points.len().max(1));
        let centre = match (self.points.get(i - 1), self.points.get(i)) {
            (Some(&a), Some(&b)) => {
                let (s0, s1) = (self.cumulative_m[i - 1], self.cumulative_m[i]);
                let f = if s1 > s0 { (s - s0) / (s1 - s0) } else { 0.0 };
                a + (b - a) * f
            }
            (Some(&a), None) => a,
            _ => Point2::origin(),
        };
        Disc {
            centre,
            radius_m: self.radius_m,
        }
    }
}

/// All pedestrians of a scenario.
#[derive(Debug, Clone, Default)]
pub struct Crowd {
    pedestrians: Vec<Pedestrian>,
}

impl Crowd {
    pub fn new(specs: &[PedestrianSpec]) -> Self {
        Self {
            pedestrians: specs.iter().map(Pedestrian::new).collect(),
        }
    }

    /// Every pedestrian at time `t_s`, in scenario order.
    pub fn at(&self, t_s: f64) -> Vec<Disc> {
        self.pedestrians.iter().map(|p| p.at(t_s)).collect()
    }

    pub fn is_empty(&self) -> bool {
        self.pedestrians.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(path: &[[f64; 2]], looping: bool, start_s: f64) -> PedestrianSpec {
        PedestrianSpec {
            path: path.iter().map(|p| Point2::new(p[0], p[1])).collect(),
            speed_mps: 1.0,
            radius_m: 0.25,
            looping,
            start_s,
        }
    }

    fn close(a: Point2<f64>, x: f64, y: f64) -> bool {
        (a.x - x).abs() < 1e-12 && (a.y - y).abs() < 1e-12
    }

    #[test]
    fn walks_the_polyline_at_its_speed() {
        let p = Pedestrian::new(&spec(&[[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]], false, 0.0));
        assert!(close(p.at(0.0).centre, 0.0, 0.0));
        assert!(close(p.at(1.5).centre, 1.5, 0.0));
        assert!(close(p.at(3.0).centre, 2.0, 1.0));
        // stops at the end
        assert!(close(p.at(4.0).centre, 2.0, 2.0));
        assert!(close(p.at(100.0).centre, 2.0, 2.0));
    }

    #[test]
    fn loop_returns_to_the_start() {
        let p = Pedestrian::new(&spec(&[[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]], true, 0.0));
        // 3 + 4 + 5 = 12 m round
        assert!(close(p.at(9.5).centre, 1.5, 2.0));
        assert!(close(p.at(12.0).centre, 0.0, 0.0));
        assert!(close(p.at(13.0).centre, 1.0, 0.0));
    }

    #[test]
    fn waits_until_start_and_single_point_stands_still() {
        let p = Pedestrian::new(&spec(&[[1.0, 1.0], [1.0, 5.0]], false, 2.0));
        assert!(close(p.at(1.9).centre, 1.0, 1.0));
        assert!(close(p.at(3.0).centre, 1.0, 2.0));
        let still = Pedestrian::new(&spec(&[[4.0, 4.0]], true, 0.0));
        assert!(close(still.at(7.0).centre, 4.0, 4.0));
    }
}
