//! The chair's footprint: a convex polygon in the chair frame (SPEC §3).
//!
//! The polygon is given relative to the axle centre, counter-clockwise or clockwise (it is
//! reordered). Padding grows every edge outward by the same distance and joins them with mitred
//! corners, so the padded polygon contains every point within the padding of the original.

use nalgebra::Point2;
use parry2d_f64::shape::ConvexPolygon;
use thiserror::Error;

use crate::geometry::Pose;

#[derive(Debug, Error, PartialEq)]
pub enum FootprintError {
    #[error("a footprint needs at least 3 vertices, got {0}")]
    TooFewVertices(usize),
    #[error("footprint vertex {index} is not finite")]
    NotFinite { index: usize },
    #[error("the footprint polygon is not convex (at vertex {index}) or has repeated vertices")]
    NotConvex { index: usize },
    #[error("the footprint must contain the axle centre (0, 0)")]
    AxleOutside,
    #[error("padding must be finite and ≥ 0 m, got {0}")]
    BadPadding(f64),
}

/// A convex footprint polygon, counter-clockwise, in the chair frame (metres).
#[derive(Debug, Clone)]
pub struct Footprint {
    vertices: Vec<Point2<f64>>,
    shape: ConvexPolygon,
    inscribed_radius_m: f64,
    circumscribed_radius_m: f64,
    /// bounding box in the chair frame: min x, min y, max x, max y
    bounds: [f64; 4],
    /// each edge's outward unit normal `n` and offset `n · a` (a vertex `a` of the edge): the
    /// edge's line is `n · p = offset`, the polygon is where `n · p ≤ offset` for every edge
    edge_lines: Vec<(nalgebra::Vector2<f64>, f64)>,
}

impl Footprint {
    /// Builds a footprint from vertices in the chair frame. Rejects non-convex polygons and
    /// polygons that do not contain the axle centre.
    pub fn new(vertices: &[[f64; 2]]) -> Result<Self, FootprintError> {
        if vertices.len() < 3 {
            return Err(FootprintError::TooFewVertices(vertices.len()));
        }
        if let Some(index) = vertices
            .iter()
            .position(|v| !v[0].is_finite() || !v[1].is_finite())
        {
            return Err(FootprintError::NotFinite { index });
        }
        let mut points: Vec<Point2<f64>> =
            vertices.iter().map(|v| Point2::new(v[0], v[1])).collect();
        if signed_area(&points) < 0.0 {
            points.reverse();
        }
        let n = points.len();
        for i in 0..n {
            let a = points[i];
            let b = points[(i + 1) % n];
            let c = points[(i + 2) % n];
            if cross(b - a, c - b) <= 0.0 {
                return Err(FootprintError::NotConvex { index: (i + 1) % n });
            }
        }
        let inscribed_radius_m = edges(&points)
            .map(|(a, b)| signed_edge_distance(a, b, Point2::origin()))
            .fold(f64::INFINITY, f64::min);
        if inscribed_radius_m <= 0.0 {
            return Err(FootprintError::AxleOutside);
        }
        let circumscribed_radius_m = points.iter().map(|p| p.coords.norm()).fold(0.0, f64::max);
        let shape = ConvexPolygon::from_convex_polyline(points.clone())
            .ok_or(FootprintError::NotConvex { index: 0 })?;
        let bounds = points.iter().fold(
            [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ],
            |[a, b, c, d], p| [a.min(p.x), b.min(p.y), c.max(p.x), d.max(p.y)],
        );
        let edge_lines = edges(&points)
            .map(|(a, b)| {
                let n = outward_normal(a, b);
                (n, n.dot(&a.coords))
            })
            .collect();
        Ok(Self {
            bounds,
            edge_lines,
            vertices: points,
            shape,
            inscribed_radius_m,
            circumscribed_radius_m,
        })
    }

    /// The default SmartWheeler rectangle: x ∈ [−0.24, 0.48] m, y ∈ [−0.25, 0.25] m.
    pub fn rectangle(
        x_min: f64,
        x_max: f64,
        y_min: f64,
        y_max: f64,
    ) -> Result<Self, FootprintError> {
        Self::new(&[
            [x_min, y_min],
            [x_max, y_min],
            [x_max, y_max],
            [x_min, y_max],
        ])
    }

