//! A correlative scan matcher in the manner of Olson's real-time CSM ("Real-Time Correlative
//! Scan Matching", ICRA 2009), the front end of Karto and Cartographer.
//!
//! The map built so far is turned into a *likelihood grid* around the sensor: each occupied
//! cell spreads `exp(−d² / 2σ²)` over the cells within 3σ of it (the maximum where two spread),
//! so a return scores by how near it lands to a wall. The matcher then searches a window of
//! poses around the odometry's guess exhaustively: headings every `δθ`, chosen so that the
//! farthest return moves by at most one cell between two headings (Olson's rule), and for each
//! heading every translation on the grid's own lattice within `±search_xy_m`. Because the
//! translations are whole cells, a heading's returns are rotated and placed in cells once, and
//! each return then adds the likelihoods of its window of cells to the window of candidates'
//! scores, row by row: the search costs one (vectorised) addition per return and candidate. The best candidate's score is the mean likelihood of its returns (0–1); a small
//! prior toward the guess (a thousandth of the score per window half-width, squared) breaks the
//! ties of a featureless corridor in the odometry's favour. The answer is the best candidate
//! itself, the guess moved by whole cells and heading steps, so a right guess stays exactly
//! right, and a guess off by a fraction of a cell stays within about a cell. It is not refined
//! below that: a parabola through the neighbours' scores once did it, but those scores are a
//! staircase, not a parabola, and its vertex moved right guesses by up to half a cell — on
//! willow_garage at 10 cm with perfect odometry the map built with matching agreed with the
//! truth on 90.8 % of the seen cells, against 99.0 % without (`agent/core/tests/it/mapping/`).
//! A finer search of the same staircase (quarter cells and steps) found no better pose than
//! the lattice's. The returns are taken as deep as the insertion takes them
//! (`log_odds::HIT_DEPTH_M`), so that one on a cell's face scores in the cell it hit from
//! whichever side it came.
//!
//! On willow_garage (5 cm cells, 720 beams, the default ±0.2 m × ±0.1 rad window: 9 × 9
//! translations × 33 headings) a whole [`super::Mapper::insert`] takes 1.4 ms per scan at the
//! median, 7 ms at the 99th percentile, the match alone 0.9 ms (release build, `cargo bench -p
//! wheelchair-core --bench mapping`, on a shared 2-core machine under load): well inside the
//! 100 ms between two scans, though beside the 20 ms tick it belongs off the tick, as the
//! planner is.

use nalgebra::Point2;

use super::config::MappingConfig;
use super::log_odds::{HIT_DEPTH_M, LogOddsGrid};
use crate::geometry::{Pose, floor_to_i64, normalize_angle};
use crate::sensing::scan::LaserScan;

/// Likelihood of a return by the distance to the nearest occupied cell, on a window of the
/// map's cells.
#[derive(Debug, Clone)]
pub struct LikelihoodGrid {
    /// map-frame point of the window's cell (0, 0) lower-left corner
    origin: Point2<f64>,
    resolution_m: f64,
    width: usize,
    height: usize,
    values: Vec<f32>,
}

impl LikelihoodGrid {
    /// The likelihood grid over the map's cells within `half_size_m` of `centre` (clipped to
    /// the map), smoothed with `sigma_m`.
    pub fn around(map: &LogOddsGrid, centre: Point2<f64>, half_size_m: f64, sigma_m: f64) -> Self {
        let g = map.geometry();
        let r = g.resolution_m;
        let (cx, cy) = g.grid_coords(centre);
        let half = half_size_m / r;
        let clip = |v: f64, n: usize| floor_to_i64(v).clamp(0, n as i64) as usize;
        let (x0, x1) = (clip(cx - half, g.width), clip(cx + half + 1.0, g.width));
        let (y0, y1) = (clip(cy - half, g.height), clip(cy + half + 1.0, g.height));
        let (width, height) = (x1 - x0, y1 - y0);
        let mut values = vec![0.0f32; width * height];
        let k = (3.0 * sigma_m / r).ceil() as i64;
        let kernel: Vec<(i64, i64, f32)> = (-k..=k)
            .flat_map(|dy| (-k..=k).map(move |dx| (dx, dy)))
            .filter_map(|(dx, dy)| {
                let d2 = ((dx * dx + dy * dy) as f64) * r * r;
                (d2 <= 9.0 * sigma_m * sigma_m)
                    .then(|| (dx, dy, (-d2 / (2.0 * sigma_m * sigma_m)).exp() as f32))
            })
            .collect();
        let cells = map.cells();
        // occupied cells up to k outside the window spread into it too
        let ext =
            |a: usize, b: usize, n: usize| (a.saturating_sub(k as usize), (b + k as usize).min(n));
        let (ex0, ex1) = ext(x0, x1, g.width);
        let (ey0, ey1) = ext(y0, y1, g.height);
        for iy in ey0..ey1 {
            for ix in ex0..ex1 {
                if !map.is_occupied(cells[iy * g.width + ix]) {
                    continue;
                }
                let (wx, wy) = (ix as i64 - x0 as i64, iy as i64 - y0 as i64);
                for &(dx, dy, v) in &kernel {
                    let (x, y) = (wx + dx, wy + dy);
                    if x >= 0 && y >= 0 && (x as usize) < width && (y as usize) < height {
                        let i = y as usize * width + x as usize;
                        if values[i] < v {
                            values[i] = v;
                        }
                    }
                }
            }
        }
        Self {
            origin: Point2::new(g.origin.x + x0 as f64 * r, g.origin.y + y0 as f64 * r),
            resolution_m: r,
            width,
            height,
            values,
        }
    }

