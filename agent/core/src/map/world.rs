//! Worlds built from shapes (SPEC §16), rasterised to an occupancy grid.
//!
//! A `[world]` table of a scenario describes a rectangular room `[0, w] × [0, h]` with:
//! - a **border wall**: a strip `wall_thickness_m` thick *inside* each edge of the room, so the
//!   free space is `[t, w − t] × [t, h − t]` and nothing lies outside the grid;
//! - **walls**: segments grown into rectangles `wall_thickness_m` thick, also extended by half
//!   the thickness beyond each end (square caps), so walls that meet at a corner leave no gap;
//! - **boxes**: rectangles with a centre, a size and a yaw;
//! - **polygons**: any simple polygon (convex or not), vertices in order.
//!
//! The grid has its origin at `(0, 0, 0)`, one cell per `resolution_m`, `100` where any shape
//! overlaps the cell and `0` elsewhere. The test is *conservative*: a cell is occupied when the
//! shape overlaps any part of its interior, however small (touching only its boundary does not
//! count, so a wall face exactly on a cell edge does not spill into the next row).
//!
//! This module knows nothing about files: the scenario loader parses the TOML and names the file.

use nalgebra::Point2;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::{GridGeometry, OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OccupancyGrid};
use crate::geometry::Pose;

/// A grid larger than this many cells is refused (a typo such as `resolution_m = 0.0005`).
pub const MAX_CELLS: usize = 50_000_000;

/// How far inside a cell a shape must reach to count as overlapping it, metres.
const OVERLAP_EPS_M: f64 = 1e-9;

/// `[world]` of a scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSpec {
    /// the world spans [0, w] × [0, h]; its border is a wall
    pub size_m: [f64; 2],
    /// edge length of a grid cell, metres (default 0.05)
    #[serde(default = "default_resolution_m")]
    pub resolution_m: f64,
    /// wall segments `[[x0, y0], [x1, y1]]`, `wall_thickness_m` thick
    #[serde(default)]
    pub walls: Vec<[[f64; 2]; 2]>,
    /// filled rectangles
    #[serde(default)]
    pub boxes: Vec<BoxSpec>,
    /// filled polygons (any simple polygon), vertices in order
    #[serde(default)]
    pub polygons: Vec<Vec<[f64; 2]>>,
    /// thickness of the walls and of the border, metres (default 0.1)
    #[serde(default = "default_wall_thickness_m")]
    pub wall_thickness_m: f64,
}

/// A filled rectangle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// centre in the world, metres
    pub center: [f64; 2],
    /// full length along its own x axis and width along its y axis, metres
    pub size: [f64; 2],
    /// rotation of its x axis from the world's, radians
    #[serde(default)]
    pub yaw: f64,
}

fn default_resolution_m() -> f64 {
    0.05
}

fn default_wall_thickness_m() -> f64 {
    0.1
}

/// A world description that cannot be rasterised; names the key under `world.`.
#[derive(Debug, Error, PartialEq)]
pub enum WorldError {
    #[error("`world.{key}`: {message}")]
    Invalid { key: String, message: String },
}

fn invalid(key: impl Into<String>, message: impl Into<String>) -> WorldError {
    WorldError::Invalid {
        key: key.into(),
        message: message.into(),
    }
}

fn check_point(key: String, p: [f64; 2]) -> Result<Point2<f64>, WorldError> {
    if p[0].is_finite() && p[1].is_finite() {
        Ok(Point2::new(p[0], p[1]))
    } else {
        Err(invalid(key, format!("must be finite numbers, got {p:?}")))
    }
}

