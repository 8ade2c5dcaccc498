//! The search as the controller runs it in `explore` mode: each detector observation updates
//! the belief on the tick ([`Explorer::observe`], a few tens of µs: only the cells in view are
//! touched), the next pose is chosen off the tick ([`Explorer::request`] hands out a
//! [`SearchRequest`], pure, that the caller runs where the planner's requests run, and
//! [`Explorer::install`] takes its result, with the field that leads there), and the object is
//! found when a detection leaves the belief within the view above `search.found_threshold`
//! after `search.confirmations` detections in a row (one false alarm never stops the chair,
//! but it holds the chair still for the next look: [`Explorer::confirming`]).
//!
//! Strategies: `pomdp` ([`super::pomdp`]) or `frontier`, the nearest-frontier baseline with the
//! same detector and belief (the chair drives to the nearest frontier of the known map; on a
//! map known from the start, to the nearest reachable state that still sees belief, which is
//! what a frontier of the detector's coverage is).

use std::sync::Arc;

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use super::belief::{BeliefSnapshot, ObjectBelief};
use super::config::SearchConfig;
use super::detector::{Detection, visible_cells};
use super::frontier::{FrontierConfig, nearest_frontier};
use super::pomdp::{self, Problem};
use crate::autonomy::{Afresh, Arrival, Progress};
use crate::costmap::Costmap;
use crate::footprint::Footprint;
use crate::geometry::Pose;
use crate::map::OccupancyGrid;
use crate::planner::{CostField, PlannerConfig};

/// How the next pose is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// value iteration over the search POMDP ([`super::pomdp`])
    #[default]
    Pomdp,
    /// the nearest pose that sees belief (the baseline)
    Frontier,
}

/// The object found: what the `object_found` event carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Found {
    pub stamp_s: f64,
    /// where the chair was
    pub chair: Pose,
    /// the object's estimated position: the belief-weighted centre of the view
    pub object: Point2<f64>,
    /// the belief within the view
    pub belief: f64,
}

/// The pose the chair drives to, and its field.
#[derive(Debug, Clone)]
pub struct Target {
    pub pose: Pose,
    pub field: Arc<CostField>,
    /// its reward and value when chosen
    pub reward: f64,
    pub value: f64,
    pub since_s: f64,
    /// along the pose's field, by [`PROGRESS_M`], reset by [`REPLANNED_M`]
    /// (`search.progress_timeout_s`)
    progress: Progress,
}

/// What changed in the search on this tick, for the events.
#[derive(Debug, Clone, PartialEq)]
pub enum SearchEvent {
    Found(Found),
    /// a next pose was chosen
    NextPose {
        pose: Pose,
        reward: f64,
        value: f64,
    },
    /// a pose was given up: unreachable, not reached in time, or no progress for a while
    GivenUp {
        pose: Pose,
        why: &'static str,
    },
    /// no reachable state sees any belief: the search is over without the object
    Exhausted,
}

/// The work of choosing the next pose, to run off the tick.
#[derive(Debug, Clone)]
pub struct SearchRequest {
    sequence: u64,
    strategy: Strategy,
    map: Arc<OccupancyGrid>,
    costmap: Arc<Costmap>,
    belief: ObjectBelief,
    from: Pose,
    given_up: Vec<Point2<f64>>,
    config: SearchConfig,
    planner: PlannerConfig,
    footprint: Footprint,
}

/// The result of a [`SearchRequest`].
#[derive(Debug, Clone)]
pub struct SearchPlan {
    sequence: u64,
    /// the next pose and its field, `None` when nothing is left to see
    pub next: Option<(pomdp::State, Arc<CostField>)>,
    /// poses whose field did not reach the chair
    pub unreachable: Vec<Point2<f64>>,
    /// states of the lattice and value-iteration sweeps
    pub states: usize,
    pub sweeps: usize,
}

