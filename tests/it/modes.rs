//! SPEC §8 mode rules, closed loop.

use wheelchair_schemas::EventKind;
use wheelchair_tests::{Run, scenario_path};

/// Autonomous mode reaches its goal within 0.3 m and 0.3 rad on a map with obstacles.
#[test]
fn spec8_autonomous_reaches_its_goal_among_obstacles() {
    let run = Run::file(&scenario_path("modes_autonomous_obstacles.toml"));
    assert_eq!(run.collision_ticks(), 0);
    assert!(
        run.summary.success,
        "final pose {:?}",
        run.summary.final_pose
    );
    let [x, y, th] = run.summary.final_pose;
    assert!((x - 10.0).hypot(y - 6.0) <= 0.3);
    assert!((th - std::f64::consts::FRAC_PI_2).abs() <= 0.3);
    assert!(run.ticks.iter().all(|t| t.mode == "autonomous"));
}

/// Take-over: a joystick input switches autonomous to collaborative within 200 ms, keeps the
/// goal set, and gives the autonomous goal a high prior.
#[test]
fn spec8_joystick_takes_over_within_200_ms() {
    let run = Run::file(&scenario_path("modes_takeover.toml"));
    let switches = run.events_where(
        |k| matches!(k, EventKind::ModeChanged { cause, .. } if cause == "take_over"),
    );
    assert_eq!(switches.len(), 1);
    let input_s = 3.0;
    let after = switches[0].t - input_s;
    assert!(
        after > 0.0 && after <= 0.2,
        "take-over {after} s after the input"
    );
    let first_collaborative = run
        .ticks
        .iter()
        .find(|t| t.mode == "collaborative")
        .expect("switched");
    assert_eq!(first_collaborative.belief.len(), 2, "goal set kept");
    let far = Run::belief(first_collaborative, "far").expect("reachable");
    assert!(far >= 0.75, "b(far) = {far} after the take-over");
}

/// Stop brings the chair to rest with the braking deceleration and holds it, whatever the
/// joystick says, until a mode is chosen again.
#[test]
fn spec8_stop_holds_the_chair_until_a_mode_is_chosen() {
    let run = Run::file(&scenario_path("modes_stop.toml"));
    let stop_s = 3.0;
    let v0 = run.at(stop_s).velocity[0];
    let rest = run
        .ticks
        .iter()
        .find(|t| t.t > stop_s && t.velocity[0].abs() < 1e-9)
        .expect("at rest");
    // v0 / a_b with a_b = 0.5 m/s², plus a tick
    let expected_s = v0 / 0.5;
    assert!(
        (rest.t - stop_s - expected_s).abs() <= 0.04,
        "at rest after {} s, expected {expected_s}",
        rest.t - stop_s
    );
    for t in run.ticks.iter().filter(|t| t.t >= rest.t && t.t < 8.0) {
        assert_eq!(t.mode, "stopped");
        assert_eq!(t.velocity, [0.0, 0.0], "moved at {} s", t.t);
        assert!(t.joystick[0] > 0.9, "the user keeps pushing");
    }
    assert!(
        run.last().velocity[0] > 0.5,
        "drives again once collaborative is chosen"
    );
}

/// A goal made unreachable mid-run (a person stands in the only door) turns indeterminate and
/// autonomous driving stops.
#[test]
fn spec8_goal_made_unreachable_mid_run_turns_indeterminate() {
    let run = Run::file(&scenario_path("modes_unreachable_midrun.toml"));
    assert_eq!(run.collision_ticks(), 0);
    let lost =
        run.events_where(|k| matches!(k, EventKind::GoalIndeterminate { id } if id == "room"));
    assert_eq!(lost.len(), 1);
    assert!(lost[0].t > 2.0, "indeterminate before the person arrived");
    let stopped = run.events_where(|k| matches!(k, EventKind::ModeChanged { to, cause, .. } if to == "stopped" && cause == "goal_lost"));
    assert_eq!(stopped.len(), 1);
    let end = run.last();
    assert_eq!(end.belief.get("room"), Some(&None));
    assert_eq!(Run::belief(end, "hall"), Some(1.0));
    assert_eq!(end.velocity, [0.0, 0.0]);
}

/// Take-over then rest (revision 2: the take-over sets a belief, not a lasting prior). A user
/// heading for "window" takes over from autonomous driving toward "kitchen", drives to
/// "window" and rests there: "window" leads before the user arrives and keeps the lead while
/// the user rests, and a goal added while resting starts at its uniform share.
#[test]
fn spec8_after_a_take_over_the_old_goal_stays_below_the_new_one_at_rest() {
    let run = Run::file(&scenario_path("modes_takeover_then_rest.toml"));
    let take_over = run.events_where(
        |k| matches!(k, EventKind::ModeChanged { cause, .. } if cause == "take_over"),
    );
    assert_eq!(take_over.len(), 1);
    let at_switch = run.at(take_over[0].t + 0.02);
    let kitchen = Run::belief(at_switch, "kitchen").expect("reachable");
    assert!(
        kitchen >= 0.75,
        "b(kitchen) = {kitchen} after the take-over"
    );
    // the user rests from the last time the stick left its dead band
    let rest_s = run
        .ticks
        .iter()
        .rev()
        .find(|t| t.joystick[0].hypot(t.joystick[1]) > 0.1)
        .map(|t| t.t + 0.02)
        .expect("the user drove");
    assert!(
        run.final_distance_to(4.5, 8.5) < 0.5 && rest_s < 25.0,
        "the user did not get to the window and rest there: rests from {rest_s} s at {:?}",
        run.last().pose
    );
    for t in run.ticks.iter().filter(|t| t.t >= rest_s) {
        let (w, k) = (Run::belief(t, "window"), Run::belief(t, "kitchen"));
        assert!(
            w > k,
            "t = {:.2} s: kitchen {k:?} above window {w:?} at rest",
            t.t
        );
    }
    let added = run.at(30.04);
    let sofa = Run::belief(added, "sofa").expect("added");
    assert!((sofa - 0.25).abs() < 0.01, "b(sofa) = {sofa} when added");
}
