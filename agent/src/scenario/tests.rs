//! Scenario parsing: every SPEC §16 key, and errors that name the file, the key and the problem.

use std::path::{Path, PathBuf};

use super::*;

const FILE: &str = "scenarios/test.toml";

/// Every key of SPEC §16 (with a `[world]`; `[map]` is tested separately).
const FULL: &str = r#"
name = "wall-ahead"
description = "Full forward toward a wall."
mode = "manual"
autonomous_goal = "door"
duration_s = 8.0
seed = 7

[world]
size_m = [12.0, 8.0]
resolution_m = 0.05
walls = [[[6.0, 0.0], [6.0, 8.0]]]
boxes = [{ center = [4.0, 2.0], size = [1.0, 0.6], yaw = 0.0 }]
polygons = [[[8.0, 1.0], [9.0, 1.0], [8.5, 2.0]]]

[chair]
start = [2.0, 4.0, 0.0]
start_velocity = [0.5, 0.1]

[[goals]]
id = "door"
pose = [9.0, 4.0, 0.0]

[[goals]]
id = "desk"
pose = [3.0, 6.0, 1.57]

[[pedestrians]]
path = [[5.0, 1.0], [5.0, 7.0]]
speed_mps = 1.0
radius_m = 0.25
loop = true

[[pedestrians]]
path = [[7.0, 1.0]]
speed_mps = 0.0

[driver]
kind = "script"
script = [{ t = 0.0, forward = 1.0, turn = 0.0 }, { t = 6.0, forward = 0.0, turn = -0.5 }]

[[faults]]
kind = "joystick_dropout"
from_s = 2.0
to_s = 3.5

[[faults]]
kind = "laser_freeze"
from_s = 4.0
to_s = 4.5

[success]
goal = "door"
position_tolerance_m = 0.3
heading_tolerance_rad = 0.5

[config.emergency]
enabled = false
"#;

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml(text, Path::new(FILE))
}

fn error(text: &str) -> String {
    parse(text).expect_err("should be refused").to_string()
}

/// `FULL` with one line replaced.
fn edited(from: &str, to: &str) -> String {
    assert!(FULL.contains(from), "test bug: `{from}` not in FULL");
    FULL.replacen(from, to, 1)
}

fn assert_names(err: &str, key: &str, problem: &str) {
    assert!(
        err.starts_with(&format!("{FILE}: `{key}`: ")),
        "expected file and key `{key}` first\n   got: {err}"
    );
    assert!(err.contains(problem), "expected `{problem}`\n   got: {err}");
}

#[test]
fn every_key_of_spec_16_is_read() {
    let s = parse(FULL).expect("valid");
    assert_eq!(s.file, PathBuf::from(FILE));
    assert_eq!(s.name, "wall-ahead");
    assert_eq!(s.description, "Full forward toward a wall.");
    assert_eq!(s.mode, Mode::Manual);
    assert_eq!(s.autonomous_goal.as_deref(), Some("door"));
    assert!((s.duration_s - 8.0).abs() < 1e-12);
    assert_eq!(s.seed, 7);
    let MapSource::World(world) = &s.map else {
        panic!("expected a world: {:?}", s.map)
    };
    assert_eq!(world.walls.len(), 1);
    assert_eq!(world.boxes.len(), 1);
    assert_eq!(world.polygons.len(), 1);
    assert_eq!(s.chair.pose, Pose::new(2.0, 4.0, 0.0));
    assert_eq!(s.chair.velocity, Twist::new(0.5, 0.1));
    assert_eq!(s.goals.len(), 2);
    assert_eq!(
        s.goal("desk").map(|g| g.pose),
        Some(Pose::new(3.0, 6.0, 1.57))
    );
    let p = &s.pedestrians[0];
    assert_eq!(p.path, vec![Point2::new(5.0, 1.0), Point2::new(5.0, 7.0)]);
    assert!((p.speed_mps - 1.0).abs() < 1e-12 && (p.radius_m - 0.25).abs() < 1e-12);
    assert!(p.looping);
    // defaults: radius 0.25 m, loop false, start 0 s
    let q = &s.pedestrians[1];
    assert!(!q.looping && (q.radius_m - 0.25).abs() < 1e-12 && q.start_s == 0.0);
    let DriverSpec::Script(script) = &s.driver else {
        panic!("expected a script: {:?}", s.driver)
    };
    assert_eq!(
        script,
        &vec![
            ScriptEntry {
                t_s: 0.0,
                axes: Joystick::new(1.0, 0.0)
            },
            ScriptEntry {
                t_s: 6.0,
                axes: Joystick::new(0.0, -0.5)
            }
        ]
    );
    assert_eq!(
        s.faults,
        vec![
            Fault {
                kind: FaultKind::JoystickDropout,
                from_s: 2.0,
                to_s: 3.5
            },
            Fault {
                kind: FaultKind::LaserFreeze,
                from_s: 4.0,
                to_s: 4.5
            }
        ]
    );
    let success = s.success.as_ref().expect("success");
    assert_eq!(success.goal, "door");
    assert_eq!(success.pose, Pose::new(9.0, 4.0, 0.0));
    assert!((success.heading_tolerance_rad - 0.5).abs() < 1e-12);
    assert_eq!(
        s.config_overrides
            .get("emergency")
            .and_then(|e| e.get("enabled"))
            .and_then(toml::Value::as_bool),
        Some(false)
    );
}

