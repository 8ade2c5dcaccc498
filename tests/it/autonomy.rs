//! SPEC §8 autonomous driving (revision 2), closed loop: regulated speed (no hard stop in a
//! static world), arrival within 0.1 m and 0.1 rad, docking at furniture, reversing.

use wheelchair_schemas::{EventKind, InterventionKind};
use wheelchair_tests::{Run, scenario_path};

/// Arrival within `position_m` and `heading_rad` of `goal` at the end, and the `goal_reached`
/// event told only once the chair was within them.
fn assert_arrived(run: &Run, goal: &str, target: [f64; 3], position_m: f64, heading_rad: f64) {
    let [x, y, th] = run.last().pose;
    let d = (x - target[0]).hypot(y - target[1]);
    let e = wheelchair_core::geometry::angle_diff(target[2], th).abs();
    assert!(
        d <= position_m && e <= heading_rad,
        "final pose {:?}: {d:.3} m and {e:.3} rad from the goal",
        run.last().pose
    );
    let reached = run
        .events_where(|k| matches!(k, EventKind::GoalReached { id } if id == goal))
        .first()
        .map(|e| e.t)
        .expect("goal_reached told");
    let at = run.at(reached + 0.02).pose;
    let d = (at[0] - target[0]).hypot(at[1] - target[1]);
    assert!(
        d <= position_m + 0.01,
        "told reached {d:.3} m from the goal"
    );
}

fn hard_stop_ticks(run: &Run) -> usize {
    run.ticks
        .iter()
        .filter(|t| t.intervention == InterventionKind::Stop)
        .count()
}

/// Round a box on the straight line to the goal: no hard stop, no contact, arrival within
/// 0.1 m and 0.1 rad.
#[test]
fn spec8_autonomous_round_a_box_without_a_hard_stop_arrives_within_0_1_m() {
    let run = Run::file(&scenario_path("autonomy_1_round_a_box.toml"));
    assert_eq!(run.collision_ticks(), 0);
    assert_eq!(hard_stop_ticks(&run), 0, "the emergency layer braked hard");
    assert_arrived(&run, "goal", [10.0, 4.2, 0.3], 0.1, 0.1);
    assert!(run.last().velocity[0].abs() < 1e-3, "at rest at the end");
}

/// Docking at a desk (the goal inside the inflation radius): the footprint's front ends within
/// 0.1 m of the desk's edge, without contact and without a hard stop.
#[test]
fn spec8_docking_at_a_desk_ends_with_the_front_within_0_1_m_of_the_edge() {
    let run = Run::file(&scenario_path("autonomy_2_dock_at_a_desk.toml"));
    assert_eq!(run.collision_ticks(), 0);
    assert_eq!(hard_stop_ticks(&run), 0, "the emergency layer braked hard");
    let [x, y, th] = run.last().pose;
    // the middle of the footprint's front edge, 0.48 m ahead of the axle
    let front = (x + 0.48 * th.cos(), y + 0.48 * th.sin());
    let gap = 5.2 - front.1;
    assert!(
        gap > 0.0 && gap <= 0.1,
        "front {gap:.3} m from the desk's edge (final pose {:?})",
        run.last().pose
    );
    assert!((front.0 - 5.0).abs() <= 0.1, "front at x = {:.3}", front.0);
    assert!(
        !run.events_where(|k| matches!(k, EventKind::GoalReached { id } if id == "desk"))
            .is_empty(),
        "docked, and told so"
    );
}

/// A goal straight behind, facing the same way, is backed onto: the chair never drives forward
/// faster than a creep, and arrives within 0.1 m and 0.1 rad.
#[test]
fn spec8_a_goal_behind_is_backed_onto() {
    let run = Run::file(&scenario_path("autonomy_3_goal_behind.toml"));
    assert_eq!(run.collision_ticks(), 0);
    let fastest_forward = run
        .ticks
        .iter()
        .map(|t| t.cmd_safe[0])
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        fastest_forward <= 0.1,
        "drove forward at {fastest_forward} m/s"
    );
    let slowest = run
        .ticks
        .iter()
        .map(|t| t.cmd_safe[0])
        .fold(f64::INFINITY, f64::min);
    assert!(slowest < -0.3, "backed at {slowest} m/s at most");
    assert_arrived(&run, "behind", [3.5, 3.0, 0.0], 0.1, 0.1);
}
