//! Autonomous driving (SPEC §8, revision 2): the chair drives itself to one goal along the
//! goal's cost-to-go field, so that in a static world the emergency layer never has to brake
//! hard, and says it has arrived only within `arrival_position_m` and `arrival_heading_rad`.
//!
//! A **leg** is planned once per goal, from the path down the field ([`Leg::plan`]): whether to
//! drive it forward or in reverse (the shorter estimated time, counting the turns at both
//! ends: a goal behind the chair facing the same way is backed onto, WST tasks 2 and 4), and
//! whether the goal needs **docking** — its padded footprint lies closer to an obstacle than
//! the inflation radius (a table, a bed, a desk), where the costmap alone would keep the chair
//! short of it; a search's viewpoint never docks ([`Arrival::viewpoint`]). Then every tick, in
//! phases:
//!
//! 1. **follow** the path with regulated pure pursuit ([`follow::pursue`]);
//! 2. **approach**: within `final_approach_m`, straight at the goal's position
//!    ([`follow::go_to_point`]); a docking goal instead is approached along its own heading
//!    over the last `docking_distance_m` at `docking_speed_mps`, checked against the exact
//!    padded footprint and the laser points by the emergency layer, the padding being the only
//!    margin: the chair stops where the padding touches;
//! 3. **align** with the goal's heading in place ([`follow::align`]);
//! 4. **arrived**: at rest, within the tolerances (or docked at contact within
//!    `docking_contact_m`); pushed away, it starts again. The tolerances are the drive's
//!    [`Arrival`]: a goal's are `arrival_position_m` and `arrival_heading_rad`; a search's
//!    viewpoint has looser ones, its heading is turned to only where the chair can turn and
//!    the turn leaves it room (not across a passage little wider than the chair:
//!    `turn_wedges`), and it is reached as soon as the chair is within them (approached into
//!    its distance, turned into its heading, still turning;
//!    `search::explore::Explorer::arrival`).
//!
//! Every command is first put to the emergency layer ([`EmergencyLayer::assess`]): a command it
//! would slow is sent already slowed (the layer then passes it), one it would stop is replaced
//! by the first of a few fallbacks it lets move the chair (the previous arc, the same arc
//! slower, turning only, creeping on with a gentler turn, creeping back; on a viewpoint's final
//! approach only those that do not back away from it, so that a viewpoint the chair cannot
//! get nearer ends where it is, instead of the chair backing off and coming at it again), else
//! the chair waits. The layer still checks what leaves; a hard stop in autonomous driving is a
//! surprise (a person), not the plan.
//!
//! A chair following its path whose distance to go along the field has not fallen by 0.2 m
//! in 3 s while pursuit's command was blocked is **stalled** (furniture close on several
//! sides, where one command per tick dithers to and fro): it looks for a **way out**, the
//! fewest one-second manoeuvres that take it where pursuit can go on — its arc clear for half a
//! metre, after the turn in place toward its look-ahead point where it first turns, that turn
//! clear too ([`recovery::way_out`]) —; failing that, where pursuit would turn in place but the
//! chair's corners touch (along a wall, in a dead end), straight on or back, within 1.5 m, to
//! where the turn is clear ([`recovery::room_to_turn`]); failing that, back the way it came
//! (its [`recovery::Trail`], recorded every tick whoever drives) to the first pose where
//! pursuit can go on ([`recovery::retrace`]): a chair that drove into a passage narrowing to
//! less than its length backs out of it; failing that, nearer along the field
//! ([`recovery::downhill`]). It drives them while the emergency layer lets it, moving on to the
//! next manoeuvre where it already is at the end of one (the layer, looking beyond a manoeuvre
//! that ends near furniture, stops it a sample short); a way out the layer stops short, after
//! half a manoeuvre or more on it, is looked for again from there at once, before pursuit
//! undoes what it got.

pub mod config;
pub mod follow;
pub mod recovery;

pub use config::AutonomyConfig;

use nalgebra::{Point2, Vector2};

use crate::config::Limits;
use crate::costmap::footprint_cost::{footprint_clearance_m, footprint_edge_cost_with_outside};
use crate::costmap::inflation::InflationKernel;
use crate::costmap::{Costmap, FREE, LETHAL};
use crate::geometry::{Pose, Twist, angle_diff};
use crate::kinematics::transition;
use crate::planner::field::CostField;
use crate::planner::targets::pose_along;
use crate::safety::collision::CollisionWorld;
use crate::safety::emergency::{ArcMemo, EmergencyLayer, Intervention};
use follow::Regulation;

/// The commands a blocked one may be replaced by ([`Autonomy::feasible`]).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fallbacks {
    /// none: the chair waits
    None,
    /// every fallback
    All,
    /// those that do not take the chair farther from this point, in the chair's frame:
    /// turning in place, or driving with the end of the chair that faces the point leading
    Toward(Point2<f64>),
}

impl Fallbacks {
    fn allow(self, command: Twist) -> bool {
        match self {
            Fallbacks::None => false,
            Fallbacks::All => true,
            Fallbacks::Toward(point) => command.v_mps * point.x >= 0.0,
        }
    }
}

/// Which end of the chair leads on a leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    Forward,
    Reverse,
}

/// Where a leg is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// regulated pure pursuit down the field
    Follow,
    /// straight at the goal's position (the last half metre)
    Approach,
    /// docking: to the staging point on the goal's approach line, then turned along it
    Stage,
    /// docking: along the approach line to the goal, until the padding touches
    Dock,
    /// turning in place to the goal's heading
    Align,
    Arrived,
}

/// The effective turn rate used to estimate the time of the turns at a leg's ends, rad/s
/// (the in-place rotation with its acceleration and gentle stop).
const ESTIMATED_TURN_RADPS: f64 = 0.4;
/// The share of the top speed used to estimate the time along a path.
const ESTIMATED_SPEED_SHARE: f64 = 0.8;
/// A viewpoint's heading is not turned to where the turn takes the chair nearer obstacles
/// than this, m ([`turn_wedges`]), …
const VIEWPOINT_TURN_CLEARANCE_M: f64 = 0.15;
/// … looking this far ahead along the turn, rad.
const VIEWPOINT_TURN_LOOKAHEAD_RAD: f64 = 0.15;
/// A fallback that backs off is held this long, s (no dithering back and forth).
const FALLBACK_HOLD_S: f64 = 0.5;
/// The speed of the creeping fallbacks, m/s.
const CREEP_MPS: f64 = 0.1;
/// Following a path, a chair whose distance to go along the field has not fallen by
/// [`STALL_PROGRESS_M`] for [`STALL_S`], with pursuit's command blocked meanwhile, is stalled
/// and looks for a way out ([`recovery`]); …
const STALL_S: f64 = 3.0;
const STALL_PROGRESS_M: f64 = 0.2;
/// … a distance to go that grows by more than this is a field that changed under the chair
/// (a wall found on a map being built): progress is counted from there, m.
const STALL_RESET_M: f64 = 1.0;
/// The way out's speed and turn rate, m/s and rad/s.
const WAY_OUT_MPS: f64 = 0.2;
const WAY_OUT_RADPS: f64 = 0.5;
/// The way out ends where pursuit's arc is clear for this far, m.
const WAY_OUT_CLEAR_M: f64 = 0.5;
/// With no such way out, a chair that pursuit would turn in place looks this far straight on
/// and back for room to turn, m.
const ROOM_TO_TURN_M: f64 = 1.5;
/// A docking approach starts within this distance of the approach line, m …
const DOCK_LATERAL_M: f64 = 0.3;
/// … with the chair heading within this of the goal's heading, rad.
const DOCK_HEADING_RAD: f64 = 0.5;
/// On the approach line the chair aims this far ahead of its projection, m.
const DOCK_CARROT_M: f64 = 0.3;
/// A docking leg turns to its staging point within this distance of the goal, beyond the
/// docking distance, m.
const STAGE_RADIUS_M: f64 = 1.0;
/// The staging point is reached within this distance, m, and the line within this heading
/// error, rad.
const STAGED_M: f64 = 0.08;
const STAGED_RAD: f64 = 0.05;

/// One goal's leg, planned when autonomous driving toward it starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    pub goal: Pose,
    pub direction: Direction,
    pub docking: bool,
    /// docking: where the straight approach along the goal's heading starts
    pub staging: Option<Point2<f64>>,
    pub phase: Phase,
    /// turning in place toward the look-ahead point (pure pursuit's hysteresis)
    rotating: bool,
}

/// What one tick of autonomous driving sees.
#[derive(Debug)]
pub struct Drive<'a, W: CollisionWorld> {
    pub now_s: f64,
    /// the control period `τ`
    pub tick_s: f64,
    pub pose: Pose,
    /// the chair's measured velocity
    pub velocity: Twist,
    pub goal: Pose,
    /// the goal's cost-to-go field (for this goal pose)
    pub field: &'a CostField,
    /// the master costmap and its inflation (nearby obstacles, docking)
    pub costmap: &'a Costmap,
    pub inflation: &'a InflationKernel,
    pub limits: &'a Limits,
    pub world: &'a W,
    pub emergency: &'a EmergencyLayer,
    /// the arcs the emergency layer simulated against `world` on this tick ([`ArcMemo`])
    pub arcs: &'a ArcMemo,
    /// when the goal counts as reached
    pub arrival: Arrival,
}

/// When a leg's goal counts as reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrival {
    /// within this distance of the goal's position, m …
    pub position_m: f64,
    /// … and of its heading, rad
    pub heading_rad: f64,
    /// a place to look from (a search's next pose), where being there is what matters: the
    /// heading is turned to only where the chair can turn, and the position approached only as
    /// near as it can go (an alignment, or a final approach within `final_approach_m`, that no
    /// command the emergency layer passes can make ends the leg as arrived: a wall beside the
    /// chair may forbid the turn, furniture the last half metre), and the leg never docks
    /// (docking lines the chair up on the goal's heading to bring its padding against
    /// furniture, slowly; a view needs neither)
    pub viewpoint: bool,
}

impl Arrival {
    /// A goal of the user's or the clinician's: `autonomy.arrival_position_m` and
    /// `autonomy.arrival_heading_rad`, the heading reached.
    pub fn of(config: &AutonomyConfig) -> Self {
        Self {
            position_m: config.arrival_position_m,
            heading_rad: config.arrival_heading_rad,
            viewpoint: false,
        }
    }