#[test]
fn defaults_of_optional_keys() {
    let s = parse(
        r#"
name = "minimal"
duration_s = 1.0
[world]
size_m = [4.0, 4.0]
[chair]
start = [2.0, 2.0, 0.0]
[[goals]]
id = "a"
pose = [3.0, 3.0, 0.0]
[success]
goal = "a"
"#,
    )
    .expect("valid");
    assert_eq!(s.mode, Mode::Manual);
    assert_eq!(s.seed, 0);
    assert_eq!(s.description, "");
    assert_eq!(s.chair.velocity, Twist::ZERO);
    assert_eq!(s.driver, DriverSpec::None);
    // autonomous_goal defaults to the first goal
    assert_eq!(s.autonomous_goal.as_deref(), Some("a"));
    let success = s.success.expect("success");
    assert!((success.position_tolerance_m - 0.3).abs() < 1e-12);
    assert!((success.heading_tolerance_rad - 0.3).abs() < 1e-12);
    assert!(s.config_overrides.is_empty());
}

#[test]
fn map_yaml_is_relative_to_the_scenario_file() {
    let text = edited(
        "[world]\nsize_m = [12.0, 8.0]\nresolution_m = 0.05\nwalls = [[[6.0, 0.0], [6.0, 8.0]]]\nboxes = [{ center = [4.0, 2.0], size = [1.0, 0.6], yaw = 0.0 }]\npolygons = [[[8.0, 1.0], [9.0, 1.0], [8.5, 2.0]]]\n",
        "[map]\nyaml = \"../maps/office.yaml\"\n",
    );
    let s = parse(&text).expect("valid");
    assert_eq!(
        s.map,
        MapSource::Yaml(PathBuf::from("scenarios/../maps/office.yaml"))
    );
}

#[test]
fn unknown_keys_are_named_with_their_path() {
    assert_names(
        &error(&edited("seed = 7", "seed = 7\ncolour = \"red\"")),
        "colour",
        "unknown field `colour`",
    );
    assert_names(
        &error(&edited(
            "start_velocity = [0.5, 0.1]",
            "start_velocity = [0.5, 0.1]\nspeed = 1",
        )),
        "chair.speed",
        "unknown field `speed`",
    );
    assert_names(
        &error(&edited(
            "speed_mps = 0.0",
            "speed_mps = 0.0\nname = \"bob\"",
        )),
        "pedestrians[1].name",
        "unknown field `name`",
    );
    assert_names(
        &error(&edited(
            "forward = 1.0, turn = 0.0 }",
            "forward = 1.0, yaw = 0.0 }",
        )),
        "driver.script[0].yaw",
        "unknown field `yaw`",
    );
    assert_names(
        &error(&edited(
            "resolution_m = 0.05",
            "resolution_m = 0.05\ndoors = []",
        )),
        "world.doors",
        "unknown field `doors`",
    );
    assert_names(
        &error(&edited(
            "size = [1.0, 0.6], yaw",
            "size = [1.0, 0.6], angle = 1.0, yaw",
        )),
        "world.boxes[0].angle",
        "unknown field `angle`",
    );
    assert_names(
        &error(&edited("enabled = false", "enable = false")),
        "config.emergency.enable",
        "unknown field `enable`",
    );
}

