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
        change_of_mind: 0.0,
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

/// How a stand-in chair turns the stick's manual command into its motor command.
type Motors = fn(wheelchair_core::geometry::Twist) -> wheelchair_core::geometry::Twist;

/// What happened on one tick of [`drive_chair`].
#[derive(Debug, Clone, Copy)]
struct Tick {
    t_s: f64,
    action: wheelchair_schemas::UserAction,
    intent: [f64; 2],
    velocity: wheelchair_core::geometry::Twist,
}

/// The user driving a simulated chair (its acceleration limits, no controller and no
/// obstacles) whose motors get `motors(D(u))`, for `seconds`, from `start`.
fn drive_chair(
    user: &mut SimulatedUser,
    start: Pose,
    motors: Motors,
    seconds: f64,
    seed: u64,
) -> Vec<Tick> {
    use crate::sim::chair::Chair;
    use wheelchair_core::sensing::joystick::manual_command;
    let config = Config::default();
    let mut chair = Chair::new(
        start,
        wheelchair_core::geometry::Twist::ZERO,
        config.robot.limits,
    );
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ticks = (seconds / config.tick_s()).round() as usize;
    (0..ticks)
        .map(|k| {
            let t_s = k as f64 * config.tick_s();
            let stick = user.axes_at(t_s, &chair.state(), &mut rng);
            let wanted = manual_command(stick, config.joystick_dead_band, &config.robot.limits);
            chair.set_command(motors(wanted));
            let next = chair.predict(config.tick_s());
            chair.commit(next);
            Tick {
                t_s,
                action: user.action(),
                intent: user.intent(),
                velocity: chair.state().velocity,
            }
        })
        .collect()
}

/// The ticks' actions with their start times, consecutive repeats dropped.
fn actions(ticks: &[Tick]) -> Vec<(f64, wheelchair_schemas::UserAction)> {
    let mut out: Vec<(f64, wheelchair_schemas::UserAction)> = Vec::new();
    for t in ticks {
        if out.last().is_none_or(|(_, a)| *a != t.action) {
            out.push((t.t_s, t.action));
        }
    }
    out
}

#[test]
fn a_chair_that_turns_right_whatever_the_user_does_is_fought_then_let_go() {
    use wheelchair_schemas::UserAction;
    // the goal "door" at (10, 6) is up and to the left of a chair at (2, 2) facing east: the
    // user steers left; the chair's motors always turn right at 0.4 rad/s
    let mut u = user(&spec(0.0, 0.3, 0.0));
    let ticks = drive_chair(
        &mut u,
        Pose::new(2.0, 2.0, 0.0),
        |cmd| wheelchair_core::geometry::Twist::new(cmd.v_mps, -0.4),
        30.0,
        1,
    );
    let seen = actions(&ticks);
    let first_fight = seen
        .iter()
        .find(|(_, a)| *a == UserAction::Fighting)
        .map(|(t, _)| *t);
    // the chair turns right from the first tick; the user sees it 0.3 s late, the chair's
    // turn passes 0.1 rad/s after 0.07 s, and the count reaches 1.2 s: ≈ 1.57 s
    assert!(
        first_fight.is_some_and(|t| (1.5..=1.7).contains(&t)),
        "first fight at {first_fight:?}: {seen:?}"
    );
    // fighting is not also a stall: the user does not back off from a chair it fights
    assert!(
        !seen.iter().any(|(_, a)| a.is_stall()),
        "stall recoveries in a fight: {seen:?}"
    );
    // pushing harder is a full left stick
    let push = ticks
        .iter()
        .find(|t| t.action == UserAction::Fighting)
        .map(|t| t.intent);
    assert!(push.is_some_and(|[_, turn]| turn > 0.95), "{push:?}");
    // then it lets go (stick centred), and fights again: the fights are counted
    let let_go = ticks
        .iter()
        .find(|t| t.action == UserAction::LettingGo)
        .map(|t| (t.t_s, t.intent));
    assert!(
        let_go.is_some_and(|(t, intent)| intent == [0.0, 0.0]
            && first_fight.is_some_and(|f| (t - f - fight::PUSH_S).abs() < 0.05)),
        "{let_go:?}"
    );
    assert!(u.fights() >= 3, "{} fights in 30 s: {seen:?}", u.fights());
}

