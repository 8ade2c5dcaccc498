//! A way out for a chair that pure pursuit cannot move (furniture close on several sides):
//! a breadth-first search over short manoeuvres — creeping forward or back, straight or
//! turning, and turning in place, each for [`STEP_S`] — for the fewest that bring the chair
//! to a pose from which the caller says it can go on (pursuit's arc is clear there). Every
//! manoeuvre is checked against the obstacles with the padded footprint, pose by pose (every
//! 3 cm or 0.05 rad, about as the emergency layer checks an arc); poses are told apart on a
//! 5 cm, 1/32-turn lattice so that the search does not come back where it has been. A
//! sequence of manoeuvres reaches poses that one command chosen per tick dithers short of:
//! backing straight out from among a table's legs before turning, say. From a pose where no
//! manoeuvre is clear for its whole step (boxed in), each goes as far as it is clear, at least
//! [`MIN_SHARE`] of its arc.
//!
//! The search is bounded ([`MAX_DEPTH`] manoeuvres, [`MAX_NODES`] poses expanded) and run only
//! on the tick on which a stalled chair asks for it. [`room_to_turn`] looks farther, along one
//! line: straight on and back to where a turn in place is clear. Where neither finds anything,
//! [`downhill`] takes the same search's reachable pose of least value to the caller (nearest
//! along the goal's field): a step on the way, though pursuit cannot go on from there yet.
//!
//! Farther than either reaches, the way the chair came is clear: a [`Trail`] keeps the last
//! [`TRAIL_M`] it drove (its loops erased), and [`retrace`] drives it backwards, in the same
//! one-second steps, to the first pose along it from which the caller says it can go on. A
//! chair that drove forward into a passage narrowing to less than its length (a recess, a gap
//! between desks) and turned where its corners touch backs out the way it came, turning back
//! first where it had turned.

use std::collections::{HashSet, VecDeque};

use crate::footprint::Footprint;
use crate::geometry::{Pose, Twist, angle_diff};
use crate::kinematics::ArcSampling;
use crate::safety::collision::CollisionWorld;

/// How long each manoeuvre lasts, s.
pub const STEP_S: f64 = 1.0;
/// At most this many manoeuvres in a row.
pub const MAX_DEPTH: usize = 4;
/// At most this many poses are expanded.
pub const MAX_NODES: usize = 300;
/// Along a manoeuvre the footprint is checked every this many metres …
const SAMPLE_M: f64 = 0.03;
/// … or radians, whichever gives more poses.
const SAMPLE_RAD: f64 = 0.05;
/// A manoeuvre cut short where the chair is boxed in goes at least this share of its arc.
pub const MIN_SHARE: f64 = 0.2;
/// The lattice that tells poses apart: metres, and headings per turn.
const LATTICE_M: f64 = 0.05;
const LATTICE_HEADINGS: f64 = 32.0;
/// A trail keeps a pose where the chair has moved this far from the last one kept, m, …
const TRAIL_STEP_M: f64 = 0.05;
/// … or turned this far, rad.
const TRAIL_STEP_RAD: f64 = 0.1;
/// A trail keeps this much of the way driven (its loops erased), m …
pub const TRAIL_M: f64 = 5.0;
/// … and at most this many poses (turns in place count too).
const TRAIL_POSES: usize = 256;
/// A pose this far from the trail's last is a jump (the localisation corrected, a chair set
/// down elsewhere), not a move: the trail starts again from it, m.
const TRAIL_JUMP_M: f64 = 0.3;
/// A retraced arc lands on a pose of the trail within this of its heading without turning in
/// place first (the trail's own step in heading), rad …
const RETRACE_HEADING_RAD: f64 = TRAIL_STEP_RAD;
/// … and a pose of the trail this near the chair is reached by turning in place, m.
const RETRACE_TURN_M: f64 = 0.02;
/// Retracing lands where this much more than the padded footprint stays clear, where it can: a
/// chair that drove in with its padding touching, turning in place, does not turn back on a
/// hair's breadth (it follows its steps a centimetre or two off, and the emergency layer,
/// braking a turn at 0.25 rad/s², stops it well short of a pose it would turn onto touching), m.
const RETRACE_ROOM_M: f64 = 0.02;