    /// This polygon grown outward by `padding_m` on every edge (mitred corners).
    pub fn padded(&self, padding_m: f64) -> Result<Self, FootprintError> {
        if !padding_m.is_finite() || padding_m < 0.0 {
            return Err(FootprintError::BadPadding(padding_m));
        }
        if padding_m == 0.0 {
            return Ok(self.clone());
        }
        let n = self.vertices.len();
        let grown: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let prev = self.vertices[(i + n - 1) % n];
                let here = self.vertices[i];
                let next = self.vertices[(i + 1) % n];
                let n1 = outward_normal(prev, here);
                let n2 = outward_normal(here, next);
                // The corner moves along the bisector so both edges move out by `padding_m`.
                let bisector = n1 + n2;
                let scale = padding_m * 2.0 / bisector.norm_squared();
                let p = here + bisector * scale;
                [p.x, p.y]
            })
            .collect();
        Self::new(&grown)
    }

    pub fn vertices(&self) -> &[Point2<f64>] {
        &self.vertices
    }

    /// The parry2d shape, for exact point tests.
    pub fn shape(&self) -> &ConvexPolygon {
        &self.shape
    }

    /// Distance from the axle centre to the nearest edge.
    pub fn inscribed_radius_m(&self) -> f64 {
        self.inscribed_radius_m
    }

    /// Distance from the axle centre to the farthest vertex.
    pub fn circumscribed_radius_m(&self) -> f64 {
        self.circumscribed_radius_m
    }

    /// The vertices placed at `pose` in the map frame.
    pub fn vertices_at(&self, pose: &Pose) -> impl Iterator<Item = Point2<f64>> + '_ {
        let pose = *pose;
        self.vertices.iter().map(move |v| pose.point_in_world(*v))
    }

    /// Whether a chair-frame point lies inside or on the polygon (exact, parry2d, after a
    /// bounding-box rejection).
    pub fn contains_point_in_chair(&self, point_in_chair: Point2<f64>) -> bool {
        use parry2d_f64::query::PointQuery;
        let [x0, y0, x1, y1] = self.bounds;
        let p = point_in_chair;
        p.x >= x0 && p.x <= x1 && p.y >= y0 && p.y <= y1 && self.shape.contains_local_point(&p)
    }

    /// A lower bound of the distance from a chair-frame point to the polygon: the largest
    /// distance of the point beyond one of the edges' lines (a convex polygon lies on the inner
    /// side of each), or beyond one of its bounding box's sides, whichever is larger; so
    /// positive only outside. Exact where the nearest point of the polygon lies inside an edge,
    /// less near a vertex; a few multiplications per edge, no projection, and only four
    /// subtractions when the bounding box alone shows the point to be at least `enough_m` away.
    pub fn distance_lower_bound_in_chair(&self, point_in_chair: Point2<f64>, enough_m: f64) -> f64 {
        let p = point_in_chair;
        let [x0, y0, x1, y1] = self.bounds;
        let beyond_box = (x0 - p.x).max(p.x - x1).max(y0 - p.y).max(p.y - y1);
        if beyond_box >= enough_m {
            return beyond_box;
        }
        self.edge_lines
            .iter()
            .map(|(n, offset)| n.dot(&p.coords) - offset)
            .fold(beyond_box, f64::max)
    }

    /// Signed distance from a chair-frame point to the polygon boundary: positive outside,
    /// negative inside. Exact for convex polygons.
    pub fn signed_distance_in_chair(&self, point_in_chair: Point2<f64>) -> f64 {
        use parry2d_f64::query::PointQuery;
        let projection = self.shape.project_local_point(&point_in_chair, false);
        let d = (projection.point - point_in_chair).norm();
        if projection.is_inside { -d } else { d }
    }
}

fn edges(points: &[Point2<f64>]) -> impl Iterator<Item = (Point2<f64>, Point2<f64>)> + '_ {
    let n = points.len();
    (0..n).map(move |i| (points[i], points[(i + 1) % n]))
}

