//! The value `V_g(x)` of a goal and the user's `Q_g(x, u)` (SPEC §6, eq. 6.10, 6.12).
//!
//! `V = V_trans(d_trans) + ν_rot·V_rot(d_rot)`, with `d_trans` the geodesic distance read from
//! the goal's cost-to-go field and `d_rot` the heading error toward the goal's look-ahead
//! target (or, within `δ_trans` of the goal, toward the goal's own orientation).
//!
//! **Through a target** (thesis §6.4.6: `V_κ` is the cost-to-go for a specific target): a value
//! made for a target `κ` ([`GoalValue::with_target`]) measures `d_trans(x) = |x − κ| + D(κ)`,
//! the straight line to the target (which the chair can see) plus the field's value there. A
//! field of an 8-connected grid measures octile distances, whose gradient is off by up to 22°
//! away from the grid's axes and diagonals: read directly at the chair it makes a step sideways
//! to a diagonal goal look like a step away from it (`b ≥ 0.9` in 1.2 s in SPEC §6 case 1,
//! where the plain model of the SPEC takes about 1.7 s). Through a target, the local part is
//! Euclidean and the rest still goes round walls.
//!
//! The rotation reference is chosen once per tick from the chair's current pose and then held
//! for every pose evaluated on that tick (the predicted pose, the candidate actions), so the
//! evidence never jumps because a prediction step crossed `δ_trans`.
//!
//! Going beyond the thesis: a user who is **backing up** (their command's `v < 0`, decided once
//! per tick like the reference) is judged by where the chair's *back* points: `d_rot` is then
//! the heading error of `θ + π`. Without it, a user reversing toward a goal behind (WST tasks 2
//! and 4) looks like one turning away from it, and assistance cancels every turn they make.

use nalgebra::Point2;

use super::config::PredictionConfig;
use super::huber::softmin;
use crate::geometry::Twist;
use crate::geometry::{Pose, angle_diff};
use crate::kinematics::transition;

/// What prediction needs to know about one goal: its pose, the geodesic distance to it, and
/// the pose some distance ahead along the path to it. Implemented by the planner's cost-to-go
/// field; tests use straight-line stand-ins.
pub trait GoalField {
    /// the goal pose
    fn goal(&self) -> Pose;
    /// cost-to-go from a map point, metres-equivalent; `f64::INFINITY` when unreachable
    fn distance_m(&self, point: Point2<f64>) -> f64;
    /// the pose about `distance_m` ahead of `pose` along its path to the goal
    fn lookahead_target(&self, pose: &Pose, distance_m: f64) -> Option<Pose>;

    /// The goal's targets as seen from `pose` (SPEC §5, §6 multi-target): the look-ahead
    /// target `first_m` ahead along the path, then up to `count − 1` more every `spacing_m`
    /// beyond it that the chair can see in a straight line (so a user cutting a corner toward
    /// a farther target is not mistaken for one turning away), ending at the goal. Empty when
    /// the goal is unreachable. The default has only the look-ahead target.
    fn targets_ahead(&self, pose: &Pose, first_m: f64, spacing_m: f64, count: usize) -> Vec<Pose> {
        let _ = (spacing_m, count);
        self.lookahead_target(pose, first_m).into_iter().collect()
    }
}

/// The heading a goal asks of the chair on this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RotationReference {
    /// face this point (the look-ahead target)
    Toward(Point2<f64>),
    /// take this heading (the goal's own orientation, near the goal)
    Heading(f64),
}

/// One goal candidate evaluated on one tick.
#[derive(Debug)]
pub struct GoalValue<'f, F: GoalField + ?Sized> {
    field: &'f F,
    config: &'f PredictionConfig,
    reference: RotationReference,
    /// the target the translation term goes through, and the field's value there
    via: Option<(Point2<f64>, f64)>,
    /// the user is backing up: the rotation term measures the chair's back
    is_backing: bool,
}

