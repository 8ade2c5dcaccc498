//! The emergency layer (SPEC §9; thesis §6.4.8, §7.1): forward-simulate the commanded arc,
//! find the first pose in collision, and brake so the chair can always stop before it.
//!
//! It runs after the mode supervisor on every tick, in every mode. It only ever scales the
//! incoming command down along its own arc (or replaces it by zero), so it can never make a
//! command more dangerous. It knows nothing about where obstacles come from: it asks a
//! [`CollisionWorld`].

use serde::{Deserialize, Serialize};

use crate::config::EmergencyConfig;
use crate::footprint::Footprint;
use crate::geometry::{Pose, Twist};
use crate::kinematics::{ArcSampling, transition};
use crate::safety::collision::CollisionWorld;

/// How strongly a safety rule changed the command.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Intervention {
    /// the command passed unchanged
    #[default]
    None,
    /// the command was scaled down
    Slow,
    /// the command was replaced by zero (full brake)
    Stop,
}

/// Why a safety rule intervened (a closed vocabulary, STYLE 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InterventionReason {
    /// an obstacle on the commanded arc, far enough to slow down gently
    ObstacleAhead,
    /// an obstacle on the commanded arc inside the braking distance
    CannotStopInTime,
    /// the padded footprint already touches an obstacle and the command does not move it clear
    InContact,
    /// the newest laser scan is older than `failsafe.laser_creep_after_s`: creep speed only
    LaserStale,
    /// the newest laser scan is older than `failsafe.laser_stop_after_s`, or there is none
    LaserLost,
    /// a command component was not finite or exceeded the speed limits
    InvalidCommand,
}

impl InterventionReason {
    /// The reason in plain words, for people.
    pub fn describe(&self) -> &'static str {
        match self {
            Self::ObstacleAhead => "obstacle ahead: slowing so the chair can stop in time",
            Self::CannotStopInTime => "obstacle too close to stop gently: full brake",
            Self::InContact => "an obstacle is touching the safety margin: only moves away from it",
            Self::LaserStale => "laser data is late: creeping at reduced speed",
            Self::LaserLost => "no recent laser data: stopped",
            Self::InvalidCommand => "an invalid command was replaced",
        }
    }
}

/// What the emergency layer decided on one tick, with what it simulated (SPEC §9 step 4).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EmergencyDecision {
    /// the command that leaves the layer
    pub command: Twist,
    pub intervention: Intervention,
    pub reason: Option<InterventionReason>,
    /// the forward-simulated poses of the incoming command, decimated for display
    pub simulated: Vec<Pose>,
    /// the last pose before the first collision
    pub safe_pose: Option<Pose>,
    /// the first pose in collision
    pub collision_pose: Option<Pose>,
    /// where the incoming command would take the chair in 1 s
    pub pose_after_1s: Option<Pose>,
}

/// What the layer does to one command: the command it sends and why it changed it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    pub command: Twist,
    pub intervention: Intervention,
    pub reason: Option<InterventionReason>,
}

impl Outcome {
    /// The command passes unchanged.
    pub fn passed(command: Twist) -> Self {
        Self {
            command,
            intervention: Intervention::None,
            reason: None,
        }
    }

    /// Whether the command passes unchanged.
    pub fn is_clear(&self) -> bool {
        self.intervention == Intervention::None
    }
}

/// The arc of one command as simulated.
#[derive(Debug, Clone, Copy)]
struct SimulatedArc {
    sampling: ArcSampling,
    check: ArcCheck,
}

/// The times along an arc, s, of its last clear point and its first colliding one: a sample
/// step apart as the walk finds them, within `1 / 2^BOUNDARY_BISECTIONS` of a step once
/// refined ([`EmergencyLayer::refine`]).
#[derive(Debug, Clone, Copy)]
struct Boundary {
    safe_s: f64,
    hit_s: f64,
}

impl Boundary {
    /// Between the sample before `first_hit` and `first_hit`.
    fn at_sample(sampling: ArcSampling, first_hit: usize) -> Self {
        Self {
            safe_s: sampling.dt_s * (first_hit - 1) as f64,
            hit_s: sampling.dt_s * first_hit as f64,
        }
    }
}

/// How many times the step before an arc's first colliding sample is halved to place the
/// safe pose: to an eighth of a step (4 mm, 0.25°). The sample before the hit, up to a whole
/// step short of it, was the safe pose before: on successive ticks the same obstacle came out
/// up to a step nearer or farther as the samples moved with the chair, and a command slowed
/// for a safe pose one step away could find it gone on the next tick — a full brake.
const BOUNDARY_BISECTIONS: u32 = 3;

/// Publish about one simulated pose per this many metres (or radians), not all of them.
const DISPLAY_SPACING: f64 = 0.15;
/// After a laser points margin too small to pay, the plain points test runs for this many
/// samples, doubling each time up to [`PLAIN_MOST`] (see [`EmergencyLayer::check_arc`]).
const PLAIN_FIRST: usize = 4;
const PLAIN_MOST: usize = 64;
/// A command component smaller than this is treated as zero.
const EPSILON: f64 = 1e-9;
/// When the padded footprint starts in collision, a command counts as moving clear if the
/// footprint is clear within this much travel (or this many radians of turn).
const ESCAPE_WITHIN: f64 = 0.15;

/// The emergency layer: its parameters and the padded footprint it checks.
#[derive(Debug, Clone)]
pub struct EmergencyLayer {
    config: EmergencyConfig,
    padded: Footprint,
    /// the speed a command that moves clear of a contact is limited to, m/s
    escape_speed_mps: f64,
}