impl SearchRequest {
    /// Solves for the next pose (pure; on willow_garage, 31 k states, 0.4–0.8 s in a release
    /// build, a nearest frontier 30–80 ms: `cargo bench -p wheelchair-core --bench search`).
    pub fn run(self) -> SearchPlan {
        let problem = Problem {
            map: &self.map,
            costmap: &self.costmap,
            belief: &self.belief,
            from: self.from,
            given_up: &self.given_up,
            config: &self.config,
            planner: &self.planner,
            footprint: &self.footprint,
        };
        if self.strategy == Strategy::Frontier {
            // the frontiers of the map (free next to unknown), nearest first, as explore_lite
            let config = FrontierConfig {
                footprint: self.footprint.clone(),
                ..FrontierConfig::default()
            };
            if let Some(f) = nearest_frontier(
                &self.map,
                Arc::clone(&self.costmap),
                &self.from,
                &self.planner,
                &config,
                &self.given_up,
            ) {
                let field = CostField::compute(Arc::clone(&self.costmap), f.goal, &self.planner);
                let state = pomdp::State {
                    pose: f.goal,
                    reward: 0.0,
                    value: 0.0,
                    travel_m: f.cost_m,
                };
                return SearchPlan {
                    sequence: self.sequence,
                    next: Some((state, Arc::new(field))),
                    unreachable: Vec::new(),
                    states: 0,
                    sweeps: 0,
                };
            }
        }
        let mut solution = pomdp::solve(&problem);
        if self.strategy == Strategy::Frontier {
            // no frontier left (a map known from the start): the frontier of the detector's
            // coverage, the nearest state that still sees a good part of the belief (a quarter
            // of the best reward: every state sees a little, and the nearest would be a turn
            // on the spot for ever)
            let best = solution
                .ranking
                .iter()
                .map(|&i| solution.states[i].reward)
                .fold(0.0, f64::max);
            let mut ranked: Vec<usize> = solution
                .ranking
                .iter()
                .copied()
                .filter(|&i| solution.states[i].reward >= 0.25 * best)
                .collect();
            ranked.sort_by(|&a, &b| {
                let (sa, sb) = (&solution.states[a], &solution.states[b]);
                sa.travel_m
                    .total_cmp(&sb.travel_m)
                    .then(sb.reward.total_cmp(&sa.reward))
                    .then(a.cmp(&b))
            });
            solution.ranking = ranked;
        }
        let (next, unreachable) =
            pomdp::choose(&solution, &self.costmap, &self.from, &self.planner, 8);
        SearchPlan {
            sequence: self.sequence,
            next: next.map(|(s, f)| (s, Arc::new(f))),
            unreachable,
            states: solution.states.len(),
            sweeps: solution.sweeps,
        }
    }
}

/// At most this many given-up poses in a [`SearchSnapshot`] (the newest).
pub const SNAPSHOT_GIVEN_UP: usize = 64;

/// How much nearer along its field the chair must come to a next pose to count as progress
/// (`search.progress_timeout_s`), m (Nav2's progress checker asks 0.5 m of movement in 10 s).
pub const PROGRESS_M: f64 = 0.5;

/// How many detector periods a detection waits for its confirming look
/// ([`Explorer::confirming`]): the next look is due after one.
pub const CONFIRMING_PERIODS: f64 = 2.0;

/// A distance to go that grows by more than this is a way that changed (walls found on a map
/// being built, a person in a door): progress is counted from there, m.
pub const REPLANNED_M: f64 = 1.0;

/// What the search is doing, for display ([`Explorer::snapshot`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SearchSnapshot {
    pub belief: BeliefSnapshot,
    pub strategy: Strategy,
    /// where the chair is driving to look next
    pub next_pose: Option<Pose>,
    /// the poses given up (unreachable, not reached in time, no progress, not turned to, not
    /// got nearer to) or reached, oldest first
    pub given_up: Vec<Point2<f64>>,
    pub found: Option<Found>,
    /// nothing left to see: over without the object
    pub exhausted: bool,
}

/// Where a search is, for whoever shows it ([`SnapshotPacer`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SearchPhase {
    /// no search going on (not in explore mode, and none over)
    Idle,
    /// explore mode, still looking
    Searching,
    /// over: the object found
    Found,
    /// over: nothing left to see
    Exhausted,
}

/// When to show a snapshot: at most once per `period_s` while searching, and once when the
/// search ends (found or exhausted), whatever the time since the last; never when idle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SnapshotPacer {
    period_s: f64,
    last_s: Option<f64>,
    /// the end was shown
    ended: bool,
}

impl SnapshotPacer {
    pub fn new(period_s: f64) -> Self {
        Self {
            period_s,
            last_s: None,
            ended: false,
        }
    }

    /// Whether a snapshot is due at `now_s` in `phase` (and takes it as shown).
    pub fn due(&mut self, now_s: f64, phase: SearchPhase) -> bool {
        let due = match phase {
            SearchPhase::Idle => false,
            SearchPhase::Searching => {
                self.ended = false;
                self.last_s
                    .is_none_or(|t| now_s - t >= self.period_s - 1e-9)
            }
            SearchPhase::Found | SearchPhase::Exhausted => {
                !std::mem::replace(&mut self.ended, true)
            }
        };
        if due {
            self.last_s = Some(now_s);
        }
        due
    }
}

/// The search's state in the controller.
#[derive(Debug, Clone)]
pub struct Explorer {
    config: SearchConfig,
    strategy: Strategy,
    belief: ObjectBelief,
    target: Option<Target>,
    given_up: Vec<Point2<f64>>,
    /// detections in a row
    streak: u32,
    last_stamp_s: Option<f64>,
    found: Option<Found>,
    exhausted: bool,
    requested: u64,
    installed: u64,
    /// the way to the target lengthened: a fresh choice is wanted ([`Explorer::target_at`])
    lengthened: bool,
    /// the request made to choose afresh while driving to a target, if one is out
    rechoosing: Option<u64>,
    events: Vec<SearchEvent>,
}

impl Explorer {
    /// A search over `map` from the uniform prior.
    pub fn new(config: SearchConfig, strategy: Strategy, map: &OccupancyGrid) -> Self {
        Self {
            config,
            strategy,
            belief: ObjectBelief::uniform(map),
            target: None,
            given_up: Vec::new(),
            streak: 0,
            last_stamp_s: None,
            found: None,
            exhausted: false,
            requested: 0,
            installed: 0,
            lengthened: false,
            rechoosing: None,
            events: Vec::new(),
        }
    }

