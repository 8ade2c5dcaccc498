//! Leaving a goal: a user who reached a goal facing a wall or furniture (a desk, a shelf) and
//! now sets off for another **backs out** first, as a person does, instead of turning on the
//! spot with the footprint's corners against the furniture.
//!
//! **Facing an obstacle**: the static map (what the user knows of the room: the costmap its
//! way is planned on) has a lethal cell within [`AHEAD_M`] ahead of the footprint's front, on
//! its centre line or either side. **Backing out**: straight back at [`BACK_OUT_SPEED_MPS`]
//! until the chair it sees is [`BACK_OUT_M`] from where it started, or [`BACK_OUT_MAX_S`] have
//! passed (a wall behind, or a chair that will not back), then it drives on along its way.

use wheelchair_core::costmap::{Costmap, LETHAL};
use wheelchair_core::footprint::Footprint;
use wheelchair_core::geometry::{Pose, Twist};

/// An obstacle this close ahead of the footprint's front makes the user back out, m.
pub const AHEAD_M: f64 = 0.4;
/// How far the user backs out, m.
pub const BACK_OUT_M: f64 = 0.6;
/// Speed of backing out, m/s.
pub const BACK_OUT_SPEED_MPS: f64 = 0.3;
/// Backing out ends after this at the latest, s.
pub const BACK_OUT_MAX_S: f64 = 4.0;
/// Spacing of the points checked ahead, m.
const STEP_M: f64 = 0.05;

/// The footprint's reach ahead of and behind the axle, and half its width, m: what the user
/// knows of its chair's size, to judge the room around it on the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outline {
    pub ahead_m: f64,
    pub behind_m: f64,
    pub half_width_m: f64,
}

impl Outline {
    pub fn of(footprint: &Footprint) -> Self {
        let vertices = footprint.vertices();
        Self {
            ahead_m: vertices.iter().map(|v| v.x).fold(0.0, f64::max),
            behind_m: vertices.iter().map(|v| -v.x).fold(0.0, f64::max),
            half_width_m: vertices.iter().map(|v| v.y.abs()).fold(0.0, f64::max),
        }
    }

    /// The free room on the map straight ahead of the front (`is_ahead`) or behind the back of
    /// the footprint at `pose`, up to `max_m`, m: the distance to the first lethal cell on the
    /// centre line or either side, in steps of 5 cm.
    pub fn room_m(&self, pose: &Pose, costmap: &Costmap, is_ahead: bool, max_m: f64) -> f64 {
        let steps = (max_m / STEP_M).round() as usize;
        let (edge_m, sign) = if is_ahead {
            (self.ahead_m, 1.0)
        } else {
            (self.behind_m, -1.0)
        };
        (0..=steps)
            .find(|&k| {
                let x = sign * (edge_m + STEP_M * k as f64);
                [-self.half_width_m, 0.0, self.half_width_m]
                    .iter()
                    .any(|&y| {
                        let point = pose.point_in_world(nalgebra::Point2::new(x, y));
                        costmap.cost_at(point) >= LETHAL
                    })
            })
            .map_or(max_m, |k| STEP_M * k as f64)
    }

    /// Whether the map has an obstacle within [`AHEAD_M`] ahead of the front at `pose`.
    pub fn is_facing_obstacle(&self, pose: &Pose, costmap: &Costmap) -> bool {
        self.room_m(pose, costmap, true, AHEAD_M + STEP_M) <= AHEAD_M + 1e-9
    }
}

/// Backing out of a goal, when under way.
#[derive(Debug, Clone, Default)]
pub struct Departure {
    /// where it started and when it ends at the latest
    from: Option<(Pose, f64)>,
}

impl Departure {
    /// Starts backing out when the chair at `pose` faces an obstacle; returns whether it did.
    pub fn begin(&mut self, t_s: f64, pose: &Pose, outline: &Outline, costmap: &Costmap) -> bool {
        if outline.is_facing_obstacle(pose, costmap) {
            self.from = Some((*pose, t_s + BACK_OUT_MAX_S));
            true
        } else {
            false
        }
    }

    /// While backing out, the twist the user asks for; `None` once it is done (or was never
    /// started). `seen`: the pose the user perceives.
    pub fn back_out(&mut self, t_s: f64, seen: &Pose) -> Option<Twist> {
        let (from, until_s) = self.from?;
        if seen.distance_to(&from) >= BACK_OUT_M || t_s >= until_s - 1e-9 {
            self.from = None;
            return None;
        }
        Some(Twist::new(-BACK_OUT_SPEED_MPS, 0.0))
    }

    pub fn is_under_way(&self) -> bool {
        self.from.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wheelchair_core::config::Config;
    use wheelchair_core::costmap::layered::LayeredCostmap;
    use wheelchair_core::map::world::{WorldSpec, rasterize};

    #[test]
    fn a_chair_at_a_desk_backs_out_and_one_in_the_open_does_not() {
        // a desk whose near edge is at x = 5.6 (as WST task 9's table)
        let spec: WorldSpec = toml::from_str(
            "size_m = [8.0, 6.0]\nresolution_m = 0.05\n\
             boxes = [{ center = [6.0, 3.0], size = [0.8, 2.0], yaw = 0.0 }]",
        )
        .expect("world spec");
        let grid = rasterize(&spec).expect("world");
        let config = Config::default();
        let costmap = LayeredCostmap::new(&grid, &config.costmap, &config.robot.footprint);
        let front = Outline::of(&config.robot.footprint);
        assert_eq!(front.ahead_m, 0.48);
        assert_eq!(front.behind_m, 0.24);
        assert_eq!(front.half_width_m, 0.25);
        let mut departure = Departure::default();
        // parked: the front 0.2 m from the edge
        let parked = Pose::new(4.92, 3.0, 0.0);
        assert!(departure.begin(0.0, &parked, &front, costmap.master()));
        let twist = departure.back_out(0.1, &parked).expect("backing out");
        assert!(twist.v_mps < 0.0 && twist.w_radps == 0.0);
        // 0.55 m back: still backing; 0.62 m: done
        assert!(
            departure
                .back_out(1.9, &Pose::new(4.37, 3.0, 0.0))
                .is_some()
        );
        assert_eq!(departure.back_out(2.0, &Pose::new(4.3, 3.0, 0.0)), None);
        assert!(!departure.is_under_way());
        // facing away from the desk, or 1 m from it: no need
        assert!(!departure.begin(0.0, &Pose::new(4.92, 3.0, 3.1), &front, costmap.master()));
        assert!(!departure.begin(0.0, &Pose::new(4.1, 3.0, 0.0), &front, costmap.master()));
        // the room: 0.2 m to the table ahead; behind, the open room up to the limit
        let room = front.room_m(&parked, costmap.master(), true, 1.0);
        assert!((0.15..=0.25).contains(&room), "{room} (5 cm cells)");
        assert_eq!(front.room_m(&parked, costmap.master(), false, 1.0), 1.0);
        // a chair that will not back: it gives up after 4 s
        assert!(departure.begin(10.0, &parked, &front, costmap.master()));
        assert!(departure.back_out(13.9, &parked).is_some());
        assert_eq!(departure.back_out(14.0, &parked), None);
    }
}
