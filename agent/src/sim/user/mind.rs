//! Where the user is heading: its goal, a change of mind, a tour.
//!
//! - **Goal** (`[driver] goal`): where the user ends up.
//! - **Change of mind** (`[driver] change_of_mind = p`): with probability `p` the user first
//!   heads for another goal — drawn uniformly among the scenario's other goals it can reach —
//!   and, part-way, changes its mind for its goal: once its way to the first has shrunk by a
//!   share drawn uniformly in [[`CHANGE_AFTER_MIN`], [`CHANGE_AFTER_MAX`]] of its length from
//!   the start, or after [`CHANGE_AT_LATEST_S`] whatever the progress. Drawn once, on the first
//!   tick, from the run's random source (and only when `p > 0`, so a user without it draws
//!   exactly what it drew before): deterministic from the seed, and the same in every mode for
//!   the same seed — a paired comparison sees the same change of mind.
//! - **Tour** (`[driver] tour`): after its goal, the user pauses [`TOUR_PAUSE_S`] at each stop,
//!   then sets off for the next stop, then back to its goal, for ever.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use wheelchair_core::geometry::Pose;

use super::pursuit::Pursuit;

/// How long a touring user waits at each stop, s.
pub const TOUR_PAUSE_S: f64 = 3.0;
/// The least share of the way to the first goal driven before a change of mind.
pub const CHANGE_AFTER_MIN: f64 = 0.3;
/// The largest share.
pub const CHANGE_AFTER_MAX: f64 = 0.7;
/// A change of mind happens at the latest this long after the start, s.
pub const CHANGE_AT_LATEST_S: f64 = 20.0;

/// One goal the user may head for.
#[derive(Debug, Clone)]
pub struct Leg {
    pub id: String,
    pub pursuit: Pursuit,
}

/// A pending change of mind: heading for a decoy, and when to turn to the goal.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Change {
    /// the cost-to-go to the decoy below which the user changes its mind, m
    at_remaining_m: f64,
}

/// What happened to the user's goal on a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Turn {
    /// still heading for the same goal
    Same,
    /// it changed its mind on the way
    ChangedMind,
    /// it left a stop it had reached for the next
    LeftStop,
}

/// The user's goals and which one it is heading for.
#[derive(Debug, Clone)]
pub struct Mind {
    /// the legs: `[goal, tour stops…]`, then the change-of-mind candidates
    legs: Vec<Leg>,
    /// the tour: indices of `legs`, after the goal; empty without a tour
    tour: Vec<usize>,
    next_stop: usize,
    current: usize,
    change_of_mind: f64,
    /// the other goals a change of mind may start from (indices of `legs`)
    decoys: Vec<usize>,
    change: Option<Change>,
    is_started: bool,
    leave_at_s: Option<f64>,
}

impl Mind {
    /// `goal`: where the user ends up; `tour`: the stops after it; `others`: the scenario's
    /// other goals, for a change of mind with probability `change_of_mind`.
    pub fn new(goal: Leg, tour: Vec<Leg>, others: Vec<Leg>, change_of_mind: f64) -> Self {
        let mut legs = vec![goal];
        let tour_len = tour.len();
        legs.extend(tour);
        let first_decoy = legs.len();
        legs.extend(others);
        Self {
            tour: if tour_len > 0 {
                (1..=tour_len).chain(std::iter::once(0)).collect()
            } else {
                Vec::new()
            },
            next_stop: 0,
            current: 0,
            change_of_mind,
            decoys: (first_decoy..legs.len()).collect(),
            legs,
            change: None,
            is_started: false,
            leave_at_s: None,
        }
    }

    /// The goal the user is heading for now.
    pub fn leg(&self) -> &Leg {
        // `current` always indexes `legs`, which holds at least the goal
        &self.legs[self.current.min(self.legs.len() - 1)]
    }

    pub fn pursuit_mut(&mut self) -> &mut Pursuit {
        let i = self.current.min(self.legs.len() - 1);
        &mut self.legs[i].pursuit
    }

    /// Decides the goal for this tick, from the pose the user perceives.
    pub fn update(&mut self, t_s: f64, seen: &Pose, rng: &mut ChaCha8Rng) -> Turn {
        if !self.is_started {
            self.is_started = true;
            self.decide_change_of_mind(seen, rng);
        }
        if let Some(change) = self.change {
            let remaining_m = self.leg().pursuit.remaining_m(seen);
            if remaining_m <= change.at_remaining_m || t_s >= CHANGE_AT_LATEST_S {
                self.change = None;
                self.switch_to(0);
                return Turn::ChangedMind;
            }
            return Turn::Same;
        }
        if self.tour.is_empty() || !self.leg().pursuit.is_done() {
            return Turn::Same;
        }
        match self.leave_at_s {
            None => {
                self.leave_at_s = Some(t_s + TOUR_PAUSE_S);
                Turn::Same
            }
            Some(leave) if t_s >= leave => {
                self.leave_at_s = None;
                let next = self.tour.get(self.next_stop).copied().unwrap_or(0);
                self.next_stop = (self.next_stop + 1) % self.tour.len();
                self.switch_to(next);
                Turn::LeftStop
            }
            Some(_) => Turn::Same,
        }
    }

    fn switch_to(&mut self, leg: usize) {
        self.current = leg.min(self.legs.len() - 1);
        self.pursuit_mut().restart();
    }