/// The manoeuvres the search chains, for a chair that leads with `ahead` (+1 forward, −1 on a
/// reverse leg): on straight, on turning either way, back the same three ways, and turning in
/// place either way, at `speed_mps` and `turn_radps`.
pub fn manoeuvres(ahead: f64, speed_mps: f64, turn_radps: f64) -> [Twist; 8] {
    let (v, w) = (ahead * speed_mps, turn_radps);
    [
        Twist::new(v, 0.0),
        Twist::new(v, w),
        Twist::new(v, -w),
        Twist::new(-v, 0.0),
        Twist::new(-v, w),
        Twist::new(-v, -w),
        Twist::new(0.0, w),
        Twist::new(0.0, -w),
    ]
}

/// Whether the footprint stays clear of `world` from `pose` along `command` for `duration_s`
/// (the start excluded), sampled every [`SAMPLE_M`] or [`SAMPLE_RAD`]; the end pose when it
/// does.
pub fn clear_along<W: CollisionWorld>(
    world: &W,
    footprint: &Footprint,
    pose: &Pose,
    command: Twist,
    duration_s: f64,
) -> Option<Pose> {
    clear_share(world, footprint, pose, command, duration_s)
        .and_then(|(share, end)| (share == 1.0).then_some(end))
}

/// The share of `command`'s arc over `duration_s` that the footprint travels clear of `world`
/// from `pose` (sampled as [`clear_along`] samples it, the start excluded, up to the first
/// sample in collision), and the last clear pose; `None` when the first sample collides.
/// Exactly 1 when the whole arc is clear.
fn clear_share<W: CollisionWorld>(
    world: &W,
    footprint: &Footprint,
    pose: &Pose,
    command: Twist,
    duration_s: f64,
) -> Option<(f64, Pose)> {
    let sampling = ArcSampling::new(command, duration_s, SAMPLE_M, SAMPLE_RAD);
    let clear = sampling
        .poses(*pose, command)
        .enumerate()
        .take_while(|(_, p)| !world.is_in_collision(footprint, p))
        .last()?;
    Some(((clear.0 + 1) as f64 / sampling.steps as f64, clear.1))
}

/// How far straight ahead (positive) or back (negative) of `start`, within `reach_m`, lies the
/// nearest pose from which `turn` (in place) is clear for `turn_s`, the straight move there
/// being clear too; `None` when there is none within reach. A chair that pursuit would turn
/// round where its corners touch (along a wall, at the end of a dead end) drives there first:
/// the search over manoeuvres ([`way_out`]) reaches less than a metre.
pub fn room_to_turn<W: CollisionWorld>(
    world: &W,
    footprint: &Footprint,
    start: &Pose,
    turn: Twist,
    turn_s: f64,
    reach_m: f64,
) -> Option<f64> {
    let steps = (reach_m / SAMPLE_M).floor() as usize;
    // ahead, then back: each direction searched until the footprint meets something
    let mut open = [true, true];
    for k in 1..=steps {
        for (is_open, sign) in open.iter_mut().zip([1.0, -1.0]) {
            if !*is_open {
                continue;
            }
            let along_m = sign * k as f64 * SAMPLE_M;
            let at = start.point_in_world(nalgebra::Point2::new(along_m, 0.0));
            let at = Pose::new(at.x, at.y, start.theta);
            if world.is_in_collision(footprint, &at) {
                *is_open = false;
            } else if clear_along(world, footprint, &at, turn, turn_s).is_some() {
                return Some(along_m);
            }
        }
    }
    None
}

/// The fewest manoeuvres (of `options`, each for [`STEP_S`]) that take the footprint clear
/// from `start` to a pose where `done` holds, within the bounds of the module docs; `None`
/// when there are none (or `start` itself is done: nothing to do).
pub fn way_out<W: CollisionWorld>(
    world: &W,
    footprint: &Footprint,
    start: &Pose,
    options: &[Twist],
    mut done: impl FnMut(&Pose) -> bool,
) -> Option<Vec<Twist>> {
    if done(start) {
        return None;
    }
    let (nodes, found) = reach(world, footprint, start, options, done);
    found.map(|at| steps_to(&nodes, at))
}

