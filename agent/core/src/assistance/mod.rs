//! Assistance (SPEC §7; QMDP / hindsight optimisation, thesis §6.4.5–6.4.6): the command that
//! minimises the belief-weighted cost over the goals,
//! `a* = argmin_a Σ_g b(g)·Q_g(x, a, u)` (eq. 6.13, 6.14), over a discrete candidate set, with
//! the two rules revision 2 of the SPEC adds:
//!
//! - **arbitration** ([`arbitration`]): the goal term is weighted by an authority that grows
//!   with the chair's confidence and with the user's unsteadiness ([`steadiness`]), so a user
//!   holding a steady line toward one of several goals is not swung toward the middle; never
//!   faster than the user, never against the sign of a hard user turn;
//! - **feasible candidates**: candidates are checked, cheapest first, against the emergency
//!   layer itself ([`EmergencyLayer::assess`]), so the command chosen is one the layer passes;
//!   a candidate it would slow is scored where it would really go, one it would stop pays
//!   [`AssistanceConfig::stop_penalty`]; a stalled chair whose user pushes gets an escape
//!   manoeuvre ([`escape`]).
//!
//! `Q_g(x, a, u) = R(x, u, a) + min_κ V_κ(T(x, a, Δt))` with the robot cost
//! `R = C(x, u) + λ_v (v_u − v)² + λ_ω (ω_u − ω)² + μ·footprint_cost(T(x, a, t_c))/252`.
//! `C(x, u)` does not depend on `a`, so it drops out of the argmin. The argmin is exact on the
//! candidate set and handles obstacles and limits directly (Javdani et al.'s reference code
//! takes one gradient step from the user's command instead).
//!
//! This module knows nothing about modes: the supervisor decides when the user is assisted
//! (autonomous driving is [`crate::autonomy`]).

pub mod arbitration;
pub mod candidates;
pub mod config;
pub mod escape;
pub mod steadiness;

pub use config::AssistanceConfig;

use crate::config::Limits;
use crate::costmap::Costmap;
use crate::costmap::LETHAL;
use crate::costmap::footprint_cost::footprint_edge_cost_with_outside;
use crate::footprint::Footprint;
use crate::geometry::{Pose, Twist};
use crate::kinematics::transition;
use crate::prediction::{GoalField, GoalValue};
use crate::safety::collision::CollisionWorld;
use crate::safety::emergency::{ArcMemo, EmergencyLayer, Intervention, Outcome};
use crate::sensing::joystick::Joystick;
use candidates::{SpeedRange, dynamic_window, keep_turn_sign};
use escape::{Escape, EscapeStep, is_moving, manoeuvres};
use steadiness::Steadiness;

/// One goal's part in the assistance cost: its belief and its targets (hard min, eq. 6.15).
#[derive(Debug, Clone, Copy)]
pub struct GoalTerm<'a, 'f, F: GoalField + ?Sized> {
    pub belief: f64,
    pub candidates: &'a [GoalValue<'f, F>],
}

/// The weights of one optimisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    pub lambda_v: f64,
    pub lambda_w: f64,
    /// the arbitration's authority `α` over the goal term, in [0, 1]
    pub authority: f64,
    /// `μ`, already boosted after an intervention
    pub clearance: f64,
    pub clearance_horizon_s: f64,
    /// the prediction step `Δt`
    pub step_s: f64,
}

/// Goals holding less than this share of the belief are left out of the goal term: between
/// candidates their values differ by hundredths, so their pull is below a ten-thousandth, far
/// under the resolution of the candidate grid (and it saves most of the evaluations once the
/// belief has concentrated).
pub const MIN_GOAL_SHARE: f64 = 0.01;