// Manual impls: a derive would ask `F: Copy`, but only the reference is copied.
impl<F: GoalField + ?Sized> Clone for GoalValue<'_, F> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<F: GoalField + ?Sized> Copy for GoalValue<'_, F> {}

impl<'f, F: GoalField + ?Sized> GoalValue<'f, F> {
    /// Prepares the evaluation of `field` from the chair's pose on this tick; `None` when the
    /// goal cannot be reached from there (an indeterminate goal).
    pub fn new(
        field: &'f F,
        config: &'f PredictionConfig,
        pose: &Pose,
        lookahead_m: f64,
    ) -> Option<Self> {
        let target = field.lookahead_target(pose, lookahead_m);
        Self::with_target(field, config, pose, target.unwrap_or(field.goal()))
    }

    /// As [`GoalValue::new`] with the rotation reference aimed at `target` (one of the goal's
    /// targets along its path, SPEC §6 multi-target): `None` when the goal cannot be reached
    /// from `pose`. Within `δ_trans` of the goal the goal's own orientation is the reference,
    /// whatever the target.
    pub fn with_target(
        field: &'f F,
        config: &'f PredictionConfig,
        pose: &Pose,
        target: Pose,
    ) -> Option<Self> {
        if !field.distance_m(pose.position()).is_finite() {
            return None;
        }
        let through = field.distance_m(target.position());
        let via = through.is_finite().then_some((target.position(), through));
        let mut value = Self {
            field,
            config,
            reference: RotationReference::Heading(field.goal().theta),
            via,
            is_backing: false,
        };
        if value.d_trans(pose) > config.translation.delta {
            value.reference = RotationReference::Toward(target.position());
        }
        Some(value)
    }

    /// The same evaluation for a user who is backing up (`true`): `d_rot` measures the
    /// heading of the chair's back (module docs).
    pub fn backing(self, is_backing: bool) -> Self {
        Self { is_backing, ..self }
    }

    pub fn reference(&self) -> RotationReference {
        self.reference
    }

    /// The goal pose.
    pub fn goal(&self) -> Pose {
        self.field.goal()
    }

    /// Geodesic distance from `pose` to the goal (through the target, when there is one).
    pub fn d_trans(&self, pose: &Pose) -> f64 {
        match self.via {
            Some((target, rest)) => (target - pose.position()).norm() + rest,
            None => self.field.distance_m(pose.position()),
        }
    }

    /// Absolute heading error of `pose` against this tick's rotation reference.
    pub fn d_rot(&self, pose: &Pose) -> f64 {
        let wanted = match self.reference {
            RotationReference::Heading(theta) => theta,
            RotationReference::Toward(target) => {
                let to = target - pose.position();
                if to.norm() < 1e-6 {
                    self.field.goal().theta
                } else {
                    to.y.atan2(to.x)
                }
            }
        };
        let facing = if self.is_backing {
            pose.theta + std::f64::consts::PI
        } else {
            pose.theta
        };
        angle_diff(wanted, facing).abs()
    }

    /// `V(x) = V_trans + ν_rot·V_rot`.
    pub fn value(&self, pose: &Pose) -> f64 {
        let c = self.config;
        c.translation.value(self.d_trans(pose))
            + c.rotation_weight * c.rotation.value(self.d_rot(pose))
    }

    /// `C(x)`: the user's cost of one step of `dt_s` from `pose`.
    pub fn step_cost(&self, pose: &Pose, dt_s: f64) -> f64 {
        let c = self.config;
        c.translation.step_cost(self.d_trans(pose), dt_s)
            + c.rotation_weight * c.rotation.step_cost(self.d_rot(pose), dt_s)
    }
}