/// The arcs the layer simulated against one world, by start pose, velocity and command, so
/// that asking again for the same command does not simulate it again: the controller's tick
/// assesses the candidates of assistance (or autonomous driving) and then checks the one it
/// sends, which is usually one of them. A simulation is a pure function of the layer, the
/// world, the pose, the velocity and the command, so a remembered arc is exactly the one a new
/// simulation would give — **as long as the world is the same**: a memo is for one world
/// (one tick's costmap and laser points) and one layer; make a new one when either changes.
#[derive(Debug, Default)]
pub struct ArcMemo {
    arcs: std::cell::RefCell<Vec<(ArcKey, Option<SimulatedArc>)>>,
}

/// A simulation's arguments, bit for bit.
type ArcKey = [u64; 7];

impl ArcMemo {
    /// How many arcs are remembered.
    pub fn len(&self) -> usize {
        self.arcs.borrow().len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

fn arc_key(pose: &Pose, velocity: Twist, incoming: Twist) -> ArcKey {
    [
        pose.x.to_bits(),
        pose.y.to_bits(),
        pose.theta.to_bits(),
        velocity.v_mps.to_bits(),
        velocity.w_radps.to_bits(),
        incoming.v_mps.to_bits(),
        incoming.w_radps.to_bits(),
    ]
}

/// How an arc is walked: with the world's margins ([`EmergencyLayer::check_arc`]), or, in
/// tests, as it was before ([`EmergencyLayer::check_arc_reference`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Walk {
    Margins,
    #[cfg(test)]
    Reference,
}

/// What the simulation of the commanded arc found.
#[derive(Debug, Clone, Copy)]
enum ArcCheck {
    /// no collision within the horizon (after coming clear, if it started in contact)
    Clear { escaping: bool },
    /// sample `first_hit` (1-based: sample 0 is the start pose) is the first in collision;
    /// `boundary`, where within the step before it the arc meets the obstacle
    Hit {
        first_hit: usize,
        boundary: Boundary,
        escaping: bool,
    },
    /// the padded footprint starts in collision and this arc does not bring it clear
    Stuck,
}

impl EmergencyLayer {
    /// `padded` is the footprint already grown by the configured padding.
    pub fn new(config: EmergencyConfig, padded: Footprint, escape_speed_mps: f64) -> Self {
        Self {
            config,
            padded,
            escape_speed_mps,
        }
    }

    pub fn config(&self) -> &EmergencyConfig {
        &self.config
    }

    /// The padded footprint the layer checks.
    pub fn footprint(&self) -> &Footprint {
        &self.padded
    }

    /// Decides the command for one tick, with what it simulated (for display).
    ///
    /// `velocity` is the chair's current velocity `(v0, ω0)`, `incoming` the command `(v_c, ω_c)`
    /// and `tick_s` the control period `τ`.
    pub fn check(
        &self,
        world: &impl CollisionWorld,
        pose: &Pose,
        velocity: Twist,
        incoming: Twist,
        tick_s: f64,
    ) -> EmergencyDecision {
        let arc = self.simulate(world, pose, velocity, incoming);
        self.decision(arc, pose, velocity, incoming, tick_s)
    }

    /// [`EmergencyLayer::check`], taking the arc from `memo` when it was simulated there
    /// already (and remembering it there otherwise). `memo` must hold only arcs simulated
    /// against `world` (see [`ArcMemo`]); the decision is then the same as `check`'s.
    pub fn check_with(
        &self,
        world: &impl CollisionWorld,
        pose: &Pose,
        velocity: Twist,
        incoming: Twist,
        tick_s: f64,
        memo: &ArcMemo,
    ) -> EmergencyDecision {
        let arc = self.simulate_remembered(world, pose, velocity, incoming, memo);
        self.decision(arc, pose, velocity, incoming, tick_s)
    }

    /// The decision of [`EmergencyLayer::check`] from the simulated arc.
    fn decision(
        &self,
        arc: Option<SimulatedArc>,
        pose: &Pose,
        velocity: Twist,
        incoming: Twist,
        tick_s: f64,
    ) -> EmergencyDecision {
        let pose_after_1s = Some(transition(*pose, incoming, 1.0));
        let Some(arc) = arc else {
            return EmergencyDecision {
                command: incoming,
                pose_after_1s,
                ..EmergencyDecision::default()
            };
        };
        let outcome = self.outcome_of(&arc, velocity, incoming, tick_s);
        let sample = |i: usize| transition(*pose, incoming, arc.sampling.dt_s * i as f64);
        let display_every = {
            let (vc, wc) = (incoming.v_mps.abs(), incoming.w_radps.abs());
            let per_sample = (vc.max(wc) * arc.sampling.dt_s).max(EPSILON);
            ((DISPLAY_SPACING / per_sample).floor() as usize).max(1)
        };
        let last_shown = match arc.check {
            ArcCheck::Clear { .. } => arc.sampling.steps,
            ArcCheck::Hit { first_hit, .. } => first_hit,
            ArcCheck::Stuck => 0,
        };
        let (safe_pose, collision_pose) = match arc.check {
            ArcCheck::Clear { .. } => (None, None),
            ArcCheck::Stuck => (None, Some(*pose)),
            ArcCheck::Hit { boundary: b, .. } => (
                Some(transition(*pose, incoming, b.safe_s)),
                Some(transition(*pose, incoming, b.hit_s)),
            ),
        };
        EmergencyDecision {
            command: outcome.command,
            intervention: outcome.intervention,
            reason: outcome.reason,
            simulated: (0..last_shown)
                .step_by(display_every)
                .chain(std::iter::once(last_shown))
                .map(sample)
                .collect(),
            safe_pose,
            collision_pose,
            pose_after_1s,
        }
    }

