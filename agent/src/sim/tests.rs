//! Closed-loop tests of the simulator with a stand-in controller that passes the user's command
//! straight to the motors (no emergency layer), so contacts really happen; and with the core's
//! controller for determinism.

use std::path::Path;

use wheelchair_core::config::Config;
use wheelchair_core::controller::{Inputs, Outputs};
use wheelchair_core::safety::emergency::{EmergencyDecision, Intervention};
use wheelchair_core::sensing::joystick::{Joystick, manual_command};
use wheelchair_schemas::{EventKind, RecordLine};

use super::*;
use crate::config_file::ConfigSource;
use crate::record::{JsonlWriter, MemoryRecorder};
use wheelchair_core::safety::failsafe::{JoystickHealth, LaserHealth, Watchdogs};
use wheelchair_core::supervisor::Mode;

/// What the stand-in saw on one tick.
#[derive(Debug, Clone)]
struct Seen {
    now_s: f64,
    joystick_stamp_s: Option<f64>,
    scan_stamp_s: Option<f64>,
    scan_min_range_m: Option<f64>,
    /// the pose the controller was given, and the sensor pose its scan came with
    pose: Pose,
    scan_pose: Option<Pose>,
}

/// `D(u)` straight to the motors, remembering its inputs.
#[derive(Debug)]
struct PassThrough {
    config: Config,
    tick: u64,
    seen: Vec<Seen>,
}

impl PassThrough {
    fn new(config: &Config) -> Self {
        Self {
            config: config.clone(),
            tick: 0,
            seen: Vec::new(),
        }
    }
}

impl ControlTick for PassThrough {
    fn step(&mut self, inputs: &Inputs) -> Outputs {
        self.tick += 1;
        self.seen.push(Seen {
            now_s: inputs.now_s,
            joystick_stamp_s: inputs.joystick.map(|j| j.stamp_s),
            scan_stamp_s: inputs.scan.as_ref().map(|s| s.stamp_s),
            scan_min_range_m: inputs
                .scan
                .as_ref()
                .map(|s| s.ranges.iter().copied().fold(f64::INFINITY, f64::min)),
            pose: inputs.pose,
            scan_pose: inputs.scan.as_ref().map(|s| s.sensor_pose),
        });
        let joystick = inputs.joystick.map_or(Joystick::CENTERED, |j| j.axes);
        let cmd = manual_command(
            joystick,
            self.config.joystick_dead_band,
            &self.config.robot.limits,
        );
        Outputs {
            tick: self.tick,
            pose: inputs.pose,
            joystick,
            cmd_user: cmd,
            cmd_assisted: cmd,
            cmd_safe: cmd,
            intervention: Intervention::None,
            reason: None,
            watchdogs: Watchdogs {
                joystick: JoystickHealth::Fresh,
                laser: LaserHealth::Fresh,
            },
            emergency: EmergencyDecision {
                command: cmd,
                ..EmergencyDecision::default()
            },
            mode: Mode::Manual,
            belief: Vec::new(),
            predicted_goal: None,
            assisted: None,
            leg: None,
            events: Vec::new(),
        }
    }
}