/// The manoeuvres (of `options`, within the same bounds as [`way_out`]) to the pose of least
/// `value` that the footprint reaches clear from `start`, when that value is below `below`;
/// the fewest manoeuvres among equal values. For a chair with no way out: nearer along its
/// field, though pursuit cannot go on from there yet, rather than standing still.
pub fn downhill<W: CollisionWorld>(
    world: &W,
    footprint: &Footprint,
    start: &Pose,
    options: &[Twist],
    value: impl Fn(&Pose) -> f64,
    below: f64,
) -> Option<Vec<Twist>> {
    let (nodes, _) = reach(world, footprint, start, options, |_| false);
    let (at, least) = nodes
        .iter()
        .enumerate()
        .skip(1)
        .map(|(i, n)| (i, value(&n.pose)))
        .filter(|(_, v)| v.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    (least < below).then(|| steps_to(&nodes, at))
}

/// The way the chair came: the poses it drove through, a pose kept every [`TRAIL_STEP_M`] or
/// [`TRAIL_STEP_RAD`], the last [`TRAIL_M`] of them. Where the chair comes back to a pose it
/// kept (within those steps: it dithered to and fro, or turned and turned back), the loop since
/// is erased, so that the trail is the way back, not every move made.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trail {
    /// oldest first
    poses: VecDeque<Pose>,
    /// the distance along them, m
    length_m: f64,
}

impl Trail {
    /// The chair is at `pose` (every tick: only a pose a step from the last is kept).
    pub fn record(&mut self, pose: Pose) {
        let Some(last) = self.poses.back() else {
            self.poses.push_back(pose);
            return;
        };
        let moved_m = (pose.position() - last.position()).norm();
        if moved_m > TRAIL_JUMP_M {
            self.clear();
            self.poses.push_back(pose);
            return;
        }
        if moved_m < TRAIL_STEP_M && angle_diff(pose.theta, last.theta).abs() < TRAIL_STEP_RAD {
            return;
        }
        let near = |p: &Pose| {
            (pose.position() - p.position()).norm() < TRAIL_STEP_M
                && angle_diff(pose.theta, p.theta).abs() < TRAIL_STEP_RAD
        };
        if let Some(back_at) = self.poses.iter().rposition(near) {
            // back where it was: the loop since is no part of the way back
            self.poses.truncate(back_at + 1);
            self.length_m = along_m(&self.poses);
            return;
        }
        self.length_m += moved_m;
        self.poses.push_back(pose);
        while self.poses.len() > TRAIL_POSES || (self.poses.len() > 1 && self.length_m > TRAIL_M) {
            if let (Some(first), Some(second)) = (self.poses.pop_front(), self.poses.front()) {
                self.length_m -= (second.position() - first.position()).norm();
            }
        }
    }

    /// Forgets the way (after a jump).
    fn clear(&mut self) {
        self.poses.clear();
        self.length_m = 0.0;
    }

    /// The poses kept, oldest first.
    pub fn poses(&self) -> impl DoubleEndedIterator<Item = &Pose> {
        self.poses.iter()
    }

    /// The distance along the poses kept, m.
    pub fn length_m(&self) -> f64 {
        self.length_m
    }
}

/// The distance along `poses`, m.
fn along_m(poses: &VecDeque<Pose>) -> f64 {
    poses
        .iter()
        .zip(poses.iter().skip(1))
        .map(|(a, b)| (b.position() - a.position()).norm())
        .sum()
}

