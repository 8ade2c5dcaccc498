//! Measures a running agent over Zenoh (issue 4's numbers): joystick put → `cmd/safe`
//! latency, and the agent process's CPU and resident memory from `/proc`.
//!
//! ```text
//! wheelchair agent --sim config/scenarios/demo.toml -l tcp/127.0.0.1:7447 --no-multicast-scouting &
//! cargo run --release -p wheelchair-agent --example zenoh_probe -- \
//!     -m client -e tcp/127.0.0.1:7447 --no-multicast-scouting latency --samples 2000
//! cargo run --release -p wheelchair-agent --example zenoh_probe -- cpu --pid $! --seconds 60
//! cargo run --release -p wheelchair-agent --example zenoh_probe -- rss --pid $! --seconds 600
//! ```
//!
//! Latency: each put carries a `seq`; the first `cmd/safe` whose `joystick_seq` echoes it ends
//! the sample. Puts are spread over the tick period (a pseudo-random delay before each), so the
//! end-to-end time includes the wait for the next tick (0 to one period, 20 ms at 50 Hz); the
//! agent reports that wait (`joystick_wait_s`), and end-to-end minus wait is the pipeline:
//! network in, the tick's work, the publisher queue, network out.

use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use clap::{Parser, Subcommand};
use wheelchair_link::args::ZenohArgs;
use wheelchair_schemas::bus::{CommandMsg, JoystickMsg};

#[derive(Debug, Parser)]
struct Cli {
    #[command(flatten)]
    zenoh: ZenohArgs,
    #[arg(long, default_value = "chair-1")]
    chair_id: String,
    #[command(subcommand)]
    what: What,
}

#[derive(Debug, Subcommand)]
enum What {
    /// joystick put → cmd/safe received
    Latency {
        #[arg(long, default_value_t = 1000)]
        samples: usize,
    },
    /// CPU of a process over a time, % of one core
    Cpu {
        #[arg(long)]
        pid: u32,
        #[arg(long, default_value_t = 60.0)]
        seconds: f64,
    },
    /// resident memory of a process, sampled every 10 s
    Rss {
        #[arg(long)]
        pid: u32,
        #[arg(long, default_value_t = 600.0)]
        seconds: f64,
    },
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

fn report(name: &str, mut v: Vec<f64>) {
    v.sort_by(f64::total_cmp);
    println!(
        "{name:<28} p50 {:>7.3} ms  p99 {:>7.3} ms  max {:>7.3} ms  (n = {})",
        percentile(&v, 0.5),
        percentile(&v, 0.99),
        v.last().copied().unwrap_or(f64::NAN),
        v.len()
    );
}

async fn latency(cli: &Cli, samples: usize) -> Result<()> {
    let session = wheelchair_link::args::open(cli.zenoh.config()?).await?;
    let joystick_key = format!("wheelchair/{}/input/joystick", cli.chair_id);
    let cmd_key = format!("wheelchair/{}/cmd/safe", cli.chair_id);
    let publisher = session
        .declare_publisher(joystick_key)
        .express(true)
        .await
        .map_err(|e| anyhow!("{e}"))?;
    let subscriber = session
        .declare_subscriber(cmd_key)
        .await
        .map_err(|e| anyhow!("{e}"))?;
    // wait for the agent to be there
    tokio::time::timeout(Duration::from_secs(10), subscriber.recv_async())
        .await
        .context("no cmd/safe from the agent within 10 s")?
        .map_err(|e| anyhow!("{e}"))?;
    let mut end_to_end = Vec::with_capacity(samples);
    let mut pipeline = Vec::with_capacity(samples);
    let mut lcg: u64 = 0x2545_f491_4f6c_dd1d;
    for seq in 0..samples as u64 {
        lcg = lcg.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        let delay_us = (lcg >> 33) % 20_000;
        tokio::time::sleep(Duration::from_micros(delay_us)).await;
        let msg = JoystickMsg {
            forward: 0.0,
            turn: if seq % 2 == 0 { 0.3 } else { -0.3 },
            seq: Some(seq),
        };
        let sent = Instant::now();
        publisher
            .put(serde_json::to_vec(&msg)?)
            .await
            .map_err(|e| anyhow!("{e}"))?;
        loop {
            let sample = tokio::time::timeout(Duration::from_secs(1), subscriber.recv_async())
                .await
                .with_context(|| format!("no cmd/safe echoing seq {seq} within 1 s"))?
                .map_err(|e| anyhow!("{e}"))?;
            let cmd: CommandMsg = serde_json::from_slice(&sample.payload().to_bytes())?;
            if cmd.joystick_seq == Some(seq) {
                let e2e = sent.elapsed().as_secs_f64() * 1e3;
                end_to_end.push(e2e);
                pipeline.push(e2e - cmd.joystick_wait_s.unwrap_or(0.0) * 1e3);
                break;
            }
        }
    }
    report("put → cmd/safe (end to end)", end_to_end);
    report("… minus the wait for a tick", pipeline);
    session.close().await.map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// utime + stime of a process, in clock ticks (100 per second on Linux).
fn cpu_ticks(pid: u32) -> Result<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"))?;
    let after = stat.rsplit_once(") ").map(|(_, s)| s).unwrap_or("");
    let fields: Vec<&str> = after.split_whitespace().collect();
    let utime: u64 = fields.get(11).context("utime")?.parse()?;
    let stime: u64 = fields.get(12).context("stime")?.parse()?;
    Ok(utime + stime)
}

fn rss_kib(pid: u32) -> Result<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status"))?;
    let line = status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .context("VmRSS")?;
    Ok(line
        .split_whitespace()
        .nth(1)
        .context("VmRSS value")?
        .parse()?)
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match &cli.what {
        What::Latency { samples } => {
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()?;
            runtime.block_on(latency(&cli, *samples))
        }
        What::Cpu { pid, seconds } => {
            let start = (Instant::now(), cpu_ticks(*pid)?);
            std::thread::sleep(Duration::from_secs_f64(*seconds));
            let used = cpu_ticks(*pid)? - start.1;
            let wall = start.0.elapsed().as_secs_f64();
            println!(
                "cpu {:.2} % of one core over {wall:.1} s ({used} ticks of 10 ms)",
                used as f64 / 100.0 / wall * 100.0
            );
            Ok(())
        }
        What::Rss { pid, seconds } => {
            let start = Instant::now();
            while start.elapsed().as_secs_f64() <= *seconds {
                println!(
                    "t {:>6.0} s  rss {:>7} KiB",
                    start.elapsed().as_secs_f64(),
                    rss_kib(*pid)?
                );
                std::thread::sleep(Duration::from_secs(10));
            }
            Ok(())
        }
    }
}