#[test]
fn a_chair_that_does_what_it_is_told_is_never_fought() {
    // the stick's command straight to the motors (acceleration limits only): goals ahead,
    // to the sides and behind, steady and shaky, prompt and slow users
    let goals = [
        Pose::new(10.0, 6.0, 0.0),
        Pose::new(2.5, 7.0, 1.57),
        Pose::new(10.0, 1.0, -1.0),
    ];
    for (tremor, delay_s) in [(0.0, 0.2), (TYPICAL_TREMOR, 0.3), (0.5, 0.5), (1.0, 0.5)] {
        for start in [Pose::new(2.0, 2.0, 0.0), Pose::new(6.0, 4.0, 3.1)] {
            for (i, goal) in goals.iter().enumerate() {
                let grid = open_grid();
                let config = Config::default();
                let goal_list = vec![Goal {
                    id: "door".into(),
                    pose: *goal,
                }];
                let world = DriverWorld {
                    grid: &grid,
                    goals: &goal_list,
                    config: &config,
                };
                let mut u = SimulatedUser::new(&spec(tremor, delay_s, 0.0), &world).expect("user");
                drive_chair(&mut u, start, |cmd| cmd, 25.0, 3 + i as u64);
                assert_eq!(
                    (u.fights(), u.stalls()),
                    (0, 0),
                    "tremor {tremor}, delay {delay_s}, from {start:?} to {goal:?}"
                );
            }
        }
    }
}

#[test]
fn a_chair_that_will_not_go_forward_makes_the_user_back_off_and_turn() {
    use wheelchair_schemas::UserAction;
    // forward is refused (an emergency layer that vetoes every forward command), reverse and
    // turning on the spot are not
    // the chair faces the goal "door" at (10, 6): the user pushes straight forward from the
    // moment it sees the chair, 0.3 s in
    let mut u = user(&spec(0.0, 0.3, 0.0));
    let facing = (6.0_f64 - 2.0).atan2(10.0 - 2.0);
    let ticks = drive_chair(
        &mut u,
        Pose::new(2.0, 2.0, facing),
        |cmd| wheelchair_core::geometry::Twist::new(cmd.v_mps.min(0.0), cmd.w_radps),
        12.0,
        1,
    );
    let seen = actions(&ticks);
    // 2 s of a still chair after that, and it backs off, then turns
    let back = seen
        .iter()
        .position(|(_, a)| *a == UserAction::BackingOff)
        .unwrap_or_else(|| panic!("no back-off: {seen:?}"));
    let (t_back, _) = seen[back];
    // the chair last moved (it turns the user toward its way, 5 cm off the straight line)
    let last_motion = ticks
        .iter()
        .filter(|t| t.t_s < t_back)
        .rfind(|t| t.velocity.v_mps.abs() >= 0.03 || t.velocity.w_radps.abs() >= 0.05)
        .map_or(0.0, |t| t.t_s);
    assert!(
        t_back >= 0.3 + stall::STALL_S - 1e-9
            && t_back <= last_motion + 0.3 + stall::STALL_S + 0.05,
        "backed off at {t_back} s, the chair last moved at {last_motion} s: {seen:?}"
    );
    let backing: Vec<&Tick> = ticks
        .iter()
        .filter(|t| t.action == UserAction::BackingOff)
        .collect();
    assert!(
        backing.iter().any(|t| t.velocity.v_mps < -0.2),
        "the chair backs off"
    );
    // facing its way after backing off straight, it drives on; stalled again, it backs off
    // twice as long and turns 35° aside before it tries again
    let again: Vec<(f64, UserAction)> = seen[back + 1..].to_vec();
    let second = again
        .iter()
        .position(|(_, a)| *a == UserAction::BackingOff)
        .unwrap_or_else(|| panic!("no second back-off: {seen:?}"));
    let lasted = again.get(second + 1).map(|(t, _)| t - again[second].0);
    assert!(
        lasted.is_some_and(|s| (s - 2.0 * stall::BACK_OFF_S).abs() < 0.05),
        "second back-off {lasted:?} s: {seen:?}"
    );
    assert_eq!(
        again.get(second + 1).map(|(_, a)| *a),
        Some(UserAction::Turning),
        "{seen:?}"
    );
    assert!(u.stalls() >= 2);
}

