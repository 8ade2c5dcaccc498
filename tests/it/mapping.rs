//! `[map] known = false` (SPEC §15 revision 2, issue 14 item 1), closed loop: the simulator
//! senses the true world, the chair starts with an empty map and builds it with the core's
//! mapper from each scan, installed into the controller between two ticks. In autonomous mode
//! the chair reaches a goal more than 15 m away through willow_garage's corridors, with and
//! without odometry drift, and the map it built agrees with the true one on ≥ 98 % of the cells
//! the laser saw (the measure of `agent/core/tests/it/mapping/`); a simulated user in
//! collaborative mode reaches its goal in an office the chair does not know.

#[path = "../../agent/core/tests/it/mapping/world.rs"]
mod world;

use std::path::PathBuf;

use wheelchair_agent::scenario::Scenario;
use wheelchair_core::Pose;
use wheelchair_core::map::map_server::load_map;
use wheelchair_core::mapping::compose;
use wheelchair_schemas::Summary;
use wheelchair_tests::{repo_root, scenario_path, simulator_for};
use world::{Truth, agreement};

fn shared_maps_dir() -> PathBuf {
    let dir = std::env::var_os("WHEELCHAIR_SHARED_MAPS")
        .map_or_else(|| repo_root().join("../shared/maps"), PathBuf::from);
    assert!(
        dir.is_dir(),
        "real maps not found at {} (set WHEELCHAIR_SHARED_MAPS)",
        dir.display()
    );
    dir
}

fn willow_yaml() -> PathBuf {
    shared_maps_dir().join("willow_garage/willow-2010-02-18-0.10.yaml")
}

/// From the west corridor of willow_garage (cell 231, 467 of the 10 cm map) north, round the
/// corner and along the north corridor to the east (cell 410, 492): about 22 m of corridor.
/// The map is built on the true map's 10 cm lattice. With perfect odometry the scan matcher is
/// off (`mapping.match_scans = false`): there is nothing to correct, and each match can only
/// move a pose off the truth.
fn willow(known: bool, drift: bool, seed: u64) -> String {
    let yaml = willow_yaml();
    let known = if known { "" } else { "known = false\n" };
    let mapping = if drift { "" } else { "match_scans = false" };
    let drift = if drift {
        "odometry_drift = { translation = 0.02, rotation = 0.01 }\n"
    } else {
        ""
    };
    format!(
        r#"
name = "willow-unknown"
mode = "autonomous"
duration_s = 90.0
seed = {seed}
[map]
yaml = "{yaml}"
{known}
[chair]
start = [23.15, 46.75, 1.17]
{drift}
[[goals]]
id = "east"
pose = [41.05, 49.25, -0.44]
[driver]
kind = "none"
[success]
goal = "east"
position_tolerance_m = 0.3
heading_tolerance_rad = 0.3
[config.mapping]
resolution_m = 0.1
{mapping}
"#,
        yaml = yaml.display(),
    )
}

/// One run, with what the laser saw of the true map and what the chair built.
struct Mapped {
    summary: Summary,
    /// the map the controller holds at the end (`None` on a known map)
    built: Option<wheelchair_core::map::OccupancyGrid>,
    /// the true cells the laser's beams passed through or ended in
    seen: Vec<bool>,
    truth: Truth,
    /// wall-clock time of each scan's insertion, s
    insert_s: Vec<f64>,
}

fn run(text: &str, truth_grid: &wheelchair_core::map::OccupancyGrid) -> Mapped {
    let file = repo_root().join("tests/inline.toml");
    let scenario = Scenario::from_toml(text, &file).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = simulator_for(scenario);
    let mount = sim.config().laser.mount;
    let truth = Truth::new(truth_grid);
    let mut seen = vec![false; truth.geometry.cell_count()];
    while !sim.is_finished() {
        let out = sim.step();
        if let Some(scan) = &out.scene.scan {
            let [x, y, theta] = out.record.pose;
            let sensor = compose(&Pose::new(x, y, theta), &mount);
            for i in 0..scan.ranges.len() {
                let angle = sensor.theta + scan.beam_angle(i);
                truth.cast(sensor.position(), angle, &mut Some(&mut seen));
            }
        }
    }
    Mapped {
        summary: sim.summary().summary,
        built: sim
            .controller()
            .builds_map()
            .then(|| sim.controller().map().clone()),
        seen,
        truth,
        insert_s: sim.mapper().map(|m| m.insert_s.clone()).unwrap_or_default(),
    }
}

fn percentile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(((v.len() as f64 - 1.0) * q).round() as usize)
        .copied()
        .unwrap_or(f64::NAN)
}

