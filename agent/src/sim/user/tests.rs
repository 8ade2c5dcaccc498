//! Tests of the whole user: construction, delay, determinism, and closed loop through the real
//! simulator and controller in manual mode (SPEC §14).

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use wheelchair_core::config::Config;
use wheelchair_core::geometry::Pose;
use wheelchair_core::map::world::{WorldSpec, rasterize};

use super::*;
use crate::config_file::ConfigSource;
use crate::scenario::{Goal, Scenario};
use crate::sim::Simulator;

fn open_grid() -> wheelchair_core::map::OccupancyGrid {
    let spec: WorldSpec =
        toml::from_str("size_m = [12.0, 8.0]\nresolution_m = 0.05").expect("world spec");
    rasterize(&spec).expect("world")
}

fn spec(tremor: f64, delay_s: f64, inattention: f64) -> SimulatedDriverSpec {
    SimulatedDriverSpec {
        goal: "door".into(),
        tremor,
        delay_s,
        inattention,
        reverse: false,
        tour: Vec::new(),
    }
}

fn goals() -> Vec<Goal> {
    vec![Goal {
        id: "door".into(),
        pose: Pose::new(10.0, 6.0, 0.0),
    }]
}

fn user(s: &SimulatedDriverSpec) -> SimulatedUser {
    let grid = open_grid();
    let config = Config::default();
    let goals = goals();
    let world = DriverWorld {
        grid: &grid,
        goals: &goals,
        config: &config,
    };
    SimulatedUser::new(s, &world).expect("user")
}

/// The stick over a fixed sequence of perceived states: the chair sits at (2, 2) facing east
/// until 1 s, then is placed facing north-west (the goal is now on its right).
fn responses(user: &mut SimulatedUser, seed: u64, ticks: usize) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..ticks)
        .map(|k| {
            let t = k as f64 * 0.02;
            let theta = if t < 1.0 { 0.0 } else { 2.3 };
            let chair = ChairState {
                pose: Pose::new(2.0, 2.0, theta),
                ..ChairState::default()
            };
            user.axes_at(t, &chair, &mut rng).as_array()
        })
        .collect()
}

#[test]
fn a_goal_that_is_not_in_the_world_is_named() {
    let grid = open_grid();
    let config = Config::default();
    let goals = goals();
    let world = DriverWorld {
        grid: &grid,
        goals: &goals,
        config: &config,
    };
    let mut s = spec(0.0, 0.0, 0.0);
    s.goal = "moon".into();
    let err = SimulatedUser::new(&s, &world).expect_err("unknown goal");
    assert!(err.contains("`moon`") && err.contains("`door`"), "{err}");
}

#[test]
fn the_delay_shifts_the_response_by_delay_s() {
    let prompt = responses(&mut user(&spec(0.0, 0.0, 0.0)), 1, 200);
    let late = responses(&mut user(&spec(0.0, 0.3, 0.0)), 1, 200);
    // 0.3 s = 15 ticks: the late user's stick is the prompt one's, 15 ticks later
    for k in 15..200 {
        for axis in 0..2 {
            assert!(
                (late[k][axis] - prompt[k - 15][axis]).abs() < 1e-9,
                "tick {k} axis {axis}: late {:?}, prompt {:?}",
                late[k],
                prompt[k - 15]
            );
        }
    }
    // and the response to the turn at 1 s really comes 0.3 s later
    let first_right = |s: &[[f64; 2]]| s.iter().position(|a| a[1] < -0.05);
    assert_eq!(first_right(&prompt).map(|k| k + 15), first_right(&late));
    let k = first_right(&prompt);
    assert!(
        k.is_some_and(|k| (50..58).contains(&k)),
        "first turn right at tick {k:?}"
    );
}

#[test]
fn the_user_is_deterministic_for_a_seed() {
    let s = spec(0.5, 0.2, 0.3);
    let a = responses(&mut user(&s), 7, 500);
    let b = responses(&mut user(&s), 7, 500);
    assert_eq!(a, b);
    assert_ne!(a, responses(&mut user(&s), 8, 500));
}

#[test]
fn on_the_secondary_task_the_stick_holds_the_last_intention() {
    let mut u = user(&spec(0.0, 0.0, 0.5));
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut away_ticks = 0;
    let mut held_intent = None;
    for k in 0..3000 {
        // the chair turns on the spot under the user's nose
        let chair = ChairState {
            pose: Pose::new(2.0, 2.0, k as f64 * 0.01),
            ..ChairState::default()
        };
        u.axes_at(k as f64 * 0.02, &chair, &mut rng);
        if u.is_attending() {
            held_intent = None;
        } else {
            away_ticks += 1;
            let intent = *held_intent.get_or_insert(u.intent());
            assert_eq!(
                u.intent(),
                intent,
                "tick {k}: the intention moved while away"
            );
        }
    }
    assert!(away_ticks > 300, "away {away_ticks} of 3000 ticks");
}

