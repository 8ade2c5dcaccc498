//! The `wheelchair` command line.
//!
//! `wheelchair sim --scenario FILE --record OUT.jsonl [--rrd OUT.rrd] [--rerun-connect URL]
//! [--config FILE]` runs a scenario headless on the simulator, faster than real time, writes the
//! JSONL recording (and, when asked, a Rerun recording of the same run to a file and/or a live
//! viewer) and prints a short summary. It exits 0 when the run happened, whatever its outcome,
//! and non-zero with a message naming the file, the key and the problem when the scenario or
//! configuration cannot be used.
//!
//! `wheelchair metrics FILE.jsonl [--baseline MANUAL.jsonl]` reads a recording and prints its
//! SPEC §14 metrics as JSON (α from the baseline recording's stick when given).
//!
//! `wheelchair wst [--modes …] [--users N] [--seeds N] [--tremor-levels …] [--out DIR]` runs
//! the WST battery of `config/scenarios/wst/` on all cores and writes every run's JSONL,
//! `report.md` (paired comparisons with 95 % intervals, the targets) and `runs.csv`
//! with its plots into DIR (see `docs/wst.md`).
//!
//! `wheelchair agent [--sim SCENARIO | --map MAP.yaml | --build-map | --ros2 [--map MAP.yaml |
//! --build-map]] [--chair-id
//! ID] [--rrd OUT.rrd] [--rerun-connect URL] [Zenoh flags]` runs the onboard agent at
//! `control.rate_hz` in real time, on the simulator, on inputs over Zenoh, or as a ROS 2 node
//! (`--ros2 [--ros-domain N] [--ros-namespace NS]`: inputs from the ROS topics, the command on
//! `/cmd_vel`), publishing under `wheelchair/<chair-id>/` (SPEC §11), with a Rerun recording
//! when asked. `wheelchair router [Zenoh flags]` runs a Zenoh router (a session in router
//! mode), e.g. with `--zenoh-config deploy/router.json5`.
//!
//! `wheelchair sim-robot --ros2 --scenario FILE [--record OUT.jsonl] [Zenoh flags]` runs the
//! simulated chair in real time as a ROS 2 base (`/scan`, `/odom`, `/tf`, `/tf_static`,
//! `/map`, `/joy` out, `/cmd_vel` in) for an agent started with `--ros2`.
//!
//! `wheelchair certs --dir DIR NAME[=DNS,IP,…]…` makes a pilot CA (once) and a certificate per
//! host for the TLS links (`deploy/README.md`).
//!
//! Configuration: `--config FILE` when given; otherwise `config/agent.toml` under the current
//! directory if it exists (running from the repository root); otherwise the built-in defaults,
//! which are the same values as that file.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use clap::{Parser, Subcommand};
use wheelchair_agent::config_file::ConfigSource;
use wheelchair_agent::record::metrics::{Recording, run_metrics};
use wheelchair_agent::record::{Fanout, JsonlWriter, RerunRecorder, RerunSinks};
use wheelchair_agent::ros2::config::Ros2Overrides;
use wheelchair_agent::ros2::sim_robot::{self, SimRobotOptions};
use wheelchair_agent::runtime::{AgentOptions, SourceSpec};
use wheelchair_agent::scenario::Scenario;
use wheelchair_agent::sim::Simulator;
use wheelchair_agent::wst::{self, Variant};
use wheelchair_link::args::{NodeMode, ZenohArgs};
use wheelchair_link::tls;
use wheelchair_schemas::keys::ChairId;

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
        #[command(flatten)]
        rerun: RerunArgs,
        /// the agent configuration [default: config/agent.toml if present, else built-in]
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Compute the SPEC §14 metrics of a JSONL recording and print them as JSON.
    Metrics {
        /// the recording
        file: PathBuf,
        /// a manual-mode recording of the same driver: its α scales the entropy bins
        #[arg(long)]
        baseline: Option<PathBuf>,
    },
    /// Compare the object search's strategies (POMDP, nearest frontier) on real maps: objects
    /// at seeded random reachable places, explore mode on the simulator, found rate, mean time
    /// and distance with 95 % intervals, paired (issue 14).
    SearchReport {
        /// map folders (each with one map_server YAML) [default: willow_garage,
        /// aws_small_house, nav2_depot under --maps-dir]
        #[arg(long, value_delimiter = ',')]
        maps: Option<Vec<String>>,
        /// where the maps are
        #[arg(long, default_value = "../shared/maps")]
        maps_dir: PathBuf,
        /// objects per map and start
        #[arg(long, default_value_t = 20)]
        objects: usize,
        /// start poses per map, each with its own objects (start k is seed + k's)
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=100))]
        starts: u64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// a run that has not found the object and stopped by then fails, s [default: per
        /// map, from its floor area, the detector's range and the autonomous speed]
        #[arg(long)]
        time_limit_s: Option<f64>,
        /// a CI-sized run: aws_small_house only, 3 objects (other flags still apply)
        #[arg(long)]
        quick: bool,
        /// worker threads [default: all cores]
        #[arg(long)]
        threads: Option<usize>,
        /// give the chair the map from the start (`[map] known = true`) instead of exploring a
        /// place it does not know
        #[arg(long)]
        known_map: bool,
        /// also write each run's scenario into this folder, to replay one with `wheelchair sim`
        #[arg(long)]
        scenarios: Option<PathBuf>,
        /// also write the report here
        #[arg(long)]
        out: Option<PathBuf>,
        /// the agent configuration [default: config/agent.toml if present, else built-in]
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Run the WST battery (tasks × modes × simulated users) and write a report.
    Wst {
        /// modes to run: manual, collaborative, autonomous (manual also runs with the
        /// emergency layer off); manual_emergency_off alone is accepted too
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "manual,collaborative,autonomous"
        )]
        modes: Vec<String>,
        /// number of simulated users, at rising tremor levels
        #[arg(long, default_value_t = 5)]
        users: usize,
        /// seeds per user: every run is repeated with this many seeds (the same in every mode,
        /// so that runs pair up)
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u16).range(1..))]
        seeds: u16,
        /// the chance, per run, that a user first heads for another goal and changes its mind
        /// part-way, in [0, 1]
        #[arg(long, default_value_t = wst::users::DEFAULT_CHANGE_OF_MIND)]
        change_of_mind: f64,
        /// one tremor level per user, in [0, 1] [default for 5: 0.02,0.1,0.2,0.35,0.5]
        #[arg(long, value_delimiter = ',')]
        tremor_levels: Option<Vec<f64>>,
        /// where the recordings and report.md go
        #[arg(long, default_value = "wst-out")]
        out: PathBuf,
        /// the folder of WST task scenarios
        #[arg(long, default_value = "config/scenarios/wst")]
        scenarios: PathBuf,
        /// worker threads [default: all cores]
        #[arg(long)]
        threads: Option<usize>,
        /// do not write the per-run JSONL recordings (the report only)
        #[arg(long)]
        no_recordings: bool,
        /// the agent configuration [default: config/agent.toml if present, else built-in]
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Run the onboard agent in real time over Zenoh, on the simulator, external inputs or
    /// ROS 2.
    Agent(AgentArgs),
    /// Run the simulated chair in real time as a ROS 2 base (for an agent with --ros2).
    SimRobot(SimRobotArgs),
    /// Run a Zenoh router (a Zenoh session in router mode) until Ctrl-C.
    Router {
        #[command(flatten)]
        zenoh: ZenohArgs,
    },
    /// Make a pilot certificate authority (once) and a certificate per host for the TLS links
    /// (deploy/README.md).
    Certs {
        /// the folder of the CA (ca.pem, ca-key.pem: made if absent, else used) and the
        /// certificates (NAME.pem, NAME-key.pem)
        #[arg(long)]
        dir: PathBuf,
        /// NAME (its Zenoh user name: router, chair-1, dashboard, …) or NAME=DNS,IP,… (the
        /// names and addresses others reach it by, e.g. router=zenoh-router.clinic.lan)
        #[arg(required = true)]
        hosts: Vec<String>,
        /// how long the host certificates are valid, days (a new CA: five times as long)
        #[arg(long, default_value_t = 365)]
        days: u32,
        /// the CA's common name (a new CA only)
        #[arg(long, default_value = "Wheelchair clinic pilot CA")]
        ca_name: String,
    },
}

