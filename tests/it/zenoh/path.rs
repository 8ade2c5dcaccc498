//! SPEC §11 `path` (revision 2): the agent publishes the path it plans — down the field of the
//! likeliest goal, and in autonomous mode of the goal it drives to — and it is that goal's
//! path: from the chair's position of the same tick to the goal's position.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use wheelchair_schemas::bus::{BeliefMsg, GoalsMsg, PathKind, PathMsg, StateMsg};

use super::harness::*;

/// The default `[telemetry] path_points`.
const MAX_POINTS: usize = 100;
/// Vertices are rounded to the millimetre.
const ROUNDING_M: f64 = 0.0005;

/// What the watcher has seen of one chair, by tick.
#[derive(Debug, Default)]
struct Seen {
    beliefs: BTreeMap<u64, BeliefMsg>,
    states: BTreeMap<u64, StateMsg>,
    goals: Option<GoalsMsg>,
}

impl Seen {
    fn offer(&mut self, suffix: &str, bytes: &[u8]) -> Option<PathMsg> {
        let parse = |what: &str| -> serde_json::Value {
            serde_json::from_slice(bytes)
                .unwrap_or_else(|e| panic!("{what}: not JSON ({e}): {bytes:?}"))
        };
        match suffix {
            "belief" => {
                let b: BeliefMsg = serde_json::from_value(parse(suffix)).expect("belief");
                self.beliefs.insert(b.tick, b);
            }
            "state" => {
                let s: StateMsg = serde_json::from_value(parse(suffix)).expect("state");
                self.states.insert(s.tick, s);
            }
            "goals" => self.goals = Some(serde_json::from_value(parse(suffix)).expect("goals")),
            "path" => {
                return Some(serde_json::from_value(parse(suffix)).unwrap_or_else(|e| {
                    panic!(
                        "path: not a PathMsg ({e}): {}",
                        String::from_utf8_lossy(bytes)
                    )
                }));
            }
            _ => {}
        }
        None
    }

    /// Checks one path against the belief, state and goals of its tick; `false` when one of
    /// them has not arrived (yet).
    fn check(&self, path: &PathMsg, want_goal: &str) -> bool {
        let (Some(state), Some(goals)) = (self.states.get(&path.tick), &self.goals) else {
            return false;
        };
        assert_eq!(path.goal.as_deref(), Some(want_goal), "{path:?}");
        assert!(path.reaches_goal, "{path:?}");
        assert!(
            (2..=MAX_POINTS).contains(&path.points.len()),
            "{} points",
            path.points.len()
        );
        let first = path.points[0];
        let gap_m = (first[0] - state.pose[0]).hypot(first[1] - state.pose[1]);
        assert!(
            gap_m <= ROUNDING_M * 2.0,
            "the path starts {gap_m} m from the chair of tick {}: {first:?} vs {:?}",
            path.tick,
            state.pose
        );
        let goal = goals
            .goals
            .iter()
            .find(|g| g.id == want_goal)
            .unwrap_or_else(|| panic!("{want_goal} in {goals:?}"));
        let last = path.points[path.points.len() - 1];
        let miss_m = (last[0] - goal.pose[0]).hypot(last[1] - goal.pose[1]);
        assert!(
            miss_m <= ROUNDING_M * 2.0,
            "the path ends {miss_m} m from {want_goal}: {last:?} vs {:?}",
            goal.pose
        );
        let polyline_m: f64 = path
            .points
            .windows(2)
            .map(|p| (p[1][0] - p[0][0]).hypot(p[1][1] - p[0][1]))
            .sum();
        assert!(
            polyline_m <= path.length_m + 0.01 && path.length_m >= gap_of(state, goal),
            "length {} m, polyline {polyline_m} m",
            path.length_m
        );
        true
    }
}

/// The straight-line distance from the chair to a goal: no path is shorter.
fn gap_of(state: &StateMsg, goal: &wheelchair_schemas::bus::GoalMsg) -> f64 {
    (goal.pose[0] - state.pose[0]).hypot(goal.pose[1] - state.pose[1]) - 0.01
}

/// The suffix of a sample of `chair`.
fn suffix_of(sample: &::zenoh::sample::Sample, chair: &str) -> String {
    let key = sample.key_expr().as_str();
    key.strip_prefix(&format!("wheelchair/{chair}/"))
        .unwrap_or(key)
        .to_string()
}

/// Where the polyline crosses the vertical line `x = at_x`, the `y` of each crossing.
fn crossings(points: &[[f64; 2]], at_x: f64) -> Vec<f64> {
    points
        .windows(2)
        .filter(|p| (p[0][0] - at_x) * (p[1][0] - at_x) <= 0.0 && p[0][0] != p[1][0])
        .map(|p| p[0][1] + (p[1][1] - p[0][1]) * (at_x - p[0][0]) / (p[1][0] - p[0][0]))
        .collect()
}

/// The seconds until `deadline` (a little above 0 once it passed, so the wait times out).
fn seconds_left(deadline: Instant) -> f64 {
    deadline
        .saturating_duration_since(Instant::now())
        .as_secs_f64()
        .max(1e-3)
}