#[test]
fn wrong_types_and_values_are_named() {
    assert_names(
        &error(&edited("duration_s = 8.0", "duration_s = \"long\"")),
        "duration_s",
        "invalid type",
    );
    assert_names(
        &error(&edited("duration_s = 8.0", "duration_s = -1.0")),
        "duration_s",
        "must be > 0 s",
    );
    assert_names(
        &error(&edited("mode = \"manual\"", "mode = \"sport\"")),
        "mode",
        "unknown variant `sport`",
    );
    assert_names(
        &error(&edited("start = [2.0, 4.0, 0.0]", "start = [2.0, 4.0]")),
        "chair.start",
        "invalid length",
    );
    assert_names(
        &error(&edited("speed_mps = 1.0", "speed_mps = -1.0")),
        "pedestrians[0].speed_mps",
        "must be ≥ 0 m/s",
    );
    assert_names(
        &error(&edited("radius_m = 0.25", "radius_m = 0.0")),
        "pedestrians[0].radius_m",
        "must be > 0 m",
    );
    assert_names(
        &error(&edited(
            "{ t = 6.0, forward = 0.0",
            "{ t = 6.0, forward = 1.5",
        )),
        "driver.script[1].forward",
        "must be in [-1, 1]",
    );
    assert_names(
        &error(&edited("{ t = 6.0,", "{ t = 0.0,")),
        "driver.script[1].t",
        "must be after the previous entry",
    );
    assert_names(
        &error(&edited("kind = \"laser_freeze\"", "kind = \"laser_melt\"")),
        "faults[1].kind",
        "unknown variant `laser_melt`",
    );
    assert_names(
        &error(&edited("to_s = 3.5", "to_s = 1.0")),
        "faults[0].to_s",
        "must be after from_s = 2",
    );
    assert_names(
        &error(&edited("size = [1.0, 0.6]", "size = [1.0, 0.0]")),
        "world.boxes[0].size",
        "must be two finite numbers > 0 m",
    );
    assert_names(
        &error(&edited(
            "[success]\ngoal = \"door\"",
            "[success]\ngoal = \"kitchen\"",
        )),
        "success.goal",
        "no goal has the id `kitchen`",
    );
    assert_names(
        &error(&edited(
            "autonomous_goal = \"door\"",
            "autonomous_goal = \"attic\"",
        )),
        "autonomous_goal",
        "no goal has the id `attic`",
    );
    assert_names(
        &error(&edited("id = \"desk\"", "id = \"door\"")),
        "goals[1].id",
        "used by an earlier goal",
    );
    assert_names(
        &error(&edited("enabled = false", "enabled = 3")),
        "config.emergency.enabled",
        "invalid type",
    );
    assert_names(
        &error(&edited(
            "kind = \"script\"",
            "kind = \"script\"\ntremor = 0.3",
        )),
        "driver.tremor",
        "not a key of driver kind `script`",
    );
}

#[test]
fn map_known_false_senses_the_world_or_the_map_file_but_the_chair_starts_without_it() {
    // `[map] known = false` beside a `[world]`
    let s = parse(&edited("[world]", "[map]\nknown = false\n\n[world]")).expect("valid");
    assert_eq!(s.map_knowledge, MapKnowledge::Unknown);
    assert!(matches!(s.map, MapSource::World(_)), "{:?}", s.map);
    // with a map file
    let start = FULL.find("[world]").expect("world");
    let end = FULL.find("[chair]").expect("chair");
    let with_yaml = format!(
        "{}[map]\nyaml = \"../maps/office.yaml\"\nknown = false\n\n{}",
        &FULL[..start],
        &FULL[end..]
    );
    let s = parse(&with_yaml).expect("valid");
    assert_eq!(s.map_knowledge, MapKnowledge::Unknown);
    assert_eq!(
        s.map,
        MapSource::Yaml(PathBuf::from("scenarios/../maps/office.yaml"))
    );
    // known = true, and no key at all, is the known map
    let s = parse(&with_yaml.replace("known = false", "known = true")).expect("valid");
    assert_eq!(s.map_knowledge, MapKnowledge::Known);
    assert_eq!(
        parse(FULL).expect("valid").map_knowledge,
        MapKnowledge::Known
    );
    // nothing to sense
    let nothing = format!("{}[map]\nknown = false\n\n{}", &FULL[..start], &FULL[end..]);
    assert_names(&error(&nothing), "map.known", "needs a world to sense");
    // a wrong type, and a map file beside a world
    let wrong = edited("[world]", "[map]\nknown = \"no\"\n\n[world]");
    assert_names(&error(&wrong), "map.known", "expected a boolean");
    let both = edited(
        "[world]",
        "[map]\nknown = false\nyaml = \"m.yaml\"\n\n[world]",
    );
    assert_names(&error(&both), "map", "not both");
}

