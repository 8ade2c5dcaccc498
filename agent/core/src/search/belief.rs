//! The belief over where the object is (SPEC §15): one probability per cell of the map's
//! lattice, over free and unknown space, updated by Bayes from each detector observation.
//!
//! The prior is uniform over the support. What is stored per cell is its likelihood ratio
//! `w(c) = Π P(z | object in c) / P(z | object out of view)` over the observations whose view
//! contained `c` (1 for a cell never in view): the factor every cell out of view shares cancels
//! in the normalisation, so an observation touches only the cells in view, and space the map
//! gains later enters with `w = 1` — exactly the mass a cell never seen should have (it was out
//! of view of every observation). The belief of a cell is `w(c) / Σ w` over the support.
//!
//! With detection probability `p_d` and false-alarm probability `p_f`, a detection multiplies
//! the cells in view by `p_d / p_f`, a non-detection by `(1 − p_d) / (1 − p_f)`. Ratios are
//! clamped to `[1e-100, 1e100]` so that a cell swept thousands of times neither underflows to
//! zero (the object could still be there: a missed detection) nor overflows.
//!
//! For display ([`ObjectBelief::snapshot`]) the ratios are also kept summed per square block
//! of cells, the block side the smallest that keeps the block grid within
//! [`DISPLAY_MAX_CELLS`]: an observation adds its change to the blocks of the cells it touched,
//! so a snapshot costs one pass over the blocks (≤ 65 536), never one over the map.

use nalgebra::Point2;

use super::config::DetectorConfig;
use super::detector::is_occluding;
use crate::map::{GridGeometry, OccupancyGrid};

const MIN_RATIO: f64 = 1e-100;
const MAX_RATIO: f64 = 1e100;

/// At most this many blocks in a [`BeliefSnapshot`] (256 × 256): a message of at most 64 KiB of
/// cells (87 KiB in base64) whatever the map's size.
pub const DISPLAY_MAX_CELLS: usize = 1 << 16;

/// The object belief on a map's lattice.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectBelief {
    geometry: GridGeometry,
    /// likelihood ratio per cell, 0 outside the support
    ratio: Vec<f64>,
    /// Σ ratio (recomputed exactly every few updates against rounding drift)
    total: f64,
    updates: u64,
    /// Σ ratio per display block, kept with `total`
    blocks: Blocks,
}

/// The ratios summed over square blocks of `side × side` cells (row-major, row 0 at the
/// bottom, as the map), for [`ObjectBelief::snapshot`].
#[derive(Debug, Clone, PartialEq)]
struct Blocks {
    side: usize,
    width: usize,
    height: usize,
    sum: Vec<f64>,
    /// whether the block holds a cell of the support
    support: Vec<bool>,
}

impl Blocks {
    /// The blocks of `geometry` (the smallest side within [`DISPLAY_MAX_CELLS`]), summing
    /// `ratio`.
    fn new(geometry: &GridGeometry, ratio: &[f64]) -> Self {
        let (w, h) = (geometry.width.max(1), geometry.height.max(1));
        let mut side = ((w * h) as f64 / DISPLAY_MAX_CELLS as f64)
            .sqrt()
            .floor()
            .max(1.0) as usize;
        while w.div_ceil(side) * h.div_ceil(side) > DISPLAY_MAX_CELLS {
            side += 1;
        }
        let (width, height) = (w.div_ceil(side), h.div_ceil(side));
        let mut blocks = Self {
            side,
            width,
            height,
            sum: vec![0.0; width * height],
            support: vec![false; width * height],
        };
        for (i, &r) in ratio.iter().enumerate() {
            if r > 0.0 {
                let b = blocks.of(geometry, i);
                blocks.sum[b] += r;
                blocks.support[b] = true;
            }
        }
        blocks
    }

    /// The block of cell `index`.
    fn of(&self, geometry: &GridGeometry, index: usize) -> usize {
        let (ix, iy) = geometry.cell(index);
        (iy / self.side) * self.width + ix / self.side
    }

    /// Sums `ratio` again (the support does not change between two maps).
    fn resum(&mut self, geometry: &GridGeometry, ratio: &[f64]) {
        self.sum.iter_mut().for_each(|s| *s = 0.0);
        for (i, &r) in ratio.iter().enumerate() {
            if r > 0.0 {
                let b = self.of(geometry, i);
                self.sum[b] += r;
            }
        }
    }
}

