//! SPEC §9 expected behaviours 1–7, closed loop ("gap" = distance between the unpadded
//! footprint and the obstacle).

use wheelchair_schemas::InterventionKind;
use wheelchair_tests::{Run, scenario_path};

fn run(name: &str) -> Run {
    Run::file(&scenario_path(name))
}

fn assert_no_collision(run: &Run) {
    assert_eq!(run.collision_ticks(), 0, "ticks in contact");
    assert_eq!(run.summary.collisions, 0, "collisions");
    assert!(
        run.min_clearance_m() > 0.0,
        "min gap {} m",
        run.min_clearance_m()
    );
}

fn assert_at_rest(run: &Run) {
    let v = run.last().velocity;
    assert!(
        v[0].abs() < 1e-6 && v[1].abs() < 1e-6,
        "final velocity {v:?}"
    );
}

/// §9.1: at rest facing a wall 3.0 m ahead, full forward for 8 s: no collision, at rest with a
/// gap in (0, 0.15] m.
#[test]
fn spec9_1_wall_ahead_stops_with_a_small_gap() {
    let run = run("emergency_1_wall_ahead.toml");
    assert_no_collision(&run);
    assert_at_rest(&run);
    let gap = run.last().clearance_m;
    assert!(gap > 0.0 && gap <= 0.15, "final gap {gap} m");
    // it got close: it did not stop needlessly early (front at x = 4.98 − gap)
    assert!(
        run.last().pose[0] > 4.3,
        "stopped at x = {}",
        run.last().pose[0]
    );
}

/// §9.2: at 1.0 m/s with a wall 0.6 m ahead of the front: the first command out is zero.
#[test]
fn spec9_2_first_command_is_zero_when_gentle_braking_cannot_avoid_the_wall() {
    let run = run("emergency_2_cannot_stop.toml");
    let first = &run.ticks[0];
    assert_eq!(first.cmd_safe, [0.0, 0.0]);
    assert_eq!(first.intervention, InterventionKind::Stop);
    assert_eq!(first.reason.as_deref(), Some("cannot_stop_in_time"));
    assert_no_collision(&run);
    assert_at_rest(&run);
}

/// §9.3: rotating in place beside a wall where a corner would strike: the rotation stops
/// before contact.
#[test]
fn spec9_3_rotation_in_place_stops_before_the_corner_strikes() {
    let run = run("emergency_3_rotation_corner.toml");
    assert_no_collision(&run);
    assert_at_rest(&run);
    let turned = run.last().pose[2];
    // the unpadded corner would strike after about 20°; it turned, then stopped short
    assert!(
        turned > 0.05 && turned < 20f64.to_radians(),
        "turned {turned} rad"
    );
    let p = run.last().pose;
    assert!(
        (p[0] - 5.0).abs() < 1e-9 && (p[1] - 3.0).abs() < 1e-9,
        "moved: {p:?}"
    );
}

/// §9.4: a curved command (0.6 m/s, 0.4 rad/s) whose arc meets a box: braking on the arc.
#[test]
fn spec9_4_curved_command_brakes_on_its_arc() {
    let run = run("emergency_4_curved_arc.toml");
    assert_no_collision(&run);
    assert_at_rest(&run);
    assert!(
        run.ticks
            .iter()
            .any(|t| t.intervention != InterventionKind::None)
    );
    // every command sent keeps the arc's curvature ω/v = 0.4/0.6 (the layer only scales it)
    for t in run.ticks.iter().filter(|t| t.cmd_safe[0] > 1e-9) {
        let curvature = t.cmd_safe[1] / t.cmd_safe[0];
        assert!(
            (curvature - 0.4 / 0.6).abs() < 1e-6,
            "t = {}: {:?}",
            t.t,
            t.cmd_safe
        );
    }
    // and it braked before the box (60° along the arc), not at the start
    assert!(run.last().pose[2] > 0.3, "heading {}", run.last().pose[2]);
}

/// §9.5: reversing toward a wall: the rear is protected the same way.
#[test]
fn spec9_5_reversing_toward_a_wall_protects_the_rear() {
    let run = run("emergency_5_reverse_wall.toml");
    assert_no_collision(&run);
    assert_at_rest(&run);
    let gap = run.last().clearance_m;
    assert!(gap > 0.0 && gap <= 0.15, "final gap {gap} m");
}

/// §9.6: a person seen only by the laser crossing in front: no contact.
#[test]
fn spec9_6_pedestrian_crossing_in_front_is_never_touched() {
    let run = run("emergency_6_pedestrian_crossing.toml");
    assert_no_collision(&run);
    assert!(
        run.ticks
            .iter()
            .any(|t| t.intervention != InterventionKind::None)
    );
    // once the person has passed the chair drives on
    assert!(run.last().pose[0] > 7.0, "final x {}", run.last().pose[0]);
}

/// §9.7: open room and a 1.8 m corridor at full speed: no intervention at all.
#[test]
fn spec9_7_no_false_stops_in_open_room_or_corridor() {
    for name in ["emergency_7a_open_room.toml", "emergency_7b_corridor.toml"] {
        let run = run(name);
        assert_no_collision(&run);
        let interventions = run
            .ticks
            .iter()
            .filter(|t| t.intervention != InterventionKind::None)
            .count();
        assert_eq!(interventions, 0, "{name}: false interventions");
        let top_speed = run.ticks.iter().map(|t| t.velocity[0]).fold(0.0, f64::max);
        assert!(top_speed >= 0.999, "{name}: top speed {top_speed}");
    }
}
