//! SPEC §10 fail-safes, closed loop, with times measured from the fault.

use wheelchair_schemas::InterventionKind;
use wheelchair_tests::{Run, scenario_path};

/// Joystick stream stale for more than 200 ms: the input reads as zero and the chair brakes to
/// rest; it drives on when samples return.
#[test]
fn spec10_joystick_dropout_brakes_to_rest_within_its_timeout_plus_braking() {
    let run = Run::file(&scenario_path("failsafe_joystick_dropout.toml"));
    let dropout_s = 2.0;
    let zeroed = run
        .ticks
        .iter()
        .find(|t| t.t >= dropout_s && t.cmd_user == [0.0, 0.0])
        .expect("the input goes to zero");
    let time_to_zero_s = zeroed.t - dropout_s;
    assert!(
        time_to_zero_s > 0.18 && time_to_zero_s <= 0.22,
        "input zeroed after {time_to_zero_s} s"
    );
    let rest = run
        .ticks
        .iter()
        .find(|t| t.t > zeroed.t && t.velocity[0].abs() < 1e-6)
        .expect("the chair comes to rest");
    // from ~0.56 m/s at the motors' 1 m/s² deceleration: 0.6 s; allow a tick of slack
    let time_to_rest_s = rest.t - dropout_s;
    assert!(
        time_to_rest_s <= 0.2 + 0.6 + 0.04,
        "at rest {time_to_rest_s} s after the dropout"
    );
    assert!(
        run.at(3.4).velocity[0].abs() < 1e-6,
        "held at rest during the dropout"
    );
    assert!(run.at(4.5).velocity[0] > 0.5, "drives on after it");
    assert_eq!(run.summary.collisions, 0);
}

fn assert_laser_fault_handled(name: &str) {
    let run = Run::file(&scenario_path(name));
    let fault_s = 2.0;
    // the last scan before the fault is at 1.9 s: stale (creep) once older than 0.3 s …
    let creep = run
        .ticks
        .iter()
        .find(|t| t.t >= fault_s && t.reason.as_deref() == Some("laser_stale"))
        .expect("creep");
    assert!(
        (creep.t - 2.2).abs() < 0.021,
        "{name}: creep from {} s",
        creep.t
    );
    for t in run
        .ticks
        .iter()
        .filter(|t| t.reason.as_deref() == Some("laser_stale"))
    {
        assert!(
            t.cmd_safe[0].abs() <= 0.1 + 1e-12,
            "{name}: {} m/s at {} s",
            t.cmd_safe[0],
            t.t
        );
        assert_eq!(t.intervention, InterventionKind::Slow);
    }
    // … and stop once older than 1 s
    let stop = run
        .ticks
        .iter()
        .find(|t| t.reason.as_deref() == Some("laser_lost"))
        .expect("stop");
    assert!(
        (stop.t - 2.9).abs() < 0.021,
        "{name}: stop from {} s",
        stop.t
    );
    assert!(
        run.at(3.5).velocity[0].abs() < 1e-6,
        "{name}: at rest without laser"
    );
    // scans return at 4.0 s: driving again
    assert_eq!(run.at(4.0).intervention, InterventionKind::None, "{name}");
    assert!(run.at(5.0).velocity[0] > 0.5, "{name}");
    assert_eq!(run.summary.collisions, 0);
}

/// Laser stale for more than 300 ms: creep at 0.1 m/s; more than 1 s: stop.
#[test]
fn spec10_laser_dropout_creeps_then_stops() {
    assert_laser_fault_handled("failsafe_laser_dropout.toml");
}

/// A frozen driver that re-sends its last scan with the old stamp is as stale as no scan.
#[test]
fn spec10_laser_freeze_is_treated_as_stale() {
    assert_laser_fault_handled("failsafe_laser_freeze.toml");
}
