//! The simulated user of SPEC §14 in the shipped demo, with the real controller (issue 10):
//! a user who reaches a goal facing furniture backs out of it, so the demo chair tours all
//! four goals for ever; what the user does is recorded on every tick and its fights and stalls
//! are counted in the summary.

use std::collections::BTreeMap;

use wheelchair_agent::scenario::Scenario;
use wheelchair_schemas::UserAction;
use wheelchair_tests::{Run, scenario_path};

/// The four goals of the demo, in the order of its tour.
const TOUR: [&str; 4] = ["window", "cabinet", "desk", "shelf"];
/// Simulated time the tour is watched for, s (a lap takes about 100 s today).
const WATCH_S: f64 = 300.0;
/// Each goal is reached at least this often in [`WATCH_S`].
const LAPS: usize = 2;

#[test]
fn the_demo_user_tours_all_four_goals_backing_out_of_the_desk_and_the_shelf() {
    let mut scenario =
        Scenario::load(&scenario_path("demo_collaborative.toml")).unwrap_or_else(|e| panic!("{e}"));
    // the demo's run without its end: no success criterion, a long duration
    scenario.success = None;
    scenario.duration_s = WATCH_S;
    let run = Run::scenario(scenario);
    // arrivals: ticks where the user enters `arrived`, with the goal it arrived at
    let mut arrivals: Vec<(f64, String)> = Vec::new();
    let mut previous = None;
    for t in &run.ticks {
        let action = t
            .user_action
            .unwrap_or_else(|| panic!("a simulated user at {}", t.t));
        if action == UserAction::Arrived && previous != Some(UserAction::Arrived) {
            arrivals.push((t.t, t.user_goal.clone().unwrap_or_default()));
        }
        previous = Some(action);
    }
    let mut visits: BTreeMap<&str, usize> = BTreeMap::new();
    for (_, goal) in &arrivals {
        *visits.entry(goal.as_str()).or_default() += 1;
    }
    for goal in TOUR {
        assert!(
            visits.get(goal).copied().unwrap_or(0) >= LAPS,
            "{goal} reached {:?} times in {WATCH_S} s: {arrivals:?}",
            visits.get(goal)
        );
    }
    // in the tour's order
    let order: Vec<&str> = arrivals.iter().map(|(_, g)| g.as_str()).collect();
    for pair in order.windows(2) {
        let at = |g: &str| TOUR.iter().position(|t| *t == g);
        assert_eq!(
            at(pair[1]),
            at(pair[0]).map(|i| (i + 1) % TOUR.len()),
            "out of order: {order:?}"
        );
    }
    // it left the desk and the shelf by backing out, straight back
    for goal in ["desk", "shelf"] {
        let left = run
            .ticks
            .windows(2)
            .filter(|w| {
                w[0].user_action == Some(UserAction::Arrived)
                    && w[0].user_goal.as_deref() == Some(goal)
                    && w[1].user_action == Some(UserAction::LeavingGoal)
            })
            .count();
        assert!(left >= LAPS, "backed out of the {goal} {left} times");
    }
    let backing: Vec<f64> = run
        .ticks
        .iter()
        .filter(|t| t.user_action == Some(UserAction::LeavingGoal))
        .map(|t| t.joystick[0])
        .collect();
    let mean_forward = backing.iter().sum::<f64>() / backing.len().max(1) as f64;
    assert!(
        mean_forward < -0.3,
        "backing out is a push backward: mean forward axis {mean_forward:.2}"
    );
    // the summary counts the user's fights and stalls
    let metrics = run
        .summary
        .metrics
        .as_ref()
        .unwrap_or_else(|| panic!("metrics"));
    assert!(metrics.fights.is_some() && metrics.stalls.is_some());
}