fn cross(a: nalgebra::Vector2<f64>, b: nalgebra::Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

fn signed_area(points: &[Point2<f64>]) -> f64 {
    0.5 * edges(points)
        .map(|(a, b)| a.x * b.y - b.x * a.y)
        .sum::<f64>()
}

/// Unit normal pointing out of a counter-clockwise polygon's edge `a → b`.
fn outward_normal(a: Point2<f64>, b: Point2<f64>) -> nalgebra::Vector2<f64> {
    // `Footprint::new` rejects repeated vertices, so an edge is never of zero length.
    let d = (b - a)
        .try_normalize(0.0)
        .unwrap_or_else(nalgebra::Vector2::x);
    nalgebra::Vector2::new(d.y, -d.x)
}

/// Distance from `p` to the line through edge `a → b`, positive on the inner side.
fn signed_edge_distance(a: Point2<f64>, b: Point2<f64>, p: Point2<f64>) -> f64 {
    -outward_normal(a, b).dot(&(p - a))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chair() -> Footprint {
        Footprint::rectangle(-0.24, 0.48, -0.25, 0.25).expect("valid rectangle")
    }

    #[test]
    fn rectangle_radii() {
        let f = chair();
        assert!((f.inscribed_radius_m() - 0.24).abs() < 1e-12);
        assert!((f.circumscribed_radius_m() - (0.48f64.hypot(0.25))).abs() < 1e-12);
    }

    #[test]
    fn padding_moves_every_edge_out() {
        let f = chair().padded(0.05).expect("padded");
        let xs: Vec<f64> = f.vertices().iter().map(|v| v.x).collect();
        let ys: Vec<f64> = f.vertices().iter().map(|v| v.y).collect();
        let (min_x, max_x) = (
            xs.iter().cloned().fold(f64::MAX, f64::min),
            xs.iter().cloned().fold(f64::MIN, f64::max),
        );
        let (min_y, max_y) = (
            ys.iter().cloned().fold(f64::MAX, f64::min),
            ys.iter().cloned().fold(f64::MIN, f64::max),
        );
        assert!((min_x + 0.29).abs() < 1e-12 && (max_x - 0.53).abs() < 1e-12);
        assert!((min_y + 0.30).abs() < 1e-12 && (max_y - 0.30).abs() < 1e-12);
    }

    #[test]
    fn clockwise_input_is_accepted() {
        let f = Footprint::new(&[[-0.2, 0.2], [0.4, 0.2], [0.4, -0.2], [-0.2, -0.2]]).expect("cw");
        assert!(f.contains_point_in_chair(Point2::new(0.3, 0.1)));
        assert!(!f.contains_point_in_chair(Point2::new(0.5, 0.1)));
    }

    #[test]
    fn rejects_bad_polygons() {
        assert_eq!(
            Footprint::new(&[[0.0, 0.0], [1.0, 0.0]]).unwrap_err(),
            FootprintError::TooFewVertices(2)
        );
        let dart = [[-1.0, -1.0], [1.0, 0.0], [-1.0, 1.0], [-0.5, 0.0]];
        assert!(matches!(
            Footprint::new(&dart),
            Err(FootprintError::NotConvex { .. })
        ));
        let away = [[1.0, -1.0], [2.0, -1.0], [2.0, 1.0], [1.0, 1.0]];
        assert_eq!(
            Footprint::new(&away).unwrap_err(),
            FootprintError::AxleOutside
        );
        assert!(matches!(
            Footprint::new(&[[0.0, f64::NAN], [1.0, 0.0], [0.0, 1.0]]),
            Err(FootprintError::NotFinite { index: 0 })
        ));
        assert_eq!(
            chair().padded(-0.1).unwrap_err(),
            FootprintError::BadPadding(-0.1)
        );
    }

    #[test]
    fn distance_lower_bound_is_below_the_distance_and_exact_off_an_edge() {
        let f = chair().padded(0.05).expect("padded");
        // beside the front edge (x = 0.53): exact
        let b = f.distance_lower_bound_in_chair(Point2::new(0.63, 0.1), f64::INFINITY);
        assert!((b - 0.10).abs() < 1e-12, "{b}");
        // off the front-left corner (0.53, 0.30) by (0.03, 0.04): the distance is 0.05, the
        // bound the larger of the two edge distances, 0.04
        let b = f.distance_lower_bound_in_chair(Point2::new(0.56, 0.34), f64::INFINITY);
        assert!((b - 0.04).abs() < 1e-12, "{b}");
        // inside: not positive
        assert!(f.distance_lower_bound_in_chair(Point2::new(0.1, 0.0), f64::INFINITY) < 0.0);
        let mut k = 0u64;
        for i in 0..200 {
            for j in 0..200 {
                let p = Point2::new(-1.5 + 0.015 * f64::from(i), -1.5 + 0.015 * f64::from(j));
                let distance = f.signed_distance_in_chair(p);
                let bound = f.distance_lower_bound_in_chair(p, f64::INFINITY);
                let quick = f.distance_lower_bound_in_chair(p, 0.1);
                assert!(quick <= bound + 1e-15 && (quick >= 0.1 || quick == bound));
                if distance > 0.0 {
                    assert!(bound <= distance + 1e-12, "{p:?}: {bound} > {distance}");
                    k += 1;
                } else {
                    assert!(bound <= 1e-12, "{p:?}: {bound} inside");
                }
            }
        }
        assert!(k > 30_000);
    }

    #[test]
    fn signed_distance_is_exact_for_rectangle() {
        let f = chair();
        assert!((f.signed_distance_in_chair(Point2::new(0.58, 0.0)) - 0.10).abs() < 1e-12);
        assert!((f.signed_distance_in_chair(Point2::new(0.0, 0.0)) + 0.24).abs() < 1e-12);
        let corner = f.signed_distance_in_chair(Point2::new(0.51, 0.29));
        assert!((corner - 0.05).abs() < 1e-12);
    }
}