#[test]
fn a_touring_user_at_a_desk_backs_out_before_it_sets_off() {
    use wheelchair_schemas::UserAction;
    // a desk whose near edge is at y = 6.2; the user's goal faces it 0.2 m from the edge, the
    // next stop is behind it
    let spec_desk: WorldSpec = toml::from_str(
        "size_m = [12.0, 8.0]\nresolution_m = 0.05\n\
         boxes = [{ center = [3.0, 6.6], size = [1.6, 0.8], yaw = 0.0 }]",
    )
    .expect("world spec");
    let grid = rasterize(&spec_desk).expect("world");
    let config = Config::default();
    let goal_list = vec![
        Goal {
            id: "desk".into(),
            pose: Pose::new(3.0, 5.52, std::f64::consts::FRAC_PI_2),
        },
        Goal {
            id: "door".into(),
            pose: Pose::new(3.0, 1.0, -std::f64::consts::FRAC_PI_2),
        },
    ];
    let world = DriverWorld {
        grid: &grid,
        goals: &goal_list,
        config: &config,
    };
    let mut s = spec(0.0, 0.3, 0.0);
    s.goal = "desk".into();
    s.tour = vec!["door".into()];
    let mut u = SimulatedUser::new(&s, &world).expect("user");
    // start at the desk goal: the user is there at once, waits, and sets off for the door
    let ticks = drive_chair(
        &mut u,
        Pose::new(3.0, 5.52, std::f64::consts::FRAC_PI_2),
        |cmd| cmd,
        12.0,
        1,
    );
    let seen = actions(&ticks);
    let leaving = seen
        .iter()
        .position(|(_, a)| *a == UserAction::LeavingGoal)
        .unwrap_or_else(|| panic!("never backs out: {seen:?}"));
    assert_eq!(
        seen.get(leaving - 1).map(|(_, a)| *a),
        Some(UserAction::Arrived)
    );
    assert!(
        ticks
            .iter()
            .filter(|t| t.action == UserAction::LeavingGoal)
            .all(|t| t.intent[0] < 0.0 && t.intent[1] == 0.0),
        "straight back"
    );
    assert_eq!(u.goal(), "door");
    // it turns toward the door only after backing out
    assert_eq!(
        seen.get(leaving + 1).map(|(_, a)| *a),
        Some(UserAction::Driving)
    );
}

#[test]
fn a_user_who_changes_its_mind_drives_toward_another_goal_first() {
    // change_of_mind = 1 in a manual run through the real simulator and controller: the
    // recording names the decoy, then the goal; the chair ends at the goal
    let text = "name = \"fickle\"\nmode = \"manual\"\nduration_s = 40.0\nseed = 4\n\
         [world]\nsize_m = [12.0, 8.0]\nresolution_m = 0.05\n\
         [chair]\nstart = [2.0, 4.0, 0.0]\n\
         [[goals]]\nid = \"door\"\npose = [10.0, 4.0, 0.0]\n\
         [[goals]]\nid = \"window\"\npose = [6.0, 7.2, 1.57]\n\
         [[goals]]\nid = \"shelf\"\npose = [6.0, 0.8, -1.57]\n\
         [driver]\nkind = \"simulated\"\ngoal = \"door\"\nchange_of_mind = 1.0\n";
    let s = Scenario::from_toml(text, Path::new("fickle.toml")).expect("scenario");
    let config = ConfigSource::built_in()
        .config_with_overrides(&s.config_overrides, &s.file)
        .expect("config");
    let mut sim = Simulator::new(s, config).expect("simulator");
    let mut goals_meant: Vec<String> = Vec::new();
    let mut lateral_max_m: f64 = 0.0;
    while !sim.is_finished() {
        let out = sim.step();
        let meant = out
            .record
            .user_goal
            .clone()
            .expect("a simulated user's goal");
        if goals_meant.last() != Some(&meant) {
            goals_meant.push(meant);
        }
        lateral_max_m = lateral_max_m.max((out.record.pose[1] - 4.0).abs());
        if goals_meant.len() == 2 && sim.chair().pose.distance_to(&Pose::new(10.0, 4.0, 0.0)) < 0.3
        {
            break;
        }
    }
    assert_eq!(goals_meant.len(), 2, "{goals_meant:?}");
    assert_ne!(goals_meant[0], "door");
    assert_eq!(goals_meant[1], "door");
    // it went some way toward the decoy, off the straight line to the door
    println!(
        "heading first for {}: {lateral_max_m:.2} m off the line",
        goals_meant[0]
    );
    assert!(lateral_max_m > 1.0, "{lateral_max_m} m off the line");
    let end = sim.chair().pose;
    assert!(
        end.distance_to(&Pose::new(10.0, 4.0, 0.0)) < 0.3,
        "ends at {end:?}"
    );
}