/// The cost of candidate `a`:
/// `λ_v (v_u − v)² + λ_ω (ω_u − ω)² + μ·footprint_cost(T(x, a, t_c))/252 +
/// α·Σ_g b̂(g)·min_κ V_κ(T(x, a, Δt))`, with `b̂` the beliefs normalised over `goals` (goals
/// under [`MIN_GOAL_SHARE`] left out). `footprint_cost` returns the Nav2 cost (0–255) of the
/// footprint at a pose.
pub fn cost_of<F: GoalField + ?Sized>(
    pose: &Pose,
    user: Twist,
    goals: &[GoalTerm<'_, '_, F>],
    a: Twist,
    weights: &Weights,
    footprint_cost: impl Fn(&Pose) -> u8,
) -> f64 {
    let dv = user.v_mps - a.v_mps;
    let dw = user.w_radps - a.w_radps;
    let mut cost = weights.lambda_v * dv * dv + weights.lambda_w * dw * dw;
    if weights.clearance > 0.0 {
        let ahead = transition(*pose, a, weights.clearance_horizon_s);
        cost += weights.clearance * f64::from(footprint_cost(&ahead)) / 252.0;
    }
    let total_belief: f64 = goals.iter().map(|g| g.belief.max(0.0)).sum();
    if weights.authority > 0.0 && total_belief > 0.0 && total_belief.is_finite() {
        let next = transition(*pose, a, weights.step_s);
        let least = MIN_GOAL_SHARE * total_belief;
        for g in goals.iter().filter(|g| g.belief > 0.0 && g.belief >= least) {
            let v = g
                .candidates
                .iter()
                .map(|c| c.value(&next))
                .fold(f64::INFINITY, f64::min);
            cost += weights.authority * g.belief / total_belief * v;
        }
    }
    cost
}

/// The candidate with the lowest [`cost_of`], and that cost (no emergency layer: the plain
/// argmin of SPEC §7). Ties keep the earlier candidate, so the result is deterministic. With no
/// goal terms the user's command is the answer.
pub fn best_command<F: GoalField + ?Sized>(
    pose: &Pose,
    user: Twist,
    goals: &[GoalTerm<'_, '_, F>],
    candidates: &[Twist],
    weights: &Weights,
    footprint_cost: impl Fn(&Pose) -> u8,
) -> Option<(Twist, f64)> {
    let total_belief: f64 = goals.iter().map(|g| g.belief).sum();
    if goals.is_empty() || total_belief.is_nan() || total_belief <= 0.0 {
        return Some((user, 0.0));
    }
    let mut best: Option<(Twist, f64)> = None;
    for &a in candidates {
        let cost = cost_of(pose, user, goals, a, weights, &footprint_cost);
        if cost.is_finite() && best.is_none_or(|(_, c)| cost < c) {
            best = Some((a, cost));
        }
    }
    best
}

/// Everything one tick of assistance looks at.
#[derive(Debug)]
pub struct Situation<'a, 'g, 'f, F: GoalField + ?Sized, W: CollisionWorld> {
    pub now_s: f64,
    /// the control period `τ`
    pub tick_s: f64,
    pub pose: Pose,
    /// the chair's measured velocity
    pub velocity: Twist,
    /// `D(u)`
    pub user: Twist,
    /// the goals assistance serves (reachable, not reached), with their beliefs
    pub goals: &'a [GoalTerm<'g, 'f, F>],
    pub limits: &'a Limits,
    /// the prediction step `Δt`
    pub step_s: f64,
    /// the emergency layer intervened on the previous tick (the clearance term is boosted)
    pub after_intervention: bool,
    pub costmap: &'a Costmap,
    pub world: &'a W,
    pub emergency: &'a EmergencyLayer,
    /// the arcs the emergency layer simulated against `world` on this tick ([`ArcMemo`])
    pub arcs: &'a ArcMemo,
}

/// What assistance chose on one tick, and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Assisted {
    pub command: Twist,
    /// what the emergency layer will do to it
    pub outcome: Outcome,
    /// the arbitration's authority over the goal term, [0, 1]
    pub authority: f64,
    /// the user's unsteadiness, [0, 1]
    pub unsteadiness: f64,
    /// an escape manoeuvre is under way
    pub escaping: bool,
}