/// Where a Rerun recording of the run goes (SPEC §13).
#[derive(Debug, clap::Args)]
struct RerunArgs {
    /// also write a Rerun recording of the run to this `.rrd` file
    #[arg(long, value_name = "OUT.rrd")]
    rrd: Option<PathBuf>,
    /// also stream the run to a Rerun viewer at this address (start one with `rerun`; it
    /// listens on rerun+http://127.0.0.1:9876/proxy)
    #[arg(long, value_name = "URL")]
    rerun_connect: Option<String>,
}

impl RerunArgs {
    fn sinks(self) -> RerunSinks {
        RerunSinks {
            rrd: self.rrd,
            connect_url: self.rerun_connect,
        }
    }
}

#[derive(Debug, clap::Args)]
struct AgentArgs {
    /// the agent configuration [default: config/agent.toml if present, else built-in]
    #[arg(long)]
    config: Option<PathBuf>,
    /// run on the built-in simulator with this scenario (SPEC §16), in real time
    #[arg(long, conflicts_with = "map")]
    sim: Option<PathBuf>,
    /// without --sim: the map (map_server YAML); inputs arrive on input/joystick,
    /// input/scan and input/odometry, or on ROS 2 topics with --ros2 (which reads the map
    /// from the map topic when --map is not given)
    #[arg(long, required_unless_present_any = ["sim", "ros2", "build_map"])]
    map: Option<PathBuf>,
    /// without --sim and --map: start with no map and build it from the scans as the chair
    /// drives (input/scan and input/odometry, or /scan and /odom with --ros2; odometry in its
    /// own frame, corrected by the mapper's scan matcher); the mapper is [mapping] of the
    /// configuration
    #[arg(long)]
    build_map: bool,
    #[command(flatten)]
    ros: RosArgs,
    /// the chair's id: its keys are wheelchair/<ID>/...
    #[arg(long, default_value = "chair-1")]
    chair_id: String,
    /// stop after this many seconds [default: run until Ctrl-C]
    #[arg(long)]
    duration_s: Option<f64>,
    /// keep the goal set in this file across restarts (written atomically on every change,
    /// restored at start in place of the configured goals)
    #[arg(long, value_name = "FILE")]
    goals_file: Option<PathBuf>,
    /// keep every session of driving in this folder (JSONL, .rrd, metadata), within
    /// sessions.budget_mb; overrides sessions.dir of the configuration
    #[arg(long, value_name = "DIR")]
    sessions: Option<PathBuf>,
    #[command(flatten)]
    rerun: RerunArgs,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

/// `println!` that returns the error instead of panicking, so that a closed pipe
/// (`wheelchair sim … | head`) ends the program quietly.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
    }};
}

