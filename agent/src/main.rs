//! The `wheelchair` command line.
//!
//! `wheelchair sim --scenario FILE --record OUT.jsonl [--config FILE]` runs a scenario headless
//! on the simulator, faster than real time, writes the JSONL recording and prints a short
//! summary. It exits 0 when the run happened, whatever its outcome, and non-zero with a message
//! naming the file, the key and the problem when the scenario or configuration cannot be used.
//!
//! Configuration: `--config FILE` when given; otherwise `config/agent.toml` under the current
//! directory if it exists (running from the repository root); otherwise the built-in defaults,
//! which are the same values as that file.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use wheelchair_agent::config_file::ConfigSource;
use wheelchair_agent::record::JsonlWriter;
use wheelchair_agent::scenario::Scenario;
use wheelchair_agent::sim::Simulator;

#[derive(Debug, Parser)]
#[command(
    name = "wheelchair",
    version,
    about = "Collaborative control for a smart wheelchair"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a scenario on the simulator, headless, and record it.
    Sim {
        /// the scenario file (TOML, SPEC §16)
        #[arg(long)]
        scenario: PathBuf,
        /// where to write the JSONL recording
        #[arg(long)]
        record: PathBuf,
        /// the agent configuration [default: config/agent.toml if present, else built-in]
        #[arg(long)]
        config: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Sim {
            scenario,
            record,
            config,
        } => sim(scenario, record, config),
    }
}

fn sim(scenario_file: PathBuf, record: PathBuf, config_file: Option<PathBuf>) -> Result<()> {
    let scenario = Scenario::load(&scenario_file)?;
    let source = ConfigSource::locate(config_file.as_deref())?;
    let config = source.config_with_overrides(&scenario.config_overrides, &scenario.file)?;
    let mut simulator = Simulator::new(scenario, config)?;
    let mut writer = JsonlWriter::create(&record)
        .with_context(|| format!("{}: cannot create the recording", record.display()))?;

    let wall_clock = Instant::now();
    let summary = simulator
        .run(&mut writer)
        .with_context(|| format!("{}: cannot write the recording", record.display()))?;
    writer
        .finish()
        .with_context(|| format!("{}: cannot write the recording", record.display()))?;
    let wall_s = wall_clock.elapsed().as_secs_f64();

    let s = &summary.summary;
    let i = &s.interventions;
    println!("scenario   {} ({})", s.scenario, scenario_file.display());
    println!("config     {}", source.describe());
    println!(
        "outcome    {} after {:.2} s simulated ({} ticks, {:.0}× real time)",
        s.outcome,
        s.time_s,
        s.ticks,
        if wall_s > 0.0 {
            s.time_s / wall_s
        } else {
            f64::INFINITY
        }
    );
    println!(
        "collisions {} ({} ticks in contact)",
        s.collisions, s.collision_ticks
    );
    println!(
        "interventions slow {} ({} ticks), stop {} ({} ticks)",
        i.slow, i.slow_ticks, i.stop, i.stop_ticks
    );
    println!(
        "clearance  min {:.3} m, final {:.3} m; distance driven {:.2} m",
        s.min_clearance_m, s.final_clearance_m, s.distance_m
    );
    println!("recording  {}", record.display());
    Ok(())
}