    /// How near the final approach brings the chair before it turns onto the heading, m: a
    /// goal well within its distance; a viewpoint only into it (the last centimetres beside
    /// furniture were crept at, and a chair the emergency layer let creep but not come nearer
    /// stood within the viewpoint's distance until the search gave it up).
    fn settled_m(&self) -> f64 {
        if self.viewpoint {
            self.position_m
        } else {
            0.6 * self.position_m
        }
    }

    /// Whether turning in place has reached the heading, off by `heading_error` rad and
    /// turning at `turn_rate_radps`: a goal settled well within its tolerance; a viewpoint as
    /// soon as it is within the tolerance the search judges it by, still turning (the detector
    /// looks all the way, and the gentle end of a turn, `gentle_decel_radps2`, took seconds at
    /// every pose of a search).
    fn aligned(&self, heading_error: f64, turn_rate_radps: f64) -> bool {
        if self.viewpoint {
            heading_error.abs() <= self.heading_rad
        } else {
            heading_error.abs() <= 0.5 * self.heading_rad && turn_rate_radps.abs() < 0.05
        }
    }
}

/// What autonomous driving decided on one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Driven {
    pub command: Twist,
    /// at the goal (within the tolerances, at rest; a viewpoint perhaps still turning)
    pub arrived: bool,
    pub leg: Leg,
}

/// Autonomous driving: its settings and the leg under way.
#[derive(Debug, Clone)]
pub struct Autonomy {
    config: AutonomyConfig,
    leg: Option<Leg>,
    last_command: Twist,
    /// a fallback being held, and until when
    holding: Option<(Twist, f64)>,
    stall: Stall,
    way_out: Option<WayOut>,
    /// the way the chair came, for a way out back along it
    trail: recovery::Trail,
}

/// Why [`Progress::watch`] counted afresh.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Afresh {
    /// the distance to go fell by a step: progress
    Nearer,
    /// it grew by more than the reset: a way that changed under the chair
    Lengthened,
}

/// Progress along a field: the least distance to go so far, and when it last fell by a step.
/// A distance to go that grows by more than a reset is a way that changed under the chair
/// (walls found on a map being built), and progress is counted afresh from there. Autonomy's
/// stall and the search's progress timeout both watch one.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    best_m: f64,
    since_s: f64,
}

impl Progress {
    pub fn new(now_s: f64) -> Self {
        Self {
            best_m: f64::INFINITY,
            since_s: now_s,
        }
    }

    /// Takes the distance to go at `now_s`: counted afresh from now when it fell by `step_m`
    /// below the least so far ([`Afresh::Nearer`]) or grew by more than `reset_m` above it
    /// ([`Afresh::Lengthened`]); `None` otherwise. An infinite distance is ignored.
    pub fn watch(&mut self, now_s: f64, to_go_m: f64, step_m: f64, reset_m: f64) -> Option<Afresh> {
        let afresh = if !to_go_m.is_finite() {
            None
        } else if to_go_m < self.best_m - step_m {
            Some(Afresh::Nearer)
        } else if to_go_m > self.best_m + reset_m {
            Some(Afresh::Lengthened)
        } else {
            None
        };
        if afresh.is_some() {
            *self = Self {
                best_m: to_go_m,
                since_s: now_s,
            };
        }
        afresh
    }

    /// When the distance to go last fell by a step (or was counted afresh), s.
    pub fn since_s(&self) -> f64 {
        self.since_s
    }
}

/// Whether pursuit is getting the chair anywhere ([`STALL_S`]).
#[derive(Debug, Clone, Copy)]
struct Stall {
    /// by [`STALL_PROGRESS_M`], reset by [`STALL_RESET_M`]
    progress: Progress,
    /// pursuit's command was blocked since then
    blocked: bool,
}

impl Stall {
    fn new(now_s: f64) -> Self {
        Self {
            progress: Progress::new(now_s),
            blocked: false,
        }
    }

    fn watch(&mut self, now_s: f64, to_go_m: f64) {
        if self
            .progress
            .watch(now_s, to_go_m, STALL_PROGRESS_M, STALL_RESET_M)
            .is_some()
        {
            self.blocked = false;
        }
    }

    fn is_stalled(&self, now_s: f64) -> bool {
        self.blocked && now_s - self.progress.since_s() >= STALL_S
    }
}

/// A way out under way: its manoeuvres, each for [`recovery::STEP_S`], and where each ends.
#[derive(Debug, Clone)]
struct WayOut {
    steps: Vec<Twist>,
    ends: Vec<Pose>,
    index: usize,
    until_s: f64,
    /// when it started, s
    since_s: f64,
}

impl WayOut {
    /// The manoeuvres `steps` from `start` at `now_s`.
    fn new(steps: Vec<Twist>, start: Pose, now_s: f64) -> Self {
        let ends = steps
            .iter()
            .scan(start, |at, &step| {
                *at = transition(*at, step, recovery::STEP_S);
                Some(*at)
            })
            .collect();
        Self {
            steps,
            ends,
            index: 0,
            until_s: now_s + recovery::STEP_S,
            since_s: now_s,
        }
    }

    /// The manoeuvre of `now_s`; `None` once the last is done.
    fn command_at(&mut self, now_s: f64) -> Option<Twist> {
        while now_s >= self.until_s {
            self.index += 1;
            self.until_s += recovery::STEP_S;
        }
        self.steps.get(self.index).copied()
    }

    /// Whether the chair at `pose` is where the manoeuvre under way ends, within what the
    /// emergency layer tells apart (`spacing`: metres, radians): the layer stops a manoeuvre
    /// that far from its end, since held on it would touch. The next then starts at `now_s`.
    fn move_on_if_at_end(&mut self, pose: &Pose, spacing: (f64, f64), now_s: f64) -> bool {
        let Some(end) = self.ends.get(self.index) else {
            return false;
        };
        let at_end = (pose.position() - end.position()).norm() <= spacing.0
            && angle_diff(pose.theta, end.theta).abs() <= spacing.1;
        if at_end {
            self.index += 1;
            self.until_s = now_s + recovery::STEP_S;
        }
        at_end
    }
}

impl Autonomy {
    pub fn new(config: AutonomyConfig) -> Self {
        Self {
            config,
            leg: None,
            last_command: Twist::ZERO,
            holding: None,
            stall: Stall::new(0.0),
            way_out: None,
            trail: recovery::Trail::default(),
        }
    }

    pub fn config(&self) -> &AutonomyConfig {
        &self.config
    }

    /// The leg under way, if any.
    pub fn leg(&self) -> Option<&Leg> {
        self.leg.as_ref()
    }

    /// Autonomous driving ends (another mode): the next one plans a new leg.
    pub fn reset(&mut self) {
        self.leg = None;
        self.holding = None;
        self.last_command = Twist::ZERO;
        self.way_out = None;
    }

    /// The chair is at `pose`: every tick, whoever drives, so that a way out can go back the
    /// way it came ([`recovery::Trail`]).
    pub fn record(&mut self, pose: Pose) {
        self.trail.record(pose);
    }

    /// The command of one tick toward `d.goal` (module docs).
    pub fn drive<W: CollisionWorld>(&mut self, d: &Drive<'_, W>) -> Driven {
        let c = self.config;
        let mut leg = match self.leg {
            Some(leg) if leg.goal == d.goal => leg,
            _ => {
                self.stall = Stall::new(d.now_s);
                self.way_out = None;
                Leg::plan(d, &c)
            }
        };
        self.stall
            .watch(d.now_s, d.field.value_at(d.pose.position()));
        let to_goal = d.goal.position() - d.pose.position();
        let distance_m = to_goal.norm();
        let heading_error = angle_diff(d.goal.theta, d.pose.theta);
        leg.phase = next_phase(&leg, d, &c, distance_m, heading_error);

        let primary = match leg.phase {
            Phase::Arrived => Twist::ZERO,
            Phase::Align => follow::align(
                heading_error,
                d.emergency.config().gentle_decel_radps2,
                &c,
                d.limits,
            ),
            Phase::Approach => {
                let point = driving_pose(&d.pose, leg.direction).point_in_chair(d.goal.position());
                let top = c
                    .min_approach_speed_mps
                    .max(0.3 * self.top_speed(d, leg.direction));
                let cmd = follow::go_to_point(point, top, &c, d.limits);
                in_direction(cmd, leg.direction)
            }
            Phase::Dock => self.dock_command(d, &leg),
            Phase::Stage => self.stage_command(d, &leg),
            Phase::Follow => {
                let (cmd, rotating) = self.follow_command(d, &leg);
                leg.rotating = rotating;
                cmd
            }
        };
        // docking ends where the padding touches: no fallback that would back it off; nor
        // one that would take the chair off a viewpoint it cannot turn on; a viewpoint's final
        // approach falls back only on commands that do not back away from it (backing off
        // and coming straight back would dither to and fro: blocked, it ends where it is)
        let fallbacks = match leg.phase {
            Phase::Dock if leg.docking => Fallbacks::None,
            Phase::Align if leg.docking || d.arrival.viewpoint => Fallbacks::None,
            Phase::Approach if d.arrival.viewpoint => {
                Fallbacks::Toward(d.pose.point_in_chair(d.goal.position()))
            }
            _ => Fallbacks::All,
        };
        if leg.phase == Phase::Stage && stage_is_done(d, &leg) {
            leg.phase = Phase::Dock;
        }
        let (command, blocked) = if primary.is_zero() {
            (Twist::ZERO, false)
        } else if leg.phase == Phase::Align && d.arrival.viewpoint && turn_wedges(d, primary) {
            (Twist::ZERO, true)
        } else {
            self.feasible(d, primary, &leg, fallbacks)
        };
        // docked: the padding touches where the goal is (or within the contact tolerance)
        if leg.docking && blocked && matches!(leg.phase, Phase::Dock | Phase::Follow) {
            let along = along_approach(d, &leg).0;
            if along <= c.docking_contact_m && distance_m <= 2.0 * c.docking_contact_m {
                leg.phase = if heading_error.abs() <= d.arrival.heading_rad {
                    Phase::Arrived
                } else {
                    Phase::Align
                };
            }
        }
        // blocked where nothing better can be had: the heading cannot be corrected in place
        // (furniture around a docked chair, a wall beside a viewpoint), or a place to look
        // from is within its final approach and no nearer can the chair go
        let ends_blocked = match leg.phase {
            Phase::Align => leg.docking || d.arrival.viewpoint,
            Phase::Approach => d.arrival.viewpoint,
            _ => false,
        };
        if blocked && ends_blocked {
            leg.phase = Phase::Arrived;
        }
        let command = if leg.phase == Phase::Arrived {
            Twist::ZERO
        } else {
            command
        };
        self.last_command = command;
        self.leg = Some(leg);
        Driven {
            command,
            arrived: leg.phase == Phase::Arrived,
            leg,
        }
    }

