//! The true world of the mapping tests and the mapping bench: a known grid, a laser cast exactly
//! against it, and a drive through its corridors.
//!
//! Solid is what the simulator's laser stops at (`agent/src/sim/solid_map.rs`): occupied
//! (≥ 50), unknown, and everything outside the grid. The laser walks the cells a beam crosses
//! (Amanatides & Woo) and returns the distance to the face of the first solid one, or `∞`
//! within range; it also tells which cells the beam passed through or ended in — the cells
//! the laser *saw*.

#![allow(dead_code)]

use std::collections::BinaryHeap;

use nalgebra::Point2;
use wheelchair_core::Pose;
use wheelchair_core::map::{GridGeometry, OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OccupancyGrid};
use wheelchair_core::sensing::scan::LaserScan;

/// 360° scan, 720 beams, 8 m (SPEC §3).
pub const BEAMS: usize = 720;
pub const RANGE_M: f64 = 8.0;

/// The truth: which cells are solid.
pub struct Truth {
    pub geometry: GridGeometry,
    pub solid: Vec<bool>,
}

impl Truth {
    pub fn new(grid: &OccupancyGrid) -> Self {
        assert_eq!(grid.geometry.origin.theta, 0.0, "axis-aligned maps only");
        Self {
            geometry: grid.geometry,
            solid: grid.data.iter().map(|&v| !(0..50).contains(&v)).collect(),
        }
    }

    pub fn is_solid(&self, ix: i64, iy: i64) -> bool {
        let g = &self.geometry;
        if ix < 0 || iy < 0 || ix as usize >= g.width || iy as usize >= g.height {
            return true;
        }
        self.solid[g.index(ix as usize, iy as usize)]
    }

    /// A solid cell beside a free one: where a wall's surface is.
    pub fn is_wall(&self, ix: i64, iy: i64) -> bool {
        self.is_solid(ix, iy)
            && [(1, 0), (-1, 0), (0, 1), (0, -1)]
                .iter()
                .any(|&(dx, dy)| !self.is_solid(ix + dx, iy + dy))
    }

    /// One beam from `o` (map frame) along `angle`: the range (or `∞`) and, into `seen`, the
    /// index of every in-grid cell it passed through or ended in.
    pub fn cast(&self, o: Point2<f64>, angle: f64, seen: &mut Option<&mut Vec<bool>>) -> f64 {
        let g = &self.geometry;
        let r = g.resolution_m;
        let (gx, gy) = ((o.x - g.origin.x) / r, (o.y - g.origin.y) / r);
        let (dx, dy) = (angle.cos(), angle.sin());
        let mut cx = gx.floor() as i64;
        let mut cy = gy.floor() as i64;
        let axis = |g: f64, d: f64, c: i64| -> (i64, f64, f64) {
            if d > 0.0 {
                (1, ((c + 1) as f64 - g) * r / d, r / d)
            } else if d < 0.0 {
                (-1, (c as f64 - g) * r / d, -r / d)
            } else {
                (0, f64::INFINITY, f64::INFINITY)
            }
        };
        let (sx, mut tx, ddx) = axis(gx, dx, cx);
        let (sy, mut ty, ddy) = axis(gy, dy, cy);
        let mark = |cx: i64, cy: i64, seen: &mut Option<&mut Vec<bool>>| {
            if let Some(s) = seen.as_deref_mut()
                && cx >= 0
                && cy >= 0
                && (cx as usize) < g.width
                && (cy as usize) < g.height
            {
                s[g.index(cx as usize, cy as usize)] = true;
            }
        };
        if self.is_solid(cx, cy) {
            mark(cx, cy, seen);
            return 0.0;
        }
        mark(cx, cy, seen);
        loop {
            let t = if tx < ty {
                cx += sx;
                let t = tx;
                tx += ddx;
                t
            } else {
                cy += sy;
                let t = ty;
                ty += ddy;
                t
            };
            if t > RANGE_M {
                return f64::INFINITY;
            }
            mark(cx, cy, seen);
            if self.is_solid(cx, cy) {
                return t;
            }
        }
    }