/// The belief for display: the probability per block of cells, normalised over the support
/// (the blocks' probabilities sum to 1), on the block grid's geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct BeliefSnapshot {
    /// the block grid: the belief's origin, cells of `block_cells × resolution`, row 0 at the
    /// bottom (its last row and column may reach past the map)
    pub geometry: GridGeometry,
    /// map cells per block side
    pub block_cells: usize,
    /// the probability that the object is in each block (row-major), 0 outside the support
    pub probabilities: Vec<f64>,
    /// whether each block holds a cell of the support
    pub in_support: Vec<bool>,
}

impl BeliefSnapshot {
    /// The largest block probability (0 for an empty support).
    pub fn max_probability(&self) -> f64 {
        self.probabilities.iter().copied().fold(0.0, f64::max)
    }

    /// One byte per block: `0..=254` linear in `p / p_max` (rounded; 254 is the likeliest
    /// block), `255` for a block outside the support.
    pub fn heat_bytes(&self) -> Vec<u8> {
        let max = self.max_probability();
        self.probabilities
            .iter()
            .zip(&self.in_support)
            .map(|(&p, &inside)| {
                if !inside {
                    255
                } else if max > 0.0 {
                    (254.0 * p / max).round().clamp(0.0, 254.0) as u8
                } else {
                    0
                }
            })
            .collect()
    }
}

impl ObjectBelief {
    /// The uniform prior over `map`'s support: the cells that are free or unknown and joined to
    /// a free cell through free or unknown cells (the unknown space outside a closed building
    /// is left out: the object is not behind the outer wall). A map without any free cell
    /// (a map being built, before the first scan) keeps every unknown cell.
    pub fn uniform(map: &OccupancyGrid) -> Self {
        let support = support(map);
        let ratio: Vec<f64> = support.iter().map(|&s| if s { 1.0 } else { 0.0 }).collect();
        let total = ratio.iter().sum();
        let blocks = Blocks::new(&map.geometry, &ratio);
        Self {
            geometry: map.geometry,
            ratio,
            total,
            updates: 0,
            blocks,
        }
    }

    /// The belief per display block (at most [`DISPLAY_MAX_CELLS`] blocks), normalised over
    /// the support; one pass over the blocks.
    pub fn snapshot(&self) -> BeliefSnapshot {
        let b = &self.blocks;
        let total: f64 = b.sum.iter().sum();
        let probabilities = b
            .sum
            .iter()
            .map(|&s| if total > 0.0 { s / total } else { 0.0 })
            .collect();
        BeliefSnapshot {
            geometry: GridGeometry {
                width: b.width,
                height: b.height,
                resolution_m: self.geometry.resolution_m * b.side as f64,
                origin: self.geometry.origin,
            },
            block_cells: b.side,
            probabilities,
            in_support: b.support.clone(),
        }
    }

    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// The probability that the object is in cell `index` (0 outside the support or grid).
    pub fn probability(&self, index: usize) -> f64 {
        if self.total > 0.0 {
            self.ratio.get(index).copied().unwrap_or(0.0) / self.total
        } else {
            0.0
        }
    }

    /// Every cell's probability, row-major.
    pub fn probabilities(&self) -> Vec<f64> {
        let total = self.total;
        self.ratio
            .iter()
            .map(|&r| if total > 0.0 { r / total } else { 0.0 })
            .collect()
    }

    /// The probability that the object is in one of `cells` (indices, each once).
    pub fn mass(&self, cells: &[usize]) -> f64 {
        if self.total <= 0.0 {
            return 0.0;
        }
        cells
            .iter()
            .map(|&i| self.ratio.get(i).copied().unwrap_or(0.0))
            .sum::<f64>()
            / self.total
    }

    /// The number of cells the object may be in.
    pub fn support_len(&self) -> usize {
        self.ratio.iter().filter(|&&r| r > 0.0).count()
    }

    /// The Bayes update for one observation whose view was `visible` (indices, each once):
    /// a detection or not. Returns the probability that the object is within the view after
    /// the update.
    pub fn observe(&mut self, detector: &DetectorConfig, visible: &[usize], detected: bool) -> f64 {
        let (p_d, p_f) = (detector.p_detect, detector.p_false_alarm);
        let factor = if detected {
            p_d / p_f.max(1e-12)
        } else {
            (1.0 - p_d) / (1.0 - p_f)
        };
        let mut delta = 0.0;
        for &i in visible {
            let Some(r) = self.ratio.get_mut(i) else {
                continue;
            };
            if *r > 0.0 {
                let new = (*r * factor).clamp(MIN_RATIO, MAX_RATIO);
                delta += new - *r;
                let block = self.blocks.of(&self.geometry, i);
                self.blocks.sum[block] += new - *r;
                *r = new;
            }
        }
        self.total += delta;
        self.updates += 1;
        if self.updates.is_multiple_of(64) || self.total.is_nan() || self.total <= 0.0 {
            self.total = self.ratio.iter().sum();
            self.blocks.resum(&self.geometry, &self.ratio);
        }
        self.mass(visible)
    }

