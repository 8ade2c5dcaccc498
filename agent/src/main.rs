//! The `wheelchair` command line.
//!
//! `wheelchair sim --scenario FILE --record OUT.jsonl [--rrd OUT.rrd] [--rerun-connect URL]
//! [--config FILE]` runs a scenario headless on the simulator, faster than real time, writes the
//! JSONL recording (and, when asked, a Rerun recording of the same run to a file and/or a live
//! viewer) and prints a short summary. It exits 0 when the run happened, whatever its outcome,
//! and non-zero with a message naming the file, the key and the problem when the scenario or
//! configuration cannot be used.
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
use wheelchair_agent::record::{Fanout, JsonlWriter, RerunRecorder, RerunSinks};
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
        /// also write a Rerun recording of the run to this `.rrd` file
        #[arg(long, value_name = "OUT.rrd")]
        rrd: Option<PathBuf>,
        /// also stream the run to a Rerun viewer at this address (start one with `rerun`; it
        /// listens on rerun+http://127.0.0.1:9876/proxy)
        #[arg(long, value_name = "URL")]
        rerun_connect: Option<String>,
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
            rrd,
            rerun_connect,
            config,
        } => sim(
            scenario,
            record,
            RerunSinks {
                rrd,
                connect_url: rerun_connect,
            },
            config,
        ),
    }
}

fn sim(
    scenario_file: PathBuf,
    record: PathBuf,
    rerun_sinks: RerunSinks,
    config_file: Option<PathBuf>,
) -> Result<()> {
    let scenario = Scenario::load(&scenario_file)?;
    let source = ConfigSource::locate(config_file.as_deref())?;
    let config = source.config_with_overrides(&scenario.config_overrides, &scenario.file)?;
    let mut simulator = Simulator::new(scenario, config)?;
    let rerun = if rerun_sinks.is_empty() {
        None
    } else {
        Some(RerunRecorder::create(
            &rerun_sinks,
            &simulator.scenario().name,
        )?)
    };
    let writer = JsonlWriter::create(&record)
        .with_context(|| format!("{}: cannot create the recording", record.display()))?;
    let rerun_target = describe_rerun(&rerun_sinks);

    let wall_clock = Instant::now();
    let mut recorders = Fanout {
        first: writer,
        second: rerun,
    };
    let summary = simulator.run(&mut recorders);
    let Fanout {
        first: writer,
        second: rerun,
    } = recorders;
    let summary = summary.with_context(|| {
        format!(
            "cannot write the recording to {}{rerun_target}",
            record.display()
        )
    })?;
    writer
        .finish()
        .with_context(|| format!("{}: cannot write the recording", record.display()))?;
    if let Some(rerun) = rerun {
        rerun
            .finish()
            .with_context(|| format!("cannot finish the Rerun recording{rerun_target}"))?;
    }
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
    println!("recording  {}{rerun_target}", record.display());
    Ok(())
}

/// `" and OUT.rrd"`, `" and rerun+http://…"` or nothing, to follow the JSONL path in messages.
fn describe_rerun(sinks: &RerunSinks) -> String {
    let mut text = String::new();
    if let Some(path) = &sinks.rrd {
        text.push_str(&format!(" and {}", path.display()));
    }
    if let Some(url) = &sinks.connect_url {
        text.push_str(&format!(" and {url}"));
    }
    text
}