/// The ROS 2 flags of `agent`.
#[derive(Debug, clap::Args)]
struct RosArgs {
    /// be a ROS 2 node (rmw_zenoh): /scan, /odom, /joy, /tf, /tf_static (and /map without
    /// --map) in, /cmd_vel out; topics and frames in [ros2] of the configuration
    #[arg(long, conflicts_with = "sim")]
    ros2: bool,
    #[command(flatten)]
    names: RosNames,
}

/// `--ros-domain`, `--ros-namespace`.
#[derive(Debug, clap::Args)]
struct RosNames {
    /// the ROS domain id [default: ros2.domain_id, 0]
    #[arg(long, value_name = "N")]
    ros_domain: Option<u32>,
    /// the ROS namespace of the node and of relative topics [default: ros2.namespace, /]
    #[arg(long, value_name = "NS")]
    ros_namespace: Option<String>,
}

impl RosNames {
    fn overrides(&self) -> Ros2Overrides {
        Ros2Overrides {
            domain: self.ros_domain,
            namespace: self.ros_namespace.clone(),
        }
    }
}

#[derive(Debug, clap::Args)]
struct SimRobotArgs {
    /// appear as a ROS 2 base over rmw_zenoh (the only transport of the simulated base)
    #[arg(long, required = true)]
    ros2: bool,
    /// the scenario (SPEC §16): its world, chair, driver, pedestrians and faults
    #[arg(long)]
    scenario: PathBuf,
    /// the configuration: robot, laser and rate, and [ros2]'s names [default:
    /// config/agent.toml if present, else built-in]
    #[arg(long)]
    config: Option<PathBuf>,
    #[command(flatten)]
    names: RosNames,
    /// a /cmd_vel older than this stops the motors, s (ros2_control's default)
    #[arg(long, default_value_t = 0.5, value_name = "S")]
    cmd_vel_timeout_s: f64,
    /// start the scenario's clock at the first /cmd_vel (when the agent is there)
    #[arg(long)]
    wait_for_cmd_vel: bool,
    /// go on after the scenario's end (duration or success) until Ctrl-C
    #[arg(long)]
    keep_running: bool,
    /// write the base's JSONL recording (summary last)
    #[arg(long, value_name = "OUT.jsonl")]
    record: Option<PathBuf>,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        // the reader went away (`| head`): nothing is wrong, and nobody is left to tell
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Whether `e` is, or was caused by, writing to a closed pipe.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Sim {
            scenario,
            record,
            rerun,
            config,
        } => sim(scenario, record, rerun.sinks(), config),
        Command::Agent(args) => agent(args),
        Command::SimRobot(args) => sim_robot(args),
        Command::Router { zenoh } => router(zenoh),
        Command::Certs {
            dir,
            hosts,
            days,
            ca_name,
        } => certs(&dir, &hosts, days, &ca_name),
        Command::Metrics { file, baseline } => metrics(&file, baseline.as_deref()),
        Command::SearchReport {
            maps,
            maps_dir,
            objects,
            starts,
            seed,
            time_limit_s,
            quick,
            threads,
            known_map,
            scenarios,
            out,
            config,
        } => {
            use wheelchair_agent::search_report;
            let names: Vec<String> = match (maps, quick) {
                (Some(m), _) => m,
                (None, true) => vec!["aws_small_house".into()],
                (None, false) => search_report::DEFAULT_MAPS
                    .iter()
                    .map(|s| s.to_string())
                    .collect(),
            };
            let spec = search_report::ReportSpec {
                maps: names.iter().map(|n| maps_dir.join(n)).collect(),
                objects: if quick && objects == 20 { 3 } else { objects },
                starts: starts as usize,
                seed,
                time_limit_s,
                threads: threads
                    .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
                strategies: vec![
                    wheelchair_core::search::Strategy::Pomdp,
                    wheelchair_core::search::Strategy::Frontier,
                ],
                map_known: known_map,
                scenarios_dir: scenarios,
            };
            let config = ConfigSource::locate(config.as_deref())?.config()?;
            let results = search_report::run(&spec, &config)?;
            let text = search_report::report(&spec, &results);
            if let Some(out) = out {
                std::fs::write(&out, &text)
                    .with_context(|| format!("{}: cannot write the report", out.display()))?;
            }
            print!("{text}");
            Ok(())
        }
        Command::Wst {
            modes,
            users,
            seeds,
            change_of_mind,
            tremor_levels,
            out,
            scenarios,
            threads,
            no_recordings,
            config,
        } => {
            let mut variants = Vec::new();
            for m in &modes {
                let v = Variant::parse(m).map_err(anyhow::Error::msg)?;
                variants.push(v);
                if v == Variant::Manual {
                    variants.push(Variant::ManualEmergencyOff);
                }
            }
            variants.sort();
            variants.dedup();
            if !(0.0..=1.0).contains(&change_of_mind) {
                return Err(anyhow!(
                    "--change-of-mind: {change_of_mind} is not in [0, 1]"
                ));
            }
            let users = wst::users::population(users, tremor_levels.as_deref())
                .map_err(anyhow::Error::msg)?
                .into_iter()
                .map(|u| wst::users::User {
                    change_of_mind,
                    ..u
                })
                .collect();
            let threads = threads.unwrap_or_else(|| {
                std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
            });
            let options = wst::battery::Options {
                variants,
                users,
                seeds: usize::from(seeds),
                config: ConfigSource::locate(config.as_deref())?,
                recordings: (!no_recordings).then(|| out.join("runs")),
                threads,
                show_progress: true,
            };
            wst_battery(&scenarios, &options, &out)
        }
    }
}