    /// A 360° scan at `true_pose`, reported at `reported_pose` (the odometry's), marking what
    /// it saw.
    pub fn scan(
        &self,
        true_pose: &Pose,
        reported_pose: &Pose,
        mut seen: Option<&mut Vec<bool>>,
    ) -> LaserScan {
        let increment = std::f64::consts::TAU / BEAMS as f64;
        let angle_min = -std::f64::consts::PI;
        let ranges = (0..BEAMS)
            .map(|i| {
                self.cast(
                    true_pose.position(),
                    true_pose.theta + angle_min + increment * i as f64,
                    &mut seen,
                )
            })
            .collect();
        LaserScan {
            stamp_s: 0.0,
            sensor_pose: *reported_pose,
            angle_min_rad: angle_min,
            angle_increment_rad: increment,
            range_max_m: RANGE_M,
            ranges,
        }
    }

    /// Chessboard distance of each cell to the nearest solid cell, in cells.
    pub fn clearance_cells(&self) -> Vec<u32> {
        let g = &self.geometry;
        let (w, h) = (g.width, g.height);
        let mut d: Vec<u32> = self
            .solid
            .iter()
            .map(|&s| if s { 0 } else { u32::MAX })
            .collect();
        // border cells neighbour the outside, which is solid
        for iy in 0..h {
            for ix in 0..w {
                if ix == 0 || iy == 0 || ix == w - 1 || iy == h - 1 {
                    let i = g.index(ix, iy);
                    d[i] = d[i].min(1);
                }
            }
        }
        let mut queue: std::collections::VecDeque<usize> =
            (0..w * h).filter(|&i| d[i] <= 1).collect();
        while let Some(i) = queue.pop_front() {
            let (ix, iy) = g.cell(i);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (x, y) = (ix as i64 + dx, iy as i64 + dy);
                    if x < 0 || y < 0 || x as usize >= w || y as usize >= h {
                        continue;
                    }
                    let j = g.index(x as usize, y as usize);
                    if d[j] > d[i] + 1 {
                        d[j] = d[i] + 1;
                        queue.push_back(j);
                    }
                }
            }
        }
        d
    }

    /// A drive through `waypoints` (cells): the cheapest 8-connected way between each two over
    /// cells at least `min_clearance_m` from anything solid, preferring the middle of
    /// corridors, smoothed over ±`smooth_m` and sampled every `spacing_m`, each pose facing
    /// along the way. Panics when two waypoints are not connected.
    pub fn drive(
        &self,
        waypoints: &[(usize, usize)],
        min_clearance_m: f64,
        smooth_m: f64,
        spacing_m: f64,
    ) -> Vec<Pose> {
        let g = &self.geometry;
        let clearance = self.clearance_cells();
        let min_cells = (min_clearance_m / g.resolution_m).ceil() as u32;
        let mut cells: Vec<(usize, usize)> = Vec::new();
        for pair in waypoints.windows(2) {
            let part = self.cheapest_way(&clearance, min_cells, pair[0], pair[1]);
            let skip = usize::from(!cells.is_empty());
            cells.extend(part.into_iter().skip(skip));
        }
        let points: Vec<Point2<f64>> = cells.iter().map(|&(x, y)| g.cell_center(x, y)).collect();
        let k = (smooth_m / g.resolution_m).round() as usize;
        let smooth: Vec<Point2<f64>> = (0..points.len())
            .map(|i| {
                let lo = i.saturating_sub(k);
                let hi = (i + k).min(points.len() - 1);
                let n = (hi - lo + 1) as f64;
                let sum = points[lo..=hi]
                    .iter()
                    .fold(nalgebra::Vector2::zeros(), |a, p| a + p.coords);
                Point2::from(sum / n)
            })
            .collect();
        // resample at even spacing along the smoothed polyline
        let mut out: Vec<Point2<f64>> = vec![smooth[0]];
        let mut carry = 0.0;
        for w in smooth.windows(2) {
            let seg = (w[1] - w[0]).norm();
            let mut s = spacing_m - carry;
            while s <= seg {
                out.push(w[0] + (w[1] - w[0]) * (s / seg));
                s += spacing_m;
            }
            carry = seg - (s - spacing_m);
        }
        (0..out.len())
            .map(|i| {
                let a = out[i.saturating_sub(1)];
                let b = out[(i + 1).min(out.len() - 1)];
                Pose::new(out[i].x, out[i].y, (b.y - a.y).atan2(b.x - a.x))
            })
            .filter(|p| {
                g.cell_of(p.position())
                    .is_some_and(|(x, y)| !self.solid[g.index(x, y)])
            })
            .collect()
    }

    fn cheapest_way(
        &self,
        clearance: &[u32],
        min_cells: u32,
        from: (usize, usize),
        to: (usize, usize),
    ) -> Vec<(usize, usize)> {
        let g = &self.geometry;
        let (w, h) = (g.width, g.height);
        let start = g.index(from.0, from.1);
        let goal = g.index(to.0, to.1);
        assert!(
            clearance[start] >= min_cells && clearance[goal] >= min_cells,
            "waypoints {from:?} ({}) and {to:?} ({}) need clearance {min_cells}",
            clearance[start],
            clearance[goal]
        );
        let mut dist = vec![f64::INFINITY; w * h];
        let mut prev = vec![usize::MAX; w * h];
        let mut heap = BinaryHeap::new();
        dist[start] = 0.0;
        heap.push(Entry(0.0, start));
        while let Some(Entry(c, i)) = heap.pop() {
            if i == goal {
                break;
            }
            if c > dist[i] {
                continue;
            }
            let (ix, iy) = g.cell(i);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (x, y) = (ix as i64 + dx, iy as i64 + dy);
                    if (dx, dy) == (0, 0) || x < 0 || y < 0 || x as usize >= w || y as usize >= h {
                        continue;
                    }
                    let j = g.index(x as usize, y as usize);
                    if clearance[j] < min_cells {
                        continue;
                    }
                    let step = if dx != 0 && dy != 0 {
                        std::f64::consts::SQRT_2
                    } else {
                        1.0
                    };
                    let nc = c + step * (1.0 + 3.0 / f64::from(clearance[j]));
                    if nc < dist[j] {
                        dist[j] = nc;
                        prev[j] = i;
                        heap.push(Entry(nc, j));
                    }
                }
            }
        }
        assert!(dist[goal].is_finite(), "no way from {from:?} to {to:?}");
        let mut way = vec![goal];
        let mut at = goal;
        while at != start {
            at = prev[at];
            way.push(at);
        }
        way.reverse();
        way.into_iter().map(|i| g.cell(i)).collect()
    }
}