#[test]
fn map_and_world_are_exclusive_and_one_is_required() {
    let both = edited("[chair]", "[map]\nyaml = \"m.yaml\"\n\n[chair]");
    assert_names(&error(&both), "map", "not both");
    let start = FULL.find("[world]").expect("world");
    let end = FULL.find("[chair]").expect("chair");
    let neither = format!("{}{}", &FULL[..start], &FULL[end..]);
    assert_names(&error(&neither), "map", "missing");
}

#[test]
fn syntax_errors_name_the_file() {
    let err = error("name = \"x\"\nduration_s = = 1\n");
    assert!(err.starts_with(&format!("{FILE}: not valid TOML")), "{err}");
}

#[test]
fn unsupported_modes_and_drivers_are_refused_with_a_clear_message() {
    let collaborative = edited("mode = \"manual\"", "mode = \"collaborative\"");
    assert_eq!(
        Scenario::from_toml(&collaborative, Path::new(FILE))
            .expect("collaborative runs")
            .mode,
        Mode::Collaborative
    );
    let simulated = edited(
        "kind = \"script\"\nscript = [{ t = 0.0, forward = 1.0, turn = 0.0 }, { t = 6.0, forward = 0.0, turn = -0.5 }]",
        "kind = \"simulated\"\ngoal = \"door\"\ntremor = 0.3\ndelay_s = 0.3\ninattention = 0.2",
    );
    // simulated drivers run (sim::user), and their keys are validated
    let s = Scenario::from_toml(&simulated, Path::new(FILE)).expect("simulated runs");
    assert_eq!(
        s.driver,
        DriverSpec::Simulated(SimulatedDriverSpec {
            goal: "door".into(),
            tremor: 0.3,
            delay_s: 0.3,
            inattention: 0.2,
            reverse: false,
            tour: Vec::new(),
            change_of_mind: 0.0,
        })
    );
    let backward = simulated.replace("inattention = 0.2", "inattention = 0.2\nreverse = true");
    let s = Scenario::from_toml(&backward, Path::new(FILE)).expect("reverse runs");
    assert!(matches!(
        s.driver,
        DriverSpec::Simulated(SimulatedDriverSpec { reverse: true, .. })
    ));
    let touring = simulated.replace("inattention = 0.2", "inattention = 0.2\ntour = [\"door\"]");
    let s = Scenario::from_toml(&touring, Path::new(FILE)).expect("a tour runs");
    assert!(matches!(
        &s.driver,
        DriverSpec::Simulated(SimulatedDriverSpec { tour, .. }) if tour == &["door".to_string()]
    ));
    let lost = simulated.replace("inattention = 0.2", "inattention = 0.2\ntour = [\"moon\"]");
    let err = Scenario::parse(&lost, Path::new(FILE))
        .expect_err("unknown tour goal")
        .to_string();
    assert!(err.contains("driver.tour[0]"), "{err}");
    let fickle = simulated.replace(
        "inattention = 0.2",
        "inattention = 0.2\nchange_of_mind = 0.25",
    );
    let s = Scenario::from_toml(&fickle, Path::new(FILE)).expect("a change of mind runs");
    assert!(matches!(
        s.driver,
        DriverSpec::Simulated(SimulatedDriverSpec { change_of_mind, .. }) if change_of_mind == 0.25
    ));
    let bad = simulated.replace(
        "inattention = 0.2",
        "inattention = 0.2\nchange_of_mind = 2.0",
    );
    let err = Scenario::parse(&bad, Path::new(FILE))
        .expect_err("out of range")
        .to_string();
    assert_names(&err, "driver.change_of_mind", "must be in [0, 1]");
    let scripted = edited("turn = -0.5 }]", "turn = -0.5 }]\nchange_of_mind = 0.5");
    let err = Scenario::parse(&scripted, Path::new(FILE))
        .expect_err("not a script key")
        .to_string();
    assert_names(
        &err,
        "driver.change_of_mind",
        "not a key of driver kind `script`",
    );
    let bad = simulated.replace("inattention = 0.2", "inattention = 1.2");
    let err = Scenario::parse(&bad, Path::new(FILE))
        .expect_err("out of range")
        .to_string();
    assert_names(&err, "driver.inattention", "must be in [0, 1]");
    let bad = simulated.replace("goal = \"door\"\ntremor", "goal = \"moon\"\ntremor");
    let err = Scenario::parse(&bad, Path::new(FILE))
        .expect_err("unknown goal")
        .to_string();
    assert_names(&err, "driver.goal", "no goal has the id `moon`");
}