/// The steps, each for [`STEP_S`] at most `speed_mps` and `turn_radps`, that drive the chair
/// from `start` back along `trail` to the first of its poses where `done` holds; `None` when
/// there is none within the trail. The steps land on poses of the trail, position and heading
/// (within [`RETRACE_HEADING_RAD`]), each time on the farthest back that one arc, or a turn in
/// place and then an arc, reaches clear of `world` for the padded `footprint` — with
/// [`RETRACE_ROOM_M`] to spare where one does — (where the chair had turned, it turns back).
/// Trail poses a step cannot land on clear (an obstacle come since beside the way) are passed
/// over; the way back ends where none is clear.
pub fn retrace<W: CollisionWorld>(
    world: &W,
    footprint: &Footprint,
    start: &Pose,
    trail: &Trail,
    speed_mps: f64,
    turn_radps: f64,
    mut done: impl FnMut(&Pose) -> bool,
) -> Option<Vec<Twist>> {
    let back: Vec<Pose> = trail.poses().rev().copied().collect();
    let reach = (speed_mps * STEP_S + 1e-9, turn_radps * STEP_S + 1e-9);
    let roomy = footprint.padded(RETRACE_ROOM_M).ok();
    let (mut at, mut next) = (*start, 0);
    let mut steps = Vec::new();
    while next < back.len() {
        // the farthest pose back that the chair lands on with room to spare, else clear
        let land_with = |footprint: &Footprint| {
            (next..back.len()).rev().find_map(|k| {
                if (back[k].position() - at.position()).norm() > reach.0 + RETRACE_TURN_M {
                    return None;
                }
                let (turn, arc) = landing_on(&at, &back[k], reach)?;
                let landing: Vec<Twist> = turn.into_iter().chain([arc]).collect();
                let end = landing.iter().try_fold(at, |from, &step| {
                    clear_along(world, footprint, &from, step, STEP_S)
                })?;
                Some((k, landing, end))
            })
        };
        let (k, landing, end) = roomy
            .as_ref()
            .and_then(land_with)
            .or_else(|| land_with(footprint))?;
        steps.extend(landing);
        (at, next) = (end, k + 1);
        if done(&at) {
            return Some(steps);
        }
    }
    None
}

/// How the chair at `from` lands on `to` within `reach` (metres and radians in a step of
/// [`STEP_S`]): a turn in place first where one is needed (`None` where the arc alone lands
/// within [`RETRACE_HEADING_RAD`] of `to`'s heading), then the arc to `to`'s position, forward
/// or back, whichever it lies on (only the turn where `to` is within [`RETRACE_TURN_M`]). `None`
/// when either is beyond reach.
fn landing_on(
    from: &Pose,
    to: &Pose,
    (reach_m, reach_rad): (f64, f64),
) -> Option<(Option<Twist>, Twist)> {
    let turning = |rad: f64| Twist::new(0.0, rad / STEP_S);
    let p = from.point_in_chair(to.position());
    let chord_m = p.coords.norm();
    let heading_rad = angle_diff(to.theta, from.theta);
    if chord_m < RETRACE_TURN_M {
        return (heading_rad.abs() <= reach_rad).then(|| (None, turning(heading_rad)));
    }
    // an arc tangent to the heading turns by twice the bearing of its chord: turned in place by
    // `first`, it lands on `to`'s heading where 2·(bearing − first) + first = heading
    let ahead = if p.x >= 0.0 { 1.0 } else { -1.0 };
    let bearing = (ahead * p.y).atan2(ahead * p.x);
    let direct = 2.0 * bearing;
    let first = if angle_diff(direct, heading_rad).abs() <= RETRACE_HEADING_RAD {
        0.0
    } else {
        2.0 * bearing - heading_rad
    };
    let turn = 2.0 * (bearing - first);
    let half = 0.5 * turn;
    let length_m = if half.abs() < 1e-9 {
        chord_m
    } else {
        chord_m * half / half.sin()
    };
    (first.abs() <= reach_rad && turn.abs() <= reach_rad && length_m <= reach_m).then(|| {
        (
            (first != 0.0).then(|| turning(first)),
            Twist::new(ahead * length_m / STEP_S, turn / STEP_S),
        )
    })
}

/// A pose the search reached: from which node, by which manoeuvre, after how many.
struct Node {
    pose: Pose,
    from: usize,
    by: Twist,
    depth: usize,
}