    /// What [`EmergencyLayer::check`] would send for `incoming`, without what it simulated:
    /// cheap enough to ask for several candidate commands on one tick (assistance and
    /// autonomous driving ask it so that the command they choose is one this layer passes).
    pub fn assess(
        &self,
        world: &impl CollisionWorld,
        pose: &Pose,
        velocity: Twist,
        incoming: Twist,
        tick_s: f64,
    ) -> Outcome {
        match self.simulate(world, pose, velocity, incoming) {
            Some(arc) => self.outcome_of(&arc, velocity, incoming, tick_s),
            None => Outcome::passed(incoming),
        }
    }

    /// [`EmergencyLayer::assess`], remembering the arc in `memo` (or taking it from there) for
    /// a later [`EmergencyLayer::check_with`] of the same command against the same `world`.
    pub fn assess_with(
        &self,
        world: &impl CollisionWorld,
        pose: &Pose,
        velocity: Twist,
        incoming: Twist,
        tick_s: f64,
        memo: &ArcMemo,
    ) -> Outcome {
        match self.simulate_remembered(world, pose, velocity, incoming, memo) {
            Some(arc) => self.outcome_of(&arc, velocity, incoming, tick_s),
            None => Outcome::passed(incoming),
        }
    }

    /// [`EmergencyLayer::simulate`] through `memo`.
    fn simulate_remembered(
        &self,
        world: &impl CollisionWorld,
        pose: &Pose,
        velocity: Twist,
        incoming: Twist,
        memo: &ArcMemo,
    ) -> Option<SimulatedArc> {
        let key = arc_key(pose, velocity, incoming);
        if let Some((_, arc)) = memo.arcs.borrow().iter().find(|(k, _)| *k == key) {
            return *arc;
        }
        let arc = self.simulate(world, pose, velocity, incoming);
        memo.arcs.borrow_mut().push((key, arc));
        arc
    }

    /// The forward simulation of SPEC §9 steps 1–2; `None` when there is nothing to check (the
    /// layer is off, or the command is zero).
    fn simulate(
        &self,
        world: &impl CollisionWorld,
        pose: &Pose,
        velocity: Twist,
        incoming: Twist,
    ) -> Option<SimulatedArc> {
        self.simulate_walk(world, pose, velocity, incoming, Walk::Margins)
    }

    /// [`EmergencyLayer::simulate`], walking the arc the way `walk` says.
    fn simulate_walk(
        &self,
        world: &impl CollisionWorld,
        pose: &Pose,
        velocity: Twist,
        incoming: Twist,
        walk: Walk,
    ) -> Option<SimulatedArc> {
        if !self.config.enabled || incoming.is_zero() {
            return None;
        }
        let c = &self.config;
        let (v0, w0) = (velocity.v_mps.abs(), velocity.w_radps.abs());
        let (vc, wc) = (incoming.v_mps.abs(), incoming.w_radps.abs());
        // eq. 7.1a, 7.1c
        let t_v = v0.max(vc) / c.brake_decel_mps2;
        let t_w = w0.max(wc) / c.brake_decel_radps2;
        let horizon_s = (2.0 * t_v.max(t_w)).max(c.min_horizon_s);
        let sampling = ArcSampling::new(incoming, horizon_s, c.pose_spacing_m, c.pose_spacing_rad);
        let sample = |i: usize| transition(*pose, incoming, sampling.dt_s * i as f64);
        let mut check = match walk {
            Walk::Margins => self.check_arc(world, pose, sampling, &sample),
            #[cfg(test)]
            Walk::Reference => self.check_arc_reference(world, pose, sampling, &sample),
        };
        if let ArcCheck::Hit { boundary, .. } = &mut check {
            self.refine(world, pose, incoming, walk, boundary);
        }
        Some(SimulatedArc { sampling, check })
    }

    /// The step of `b` (its safe point clear, its hit in collision) halved
    /// [`BOUNDARY_BISECTIONS`] times, keeping the clear half's end as the safe point.
    ///
    /// Each midpoint lies within a sample step (less than a map cell and 2°) of the safe point,
    /// which is clear: so the walk with margins asks the question of a pose near a clear one
    /// ([`CollisionWorld::margin_after_clear`]: the footprint's edges only, on a grid), which
    /// has the same answer as the whole test for a third fewer instructions per refinement,
    /// and the reference walk asks the whole test.
    fn refine(
        &self,
        world: &impl CollisionWorld,
        pose: &Pose,
        incoming: Twist,
        walk: Walk,
        b: &mut Boundary,
    ) {
        let collides = |p: &Pose| match walk {
            Walk::Margins => world.margin_after_clear(&self.padded, p).is_none(),
            #[cfg(test)]
            Walk::Reference => world.is_in_collision(&self.padded, p),
        };
        for _ in 0..BOUNDARY_BISECTIONS {
            let mid_s = 0.5 * (b.safe_s + b.hit_s);
            if collides(&transition(*pose, incoming, mid_s)) {
                b.hit_s = mid_s;
            } else {
                b.safe_s = mid_s;
            }
        }
    }

