//! Assistance (SPEC §7; QMDP / hindsight optimisation, thesis §6.4.5–6.4.6): the command that
//! minimises the belief-weighted cost over the goals,
//! `a* = argmin_a Σ_g b(g)·Q_g(x, a, u)` (eq. 6.13, 6.14), over a discrete candidate set.
//!
//! `Q_g(x, a, u) = R(x, u, a) + min_κ V_κ(T(x, a, Δt))` with the robot cost
//! `R = C(x, u) + λ_v (v_u − v)² + λ_ω (ω_u − ω)² + μ·footprint_cost(T(x, a, t_c))/252`.
//! `C(x, u)` does not depend on `a`, so it drops out of the argmin. The argmin is exact on the
//! candidate set and handles obstacles and limits directly (Javdani et al.'s reference code
//! takes one gradient step from the user's command instead).
//!
//! This module knows nothing about modes: the supervisor sets the beliefs (one-hot in
//! autonomous mode) and the weights (`λ = 0` there).

pub mod candidates;
pub mod config;

pub use config::AssistanceConfig;

use crate::geometry::{Pose, Twist};
use crate::kinematics::transition;
use crate::prediction::{GoalField, GoalValue};

/// One goal's part in the assistance cost: its belief and its candidates (hard min, eq. 6.15).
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
    /// `μ`, already boosted after an intervention
    pub clearance: f64,
    pub clearance_horizon_s: f64,
    /// the prediction step `Δt`
    pub step_s: f64,
}

/// The candidate with the lowest expected cost, and that cost. `footprint_cost` returns the
/// Nav2 cost (0–255) of the footprint at a pose. Ties keep the earlier candidate, so the
/// result is deterministic. With no goal terms the user's command is the answer.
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
        let next = transition(*pose, a, weights.step_s);
        let dv = user.v_mps - a.v_mps;
        let dw = user.w_radps - a.w_radps;
        let mut cost = weights.lambda_v * dv * dv + weights.lambda_w * dw * dw;
        if weights.clearance > 0.0 {
            let ahead = transition(*pose, a, weights.clearance_horizon_s);
            cost += weights.clearance * f64::from(footprint_cost(&ahead)) / 252.0;
        }
        for g in goals {
            if g.belief <= 0.0 {
                continue;
            }
            let v = g
                .candidates
                .iter()
                .map(|c| c.value(&next))
                .fold(f64::INFINITY, f64::min);
            cost += g.belief / total_belief * v;
        }
        if cost.is_finite() && best.is_none_or(|(_, c)| cost < c) {
            best = Some((a, cost));
        }
    }
    best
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