    fn top_speed<W: CollisionWorld>(&self, d: &Drive<'_, W>, direction: Direction) -> f64 {
        let limit = match direction {
            Direction::Forward => d.limits.max_forward_speed_mps,
            Direction::Reverse => d.limits.max_reverse_speed_mps,
        };
        self.config.max_speed_mps.min(limit)
    }

    /// Pursuit's look-ahead point down the goal's field, in the driving frame.
    fn lookahead_point<W: CollisionWorld>(&self, d: &Drive<'_, W>, leg: &Leg) -> Point2<f64> {
        let c = &self.config;
        let frame = driving_pose(&d.pose, leg.direction);
        let speed = d.velocity.v_mps.abs();
        let lookahead_m = (speed * c.lookahead_time_s).clamp(c.min_lookahead_m, c.max_lookahead_m);
        let target = d
            .field
            .lookahead_target(&frame, lookahead_m)
            .map_or(d.goal.position(), |t| t.position());
        frame.point_in_chair(target)
    }

    /// Regulated pure pursuit down the goal's field.
    fn follow_command<W: CollisionWorld>(&self, d: &Drive<'_, W>, leg: &Leg) -> (Twist, bool) {
        self.pursue_toward(d, leg, self.lookahead_point(d, leg))
    }

    /// Regulated pure pursuit toward `point`, pursuit's look-ahead point in the driving frame.
    fn pursue_toward<W: CollisionWorld>(
        &self,
        d: &Drive<'_, W>,
        leg: &Leg,
        point: Point2<f64>,
    ) -> (Twist, bool) {
        let c = &self.config;
        let remaining_m = d.field.value_at(d.pose.position());
        let remaining_m = if remaining_m.is_finite() {
            remaining_m.min(d.goal.distance_to(&d.pose) * 1.5 + 0.5)
        } else {
            d.goal.distance_to(&d.pose)
        };
        let regulation = Regulation {
            top_speed_mps: self.top_speed(d, leg.direction),
            remaining_m,
            clearance_m: footprint_clearance_m(
                d.costmap,
                d.emergency.footprint(),
                &d.pose,
                d.inflation,
            ),
            gentle_decel_mps2: d.emergency.config().gentle_decel_mps2,
        };
        let (cmd, rotating) = follow::pursue(point, leg.rotating, &regulation, c, d.limits);
        (in_direction(cmd, leg.direction), rotating)
    }

    /// Pure pursuit along the docking line toward the goal, slow.
    fn dock_command<W: CollisionWorld>(&self, d: &Drive<'_, W>, leg: &Leg) -> Twist {
        let c = &self.config;
        let (along, travel) = along_approach(d, leg);
        let carrot = d.goal.position() - travel * (along - DOCK_CARROT_M).max(0.0);
        let frame = driving_pose(&d.pose, leg.direction);
        let point = frame.point_in_chair(carrot);
        let distance_sq = point.x * point.x + point.y * point.y;
        if distance_sq <= 1e-12 || point.x <= 0.0 {
            return Twist::ZERO;
        }
        let curvature = 2.0 * point.y / distance_sq;
        let approach = c.docking_speed_mps * (along / c.docking_distance_m.max(1e-9)).min(1.0);
        let v = approach
            .max(c.min_approach_speed_mps)
            .min(c.docking_speed_mps);
        let w = (curvature * v).clamp(-d.limits.max_turn_rate_radps, d.limits.max_turn_rate_radps);
        in_direction(Twist::new(v, w), leg.direction)
    }

    /// To the staging point (straight, slowly), then turned along the approach line.
    fn stage_command<W: CollisionWorld>(&self, d: &Drive<'_, W>, leg: &Leg) -> Twist {
        let c = &self.config;
        let Some(staging) = leg.staging else {
            return Twist::ZERO;
        };
        if (staging - d.pose.position()).norm() > STAGED_M {
            let frame = driving_pose(&d.pose, leg.direction);
            let top = c
                .min_approach_speed_mps
                .max(0.3 * self.top_speed(d, leg.direction));
            let cmd = follow::go_to_point(frame.point_in_chair(staging), top, c, d.limits);
            return in_direction(cmd, leg.direction);
        }
        let facing = driving_pose(&d.pose, leg.direction).theta;
        let error = angle_diff(travel_heading(d, leg), facing);
        follow::align(error, d.emergency.config().gentle_decel_radps2, c, d.limits)
    }

    /// `primary` as the emergency layer would pass it (already slowed where it would slow
    /// it), or the first of the `fallbacks` allowed that it lets move the chair; `true` when
    /// none does (the chair waits).
    fn feasible<W: CollisionWorld>(
        &mut self,
        d: &Drive<'_, W>,
        primary: Twist,
        leg: &Leg,
        fallbacks: Fallbacks,
    ) -> (Twist, bool) {
        let assess = |a: Twist| {
            d.emergency
                .assess_with(d.world, &d.pose, d.velocity, a, d.tick_s, d.arcs)
        };
        let moves = |a: Twist| {
            a.v_mps.abs() >= crate::assistance::escape::MOVING_SPEED_MPS
                || a.w_radps.abs() >= crate::assistance::escape::MOVING_TURN_RADPS
        };
        if let Some((held, until_s)) = self.holding {
            let outcome = assess(held);
            if d.now_s < until_s && outcome.is_clear() {
                return (outcome.command, false);
            }
            self.holding = None;
        }
        // A command the layer would slow is sent slowed; checked once more, since the slower
        // arc is sampled anew and may come out a sample shorter. What is sent has itself been
        // assessed, and not as a stop, so the final check (which finds its arc in `d.arcs`)
        // never brakes hard on it: the command slowed twice, unless its own arc, sampled anew,
        // comes out too short to stop on; then the command slowed once, which the final check
        // slows the same way again.
        let passed = |a: Twist| -> Option<Twist> {
            let first = assess(a);
            if first.intervention == Intervention::Stop || !moves(first.command) {
                return None;
            }
            if first.is_clear() {
                return Some(first.command);
            }
            let again = assess(first.command);
            if again.intervention == Intervention::Stop || !moves(again.command) {
                return None;
            }
            if again.is_clear() || assess(again.command).intervention != Intervention::Stop {
                return Some(again.command);
            }
            Some(first.command)
        };
        // a way out goes on while the layer lets it, to its last manoeuvre
        if let Some(way_out) = &mut self.way_out {
            let e = d.emergency.config();
            let spacing = (e.pose_spacing_m, e.pose_spacing_rad);
            let command = way_out.command_at(d.now_s).and_then(&passed).or_else(|| {
                way_out
                    .move_on_if_at_end(&d.pose, spacing, d.now_s)
                    .then(|| way_out.command_at(d.now_s).and_then(&passed))
                    .flatten()
            });
            match command {
                Some(command) => return (command, false),
                None => {
                    // stopped short of its end (the chair a few millimetres off the arcs
                    // planned) after a while on it: another from here, before pursuit undoes
                    // what it got; one stopped at once waits for the next stall (no search on
                    // every tick)
                    let cut_short = way_out.index < way_out.steps.len()
                        && d.now_s - way_out.since_s >= 0.5 * recovery::STEP_S;
                    self.way_out = None;
                    self.stall = Stall::new(d.now_s);
                    if cut_short
                        && leg.phase == Phase::Follow
                        && let Some(command) = self.take_way_out(d, leg, passed)
                    {
                        return (command, false);
                    }
                }
            }
        }
        if let Some(command) = passed(primary) {
            return (command, false);
        }
        if fallbacks == Fallbacks::None {
            return (Twist::ZERO, true);
        }
        self.stall.blocked = true;
        if leg.phase == Phase::Follow && self.stall.is_stalled(d.now_s) {
            self.stall = Stall::new(d.now_s);
            if let Some(command) = self.take_way_out(d, leg, passed) {
                return (command, false);
            }
        }
        let back = match leg.direction {
            Direction::Forward => -CREEP_MPS,
            Direction::Reverse => CREEP_MPS,
        };
        let options = [
            self.last_command,
            primary.scaled(0.5),
            Twist::new(0.0, primary.w_radps),
            Twist::new(-back, primary.w_radps.clamp(-0.3, 0.3)),
            Twist::new(back, 0.0),
        ];
        for (k, option) in options.into_iter().enumerate() {
            if option.is_zero() || !moves(option) || !fallbacks.allow(option) {
                continue;
            }
            if let Some(command) = passed(option) {
                if k == options.len() - 1 {
                    self.holding = Some((option, d.now_s + FALLBACK_HOLD_S));
                }
                return (command, false);
            }
        }
        (Twist::ZERO, true)
    }

    /// Starts on a way out ([`Autonomy::find_way_out`]) if there is one whose first command
    /// the emergency layer `passed`: that command.
    fn take_way_out<W: CollisionWorld>(
        &mut self,
        d: &Drive<'_, W>,
        leg: &Leg,
        passed: impl Fn(Twist) -> Option<Twist>,
    ) -> Option<Twist> {
        let steps = self.find_way_out(d, leg)?;
        let mut way_out = WayOut::new(steps, d.pose, d.now_s);
        let command = way_out.command_at(d.now_s).and_then(passed)?;
        self.way_out = Some(way_out);
        Some(command)
    }