/// A manual-mode scenario with a simulated user in the open 12 m × 8 m world.
fn scenario(tremor: f64, delay_s: f64, inattention: f64, seed: u64) -> Scenario {
    let text = format!(
        "name = \"user-open-world\"\nmode = \"manual\"\nduration_s = 40.0\nseed = {seed}\n\
         [world]\nsize_m = [12.0, 8.0]\nresolution_m = 0.05\n\
         [chair]\nstart = [2.0, 2.0, 0.0]\n\
         [[goals]]\nid = \"door\"\npose = [10.0, 6.0, 0.0]\n\
         [driver]\nkind = \"simulated\"\ngoal = \"door\"\ntremor = {tremor}\n\
         delay_s = {delay_s}\ninattention = {inattention}\n"
    );
    Scenario::from_toml(&text, Path::new("user-open-world.toml")).expect("scenario")
}

/// Runs a scenario; returns the time the chair first came within `within_m` of the goal (if it
/// did), the closest approach and the collisions.
fn drive(s: Scenario, within_m: f64) -> (Option<f64>, f64, u64) {
    let config = ConfigSource::built_in()
        .config_with_overrides(&s.config_overrides, &s.file)
        .expect("config");
    let goal = Pose::new(10.0, 6.0, 0.0);
    let mut sim = Simulator::new(s, config).expect("simulator");
    let mut reached_s = None;
    let mut closest_m = f64::INFINITY;
    let mut collisions = 0;
    while !sim.is_finished() {
        let out = sim.step();
        let pose = sim.chair().pose;
        let d = pose.distance_to(&goal);
        closest_m = closest_m.min(d);
        if d <= within_m && reached_s.is_none() {
            reached_s = Some(out.record.t);
        }
        collisions += u64::from(out.record.collision);
    }
    (reached_s, closest_m, collisions)
}

#[test]
fn a_steady_user_reaches_its_goal_in_an_open_world_and_stops_there() {
    // 8.9 m straight-line at up to 1 m/s, after turning 27° left
    let config = ConfigSource::built_in()
        .config_with_overrides(&toml::Table::new(), Path::new("x.toml"))
        .expect("config");
    let mut sim = Simulator::new(scenario(0.0, 0.0, 0.0, 1), config).expect("simulator");
    let goal = Pose::new(10.0, 6.0, 0.0);
    let mut reached_s = None;
    while !sim.is_finished() {
        let out = sim.step();
        if reached_s.is_none() && sim.chair().pose.distance_to(&goal) <= 0.3 {
            reached_s = Some(out.record.t);
        }
    }
    let reached_s = reached_s.expect("the goal is reached");
    println!(
        "steady user: within 0.3 m at {reached_s} s, ends at {:?}",
        sim.chair().pose
    );
    assert!(reached_s < 14.0, "reached after {reached_s} s");
    let end = sim.chair();
    assert!(
        end.pose.distance_to(&goal) <= 0.3 && end.velocity.v_mps.abs() < 0.01,
        "ends at {:?} moving {:?}",
        end.pose,
        end.velocity
    );
}

#[test]
fn shaky_slow_and_distracted_users_still_get_there() {
    for (tremor, delay_s, inattention, limit_s) in [
        (TYPICAL_TREMOR, 0.3, 0.0, 14.0),
        (0.5, 0.3, 0.0, 15.0),
        (1.0, 0.5, 0.0, 20.0),
        (0.3, 0.3, 0.2, 20.0),
    ] {
        let (reached_s, closest_m, collisions) =
            drive(scenario(tremor, delay_s, inattention, 5), 0.5);
        println!(
            "tremor {tremor}, delay {delay_s} s, inattention {inattention}: within 0.5 m at \
             {reached_s:?} s, closest {closest_m:.2} m, {collisions} collisions"
        );
        assert!(
            reached_s.is_some_and(|t| t < limit_s),
            "tremor {tremor}, delay {delay_s} s, inattention {inattention}: reached at \
             {reached_s:?} (limit {limit_s} s), closest {closest_m:.2} m"
        );
        assert_eq!(collisions, 0, "tremor {tremor}: collisions");
    }
}