    /// SPEC §9 step 3: pass, cap on the same arc, or full brake.
    fn outcome_of(
        &self,
        arc: &SimulatedArc,
        velocity: Twist,
        incoming: Twist,
        tick_s: f64,
    ) -> Outcome {
        let c = &self.config;
        let (v0, w0) = (velocity.v_mps.abs(), velocity.w_radps.abs());
        let (vc, wc) = (incoming.v_mps.abs(), incoming.w_radps.abs());
        // eq. 7.1b, 7.1d
        let d_stop = v0 * v0 / (2.0 * c.brake_decel_mps2);
        let theta_stop = w0 * w0 / (2.0 * c.brake_decel_radps2);
        let stop = |reason| Outcome {
            command: Twist::ZERO,
            intervention: Intervention::Stop,
            reason: Some(reason),
        };
        let (boundary, escaping) = match arc.check {
            ArcCheck::Clear { escaping } => {
                return self.limit_escape(Outcome::passed(incoming), escaping);
            }
            ArcCheck::Stuck => return stop(InterventionReason::InContact),
            ArcCheck::Hit {
                boundary, escaping, ..
            } => (boundary, escaping),
        };
        // Arc length and turned angle to the safe pose (the last clear point before the hit).
        let elapsed_s = boundary.safe_s;
        let d_s = vc * elapsed_s;
        let theta_s = wc * elapsed_s;
        let translating = vc > EPSILON;
        let rotating = wc > EPSILON;
        if (translating && d_s <= d_stop) || (rotating && theta_s <= theta_stop) {
            // §7.1.2: the chair cannot stop before the safe pose even at full braking.
            return stop(InterventionReason::CannotStopInTime);
        }

        // Cap each component so the chair can always stop at the safe pose: the thesis'
        // constant deceleration from the current speed (eq. 7.7, 7.8) or the gentle profile
        // `√(2·a_g·d)`, whichever is larger, never above the incoming command. Both
        // components are scaled by the same factor so the chair stays on the same arc.
        // The caps aim a whole sample step short of the safe pose (`d` = the distance to the
        // safe pose less a step). The safe pose is known to within an eighth of a step, and
        // from one tick to the next it moves by up to that as the samples move with the
        // chair: aimed at the safe pose itself, a chair slowing as told found it nearer than
        // its stopping distance on the next tick, and most approaches that ended at rest
        // ended in a full brake at a creep. A step short, the stopping distance of the gentle
        // profile (half of what is left) stays short of it. And a chair that stopped a step
        // from what it stopped at keeps room to turn or back away on the arcs it is offered.
        let aim_s = (boundary.safe_s - arc.sampling.dt_s).max(0.0);
        let cap = |current: f64, remaining: f64, gentle: f64| -> f64 {
            if remaining <= 0.0 {
                return 0.0;
            }
            let thesis = current - current * current / (2.0 * remaining) * tick_s;
            thesis.max((2.0 * gentle * remaining).sqrt())
        };
        let mut factor: f64 = 1.0;
        if translating {
            factor = factor.min(cap(v0, vc * aim_s, c.gentle_decel_mps2) / vc);
        }
        if rotating {
            factor = factor.min(cap(w0, wc * aim_s, c.gentle_decel_radps2) / wc);
        }
        let factor = factor.clamp(0.0, 1.0);
        let outcome = if factor < 1.0 {
            Outcome {
                command: incoming.scaled(factor),
                intervention: Intervention::Slow,
                reason: Some(InterventionReason::ObstacleAhead),
            }
        } else {
            Outcome::passed(incoming)
        };
        self.limit_escape(outcome, escaping)
    }

    /// Walks the arc for the first colliding sample. A padded footprint that already collides
    /// at the start must come clear within [`ESCAPE_WITHIN`] of travel (metres, or radians of
    /// turn, whichever is larger); the collision that counts is then the first one after that.
    fn check_arc(
        &self,
        world: &impl CollisionWorld,
        pose: &Pose,
        sampling: ArcSampling,
        sample: &impl Fn(usize) -> Pose,
    ) -> ArcCheck {
        let collides = |i: usize| world.is_in_collision(&self.padded, &sample(i));
        let escaping = collides(0);
        let first_clear = if escaping {
            let travel = |p: Pose| {
                p.distance_to(pose)
                    .max(crate::geometry::angle_diff(p.theta, pose.theta).abs())
            };
            let clear = (1..=sampling.steps)
                .take_while(|&i| travel(sample(i)) <= ESCAPE_WITHIN)
                .find(|&i| !collides(i));
            match clear {
                Some(i) => i,
                None => return ArcCheck::Stuck,
            }
        } else {
            1
        };
        // Samples are closer than a map cell, so after a clear sample only edges need a look;
        // and within a margin a clear sample reports, the obstacles it covers need none: the
        // map's and the laser points' margins are kept apart, each from the pose that gave it.
        let reach_m = self.padded.circumscribed_radius_m();
        let moved = |a: &Pose, b: &Pose| {
            a.distance_to(b) + reach_m * crate::geometry::angle_diff(b.theta, a.theta).abs()
        };
        let start = sample(first_clear - 1);
        let (mut map_anchor, mut points_anchor) = ((start, 0.0), (start, 0.0));
        // A points margin costs more to find than the plain test of the points; one that does
        // not cover two samples does not pay, so the plain test takes over for a while (4
        // samples, doubling while the margins stay that small, up to 64), and then a margin is
        // tried again. Either way the answer is exact.
        let step_m = moved(&sample(0), &sample(1));
        let (mut plain_left, mut plain_next) = (0usize, PLAIN_FIRST);
        for i in first_clear..=sampling.steps {
            let p = sample(i);
            let within_map = moved(&map_anchor.0, &p) < map_anchor.1;
            let within_points = moved(&points_anchor.0, &p) < points_anchor.1;
            let with_margin = plain_left == 0;
            // the points margin found here, if one was looked for
            let mut found = None;
            let clear = match (within_map, within_points) {
                (true, true) => true,
                (true, false) if with_margin => world
                    .points_margin_within_map_margin(&self.padded, &p)
                    .map(|m| {
                        points_anchor = (p, m);
                        found = Some(m);
                    })
                    .is_some(),
                (true, false) => !world.is_in_collision_within_margin(&self.padded, &p),
                (false, true) => world
                    .map_margin_within_points_margin(&self.padded, &p)
                    .map(|m| map_anchor = (p, m))
                    .is_some(),
                (false, false) if with_margin => world
                    .margins_after_clear(&self.padded, &p)
                    .map(|m| {
                        map_anchor = (p, m.map_m);
                        points_anchor = (p, m.points_m);
                        found = Some(m.points_m);
                    })
                    .is_some(),
                (false, false) => world
                    .margin_after_clear(&self.padded, &p)
                    .map(|m| map_anchor = (p, m))
                    .is_some(),
            };
            if !clear {
                return ArcCheck::Hit {
                    first_hit: i,
                    boundary: Boundary::at_sample(sampling, i),
                    escaping,
                };
            }
            match found {
                Some(m) if m < 2.0 * step_m => {
                    plain_left = plain_next;
                    plain_next = (2 * plain_next).min(PLAIN_MOST);
                }
                Some(_) => plain_next = PLAIN_FIRST,
                None if !within_points => plain_left = plain_left.saturating_sub(1),
                None => {}
            }
        }
        ArcCheck::Clear { escaping }
    }