/// The assistance of one chair: its settings and what it remembers between ticks.
#[derive(Debug, Clone)]
pub struct Assistance {
    config: AssistanceConfig,
    steadiness: Steadiness,
    escape: Escape,
    /// the previous tick's command: the centre of the dynamic window (SPEC §7: "current
    /// command ± acceleration limits × tick"; centring it on the measured velocity instead
    /// would let `D(u)`, always a candidate, win by speed alone whenever the emergency layer
    /// has slowed the chair)
    last_command: Twist,
}

impl Assistance {
    pub fn new(config: AssistanceConfig) -> Self {
        Self {
            steadiness: Steadiness::new(config.steadiness_window_s),
            config,
            escape: Escape::default(),
            last_command: Twist::ZERO,
        }
    }

    pub fn config(&self) -> &AssistanceConfig {
        &self.config
    }

    /// The user's unsteadiness as last estimated, [0, 1].
    pub fn unsteadiness(&self) -> f64 {
        self.steadiness
            .unsteadiness(self.config.steady_error, self.config.unsteady_error)
    }

    /// Feeds the stick of every tick, whoever drives (the estimate needs the user's hand, not
    /// the mode).
    pub fn observe(&mut self, now_s: f64, joystick: Joystick, dead_band: f64) {
        self.steadiness.observe(now_s, joystick, dead_band);
    }

    /// Assistance is not driving this tick (another mode, or the user let go): the window
    /// restarts from `command`, the command that was sent instead, and any escape is forgotten.
    pub fn stand_by(&mut self, command: Twist) {
        self.escape.release();
        self.last_command = command;
    }

    /// The assisted command of one tick (module docs).
    pub fn command<F: GoalField + ?Sized, W: CollisionWorld>(
        &mut self,
        s: &Situation<'_, '_, '_, F, W>,
    ) -> Assisted {
        let c = self.config;
        let unsteadiness = self.unsteadiness();
        let total: f64 = s.goals.iter().map(|g| g.belief.max(0.0)).sum();
        let max_belief = s.goals.iter().map(|g| g.belief / total).fold(0.0, f64::max);
        let authority = if total > 0.0 {
            arbitration::authority(max_belief, unsteadiness, &c)
        } else {
            0.0
        };
        let boost = if s.after_intervention {
            1.0 + c.intervention_boost
        } else {
            1.0
        };
        let weights = Weights {
            lambda_v: c.lambda_v,
            lambda_w: c.lambda_w,
            authority,
            clearance: c.clearance_weight * boost,
            clearance_horizon_s: c.clearance_horizon_s,
            step_s: s.step_s,
        };
        let clearance = ClearanceMemo::new(s.costmap, s.emergency.footprint());
        let cost = |a: Twist| cost_of(&s.pose, s.user, s.goals, a, &weights, |p| clearance.cost(p));
        let assess = |a: Twist| {
            s.emergency
                .assess_with(s.world, &s.pose, s.velocity, a, s.tick_s, s.arcs)
        };

        let chosen = self.argmin(s, &cost, &assess);
        let manoeuvre = self.escape.manoeuvre();
        // The way on is clear when the argmin moves the chair unhindered — and, to end an
        // escape, when the user's own command is one the layer would not stop (so speeding up
        // again is not straight back into the obstacle).
        let way_on_is_clear = chosen.1.is_clear()
            && is_moving(chosen.1.command)
            && (manoeuvre.is_none() || assess(s.user).intervention != Intervention::Stop);
        let manoeuvre_is_free = manoeuvre.is_none_or(|m| is_moving(assess(m).command));
        let step = if pushes_toward_a_goal(s) {
            self.escape.step(
                &c,
                s.now_s,
                way_on_is_clear,
                manoeuvre_is_free,
                escape::makes_way(s.velocity),
            )
        } else {
            // pushing against a wall with the goals behind, or with every goal reached (a user
            // docked at a desk): standing still is what the user asks for
            self.escape.release();
            EscapeStep::None
        };
        let (command, outcome) = match step {
            EscapeStep::None => chosen,
            EscapeStep::Hold(m) => (m, assess(m)),
            EscapeStep::Choose => match self.choose_manoeuvre(s, &assess) {
                Some((m, outcome)) => {
                    self.escape.start(m, s.now_s);
                    (m, outcome)
                }
                None => chosen,
            },
        };
        self.last_command = command;
        Assisted {
            command,
            outcome,
            authority,
            unsteadiness,
            escaping: self.escape.is_active(),
        }
    }