/// Collaborative mode with a simulated user: every `path` leads to the `predicted_goal` of the
/// `belief` of its own tick, from the chair's position of that tick.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn spec11_the_path_leads_to_the_likeliest_goal() {
    let port = free_port();
    let router = plain_router(port).await;
    let watcher = client(port, None).await;
    let subscriber = within(
        5.0,
        "subscribe",
        watcher.declare_subscriber("wheelchair/chair-p/**"),
    )
    .await
    .expect("subscriber");
    let agent = sim_agent(
        "demo_collaborative.toml",
        "chair-p",
        client_config(port, None),
    )
    .await;
    wait_alive(&watcher, "chair-p").await;

    let mut seen = Seen::default();
    let mut pending: Vec<PathMsg> = Vec::new();
    let mut checked = 0usize;
    let mut goals_led_to = std::collections::BTreeSet::new();
    // one deadline for the whole check: samples keep coming whether or not they match
    let deadline = Instant::now() + Duration::from_secs(30);
    while checked < 20 {
        let sample = within(
            seconds_left(deadline),
            &format!("20 paths checked against the belief of their tick; {checked} so far"),
            subscriber.recv_async(),
        )
        .await
        .expect("sample");
        if let Some(path) = seen.offer(&suffix_of(&sample, "chair-p"), &sample.payload().to_bytes())
        {
            assert_eq!(path.kind, PathKind::Predicted, "{path:?}");
            pending.push(path);
        }
        pending.retain(|path| {
            let Some(belief) = seen.beliefs.get(&path.tick) else {
                return true;
            };
            let predicted = belief
                .predicted_goal
                .as_deref()
                .unwrap_or_else(|| panic!("no predicted goal on tick {}", path.tick));
            if !seen.check(path, predicted) {
                return true;
            }
            goals_led_to.insert(predicted.to_string());
            checked += 1;
            false
        });
    }
    eprintln!("# the predicted paths led to {goals_led_to:?}");

    stop_agent(agent).await;
    within(5.0, "close", watcher.close()).await.expect("close");
    within(5.0, "close", router.close()).await.expect("close");
}

/// Autonomous mode (nobody at the joystick): the path is the one followed to the autonomous
/// goal, round the wall at x = 5 m (y ∈ [0, 5]) rather than through it while the chair is on
/// the wall's left; switched to a goal
/// added over Zenoh, it follows the new goal's path.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn spec11_the_path_is_the_one_autonomous_driving_follows() {
    let port = free_port();
    let router = plain_router(port).await;
    let watcher = client(port, None).await;
    let subscriber = within(
        5.0,
        "subscribe",
        watcher.declare_subscriber("wheelchair/chair-q/**"),
    )
    .await
    .expect("subscriber");
    let agent = sim_agent(
        "modes_autonomous_obstacles.toml",
        "chair-q",
        client_config(port, None),
    )
    .await;
    wait_alive(&watcher, "chair-q").await;

    let mut seen = Seen::default();
    // the goal set arrives on a change or once a second: ask for it
    let goals = query_all(&watcher, "wheelchair/chair-q/goals", 3.0).await;
    seen.offer("goals", goals.first().expect("a goals reply"));
    for (goal, wanted) in [("window", 5usize), ("corner", 5)] {
        if goal == "corner" {
            let reply = request(
                &watcher,
                "wheelchair/chair-q/ctl/goals",
                br#"{"op": "add", "id": "corner", "pose": [1.5, 6.5, 0.0]}"#,
            )
            .await;
            assert!(reply.ok, "{reply:?}");
            seen.goals = reply.goals;
            let reply = request(
                &watcher,
                "wheelchair/chair-q/ctl/mode",
                br#"{"mode": "autonomous", "goal": "corner"}"#,
            )
            .await;
            assert!(reply.ok, "{reply:?}");
        }
        let mut pending: Vec<PathMsg> = Vec::new();
        let mut followed = 0usize;
        let deadline = Instant::now() + Duration::from_secs(30);
        while followed < wanted {
            let sample = within(
                seconds_left(deadline),
                &format!("{wanted} paths followed to {goal}; {followed} so far"),
                subscriber.recv_async(),
            )
            .await
            .expect("sample");
            let Some(path) =
                seen.offer(&suffix_of(&sample, "chair-q"), &sample.payload().to_bytes())
            else {
                continue;
            };
            assert_eq!(path.kind, PathKind::Followed, "{path:?}");
            // paths of ticks before the switch still lead to the window
            if path.goal.as_deref() == Some(goal) {
                pending.push(path);
            }
            pending.retain(|path| {
                if !seen.check(path, goal) {
                    return true;
                }
                let left_of_the_wall = seen.states.get(&path.tick).is_some_and(|s| s.pose[0] < 4.5);
                if goal == "window" && left_of_the_wall {
                    let ys = crossings(&path.points, 5.0);
                    assert!(
                        !ys.is_empty() && ys.iter().all(|&y| y > 5.0),
                        "the path to the window crosses x = 5 m at y = {ys:?}, through the wall: {:?}",
                        path.points
                    );
                }
                followed += 1;
                false
            });
        }
    }

    stop_agent(agent).await;
    within(5.0, "close", watcher.close()).await.expect("close");
    within(5.0, "close", router.close()).await.expect("close");
}