    /// The belief-weighted centre of `cells`, the object's estimated position when it is found.
    pub fn centroid(&self, cells: &[usize]) -> Option<Point2<f64>> {
        let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
        for &i in cells {
            let w = self.ratio.get(i).copied().unwrap_or(0.0);
            if w > 0.0 && i < self.geometry.cell_count() {
                let (ix, iy) = self.geometry.cell(i);
                let c = self.geometry.cell_center(ix, iy);
                sx += w * c.x;
                sy += w * c.y;
                sw += w;
            }
        }
        (sw > 0.0).then(|| Point2::new(sx / sw, sy / sw))
    }

    /// Follows a map that changed or grew (the map built online): cells now occupied or cut off
    /// leave the support, cells that joined it enter with the prior's ratio 1, and cells
    /// already in it keep their ratio. A grid on the same lattice (same resolution, axis-aligned,
    /// origin a whole number of cells away) keeps its cells by position; another lattice starts
    /// again from the uniform prior.
    pub fn follow_map(&mut self, map: &OccupancyGrid) {
        let support = support(map);
        let old = &self.geometry;
        let new = &map.geometry;
        let offset = same_lattice(old, new);
        let mut ratio = vec![0.0; new.cell_count()];
        for (i, slot) in ratio.iter_mut().enumerate() {
            if !support[i] {
                continue;
            }
            let (ix, iy) = new.cell(i);
            let kept = offset.and_then(|(dx, dy)| {
                let ox = ix as i64 + dx;
                let oy = iy as i64 + dy;
                (ox >= 0 && oy >= 0 && (ox as usize) < old.width && (oy as usize) < old.height)
                    .then(|| self.ratio[old.index(ox as usize, oy as usize)])
            });
            *slot = match kept {
                Some(r) if r > 0.0 => r,
                _ => 1.0,
            };
        }
        self.total = ratio.iter().sum();
        self.blocks = Blocks::new(new, &ratio);
        self.ratio = ratio;
        self.geometry = *new;
    }
}

/// `(dx, dy)` such that cell `(ix, iy)` of `new` is cell `(ix + dx, iy + dy)` of `old`, when the
/// two grids share a lattice.
fn same_lattice(old: &GridGeometry, new: &GridGeometry) -> Option<(i64, i64)> {
    if old.resolution_m != new.resolution_m || !old.is_axis_aligned() || !new.is_axis_aligned() {
        return None;
    }
    let fx = (new.origin.x - old.origin.x) / old.resolution_m;
    let fy = (new.origin.y - old.origin.y) / old.resolution_m;
    let (rx, ry) = (fx.round(), fy.round());
    ((fx - rx).abs() < 1e-6 && (fy - ry).abs() < 1e-6).then_some((rx as i64, ry as i64))
}