fn scenario(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../config/scenarios")
        .join(name);
    Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn config_for(s: &Scenario) -> Config {
    ConfigSource::built_in()
        .config_with_overrides(&s.config_overrides, &s.file)
        .expect("valid config")
}

fn grid_of(s: &Scenario) -> wheelchair_core::map::OccupancyGrid {
    match &s.map {
        MapSource::World(w) => rasterize(w).expect("world"),
        MapSource::Yaml(_) => panic!("tests use worlds"),
    }
}

fn pass_through(name: &str) -> Simulator<PassThrough> {
    let s = scenario(name);
    let config = config_for(&s);
    let grid = grid_of(&s);
    let controller = PassThrough::new(&config);
    Simulator::with_controller(s, config, grid, controller).expect("simulator")
}

fn run(sim: &mut Simulator<PassThrough>) -> MemoryRecorder {
    let mut rec = MemoryRecorder::default();
    sim.run(&mut rec).expect("run");
    rec
}

#[test]
fn clock_ticks_at_the_control_rate_until_the_duration() {
    let mut sim = pass_through("emergency_7a_open_room.toml");
    let rec = run(&mut sim);
    let ticks: Vec<_> = rec.ticks().collect();
    assert_eq!(ticks.len(), 500);
    for (k, t) in ticks.iter().enumerate() {
        assert_eq!(t.tick, k as u64 + 1);
        assert!((t.t - k as f64 * 0.02).abs() < 1e-12);
    }
    assert!(
        matches!(rec.lines.first(), Some(RecordLine::Event(e)) if matches!(e.kind, EventKind::Start { .. }))
    );
    let Some(RecordLine::Summary(summary)) = rec.lines.last() else {
        panic!("the summary is not last")
    };
    let s = &summary.summary;
    assert_eq!(
        (s.outcome.as_str(), s.ticks, s.collisions),
        ("duration", 500, 0)
    );
    assert!((s.time_s - 10.0).abs() < 1e-12);
    // full stick forward: 0.5 m while accelerating for 1 s, then 9 s at 1 m/s
    assert!((s.distance_m - 9.5).abs() < 1e-6, "{}", s.distance_m);
    assert!((s.final_pose[0] - 11.5).abs() < 1e-6);
}

/// SPEC §9 gap and true collision: without an emergency layer the chair drives into the wall
/// of case 1, stops dead at the contact and the contact is one collision however long the user
/// keeps pushing.
#[test]
fn driving_into_a_wall_is_one_collision_and_the_chair_stops_at_the_face() {
    let mut sim = pass_through("emergency_1_wall_ahead.toml");
    let rec = run(&mut sim);
    let s = &sim.summary().summary;
    assert_eq!(s.collisions, 1);
    assert!(s.collision_ticks > 100, "{}", s.collision_ticks);
    let first = rec.ticks().position(|t| t.collision).expect("a contact");
    // the face is 3.0 m ahead of the axle: the front (0.48) reaches it after 2.52 m, at
    // t = 1 + 2.02 s; the last free pose is within one physics step (1 cm) of the face
    let t_hit = rec.ticks().nth(first).map(|t| t.t).expect("tick");
    assert!((t_hit - 3.02).abs() < 0.03, "first contact at {t_hit}");
    let front_x = s.final_pose[0] + 0.48;
    assert!(front_x <= 5.0 && front_x > 4.99, "front at {front_x}");
    assert!(s.final_velocity.iter().all(|v| v.abs() < 1e-12));
    assert!(s.final_clearance_m < 0.01);
    let collisions: Vec<_> = rec
        .events()
        .filter(|e| matches!(&e.kind, EventKind::Collision { obstacle, .. } if obstacle == "map"))
        .collect();
    assert_eq!(collisions.len(), 1);
    // at the start the nearest obstacle is the border 1.66 m behind the rear (x = 0.1)
    let at_start = rec.ticks().next().map(|t| t.clearance_m).expect("tick");
    assert!((at_start - 1.66).abs() < 1e-9, "{at_start}");
    // then the wall ahead, approached at 1 m/s
    let at_2s = rec.ticks().nth(100).map(|t| t.clearance_m).expect("tick");
    assert!((at_2s - (5.0 - (2.0 + 1.5 + 0.48))).abs() < 1e-6, "{at_2s}");
}

/// SPEC §9 case 6 without the emergency layer: the crossing person and the chair do meet, so
/// the scenario tests something.
#[test]
fn the_crossing_pedestrian_meets_an_unchecked_chair() {
    let mut sim = pass_through("emergency_6_pedestrian_crossing.toml");
    let rec = run(&mut sim);
    let hit = rec
        .events()
        .find_map(|e| match &e.kind {
            EventKind::Collision { obstacle, .. } => Some((e.t, obstacle.clone())),
            _ => None,
        })
        .expect("a contact");
    assert_eq!(hit.1, "pedestrian");
    assert!(hit.0 > 3.5 && hit.0 < 4.6, "contact at {}", hit.0);
    // the laser saw the person: the nearest return fell well below the 4.5 m to the far wall
    let nearest = sim
        .controller
        .seen
        .iter()
        .filter(|s| s.now_s < hit.0)
        .filter_map(|s| s.scan_min_range_m)
        .fold(f64::INFINITY, f64::min);
    assert!(nearest < 0.6, "nearest return {nearest}");
}

/// SPEC §9 cases 2–5 without the layer: each scenario's obstacle is really in the way (the
/// wall ahead, the rotating corner, the box on the arc, the wall behind), and cases 7a/7b have
/// nothing in the way.
#[test]
fn each_emergency_scenario_has_its_obstacle_in_the_way() {
    for name in [
        "emergency_2_cannot_stop.toml",
        "emergency_3_rotation_corner.toml",
        "emergency_4_curved_arc.toml",
        "emergency_5_reverse_wall.toml",
    ] {
        let mut sim = pass_through(name);
        run(&mut sim);
        assert_eq!(sim.summary().summary.collisions, 1, "{name}");
    }
    for name in ["emergency_7a_open_room.toml", "emergency_7b_corridor.toml"] {
        let mut sim = pass_through(name);
        run(&mut sim);
        let s = &sim.summary().summary;
        assert_eq!(s.collisions, 0, "{name}");
        assert!(s.min_clearance_m > 0.6, "{name}: {}", s.min_clearance_m);
    }
    // the curved command is exactly (0.6, 0.4) through D(u)
    let mut sim = pass_through("emergency_4_curved_arc.toml");
    let out = sim.step();
    assert!((out.record.cmd_user[0] - 0.6).abs() < 1e-12);
    assert!((out.record.cmd_user[1] - 0.4).abs() < 1e-12);
}

#[test]
fn joystick_dropout_withholds_samples_during_its_window() {
    let mut sim = pass_through("failsafe_joystick_dropout.toml");
    let rec = run(&mut sim);
    for seen in &sim.controller.seen {
        let stamp = seen
            .joystick_stamp_s
            .expect("a sample was delivered at t = 0");
        if (2.0..3.5).contains(&seen.now_s) {
            assert!(
                (stamp - 1.98).abs() < 1e-12,
                "t {}: stamp {stamp}",
                seen.now_s
            );
        } else {
            assert!((stamp - seen.now_s).abs() < 1e-12, "t {}", seen.now_s);
        }
    }
    let faults: Vec<_> = rec
        .events()
        .filter_map(|e| match &e.kind {
            EventKind::FaultStart { fault } => Some((e.t, "start", fault.clone())),
            EventKind::FaultEnd { fault } => Some((e.t, "end", fault.clone())),
            _ => None,
        })
        .collect();
    assert_eq!(
        faults,
        vec![
            (2.0, "start", "joystick_dropout".to_string()),
            (3.5, "end", "joystick_dropout".to_string())
        ]
    );
}

#[test]
fn scans_arrive_every_laser_period_and_laser_dropout_withholds_them() {
    let mut sim = pass_through("failsafe_laser_dropout.toml");
    run(&mut sim);
    for (k, seen) in sim.controller.seen.iter().enumerate() {
        let laser_tick = k % 5 == 0;
        let dropped = (2.0..4.0).contains(&seen.now_s);
        match seen.scan_stamp_s {
            Some(stamp) => {
                assert!(laser_tick && !dropped, "t {}", seen.now_s);
                assert!((stamp - seen.now_s).abs() < 1e-12);
            }
            None => assert!(!laser_tick || dropped, "t {}: no scan", seen.now_s),
        }
    }
}

#[test]
fn laser_freeze_repeats_the_last_scan_with_its_old_stamp() {
    let mut sim = pass_through("failsafe_laser_freeze.toml");
    run(&mut sim);
    let seen = &sim.controller.seen;
    let frozen: Vec<_> = seen
        .iter()
        .filter(|s| (2.0..4.0).contains(&s.now_s))
        .filter_map(|s| s.scan_stamp_s.map(|stamp| (stamp, s.scan_min_range_m)))
        .collect();
    // 20 laser periods in [2.0, 4.0), all carrying the scan taken at 1.9 s
    assert_eq!(frozen.len(), 20);
    let at_1_9 = seen
        .iter()
        .find(|s| (s.now_s - 1.9).abs() < 1e-9)
        .and_then(|s| s.scan_min_range_m);
    for (stamp, range) in &frozen {
        assert!((stamp - 1.9).abs() < 1e-12, "stamp {stamp}");
        assert_eq!(*range, at_1_9);
    }
    let after = seen
        .iter()
        .find(|s| (s.now_s - 4.0).abs() < 1e-9)
        .and_then(|s| s.scan_stamp_s);
    assert_eq!(after, Some(4.0));
}

#[test]
fn success_ends_the_run_early() {
    let mut sim = pass_through("demo.toml");
    let rec = run(&mut sim);
    let s = &sim.summary().summary;
    assert!(s.success, "{s:?}");
    assert_eq!(s.outcome, "success");
    assert!(s.time_s < 12.0 && s.time_s > 7.0, "{}", s.time_s);
    assert_eq!(s.collisions, 0);
    // the chair passed through the 1.1 m door with the pedestrian in the next room
    assert!(
        s.min_clearance_m > 0.1 && s.min_clearance_m < 0.35,
        "{}",
        s.min_clearance_m
    );
    let kinds: Vec<_> = rec
        .events()
        .map(|e| match &e.kind {
            EventKind::Success { .. } => "success",
            EventKind::End { .. } => "end",
            EventKind::Start { .. } => "start",
            _ => "other",
        })
        .collect();
    assert_eq!(kinds, vec!["start", "success", "end"]);
}

#[test]
fn start_in_collision_is_refused_naming_the_key() {
    let mut s = scenario("emergency_1_wall_ahead.toml");
    s.chair.pose = Pose::new(4.8, 3.0, 0.0);
    let config = config_for(&s);
    let err = Simulator::new(s, config)
        .expect_err("overlaps the wall")
        .to_string();
    assert!(
        err.contains("emergency_1_wall_ahead.toml: `chair.start`"),
        "{err}"
    );
}

/// Byte-identical recordings from the same scenario and seed, with the core controller.
#[test]
fn the_same_scenario_writes_the_same_bytes() {
    let record = |name: &str| {
        let s = scenario(name);
        let config = config_for(&s);
        let mut sim = Simulator::new(s, config).expect("simulator");
        let mut w = JsonlWriter::new(Vec::new());
        sim.run(&mut w).expect("run");
        w.finish().expect("flush")
    };
    for name in ["demo.toml", "failsafe_laser_freeze.toml"] {
        let (a, b) = (record(name), record(name));
        assert!(!a.is_empty());
        assert!(a == b, "{name}: two runs differ");
    }
    // and with a moving chair
    let moving = || {
        let mut sim = pass_through("demo.toml");
        let mut w = JsonlWriter::new(Vec::new());
        sim.run(&mut w).expect("run");
        w.finish().expect("flush")
    };
    assert!(moving() == moving());
}

/// `[chair] odometry_drift`: the controller is given a pose that drifts from the true one as
/// the chair drives, deterministically per seed, with the scan placed at the odometry's pose
/// (its ranges still cast from the true pose); without the key it is the true pose.
#[test]
fn odometry_drift_gives_the_controller_a_drifting_pose() {
    let drive = |drift: Option<&str>, seed: u64| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../config/scenarios/emergency_7a_open_room.toml");
        let mut text = std::fs::read_to_string(&path).expect("scenario");
        text = text.replace("seed = 7", &format!("seed = {seed}"));
        if let Some(d) = drift {
            text = text.replace(
                "start_velocity = [0.0, 0.0]",
                &format!("start_velocity = [0.0, 0.0]\nodometry_drift = {d}"),
            );
        }
        let s = Scenario::from_toml(&text, &path).expect("valid");
        let config = config_for(&s);
        let grid = grid_of(&s);
        let controller = PassThrough::new(&config);
        let mut sim = Simulator::with_controller(s, config, grid, controller).expect("simulator");
        let mut truth = Vec::new();
        while !sim.is_finished() {
            truth.push(sim.chair().pose);
            sim.step();
        }
        let mount = sim.config().laser.mount;
        (truth, sim.controller().seen.clone(), mount)
    };
    let drift = Some("{ translation = 0.02, rotation = 0.01 }");
    let (truth, exact, _) = drive(None, 7);
    assert!(exact.iter().zip(&truth).all(|(s, p)| s.pose == *p));
    let (truth_drift, seen, mount) = drive(drift, 7);
    assert_eq!(
        truth, truth_drift,
        "drift does not change how the chair moves"
    );
    let last = seen.len() - 1;
    let error = seen[last].pose.distance_to(&truth[last]);
    let heading = (seen[last].pose.theta - truth[last].theta).abs();
    assert!(
        error > 1e-3 && heading > 1e-4,
        "drifted: {error} m, {heading} rad"
    );
    assert!(error < 1.0, "about 0.02·√9 m after 9 m: {error}");
    for (s, p) in seen.iter().zip(&truth) {
        if let Some(scan_pose) = s.scan_pose {
            let want = wheelchair_core::mapping::compose(&s.pose, &mount);
            assert!(
                scan_pose.distance_to(&want) < 1e-12,
                "{scan_pose:?} vs {want:?} at {p:?}"
            );
        }
    }
    let (_, again, _) = drive(drift, 7);
    assert!(
        again.iter().zip(&seen).all(|(a, b)| a.pose == b.pose),
        "seeded"
    );
    let (_, other, _) = drive(drift, 8);
    assert_ne!(
        other[last].pose, seen[last].pose,
        "another seed drifts otherwise"
    );
}