fn metrics(file: &std::path::Path, baseline: Option<&std::path::Path>) -> Result<()> {
    let recording = Recording::read(file)?;
    let alpha = match baseline {
        Some(b) => Some(wheelchair_core::metrics::baseline_alpha(
            &Recording::read(b)?.samples(),
        )),
        None => None,
    };
    let m = run_metrics(&recording.metrics(alpha));
    outln!("{}", serde_json::to_string_pretty(&m)?)?;
    Ok(())
}

fn wst_battery(
    scenarios: &std::path::Path,
    options: &wst::battery::Options,
    out: &std::path::Path,
) -> Result<()> {
    let tasks = wst::battery::load_tasks(scenarios)?;
    let battery = wst::battery::run(&tasks, options)?;
    let report = wst::report::write(&battery, out)?;
    outln!(
        "{} runs in {:.1} s on {} threads",
        battery.results.len(),
        battery.wall_s,
        battery.threads
    )?;
    outln!(
        "| mode | entropy % | time ratio % | collisions | hard stops/run | inputs/min | fights/run | neglect % | WST score | successes |"
    )?;
    outln!("|---|---|---|---|---|---|---|---|---|---|")?;
    for v in wst::report::variants(&battery) {
        let a = wst::report::averages(battery.of(v));
        let f = |x: Option<f64>| x.map_or("n/a".to_string(), |x| format!("{x:.2}"));
        outln!(
            "| {} | {} | {} | {} | {:.2} | {:.2} | {} | {} | {:.2} | {}/{} |",
            v.as_str(),
            f(a.entropy_pct),
            f(a.time_ratio_pct),
            a.collisions,
            a.hard_stops_per_run,
            a.inputs_per_min,
            f(a.fights_per_run),
            f(a.neglect_pct),
            a.score_mean,
            a.successes,
            a.runs
        )?;
    }
    let targets = wst::report::targets(&battery);
    let missed: Vec<_> = targets.iter().filter(|t| !t.is_met).collect();
    outln!(
        "targets    {} of {} missed (listed at the top of the report)",
        missed.len(),
        targets.len()
    )?;
    outln!("report     {}", report.display())?;
    Ok(())
}

