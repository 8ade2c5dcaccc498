//! Goal-directed driving: what a user who knows the way means to do with the stick (SPEC §14).
//!
//! The user knows the map: the static costmap of the grid (the configuration's costmap
//! settings and the unpadded footprint, as the controller's; [`static_costmap`], built once and
//! shared by all the goals a user may head for) and the cost-to-go field of the user's goal on
//! it, computed the first time the goal is asked about (a pure function of the costmap, the goal
//! and the planner's configuration, so when changes nothing: a run that ends at its first goal
//! never pays for the fields of its tour). Each tick, from the pose the user perceives:
//!
//! 1. **Reached**: within [`STOP_RADIUS_M`] of the goal the user first turns on the spot to
//!    face the way the goal faces (a desk, a door, a shelf: people park facing what they came
//!    for), until within [`ALIGN_TOLERANCE_RAD`] of it, past it (one way only: the user does
//!    not turn back for an overshoot) or for at most [`ALIGN_MAX_S`]; then the
//!    stick is centred, and stays so (the user is done) unless the chair is pushed more than
//!    [`RESUME_RADIUS_M`] away.
//! 2. **Target**: the point [`LOOKAHEAD_M`] ahead along the goal's path
//!    ([`CostField::lookahead_target`]), or the goal itself when the field has no path from
//!    the pose (a pose inside the inflated band of a wall): straight at it. In the chair frame
//!    it lies at `(x, y)`, at the bearing `φ = atan2(y, x)` and distance `ℓ`.
//! 3. **Pure pursuit**: the arc through the target has curvature `κ = 2y/ℓ²`. The wanted
//!    speed is `v = min(v_max · s_cruise · max(0, 1 − |φ|/φ_rotate), √(2·a·(d − r_stop)))`
//!    (slower the more the target is off the nose, and a braking profile of the chair's own
//!    deceleration `a` over the distance `d` left to the goal), at least [`CREEP_SPEED_MPS`]
//!    while the target is ahead. **Braking is a release**, as in the logs' move-and-brake runs
//!    (the stick goes from the plateau back to centre in a median 0.2 s): once the chair, at
//!    the speed the user perceives, needs all the distance left to stop (`v²/2a ≥ d − r_stop`)
//!    the user lets go of the stick and lets the chair brake, and pushes again only if it
//!    stopped short. The wanted turn rate is `ω = κ·v`,
//!    and at least `k·φ` in magnitude ([`HEADING_GAIN_PER_S`]) so that a slow chair still
//!    turns. When the target is more than `φ_rotate` = [`ROTATE_IN_PLACE_RAD`] off the nose the
//!    user rotates in place toward it (`v = 0`, `ω = ±s_rotate·ω_max`).
//! 4. **Reverse** (`[driver] reverse = true`, the WST reverse tasks): the user drives backward
//!    to the goal. A chair at `(x, y, θ)` backing at `(−v, ω)` moves exactly as one at
//!    `(x, y, θ + π)` driving at `(v, ω)`, so the rule above runs on the flipped pose, with the
//!    reverse speed limit as the top speed, and its `v` is negated.
//! 5. **Stick**: the user has learned the chair's mapping ([`manual_command`]): `(v, ω)` is
//!    turned back into axes with the dead band added back radially, so that the chair does
//!    what the user means.
//!
//! [`manual_command`]: wheelchair_core::sensing::joystick::manual_command

use std::cell::OnceCell;
use std::sync::Arc;

use wheelchair_core::config::{Config, Limits};
use wheelchair_core::costmap::Costmap;
use wheelchair_core::costmap::layered::LayeredCostmap;
use wheelchair_core::geometry::{Pose, Twist, angle_diff};
use wheelchair_core::planner::PlannerConfig;
use wheelchair_core::planner::field::CostField;