    /// [`EmergencyLayer::check_arc`] as it was before the laser points had a margin of their
    /// own (one margin, from [`CollisionWorld::margin_after_clear`]): what the property test
    /// holds the faster walk to, decision for decision.
    #[cfg(test)]
    fn check_arc_reference(
        &self,
        world: &impl CollisionWorld,
        pose: &Pose,
        sampling: ArcSampling,
        sample: &impl Fn(usize) -> Pose,
    ) -> ArcCheck {
        let collides = |i: usize| world.is_in_collision(&self.padded, &sample(i));
        let escaping = collides(0);
        let first_clear = if escaping {
            let travel = |p: Pose| {
                p.distance_to(pose)
                    .max(crate::geometry::angle_diff(p.theta, pose.theta).abs())
            };
            let clear = (1..=sampling.steps)
                .take_while(|&i| travel(sample(i)) <= ESCAPE_WITHIN)
                .find(|&i| !collides(i));
            match clear {
                Some(i) => i,
                None => return ArcCheck::Stuck,
            }
        } else {
            1
        };
        let reach_m = self.padded.circumscribed_radius_m();
        let moved = |a: &Pose, b: &Pose| {
            a.distance_to(b) + reach_m * crate::geometry::angle_diff(b.theta, a.theta).abs()
        };
        let mut anchor = (sample(first_clear - 1), 0.0);
        for i in first_clear..=sampling.steps {
            let p = sample(i);
            let collides = if moved(&anchor.0, &p) < anchor.1 {
                world.is_in_collision_within_margin(&self.padded, &p)
            } else {
                match world.margin_after_clear(&self.padded, &p) {
                    Some(margin_m) => {
                        anchor = (p, margin_m);
                        false
                    }
                    None => true,
                }
            };
            if collides {
                return ArcCheck::Hit {
                    first_hit: i,
                    boundary: Boundary::at_sample(sampling, i),
                    escaping,
                };
            }
        }
        ArcCheck::Clear { escaping }
    }

    /// [`EmergencyLayer::check`] by [`EmergencyLayer::check_arc_reference`].
    #[cfg(test)]
    pub(crate) fn check_reference(
        &self,
        world: &impl CollisionWorld,
        pose: &Pose,
        velocity: Twist,
        incoming: Twist,
        tick_s: f64,
    ) -> EmergencyDecision {
        let arc = self.simulate_walk(world, pose, velocity, incoming, Walk::Reference);
        self.decision(arc, pose, velocity, incoming, tick_s)
    }