fn tokio_runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the async runtime")
}

fn agent(args: AgentArgs) -> Result<()> {
    let chair = ChairId::parse(&args.chair_id).map_err(|e| anyhow!("--chair-id: {e}"))?;
    let source = ConfigSource::locate(args.config.as_deref())?;
    match (args.build_map, &args.sim, &args.map) {
        (true, Some(_), _) => {
            return Err(anyhow!(
                "--build-map cannot be used with --sim: a scenario says whether the chair knows \
                 its map ([map] known = false builds it)"
            ));
        }
        (true, _, Some(map)) => {
            return Err(anyhow!(
                "--build-map cannot be used with --map {}: the chair either starts from a map \
                 file or builds its own",
                map.display()
            ));
        }
        _ => {}
    }
    let (config, spec) = match (&args.sim, &args.map) {
        (None, None) if args.build_map => (source.config()?, SourceSpec::BuildMap),
        (Some(file), _) => {
            let scenario = Scenario::load(file)?;
            let config =
                source.config_with_overrides(&scenario.config_overrides, &scenario.file)?;
            (config, SourceSpec::Sim(Box::new(scenario)))
        }
        (None, Some(map)) => {
            let grid = wheelchair_core::map::map_server::load_map(map)?;
            (source.config()?, SourceSpec::External(Box::new(grid)))
        }
        (None, None) if args.ros.ros2 => (source.config()?, SourceSpec::MapFromRos2),
        (None, None) => {
            return Err(anyhow!(
                "give --sim SCENARIO, --map MAP.yaml, --build-map or --ros2"
            ));
        }
    };
    let ros2 = if args.ros.ros2 {
        Some(source.ros2_config(&args.ros.names.overrides())?)
    } else {
        if args.ros.names.ros_domain.is_some() || args.ros.names.ros_namespace.is_some() {
            return Err(anyhow!("--ros-domain and --ros-namespace need --ros2"));
        }
        None
    };
    let mut agent = source.agent_config(config.control_rate_hz)?;
    if let Some(dir) = args.sessions {
        agent.sessions.dir = Some(dir);
    }
    let duration = match args.duration_s {
        Some(s) if s.is_finite() && s > 0.0 => Some(Duration::from_secs_f64(s)),
        Some(s) => {
            return Err(anyhow!(
                "--duration-s {s}: must be a positive number of seconds"
            ));
        }
        None => None,
    };
    let options = AgentOptions {
        chair: chair.clone(),
        config,
        agent,
        source: spec,
        duration,
        zenoh: args.zenoh.config()?,
        rerun: args.rerun.sinks(),
        goals_file: args.goals_file,
    };
    let runtime = tokio_runtime()?;
    let status = runtime.block_on(async move {
        let handle = wheelchair_agent::runtime::start_with_ros2(options, ros2).await?;
        eprintln!(
            "agent {chair} running ({}); keys wheelchair/{chair}/**; Ctrl-C to stop",
            source.describe()
        );
        if let Some(line) = handle.ros2_description() {
            eprintln!("{line}");
        }
        handle.run_until_ctrl_c().await
    })?;
    outln!(
        "ticks {} ({:.1} s), overruns {}, missed ticks {}, dropped publishes {}, collisions {}",
        status.tick,
        status.t,
        status.overruns,
        status.missed_ticks,
        status.dropped_publishes,
        status.collisions
    )?;
    Ok(())
}