    /// Whether any cell has a likelihood (the map has walls near the sensor).
    pub fn is_empty(&self) -> bool {
        self.values.iter().all(|&v| v == 0.0)
    }
}

/// A scan's returns in the sensor frame, each taken as deep as the insertion takes it
/// (`log_odds::HIT_DEPTH_M`), so that one on a cell's face scores in the cell it hit from
/// whichever side it came.
pub fn returns(scan: &LaserScan) -> impl Iterator<Item = Point2<f64>> + '_ {
    scan.ranges
        .iter()
        .enumerate()
        .filter(|&(_, &r)| scan.is_hit(r))
        .map(|(i, &r)| {
            let (a, r) = (scan.beam_angle(i), r + HIT_DEPTH_M);
            Point2::new(r * a.cos(), r * a.sin())
        })
}

/// The matcher's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    /// the sensor pose that best explains the scan (map frame)
    pub pose: Pose,
    /// mean likelihood of the returns at that pose, 0–1
    pub score: f64,
    /// candidate poses scored
    pub candidates: usize,
}

/// Searches the window of `config` around `guess` (the sensor's pose by odometry) for the
/// pose at which the returns `points` (sensor frame) best fit `likelihood`. `None` when there
/// are no returns.
pub fn match_scan(
    points: &[Point2<f64>],
    guess: &Pose,
    likelihood: &LikelihoodGrid,
    config: &MappingConfig,
) -> Option<Match> {
    if points.is_empty() {
        return None;
    }
    let r = likelihood.resolution_m;
    let n = (config.search_xy_m / r).round() as i64;
    let far = points.iter().map(|p| p.coords.norm()).fold(r, f64::max);
    let dtheta = (r / far).min(config.search_theta_rad.max(1e-9));
    let m = (config.search_theta_rad / dtheta).ceil() as i64;
    let side = (2 * n + 1) as usize;
    let (w, h) = (likelihood.width as i64, likelihood.height as i64);
    let mut scores = vec![0.0f64; (2 * m + 1) as usize * side * side];
    let mut cells: Vec<(i64, i64)> = Vec::with_capacity(points.len());
    let mut acc = vec![0.0f32; side * side];
    let inv_count = 1.0 / points.len() as f64;
    let prior = |dx: i64, dy: i64, dt: i64| {
        let nn = (n.max(1) * n.max(1)) as f64;
        let mm = (m.max(1) * m.max(1)) as f64;
        1e-3 * (((dx * dx + dy * dy) as f64) / nn + ((dt * dt) as f64) / mm)
    };
    for (ti, dt) in (-m..=m).enumerate() {
        let theta = guess.theta + dt as f64 * dtheta;
        let (s, c) = theta.sin_cos();
        cells.clear();
        for p in points {
            let x = guess.x + c * p.x - s * p.y;
            let y = guess.y + s * p.x + c * p.y;
            cells.push((
                floor_to_i64((x - likelihood.origin.x) / r),
                floor_to_i64((y - likelihood.origin.y) / r),
            ));
        }
        // every return adds its window of likelihoods, row by row, to the window of scores
        acc.fill(0.0);
        for &(cx, cy) in &cells {
            if cx >= n && cy >= n && cx + n < w && cy + n < h {
                for yi in 0..side {
                    let start = ((cy - n + yi as i64) * w + cx - n) as usize;
                    let row = &likelihood.values[start..start + side];
                    for (a, v) in acc[yi * side..(yi + 1) * side].iter_mut().zip(row) {
                        *a += v;
                    }
                }
            } else {
                for yi in 0..side {
                    for xi in 0..side {
                        let (x, y) = (cx - n + xi as i64, cy - n + yi as i64);
                        if x >= 0 && y >= 0 && x < w && y < h {
                            acc[yi * side + xi] += likelihood.values[(y * w + x) as usize];
                        }
                    }
                }
            }
        }
        let block = &mut scores[ti * side * side..(ti + 1) * side * side];
        for (yi, dy) in (-n..=n).enumerate() {
            for (xi, dx) in (-n..=n).enumerate() {
                block[yi * side + xi] =
                    f64::from(acc[yi * side + xi]) * inv_count - prior(dx, dy, dt);
            }
        }
    }
    let (best, &best_score) = scores
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    let ti = best / (side * side);
    let yi = (best % (side * side)) / side;
    let xi = best % side;
    Some(Match {
        pose: Pose::new(
            guess.x + (xi as f64 - n as f64) * r,
            guess.y + (yi as f64 - n as f64) * r,
            normalize_angle(guess.theta + (ti as f64 - m as f64) * dtheta),
        ),
        score: best_score + prior(xi as i64 - n, yi as i64 - n, ti as i64 - m),
        candidates: scores.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensing::scan::LaserScan;

    /// An L-shaped room corner seen from inside: returns on two walls.
    fn room_scan(truth: &Pose) -> LaserScan {
        // walls x = 0 and y = 0, x = 4, y = 3 (a 4 × 3 room), cast analytically
        let beams = 360;
        let increment = std::f64::consts::TAU / beams as f64;
        let ranges = (0..beams)
            .map(|i| {
                let a = truth.theta - std::f64::consts::PI + increment * i as f64;
                let (dx, dy) = (a.cos(), a.sin());
                let mut t = f64::INFINITY;
                for (wall, along_x) in [(0.0, true), (4.0, true), (0.0, false), (3.0, false)] {
                    let (p, d) = if along_x {
                        (truth.x, dx)
                    } else {
                        (truth.y, dy)
                    };
                    if d.abs() > 1e-12 {
                        let s = (wall - p) / d;
                        if s > 0.0 {
                            t = t.min(s);
                        }
                    }
                }
                t
            })
            .collect();
        LaserScan {
            stamp_s: 0.0,
            sensor_pose: *truth,
            angle_min_rad: -std::f64::consts::PI,
            angle_increment_rad: increment,
            range_max_m: 8.0,
            ranges,
        }
    }

    #[test]
    fn finds_the_true_pose_from_an_offset_guess() {
        let config = MappingConfig::default();
        let mut map = LogOddsGrid::new(&config, Point2::origin());
        let truth = Pose::new(1.53, 1.21, 0.3);
        for _ in 0..3 {
            map.insert(&room_scan(&truth), &truth);
        }
        let moved = Pose::new(2.11, 1.64, 0.25);
        let scan = room_scan(&moved);
        let points: Vec<Point2<f64>> = returns(&scan).collect();
        let guess = Pose::new(moved.x - 0.12, moved.y + 0.09, moved.theta + 0.05);
        let likelihood = LikelihoodGrid::around(&map, guess.position(), 9.0, 0.05);
        let m = match_scan(&points, &guess, &likelihood, &config).expect("returns");
        assert!(m.score > 0.7, "{m:?}");
        // within a cell and a heading step (the lattice of candidates): the guess was 2.4
        // cells, 1.8 cells and 4.4 steps off
        let r = config.resolution_m;
        let far = points.iter().map(|p| p.coords.norm()).fold(r, f64::max);
        assert!(
            (m.pose.x - moved.x).abs() <= r && (m.pose.y - moved.y).abs() <= r,
            "{m:?} vs {moved:?}"
        );
        assert!((m.pose.theta - moved.theta).abs() <= r / far, "{m:?}");
    }

    #[test]
    fn a_right_guess_stays_right() {
        // the guess is the truth: whatever the walls around, the match is the guess exactly
        let config = MappingConfig::default();
        let mut map = LogOddsGrid::new(&config, Point2::origin());
        let truth = Pose::new(1.53, 1.21, 0.3);
        for _ in 0..3 {
            map.insert(&room_scan(&truth), &truth);
        }
        for moved in [
            Pose::new(2.11, 1.64, 0.25),
            Pose::new(0.7, 2.4, -1.2),
            Pose::new(3.3, 0.6, 2.0),
        ] {
            let scan = room_scan(&moved);
            let points: Vec<Point2<f64>> = returns(&scan).collect();
            let likelihood = LikelihoodGrid::around(&map, moved.position(), 9.0, 0.05);
            let m = match_scan(&points, &moved, &likelihood, &config).expect("returns");
            assert!(
                m.pose.distance_to(&moved) < 1e-9 && (m.pose.theta - moved.theta).abs() < 1e-9,
                "{m:?} vs {moved:?}"
            );
        }
    }
}