/// Free or unknown cells joined (8-connected) to a free cell through free or unknown cells;
/// every unknown cell when the map has no free cell yet.
fn support(map: &OccupancyGrid) -> Vec<bool> {
    let g = &map.geometry;
    let open = |i: usize| !is_occluding(map.data[i]);
    let mut seen = vec![false; g.cell_count()];
    let mut stack: Vec<usize> = (0..g.cell_count())
        .filter(|&i| map.data[i] >= 0 && open(i))
        .collect();
    if stack.is_empty() {
        return (0..g.cell_count()).map(open).collect();
    }
    for &i in &stack {
        seen[i] = true;
    }
    while let Some(i) = stack.pop() {
        let (ix, iy) = g.cell(i);
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                let (nx, ny) = (ix as i64 + dx, iy as i64 + dy);
                if nx < 0 || ny < 0 || nx as usize >= g.width || ny as usize >= g.height {
                    continue;
                }
                let n = g.index(nx as usize, ny as usize);
                if !seen[n] && open(n) {
                    seen[n] = true;
                    stack.push(n);
                }
            }
        }
    }
    seen
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;
    use crate::map::{OCCUPANCY_OCCUPIED, OCCUPANCY_UNKNOWN};
    use crate::search::detector::{sees, visible_cells};
    use proptest::prelude::*;

    fn room(width: usize, height: usize) -> OccupancyGrid {
        let mut map = OccupancyGrid::filled(
            GridGeometry {
                width,
                height,
                resolution_m: 0.1,
                origin: Pose::new(0.0, 0.0, 0.0),
            },
            0,
        );
        // closed outer wall, and unknown space outside it on the right
        for iy in 0..height {
            for ix in 0..width {
                let edge = ix == 0 || iy == 0 || iy == height - 1 || ix == width - 10;
                let i = map.geometry.index(ix, iy);
                if edge {
                    map.data[i] = OCCUPANCY_OCCUPIED;
                } else if ix > width - 10 {
                    map.data[i] = OCCUPANCY_UNKNOWN;
                }
            }
        }
        map
    }

    fn detector() -> DetectorConfig {
        DetectorConfig {
            fov_rad: std::f64::consts::FRAC_PI_2,
            range_m: 2.0,
            p_detect: 0.9,
            p_false_alarm: 0.01,
        }
    }

    fn sum(b: &ObjectBelief) -> f64 {
        b.probabilities().iter().sum()
    }

    #[test]
    fn prior_is_uniform_over_free_and_joined_unknown_space() {
        let mut map = room(60, 40);
        // an unknown patch inside the room is part of the support
        let inside = map.geometry.index(10, 10);
        map.data[inside] = OCCUPANCY_UNKNOWN;
        let b = ObjectBelief::uniform(&map);
        let free = map.data.iter().filter(|&&v| v == 0).count();
        assert_eq!(b.support_len(), free + 1);
        assert!(b.probability(inside) > 0.0);
        let outside = map.geometry.index(55, 10);
        assert_eq!(b.probability(outside), 0.0, "sealed off by the wall");
        let wall = map.geometry.index(0, 10);
        assert_eq!(b.probability(wall), 0.0);
        assert!((sum(&b) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_negative_observation_lowers_exactly_the_visible_cells() {
        let map = room(60, 40);
        let mut b = ObjectBelief::uniform(&map);
        let before = b.probabilities();
        let pose = Pose::new(1.0, 2.0, 0.0);
        let visible = visible_cells(&detector(), &map, &pose);
        assert!(visible.len() > 100);
        b.observe(&detector(), &visible, false);
        let after = b.probabilities();
        for i in 0..after.len() {
            if before[i] == 0.0 {
                assert_eq!(after[i], 0.0);
            } else if visible.binary_search(&i).is_ok() {
                assert!(after[i] < before[i], "visible cell {i} must go down");
            } else {
                assert!(after[i] > before[i], "cell {i} out of view must go up");
            }
        }
        assert!((sum(&b) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn occlusion_is_respected_by_the_update() {
        let mut map = room(60, 40);
        // an inner wall at x = 2.0 m
        for iy in 0..40 {
            let i = map.geometry.index(20, iy);
            map.data[i] = OCCUPANCY_OCCUPIED;
        }
        let mut b = ObjectBelief::uniform(&map);
        let behind = map.geometry.index(25, 20);
        let before = b.probability(behind);
        let pose = Pose::new(1.0, 2.0, 0.0);
        assert!(!sees(&detector(), &map, &pose, Point2::new(2.55, 2.05)));
        let visible = visible_cells(&detector(), &map, &pose);
        b.observe(&detector(), &visible, false);
        assert!(
            b.probability(behind) > before,
            "hidden behind the wall: not lowered"
        );
    }

    #[test]
    fn a_false_alarm_alone_does_not_pass_the_threshold_but_repeated_detections_do() {
        let map = room(100, 60);
        let d = detector();
        let mut b = ObjectBelief::uniform(&map);
        let visible = visible_cells(&d, &map, &Pose::new(1.0, 2.0, 0.0));
        let once = b.observe(&d, &visible, true);
        assert!(once < 0.95, "one detection: {once}");
        let twice = b.observe(&d, &visible, true);
        let thrice = b.observe(&d, &visible, true);
        assert!(twice > once && thrice > 0.95, "{twice} {thrice}");
    }

    #[test]
    fn new_space_enters_with_the_mass_of_a_cell_never_seen() {
        let map = room(60, 40);
        let d = detector();
        let mut b = ObjectBelief::uniform(&map);
        let visible = visible_cells(&d, &map, &Pose::new(1.0, 2.0, 0.0));
        b.observe(&d, &visible, false);
        let unseen = map.geometry.index(30, 30);
        let seen = visible[visible.len() / 2];
        // the map grows by 10 cells on the left and below (origin moves), new cells free
        let mut grown = OccupancyGrid::filled(
            GridGeometry {
                width: 70,
                height: 50,
                resolution_m: 0.1,
                origin: Pose::new(-1.0, -1.0, 0.0),
            },
            0,
        );
        for iy in 0..40 {
            for ix in 0..60 {
                let v = map.data[map.geometry.index(ix, iy)];
                let i = grown.geometry.index(ix + 10, iy + 10);
                grown.data[i] = v;
            }
        }
        // open the old bottom wall to the new space
        for ix in 1..50 {
            let i = grown.geometry.index(ix + 10, 10);
            grown.data[i] = 0;
        }
        let ratio_unseen = b.probability(seen) / b.probability(unseen);
        b.follow_map(&grown);
        let new_cell = grown.geometry.index(3, 3);
        let unseen_now = grown.geometry.index(40, 40);
        let seen_now = grown.geometry.index(seen % 60 + 10, seen / 60 + 10);
        assert!((b.probability(new_cell) - b.probability(unseen_now)).abs() < 1e-15);
        let r = b.probability(seen_now) / b.probability(unseen_now);
        assert!(
            (r - ratio_unseen).abs() < 1e-12,
            "kept by position: {r} vs {ratio_unseen}"
        );
        assert!((sum(&b) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_snapshot_sums_to_one_over_the_support_and_blocks_hold_their_cells_mass() {
        // 600 × 400 cells: blocks of 2 × 2 keep the grid within the display bound
        let map = room(600, 400);
        let d = detector();
        let mut b = ObjectBelief::uniform(&map);
        for (i, x) in [1.0, 5.0, 12.0, 30.0].into_iter().enumerate() {
            let visible = visible_cells(&d, &map, &Pose::new(x, 2.0, 0.3 * i as f64));
            b.observe(&d, &visible, i == 2);
        }
        let snap = b.snapshot();
        assert_eq!(snap.block_cells, 2);
        assert_eq!((snap.geometry.width, snap.geometry.height), (300, 200));
        assert!(snap.probabilities.len() <= DISPLAY_MAX_CELLS);
        let total: f64 = snap.probabilities.iter().sum();
        assert!((total - 1.0).abs() < 1e-12, "{total}");
        // each block's probability is its cells' belief, and outside the support there is none
        let cells = b.probabilities();
        let mut expected = vec![0.0; snap.probabilities.len()];
        let mut support = vec![false; snap.probabilities.len()];
        for (i, &p) in cells.iter().enumerate() {
            let (ix, iy) = map.geometry.cell(i);
            let block = (iy / 2) * 300 + ix / 2;
            expected[block] += p;
            support[block] |= p > 0.0;
        }
        for (k, (&got, &want)) in snap.probabilities.iter().zip(&expected).enumerate() {
            assert!((got - want).abs() < 1e-12, "block {k}: {got} vs {want}");
        }
        assert_eq!(snap.in_support, support);
        let bytes = snap.heat_bytes();
        let likeliest = expected
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(k, _)| k)
            .unwrap();
        assert_eq!(bytes[likeliest], 254);
        assert_eq!(bytes[100 * 300 + 298], 255, "sealed off outside the wall");
    }

    #[test]
    fn a_miss_lowers_the_displayed_values_in_view() {
        let map = room(60, 40);
        let d = detector();
        let mut b = ObjectBelief::uniform(&map);
        let before = b.snapshot();
        assert_eq!(before.block_cells, 1);
        let visible = visible_cells(&d, &map, &Pose::new(1.0, 2.0, 0.0));
        b.observe(&d, &visible, false);
        let after = b.snapshot();
        let bytes = after.heat_bytes();
        let in_view: Vec<usize> = visible
            .into_iter()
            .filter(|&i| before.probabilities[i] > 0.0)
            .collect();
        assert!(in_view.len() > 100);
        for &i in &in_view {
            assert!(after.probabilities[i] < before.probabilities[i], "cell {i}");
            assert!(bytes[i] < 254, "cell {i} in view drawn below the maximum");
        }
        let unseen = map.geometry.index(40, 30);
        assert!(after.probabilities[unseen] > before.probabilities[unseen]);
        assert_eq!(bytes[unseen], 254);
    }

    proptest! {
        #[test]
        fn stays_normalised_under_any_observations(
            obs in proptest::collection::vec((0.3f64..5.5, 0.3f64..3.7, -3.2f64..3.2, any::<bool>()), 1..20)
        ) {
            let map = room(60, 40);
            let d = detector();
            let mut b = ObjectBelief::uniform(&map);
            for (x, y, t, z) in obs {
                let visible = visible_cells(&d, &map, &Pose::new(x, y, t));
                let m = b.observe(&d, &visible, z);
                prop_assert!((0.0..=1.0 + 1e-12).contains(&m));
                prop_assert!((sum(&b) - 1.0).abs() < 1e-9);
            }
        }
    }
}