/// A min-heap entry (cost, cell).
struct Entry(f64, usize);
impl PartialEq for Entry {
    fn eq(&self, o: &Self) -> bool {
        self.0 == o.0
    }
}
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        o.0.total_cmp(&self.0)
    }
}

/// willow_garage's loop: corridors around the central block and down to the south hall
/// (cells of the 10 cm map, each with ≥ 0.4 m of clearance), about 90 m one way.
pub const WILLOW_WAYPOINTS: [(usize, usize); 11] = [
    (203, 382),
    (231, 467),
    (254, 520),
    (318, 535),
    (410, 492),
    (383, 407),
    (344, 324),
    (328, 290),
    (296, 218),
    (291, 130),
    (279, 94),
];

/// The length of a drive, m.
pub fn length_m(poses: &[Pose]) -> f64 {
    poses.windows(2).map(|w| w[0].distance_to(&w[1])).sum()
}

/// Standard normal samples from a seed (SplitMix64 and Box–Muller): the tests' randomness.
pub struct Normals {
    state: u64,
    spare: Option<f64>,
}

impl Normals {
    pub fn new(seed: u64) -> Self {
        Self {
            state: seed,
            spare: None,
        }
    }

    fn uniform(&mut self) -> f64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    pub fn sample(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u, v) = (self.uniform(), self.uniform());
        let r = (-2.0 * u.ln()).sqrt();
        let a = std::f64::consts::TAU * v;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }

    pub fn three(&mut self) -> [f64; 3] {
        [self.sample(), self.sample(), self.sample()]
    }
}

/// Share of the seen cells where the built map says what the truth says (occupied where
/// solid, free where free; unknown disagrees), and how many cells were seen.
pub fn agreement(truth: &Truth, seen: &[bool], built: &OccupancyGrid) -> (f64, usize) {
    let g = &truth.geometry;
    let (mut seen_n, mut agree) = (0usize, 0usize);
    // disagreements: (truth solid?, built value) → count
    let mut wrong: std::collections::BTreeMap<(bool, Option<i8>), usize> = Default::default();
    for (i, _) in seen.iter().enumerate().filter(|&(_, &s)| s) {
        seen_n += 1;
        let (ix, iy) = g.cell(i);
        let want = if truth.solid[i] {
            OCCUPANCY_OCCUPIED
        } else {
            OCCUPANCY_FREE
        };
        let got = built.value_at(g.cell_center(ix, iy));
        if got == Some(want) {
            agree += 1;
        } else {
            *wrong.entry((truth.solid[i], got)).or_default() += 1;
        }
    }
    eprintln!("disagreements (truth solid, built value): {wrong:?}");
    (agree as f64 / seen_n.max(1) as f64, seen_n)
}