impl BoxSpec {
    /// The four corners, counter-clockwise, in the world frame.
    pub fn corners(&self) -> [Point2<f64>; 4] {
        let pose = Pose::new(self.center[0], self.center[1], self.yaw);
        let (hx, hy) = (0.5 * self.size[0], 0.5 * self.size[1]);
        [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
            .map(|(x, y)| pose.point_in_world(Point2::new(x, y)))
    }
}

impl WorldSpec {
    /// Every shape of the world as a polygon (border strips first, then walls, boxes and
    /// polygons), after checking every value. The error names the first offending key.
    pub fn shapes(&self) -> Result<Vec<Vec<Point2<f64>>>, WorldError> {
        let [w, h] = self.size_m;
        if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0) {
            return Err(invalid(
                "size_m",
                format!("must be two finite numbers > 0 m, got {:?}", self.size_m),
            ));
        }
        let t = self.wall_thickness_m;
        if !(t.is_finite() && t > 0.0 && 2.0 * t < w.min(h)) {
            return Err(invalid(
                "wall_thickness_m",
                format!("must be > 0 m and leave room inside the border, got {t}"),
            ));
        }
        let rect = |x0: f64, y0: f64, x1: f64, y1: f64| {
            vec![
                Point2::new(x0, y0),
                Point2::new(x1, y0),
                Point2::new(x1, y1),
                Point2::new(x0, y1),
            ]
        };
        let mut shapes = vec![
            rect(0.0, 0.0, w, t),
            rect(0.0, h - t, w, h),
            rect(0.0, 0.0, t, h),
            rect(w - t, 0.0, w, h),
        ];
        for (i, [a, b]) in self.walls.iter().enumerate() {
            let a = check_point(format!("walls[{i}]"), *a)?;
            let b = check_point(format!("walls[{i}]"), *b)?;
            let along = b - a;
            let length = along.norm();
            if length <= 0.0 {
                return Err(invalid(
                    format!("walls[{i}]"),
                    "the two ends must differ (a wall needs a length > 0 m)",
                ));
            }
            let u = along / length * (0.5 * t);
            let n = nalgebra::Vector2::new(-u.y, u.x);
            shapes.push(vec![a - u - n, b + u - n, b + u + n, a - u + n]);
        }
        for (i, b) in self.boxes.iter().enumerate() {
            check_point(format!("boxes[{i}].center"), b.center)?;
            if !(b.size[0].is_finite()
                && b.size[1].is_finite()
                && b.size[0] > 0.0
                && b.size[1] > 0.0)
            {
                return Err(invalid(
                    format!("boxes[{i}].size"),
                    format!("must be two finite numbers > 0 m, got {:?}", b.size),
                ));
            }
            if !b.yaw.is_finite() {
                return Err(invalid(format!("boxes[{i}].yaw"), "must be finite"));
            }
            shapes.push(b.corners().to_vec());
        }
        for (i, polygon) in self.polygons.iter().enumerate() {
            if polygon.len() < 3 {
                return Err(invalid(
                    format!("polygons[{i}]"),
                    format!("needs at least 3 vertices, got {}", polygon.len()),
                ));
            }
            let points = polygon
                .iter()
                .enumerate()
                .map(|(j, p)| check_point(format!("polygons[{i}][{j}]"), *p))
                .collect::<Result<Vec<_>, _>>()?;
            shapes.push(points);
        }
        Ok(shapes)
    }

    /// The grid geometry of this world: origin `(0, 0, 0)`, enough cells to cover the size.
    pub fn geometry(&self) -> Result<GridGeometry, WorldError> {
        let r = self.resolution_m;
        if !(r.is_finite() && r > 0.0) {
            return Err(invalid(
                "resolution_m",
                format!("must be finite and > 0 m, got {r}"),
            ));
        }
        let cells = |size: f64| (size / r - 1e-9).ceil().max(1.0);
        let (width, height) = (cells(self.size_m[0]), cells(self.size_m[1]));
        if width * height > MAX_CELLS as f64 {
            return Err(invalid(
                "resolution_m",
                format!(
                    "{r} m gives a {width} × {height} grid, more than {MAX_CELLS} cells; use a coarser resolution"
                ),
            ));
        }
        Ok(GridGeometry {
            width: width as usize,
            height: height as usize,
            resolution_m: r,
            origin: Pose::new(0.0, 0.0, 0.0),
        })
    }
}

