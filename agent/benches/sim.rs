//! Simulator speed: one chair at 50 Hz with a 10 Hz, 720-beam laser, on the demo office world,
//! recording to memory-free sinks. Reports the real-time factor (simulated seconds per wall
//! second; target ≥ 200×). The controller in this branch may be a stub: re-measure after
//! integrating the real one.

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use wheelchair_agent::config_file::ConfigSource;
use wheelchair_agent::record::{JsonlWriter, NullRecorder};
use wheelchair_agent::scenario::Scenario;
use wheelchair_agent::sim::Simulator;

fn demo() -> (Scenario, wheelchair_core::config::Config) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/demo.toml");
    let scenario = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let config = ConfigSource::built_in()
        .config_with_overrides(&scenario.config_overrides, &scenario.file)
        .unwrap_or_else(|e| panic!("{e}"));
    (scenario, config)
}

fn real_time_factor(c: &mut Criterion) {
    let (scenario, config) = demo();
    let duration_s = scenario.duration_s;

    // one explicit measurement, printed as a factor
    let runs = 10;
    let start = Instant::now();
    for _ in 0..runs {
        let mut sim =
            Simulator::new(scenario.clone(), config.clone()).unwrap_or_else(|e| panic!("{e}"));
        let mut sink = JsonlWriter::new(std::io::sink());
        black_box(sim.run(&mut sink).unwrap_or_else(|e| panic!("{e}")));
    }
    let wall_s = start.elapsed().as_secs_f64();
    println!(
        "demo: {duration_s} s simulated per run, {:.2} ms wall per run: real-time factor {:.0}× (with JSONL encoding)",
        1e3 * wall_s / runs as f64,
        duration_s * runs as f64 / wall_s
    );

    let mut group = c.benchmark_group("sim");
    group.sample_size(10);
    group.bench_function("demo_12s_run_with_jsonl", |b| {
        b.iter(|| {
            let mut sim =
                Simulator::new(scenario.clone(), config.clone()).unwrap_or_else(|e| panic!("{e}"));
            let mut sink = JsonlWriter::new(std::io::sink());
            black_box(sim.run(&mut sink).unwrap_or_else(|e| panic!("{e}")))
        })
    });
    group.bench_function("demo_12s_run_no_recording", |b| {
        b.iter(|| {
            let mut sim =
                Simulator::new(scenario.clone(), config.clone()).unwrap_or_else(|e| panic!("{e}"));
            black_box(sim.run(&mut NullRecorder).unwrap_or_else(|e| panic!("{e}")))
        })
    });
    group.finish();
}

criterion_group!(benches, real_time_factor);
criterion_main!(benches);
