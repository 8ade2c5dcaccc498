//! SPEC §7 expected behaviours 1–4, closed loop.

use wheelchair_agent::scenario::{Mode, Scenario};
use wheelchair_tests::{Run, scenario_path};

/// §7.1: one goal 3 m ahead and 2 m left, the user pushes straight forward only: the chair
/// turns toward the goal and comes within 0.5 m of it in collaborative mode; in manual mode it
/// drives straight past.
#[test]
fn spec7_1_collaborative_turns_to_the_goal_manual_drives_past() {
    let path = scenario_path("assistance_1_pull_toward_goal.toml");
    let closest = |run: &Run| {
        run.ticks
            .iter()
            .map(|t| (t.pose[0] - 5.0).hypot(t.pose[1] - 4.0))
            .fold(f64::INFINITY, f64::min)
    };
    let collaborative = Run::file(&path);
    assert!(
        collaborative.ticks.iter().all(|t| t.joystick[1] == 0.0),
        "the user never steers"
    );
    let d = closest(&collaborative);
    assert!(d <= 0.5, "collaborative: closest approach {d} m");

    let mut scenario = Scenario::load(&path).expect("scenario");
    scenario.mode = Mode::Manual;
    let manual = Run::scenario(scenario);
    let d = closest(&manual);
    assert!(
        (d - 2.0).abs() < 0.01,
        "manual: closest approach {d} m (straight past)"
    );
    assert_eq!(manual.last().pose[1], 2.0, "manual keeps the line");
}

/// §7.2: two goals symmetric about the heading, equal belief: the command stays close to the
/// user's.
#[test]
fn spec7_2_symmetric_goals_keep_the_users_command() {
    let run = Run::file(&scenario_path("assistance_2_symmetric_goals.toml"));
    for t in &run.ticks {
        let [v, w] = t.cmd_assisted;
        assert!(
            (v - t.cmd_user[0]).abs() < 0.03,
            "t = {}: v {v} vs {}",
            t.t,
            t.cmd_user[0]
        );
        // full turn authority is 0.8 rad/s; symmetric goals leave at most a small ripple
        assert!(w.abs() < 0.1, "t = {}: turning at {w} rad/s", t.t);
    }
    let y = run.last().pose[1];
    assert!((y - 5.0).abs() < 0.05, "drifted to y = {y}");
}

/// §7.3: the user lets go: the chair comes to rest within its braking distance and stays.
#[test]
fn spec7_3_letting_go_stops_the_chair_within_its_braking_distance() {
    let run = Run::file(&scenario_path("assistance_3_let_go.toml"));
    let release = run.at(3.0);
    let v0: f64 = release.velocity[0];
    let braking_distance_m = v0 * v0 / (2.0 * 0.5);
    let travelled = run.last().pose[0] - release.pose[0];
    assert!(
        travelled <= braking_distance_m,
        "{travelled} m after letting go at {v0} m/s"
    );
    assert!(
        run.ticks
            .iter()
            .filter(|t| t.t >= 3.0)
            .all(|t| t.cmd_assisted == [0.0, 0.0])
    );
    assert!(run.last().velocity[0].abs() < 1e-9);
}

/// §7.4: a box on the straight line to the goal: around it without a collision and without
/// stopping in front of it.
#[test]
fn spec7_4_drives_around_a_box_without_collision_or_stall() {
    let run = Run::file(&scenario_path("assistance_4_box_in_the_way.toml"));
    assert_eq!(run.collision_ticks(), 0);
    assert!(
        run.summary.success,
        "did not reach the goal: {:?}",
        run.summary.final_pose
    );
    // after getting going, never (nearly) at rest before reaching the goal
    let slowest = run
        .ticks
        .iter()
        .filter(|t| t.t > 1.5)
        .map(|t| t.velocity[0])
        .fold(f64::INFINITY, f64::min);
    assert!(slowest > 0.2, "stalled: slowest {slowest} m/s");
    assert!(
        run.ticks.iter().all(|t| t.joystick[1] == 0.0),
        "the user never steers"
    );
}