/// Rasterises a world description into an occupancy grid (occupied = 100, free = 0), origin
/// `(0, 0, 0)`. A cell is occupied when any shape overlaps its interior (see the module docs).
pub fn rasterize(spec: &WorldSpec) -> Result<OccupancyGrid, WorldError> {
    let shapes = spec.shapes()?;
    let geometry = spec.geometry()?;
    let mut grid = OccupancyGrid::filled(geometry, OCCUPANCY_FREE);
    for shape in &shapes {
        fill_polygon(&mut grid, shape);
    }
    Ok(grid)
}

/// Marks every cell whose interior the polygon overlaps.
fn fill_polygon(grid: &mut OccupancyGrid, polygon: &[Point2<f64>]) {
    let g = grid.geometry;
    let r = g.resolution_m;
    let (mut min_x, mut min_y) = (f64::INFINITY, f64::INFINITY);
    let (mut max_x, mut max_y) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in polygon {
        min_x = min_x.min(p.x);
        min_y = min_y.min(p.y);
        max_x = max_x.max(p.x);
        max_y = max_y.max(p.y);
    }
    let range = |lo: f64, hi: f64, n: usize| {
        let first = (lo / r).floor().max(0.0);
        let last = ((hi / r).ceil() - 1.0).min(n as f64 - 1.0);
        (first as usize, last)
    };
    let (ix0, ix1) = range(min_x, max_x, g.width);
    let (iy0, iy1) = range(min_y, max_y, g.height);
    if ix1 < 0.0 || iy1 < 0.0 {
        return;
    }
    for iy in iy0..=(iy1 as usize) {
        for ix in ix0..=(ix1 as usize) {
            let cell_min = Point2::new(ix as f64 * r, iy as f64 * r);
            let cell_max = Point2::new(cell_min.x + r, cell_min.y + r);
            if polygon_overlaps_box(polygon, cell_min, cell_max) {
                let index = g.index(ix, iy);
                if let Some(value) = grid.data.get_mut(index) {
                    *value = OCCUPANCY_OCCUPIED;
                }
            }
        }
    }
}

/// Whether a simple polygon overlaps the interior of an axis-aligned box: either the box centre
/// lies inside the polygon (the polygon covers the box, or at least its middle), or one of the
/// polygon's edges passes through the box interior (which includes a polygon lying wholly inside
/// the box). Exact for any simple polygon, up to [`OVERLAP_EPS_M`].
pub fn polygon_overlaps_box(
    polygon: &[Point2<f64>],
    box_min: Point2<f64>,
    box_max: Point2<f64>,
) -> bool {
    let centre = Point2::new(0.5 * (box_min.x + box_max.x), 0.5 * (box_min.y + box_max.y));
    if point_in_polygon(polygon, centre) {
        return true;
    }
    let inner_min = Point2::new(box_min.x + OVERLAP_EPS_M, box_min.y + OVERLAP_EPS_M);
    let inner_max = Point2::new(box_max.x - OVERLAP_EPS_M, box_max.y - OVERLAP_EPS_M);
    let n = polygon.len();
    (0..n).any(|i| segment_meets_box(polygon[i], polygon[(i + 1) % n], inner_min, inner_max))
}

/// Even-odd point-in-polygon test.
pub fn point_in_polygon(polygon: &[Point2<f64>], p: Point2<f64>) -> bool {
    let n = polygon.len();
    let mut inside = false;
    for i in 0..n {
        let a = polygon[i];
        let b = polygon[(i + 1) % n];
        if (a.y > p.y) != (b.y > p.y) {
            let x_cross = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x_cross {
                inside = !inside;
            }
        }
    }
    inside
}