/// The evidence one user command gives for a goal: `V_g(x) − Q_g(x, u)` with
/// `Q_g(x, u) = C(x) + V_g(T(x, D(u), Δt))` (eq. 6.9, 6.10), each softmin-combined over the
/// goal's candidates (eq. 6.20). `≤ 0` for any command at or below unit speed, 0 when the user
/// heads straight for the goal at 1 m/s. `None` when no candidate is reachable.
pub fn evidence<F: GoalField + ?Sized>(
    candidates: &[GoalValue<'_, F>],
    pose: &Pose,
    user_cmd: Twist,
    step_s: f64,
) -> Option<f64> {
    if candidates.is_empty() {
        return None;
    }
    let next = transition(*pose, user_cmd, step_s);
    let v_now = softmin(candidates.iter().map(|g| g.value(pose)));
    let q = softmin(
        candidates
            .iter()
            .map(|g| g.step_cost(pose, step_s) + g.value(&next)),
    );
    let e = v_now - q;
    e.is_finite().then_some(e)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A goal in open space: straight-line distance, target on the straight line.
    #[derive(Debug, Clone, Copy)]
    pub(crate) struct OpenSpaceGoal(pub Pose);

    impl GoalField for OpenSpaceGoal {
        fn goal(&self) -> Pose {
            self.0
        }
        fn distance_m(&self, point: Point2<f64>) -> f64 {
            (point - self.0.position()).norm()
        }
        fn lookahead_target(&self, pose: &Pose, distance_m: f64) -> Option<Pose> {
            let to = self.0.position() - pose.position();
            let d = to.norm();
            if d <= distance_m {
                return Some(self.0);
            }
            let p = pose.position() + to * (distance_m / d);
            Some(Pose::new(p.x, p.y, to.y.atan2(to.x)))
        }
    }

    #[test]
    fn heading_straight_at_unit_speed_gives_no_evidence_against() {
        let config = PredictionConfig::default();
        let goal = OpenSpaceGoal(Pose::new(5.0, 0.0, 0.0));
        let pose = Pose::default();
        let g = GoalValue::new(&goal, &config, &pose, 0.9).expect("reachable");
        let e = evidence(&[g], &pose, Twist::new(1.0, 0.0), 0.1).expect("finite");
        // ΔV_trans = 1.2·0.1 = C_trans; rotation: d_rot = 0 stays 0, C_rot = 0.1·0.05·0.3
        assert!((e - (-0.1 * 0.05 * 0.3)).abs() < 1e-9, "{e}");
    }

    #[test]
    fn driving_away_is_strong_evidence_against() {
        let config = PredictionConfig::default();
        let goal = OpenSpaceGoal(Pose::new(5.0, 0.0, 0.0));
        let pose = Pose::new(0.0, 0.0, std::f64::consts::PI);
        let g = GoalValue::new(&goal, &config, &pose, 0.9).expect("reachable");
        let e = evidence(&[g], &pose, Twist::new(1.0, 0.0), 0.1).expect("finite");
        // ΔV_trans = −0.12, C_trans = 0.12; rotation error π stays: C_rot = 0.1·0.55·0.3
        assert!((e - (-0.24 - 0.0165)).abs() < 1e-9, "{e}");
    }

    #[test]
    fn backing_up_measures_the_heading_of_the_back() {
        // a goal 5 m behind the chair (at −x), chair facing +x: forward, the error is π;
        // backing up, the back faces the goal: 0
        let goal = OpenSpaceGoal(Pose::new(-5.0, 0.0, 0.0));
        let p = PredictionConfig::default();
        let g = GoalValue::new(&goal, &p, &Pose::default(), 0.9).expect("reachable");
        assert!((g.d_rot(&Pose::default()) - std::f64::consts::PI).abs() < 1e-9);
        assert!(g.backing(true).d_rot(&Pose::default()).abs() < 1e-9);
    }

    #[test]
    fn near_the_goal_its_orientation_is_the_reference() {
        let config = PredictionConfig::default();
        let goal = OpenSpaceGoal(Pose::new(0.5, 0.0, 1.0));
        let g = GoalValue::new(&goal, &config, &Pose::default(), 0.9).expect("reachable");
        assert_eq!(g.reference(), RotationReference::Heading(1.0));
        assert!((g.d_rot(&Pose::default()) - 1.0).abs() < 1e-12);
    }
}