    /// The cheapest candidate of the window that the emergency layer passes unchanged and that
    /// moves the chair, looking at no more than `feasibility_checks` of them in order of cost
    /// (and at standing still, when the chair is at rest); when none passes, the one whose real
    /// outcome (slowed, or stopped: [`AssistanceConfig::stop_penalty`]) costs least.
    fn argmin<F: GoalField + ?Sized, W: CollisionWorld>(
        &self,
        s: &Situation<'_, '_, '_, F, W>,
        cost: &impl Fn(Twist) -> f64,
        assess: &impl Fn(Twist) -> Outcome,
    ) -> (Twist, Outcome) {
        let c = &self.config;
        let mut candidates = dynamic_window(
            self.last_command,
            s.user,
            s.limits,
            s.tick_s,
            c.candidates_per_axis,
            SpeedRange::of_user(s.user),
        );
        keep_turn_sign(&mut candidates, s.user, s.limits, c.hard_turn);
        // A chair in motion is braked by the emergency layer, where a hard stop is counted as
        // one; standing still is a candidate once the chair is at rest (waiting, or before an
        // escape).
        if is_moving(s.velocity) {
            candidates.retain(|a| !a.is_zero() || s.user.is_zero());
        }
        let mut scored: Vec<(f64, Twist)> = candidates
            .iter()
            .map(|&a| (cost(a), a))
            .filter(|(j, _)| j.is_finite())
            .collect();
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut best: Option<(f64, Twist, Outcome)> = None;
        // the cheapest first; then standing still, when it is a candidate, as the way to wait
        let waiting = scored.iter().find(|(_, a)| a.is_zero()).copied();
        let checked = scored
            .iter()
            .take(c.feasibility_checks)
            .copied()
            .chain(waiting);
        for (j, a) in checked {
            let outcome = assess(a);
            if outcome.is_clear() && !a.is_zero() {
                return (a, outcome);
            }
            let real = cost(outcome.command) + self.penalty(a, &outcome);
            let real = if real.is_finite() {
                real
            } else {
                j + c.stop_penalty
            };
            if best.is_none_or(|(b, _, _)| real < b) {
                best = Some((real, a, outcome));
            }
        }
        match best {
            Some((_, a, outcome)) => (a, outcome),
            None => (Twist::ZERO, Outcome::passed(Twist::ZERO)),
        }
    }

    /// What an intervention costs beyond where the slowed command goes.
    fn penalty(&self, incoming: Twist, outcome: &Outcome) -> f64 {
        match outcome.intervention {
            Intervention::None => 0.0,
            Intervention::Stop => self.config.stop_penalty,
            Intervention::Slow => {
                let share = speed_share(incoming, outcome.command);
                self.config.slow_penalty * (1.0 - share)
            }
        }
    }

    /// The escape manoeuvre that the emergency layer lets move the chair and whose end, after
    /// `escape_horizon_s`, has the lowest belief-weighted goal value; turns against a hard user
    /// turn are left out.
    fn choose_manoeuvre<F: GoalField + ?Sized, W: CollisionWorld>(
        &self,
        s: &Situation<'_, '_, '_, F, W>,
        assess: &impl Fn(Twist) -> Outcome,
    ) -> Option<(Twist, Outcome)> {
        let c = &self.config;
        let mut options = manoeuvres(c).to_vec();
        keep_turn_sign(&mut options, s.user, s.limits, c.hard_turn);
        let total: f64 = s.goals.iter().map(|g| g.belief.max(0.0)).sum();
        let value_after = |m: Twist| -> f64 {
            let end = transition(s.pose, m, c.escape_horizon_s);
            if total <= 0.0 {
                return 0.0;
            }
            s.goals
                .iter()
                .filter(|g| g.belief > 0.0)
                .map(|g| {
                    let v = g
                        .candidates
                        .iter()
                        .map(|t| t.value(&end))
                        .fold(f64::INFINITY, f64::min);
                    g.belief / total * v
                })
                .sum()
        };
        options
            .into_iter()
            .filter_map(|m| {
                let outcome = assess(m);
                is_moving(outcome.command).then(|| (value_after(m), m, outcome))
            })
            .filter(|(v, _, _)| v.is_finite())
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, m, outcome)| (m, outcome))
    }
}