    /// The draw of the module docs: whether, which decoy, and how far.
    fn decide_change_of_mind(&mut self, start: &Pose, rng: &mut ChaCha8Rng) {
        if self.change_of_mind <= 0.0 {
            return;
        }
        let is_changing = rng.random::<f64>() < self.change_of_mind;
        let reachable: Vec<(usize, f64)> = self
            .decoys
            .iter()
            .filter_map(|&i| {
                let remaining_m = self.legs.get(i)?.pursuit.remaining_m(start);
                remaining_m.is_finite().then_some((i, remaining_m))
            })
            .collect();
        if !is_changing || reachable.is_empty() {
            return;
        }
        let (decoy, way_m) = reachable[rng.random_range(0..reachable.len())];
        let share = rng.random_range(CHANGE_AFTER_MIN..CHANGE_AFTER_MAX);
        self.current = decoy;
        self.change = Some(Change {
            at_remaining_m: (1.0 - share) * way_m,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use wheelchair_core::config::Config;
    use wheelchair_core::map::world::{WorldSpec, rasterize};

    fn legs() -> (Leg, Vec<Leg>) {
        let spec: WorldSpec =
            toml::from_str("size_m = [12.0, 8.0]\nresolution_m = 0.05").expect("world spec");
        let grid = rasterize(&spec).expect("world");
        let config = Config::default();
        let leg = |id: &str, x: f64, y: f64| Leg {
            id: id.into(),
            pursuit: Pursuit::new(&grid, Pose::new(x, y, 0.0), &config),
        };
        (
            leg("goal", 10.0, 4.0),
            vec![leg("left", 6.0, 7.0), leg("right", 6.0, 1.0)],
        )
    }

    #[test]
    fn a_user_who_changes_its_mind_heads_elsewhere_then_for_its_goal() {
        let start = Pose::new(2.0, 4.0, 0.0);
        let mut changed = 0;
        let mut decoys = std::collections::BTreeSet::new();
        for seed in 0..40 {
            let (goal, others) = legs();
            let mut mind = Mind::new(goal, Vec::new(), others, 0.5);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            assert_eq!(mind.update(0.0, &start, &mut rng), Turn::Same);
            if mind.leg().id == "goal" {
                continue;
            }
            changed += 1;
            decoys.insert(mind.leg().id.clone());
            // still heading for the decoy from the start, changes once most of the way is done
            assert_eq!(mind.update(1.0, &start, &mut rng), Turn::Same);
            let near = match mind.leg().id.as_str() {
                "left" => Pose::new(5.5, 6.5, 0.0),
                _ => Pose::new(5.5, 1.5, 0.0),
            };
            assert_eq!(mind.update(5.0, &near, &mut rng), Turn::ChangedMind);
            assert_eq!(mind.leg().id, "goal");
            assert_eq!(mind.update(6.0, &near, &mut rng), Turn::Same);
        }
        // about half of the users, both decoys drawn
        assert!((12..=28).contains(&changed), "{changed} of 40 changed");
        assert_eq!(decoys.len(), 2);
        // same seed, same decision
        let decide = |seed: u64| {
            let (goal, others) = legs();
            let mut mind = Mind::new(goal, Vec::new(), others, 0.5);
            mind.update(0.0, &start, &mut ChaCha8Rng::seed_from_u64(seed));
            mind.leg().id.clone()
        };
        assert!((0..20).all(|s| decide(s) == decide(s)));
    }

    #[test]
    fn without_a_change_of_mind_nothing_is_drawn_and_a_late_change_still_happens() {
        let start = Pose::new(2.0, 4.0, 0.0);
        let (goal, others) = legs();
        let mut mind = Mind::new(goal, Vec::new(), others, 0.0);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let before = rng.clone();
        mind.update(0.0, &start, &mut rng);
        assert_eq!(mind.leg().id, "goal");
        assert_eq!(rng, before, "p = 0 draws nothing");
        // p = 1: always a decoy; a chair that never moves changes its mind at 20 s
        let (goal, others) = legs();
        let mut mind = Mind::new(goal, Vec::new(), others, 1.0);
        mind.update(0.0, &start, &mut rng);
        assert_ne!(mind.leg().id, "goal");
        assert_eq!(mind.update(19.9, &start, &mut rng), Turn::Same);
        assert_eq!(mind.update(20.0, &start, &mut rng), Turn::ChangedMind);
    }

    #[test]
    fn a_tour_visits_every_stop_and_comes_back() {
        let (goal, stops) = legs();
        let mut mind = Mind::new(goal, stops, Vec::new(), 0.0);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut visited = Vec::new();
        let mut t = 0.0;
        for _ in 0..4 {
            // arrive where the current leg goes, wait out the pause
            let at = mind.leg().pursuit.goal();
            mind.pursuit_mut().wanted(&at, 0.0);
            assert_eq!(mind.update(t, &at, &mut rng), Turn::Same);
            assert_eq!(mind.update(t + 2.9, &at, &mut rng), Turn::Same);
            assert_eq!(mind.update(t + 3.0, &at, &mut rng), Turn::LeftStop);
            visited.push(mind.leg().id.clone());
            t += 10.0;
        }
        assert_eq!(visited, ["left", "right", "goal", "left"]);
    }
}