    pub fn belief(&self) -> &ObjectBelief {
        &self.belief
    }

    pub fn strategy(&self) -> Strategy {
        self.strategy
    }

    pub fn set_strategy(&mut self, strategy: Strategy) {
        self.strategy = strategy;
    }

    pub fn target(&self) -> Option<&Target> {
        self.target.as_ref()
    }

    pub fn found(&self) -> Option<&Found> {
        self.found.as_ref()
    }

    /// What the search is doing, for display: the belief per block (normalised over its
    /// support, at most [`super::belief::DISPLAY_MAX_CELLS`] blocks), the next pose, the poses
    /// given up (the newest [`SNAPSHOT_GIVEN_UP`]), the find. One pass over the blocks: cheap
    /// enough for the tick at the display's rate (0.4 ms on willow_garage's 344 k cells in the
    /// optimised test profile, `tests/it/search/snapshot.rs`).
    pub fn snapshot(&self) -> SearchSnapshot {
        let skip = self.given_up.len().saturating_sub(SNAPSHOT_GIVEN_UP);
        SearchSnapshot {
            belief: self.belief.snapshot(),
            strategy: self.strategy,
            next_pose: self.target.as_ref().map(|t| t.pose),
            given_up: self.given_up[skip..].to_vec(),
            found: self.found,
            exhausted: self.exhausted,
        }
    }

    /// Whether a detection waits for its confirmation at `now_s`: fewer than
    /// `search.confirmations` in a row so far, the object not found, and the last look no more
    /// than [`CONFIRMING_PERIODS`] detector periods (`search.rate_hz`) old. The chair holds
    /// still meanwhile, so that the next look sees the same place: driving on, its view moved
    /// off the object between two looks and the find waited for another pass, if the search
    /// came back at all. At most `confirmations − 1` looks long, and a detector that fell
    /// silent holds the chair no longer than the periods.
    pub fn confirming(&self, now_s: f64) -> bool {
        let recent = self
            .last_stamp_s
            .is_some_and(|t| now_s - t <= CONFIRMING_PERIODS / self.config.rate_hz);
        self.found.is_none() && self.streak > 0 && self.streak < self.config.confirmations && recent
    }

    /// Whether the search is over: the object found, or nothing left to see.
    pub fn is_over(&self) -> bool {
        self.found.is_some() || self.exhausted
    }

    /// The events since the last call.
    pub fn take_events(&mut self) -> Vec<SearchEvent> {
        std::mem::take(&mut self.events)
    }

    /// Follows a map that changed (the map built online).
    pub fn follow_map(&mut self, map: &OccupancyGrid) {
        self.belief.follow_map(map);
    }

    /// One detector observation (ignored unless newer than the last): the Bayes update over
    /// what the detector saw on `map`, and the found decision. Returns the find, once.
    pub fn observe(&mut self, map: &OccupancyGrid, detection: &Detection) -> Option<Found> {
        if self.found.is_some()
            || !detection.stamp_s.is_finite()
            || self.last_stamp_s.is_some_and(|t| detection.stamp_s <= t)
        {
            return None;
        }
        self.last_stamp_s = Some(detection.stamp_s);
        let visible = visible_cells(&self.config.detector, map, &detection.pose);
        let mass = self
            .belief
            .observe(&self.config.detector, &visible, detection.detected);
        self.streak = if detection.detected {
            self.streak + 1
        } else {
            0
        };
        if detection.detected
            && self.streak >= self.config.confirmations
            && mass >= self.config.found_threshold
        {
            let found = Found {
                stamp_s: detection.stamp_s,
                chair: detection.pose,
                object: self
                    .belief
                    .centroid(&visible)
                    .unwrap_or(detection.pose.position()),
                belief: mass,
            };
            self.found = Some(found);
            self.target = None;
            self.events.push(SearchEvent::Found(found));
            return Some(found);
        }
        None
    }

    /// Whether an observation is due at `now_s` (observations come at `search.rate_hz`).
    pub fn observation_due(&self, now_s: f64) -> bool {
        self.last_stamp_s
            .is_none_or(|t| now_s - t >= 1.0 / self.config.rate_hz - 1e-9)
    }

    /// Whether a next pose is needed: no target, or one whose way lengthened (a fresh choice,
    /// [`Explorer::target_at`]); none requested since the last install, not found, not
    /// exhausted.
    pub fn wants_request(&self) -> bool {
        (self.target.is_none() || self.lengthened)
            && self.found.is_none()
            && !self.exhausted
            && self.requested <= self.installed
    }

    /// The request for a next pose, when one is needed ([`Explorer::wants_request`]).
    pub fn request(
        &mut self,
        map: &Arc<OccupancyGrid>,
        costmap: &Arc<Costmap>,
        from: Pose,
        planner: &PlannerConfig,
        footprint: &Footprint,
    ) -> Option<SearchRequest> {
        if !self.wants_request() {
            return None;
        }
        self.requested += 1;
        self.lengthened = false;
        self.rechoosing = self.target.is_some().then_some(self.requested);
        Some(SearchRequest {
            sequence: self.requested,
            strategy: self.strategy,
            map: Arc::clone(map),
            costmap: Arc::clone(costmap),
            belief: self.belief.clone(),
            from,
            given_up: self.given_up.clone(),
            config: self.config,
            planner: *planner,
            footprint: footprint.clone(),
        })
    }