/// How far ahead along the path the user looks, m.
pub const LOOKAHEAD_M: f64 = 1.0;
/// The user is done within this distance of the goal, m.
pub const STOP_RADIUS_M: f64 = 0.2;
/// A done user drives again when the chair is pushed this far from the goal, m.
pub const RESUME_RADIUS_M: f64 = 0.6;
/// Share of full forward the user cruises at.
pub const CRUISE_STICK: f64 = 1.0;
/// Share of full turn the user rotates in place with.
pub const ROTATE_STICK: f64 = 0.6;
/// Beyond this bearing of the target the user rotates in place, rad (75°).
pub const ROTATE_IN_PLACE_RAD: f64 = 75.0 * std::f64::consts::PI / 180.0;
/// Slowest speed the user drives at while the target is ahead and the goal not reached, m/s.
pub const CREEP_SPEED_MPS: f64 = 0.12;
/// Least turn rate per radian of bearing, 1/s.
pub const HEADING_GAIN_PER_S: f64 = 1.5;
/// At the goal, the user faces the goal's heading within this, rad (15°).
pub const ALIGN_TOLERANCE_RAD: f64 = 15.0 * std::f64::consts::PI / 180.0;
/// The longest the user turns on the spot at the goal, s.
pub const ALIGN_MAX_S: f64 = 5.0;
/// The slowest turn rate the user aligns with, rad/s (a stick clearly out of its dead band).
pub const ALIGN_MIN_RATE_RADPS: f64 = 0.3;

/// What the user means to do: the axes `[forward, turn]`.
pub type Intent = [f64; 2];

/// The static costmap the user plans its way on: `grid` under the configuration's costmap
/// settings and the unpadded footprint (module docs).
pub fn static_costmap(grid: &wheelchair_core::map::OccupancyGrid, config: &Config) -> Arc<Costmap> {
    let costmap = LayeredCostmap::new(grid, &config.costmap, &config.robot.footprint);
    Arc::new(costmap.master().clone())
}

/// The goal, its field and the driving rule.
#[derive(Debug, Clone)]
pub struct Pursuit {
    costmap: Arc<Costmap>,
    goal: Pose,
    planner: PlannerConfig,
    /// the goal's field on `costmap`, computed when first needed ([`Pursuit::field`])
    field: OnceCell<CostField>,
    limits: Limits,
    dead_band: f64,
    is_done: bool,
    is_reverse: bool,
    tick_s: f64,
    /// how long the user has been turning to the goal's heading on this arrival, s
    aligning_s: f64,
    /// the way it turns to the goal's heading (+1 left, −1 right) once it has started
    aligning_sign: Option<f64>,
}

impl Pursuit {
    /// Builds the static costmap of `grid` for a user that drives forward to `goal` (the
    /// goal's field is computed on first use); one user with several goals shares one costmap
    /// through [`Pursuit::on`].
    pub fn new(grid: &wheelchair_core::map::OccupancyGrid, goal: Pose, config: &Config) -> Self {
        Self::driving(grid, goal, config, false)
    }

    /// As [`Pursuit::new`]; `is_reverse`: the user backs to the goal (step 4 of the module
    /// docs).
    pub fn driving(
        grid: &wheelchair_core::map::OccupancyGrid,
        goal: Pose,
        config: &Config,
        is_reverse: bool,
    ) -> Self {
        Self::on(static_costmap(grid, config), goal, config, is_reverse)
    }

    /// As [`Pursuit::driving`], on a [`static_costmap`] already built (one for all the goals
    /// of a user).
    pub fn on(costmap: Arc<Costmap>, goal: Pose, config: &Config, is_reverse: bool) -> Self {
        Self {
            costmap,
            goal,
            planner: config.planner,
            field: OnceCell::new(),
            limits: config.robot.limits,
            dead_band: config.joystick_dead_band,
            is_done: false,
            is_reverse,
            tick_s: config.tick_s(),
            aligning_s: 0.0,
            aligning_sign: None,
        }
    }

    pub fn goal(&self) -> Pose {
        self.goal
    }

    /// The goal's cost-to-go field, computed on first use.
    fn field(&self) -> &CostField {
        self.field
            .get_or_init(|| CostField::compute(Arc::clone(&self.costmap), self.goal, &self.planner))
    }

    /// Whether the user considers the goal reached.
    pub fn is_done(&self) -> bool {
        self.is_done
    }

    /// Whether the user backs to this goal.
    pub fn is_reverse(&self) -> bool {
        self.is_reverse
    }

    /// Forgets that the goal was reached (the user sets off for it again).
    pub fn restart(&mut self) {
        self.is_done = false;
        self.aligning_s = 0.0;
        self.aligning_sign = None;
    }

    /// The static costmap the user's way is planned on (what the user knows of the room).
    pub fn costmap(&self) -> &Costmap {
        &self.costmap
    }

