//! Simulator speed (budget: ≥ 200× real time on one core): `demo_collaborative.toml` — a user
//! with tremor in collaborative mode touring four goals past a walking person, 50 Hz control, a
//! 10 Hz 720-beam laser — with its JSONL recording encoded (into `io::sink`). The factor is the
//! simulated time the runs reached (`Simulator::time_s`, not the scenario's duration: a run may
//! end early) over the wall time they took, planning included (the simulator plans in line).
//!
//! `cargo bench -p wheelchair-agent --bench sim`: besides criterion's report, prints a `BENCH`
//! line for `scripts/bench`.

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use wheelchair_agent::config_file::ConfigSource;
use wheelchair_agent::record::JsonlWriter;
use wheelchair_agent::scenario::Scenario;
use wheelchair_agent::sim::Simulator;

fn demo() -> (Scenario, wheelchair_core::config::Config) {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/demo_collaborative.toml");
    let scenario = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let config = ConfigSource::built_in()
        .config_with_overrides(&scenario.config_overrides, &scenario.file)
        .unwrap_or_else(|e| panic!("{e}"));
    (scenario, config)
}

/// One run with its JSONL encoded; the simulated time it reached, s.
fn run(scenario: &Scenario, config: &wheelchair_core::config::Config) -> f64 {
    let mut sim =
        Simulator::new(scenario.clone(), config.clone()).unwrap_or_else(|e| panic!("{e}"));
    let mut sink = JsonlWriter::new(std::io::sink());
    black_box(sim.run(&mut sink).unwrap_or_else(|e| panic!("{e}")));
    sim.time_s()
}

fn real_time_factor(c: &mut Criterion) {
    let (scenario, config) = demo();
    run(&scenario, &config);
    let runs = 5;
    let mut simulated_s = 0.0;
    let started = Instant::now();
    for _ in 0..runs {
        simulated_s += run(&scenario, &config);
    }
    let wall_s = started.elapsed().as_secs_f64();
    println!(
        "BENCH sim_demo_collaborative factor={:.0} simulated_s={simulated_s:.1} wall_ms={:.1}",
        simulated_s / wall_s,
        wall_s * 1e3
    );

    let mut group = c.benchmark_group("sim");
    group.sample_size(10);
    group.bench_function("demo_collaborative_run_with_jsonl", |b| {
        b.iter(|| run(&scenario, &config))
    });
    group.finish();
}

criterion_group!(benches, real_time_factor);
criterion_main!(benches);