    /// Takes the result of a request made at `now_s` or before. A fresh choice made while
    /// driving to a target ([`Explorer::target_at`]) replaces it with the pose chosen, and
    /// keeps its time limits when that pose is the target's place again (within half
    /// `search.spacing_m`); it keeps the target when nothing is chosen, and is dropped when
    /// the target was reached or given up meanwhile (a choice from there follows).
    pub fn install(&mut self, plan: SearchPlan, now_s: f64) {
        if plan.sequence <= self.installed {
            return;
        }
        self.installed = plan.sequence;
        let rechosen = self.rechoosing.take_if(|s| *s == plan.sequence).is_some();
        for p in plan.unreachable {
            self.give_up(Pose::new(p.x, p.y, 0.0), "unreachable");
        }
        if self.found.is_some() {
            return;
        }
        if !rechosen {
            self.install_next(plan.next, now_s);
            return;
        }
        // a fresh choice for a target whose way lengthened; nothing chosen: drive on
        let (Some(t), Some((state, field))) = (&self.target, plan.next) else {
            return;
        };
        let same_place =
            (state.pose.position() - t.pose.position()).norm() < 0.5 * self.config.spacing_m;
        if !same_place {
            self.install_next(Some((state, field)), now_s);
            return;
        }
        // the same place: its time limits go on
        if state.pose != t.pose {
            self.events.push(SearchEvent::NextPose {
                pose: state.pose,
                reward: state.reward,
                value: state.value,
            });
        }
        self.target = self.target.take().map(|t| Target {
            pose: state.pose,
            field,
            reward: state.reward,
            value: state.value,
            ..t
        });
    }

    /// A next pose chosen (its time limits start at `now_s`), or none left: exhausted.
    fn install_next(&mut self, next: Option<(pomdp::State, Arc<CostField>)>, now_s: f64) {
        match next {
            Some((state, field)) => {
                self.events.push(SearchEvent::NextPose {
                    pose: state.pose,
                    reward: state.reward,
                    value: state.value,
                });
                self.target = Some(Target {
                    pose: state.pose,
                    field,
                    reward: state.reward,
                    value: state.value,
                    since_s: now_s,
                    progress: Progress::new(now_s),
                });
            }
            None => {
                self.exhausted = true;
                self.events.push(SearchEvent::Exhausted);
            }
        }
    }

    /// The target to drive to at `now_s` from `pose`; a target not reached within
    /// `search.pose_timeout_s`, one the chair has come no nearer to by [`PROGRESS_M`] along
    /// its field for `search.progress_timeout_s`, or one whose field (`field`, the planner's
    /// newest, else the one it came with) no longer reaches the chair, is given up (and the
    /// next requested). A way that lengthened by more than [`REPLANNED_M`] (walls found where
    /// the map was unknown, a person in a door) asks for a fresh choice while the chair drives
    /// on: the pose was chosen for a way it no longer has ([`Explorer::install`]).
    pub fn target_at(
        &mut self,
        now_s: f64,
        pose: &Pose,
        field: Option<&CostField>,
    ) -> Option<&Target> {
        let t = self.target.as_ref()?;
        let field = field.unwrap_or(&t.field);
        let reachable = field.is_reachable_from(pose);
        // Progress is coming nearer along the field, not movement (Nav2's progress checker):
        // a chair that dithers to and fro before a gap it cannot pass moves all the time. On
        // a map being built the way lengthens as walls appear: a distance to go that grows
        // by more than REPLANNED_M counts afresh from there.
        let to_go_m = field.value_at(pose.position());
        let t = self.target.as_mut()?;
        let afresh = t.progress.watch(now_s, to_go_m, PROGRESS_M, REPLANNED_M);
        let why = if now_s - t.since_s > self.config.pose_timeout_s {
            Some("not reached in time")
        } else if !reachable {
            Some("unreachable")
        } else if now_s - t.progress.since_s() > self.config.progress_timeout_s {
            Some("no progress")
        } else {
            None
        };
        if let Some(why) = why {
            let p = t.pose;
            self.target = None;
            self.give_up(p, why);
            return None;
        }
        self.lengthened |= afresh == Some(Afresh::Lengthened);
        self.target.as_ref()
    }

    /// When the chair is at its next pose: on the pose's square of the POMDP's lattice (within
    /// half `search.spacing_m`) and within half a step of its headings (`search.orientations`)
    /// — no other state of the lattice is nearer —, the heading turned to only where the chair
    /// can turn, and never docked at ([`Arrival::viewpoint`]). A next pose is a place to look
    /// from, and the detector looks all the way there: autonomy's docking precision
    /// (`autonomy.arrival_*`, and the slow approach along the pose's heading beside furniture)
    /// would only cost time, and an alignment blocked by a wall beside the chair would hold it
    /// until the pose is given up.
    pub fn arrival(&self) -> Arrival {
        Arrival {
            position_m: 0.5 * self.config.spacing_m,
            heading_rad: std::f64::consts::PI / self.config.orientations as f64,
            viewpoint: true,
        }
    }