/// Whether the segment `a → b` meets the closed box (Liang–Barsky clipping).
pub fn segment_meets_box(
    a: Point2<f64>,
    b: Point2<f64>,
    box_min: Point2<f64>,
    box_max: Point2<f64>,
) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d.x, a.x - box_min.x),
        (d.x, box_max.x - a.x),
        (-d.y, a.y - box_min.y),
        (d.y, box_max.y - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn empty(size: [f64; 2], resolution_m: f64) -> WorldSpec {
        WorldSpec {
            size_m: size,
            resolution_m,
            walls: vec![],
            boxes: vec![],
            polygons: vec![],
            wall_thickness_m: 0.1,
        }
    }

    fn occupied(grid: &OccupancyGrid, x: f64, y: f64) -> bool {
        grid.value_at(Point2::new(x, y)) == Some(OCCUPANCY_OCCUPIED)
    }

    fn count(grid: &OccupancyGrid) -> usize {
        grid.data
            .iter()
            .filter(|&&v| v == OCCUPANCY_OCCUPIED)
            .count()
    }

    #[test]
    fn border_is_a_strip_inside_the_edges() {
        let grid = rasterize(&empty([2.0, 1.0], 0.05)).expect("valid");
        assert_eq!((grid.geometry.width, grid.geometry.height), (40, 20));
        assert_eq!(grid.geometry.origin, Pose::new(0.0, 0.0, 0.0));
        // 0.1 m = two cells on every side
        assert!(occupied(&grid, 0.025, 0.5) && occupied(&grid, 0.075, 0.5));
        assert!(!occupied(&grid, 0.125, 0.5));
        assert!(occupied(&grid, 1.975, 0.5) && occupied(&grid, 1.925, 0.5));
        assert!(!occupied(&grid, 1.875, 0.5));
        assert!(occupied(&grid, 1.0, 0.975) && !occupied(&grid, 1.0, 0.875));
        // ring of 2 cells: 40·20 − 36·16
        assert_eq!(count(&grid), 40 * 20 - 36 * 16);
    }

    #[test]
    fn wall_on_cell_edges_covers_exactly_its_cells() {
        let mut spec = empty([4.0, 4.0], 0.05);
        spec.walls = vec![[[2.0, 1.0], [2.0, 3.0]]];
        let grid = rasterize(&spec).expect("valid");
        // x ∈ [1.95, 2.05]: the cells [1.95, 2.0) and [2.0, 2.05), nothing on either side
        assert!(occupied(&grid, 1.975, 2.0) && occupied(&grid, 2.025, 2.0));
        assert!(!occupied(&grid, 1.925, 2.0) && !occupied(&grid, 2.075, 2.0));
        // square caps extend by 0.05 m: y ∈ [0.95, 3.05]
        assert!(occupied(&grid, 2.0, 0.975) && occupied(&grid, 2.0, 3.025));
        assert!(!occupied(&grid, 2.0, 0.925) && !occupied(&grid, 2.0, 3.075));
    }

    #[test]
    fn off_grid_shape_occupies_every_cell_it_touches() {
        let mut spec = empty([4.0, 4.0], 0.1);
        // a box reaching 1 mm into its neighbour cells marks them (conservative)
        spec.boxes = vec![BoxSpec {
            center: [2.05, 2.05],
            size: [0.102, 0.102],
            yaw: 0.0,
        }];
        let grid = rasterize(&spec).expect("valid");
        let inner = count(&grid) - count(&rasterize(&empty([4.0, 4.0], 0.1)).expect("valid"));
        assert_eq!(inner, 9);
    }

    #[test]
    fn rotated_box_and_concave_polygon() {
        let mut spec = empty([6.0, 6.0], 0.05);
        spec.boxes = vec![BoxSpec {
            center: [2.0, 2.0],
            size: [1.0, 0.2],
            yaw: std::f64::consts::FRAC_PI_2,
        }];
        // an L shape: its notch stays free
        spec.polygons = vec![vec![
            [4.0, 4.0],
            [5.0, 4.0],
            [5.0, 4.4],
            [4.4, 4.4],
            [4.4, 5.0],
            [4.0, 5.0],
        ]];
        let grid = rasterize(&spec).expect("valid");
        assert!(occupied(&grid, 2.0, 2.45) && occupied(&grid, 2.0, 1.55));
        assert!(!occupied(&grid, 2.4, 2.0) && !occupied(&grid, 2.0, 2.6));
        assert!(occupied(&grid, 4.2, 4.8) && occupied(&grid, 4.8, 4.2));
        assert!(!occupied(&grid, 4.7, 4.7));
    }

    #[test]
    fn thin_diagonal_wall_leaves_no_gap() {
        let mut spec = empty([4.0, 4.0], 0.05);
        spec.wall_thickness_m = 0.01;
        spec.walls = vec![[[0.5, 0.5], [3.5, 3.3]]];
        let grid = rasterize(&spec).expect("valid");
        // every point sampled along the segment lies in an occupied cell
        for i in 0..=1000 {
            let s = i as f64 / 1000.0;
            let (x, y) = (0.5 + 3.0 * s, 0.5 + 2.8 * s);
            assert!(occupied(&grid, x, y), "gap at ({x}, {y})");
        }
    }

    #[test]
    fn non_multiple_size_rounds_the_grid_up() {
        let grid = rasterize(&empty([1.02, 1.0], 0.05)).expect("valid");
        assert_eq!(grid.geometry.width, 21);
        // the last column, [1.0, 1.05), overlaps the border strip [0.92, 1.02]
        assert!(occupied(&grid, 1.01, 0.5));
    }

    fn error_of(spec: &WorldSpec) -> String {
        rasterize(spec).expect_err("invalid world").to_string()
    }

    #[test]
    fn errors_name_the_key() {
        let mut spec = empty([4.0, 4.0], 0.05);
        spec.boxes = vec![
            BoxSpec {
                center: [1.0, 1.0],
                size: [1.0, 1.0],
                yaw: 0.0,
            };
            3
        ];
        spec.boxes[2].size = [0.0, 1.0];
        let err = error_of(&spec);
        assert!(err.starts_with("`world.boxes[2].size`: must be"), "{err}");

        let mut spec = empty([4.0, -1.0], 0.05);
        assert!(error_of(&spec).contains("`world.size_m`"));
        spec.size_m = [4.0, 4.0];
        spec.resolution_m = 0.0;
        assert!(error_of(&spec).contains("`world.resolution_m`"));
        spec.resolution_m = 1e-5;
        assert!(error_of(&spec).contains("coarser"));
        spec.resolution_m = 0.05;
        spec.walls = vec![[[1.0, 1.0], [1.0, 1.0]]];
        assert!(error_of(&spec).contains("`world.walls[0]`"));
        spec.walls = vec![];
        spec.polygons = vec![vec![[0.0, 0.0], [1.0, f64::NAN], [1.0, 1.0]]];
        assert!(error_of(&spec).contains("`world.polygons[0][1]`"));
        spec.polygons = vec![vec![[0.0, 0.0], [1.0, 1.0]]];
        assert!(error_of(&spec).contains("at least 3"));
        spec.polygons = vec![];
        spec.wall_thickness_m = 3.0;
        assert!(error_of(&spec).contains("`world.wall_thickness_m`"));
    }

    #[test]
    fn spec_parses_with_defaults() {
        let spec: WorldSpec = serde_yaml_ng::from_str(
            "size_m: [12.0, 8.0]\nwalls: [[[6.0, 0.0], [6.0, 8.0]]]\nboxes: [{center: [4.0, 2.0], size: [1.0, 0.6]}]\n",
        )
        .expect("parses");
        assert!((spec.resolution_m - 0.05).abs() < 1e-12);
        assert!((spec.wall_thickness_m - 0.1).abs() < 1e-12);
        assert!(spec.boxes[0].yaw.abs() < 1e-12);
    }
}