    /// The fewest manoeuvres ([`recovery::way_out`]) that take a stalled chair where pursuit's
    /// arc is clear for [`WAY_OUT_CLEAR_M`] along the field; else straight on or back to room
    /// to turn ([`recovery::room_to_turn`]); else back along its trail to where pursuit can go
    /// on ([`recovery::retrace`]); else the manoeuvres to the reachable pose nearest
    /// along the field, at least [`STALL_PROGRESS_M`] nearer than the chair
    /// ([`recovery::downhill`]): a chair wedged where pursuit cannot go on from any pose within
    /// reach (a table leg at a front corner, a wall behind) moves on its way, a stall at a
    /// time, rather than standing still until its goal is given up.
    fn find_way_out<W: CollisionWorld>(&self, d: &Drive<'_, W>, leg: &Leg) -> Option<Vec<Twist>> {
        let ahead = match leg.direction {
            Direction::Forward => 1.0,
            Direction::Reverse => -1.0,
        };
        let options = recovery::manoeuvres(ahead, WAY_OUT_MPS, WAY_OUT_RADPS);
        let free_leg = Leg {
            rotating: false,
            ..*leg
        };
        let footprint = d.emergency.footprint();
        let can_go_on = |pose: &Pose| {
            if !d.field.value_at(pose.position()).is_finite() {
                return false;
            }
            let probe = |pose: Pose| Drive {
                pose,
                velocity: Twist::ZERO,
                ..*d
            };
            // where pursuit first turns in place toward its look-ahead point, that turn must be
            // clear, and then its arc
            let point = self.lookahead_point(&probe(*pose), &free_leg);
            let (command, from) = match self.pursuit_turn(point, &free_leg) {
                Some((turning, turn_s)) => {
                    let Some(turned) =
                        recovery::clear_along(d.world, footprint, pose, turning, turn_s)
                    else {
                        return false;
                    };
                    let turning_leg = Leg {
                        rotating: true,
                        ..free_leg
                    };
                    (self.follow_command(&probe(turned), &turning_leg).0, turned)
                }
                None => (self.pursue_toward(&probe(*pose), &free_leg, point).0, *pose),
            };
            let speed = command.v_mps.abs();
            speed >= CREEP_MPS
                && recovery::clear_along(
                    d.world,
                    footprint,
                    &from,
                    command,
                    WAY_OUT_CLEAR_M / speed,
                )
                .is_some()
        };
        recovery::way_out(d.world, footprint, &d.pose, &options, &can_go_on)
            .or_else(|| {
                // pursuit turning in place where the chair's corners touch: straight on or back to
                // where the turn is clear, in whole manoeuvres no faster than the way out's speed
                let (turning, turn_s) =
                    self.pursuit_turn(self.lookahead_point(d, &free_leg), &free_leg)?;
                let along_m = recovery::room_to_turn(
                    d.world,
                    footprint,
                    &d.pose,
                    turning,
                    turn_s,
                    ROOM_TO_TURN_M,
                )?;
                let steps = (along_m.abs() / (WAY_OUT_MPS * recovery::STEP_S))
                    .ceil()
                    .max(1.0);
                let straight = Twist::new(along_m / (steps * recovery::STEP_S), 0.0);
                Some(vec![straight; steps as usize])
            })
            .or_else(|| {
                recovery::retrace(
                    d.world,
                    footprint,
                    &d.pose,
                    &self.trail,
                    WAY_OUT_MPS,
                    WAY_OUT_RADPS,
                    &can_go_on,
                )
            })
            .or_else(|| {
                let value = |p: &Pose| d.field.value_at(p.position());
                let below = value(&d.pose) - STALL_PROGRESS_M;
                recovery::downhill(d.world, footprint, &d.pose, &options, value, below)
            })
    }

    /// When pursuit turns in place toward its look-ahead point `point` (in the driving frame,
    /// far off the nose), the turn at the way out's rate and for how long, s: until the point
    /// is well within the hysteresis that ends it. `None` when pursuit drives on.
    fn pursuit_turn(&self, point: Point2<f64>, leg: &Leg) -> Option<(Twist, f64)> {
        let bearing = point.y.atan2(point.x);
        if !follow::turns_in_place(bearing, leg.rotating, &self.config) {
            return None;
        }
        let turn_rad = bearing.abs() - 0.1 * self.config.rotate_to_heading_rad;
        Some((
            Twist::new(0.0, bearing.signum() * WAY_OUT_RADPS),
            turn_rad / WAY_OUT_RADPS,
        ))
    }
}

impl Leg {
    /// Plans the leg toward `d.goal` from where the chair is (module docs).
    pub fn plan<W: CollisionWorld>(d: &Drive<'_, W>, config: &AutonomyConfig) -> Self {
        let edge_cost =
            footprint_edge_cost_with_outside(d.costmap, d.emergency.footprint(), &d.goal, LETHAL);
        let direction = if config.allow_reverse {
            choose_direction(d, config)
        } else {
            Direction::Forward
        };
        let docking = edge_cost != FREE && !d.arrival.viewpoint;
        let mut leg = Self {
            goal: d.goal,
            direction,
            docking,
            staging: None,
            phase: Phase::Follow,
            rotating: false,
        };
        if docking {
            leg.staging = staging_point(d, &leg, config);
        }
        leg
    }
}

/// The staging point of a docking leg: `docking_distance_m` back along the approach line, or
/// less where that is not free space for the chair (the padded footprint there, heading along
/// the line, clear of lethal cells and the laser points); `None` when no point of the line is.
fn staging_point<W: CollisionWorld>(
    d: &Drive<'_, W>,
    leg: &Leg,
    config: &AutonomyConfig,
) -> Option<Point2<f64>> {
    let (_, travel) = along_approach(d, leg);
    let heading = driving_pose(&Pose::new(0.0, 0.0, d.goal.theta), leg.direction).theta;
    [1.0, 0.8, 0.6, 0.4].into_iter().find_map(|share| {
        let p = d.goal.position() - travel * (config.docking_distance_m * share);
        let pose = match leg.direction {
            Direction::Forward => Pose::new(p.x, p.y, heading),
            Direction::Reverse => Pose::new(p.x, p.y, d.goal.theta),
        };
        (!d.world.is_in_collision(d.emergency.footprint(), &pose)).then_some(p)
    })
}

/// The heading of travel along the approach line (the leading end's heading).
fn travel_heading<W: CollisionWorld>(d: &Drive<'_, W>, leg: &Leg) -> f64 {
    match leg.direction {
        Direction::Forward => d.goal.theta,
        Direction::Reverse => d.goal.theta + std::f64::consts::PI,
    }
}

/// Whether a staging leg stands on the approach line, turned along it.
fn stage_is_done<W: CollisionWorld>(d: &Drive<'_, W>, leg: &Leg) -> bool {
    let Some(staging) = leg.staging else {
        return true;
    };
    let facing = driving_pose(&d.pose, leg.direction).theta;
    (staging - d.pose.position()).norm() <= STAGED_M
        && angle_diff(travel_heading(d, leg), facing).abs() <= STAGED_RAD
}

/// Forward or reverse, whichever the estimate says is quicker: the turn at the start to the
/// path's first direction, the path at the direction's top speed, the turn at the end from
/// the path's last direction to the goal's heading. Legs longer than `max_reverse_m` go
/// forward.
fn choose_direction<W: CollisionWorld>(d: &Drive<'_, W>, config: &AutonomyConfig) -> Direction {
    let Some(path) = d.field.path_from(&d.pose) else {
        return Direction::Forward;
    };
    let length_m = path.length_m();
    if length_m > config.max_reverse_m || length_m < 1e-6 {
        return Direction::Forward;
    }
    let start = pose_along(&path.points, length_m.min(0.5));
    let end = pose_along(&path.points, length_m);
    let (Some(start), Some(end)) = (start, end) else {
        return Direction::Forward;
    };
    let start_heading = {
        let to = start.position() - d.pose.position();
        if to.norm() > 1e-6 {
            to.y.atan2(to.x)
        } else {
            start.theta
        }
    };
    let time = |facing: f64, speed: f64, flip: f64| {
        angle_diff(start_heading, facing).abs() / ESTIMATED_TURN_RADPS
            + length_m / (speed * ESTIMATED_SPEED_SHARE).max(1e-3)
            + angle_diff(d.goal.theta, end.theta + flip).abs() / ESTIMATED_TURN_RADPS
    };
    let pi = std::f64::consts::PI;
    let forward = time(
        d.pose.theta,
        config.max_speed_mps.min(d.limits.max_forward_speed_mps),
        0.0,
    );
    let reverse = time(
        d.pose.theta + pi,
        config.max_speed_mps.min(d.limits.max_reverse_speed_mps),
        pi,
    );
    if reverse < forward {
        Direction::Reverse
    } else {
        Direction::Forward
    }
}

/// The phase of this tick, from the last one and where the chair is.
fn next_phase<W: CollisionWorld>(
    leg: &Leg,
    d: &Drive<'_, W>,
    c: &AutonomyConfig,
    distance_m: f64,
    heading_error: f64,
) -> Phase {
    let arrival = &d.arrival;
    let settled = arrival.settled_m();
    match leg.phase {
        Phase::Arrived => {
            if distance_m > 2.0 * arrival.position_m.max(c.docking_contact_m)
                || (heading_error.abs() > 2.0 * arrival.heading_rad && !arrival.viewpoint)
            {
                Phase::Approach
            } else {
                Phase::Arrived
            }
        }
        Phase::Align => {
            if distance_m > 2.0 * arrival.position_m && !leg.docking {
                Phase::Approach
            } else if arrival.aligned(heading_error, d.velocity.w_radps) {
                Phase::Arrived
            } else {
                Phase::Align
            }
        }
        Phase::Follow | Phase::Approach | Phase::Stage | Phase::Dock => {
            let staying_on_line = leg.phase == Phase::Dock
                && along_approach(d, leg).0 > 0.0
                && lateral_offset(d, leg) < 2.0 * DOCK_LATERAL_M;
            let staying_close =
                leg.phase == Phase::Approach && distance_m < 1.5 * c.final_approach_m;
            let near_staging =
                leg.staging.is_some() && distance_m < c.docking_distance_m + STAGE_RADIUS_M;
            if distance_m <= settled {
                Phase::Align
            } else if leg.docking && (on_docking_line(d, leg, c) || staying_on_line) {
                Phase::Dock
            } else if leg.phase == Phase::Stage || near_staging {
                Phase::Stage
            } else if !leg.docking && (distance_m < c.final_approach_m || staying_close) {
                Phase::Approach
            } else {
                Phase::Follow
            }
        }
    }
}