/// Whether the user pushes toward the most probable goal assistance serves: the goal, or its
/// first target, lies on the side of the chair the user drives toward (ahead when pushing,
/// behind when backing, on the side of the turn when turning in place).
fn pushes_toward_a_goal<F: GoalField + ?Sized, W: CollisionWorld>(
    s: &Situation<'_, '_, '_, F, W>,
) -> bool {
    let Some(likeliest) = s
        .goals
        .iter()
        .filter(|g| g.belief > 0.0)
        .max_by(|a, b| a.belief.total_cmp(&b.belief))
    else {
        return false;
    };
    let Some(value) = likeliest.candidates.first() else {
        return false;
    };
    let mut points = vec![value.goal().position()];
    if let crate::prediction::goal_value::RotationReference::Toward(p) = value.reference() {
        points.push(p);
    }
    points.into_iter().any(|p| {
        let p = s.pose.point_in_chair(p);
        if s.user.v_mps > 0.0 {
            p.x > 0.0
        } else if s.user.v_mps < 0.0 {
            p.x < 0.0
        } else {
            p.y * s.user.w_radps > 0.0
        }
    })
}

/// The share of `incoming`'s speed that `outgoing` keeps on the same arc, in [0, 1].
fn speed_share(incoming: Twist, outgoing: Twist) -> f64 {
    let share = if incoming.v_mps.abs() > 1e-9 {
        outgoing.v_mps / incoming.v_mps
    } else if incoming.w_radps.abs() > 1e-9 {
        outgoing.w_radps / incoming.w_radps
    } else {
        1.0
    };
    share.clamp(0.0, 1.0)
}

/// Footprint costs for the clearance term, looked up once per cell and 2° of heading: the
/// window's candidates end up within a few centimetres of each other after
/// `clearance_horizon_s` (the first candidate to land there is evaluated exactly).
struct ClearanceMemo<'a> {
    costmap: &'a Costmap,
    footprint: &'a Footprint,
    /// (cell x, cell y, 2° heading step) → footprint cost
    memo: std::cell::RefCell<Vec<(PoseKey, u8)>>,
}

/// A pose rounded to a cell and 2° of heading.
type PoseKey = (i64, i64, i64);

impl<'a> ClearanceMemo<'a> {
    fn new(costmap: &'a Costmap, footprint: &'a Footprint) -> Self {
        Self {
            costmap,
            footprint,
            memo: std::cell::RefCell::new(Vec::with_capacity(16)),
        }
    }