/// The poses `options` reach clear from `start` breadth first (told apart on the lattice of
/// the module docs, within its bounds), `start` first, until `stop` holds at one: every pose
/// reached, and the one where `stop` held. From a pose where no manoeuvre is clear for its
/// whole [`STEP_S`] (boxed in: a table leg at a front corner, a wall behind), each goes as far
/// as it is clear, at least [`MIN_SHARE`] of it: the same arc, slower, for [`STEP_S`].
fn reach<W: CollisionWorld>(
    world: &W,
    footprint: &Footprint,
    start: &Pose,
    options: &[Twist],
    mut stop: impl FnMut(&Pose) -> bool,
) -> (Vec<Node>, Option<usize>) {
    let key = |p: &Pose| {
        let turn = (p.theta / std::f64::consts::TAU * LATTICE_HEADINGS).round() as i64;
        (
            (p.x / LATTICE_M).round() as i64,
            (p.y / LATTICE_M).round() as i64,
            turn.rem_euclid(LATTICE_HEADINGS as i64),
        )
    };
    let mut nodes = vec![Node {
        pose: *start,
        from: usize::MAX,
        by: Twist::ZERO,
        depth: 0,
    }];
    let mut seen = HashSet::from([key(start)]);
    let mut queue = VecDeque::from([0usize]);
    let mut expanded = 0;
    while let Some(n) = queue.pop_front() {
        let (pose, depth) = (nodes[n].pose, nodes[n].depth);
        if depth >= MAX_DEPTH || expanded >= MAX_NODES {
            break;
        }
        expanded += 1;
        let cleared: Vec<_> = options
            .iter()
            .filter_map(|&o| {
                let (share, end) = clear_share(world, footprint, &pose, o, STEP_S)?;
                Some((o.scaled(share), share, end))
            })
            .collect();
        // whole manoeuvres where there are any; else each as far as it goes
        let boxed_in = cleared.iter().all(|&(_, share, _)| share < 1.0);
        let moves = cleared
            .into_iter()
            .filter(|&(_, share, _)| share == 1.0 || (boxed_in && share >= MIN_SHARE));
        for (by, _, end) in moves {
            if !seen.insert(key(&end)) {
                continue;
            }
            nodes.push(Node {
                pose: end,
                from: n,
                by,
                depth: depth + 1,
            });
            if stop(&end) {
                let at = nodes.len() - 1;
                return (nodes, Some(at));
            }
            queue.push_back(nodes.len() - 1);
        }
    }
    (nodes, None)
}