    /// A command that moves the footprint clear of a contact goes at escape speed at most.
    fn limit_escape(&self, mut outcome: Outcome, escaping: bool) -> Outcome {
        if !escaping {
            return outcome;
        }
        let speed = outcome.command.v_mps.abs();
        if speed > self.escape_speed_mps {
            outcome.command = outcome.command.scaled(self.escape_speed_mps / speed);
            outcome.intervention = Intervention::Slow;
            outcome.reason = Some(InterventionReason::InContact);
        }
        outcome
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::config::Config;
    use nalgebra::Point2;
    use proptest::prelude::*;

    /// Discs as obstacles: exact polygon-versus-disc test.
    struct Discs(Vec<(Point2<f64>, f64)>);

    impl CollisionWorld for Discs {
        fn is_in_collision(&self, footprint: &Footprint, pose: &Pose) -> bool {
            self.0
                .iter()
                .any(|(c, r)| footprint.signed_distance_in_chair(pose.point_in_chair(*c)) < *r)
        }
    }

    /// Everything at `x ≥ wall_x` is solid: exact for a convex polygon by its vertices.
    pub(crate) struct WallAtX(pub(crate) f64);

    impl CollisionWorld for WallAtX {
        fn is_in_collision(&self, footprint: &Footprint, pose: &Pose) -> bool {
            footprint.vertices_at(pose).any(|v| v.x >= self.0)
        }
    }

    fn layer() -> (EmergencyLayer, Config) {
        let config = Config::default();
        (
            EmergencyLayer::new(config.emergency, config.padded_footprint(), 0.1),
            config,
        )
    }

    /// SPEC §9 case 2: at 1.0 m/s with a wall 0.6 m ahead of the footprint's front, gentle
    /// braking cannot avoid it: the first command out is zero.
    #[test]
    fn spec9_case2_fast_toward_close_wall_brakes_fully() {
        let (layer, config) = layer();
        let wall = WallAtX(0.48 + 0.6);
        let d = layer.check(
            &wall,
            &Pose::default(),
            Twist::new(1.0, 0.0),
            Twist::new(1.0, 0.0),
            config.tick_s(),
        );
        assert_eq!(d.command, Twist::ZERO);
        assert_eq!(d.intervention, Intervention::Stop);
        assert_eq!(d.reason, Some(InterventionReason::CannotStopInTime));
        let safe = d.safe_pose.expect("a safe pose");
        // the padded front (0.53) may reach the wall at x = 0.55; the safe pose is within an
        // eighth of a 3 cm sample step before, the collision pose as far after
        assert!(safe.x < 0.55 && safe.x > 0.55 - 0.004, "safe pose {safe:?}");
        let hit = d.collision_pose.expect("collision pose");
        assert!(
            hit.x >= 0.55 && hit.x < 0.55 + 0.004,
            "collision pose {hit:?}"
        );
    }

    #[test]
    fn at_rest_far_from_wall_passes_full_command() {
        let (layer, config) = layer();
        let d = layer.check(
            &WallAtX(3.0),
            &Pose::default(),
            Twist::ZERO,
            Twist::new(1.0, 0.0),
            config.tick_s(),
        );
        // horizon 4 s: the wall is on it, but the gentle profile √(2·0.25·2.44) > 1 m/s
        assert_eq!(d.command, Twist::new(1.0, 0.0));
        assert_eq!(d.intervention, Intervention::None);
        assert!(d.collision_pose.is_some());
    }

    #[test]
    fn slowing_keeps_the_arc() {
        let (layer, config) = layer();
        let incoming = Twist::new(0.6, 0.4);
        let discs = Discs(vec![(Point2::new(1.2, 0.37), 0.1)]);
        let d = layer.check(
            &discs,
            &Pose::default(),
            Twist::new(0.6, 0.4),
            incoming,
            config.tick_s(),
        );
        assert_eq!(d.intervention, Intervention::Slow, "{d:?}");
        let ratio_in = incoming.w_radps / incoming.v_mps;
        let ratio_out = d.command.w_radps / d.command.v_mps;
        assert!((ratio_in - ratio_out).abs() < 1e-12);
        assert!(d.command.v_mps < incoming.v_mps);
    }

    #[test]
    fn disabled_layer_passes_everything() {
        let (_, mut config) = layer();
        config.emergency.enabled = false;
        let layer = EmergencyLayer::new(config.emergency, config.padded_footprint(), 0.1);
        let d = layer.check(
            &WallAtX(0.6),
            &Pose::default(),
            Twist::new(1.0, 0.0),
            Twist::new(1.0, 0.0),
            0.02,
        );
        assert_eq!(d.command, Twist::new(1.0, 0.0));
    }

    /// The padded footprint already overlaps a disc: moving into it is refused, backing away
    /// is allowed at escape speed.
    #[test]
    fn contact_allows_only_moves_away() {
        let (layer, config) = layer();
        // the disc's edge is 3 cm in front of the unpadded front (0.48), inside the padding
        let discs = Discs(vec![(Point2::new(0.51 + 0.2, 0.0), 0.2)]);
        let forward = layer.check(
            &discs,
            &Pose::default(),
            Twist::ZERO,
            Twist::new(0.5, 0.0),
            config.tick_s(),
        );
        assert_eq!(forward.command, Twist::ZERO);
        assert_eq!(forward.reason, Some(InterventionReason::InContact));
        let back = layer.check(
            &discs,
            &Pose::default(),
            Twist::ZERO,
            Twist::new(-0.5, 0.0),
            config.tick_s(),
        );
        assert!(
            back.command.v_mps < 0.0 && back.command.v_mps >= -0.1 - 1e-12,
            "{back:?}"
        );
    }

    /// Ideal chair: velocity follows the command within the acceleration limits.
    fn follow(config: &Config, velocity: Twist, cmd: Twist, dt: f64) -> Twist {
        let l = &config.robot.limits;
        let step = |v: f64, target: f64, a: f64| v + (target - v).clamp(-a * dt, a * dt);
        Twist::new(
            step(velocity.v_mps, cmd.v_mps, l.accel_limit_mps2),
            step(velocity.w_radps, cmd.w_radps, l.angular_accel_limit_radps2),
        )
    }

    /// A chair that starts at rest and does what the layer lets it (within its acceleration
    /// limits), pushed at a wall with a command held — straight, on arcs, turning in place
    /// with a corner toward the wall — is never braked in full, and one pushed straight at it
    /// comes to rest within 5 cm of it: in a world that stands still, the layer's
    /// own caps always leave the chair room to stop gently. (With the safe pose a whole sample
    /// short of the hit and the caps aimed at it, the wall came out up to a sample nearer from
    /// one tick to the next, and most approaches that ended at rest ended in a full brake.)
    #[test]
    fn a_chair_that_follows_the_caps_is_never_braked_in_full() {
        let (layer, config) = layer();
        let dt = config.tick_s();
        let (mut runs, mut full_brakes, mut first) = (0, 0, None);
        for gap_cm in [5, 12, 25, 40, 70, 100] {
            for &(v, w) in &[
                (1.0, 0.0),
                (0.6, 0.0),
                (0.3, 0.0),
                (0.1, 0.0),
                (0.05, 0.0),
                (0.6, 0.3),
                (0.3, -0.4),
                (0.15, 0.2),
                (0.0, 0.8),
                (0.0, 0.4),
                (0.0, 0.15),
                (0.0, 0.06),
            ] {
                for th in [0.0, 0.3, -0.6, 1.2] {
                    // the padded footprint's farthest vertex `gap` from the wall
                    let start = Pose::new(0.0, 0.0, th);
                    let front = |p: &Pose| {
                        layer
                            .footprint()
                            .vertices_at(p)
                            .map(|v| v.x)
                            .fold(f64::MIN, f64::max)
                    };
                    let world = WallAtX(front(&start) + gap_cm as f64 / 100.0);
                    let (mut pose, mut velocity) = (start, Twist::ZERO);
                    let mut braked = false;
                    for k in 0..(8.0 / dt) as usize {
                        let d = layer.check(&world, &pose, velocity, Twist::new(v, w), dt);
                        if d.reason == Some(InterventionReason::CannotStopInTime) && !braked {
                            braked = true;
                            full_brakes += 1;
                            first.get_or_insert(format!(
                                "gap {gap_cm} cm, ({v}, {w}) at {th} rad: tick {k}, {velocity:?}"
                            ));
                        }
                        velocity = follow(&config, velocity, d.command, dt);
                        pose = transition(pose, velocity, dt);
                        assert!(!world.is_in_collision(layer.footprint(), &pose), "{pose:?}");
                    }
                    runs += 1;
                    // straight on, with time to get there at the command's speed
                    if w == 0.0 && v * 6.0 * th.cos() > gap_cm as f64 / 100.0 {
                        let left = world.0 - front(&pose);
                        assert!(
                            velocity.is_zero() && left < 0.05,
                            "gap {gap_cm} cm at {v} m/s, {th} rad: {velocity:?}, {left} m left"
                        );
                    }
                }
            }
        }
        assert_eq!(
            full_brakes, 0,
            "{full_brakes} of {runs} runs braked in full, first: {first:?}"
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// STYLE 11: closed loop over random worlds, start poses and held joystick commands,
        /// the unpadded footprint never touches an obstacle.
        #[test]
        fn closed_loop_never_collides(
            discs in proptest::collection::vec((-4.0..4.0f64, -4.0..4.0f64, 0.05..0.6f64), 1..8),
            th in -3.2..3.2f64,
            v in -0.5..1.0f64, w in -0.8..0.8f64,
        ) {
            let (layer, config) = layer();
            let world = Discs(discs.iter().map(|&(x, y, r)| (Point2::new(x, y), r)).collect());
            let mut pose = Pose::new(0.0, 0.0, th);
            prop_assume!(!world.is_in_collision(layer.footprint(), &pose));
            let footprint = config.robot.footprint.clone();
            let dt = config.tick_s();
            let mut velocity = Twist::ZERO;
            for _ in 0..(6.0 / dt) as usize {
                let d = layer.check(&world, &pose, velocity, Twist::new(v, w), dt);
                velocity = follow(&config, velocity, d.command, dt);
                pose = transition(pose, velocity, dt);
                prop_assert!(!world.is_in_collision(&footprint, &pose), "contact at {pose:?}");
            }
        }

        /// Through a memo, assessing and checking give exactly what they give without one,
        /// whatever was assessed before (other commands, other velocities, other poses, the
        /// same command again): a remembered arc is only ever the one of the same arguments.
        #[test]
        fn remembered_arcs_change_no_decision(
            discs in proptest::collection::vec((-1.5..1.5f64, -1.5..1.5f64, 0.05..0.4f64), 1..4),
            th in -3.2..3.2f64,
            v0 in -0.5..1.0f64, w0 in -0.8..0.8f64,
            assessed in proptest::collection::vec((-0.5..1.0f64, -0.8..0.8f64, 0usize..4), 1..6),
            pick in 0usize..6, v in -0.5..1.0f64, w in -0.8..0.8f64,
        ) {
            let (layer, config) = layer();
            let world = Discs(discs.iter().map(|&(x, y, r)| (Point2::new(x, y), r)).collect());
            let dt = config.tick_s();
            let pose = Pose::new(0.0, 0.0, th);
            let velocity = Twist::new(v0, w0);
            let memo = ArcMemo::default();
            // each assessed command from the tick's pose and velocity, or (variant 1) another
            // velocity, (2) another pose, (3) the same command twice
            let mut commands = Vec::new();
            for &(av, aw, variant) in &assessed {
                let a = Twist::new(av, aw);
                let (p, vel) = match variant {
                    1 => (pose, Twist::new(v0 * 0.5, w0)),
                    2 => (Pose::new(0.1, 0.0, th), velocity),
                    _ => (pose, velocity),
                };
                for _ in 0..if variant == 3 { 2 } else { 1 } {
                    prop_assert_eq!(
                        layer.assess_with(&world, &p, vel, a, dt, &memo),
                        layer.assess(&world, &p, vel, a, dt)
                    );
                }
                commands.push(a);
            }
            // the final check: one of the assessed commands, or a new one
            let incoming = commands.get(pick).copied().unwrap_or(Twist::new(v, w));
            prop_assert_eq!(
                layer.check_with(&world, &pose, velocity, incoming, dt, &memo),
                layer.check(&world, &pose, velocity, incoming, dt)
            );
        }

        /// Whatever leaves the layer can brake (at the braking deceleration, on the same arc)
        /// to rest without the footprint meeting an obstacle (the padding covers the gaps
        /// between the 3 cm / 2° samples).
        #[test]
        fn output_can_always_brake_before_the_obstacle(
            discs in proptest::collection::vec((-1.5..1.5f64, -1.5..1.5f64, 0.05..0.4f64), 1..4),
            th in -3.2..3.2f64,
            v0 in -0.5..1.0f64, w0 in -0.8..0.8f64, v in -0.5..1.0f64, w in -0.8..0.8f64,
        ) {
            let (layer, config) = layer();
            let world = Discs(discs.iter().map(|&(x, y, r)| (Point2::new(x, y), r)).collect());
            let pose = Pose::new(0.0, 0.0, th);
            prop_assume!(!world.is_in_collision(layer.footprint(), &pose));
            let d = layer.check(&world, &pose, Twist::new(v0, w0), Twist::new(v, w), config.tick_s());
            let out = d.command;
            prop_assert!(out.v_mps.abs() <= v.abs() + 1e-12 && out.w_radps.abs() <= w.abs() + 1e-12);
            if out.is_zero() { return Ok(()); }
            // the braking path on the output's arc, for the longer of the two stops
            let c = &config.emergency;
            let t_brake = (out.v_mps.abs() / c.brake_decel_mps2).max(out.w_radps.abs() / c.brake_decel_radps2);
            let steps = 200;
            for i in 1..=steps {
                let t = t_brake * i as f64 / steps as f64;
                // distance along the arc under a constant deceleration to zero at t_brake
                let s = t - t * t / (2.0 * t_brake);
                let p = transition(pose, out, s);
                prop_assert!(!world.is_in_collision(&config.robot.footprint, &p), "braking path meets obstacle at {p:?} (out {out:?})");
            }
        }
    }

    /// Random worlds for the equality of the two walks: boxes on an 8 m × 8 m map.
    fn boxes_map(boxes: &[(f64, f64, f64, f64, f64)]) -> crate::map::OccupancyGrid {
        use crate::map::world::{BoxSpec, WorldSpec, rasterize};
        let spec = WorldSpec {
            size_m: [8.0, 8.0],
            resolution_m: 0.05,
            walls: vec![],
            boxes: boxes
                .iter()
                .map(|&(x, y, w, h, yaw)| BoxSpec {
                    center: [x, y],
                    size: [w, h],
                    yaw,
                })
                .collect(),
            polygons: vec![],
            wall_thickness_m: 0.1,
        };
        rasterize(&spec).expect("box world")
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(384))]

        /// Issue 15: the laser points' own margin changes no decision. Over random maps, random
        /// point clouds (scattered, in walls of dense returns, and strewn along the arc itself
        /// at every distance from the footprint) and random arcs (fast turns included, starts
        /// in contact included), `check` decides bit for bit what the walk with one margin
        /// decided: command, intervention, reason, simulated poses, safe and collision poses.
        #[test]
        fn points_margin_decides_as_the_single_margin_did(
            boxes in proptest::collection::vec(
                (0.5..7.5f64, 0.5..7.5f64, 0.05..1.5f64, 0.05..1.5f64, -1.6..1.6f64), 0..5),
            scattered in proptest::collection::vec((0.0..8.0f64, 0.0..8.0f64), 0..200),
            walls in proptest::collection::vec(
                ((0.0..8.0f64, 0.0..8.0f64), (0.0..8.0f64, 0.0..8.0f64), 2usize..200), 0..3),
            along in proptest::collection::vec((0.0..1.0f64, -0.2..1.0f64, -1.0..1.0f64), 0..60),
            x in 1.0..7.0f64, y in 1.0..7.0f64, th in -3.2..3.2f64,
            v0 in -1.0..1.2f64, w0 in -1.5..1.5f64, v in -1.0..1.2f64, w in -1.5..1.5f64,
            unknown_is_lethal in any::<bool>(),
        ) {
            use crate::costmap::LayeredCostmap;
            use crate::safety::collision::{LaserPoints, Obstacles};
            let (layer, config) = layer();
            let map = boxes_map(&boxes);
            let layered = LayeredCostmap::new(&map, &config.costmap, &config.robot.footprint);
            let pose = Pose::new(x, y, th);
            let (velocity, incoming) = (Twist::new(v0, w0), Twist::new(v, w));
            let mut points: Vec<Point2<f64>> =
                scattered.iter().map(|&(a, b)| Point2::new(a, b)).collect();
            for &((ax, ay), (bx, by), n) in &walls {
                points.extend((0..n).map(|k| {
                    let t = k as f64 / (n - 1) as f64;
                    Point2::new(ax + t * (bx - ax), ay + t * (by - ay))
                }));
            }
            // at a fraction of a 4 s horizon along the arc, `side` metres beyond the padded
            // footprint's left or right edge (0.30 m off the centre line; negative: inside),
            // shifted `ahead` along the chair
            for &(at, side, ahead) in &along {
                let p = transition(pose, incoming, 4.0 * at);
                let lateral = if ahead >= 0.0 { 0.30 + side } else { -0.30 - side };
                points.push(p.point_in_world(Point2::new(ahead, lateral)));
            }
            let laser_points = LaserPoints::new(points);
            let obstacles = Obstacles {
                costmap: layered.master(),
                laser_points: &laser_points,
                unknown_is_lethal,
                inflation: layered.inflation(),
            };
            let tick_s = config.tick_s();
            let fast = layer.check(&obstacles, &pose, velocity, incoming, tick_s);
            let reference = layer.check_reference(&obstacles, &pose, velocity, incoming, tick_s);
            prop_assert_eq!(format!("{fast:?}"), format!("{reference:?}"));
            prop_assert_eq!(&fast, &reference);
            let assessed = layer.assess(&obstacles, &pose, velocity, incoming, tick_s);
            prop_assert_eq!(
                (assessed.command, assessed.intervention, assessed.reason),
                (reference.command, reference.intervention, reference.reason)
            );
        }
    }
}
