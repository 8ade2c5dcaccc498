//! SPEC §6 expected behaviours 1–5, closed loop through the simulator.

use wheelchair_schemas::EventKind;
use wheelchair_tests::{Run, scenario_path};

fn run(name: &str) -> Run {
    Run::file(&scenario_path(name))
}

/// Beliefs are never NaN and sum to 1 over the reachable goals on every tick.
fn assert_beliefs_are_distributions(run: &Run) {
    for t in &run.ticks {
        let live: Vec<f64> = t.belief.values().flatten().copied().collect();
        assert!(
            live.iter().all(|p| p.is_finite() && *p >= 0.0),
            "t = {}: {:?}",
            t.t,
            t.belief
        );
        if !live.is_empty() {
            let sum: f64 = live.iter().sum();
            assert!((sum - 1.0).abs() < 1e-9, "t = {}: sum {sum}", t.t);
        }
    }
}

/// §6.1: two goals 45° left and right, 6 m ahead; straight at the left one at full speed:
/// b(left) ≥ 0.9 within 3 s — at the calibration point of the SPEC, about 1.7 s (± 0.3 s) for
/// a plain model in open space.
#[test]
fn spec6_1_driving_at_one_of_two_goals_is_recognised_at_1_7_s() {
    let run = run("prediction_1_two_goals.toml");
    assert_beliefs_are_distributions(&run);
    let t = run
        .time_belief_reaches("left", 0.9)
        .expect("b(left) reaches 0.9");
    assert!(
        (t - 1.7).abs() <= 0.3,
        "b(left) ≥ 0.9 at {t} s, expected 1.7 ± 0.3 s"
    );
}

/// §6.2: rotating in place toward a goal raises its belief.
#[test]
fn spec6_2_rotating_in_place_toward_a_goal_raises_it() {
    let run = run("prediction_2_rotate_in_place.toml");
    assert_beliefs_are_distributions(&run);
    let start = Run::belief(&run.ticks[0], "left").expect("reachable");
    let end = Run::belief(run.last(), "left").expect("reachable");
    assert!(end > start + 0.08, "b(left) {start} → {end}");
    // the chair only turned
    let p = run.last().pose;
    assert!((p[0] - 5.0).abs() < 1e-6 && (p[1] - 5.0).abs() < 1e-6);
}

/// §6.3: a goal behind a wall with a door: driving toward the door raises it although its
/// straight-line bearing points elsewhere.
#[test]
fn spec6_3_driving_toward_the_door_raises_the_goal_behind_the_wall() {
    let run = run("prediction_3_door.toml");
    assert_beliefs_are_distributions(&run);
    let end = run.last();
    let behind = Run::belief(end, "behind").expect("reachable");
    let near = Run::belief(end, "near").expect("reachable");
    assert!(
        behind > 0.9 && behind > near,
        "behind {behind}, near {near}"
    );
}

/// §6.4: drive at A until b(A) ≥ 0.9, then turn and drive at B: b(B) ≥ 0.5 within 4 s.
#[test]
fn spec6_4_a_change_of_mind_is_followed_at_2_9_s() {
    let run = run("prediction_4_change_of_mind.toml");
    assert_beliefs_are_distributions(&run);
    let sure_of_a = run.time_belief_reaches("A", 0.9).expect("b(A) reaches 0.9");
    assert!(
        sure_of_a < 2.0,
        "b(A) ≥ 0.9 at {sure_of_a} s, after the change of mind"
    );
    let change_s = 2.0;
    let b_up = run
        .ticks
        .iter()
        .find(|t| t.t > change_s && Run::belief(t, "B").is_some_and(|b| b >= 0.5))
        .expect("b(B) reaches 0.5")
        .t;
    // within 4 s, at the calibration point of the SPEC: about 2.9 s (± 0.4 s)
    let after_s = b_up - change_s;
    assert!(
        (after_s - 2.9).abs() <= 0.4,
        "b(B) ≥ 0.5 {after_s} s after the change, expected 2.9 ± 0.4 s"
    );
}

/// §6.5: a goal inside a closed room is indeterminate, shown so, and gets no mass.
#[test]
fn spec6_5_goal_in_a_closed_room_is_indeterminate() {
    let run = run("prediction_5_closed_room.toml");
    assert_beliefs_are_distributions(&run);
    // from the first tick with fields (the first), "inside" is null and "outside" has it all
    for t in &run.ticks {
        assert_eq!(t.belief.get("inside"), Some(&None), "t = {}", t.t);
        assert_eq!(Run::belief(t, "outside"), Some(1.0), "t = {}", t.t);
    }
    let said =
        run.events_where(|k| matches!(k, EventKind::GoalIndeterminate { id } if id == "inside"));
    assert_eq!(said.len(), 1, "one event says so");
}