/// The manoeuvres that led from the start to node `at`, in order.
fn steps_to(nodes: &[Node], mut at: usize) -> Vec<Twist> {
    let mut steps = Vec::with_capacity(nodes[at].depth);
    while at != 0 {
        steps.push(nodes[at].by);
        at = nodes[at].from;
    }
    steps.reverse();
    steps
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::angle_diff;

    /// A pocket 0.8 m deep, open at x = 0.8, walled behind at x = 0, so narrow that in it the
    /// chair cannot turn (any heading off 0 by more than 0.05 rad collides).
    struct Pocket;

    impl CollisionWorld for Pocket {
        fn is_in_collision(&self, _: &Footprint, pose: &Pose) -> bool {
            pose.x < 0.0 || (pose.x < 0.8 && angle_diff(pose.theta, 0.0).abs() > 0.05)
        }
    }

    fn footprint() -> Footprint {
        crate::config::Config::default().padded_footprint()
    }

    /// Out of the pocket and turned left by 0.4 rad.
    fn out_and_turned(p: &Pose) -> bool {
        p.x >= 0.8 && p.theta >= 0.4
    }

    #[test]
    fn a_chair_in_a_pocket_goes_straight_out_and_then_turns() {
        let options = manoeuvres(1.0, 0.2, 0.5);
        let start = Pose::new(0.3, 0.0, 0.0);
        let steps =
            way_out(&Pocket, &footprint(), &start, &options, out_and_turned).expect("a way out");
        // three steps of 0.2 m on straight take it out (x = 0.9), the fourth turns it
        assert_eq!(steps.len(), 4, "{steps:?}");
        assert!(
            steps[..3].iter().all(|s| *s == Twist::new(0.2, 0.0)),
            "{steps:?}"
        );
        assert!(steps[3].w_radps > 0.0, "{steps:?}");
        let mut pose = start;
        for &s in &steps {
            pose = clear_along(&Pocket, &footprint(), &pose, s, STEP_S).expect("clear");
        }
        assert!(out_and_turned(&pose), "{pose:?}");
    }

    /// An alley 1 m long as narrow as the chair (it turns only beyond x = 1), with a wall at
    /// `end_m`.
    struct Alley {
        end_m: f64,
    }

    impl CollisionWorld for Alley {
        fn is_in_collision(&self, _: &Footprint, pose: &Pose) -> bool {
            pose.x > self.end_m || (pose.x < 1.0 && angle_diff(pose.theta, 0.0).abs() > 1e-3)
        }
    }

    #[test]
    fn a_chair_that_cannot_turn_finds_room_straight_on_within_reach() {
        let start = Pose::new(0.3, 0.0, 0.0);
        let turn = Twist::new(0.0, 0.5);
        let room = |end_m: f64, reach_m: f64| {
            room_to_turn(&Alley { end_m }, &footprint(), &start, turn, 2.0, reach_m)
        };
        // the first sample beyond x = 1, straight on (back, it cannot turn either)
        let along = room(3.0, 1.5).expect("room ahead");
        assert!((0.7..0.7 + SAMPLE_M + 1e-9).contains(&along), "{along}");
        assert_eq!(room(3.0, 0.6), None, "beyond the reach");
        assert_eq!(room(0.8, 1.5), None, "a wall before the room");
    }

    #[test]
    fn no_way_out_within_the_depth_and_none_needed_where_the_chair_can_go_on() {
        let options = manoeuvres(1.0, 0.2, 0.5);
        // from 0.1 m off the back wall it takes four steps to leave and a fifth to turn
        let deep = Pose::new(0.1, 0.0, 0.0);
        assert_eq!(
            way_out(&Pocket, &footprint(), &deep, &options, out_and_turned),
            None
        );
        let out = Pose::new(1.0, 0.0, 0.5);
        assert_eq!(
            way_out(&Pocket, &footprint(), &out, &options, out_and_turned),
            None
        );
    }

    #[test]
    fn with_no_way_out_the_chair_goes_where_its_value_is_least_if_below_the_bound() {
        let options = manoeuvres(1.0, 0.2, 0.5);
        let deep = Pose::new(0.1, 0.0, 0.0);
        // nearer the pocket's mouth is better: four steps on straight reach x = 0.9
        let value = |p: &Pose| -p.x;
        let steps = downhill(&Pocket, &footprint(), &deep, &options, value, -0.3).expect("steps");
        assert_eq!(steps, vec![Twist::new(0.2, 0.0); 4]);
        assert_eq!(
            downhill(&Pocket, &footprint(), &deep, &options, value, -0.95),
            None,
            "nothing reachable below the bound"
        );
    }

    /// Boxed in: 0.1 m of floor ahead, none behind, no turning; no manoeuvre is clear for its
    /// whole second (0.2 m on straight).
    struct Boxed;

    impl CollisionWorld for Boxed {
        fn is_in_collision(&self, _: &Footprint, pose: &Pose) -> bool {
            !(-1e-9..=0.1).contains(&pose.x) || angle_diff(pose.theta, 0.0).abs() > 1e-3
        }
    }

    #[test]
    fn a_boxed_in_chair_goes_as_far_as_a_manoeuvre_is_clear() {
        let options = manoeuvres(1.0, 0.2, 0.5);
        let start = Pose::new(0.0, 0.0, 0.0);
        assert!(
            options
                .iter()
                .all(|&o| clear_along(&Boxed, &footprint(), &start, o, STEP_S).is_none())
        );
        let value = |p: &Pose| -p.x;
        let steps = downhill(&Boxed, &footprint(), &start, &options, value, -0.05).expect("steps");
        // the samples within 0.1 m of the 0.2 m on straight: 3 of 7, at 3/7 of the speed
        assert_eq!(steps, vec![Twist::new(0.2, 0.0).scaled(3.0 / 7.0)]);
        let end = clear_along(&Boxed, &footprint(), &start, steps[0], STEP_S).expect("clear");
        assert!((0.08..=0.1).contains(&end.x), "{end:?}");
    }

    /// The way in: 1 m straight along x, a quarter turn left of radius 0.5 m, 1 m straight
    /// along y; then, at its end, a turn in place 0.4 rad to the right (where the corners
    /// touched). Sampled every `step_m` (and 0.02 rad of the turn).
    fn way_in(step_m: f64) -> Vec<Pose> {
        use std::f64::consts::FRAC_PI_2;
        let n = |m: f64| (m / step_m).round() as usize;
        let quarter = FRAC_PI_2 * 0.5;
        let straight = (0..n(1.0)).map(|k| Pose::new(k as f64 * step_m, 0.0, 0.0));
        let turn = (0..n(quarter)).map(|k| {
            let phi = k as f64 * step_m / 0.5;
            Pose::new(1.0 + 0.5 * phi.sin(), 0.5 - 0.5 * phi.cos(), phi)
        });
        let up = (0..=n(1.0)).map(|k| Pose::new(1.5, 0.5 + k as f64 * step_m, FRAC_PI_2));
        let turned = (1..=20).map(|k| Pose::new(1.5, 1.5, FRAC_PI_2 - 0.02 * k as f64));
        straight.chain(turn).chain(up).chain(turned).collect()
    }

    /// A groove just the chair's size along [`way_in`]: a pose collides unless one of the way
    /// in lies within 3 cm and 0.08 rad of it, or it is out beyond x < 0.3; and where
    /// `blocked_at` says, an obstacle come since across it.
    struct Groove {
        free: Vec<Pose>,
        blocked_at: Option<f64>,
    }

    impl Groove {
        fn new(blocked_at: Option<f64>) -> Self {
            Self {
                free: way_in(0.005),
                blocked_at,
            }
        }
    }

    impl CollisionWorld for Groove {
        fn is_in_collision(&self, _: &Footprint, pose: &Pose) -> bool {
            if self.blocked_at.is_some_and(|x| (pose.x - x).abs() < 0.05) {
                return true;
            }
            pose.x >= 0.3
                && !self.free.iter().any(|f| {
                    (f.position() - pose.position()).norm() <= 0.03
                        && angle_diff(f.theta, pose.theta).abs() <= 0.08
                })
        }
    }

    fn out_of_the_groove(p: &Pose) -> bool {
        p.x < 0.3
    }

    #[test]
    fn a_chair_in_a_groove_backs_out_the_way_it_came() {
        use std::f64::consts::FRAC_PI_2;
        let mut trail = Trail::default();
        for pose in way_in(0.01) {
            trail.record(pose);
        }
        let start = *trail.poses().last().expect("a trail");
        let options = manoeuvres(1.0, 0.2, 0.5);
        assert_eq!(
            way_out(
                &Groove::new(None),
                &footprint(),
                &start,
                &options,
                out_of_the_groove
            ),
            None,
            "beyond the four manoeuvres"
        );
        let steps = retrace(
            &Groove::new(None),
            &footprint(),
            &start,
            &trail,
            0.2,
            0.5,
            out_of_the_groove,
        )
        .expect("the way back");
        // turned back first, then never forward, never faster than the way out
        assert!(steps[0].v_mps == 0.0 && steps[0].w_radps > 0.0, "{steps:?}");
        assert!(
            steps
                .iter()
                .all(|s| s.v_mps <= 0.0 && s.v_mps >= -0.2 - 1e-9 && s.w_radps.abs() <= 0.5 + 1e-9),
            "{steps:?}"
        );
        // 2.8 m back at 0.2 m a step, and the turn
        assert!((15..=18).contains(&steps.len()), "{} steps", steps.len());
        let end = steps.iter().try_fold(start, |at, &s| {
            clear_along(&Groove::new(None), &footprint(), &at, s, STEP_S)
        });
        let end = end.expect("every step clear");
        assert!(out_of_the_groove(&end) && end.theta.abs() < 0.1, "{end:?}");
        // turned off the trail 4 cm past its last pose (kept every 5 cm): the way back turns
        // onto the trail's heading first, in place
        let mut unturned = Trail::default();
        for pose in way_in(0.01).into_iter().filter(|p| p.y <= 1.46) {
            unturned.record(pose);
        }
        let turned = Pose::new(1.5, 1.5, FRAC_PI_2 - 0.3);
        let steps = retrace(
            &Groove::new(None),
            &footprint(),
            &turned,
            &unturned,
            0.2,
            0.5,
            out_of_the_groove,
        )
        .expect("the way back");
        assert!(steps[0].v_mps == 0.0 && steps[0].w_radps > 0.0, "{steps:?}");
        // an obstacle across the way back: no way out along it
        let blocked = Groove::new(Some(0.6));
        assert_eq!(
            retrace(
                &blocked,
                &footprint(),
                &start,
                &trail,
                0.2,
                0.5,
                out_of_the_groove
            ),
            None
        );
    }

    #[test]
    fn a_trail_keeps_the_way_back_not_every_move() {
        let mut trail = Trail::default();
        // ticks of 13 mm and 0.03 rad: off the trail's own steps
        let along = |k: usize| Pose::new(k as f64 * 0.013, 0.0, 0.0);
        for k in 0..=77 {
            trail.record(along(k));
        }
        // dithering to and fro, and a turn and back: loops, erased
        for _ in 0..3 {
            for k in (45..=77).rev().chain(45..=77) {
                trail.record(along(k));
            }
        }
        for k in (0..=20).chain((0..=20).rev()) {
            trail.record(Pose::new(77.0 * 0.013, 0.0, k as f64 * 0.03));
        }
        let poses: Vec<Pose> = trail.poses().copied().collect();
        assert!((15..=21).contains(&poses.len()), "{poses:?}");
        assert!(
            poses.windows(2).all(|w| w[1].x > w[0].x + 0.04),
            "{poses:?}"
        );
        assert!(
            poses.iter().all(|p| p.theta.abs() < TRAIL_STEP_RAD),
            "{poses:?}"
        );
        assert!(
            (trail.length_m() - 1.0).abs() < 0.05,
            "{}",
            trail.length_m()
        );
        // the last TRAIL_M only
        for k in 78..=700 {
            trail.record(along(k));
        }
        assert!(trail.length_m() <= TRAIL_M + 1e-9, "{}", trail.length_m());
        assert!(
            trail.length_m() > TRAIL_M - TRAIL_STEP_M - 0.013,
            "{}",
            trail.length_m()
        );
        // set down elsewhere: the way back starts again
        trail.record(along(750));
        assert_eq!(trail.poses().count(), 1);
    }

    /// Along x, with a tight spot at 1.75–1.85 m where only the padded footprint passes (no
    /// room to spare).
    struct Tight {
        padded_m: f64,
    }

    impl CollisionWorld for Tight {
        fn is_in_collision(&self, footprint: &Footprint, pose: &Pose) -> bool {
            let roomier = footprint.circumscribed_radius_m() > self.padded_m + 1e-6;
            angle_diff(pose.theta, 0.0).abs() > 1e-3
                || pose.y.abs() > 1e-3
                || (roomier && (1.75..=1.85).contains(&pose.x))
        }
    }

    #[test]
    fn retracing_lands_with_room_to_spare_where_it_can() {
        let mut trail = Trail::default();
        for k in 0..=40 {
            trail.record(Pose::new(k as f64 * 0.05, 0.0, 0.0));
        }
        let world = Tight {
            padded_m: footprint().circumscribed_radius_m(),
        };
        let start = Pose::new(2.0, 0.0, 0.0);
        let steps = retrace(&world, &footprint(), &start, &trail, 0.2, 0.5, |p| {
            p.x < 1.0
        })
        .expect("the way back");
        // short of the tight spot first (1.9: the farthest with room to spare), then through
        // it (no pose beyond it reached with room to spare), 0.2 m a step
        let v: Vec<f64> = steps.iter().map(|s| s.v_mps).collect();
        assert!((v[0] + 0.1).abs() < 1e-9, "{v:?}");
        assert!((v[1] + 0.2).abs() < 1e-9, "{v:?}");
    }
}