fn sim_robot(args: SimRobotArgs) -> Result<()> {
    if !args.ros2 {
        return Err(anyhow!("sim-robot needs --ros2 (its only transport)"));
    }
    let scenario = Scenario::load(&args.scenario)?;
    let source = ConfigSource::locate(args.config.as_deref())?;
    let config = source.config_with_overrides(&scenario.config_overrides, &scenario.file)?;
    let ros2 = source.ros2_config(&args.names.overrides())?;
    let timeout = args.cmd_vel_timeout_s;
    if !(timeout.is_finite() && timeout > 0.0 && timeout <= 10.0) {
        return Err(anyhow!(
            "--cmd-vel-timeout-s {timeout}: must be in (0, 10] s"
        ));
    }
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let options = SimRobotOptions {
        scenario,
        config,
        ros2,
        zenoh: args.zenoh.config()?,
        cmd_vel_timeout: Duration::from_secs_f64(timeout),
        wait_for_cmd_vel: args.wait_for_cmd_vel,
        keep_running: args.keep_running,
        record: args.record,
        stop: std::sync::Arc::clone(&stop),
    };
    let runtime = tokio_runtime()?;
    let report = runtime.block_on(async move {
        let ctrl_c = tokio::spawn(async move {
            if tokio::signal::ctrl_c().await.is_ok() {
                stop.store(true, std::sync::atomic::Ordering::Relaxed);
            }
        });
        eprintln!(
            "simulated ROS 2 base {} running ({}); Ctrl-C to stop",
            sim_robot::NODE_NAME,
            source.describe()
        );
        let report = sim_robot::run(options).await;
        ctrl_c.abort();
        report
    })?;
    outln!("{}", report.describe())?;
    Ok(())
}

fn router(mut zenoh: ZenohArgs) -> Result<()> {
    if zenoh.mode.is_none() {
        zenoh.mode = Some(NodeMode::Router);
    }
    let config = zenoh.config()?;
    let certificates = tls::expiries(&tls::zenoh_certificate_files(&config))?;
    let runtime = tokio_runtime()?;
    runtime.block_on(async move {
        // at start, then daily
        tokio::spawn(async move {
            let mut daily = tokio::time::interval(Duration::from_secs(86_400));
            loop {
                daily.tick().await;
                for w in tls::warnings(&certificates, tls::now_unix()) {
                    eprintln!("warning: {w}");
                }
            }
        });
        let session = wheelchair_link::args::open(config).await?;
        eprintln!("zenoh router {} running; Ctrl-C to stop", session.zid());
        tokio::signal::ctrl_c()
            .await
            .context("cannot listen for Ctrl-C")?;
        session
            .close()
            .await
            .map_err(|e| anyhow!("cannot close the session: {e}"))
    })
}

fn certs(dir: &std::path::Path, hosts: &[String], days: u32, ca_name: &str) -> Result<()> {
    if days == 0 {
        return Err(anyhow!("--days: must be at least 1"));
    }
    let made = tls::make_certificates(dir, ca_name, hosts, days)?;
    if made.ca_created {
        outln!(
            "new CA in {}: keep {} off the hosts",
            dir.display(),
            tls::CA_KEY
        )?;
    }
    for f in &made.files {
        outln!("wrote {}", f.display())?;
    }
    Ok(())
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
    outln!("scenario   {} ({})", s.scenario, scenario_file.display())?;
    outln!("config     {}", source.describe())?;
    outln!(
        "outcome    {} after {:.2} s simulated ({} ticks, {:.0}× real time)",
        s.outcome,
        s.time_s,
        s.ticks,
        if wall_s > 0.0 {
            s.time_s / wall_s
        } else {
            f64::INFINITY
        }
    )?;
    outln!(
        "collisions {} ({} ticks in contact)",
        s.collisions,
        s.collision_ticks
    )?;
    outln!(
        "interventions slow {} ({} ticks), stop {} ({} ticks)",
        i.slow,
        i.slow_ticks,
        i.stop,
        i.stop_ticks
    )?;
    outln!(
        "clearance  min {:.3} m, final {:.3} m; distance driven {:.2} m",
        s.min_clearance_m,
        s.final_clearance_m,
        s.distance_m
    )?;
    if let Some(m) = &s.metrics {
        let user = match (m.fights, m.stalls) {
            (Some(fights), Some(stalls)) => {
                format!("; the simulated user fought the chair {fights}×, was stalled {stalls}×")
            }
            _ => String::new(),
        };
        outln!("hard stops {}{user}", m.hard_stops)?;
    }
    outln!("recording  {}{rerun_target}", record.display())?;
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