    /// The chair arrived at its target, at `pose`: the next pose is requested, and the reached
    /// one is not chosen again. The detector looks from where the chair stopped, up to the
    /// viewpoint's tolerances away ([`Explorer::arrival`]), so the belief in the pose's own
    /// view may not fall enough to move the POMDP's choice on: it chose the same pose again
    /// and again, arriving at once. A frontier of a map that does not grow stays one after the
    /// chair has looked from it. A pose the chair stopped short of (its final approach blocked)
    /// or whose heading it could not turn to is given up with an event: the detector has not
    /// looked from there, or not its way.
    pub fn arrived(&mut self, pose: &Pose) {
        let Some(t) = self.target.take() else {
            return;
        };
        let arrival = self.arrival();
        if (pose.position() - t.pose.position()).norm() > arrival.position_m {
            self.give_up(t.pose, "cannot get nearer");
        } else if crate::geometry::angle_diff(pose.theta, t.pose.theta).abs() > arrival.heading_rad
        {
            self.give_up(t.pose, "cannot turn there");
        } else {
            self.given_up.push(t.pose.position());
        }
    }

    /// Restarts the choice (a new explore request): keeps the belief, forgets the target.
    pub fn restart(&mut self) {
        self.target = None;
        self.exhausted = false;
        self.installed = self.requested;
        self.lengthened = false;
        self.rechoosing = None;
    }

    fn give_up(&mut self, pose: Pose, why: &'static str) {
        self.given_up.push(pose.position());
        self.events.push(SearchEvent::GivenUp { pose, why });
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::config::Config;
    use crate::costmap::LayeredCostmap;
    use crate::map::GridGeometry;

    /// The master costmap of `map` under `config`, as a request takes it.
    fn master(map: &OccupancyGrid, config: &Config) -> Arc<Costmap> {
        let layered = LayeredCostmap::new(map, &config.costmap, &config.robot.footprint);
        Arc::new(layered.master().clone())
    }

    /// The explorer's request from `from`, with the planner and padded footprint of `config`.
    fn request(
        e: &mut Explorer,
        map: &Arc<OccupancyGrid>,
        costmap: &Arc<Costmap>,
        from: Pose,
        config: &Config,
    ) -> Option<SearchRequest> {
        e.request(
            map,
            costmap,
            from,
            &config.planner,
            &config.padded_footprint(),
        )
    }

    /// The field of `pose` over `map` with its floor unknown and passable: every way there
    /// costs the planner's `unknown_factor` times more.
    fn over_unknown_floor(map: &OccupancyGrid, config: &Config, pose: Pose) -> CostField {
        let mut unknown_floor = map.clone();
        for v in unknown_floor.data.iter_mut().filter(|v| **v == 0) {
            *v = -1;
        }
        let mut passable = config.clone();
        passable.costmap.unknown_is_lethal = false;
        CostField::compute(master(&unknown_floor, &passable), pose, &config.planner)
    }

    /// The events taken, when they are one pose given up: why.
    fn given_up_why(e: &mut Explorer) -> Option<&'static str> {
        match e.take_events().as_slice() {
            [SearchEvent::GivenUp { why, .. }] => Some(why),
            _ => None,
        }
    }

    /// The corner of [`open_room`] (half a metre in) farthest from `pose`.
    fn farthest_corner(pose: &Pose) -> Pose {
        let distance = |p: &Pose| (p.position() - pose.position()).norm();
        [(0.5, 0.5), (5.5, 0.5), (0.5, 3.5), (5.5, 3.5)]
            .map(|(x, y)| Pose::new(x, y, 0.0))
            .into_iter()
            .max_by(|a, b| distance(a).total_cmp(&distance(b)))
            .expect("four corners")
    }

    /// The explorer's request from `from`, run and installed at `now_s`: its next pose.
    fn choose(
        e: &mut Explorer,
        map: &Arc<OccupancyGrid>,
        costmap: &Arc<Costmap>,
        from: Pose,
        config: &Config,
        now_s: f64,
    ) -> Pose {
        let req = request(e, map, costmap, from, config).expect("a request");
        e.install(req.run(), now_s);
        e.target().expect("a next pose").pose
    }

    /// A room of 6 m × 4 m on a 5 cm grid, walls on the border.
    pub(crate) fn open_room() -> OccupancyGrid {
        let mut m = OccupancyGrid::filled(
            GridGeometry {
                width: 120,
                height: 80,
                resolution_m: 0.05,
                origin: Pose::new(0.0, 0.0, 0.0),
            },
            0,
        );
        for iy in 0..80 {
            for ix in 0..120 {
                if ix == 0 || iy == 0 || ix == 119 || iy == 79 {
                    let i = m.geometry.index(ix, iy);
                    m.data[i] = 100;
                }
            }
        }
        m
    }