/// Whether turning in place by `turn` toward a viewpoint's heading would take the chair into
/// less room than it has, where it has little ([`VIEWPOINT_TURN_CLEARANCE_M`]): the footprint
/// turned on by [`VIEWPOINT_TURN_LOOKAHEAD_RAD`] nearer the costmap's obstacles than it is
/// now and than that. A chair turned across a passage little wider than itself to face a
/// viewpoint's way is wedged there, with no room to turn on toward the next; the detector
/// looks from where it stands instead.
fn turn_wedges<W: CollisionWorld>(d: &Drive<'_, W>, turn: Twist) -> bool {
    let clearance =
        |pose: &Pose| footprint_clearance_m(d.costmap, d.emergency.footprint(), pose, d.inflation);
    let mut turned = d.pose;
    turned.theta += turn.w_radps.signum() * VIEWPOINT_TURN_LOOKAHEAD_RAD;
    let turned_m = clearance(&turned);
    turned_m < VIEWPOINT_TURN_CLEARANCE_M && turned_m < clearance(&d.pose)
}

/// The pose whose forward is the leading end of the chair.
fn driving_pose(pose: &Pose, direction: Direction) -> Pose {
    match direction {
        Direction::Forward => *pose,
        Direction::Reverse => Pose::new(pose.x, pose.y, pose.theta + std::f64::consts::PI),
    }
}

/// A command of the driving frame in the chair's frame.
fn in_direction(cmd: Twist, direction: Direction) -> Twist {
    match direction {
        Direction::Forward => cmd,
        Direction::Reverse => Twist::new(-cmd.v_mps, cmd.w_radps),
    }
}

/// How far the chair still has to go along the docking line (positive before the goal), and
/// the line's unit direction of travel.
fn along_approach<W: CollisionWorld>(d: &Drive<'_, W>, leg: &Leg) -> (f64, Vector2<f64>) {
    let heading = Vector2::new(d.goal.theta.cos(), d.goal.theta.sin());
    let travel = match leg.direction {
        Direction::Forward => heading,
        Direction::Reverse => -heading,
    };
    let to_goal: Vector2<f64> = d.goal.position() - d.pose.position();
    (to_goal.dot(&travel), travel)
}

fn lateral_offset<W: CollisionWorld>(d: &Drive<'_, W>, leg: &Leg) -> f64 {
    let (_, travel) = along_approach(d, leg);
    let to_goal: Vector2<f64> = d.goal.position() - d.pose.position();
    (to_goal.x * travel.y - to_goal.y * travel.x).abs()
}