    /// The intended axes from the pose the user perceives.
    pub fn intent(&mut self, pose: &Pose, speed_mps: f64) -> Intent {
        let wanted = self.wanted(pose, speed_mps);
        stick_for(wanted.v_mps, wanted.w_radps, &self.limits, self.dead_band)
    }

    /// What the user wants the chair to do from the pose it perceives, `(v, ω)`: steps 1–4 of
    /// the module docs (zero when done, and while braking by release).
    pub fn wanted(&mut self, pose: &Pose, speed_mps: f64) -> Twist {
        let goal = self.goal;
        let to_goal_m = pose.distance_to(&goal);
        let is_at_goal = self.is_done || self.aligning_sign.is_some();
        if is_at_goal && to_goal_m > RESUME_RADIUS_M {
            self.restart();
        }
        if self.is_done {
            return Twist::ZERO;
        }
        // from the first tick within the stop radius the user is at the goal, and aligns there
        // even if the chair rolls a little past it
        if to_goal_m <= STOP_RADIUS_M || self.aligning_sign.is_some() {
            let error = angle_diff(goal.theta, pose.theta);
            let sign = *self.aligning_sign.get_or_insert(error.signum());
            let is_past = error.signum() != sign;
            if error.abs() > ALIGN_TOLERANCE_RAD && !is_past && self.aligning_s < ALIGN_MAX_S {
                self.aligning_s += self.tick_s;
                // a chair whose top turn rate is slow turns at that (clamp would panic)
                let fastest = ROTATE_STICK * self.limits.max_turn_rate_radps;
                let rate = (HEADING_GAIN_PER_S * error.abs())
                    .max(ALIGN_MIN_RATE_RADPS)
                    .min(fastest);
                return Twist::new(0.0, rate.copysign(error));
            }
            self.is_done = true;
            return Twist::ZERO;
        }
        // backing up: the rule runs on the flipped chair (module docs, step 4)
        let (pose, speed_mps, limits) = if self.is_reverse {
            let mut limits = self.limits;
            limits.max_forward_speed_mps = limits.max_reverse_speed_mps;
            (flipped(pose), -speed_mps, limits)
        } else {
            (*pose, speed_mps, self.limits)
        };
        let pose = &pose;
        let target = self.target(pose);
        let remaining_m = self.field().value_at(pose.position());
        let remaining_m = if remaining_m.is_finite() {
            remaining_m
        } else {
            to_goal_m
        };
        let braking_m = speed_mps.max(0.0).powi(2) / (2.0 * self.limits.accel_limit_mps2);
        if speed_mps > CREEP_SPEED_MPS && braking_m >= remaining_m - STOP_RADIUS_M {
            return Twist::ZERO;
        }
        let (v_mps, w_radps) = pure_pursuit(pose, target, remaining_m, &limits);
        let v_mps = if self.is_reverse { -v_mps } else { v_mps };
        Twist::new(v_mps, w_radps)
    }

    /// The bearing of the user's target (step 2) from the way the user travels — the nose, or
    /// for a reversing user the back — rad, > 0 on the left of that way.
    pub fn target_bearing(&self, pose: &Pose) -> f64 {
        let pose = if self.is_reverse {
            flipped(pose)
        } else {
            *pose
        };
        let in_chair = pose.point_in_chair(self.target(&pose));
        in_chair.y.atan2(in_chair.x)
    }

    /// The cost-to-go from `pose` to the goal along the user's way, m (`∞` without a path).
    pub fn remaining_m(&self, pose: &Pose) -> f64 {
        self.field().value_at(pose.position())
    }

    /// The point [`LOOKAHEAD_M`] ahead along the path from `pose` (the goal without a path).
    fn target(&self, pose: &Pose) -> nalgebra::Point2<f64> {
        self.field()
            .lookahead_target(pose, LOOKAHEAD_M)
            .map_or(self.goal.position(), |t| t.position())
    }
}

/// The chair turned round: a chair backing at `(−v, ω)` moves as this one driving at `(v, ω)`.
fn flipped(pose: &Pose) -> Pose {
    Pose::new(pose.x, pose.y, pose.theta + std::f64::consts::PI)
}