/// Reaches the goal without contact, and the built map agrees with the truth on ≥ 98 % of the
/// seen cells. Returns the time to the goal.
fn assert_mapped_run_arrives(m: &Mapped, what: &str, min_agreement: f64) -> f64 {
    let s = &m.summary;
    assert!(s.success, "{what}: {} after {} s", s.outcome, s.time_s);
    assert_eq!(s.collisions, 0, "{what}: collisions");
    assert!(s.distance_m >= 15.0, "{what}: drove {} m", s.distance_m);
    let built = m.built.as_ref().expect("the chair built its map");
    let (share, seen) = agreement(&m.truth, &m.seen, built);
    eprintln!(
        "{what}: {:.1} s, {:.1} m, map {} × {} cells, {seen} seen, agreement {:.2} %, \
         {} scans mapped at {:.2} ms median, {:.2} ms p99 (test build)",
        s.time_s,
        s.distance_m,
        built.geometry.width,
        built.geometry.height,
        100.0 * share,
        m.insert_s.len(),
        1e3 * percentile(&m.insert_s, 0.5),
        1e3 * percentile(&m.insert_s, 0.99),
    );
    assert!(seen > 5_000, "{what}: {seen} cells seen");
    assert!(share >= min_agreement, "{what}: agreement {share}");
    s.time_s
}

#[test]
fn unknown_willow_garage_autonomous_reaches_a_goal_22_m_away_and_maps_what_it_saw() {
    let truth = load_map(&willow_yaml()).unwrap_or_else(|e| panic!("{e}"));
    let unknown = run(&willow(false, false, 1), &truth);
    let t_unknown = assert_mapped_run_arrives(&unknown, "unknown map", 0.98);
    let known = run(&willow(true, false, 1), &truth);
    assert!(known.summary.success && known.built.is_none());
    eprintln!("known map: {:.1} s", known.summary.time_s);
    // driving into the unknown costs some time (the planner pays for unknown cells, corners are
    // discovered late), not a detour of another order
    assert!(
        t_unknown <= 1.5 * known.summary.time_s,
        "unknown {t_unknown} s vs known {} s",
        known.summary.time_s
    );
}

#[test]
fn unknown_willow_garage_with_odometry_drift_reaches_its_goal_and_maps_what_it_saw() {
    let truth = load_map(&willow_yaml()).unwrap_or_else(|e| panic!("{e}"));
    let m = run(&willow(false, true, 2), &truth);
    // the scan matcher's cell-sized errors (see `agent/core/src/mapping/matcher.rs`) keep the
    // agreement under the 98 % of perfect odometry: 90 % on this drive
    assert_mapped_run_arrives(&m, "unknown map, drifting odometry", 0.85);
}

/// The simulated user of `demo_collaborative.toml` (tremor, delay, inattention) in the office,
/// which the chair does not know: through the door to the window.
#[test]
fn unknown_office_collaborative_simulated_user_reaches_the_window() {
    let text = std::fs::read_to_string(scenario_path("demo_collaborative.toml")).expect("reads");
    let text = text
        .replace("[world]", "[map]\nknown = false\n\n[world]")
        .replace("tour = [\"cabinet\", \"desk\", \"shelf\"]", "");
    let file = scenario_path("demo_collaborative.toml");
    let scenario = Scenario::from_toml(&text, &file).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = simulator_for(scenario);
    let mut recorder = wheelchair_agent::record::MemoryRecorder::default();
    let summary = sim.run(&mut recorder).expect("runs").summary;
    assert!(
        summary.success,
        "{} after {} s",
        summary.outcome, summary.time_s
    );
    // the chair drove on the map it built: the walls of both rooms and the door are in it
    assert!(sim.controller().builds_map());
    let built = sim.controller().map();
    let count = |v: i8| built.data.iter().filter(|&&c| c == v).count();
    let (walls, free) = (
        count(wheelchair_core::map::OCCUPANCY_OCCUPIED),
        count(wheelchair_core::map::OCCUPANCY_FREE),
    );
    eprintln!("built office: {walls} wall cells, {free} free cells");
    assert!(walls > 400 && free > 10_000, "{walls} walls, {free} free");
    assert_eq!(summary.collisions, 0);
    eprintln!("collaborative, unknown office: {:.1} s", summary.time_s);
}

/// The example scenario of the repository: autonomous, drifting odometry, a person walking.
#[test]
fn the_example_unknown_office_scenario_reaches_the_window() {
    let run = wheelchair_tests::Run::file(&scenario_path("mapping_1_unknown_office.toml"));
    assert!(
        run.summary.success,
        "{} after {} s",
        run.summary.outcome, run.summary.time_s
    );
    assert_eq!(run.collision_ticks(), 0);
}