    #[test]
    fn snapshots_are_paced_once_a_second_while_searching_and_once_at_the_end() {
        let mut pacer = SnapshotPacer::new(1.0);
        assert!(!pacer.due(0.0, SearchPhase::Idle), "never outside a search");
        let due: Vec<f64> = (0..200)
            .map(|i| f64::from(i) * 0.02)
            .filter(|&t| pacer.due(t, SearchPhase::Searching))
            .collect();
        assert_eq!(due.len(), 4, "{due:?}");
        assert!(due.windows(2).all(|w| w[1] - w[0] >= 1.0 - 1e-9), "{due:?}");
        assert!(pacer.due(4.01, SearchPhase::Found), "the end, at once");
        assert!(!pacer.due(6.0, SearchPhase::Found), "and only once");
        assert!(!pacer.due(9.0, SearchPhase::Idle));
        // a search that starts again after an exhausted one is shown again, and its end too
        let mut pacer = SnapshotPacer::new(1.0);
        assert!(pacer.due(10.0, SearchPhase::Searching));
        assert!(pacer.due(10.2, SearchPhase::Exhausted));
        assert!(!pacer.due(10.4, SearchPhase::Exhausted));
        assert!(pacer.due(11.2, SearchPhase::Searching));
        assert!(pacer.due(11.5, SearchPhase::Exhausted));
    }