/// The wanted `(v, ω)` toward a map-frame `target` from `pose`, with `remaining_m` left to the
/// goal (step 3 of the module docs, without the release).
pub fn pure_pursuit(
    pose: &Pose,
    target: nalgebra::Point2<f64>,
    remaining_m: f64,
    limits: &Limits,
) -> (f64, f64) {
    let in_chair = pose.point_in_chair(target);
    let bearing_rad = in_chair.y.atan2(in_chair.x);
    let distance_sq_m2 = in_chair.x * in_chair.x + in_chair.y * in_chair.y;
    if bearing_rad.abs() > ROTATE_IN_PLACE_RAD || distance_sq_m2 <= 1e-12 {
        let w = ROTATE_STICK * limits.max_turn_rate_radps * bearing_rad.signum();
        return (0.0, w);
    }
    let v_max = limits.max_forward_speed_mps;
    let braking_mps =
        (2.0 * limits.accel_limit_mps2 * (remaining_m - STOP_RADIUS_M).max(0.0)).sqrt();
    let v = (v_max * CRUISE_STICK * (1.0 - bearing_rad.abs() / ROTATE_IN_PLACE_RAD))
        .min(braking_mps)
        .max(CREEP_SPEED_MPS.min(v_max));
    let curvature_per_m = 2.0 * in_chair.y / distance_sq_m2;
    let w_pursuit = curvature_per_m * v;
    let w_floor = HEADING_GAIN_PER_S * bearing_rad;
    let w = if w_pursuit.abs() >= w_floor.abs() {
        w_pursuit
    } else {
        w_floor
    };
    (
        v,
        w.clamp(-limits.max_turn_rate_radps, limits.max_turn_rate_radps),
    )
}

