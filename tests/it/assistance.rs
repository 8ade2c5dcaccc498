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

/// §7 arbitration (revision 2): a user holding a steady line toward one of two goals is not
/// swung toward the middle while the belief is spread — the heading never leaves the user's
/// line by more than 10°, and while no goal holds 0.7 of the belief the assisted turn is the
/// user's — and the belief is no slower to concentrate than in manual mode on the same input
/// (+ 0.5 s).
#[test]
fn spec7_a_clear_user_is_not_swung_toward_the_middle() {
    let path = scenario_path("assistance_5_clear_user_two_goals.toml");
    let line = 30f64.to_radians();
    let collaborative = Run::file(&path);
    assert!(
        collaborative.ticks.iter().all(|t| t.joystick == [1.0, 0.0]),
        "the user never corrects"
    );
    let (worst_t, worst) = collaborative
        .ticks
        .iter()
        .map(|t| (t.t, wrapped(t.pose[2] - line).abs()))
        .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    assert!(
        worst <= 10f64.to_radians(),
        "heading {:.1}° off the user's line at {worst_t:.2} s",
        worst.to_degrees()
    );
    // while the belief is spread the assistance has no authority over the goals: the assisted
    // command is the user's (full authority there swings the chair 9° toward the middle)
    let spread: Vec<_> = collaborative
        .ticks
        .iter()
        .filter(|t| t.belief.values().flatten().all(|&b| b < 0.7))
        .collect();
    assert!(spread.len() >= 25, "the belief concentrated within 0.5 s");
    for t in spread {
        assert!(
            (t.cmd_assisted[1] - t.cmd_user[1]).abs() <= 0.05,
            "t = {:.2} s, belief {:?}: assisted turn {:.3} rad/s, the user's {:.3}",
            t.t,
            t.belief,
            t.cmd_assisted[1],
            t.cmd_user[1]
        );
    }
    let mut scenario = Scenario::load(&path).expect("scenario");
    scenario.mode = Mode::Manual;
    let manual = Run::scenario(scenario);
    let t_manual = manual
        .time_belief_reaches("left", 0.9)
        .expect("manual: b(left) ≥ 0.9");
    let t_collaborative = collaborative
        .time_belief_reaches("left", 0.9)
        .expect("collaborative: b(left) ≥ 0.9");
    assert!(
        t_collaborative <= t_manual + 0.5,
        "b(left) ≥ 0.9 at {t_collaborative:.2} s collaborative, {t_manual:.2} s manual"
    );
}

/// §7 feasible candidates (revision 2): a user pushing forward and right 6 cm from a table,
/// toward a goal reached by going round it, is got moving within 1 s (backing off or turning
/// first) and moving toward the goal within 3 s (the geodesic distance to it falling by 2 cm
/// or more over 0.2 s), never touches the table, and gets there.
#[test]
fn spec7_a_user_pushing_into_a_table_is_got_moving_toward_the_goal() {
    let path = scenario_path("assistance_6_pushing_into_a_table.toml");
    let scenario = Scenario::load(&path).expect("scenario");
    let distance = wheelchair_tests::geodesic_to(&scenario, "beyond");
    let run = Run::scenario(scenario);
    assert_eq!(run.collision_ticks(), 0, "touched the table");
    let start = run.ticks[0].pose;
    let moved_at = run
        .ticks
        .iter()
        .find(|t| {
            (t.pose[0] - start[0]).hypot(t.pose[1] - start[1]) > 0.01
                || (t.pose[2] - start[2]).abs() > 0.02
        })
        .map(|t| t.t);
    assert!(
        moved_at.is_some_and(|t| t <= 1.0),
        "the chair stood still until {moved_at:?} s while the user pushed"
    );
    // ticks are 20 ms apart: 10 ticks = 0.2 s
    let toward_at = run
        .ticks
        .windows(11)
        .find(|w| {
            let d = |t: &wheelchair_schemas::TickRecord| distance([t.pose[0], t.pose[1]]);
            d(&w[0]) - d(&w[10]) >= 0.02
        })
        .map(|w| w[0].t);
    assert!(
        toward_at.is_some_and(|t| t <= 3.0),
        "moving toward the goal only from {toward_at:?} s"
    );
    assert!(
        run.summary.success,
        "did not get round the table: final pose {:?}",
        run.summary.final_pose
    );
    // the emergency layer's hard stops are the exception, not the way the chair got going
    assert!(
        run.summary.interventions.stop <= 1,
        "{} hard stops",
        run.summary.interventions.stop
    );
}

fn wrapped(a: f64) -> f64 {
    wheelchair_core::geometry::normalize_angle(a)
}