/// Whether the chair is on the docking line: before the goal within `docking_distance_m`, near
/// the line, heading along it.
fn on_docking_line<W: CollisionWorld>(d: &Drive<'_, W>, leg: &Leg, c: &AutonomyConfig) -> bool {
    let (along, _) = along_approach(d, leg);
    let facing = driving_pose(&d.pose, leg.direction).theta;
    along > 0.0
        && along <= c.docking_distance_m
        && lateral_offset(d, leg) <= DOCK_LATERAL_M
        && angle_diff(travel_heading(d, leg), facing).abs() <= DOCK_HEADING_RAD
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::costmap::LayeredCostmap;
    use crate::footprint::Footprint;
    use crate::map::{GridGeometry, OccupancyGrid};
    use std::sync::Arc;

    /// Open floor of `width_m` × 5 m for the costmap and the field toward `goal`; the
    /// obstacles are the world's each test drives in.
    struct Floor {
        config: Config,
        layered: LayeredCostmap,
        field: CostField,
        emergency: EmergencyLayer,
    }

    impl Floor {
        fn new(width_m: f64, goal: Pose) -> Self {
            Self::on(&Self::map(width_m), goal)
        }

        /// `width_m` × 5 m of free floor in cells of 0.05 m.
        fn map(width_m: f64) -> OccupancyGrid {
            OccupancyGrid::filled(
                GridGeometry {
                    width: (width_m / 0.05) as usize,
                    height: 100,
                    resolution_m: 0.05,
                    origin: Pose::new(0.0, 0.0, 0.0),
                },
                0,
            )
        }

        fn on(map: &OccupancyGrid, goal: Pose) -> Self {
            let config = Config::default();
            let layered = LayeredCostmap::new(map, &config.costmap, &config.robot.footprint);
            let field =
                CostField::compute(Arc::new(layered.master().clone()), goal, &config.planner);
            let emergency = EmergencyLayer::new(
                config.emergency,
                config.padded_footprint(),
                config.failsafe.creep_speed_mps,
            );
            Self {
                config,
                layered,
                field,
                emergency,
            }
        }

        /// The padded footprint's farthest point along x at `pose` (its nose, facing +x).
        fn nose_x(&self, pose: &Pose) -> f64 {
            self.emergency
                .footprint()
                .vertices_at(pose)
                .map(|p| p.x)
                .fold(f64::NEG_INFINITY, f64::max)
        }

        /// A fresh autonomy driving in closed loop from `start` at rest, the chair following
        /// each tick's command exactly, for at most `ticks` ticks or until it says it has
        /// arrived: each tick's pose with what was driven from it.
        fn drive_closed_loop(
            &self,
            start: Pose,
            world: &impl CollisionWorld,
            arrival: Arrival,
            ticks: usize,
        ) -> Vec<(Pose, Driven)> {
            let tick_s = self.config.tick_s();
            let mut autonomy = Autonomy::new(self.config.autonomy);
            let (mut pose, mut velocity) = (start, Twist::ZERO);
            let mut driven = Vec::new();
            for k in 0..ticks {
                let now_s = k as f64 * tick_s;
                let tick = self.drive_at(&mut autonomy, now_s, pose, velocity, world, arrival);
                let arrived = tick.arrived;
                velocity = tick.command;
                driven.push((pose, tick));
                if arrived {
                    break;
                }
                pose = crate::kinematics::transition(pose, velocity, tick_s);
            }
            driven
        }

        /// One tick at rest at `pose`, `now_s`, among `world`'s obstacles.
        fn drive(
            &self,
            autonomy: &mut Autonomy,
            now_s: f64,
            pose: Pose,
            world: &impl CollisionWorld,
        ) -> Driven {
            self.drive_to(
                autonomy,
                now_s,
                pose,
                world,
                Arrival::of(&self.config.autonomy),
            )
        }

        /// The first of `ticks` ticks on which a fresh autonomy says it has arrived, the chair
        /// at rest at `pose` on every one whatever was commanded; `None` if on none.
        fn arrives_within(
            &self,
            ticks: usize,
            pose: Pose,
            world: &impl CollisionWorld,
            arrival: Arrival,
        ) -> Option<usize> {
            let mut autonomy = Autonomy::new(self.config.autonomy);
            let tick_s = self.config.tick_s();
            (0..ticks).find(|&k| {
                self.drive_to(&mut autonomy, k as f64 * tick_s, pose, world, arrival)
                    .arrived
            })
        }

        /// [`Floor::drive`] with the goal reached as `arrival` says.
        fn drive_to(
            &self,
            autonomy: &mut Autonomy,
            now_s: f64,
            pose: Pose,
            world: &impl CollisionWorld,
            arrival: Arrival,
        ) -> Driven {
            self.drive_at(autonomy, now_s, pose, Twist::ZERO, world, arrival)
        }

        /// [`Floor::drive_to`] with the chair moving at `velocity`.
        fn drive_at(
            &self,
            autonomy: &mut Autonomy,
            now_s: f64,
            pose: Pose,
            velocity: Twist,
            world: &impl CollisionWorld,
            arrival: Arrival,
        ) -> Driven {
            let arcs = ArcMemo::default();
            autonomy.drive(&Drive {
                now_s,
                tick_s: self.config.tick_s(),
                pose,
                velocity,
                goal: self.field.goal(),
                field: &self.field,
                costmap: self.layered.master(),
                inflation: self.layered.inflation(),
                limits: &self.config.robot.limits,
                world,
                emergency: &self.emergency,
                arcs: &arcs,
                arrival,
            })
        }
    }

    /// Nothing collides.
    struct Open;

    impl CollisionWorld for Open {
        fn is_in_collision(&self, _: &Footprint, _: &Pose) -> bool {
            false
        }
    }

    /// The chair at `at` cannot turn, only go straight on or back (a corridor as narrow as
    /// the chair).
    struct Wedged {
        at: Pose,
    }

    impl CollisionWorld for Wedged {
        fn is_in_collision(&self, _: &Footprint, pose: &Pose) -> bool {
            self.at.point_in_chair(pose.position()).y.abs() > 1e-3
                || angle_diff(pose.theta, self.at.theta).abs() > 1e-3
        }
    }

    /// A search's viewpoint: half a metre's lattice, eight headings, the heading turned to
    /// where the chair can turn (`Explorer::arrival`).
    const VIEWPOINT: Arrival = Arrival {
        position_m: 0.25,
        heading_rad: std::f64::consts::PI / 8.0,
        viewpoint: true,
    };

    /// At a goal's position facing 1 rad away from its heading, where the chair cannot turn:
    /// a viewpoint is reached at once (the chair not moved off it), a goal of the user's never.
    #[test]
    fn a_viewpoint_the_chair_cannot_turn_on_is_reached_a_goal_is_not() {
        let goal = Pose::new(3.0, 2.5, 0.0);
        let floor = Floor::new(7.0, goal);
        let pose = Pose::new(3.03, 2.5, 1.0);
        let world = Wedged { at: pose };
        let mut autonomy = Autonomy::new(floor.config.autonomy);
        let viewpoint = floor.drive_to(&mut autonomy, 0.0, pose, &world, VIEWPOINT);
        assert!(viewpoint.arrived, "{:?}", viewpoint.leg);
        assert!(viewpoint.command.is_zero());
        let goal = Arrival::of(&floor.config.autonomy);
        assert_eq!(floor.arrives_within(250, pose, &world, goal), None);
    }

    /// Whatever autonomy sends, the emergency layer's final check of it (the same tick, the same
    /// world) never brakes in full: a command autonomy has slowed for an obstacle has been
    /// assessed as sent. Swept over a chair coming at a wall the costmap does not know (a
    /// laser's obstacle) at distances, headings and speeds — turning in place included, the
    /// case in which a slowed arc sampled anew came out too short to stop on.
    #[test]
    fn the_final_check_never_brakes_hard_on_what_autonomy_sends() {
        use crate::safety::emergency::tests::WallAtX;
        let floor = Floor::new(7.0, Pose::new(6.5, 2.5, 0.0));
        let world = WallAtX(4.0);
        let tick_s = floor.config.tick_s();
        let (mut sent, mut near, mut braked) = (0, 0, Vec::new());
        for gap_cm in 1..=100 {
            for heading in (-6..=6).map(|k| f64::from(k) * 0.15) {
                for (v, w) in [0.1, 0.15, 0.2, 0.25, 0.3, 0.35]
                    .into_iter()
                    .flat_map(|w| [(0.0, w), (0.0, -w)])
                    .chain([(0.1, 0.1), (0.25, 0.2), (0.25, -0.2)])
                    .chain([0.2, 0.4, 0.6, 0.8].map(|v| (v, 0.0)))
                {
                    let mut pose = Pose::new(0.0, 2.5, heading);
                    pose.x = world.0 - f64::from(gap_cm) / 100.0 - floor.nose_x(&pose);
                    let velocity = Twist::new(v, w);
                    let mut autonomy = Autonomy::new(floor.config.autonomy);
                    let arrival = Arrival::of(&floor.config.autonomy);
                    let command = floor
                        .drive_at(&mut autonomy, 10.0, pose, velocity, &world, arrival)
                        .command;
                    if command.is_zero() {
                        continue;
                    }
                    sent += 1;
                    let check = floor
                        .emergency
                        .check(&world, &pose, velocity, command, tick_s);
                    // the wall on the command's arc within the layer's horizon
                    if check.collision_pose.is_some() {
                        near += 1;
                    }
                    if check.intervention == Intervention::Stop {
                        braked.push((gap_cm, heading, velocity, command));
                    }
                }
            }
        }
        assert!(
            sent > 1_000 && near > 500,
            "{sent} commands sent, {near} toward the wall"
        );
        assert!(
            braked.is_empty(),
            "{} of {sent} braked in full: {:?}",
            braked.len(),
            &braked[..braked.len().min(5)]
        );
    }

    /// Nothing moves the chair but where it stands.
    struct Boxed {
        at: Pose,
    }

    impl CollisionWorld for Boxed {
        fn is_in_collision(&self, _: &Footprint, pose: &Pose) -> bool {
            (pose.position() - self.at.position()).norm() > 1e-3
                || angle_diff(pose.theta, self.at.theta).abs() > 1e-3
        }
    }

    /// 0.4 m short of the goal, within the final approach, facing it, and boxed in: a viewpoint
    /// ends where the chair stands, a goal of the user's waits. Farther off, a viewpoint does
    /// not end either: that is the search's progress timeout's to judge.
    #[test]
    fn a_viewpoint_whose_last_half_metre_is_blocked_ends_short_of_it() {
        let goal = Pose::new(3.0, 2.5, 0.0);
        let floor = Floor::new(7.0, goal);
        let short = Pose::new(2.6, 2.5, 0.0);
        let world = Boxed { at: short };
        let mut autonomy = Autonomy::new(floor.config.autonomy);
        let viewpoint = floor.drive_to(&mut autonomy, 0.0, short, &world, VIEWPOINT);
        assert!(viewpoint.arrived, "{:?}", viewpoint.leg);
        assert!(viewpoint.command.is_zero());
        let goal = Arrival::of(&floor.config.autonomy);
        assert_eq!(floor.arrives_within(250, short, &world, goal), None);
        // 1 m short
        let far = Pose::new(2.0, 2.5, 0.0);
        let world = Boxed { at: far };
        assert_eq!(floor.arrives_within(250, far, &world, VIEWPOINT), None);
    }

    /// 0.45 m short of a viewpoint, facing it, the nose 3 cm from a wall between (a viewpoint
    /// placed where the field says the chair fits, not at this heading), the chair free to
    /// back off: driven in closed loop, it creeps as near as the layer lets it and ends there.
    /// It never backs away (backing off and coming straight back dithered to and fro until
    /// the search gave the viewpoint up), and a goal of the user's is not ended this way.
    #[test]
    fn a_viewpoint_beyond_a_wall_ahead_ends_where_the_chair_gets_nearest() {
        use crate::safety::emergency::tests::WallAtX;
        let goal = Pose::new(3.0, 2.5, std::f64::consts::FRAC_PI_2);
        let floor = Floor::new(7.0, goal);
        let start = Pose::new(2.55, 2.5, 0.0);
        let world = WallAtX(floor.nose_x(&start) + 0.03);
        let driven = floor.drive_closed_loop(start, &world, VIEWPOINT, 500);
        let (pose, last) = driven.last().expect("500 ticks");
        assert!(last.arrived, "the viewpoint ends: {:?}", last.leg);
        let ended_s = (driven.len() - 1) as f64 * floor.config.tick_s();
        assert!(ended_s < 2.0, "ended after {ended_s:.2} s");
        for (k, pair) in driven.windows(2).enumerate() {
            let ((before, tick), (after, _)) = (&pair[0], &pair[1]);
            assert_eq!(tick.leg.phase, Phase::Approach, "{:?}", tick.leg);
            assert!(!world.is_in_collision(floor.emergency.footprint(), after));
            let (was, is) = (goal.distance_to(before), goal.distance_to(after));
            assert!(
                is <= was + 1e-9,
                "backed away at tick {k}: {is:.4} m from the viewpoint, was {was:.4} m"
            );
        }
        // as near as the layer lets it: the nose within 2 cm of the wall
        let gap_m = world.0 - floor.nose_x(pose);
        assert!(gap_m < 0.02, "{gap_m:.3} m from the wall");
        let goal_arrival = Arrival::of(&floor.config.autonomy);
        assert_eq!(floor.arrives_within(250, *pose, &world, goal_arrival), None);
    }

    /// On a viewpoint in a corridor 1.3 m wide (walls the layer does not see: only the
    /// costmap's clearance stops the turn), its heading across the corridor: the chair turns
    /// toward it only while the turn keeps 0.15 m to the walls, and the viewpoint ends there.
    /// Turned on to within the heading's tolerance, a corner would come within 5 cm of a wall:
    /// wedged across a passage, with no room to turn on toward the next pose (willow_garage).
    #[test]
    fn a_viewpoint_across_a_corridor_is_turned_to_only_while_the_turn_leaves_room() {
        let mut map = Floor::map(7.0);
        let g = map.geometry;
        for ix in 0..g.width {
            // cells centred at y = 1.825 and 3.175: a corridor 1.3 m wide between them
            for iy in [36, 63] {
                map.data[g.index(ix, iy)] = 100;
            }
        }
        let goal = Pose::new(3.0, 2.5, std::f64::consts::FRAC_PI_2);
        let floor = Floor::on(&map, goal);
        let clearance = |pose: &Pose| {
            footprint_clearance_m(
                floor.layered.master(),
                floor.emergency.footprint(),
                pose,
                floor.layered.inflation(),
            )
        };
        let start = Pose::new(3.0, 2.5, 0.0);
        assert!(clearance(&start) > 0.3, "{}", clearance(&start));
        let driven = floor.drive_closed_loop(start, &Open, VIEWPOINT, 500);
        let (pose, last) = driven.last().expect("500 ticks");
        assert!(last.arrived, "{:?}", last.leg);
        assert!(
            pose.theta > 0.2 && pose.theta < std::f64::consts::FRAC_PI_2 - VIEWPOINT.heading_rad,
            "turned to {:.3} rad",
            pose.theta
        );
        assert!(
            clearance(pose) >= VIEWPOINT_TURN_CLEARANCE_M - 0.01,
            "{:.3} m from the walls at {:.3} rad",
            clearance(pose),
            pose.theta
        );
    }

    /// Where the chair can turn, a viewpoint is turned to: not reached while the heading is
    /// off by more than its tolerance, nor from farther than its distance.
    #[test]
    fn a_viewpoint_the_chair_can_turn_on_is_turned_to() {
        let goal = Pose::new(3.0, 2.5, 0.0);
        let floor = Floor::new(7.0, goal);
        let tick_s = floor.config.tick_s();
        let mut autonomy = Autonomy::new(floor.config.autonomy);
        let off = Pose::new(3.03, 2.5, 1.0);
        for now_s in [0.0, tick_s] {
            let turned = floor.drive_to(&mut autonomy, now_s, off, &Open, VIEWPOINT);
            assert!(!turned.arrived, "at {now_s} s");
            assert!(turned.command.w_radps < 0.0, "{:?}", turned.command);
        }
        let mut autonomy = Autonomy::new(floor.config.autonomy);
        let far = Pose::new(3.4, 2.5, 0.0);
        let driven = floor.drive_to(&mut autonomy, 0.0, far, &Open, VIEWPOINT);
        assert!(!driven.arrived);
        assert!(!driven.command.is_zero());
        // within its tolerances it is reached (on the tick after the one that finds it
        // settled) where a goal of the user's is not
        let near = Pose::new(3.1, 2.5, 0.15);
        let mut autonomy = Autonomy::new(floor.config.autonomy);
        let _ = floor.drive_to(&mut autonomy, 0.0, near, &Open, VIEWPOINT);
        assert!(
            floor
                .drive_to(&mut autonomy, tick_s, near, &Open, VIEWPOINT)
                .arrived
        );
        let mut autonomy = Autonomy::new(floor.config.autonomy);
        let _ = floor.drive(&mut autonomy, 0.0, near, &Open);
        assert!(!floor.drive(&mut autonomy, tick_s, near, &Open).arrived);
    }

    /// Within a viewpoint's distance, the chair turns onto its heading where a goal with the
    /// same tolerances is approached further; turning in place onto the heading, it has
    /// arrived once the heading is within the viewpoint's tolerance, still turning, where the
    /// goal is turned to until the chair has settled well within its own.
    #[test]
    fn a_viewpoint_is_reached_once_within_its_tolerances_a_goal_is_settled_within_them() {
        let goal = Pose::new(3.0, 2.5, 0.0);
        let floor = Floor::new(7.0, goal);
        let tick_s = floor.config.tick_s();
        let as_goal = Arrival {
            viewpoint: false,
            ..VIEWPOINT
        };
        // 0.9 times the distance short, facing the goal's heading
        let short = Pose::new(3.0 - 0.9 * VIEWPOINT.position_m, 2.5, 0.0);
        let mut autonomy = Autonomy::new(floor.config.autonomy);
        let viewpoint = floor.drive_to(&mut autonomy, 0.0, short, &Open, VIEWPOINT);
        assert_eq!(viewpoint.leg.phase, Phase::Align, "{viewpoint:?}");
        assert!(
            floor
                .drive_to(&mut autonomy, tick_s, short, &Open, VIEWPOINT)
                .arrived
        );
        let mut autonomy = Autonomy::new(floor.config.autonomy);
        let goal = floor.drive_to(&mut autonomy, 0.0, short, &Open, as_goal);
        assert_eq!(goal.leg.phase, Phase::Approach, "{goal:?}");
        assert!(goal.command.v_mps > 0.0, "{goal:?}");

        let turning = Twist::new(0.0, -0.3);
        // at the position, turning onto the heading: 1.2 times the tolerance off, then 0.8
        // times (more than half: off by that, a goal of the user's is not reached)
        let inside = 0.8 * VIEWPOINT.heading_rad;
        let mut autonomy = Autonomy::new(floor.config.autonomy);
        let far_off = Pose::new(3.02, 2.5, 1.2 * VIEWPOINT.heading_rad);
        let first = floor.drive_at(&mut autonomy, 0.0, far_off, turning, &Open, VIEWPOINT);
        assert_eq!(first.leg.phase, Phase::Align, "{first:?}");
        assert!(!first.arrived && first.command.w_radps < 0.0, "{first:?}");
        let pose = Pose::new(3.02, 2.5, inside);
        let reached = floor.drive_at(&mut autonomy, tick_s, pose, turning, &Open, VIEWPOINT);
        assert!(reached.arrived && reached.command.is_zero(), "{reached:?}");
        // the goal turns on
        let mut autonomy = Autonomy::new(floor.config.autonomy);
        let _ = floor.drive_at(&mut autonomy, 0.0, far_off, turning, &Open, as_goal);
        let pose = Pose::new(3.02, 2.5, inside);
        let not_yet = floor.drive_at(&mut autonomy, tick_s, pose, turning, &Open, as_goal);
        assert!(
            !not_yet.arrived && not_yet.command.w_radps < 0.0,
            "{not_yet:?}"
        );
    }

    /// Down a corridor whose walls are `gap_m` from the padded footprint on either side, the
    /// speed regulation slows in proportion to that distance (`slow_near_obstacle_m`) — the
    /// inflated costs read the same within the inscribed radius, so the clearance is measured
    /// there — and never below `min_regulated_speed_mps`.
    #[test]
    fn pursuit_slows_in_proportion_to_the_walls_of_a_corridor() {
        let speed_in_corridor = |gap_m: f64| {
            let mut map = Floor::map(7.0);
            // the chair's padded sides at y = 2.5 ± 0.3; the walls' cells start gap_m beyond
            let (low, high) = (2.2 - gap_m, 2.8 + gap_m);
            for iy in 0..map.geometry.height {
                let y = (iy as f64 + 0.5) * 0.05;
                if y < low || y > high {
                    for ix in 0..map.geometry.width {
                        let i = map.geometry.index(ix, iy);
                        map.data[i] = crate::map::OCCUPANCY_OCCUPIED;
                    }
                }
            }
            let floor = Floor::on(&map, Pose::new(5.0, 2.5, 0.0));
            let mut autonomy = Autonomy::new(floor.config.autonomy);
            let driven = floor.drive(&mut autonomy, 0.0, Pose::new(1.0, 2.5, 0.0), &Open);
            let Twist { v_mps, w_radps } = driven.command;
            // down the corridor, on an arc too wide for the curvature to slow it
            assert_eq!(driven.leg.phase, Phase::Follow);
            assert!(
                w_radps.abs() * floor.config.autonomy.min_turning_radius_m < v_mps,
                "{driven:?}"
            );
            v_mps
        };
        let c = Config::default().autonomy;
        let half_diagonal = 0.05 * std::f64::consts::FRAC_1_SQRT_2;
        for gap_m in [0.10, 0.15, 0.20] {
            let v = speed_in_corridor(gap_m);
            let at = |clearance_m: f64| {
                (c.max_speed_mps * clearance_m / c.slow_near_obstacle_m)
                    .max(c.min_regulated_speed_mps)
            };
            assert!(
                v <= at(gap_m) + 1e-9 && v >= at(gap_m - half_diagonal) - 1e-9,
                "walls {gap_m} m off: {v} m/s"
            );
        }
    }

    /// A goal facing along a wall, its padded footprint 0.15 m from it (inside the inflation
    /// radius): a goal of the user's is docked at, a viewpoint is not.
    #[test]
    fn a_viewpoint_beside_furniture_is_not_docked_at() {
        let mut map = Floor::map(7.0);
        // the bottom row is a wall, y in [0, 0.05]
        for ix in 0..map.geometry.width {
            let i = map.geometry.index(ix, 0);
            map.data[i] = crate::map::OCCUPANCY_OCCUPIED;
        }
        let goal = Pose::new(3.0, 0.5, 0.0);
        let floor = Floor::on(&map, goal);
        let start = Pose::new(1.0, 2.0, 0.0);
        let leg = |arrival| {
            let mut autonomy = Autonomy::new(floor.config.autonomy);
            floor
                .drive_to(&mut autonomy, 0.0, start, &Open, arrival)
                .leg
        };
        let goal_leg = leg(Arrival::of(&floor.config.autonomy));
        assert!(
            goal_leg.docking && goal_leg.staging.is_some(),
            "{goal_leg:?}"
        );
        let view_leg = leg(VIEWPOINT);
        assert!(
            !view_leg.docking && view_leg.staging.is_none(),
            "{view_leg:?}"
        );
        assert_eq!(view_leg.phase, Phase::Follow);
    }

    /// The commands of `seconds` of ticks driving from `pose` (held there) in `world`.
    fn commands_at(
        floor: &Floor,
        pose: Pose,
        world: &impl CollisionWorld,
        seconds: f64,
    ) -> Vec<(f64, Twist)> {
        let mut autonomy = Autonomy::new(floor.config.autonomy);
        let tick_s = floor.config.tick_s();
        (0..(seconds / tick_s).round() as usize)
            .map(|k| {
                let now_s = k as f64 * tick_s;
                (
                    now_s,
                    floor.drive(&mut autonomy, now_s, pose, world).command,
                )
            })
            .collect()
    }

    /// A chair whose goal lies 11.5 m behind (driven forward: beyond `max_reverse_m`) at the
    /// closed end (right behind it) of an alley where it cannot turn for 1 m ahead (more than the way out's four
    /// manoeuvres reach): once stalled, it drives straight on to where it can turn.
    #[test]
    fn a_stalled_chair_that_cannot_turn_round_drives_on_to_where_it_can() {
        struct Alley;
        impl CollisionWorld for Alley {
            fn is_in_collision(&self, _: &Footprint, pose: &Pose) -> bool {
                !(12.0 - 1e-6..=13.9).contains(&pose.x)
                    || (pose.x < 13.0 && angle_diff(pose.theta, 0.0).abs() > 1e-3)
            }
        }
        let floor = Floor::new(14.0, Pose::new(0.5, 2.5, std::f64::consts::PI));
        let commands = commands_at(&floor, Pose::new(12.0, 2.5, 0.0), &Alley, 11.0);
        let moving: Vec<_> = commands.iter().filter(|(_, c)| !c.is_zero()).collect();
        let first = moving.first().expect("the chair drives on");
        assert!(
            (STALL_S..STALL_S + 0.1).contains(&first.0),
            "moved at {} s: {:?}",
            first.0,
            first.1
        );
        // 1.02 m (the first sample past 13.0) in six manoeuvres of a second, straight on, on
        // every tick of them (the chair held where it stalled, for the test)
        let straight = Twist::new(1.02 / 6.0, 0.0);
        let way_out: Vec<_> = commands
            .iter()
            .filter(|(t, _)| (first.0..first.0 + 6.0 - 1e-6).contains(t))
            .collect();
        assert_eq!(way_out.len(), 300);
        for (t, c) in way_out {
            assert!(
                (c.v_mps - straight.v_mps).abs() < 1e-9 && c.w_radps == 0.0,
                "{c:?} at {t} s"
            );
        }
    }

    /// A way out may end where pursuit turns in place, the turn being clear there: beyond the
    /// end of [`OneWayOut`]'s arc, to its left, the floor is open, and the goal lies behind.
    #[test]
    fn a_way_out_may_end_where_pursuit_turns_round() {
        struct OpenLeftOfTheArc(OneWayOut);
        impl CollisionWorld for OpenLeftOfTheArc {
            fn is_in_collision(&self, footprint: &Footprint, pose: &Pose) -> bool {
                pose.y <= self.0.end.y - 1e-3 && self.0.is_in_collision(footprint, pose)
            }
        }
        let floor = Floor::new(14.0, Pose::new(0.5, 4.0, std::f64::consts::PI));
        let pose = Pose::new(12.0, 2.0, 0.0);
        let world = OpenLeftOfTheArc(OneWayOut::new(pose));
        let commands = commands_at(&floor, pose, &world, 4.0);
        let first = commands
            .iter()
            .find(|(_, c)| !c.is_zero())
            .expect("the chair is given a way out");
        assert!(
            (STALL_S..STALL_S + 0.1).contains(&first.0),
            "moved at {} s",
            first.0
        );
        assert_eq!(first.1, OneWayOut::ARC);
    }

    /// Everything collides but the forward-left arc of the way out's (radius 0.4 m) and,
    /// beyond where it ends, open floor: no command of the fallbacks moves the chair.
    struct OneWayOut {
        start: Pose,
        end: Pose,
    }

    impl OneWayOut {
        const ARC: Twist = Twist::new(WAY_OUT_MPS, WAY_OUT_RADPS);

        fn new(start: Pose) -> Self {
            let end = crate::kinematics::transition(start, Self::ARC, recovery::STEP_S);
            Self { start, end }
        }
    }

    impl CollisionWorld for OneWayOut {
        fn is_in_collision(&self, _: &Footprint, pose: &Pose) -> bool {
            if pose.x > self.end.x - 1e-3 {
                return false;
            }
            // on the arc, heading along it: its centre is 0.4 m to the left of the start
            let radius = WAY_OUT_MPS / WAY_OUT_RADPS;
            let centre = self
                .start
                .point_in_world(nalgebra::Point2::new(0.0, radius));
            let turned = angle_diff(pose.theta, self.start.theta);
            let heading = self.start.theta + turned;
            let on_arc = centre + radius * Vector2::new(heading.sin(), -heading.cos());
            !((-1e-9..=WAY_OUT_RADPS * recovery::STEP_S + 1e-9).contains(&turned)
                && (pose.position() - on_arc).norm() < 2e-3)
        }
    }

    /// A chair that no fallback moves waits [`STALL_S`], then takes the way out the search
    /// finds, and goes on with it while pursuit's own arc is still blocked.
    #[test]
    fn a_stalled_chair_takes_the_way_out_after_the_stall_time() {
        let floor = Floor::new(7.0, Pose::new(6.0, 3.0, 0.0));
        let pose = Pose::new(2.0, 2.0, 0.0);
        let world = OneWayOut::new(pose);
        let commands = commands_at(&floor, pose, &world, 3.4);
        let first = commands
            .iter()
            .find(|(_, c)| !c.is_zero())
            .expect("the chair is given a way out");
        assert!(
            (STALL_S..STALL_S + 2.0 * floor.config.tick_s()).contains(&first.0),
            "moved at {} s",
            first.0
        );
        // the arc of the way out, and the same arc on every tick after
        for (t, c) in commands.iter().filter(|(t, _)| *t >= first.0) {
            assert!(
                (c.w_radps / c.v_mps - WAY_OUT_RADPS / WAY_OUT_MPS).abs() < 1e-9,
                "{c:?} at {t} s"
            );
        }
    }

    /// A chair wedged where it can neither turn nor back (a table leg at a front corner, a
    /// wall behind), its goal ahead to the left: pursuit's arc is blocked from every pose
    /// within reach, so there is no way out, but straight on is open for 0.5 m and nearer
    /// along the field. Once stalled, it drives straight on rather than standing still.
    #[test]
    fn a_wedged_chair_with_no_way_out_moves_nearer_along_its_field() {
        struct Wedge;
        impl CollisionWorld for Wedge {
            fn is_in_collision(&self, _: &Footprint, pose: &Pose) -> bool {
                !(2.0 - 1e-6..=2.5).contains(&pose.x) || angle_diff(pose.theta, 0.0).abs() > 1e-3
            }
        }
        let floor = Floor::new(7.0, Pose::new(5.0, 4.0, 0.0));
        let start = Pose::new(2.0, 2.0, 0.0);
        let commands = commands_at(&floor, start, &Wedge, 6.0);
        let first = commands
            .iter()
            .find(|(_, c)| !c.is_zero())
            .expect("the chair moves");
        assert!(
            (STALL_S..STALL_S + 0.1).contains(&first.0),
            "moved at {} s: {:?}",
            first.0,
            first.1
        );
        // straight on at the way out's speed, on every tick from then on (the chair held where
        // it stalled, for the test: its two manoeuvres, then the last command the layer passes)
        let straight = Twist::new(WAY_OUT_MPS, 0.0);
        for (t, c) in commands.iter().filter(|(t, _)| *t >= first.0) {
            assert_eq!(*c, straight, "at {t} s");
        }
        let nearer = |x: f64| floor.field.value_at(Pose::new(x, 2.0, 0.0).position());
        assert!(nearer(2.4) < nearer(2.0) - STALL_PROGRESS_M);
    }

    /// A chair that drove a quarter turn of radius 1 m into a groove just its size, which
    /// ends there, its goal behind it to the left: pursuit would turn round, and nothing the way
    /// out's manoeuvres, room to turn or downhill try leaves the groove (none of them is an arc
    /// of 1 m). Once stalled, it backs out the way it came, to the floor it came from.
    #[test]
    fn a_stalled_chair_backs_out_of_a_groove_the_way_it_came() {
        use std::f64::consts::FRAC_PI_2;
        // the groove: centred on (1, 1.5), from (1, 0.5) heading 0 to (2, 1.5) heading π/2
        let centre = Point2::new(1.0, 1.5);
        let on_groove = |phi: f64| Pose::new(1.0 + phi.sin(), 1.5 - phi.cos(), phi);
        struct Groove(Point2<f64>);
        impl CollisionWorld for Groove {
            fn is_in_collision(&self, _: &Footprint, pose: &Pose) -> bool {
                let out = pose.position() - self.0;
                let phi = out.x.atan2(-out.y);
                pose.x >= 1.0
                    && ((out.norm() - 1.0).abs() > 0.01
                        || angle_diff(pose.theta, phi).abs() > 0.02
                        || phi > FRAC_PI_2 + 1e-6)
            }
        }
        let floor = Floor::new(7.0, Pose::new(0.3, 4.0, FRAC_PI_2));
        let tick_s = floor.config.tick_s();
        let drive_out = |trail: bool| {
            let mut autonomy = Autonomy::new(floor.config.autonomy);
            if trail {
                // along the floor to the groove, and round it
                for k in 0..50 {
                    autonomy.record(Pose::new(0.5 + k as f64 * 0.01, 0.5, 0.0));
                }
                for k in 0..=157 {
                    autonomy.record(on_groove(k as f64 * 0.01));
                }
            }
            let (mut pose, mut velocity) = (on_groove(FRAC_PI_2), Twist::ZERO);
            for k in 0..(30.0 / tick_s).round() as usize {
                let now_s = k as f64 * tick_s;
                autonomy.record(pose);
                let arrival = Arrival::of(&floor.config.autonomy);
                let driven = floor.drive_at(
                    &mut autonomy,
                    now_s,
                    pose,
                    velocity,
                    &Groove(centre),
                    arrival,
                );
                velocity = driven.command;
                pose = crate::kinematics::transition(pose, velocity, tick_s);
                assert!(
                    !Groove(centre).is_in_collision(&floor.emergency.footprint().clone(), &pose),
                    "{pose:?}"
                );
                if pose.x < 1.0 - 0.05 {
                    return Some(now_s);
                }
            }
            None
        };
        // a quarter turn of 1 m (1.57 m) at the way out's speed: the stall, and 8 s or more
        let out_s = drive_out(true).expect("out of the groove");
        assert!(
            (STALL_S + 8.0..STALL_S + 15.0).contains(&out_s),
            "out at {out_s} s"
        );
        assert_eq!(
            drive_out(false),
            None,
            "without the trail the chair stays in"
        );
    }

    #[test]
    fn a_way_out_moves_on_where_its_manoeuvre_ends_before_its_time() {
        let (on, turn) = (Twist::new(0.2, 0.0), Twist::new(0.0, 0.5));
        let mut way_out = WayOut::new(vec![on, turn], Pose::new(0.0, 0.0, 0.0), 0.0);
        let spacing = (0.03, 0.035);
        assert_eq!(way_out.command_at(0.5), Some(on));
        // 5 cm short of where the first ends: not there yet; 2 cm short: there
        assert!(!way_out.move_on_if_at_end(&Pose::new(0.15, 0.0, 0.0), spacing, 0.5));
        assert_eq!(way_out.command_at(0.6), Some(on));
        assert!(way_out.move_on_if_at_end(&Pose::new(0.18, 0.0, 0.01), spacing, 0.6));
        // the second, for a whole step from then
        assert_eq!(way_out.command_at(0.6), Some(turn));
        assert_eq!(way_out.command_at(1.59), Some(turn));
        // it ends at (0.2, 0) turned by 0.5 rad: not 0.1 rad short of that, but 0.02
        assert!(!way_out.move_on_if_at_end(&Pose::new(0.2, 0.0, 0.4), spacing, 1.59));
        assert!(way_out.move_on_if_at_end(&Pose::new(0.2, 0.0, 0.48), spacing, 1.59));
        assert_eq!(way_out.command_at(1.59), None, "the last is done");
    }

    /// A way out the emergency layer stops short (here: a wall come up ahead of it) after half a
    /// manoeuvre on it is looked for again from where the chair is, at once, rather than after
    /// another stall: in a corridor where the chair cannot turn for 1 m either way, its goal to
    /// the left, the way out goes straight on to where it can turn; when the wall comes,
    /// straight back.
    #[test]
    fn a_way_out_stopped_short_is_looked_for_again_at_once() {
        use std::cell::Cell;
        struct Corridor {
            wall_ahead: Cell<bool>,
        }
        impl CollisionWorld for Corridor {
            fn is_in_collision(&self, _: &Footprint, pose: &Pose) -> bool {
                let along = pose.x - 3.5;
                (self.wall_ahead.get() && along > 0.02)
                    || along.abs() > 3.0
                    || (along.abs() < 1.0 && angle_diff(pose.theta, 0.0).abs() > 1e-3)
            }
        }
        let corridor = Corridor {
            wall_ahead: Cell::new(false),
        };
        let floor = Floor::new(7.0, Pose::new(3.5, 4.5, std::f64::consts::FRAC_PI_2));
        let start = Pose::new(3.5, 2.5, 0.0);
        let tick_s = floor.config.tick_s();
        // the commands with the wall up from `wall_s` on
        let commands = |wall_s: f64| -> Vec<(f64, Twist)> {
            let mut autonomy = Autonomy::new(floor.config.autonomy);
            (0..(5.0 / tick_s).round() as usize)
                .map(|k| {
                    let now_s = k as f64 * tick_s;
                    corridor.wall_ahead.set(now_s >= wall_s);
                    let command = floor.drive(&mut autonomy, now_s, start, &corridor).command;
                    (now_s, command)
                })
                .collect()
        };
        // 1.02 m (the first sample past 1 m) in six manoeuvres of a second, on and then back
        let speed = 1.02 / 6.0;
        let is = |c: Twist, v: f64| (c.v_mps - v).abs() < 1e-9 && c.w_radps == 0.0;
        let after = |commands: &[(f64, Twist)], wall_s: f64| {
            *commands
                .iter()
                .find(|(t, _)| *t >= wall_s)
                .expect("a tick after the wall")
        };
        let late = commands(4.0);
        let on: Vec<_> = late
            .iter()
            .filter(|(t, _)| (STALL_S + 0.1..4.0 - 1e-6).contains(t))
            .collect();
        assert!(on.iter().all(|(_, c)| is(*c, speed)), "{on:?}");
        let (t, back) = after(&late, 4.0);
        assert!(is(back, -speed), "at {t} s: {back:?}");
        // stopped 0.2 s after it started: no search again until the next stall (the creeping
        // fallback meanwhile), so that a way out stopped at once is not searched every tick
        let early = commands(STALL_S + 0.2);
        let (t, creep) = after(&early, STALL_S + 0.2);
        assert!(is(creep, -CREEP_MPS), "at {t} s: {creep:?}");
    }
}