    fn cost(&self, p: &Pose) -> u8 {
        let resolution_m = self.costmap.geometry.resolution_m;
        let key = (
            (p.x / resolution_m).round() as i64,
            (p.y / resolution_m).round() as i64,
            (p.theta / 2f64.to_radians()).round() as i64,
        );
        let mut memo = self.memo.borrow_mut();
        if let Some(&(_, c)) = memo.iter().find(|(k, _)| *k == key) {
            return c;
        }
        let c = footprint_edge_cost_with_outside(self.costmap, self.footprint, p, LETHAL);
        memo.push((key, c));
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::prediction::PredictionConfig;
    use crate::prediction::goal_value::tests::OpenSpaceGoal;

    /// The 11 × 11 window of a chair at 1 m/s going straight, any speed allowed.
    fn window_at_full_speed(user: Twist, limits: &crate::config::Limits) -> Vec<Twist> {
        let any = candidates::SpeedRange {
            lo_mps: -0.5,
            hi_mps: 1.0,
        };
        candidates::dynamic_window(Twist::new(1.0, 0.0), user, limits, 0.02, 11, any)
    }

    fn weights(a: &AssistanceConfig, p: &PredictionConfig) -> Weights {
        Weights {
            lambda_v: a.lambda_v,
            lambda_w: a.lambda_w,
            authority: 1.0,
            clearance: a.clearance_weight,
            clearance_horizon_s: a.clearance_horizon_s,
            step_s: p.step_s,
        }
    }

    /// SPEC §7 case 2: two goals symmetric about the heading with equal belief: the command
    /// stays close to the user's.
    #[test]
    fn symmetric_goals_keep_the_users_command() {
        let p = PredictionConfig::default();
        let a = AssistanceConfig::default();
        let limits = Config::default().robot.limits;
        let pose = Pose::default();
        let left = OpenSpaceGoal(Pose::new(4.0, 3.0, 0.0));
        let right = OpenSpaceGoal(Pose::new(4.0, -3.0, 0.0));
        let gl = [GoalValue::new(&left, &p, &pose, 0.9).expect("l")];
        let gr = [GoalValue::new(&right, &p, &pose, 0.9).expect("r")];
        let goals = [
            GoalTerm {
                belief: 0.5,
                candidates: &gl,
            },
            GoalTerm {
                belief: 0.5,
                candidates: &gr,
            },
        ];
        let user = Twist::new(1.0, 0.0);
        let cands = window_at_full_speed(user, &limits);
        let (best, _) =
            best_command(&pose, user, &goals, &cands, &weights(&a, &p), |_| 0).expect("a command");
        assert!(
            (best.v_mps - 1.0).abs() < 0.03 && best.w_radps.abs() < 1e-9,
            "{best:?}"
        );
    }

    /// One goal to the left, the user pushes straight: the command turns toward it.
    #[test]
    fn single_goal_pulls_the_turn_toward_it() {
        let p = PredictionConfig::default();
        let a = AssistanceConfig::default();
        let limits = Config::default().robot.limits;
        let pose = Pose::default();
        let goal = OpenSpaceGoal(Pose::new(3.0, 2.0, 0.0));
        let g = [GoalValue::new(&goal, &p, &pose, 0.9).expect("g")];
        let goals = [GoalTerm {
            belief: 1.0,
            candidates: &g,
        }];
        let user = Twist::new(1.0, 0.0);
        let cands = window_at_full_speed(user, &limits);
        let (best, _) =
            best_command(&pose, user, &goals, &cands, &weights(&a, &p), |_| 0).expect("a command");
        assert!(best.w_radps > 0.0, "{best:?}");
    }

    #[test]
    fn clearance_term_prefers_the_cheaper_side() {
        let p = PredictionConfig::default();
        let a = AssistanceConfig {
            clearance_weight: 10.0,
            ..AssistanceConfig::default()
        };
        let limits = Config::default().robot.limits;
        let pose = Pose::default();
        let goal = OpenSpaceGoal(Pose::new(6.0, 0.0, 0.0));
        let g = [GoalValue::new(&goal, &p, &pose, 0.9).expect("g")];
        let goals = [GoalTerm {
            belief: 1.0,
            candidates: &g,
        }];
        let user = Twist::new(1.0, 0.0);
        let cands = window_at_full_speed(user, &limits);
        // an inflated band along and right of the straight path: 1 s ahead, only a left turn of
        // at least 0.02 rad/s (y ≈ ½·ω·1 m > 0.01 m) escapes it
        let cost = |q: &Pose| if q.y < 0.01 { 200 } else { 0 };
        let (best, _) =
            best_command(&pose, user, &goals, &cands, &weights(&a, &p), cost).expect("a command");
        assert!(best.w_radps >= 0.02, "{best:?}");
    }
}
