//! The belief over the goals as the chair drives (SPEC §6): which goals can be reached from
//! where the chair is, and the evidence of each tick's input, in goal-set order.

use super::PredictionConfig;
use super::belief::Belief;
use super::goal_value::evidence;
use super::view::GoalState;
use crate::geometry::{Pose, Twist};

/// A goal's reachability changed on this tick (an event people should see).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reachability {
    /// goal `i` can no longer be reached from where the chair is
    Lost(usize),
    /// goal `i` can be reached again
    Regained(usize),
}

/// The belief and the last known reachability of every goal.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalTracker {
    belief: Belief,
    /// `None` until the goal's first field arrives
    reachable: Vec<Option<bool>>,
    last_update_s: Option<f64>,
}

impl Default for GoalTracker {
    fn default() -> Self {
        Self {
            belief: Belief::uniform(0),
            reachable: Vec::new(),
            last_update_s: None,
        }
    }
}

impl GoalTracker {
    pub fn belief(&self) -> &Belief {
        &self.belief
    }

    /// Sets goal `i`'s belief (a take-over), the others keeping their proportions.
    pub fn set_probability(&mut self, i: usize, p: f64, config: &PredictionConfig) {
        self.belief.set_probability(i, p, config);
    }

    /// Whether goal `i` is known to be unreachable (its field says so).
    pub fn is_unreachable(&self, i: usize) -> bool {
        self.reachable.get(i) == Some(&Some(false))
    }

    /// A goal added at the end: its uniform share, reachability unknown.
    pub fn push(&mut self, config: &PredictionConfig) {
        self.belief.push_goal(config);
        self.reachable.push(None);
    }

    /// Goal `i` was moved: its uniform share again, reachability unknown.
    pub fn reset(&mut self, i: usize, config: &PredictionConfig) {
        self.belief.reset_goal(i, config);
        if let Some(r) = self.reachable.get_mut(i) {
            *r = None;
        }
    }

    pub fn remove(&mut self, i: usize, config: &PredictionConfig) {
        self.belief.remove_goal(i, config);
        if i < self.reachable.len() {
            self.reachable.remove(i);
        }
    }

    /// One tick: reachability from `states`, then the belief update with the evidence of the
    /// user's command `D(u)` (none when the stick is in its dead band: `informative` false).
    /// `default_elapsed_s` stands in for the time since the last update on the first tick.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        states: &[GoalState<'_>],
        pose: &Pose,
        cmd_user: Twist,
        informative: bool,
        now_s: f64,
        default_elapsed_s: f64,
        config: &PredictionConfig,
    ) -> Vec<Reachability> {
        let n = self.reachable.len().min(states.len());
        let mut evidences = vec![None; self.reachable.len()];
        let mut reachability = vec![true; self.reachable.len()];
        let mut changes = Vec::new();
        for i in 0..n {
            let is_reachable = match &states[i] {
                GoalState::Unplanned => {
                    reachability[i] = self.reachable[i] != Some(false);
                    continue;
                }
                GoalState::Unreachable => false,
                GoalState::Reachable(values) => {
                    evidences[i] = evidence(values, pose, cmd_user, config.step_s);
                    true
                }
            };
            reachability[i] = is_reachable;
            // a first field that finds the goal reachable is no news
            let was = self.reachable[i];
            if was != Some(is_reachable) && (was.is_some() || !is_reachable) {
                changes.push(if is_reachable {
                    Reachability::Regained(i)
                } else {
                    Reachability::Lost(i)
                });
            }
            self.reachable[i] = Some(is_reachable);
        }
        self.belief.set_reachable(&reachability, config);
        let elapsed_s = self
            .last_update_s
            .map_or(default_elapsed_s, |last| now_s - last);
        self.belief
            .update(&evidences, elapsed_s, informative, config);
        self.last_update_s = Some(now_s);
        changes
    }
}