/// The axes whose manual mapping is `(v, ω)` (clamped to the stick's range): the inverse of
/// `manual_command`'s radial dead-band removal and scaling.
pub fn stick_for(v_mps: f64, w_radps: f64, limits: &Limits, dead_band: f64) -> Intent {
    let scale = |x: f64, max: f64| if max > 0.0 { x / max } else { 0.0 };
    let forward = if v_mps >= 0.0 {
        scale(v_mps, limits.max_forward_speed_mps)
    } else {
        scale(v_mps, limits.max_reverse_speed_mps)
    };
    let turn = scale(w_radps, limits.max_turn_rate_radps);
    let (forward, turn) = (forward.clamp(-1.0, 1.0), turn.clamp(-1.0, 1.0));
    let magnitude = forward.hypot(turn);
    if magnitude <= 1e-9 {
        return [0.0, 0.0];
    }
    let deflection = dead_band + (1.0 - dead_band) * magnitude;
    let gain = deflection / magnitude;
    [
        (forward * gain).clamp(-1.0, 1.0),
        (turn * gain).clamp(-1.0, 1.0),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;
    use wheelchair_core::map::world::{WorldSpec, rasterize};
    use wheelchair_core::sensing::joystick::{Joystick, manual_command};

    fn open_world() -> wheelchair_core::map::OccupancyGrid {
        let spec: WorldSpec =
            toml::from_str("size_m = [12.0, 8.0]\nresolution_m = 0.05").expect("world spec");
        rasterize(&spec).expect("world")
    }

    #[test]
    fn a_point_on_the_left_turns_left_and_on_the_right_turns_right() {
        let limits = Config::default().robot.limits;
        let pose = Pose::new(1.0, 1.0, 0.0);
        let (v, w) = pure_pursuit(&pose, Point2::new(2.0, 1.5), 5.0, &limits);
        assert!(v > 0.0 && w > 0.0, "left: v {v}, w {w}");
        let (v, w) = pure_pursuit(&pose, Point2::new(2.0, 0.5), 5.0, &limits);
        assert!(v > 0.0 && w < 0.0, "right: v {v}, w {w}");
        // straight ahead: straight on at cruise
        let (v, w) = pure_pursuit(&pose, Point2::new(2.0, 1.0), 5.0, &limits);
        assert!((v - limits.max_forward_speed_mps).abs() < 1e-9 && w.abs() < 1e-12);
        // behind on the left: rotate in place to the left
        let (v, w) = pure_pursuit(&pose, Point2::new(0.0, 1.2), 5.0, &limits);
        assert!(v == 0.0 && w > 0.0, "behind: v {v}, w {w}");
        // near the goal: slower
        let (v, _) = pure_pursuit(&pose, Point2::new(1.5, 1.0), 0.3, &limits);
        assert!((CREEP_SPEED_MPS..0.6).contains(&v), "near the goal: v {v}");
    }

    #[test]
    fn the_stick_maps_back_to_the_wanted_command() {
        let config = Config::default();
        let limits = config.robot.limits;
        for (v, w) in [
            (0.5, 0.2),
            (1.0, 0.0),
            (0.0, -0.4),
            (0.12, 0.05),
            (-0.3, 0.1),
        ] {
            let [f, t] = stick_for(v, w, &limits, config.joystick_dead_band);
            let cmd = manual_command(Joystick::new(f, t), config.joystick_dead_band, &limits);
            assert!(
                (cmd.v_mps - v).abs() < 1e-9 && (cmd.w_radps - w).abs() < 1e-9,
                "({v}, {w}) -> stick ({f}, {t}) -> {cmd:?}"
            );
        }
    }

    #[test]
    fn a_reversing_user_backs_toward_a_goal_behind_and_turns_its_tail_toward_it() {
        let config = Config::default();
        let grid = open_world();
        // goal 3 m behind a chair facing +x
        let mut pursuit = Pursuit::driving(&grid, Pose::new(3.0, 4.0, 0.0), &config, true);
        let [f, t] = pursuit.intent(&Pose::new(6.0, 4.0, 0.0), 0.0);
        assert!(f < -0.5 && t.abs() < 0.05, "straight back: ({f}, {t})");
        // goal behind and to the left (+y): backing toward it turns the tail left, i.e. the
        // nose right (ω < 0)
        let mut pursuit = Pursuit::driving(&grid, Pose::new(3.0, 5.0, 0.0), &config, true);
        let [f, t] = pursuit.intent(&Pose::new(6.0, 4.0, 0.0), 0.0);
        assert!(f < 0.0 && t < 0.0, "back and left: ({f}, {t})");
        // at the reverse limit the stick is full back, and the chair is not asked for more
        let cmd = wheelchair_core::sensing::joystick::manual_command(
            Joystick::new(f, t),
            config.joystick_dead_band,
            &config.robot.limits,
        );
        assert!(cmd.v_mps >= -config.robot.limits.max_reverse_speed_mps - 1e-9);
    }

    #[test]
    fn the_user_steers_toward_a_goal_on_the_left_and_stops_at_it() {
        let config = Config::default();
        let grid = open_world();
        let mut pursuit = Pursuit::new(&grid, Pose::new(6.0, 6.0, 0.0), &config);
        let [f, t] = pursuit.intent(&Pose::new(5.0, 3.0, 0.0), 0.0);
        assert!(t > 0.1 && f >= 0.0, "goal up-left: stick ({f}, {t})");
        let north = Pose::new(6.0, 2.0, std::f64::consts::FRAC_PI_2);
        let [f, t] = pursuit.intent(&north, 0.5);
        assert!(f > 0.9 && t.abs() < 0.05, "goal straight ahead: ({f}, {t})");
        // at 1 m/s, 0.6 m before the goal: the chair needs 0.5 m to stop, the user lets go
        let close = Pose::new(6.0, 5.4, std::f64::consts::FRAC_PI_2);
        assert_eq!(pursuit.intent(&close, 1.0), [0.0, 0.0]);
        // stopped there, the user creeps on
        let [f, _] = pursuit.intent(&close, 0.0);
        assert!(f > 0.1, "stopped short: forward {f}");
        assert!(!pursuit.is_done());
        // at the goal it first turns on the spot to face the goal's way (0 rad), then rests
        let [f, t] = pursuit.intent(&Pose::new(6.1, 5.9, 1.0), 0.0);
        assert!(
            f == 0.0 && t < -0.1,
            "facing 1 rad left of the goal: ({f}, {t})"
        );
        assert!(!pursuit.is_done());
        assert_eq!(pursuit.intent(&Pose::new(6.1, 5.9, 0.1), 0.0), [0.0, 0.0]);
        assert!(pursuit.is_done());
        // it stays done nearby, and drives again when pushed away
        assert_eq!(pursuit.intent(&Pose::new(6.4, 6.0, 0.0), 0.0), [0.0, 0.0]);
        assert_ne!(pursuit.intent(&Pose::new(4.0, 6.0, 0.0), 0.0), [0.0, 0.0]);
    }
}