    #[test]
    fn the_snapshot_says_what_the_search_is_doing() {
        let map = Arc::new(open_room());
        let config = Config::default();
        let costmap = master(&map, &config);
        let mut e = Explorer::new(SearchConfig::default(), Strategy::Frontier, &map);
        let s = e.snapshot();
        assert_eq!(
            (s.strategy, s.next_pose, s.found, s.exhausted),
            (Strategy::Frontier, None, None, false)
        );
        let from = Pose::new(1.0, 1.0, 0.0);
        let footprint = config.padded_footprint();
        let req = e
            .request(&map, &costmap, from, &config.planner, &footprint)
            .unwrap();
        e.install(req.run(), 0.0);
        let target = e.target().expect("a next pose").pose;
        assert_eq!(e.snapshot().next_pose, Some(target));
        assert!(e.target_at(1000.0, &from, None).is_none(), "timed out");
        let s = e.snapshot();
        assert_eq!(s.next_pose, None);
        assert_eq!(s.given_up, vec![target.position()]);
        assert!((s.belief.probabilities.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn one_false_alarm_never_finds_repeated_detections_do() {
        let map = open_room();
        let mut config = SearchConfig::default();
        // a view that holds most of the room: one detection alone passes the threshold
        config.detector.range_m = 8.0;
        config.detector.fov_rad = std::f64::consts::TAU;
        let mut e = Explorer::new(config, Strategy::Pomdp, &map);
        let at = |t: f64, detected: bool| Detection {
            stamp_s: t,
            pose: Pose::new(3.0, 2.0, 0.0),
            detected,
        };
        assert!(!e.confirming(0.0));
        assert_eq!(e.observe(&map, &at(0.0, true)), None, "a false alarm alone");
        assert!(
            e.confirming(0.25),
            "one detection waits for its confirmation"
        );
        assert!(!e.confirming(1.1), "not for a detector fallen silent");
        assert!(e.observe(&map, &at(0.5, false)).is_none());
        assert!(!e.confirming(0.75), "a miss ends the wait");
        assert!(
            e.observe(&map, &at(1.0, true)).is_none(),
            "the streak restarted"
        );
        assert!(e.confirming(1.25));
        let found = e.observe(&map, &at(1.5, true)).expect("two in a row");
        assert!(!e.confirming(1.75), "found");
        assert!(found.belief >= config.found_threshold);
        assert!(matches!(
            e.take_events().as_slice(),
            [SearchEvent::Found(_)]
        ));
        assert!(e.observe(&map, &at(2.0, true)).is_none(), "found once");

        // the default view, a sector of the room, and a threshold two in a row do not reach:
        // the chair waits no longer (it finds on a later look, or not)
        let strict = SearchConfig {
            found_threshold: 0.9999,
            ..SearchConfig::default()
        };
        let mut e = Explorer::new(strict, Strategy::Pomdp, &map);
        assert!(e.observe(&map, &at(0.0, true)).is_none());
        assert!(e.confirming(0.25));
        assert!(
            e.observe(&map, &at(0.5, true)).is_none(),
            "below the threshold"
        );
        assert!(!e.confirming(0.75), "confirmed, not found");
    }

    #[test]
    fn request_install_and_drive_cycle() {
        let map = Arc::new(open_room());
        let config = Config::default();
        let costmap = master(&map, &config);
        let mut e = Explorer::new(SearchConfig::default(), Strategy::Pomdp, &map);
        let from = Pose::new(1.0, 1.0, 0.0);
        let req = request(&mut e, &map, &costmap, from, &config).unwrap();
        assert!(
            request(&mut e, &map, &costmap, from, &config).is_none(),
            "one at a time"
        );
        e.install(req.run(), 0.0);
        let target = e.target_at(1.0, &from, None).expect("a next pose").pose;
        assert!(matches!(
            e.take_events().as_slice(),
            [SearchEvent::NextPose { .. }]
        ));
        assert!(e.target_at(1000.0, &from, None).is_none(), "timed out");
        assert_eq!(given_up_why(&mut e), Some("not reached in time"));
        let req = request(&mut e, &map, &costmap, from, &config).unwrap();
        e.install(req.run(), 1000.0);
        let next = e.target_at(1000.0, &from, None).unwrap().pose;
        assert!(
            (next.position() - target.position()).norm() >= 0.5,
            "the given-up pose lost its value"
        );
    }

    /// A viewpoint the chair arrived at is not chosen again; one it arrived at without its
    /// heading (it could not turn there), or short of it, is given up with an event.
    #[test]
    fn a_viewpoint_reached_facing_elsewhere_is_given_up() {
        let map = Arc::new(open_room());
        let config = Config::default();
        let costmap = master(&map, &config);
        let mut e = Explorer::new(SearchConfig::default(), Strategy::Pomdp, &map);
        let from = Pose::new(1.0, 1.0, 0.0);
        let target = choose(&mut e, &map, &costmap, from, &config, 0.0);
        e.take_events();
        let tolerance = e.arrival().heading_rad;
        // facing its way, within the tolerance: reached, nothing given up
        e.arrived(&Pose::new(
            target.x,
            target.y,
            target.theta + 0.9 * tolerance,
        ));
        assert!(e.take_events().is_empty());
        assert!(e.target().is_none());
        let again = choose(&mut e, &map, &costmap, from, &config, 1.0);
        assert!(
            (again.position() - target.position()).norm() >= 0.5,
            "{target:?} chosen again as {again:?}"
        );
        e.take_events();
        // facing elsewhere: given up, and the next choice is elsewhere
        e.arrived(&Pose::new(again.x, again.y, again.theta + 1.1 * tolerance));
        assert_eq!(given_up_why(&mut e), Some("cannot turn there"));
        let next = choose(&mut e, &map, &costmap, from, &config, 2.0);
        assert!(
            (next.position() - again.position()).norm() >= 0.5,
            "{again:?} chosen again as {next:?}"
        );
        e.take_events();
        // stopped short, facing its way (a final approach blocked): given up as well
        let short = e.arrival().position_m * 1.2;
        e.arrived(&Pose::new(next.x - short, next.y, next.theta));
        assert_eq!(given_up_why(&mut e), Some("cannot get nearer"));
        assert!(e.target().is_none());
    }

    /// A chair that comes no nearer by `PROGRESS_M` along the field for
    /// `search.progress_timeout_s` gives its next pose up, however much it moves to and fro;
    /// one that keeps coming nearer keeps it.
    #[test]
    fn a_pose_the_chair_makes_no_progress_toward_is_given_up() {
        let map = Arc::new(open_room());
        let config = Config::default();
        let costmap = master(&map, &config);
        // the pose's own time limit out of the way
        let search = SearchConfig {
            pose_timeout_s: 1e6,
            ..SearchConfig::default()
        };
        let mut e = Explorer::new(search, Strategy::Pomdp, &map);
        let from = Pose::new(1.0, 1.0, 0.0);
        let req = request(&mut e, &map, &costmap, from, &config).unwrap();
        e.install(req.run(), 0.0);
        let target = e.target().expect("a next pose").clone();
        e.take_events();
        // the chair drives from the room's corner farthest from the pose
        let distance = |p: &Pose| (p.position() - target.pose.position()).norm();
        let start = farthest_corner(&target.pose);
        let to_go = distance(&start);
        assert!(to_go > 3.0, "a pose worth driving to: {to_go} m away");
        // a little more than PROGRESS_M on every 0.9 timeouts: kept
        let toward = |share: f64| {
            let p = start.position() + (target.pose.position() - start.position()) * share;
            Pose::new(p.x, p.y, 0.0)
        };
        let step = 1.2 * PROGRESS_M / to_go;
        let mut t = 0.0;
        let mut share = 0.0;
        assert!(e.target_at(t, &start, None).is_some());
        while share + step < 0.8 {
            t += 0.9 * search.progress_timeout_s;
            share += step;
            assert!(e.target_at(t, &toward(share), None).is_some(), "at {t} s");
        }
        assert!(e.take_events().is_empty());
        // then to and fro, by more than PROGRESS_M each way but never nearer than before:
        // given up just after the timeout
        let stuck_since = t;
        let back = toward(share - 1.4 * step);
        let creep = toward(share + 0.4 * step);
        assert!((back.position() - creep.position()).norm() > 2.0 * PROGRESS_M);
        t += 0.5 * search.progress_timeout_s;
        assert!(e.target_at(t, &back, None).is_some());
        t = stuck_since + 0.99 * search.progress_timeout_s;
        assert!(e.target_at(t, &creep, None).is_some());
        t = stuck_since + 1.01 * search.progress_timeout_s;
        assert!(e.target_at(t, &creep, None).is_none(), "given up at {t} s");
        assert_eq!(given_up_why(&mut e), Some("no progress"));
    }

    /// A way to the pose that lengthens by more than `REPLANNED_M` (walls found on a map
    /// being built) counts progress afresh from there.
    #[test]
    fn a_way_that_lengthens_counts_progress_afresh() {
        let map = Arc::new(open_room());
        let config = Config::default();
        let costmap = master(&map, &config);
        let search = SearchConfig {
            pose_timeout_s: 1e6,
            ..SearchConfig::default()
        };
        let timeout = search.progress_timeout_s;
        let mut e = Explorer::new(search, Strategy::Pomdp, &map);
        let req = request(&mut e, &map, &costmap, Pose::new(3.0, 2.0, 0.0), &config).unwrap();
        e.install(req.run(), 0.0);
        let target = e.target().expect("a next pose").clone();
        // the chair stays in the room's corner farthest from the pose
        let from = farthest_corner(&target.pose);
        // the same pose's field where the room's floor is unknown and passable: every way
        // there costs the planner's `unknown_factor` times more
        let longer = over_unknown_floor(&map, &config, target.pose);
        let (was, is) = (
            target.field.value_at(from.position()),
            longer.value_at(from.position()),
        );
        assert!(
            is > was + REPLANNED_M && is.is_finite(),
            "{was} m then {is} m to go"
        );
        assert!(e.target_at(0.0, &from, None).is_some());
        assert!(e.target_at(0.9 * timeout, &from, None).is_some());
        assert!(e.target_at(0.95 * timeout, &from, Some(&longer)).is_some());
        assert!(
            e.target_at(1.5 * timeout, &from, Some(&longer)).is_some(),
            "counted afresh"
        );
        assert!(e.target_at(1.9 * timeout, &from, Some(&longer)).is_some());
        assert!(
            e.target_at(1.97 * timeout, &from, Some(&longer)).is_none(),
            "then given up"
        );
    }

    /// A way that lengthens asks for a fresh choice while the chair drives on to its pose. The
    /// choice replaces the pose with another place without giving it up; the same place keeps
    /// its time limits; a choice that comes after the pose was reached is dropped for a new one.
    #[test]
    fn a_way_that_lengthens_asks_for_a_fresh_choice_while_the_chair_drives_on() {
        let map = Arc::new(open_room());
        let config = Config::default();
        let costmap = master(&map, &config);
        let mut e = Explorer::new(SearchConfig::default(), Strategy::Pomdp, &map);
        let pose = choose(
            &mut e,
            &map,
            &costmap,
            Pose::new(3.0, 2.0, 0.0),
            &config,
            0.0,
        );
        e.take_events();
        let from = farthest_corner(&pose);
        // the same pose's field where the room's floor is unknown and passable: a longer way
        let longer = over_unknown_floor(&map, &config, pose);
        let target = e.target().expect("a target").clone();
        let (was, is) = (
            target.field.value_at(from.position()),
            longer.value_at(from.position()),
        );
        assert!(
            is > was + REPLANNED_M && is.is_finite(),
            "{was} m then {is} m"
        );

        assert!(e.target_at(1.0, &from, None).is_some());
        assert!(!e.wants_request(), "the way as it was");
        assert!(
            e.target_at(2.0, &from, Some(&longer)).is_some(),
            "drives on"
        );
        assert!(e.wants_request(), "a fresh choice");
        // the same place chosen again: its time limits go on, nothing is given up
        let req = request(&mut e, &map, &costmap, from, &config).expect("a request");
        assert!(!e.wants_request(), "one at a time");
        assert!(e.target().is_some(), "the chair drives on meanwhile");
        let mut plan = req.run();
        plan.next = plan.next.map(|(s, _)| {
            let again = pomdp::State { pose, ..s };
            (again, Arc::new(longer.clone()))
        });
        e.install(plan, 3.0);
        let kept = e.target().expect("kept");
        assert_eq!((kept.pose, kept.since_s), (pose, 0.0));
        assert_eq!(
            kept.field.value_at(from.position()),
            is,
            "with the new field"
        );
        assert!(e.take_events().is_empty(), "the same pose: no event");

        // another place chosen: it replaces the pose, which is not given up
        assert!(e.target_at(4.0, &from, Some(&longer)).is_some());
        assert!(!e.wants_request(), "no longer than the way just chosen for");
        let other = Pose::new(from.x + 0.5 * (pose.x - from.x).signum(), from.y, 0.0);
        let other_field = CostField::compute(Arc::clone(&costmap), other, &config.planner);
        e.lengthened = true; // as a way that lengthened again would
        let req = request(&mut e, &map, &costmap, from, &config).expect("a request");
        let mut plan = req.run();
        plan.next = plan.next.map(|(s, _)| {
            let moved = pomdp::State { pose: other, ..s };
            (moved, Arc::new(other_field.clone()))
        });
        e.install(plan, 5.0);
        let replaced = e.target().expect("a target");
        assert_eq!((replaced.pose, replaced.since_s), (other, 5.0));
        assert!(matches!(
            e.take_events().as_slice(),
            [SearchEvent::NextPose { pose: p, .. }] if *p == other
        ));
        assert!(e.snapshot().given_up.is_empty(), "replaced, not given up");

        // a fresh choice that comes after the pose was reached is dropped for a new one
        e.lengthened = true;
        let req = request(&mut e, &map, &costmap, from, &config).expect("a request");
        e.arrived(&other);
        assert!(e.target().is_none());
        e.install(req.run(), 6.0);
        assert!(e.target().is_none(), "dropped");
        assert!(e.wants_request(), "a choice from where the chair is");
    }
}
