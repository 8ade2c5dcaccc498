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

use std::collections::{HashSet, VecDeque};

use crate::footprint::Footprint;
use crate::geometry::{Pose, Twist};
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
}
