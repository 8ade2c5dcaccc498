//! SPEC §11 `path` (revision 2), closed loop through the simulator: the path the controller
//! plans is the steepest descent of the likeliest goal's own field from the chair's pose (the
//! field prediction reads, no second planner), on every tick it is asked for; and what reading
//! it costs, printed.

use std::time::Instant;

use wheelchair_agent::scenario::Scenario;
use wheelchair_core::controller::PathKind;
use wheelchair_tests::{scenario_path, simulator_for};

#[test]
fn spec11_the_planned_path_is_the_likeliest_goals_descent() {
    let scenario =
        Scenario::load(&scenario_path("demo_collaborative.toml")).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = simulator_for(scenario);
    let mut asked = 0usize;
    let mut goals = std::collections::BTreeSet::new();
    let mut costs_ms = Vec::new();
    // 20 s of driving, the path asked for at 10 Hz as the agent publishes it
    for n in 0..1000 {
        let out = sim.step();
        if n % 5 != 0 {
            continue;
        }
        let pose =
            wheelchair_core::Pose::new(out.record.pose[0], out.record.pose[1], out.record.pose[2]);
        let controller = sim.controller();
        let started = Instant::now();
        let planned = controller.planned_path(&pose);
        costs_ms.push(started.elapsed().as_secs_f64() * 1e3);
        // the likeliest goal of the tick's belief (ticks with a tie at the top are skipped)
        let mut ranked: Vec<(&String, f64)> = out
            .record
            .belief
            .iter()
            .filter_map(|(id, p)| p.map(|p| (id, p)))
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1));
        if ranked.len() > 1 && ranked[0].1 - ranked[1].1 < 1e-9 {
            continue;
        }
        let predicted = ranked.first().map(|(id, _)| (*id).clone());
        let Some(planned) = planned else {
            assert!(
                predicted
                    .as_ref()
                    .is_none_or(|g| controller.field(g).is_none()),
                "t = {}: no path although {predicted:?} has a field",
                out.record.t
            );
            continue;
        };
        assert_eq!(
            Some(&planned.goal),
            predicted.as_ref(),
            "t = {}",
            out.record.t
        );
        assert_eq!(planned.kind, PathKind::Predicted);
        let field = controller.field(&planned.goal).expect("the goal's field");
        assert_eq!(Some(&planned.path), field.path_from(&pose).as_ref());
        assert!(planned.path.reaches_goal);
        goals.insert(planned.goal);
        asked += 1;
    }
    assert!(asked >= 150, "a path on only {asked} of 200 asks");
    costs_ms.sort_by(f64::total_cmp);
    let p = |q: f64| costs_ms[((costs_ms.len() - 1) as f64 * q) as usize];
    eprintln!(
        "# planned_path on the demo office (this build): p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms; led to {goals:?}",
        p(0.5),
        p(0.99),
        p(1.0)
    );
}