#[test]
fn load_names_a_missing_file() {
    let err = Scenario::load(Path::new("/nonexistent/s.toml"))
        .expect_err("missing")
        .to_string();
    assert!(err.starts_with("/nonexistent/s.toml: cannot read"), "{err}");
}

#[test]
fn every_shipped_scenario_loads() {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios");
    let mut count = 0;
    for entry in std::fs::read_dir(&folder).expect("scenarios folder") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "toml") {
            Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            count += 1;
        }
    }
    assert!(count >= 12, "only {count} scenarios");
}

#[test]
fn the_wst_table_is_parsed_and_checked() {
    let with = |table: &str| format!("{FULL}\n[wst]\n{table}\n");
    let s = Scenario::parse(
        &with(
            "task = 9\npass_within_s = 30.0\npass_max_stops = 2\npass_max_final_clearance_m = 0.2",
        ),
        Path::new(FILE),
    )
    .expect("valid [wst]");
    assert_eq!(
        s.wst,
        Some(WstSpec {
            task: 9,
            pass_within_s: 30.0,
            pass_max_stops: 2,
            pass_max_final_clearance_m: Some(0.2),
        })
    );
    let err = Scenario::parse(&with("task = 11\npass_within_s = 30.0"), Path::new(FILE))
        .expect_err("no task 11")
        .to_string();
    assert_names(&err, "wst.task", "1–10");
    let err = Scenario::parse(
        &with("task = 1\npass_within_s = 30.0\nbonus = 1"),
        Path::new(FILE),
    )
    .expect_err("unknown key")
    .to_string();
    assert!(err.contains("bonus"), "{err}");
}

#[test]
fn every_wst_scenario_loads_with_a_wst_table() {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/wst");
    let mut tasks = Vec::new();
    for entry in std::fs::read_dir(&folder).expect("wst folder") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            let wst = s
                .wst
                .unwrap_or_else(|| panic!("{}: no [wst]", path.display()));
            assert!(
                matches!(s.driver, DriverSpec::Simulated(_)),
                "{}",
                path.display()
            );
            tasks.push(wst.task);
        }
    }
    tasks.sort_unstable();
    assert_eq!(tasks, (1..=10).collect::<Vec<u8>>());
}

#[test]
fn odometry_drift_is_read_and_bad_rates_name_their_key() {
    let with = edited(
        "start_velocity = [0.5, 0.1]",
        "start_velocity = [0.5, 0.1]\nodometry_drift = { translation = 0.02, rotation = 0.01 }",
    );
    let s = parse(&with).expect("valid");
    let d = s.chair.odometry_drift.expect("drift");
    assert_eq!((d.translation, d.rotation), (0.02, 0.01));
    assert_eq!(parse(FULL).expect("valid").chair.odometry_drift, None);
    let bad = with.replace("translation = 0.02", "translation = -0.5");
    assert_names(
        &error(&bad),
        "chair.odometry_drift.translation",
        "must be in [0, 1] m per √m, got -0.5",
    );
    let bad = with.replace("rotation = 0.01", "rotation = nan");
    assert_names(
        &error(&bad),
        "chair.odometry_drift.rotation",
        "must be in [0, 1] rad per √m, got NaN",
    );
    let bad = with.replace("rotation = 0.01 }", "rotation = 0.01, scale = 2.0 }");
    let err = error(&bad);
    assert!(err.contains("scale") && err.contains(FILE), "{err}");
}
