//! What a session's JSONL says happened ([`SessionSummary`]): read line by line (a session may
//! be hours long), with the metrics of SPEC §14 through the same [`sample_of`] and
//! [`run_metrics`] as `wheelchair metrics`. A line that cannot be read — the last line of a
//! session cut by a crash — is counted and skipped, never an error.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufRead, BufReader};
use std::path::Path;

use wheelchair_core::metrics;
use wheelchair_schemas::sessions::SessionSummary;
use wheelchair_schemas::{EventKind, RecordLine};

use crate::record::metrics::{run_metrics, sample_of, task_of};

/// The summary of the JSONL file at `path` (an absent file is an empty session).
pub fn summarize(path: &Path) -> io::Result<SessionSummary> {
    let mut reader = match File::open(path) {
        Ok(f) => BufReader::with_capacity(1 << 16, f),
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return Ok(summarize_lines::<Vec<u8>>(&[]));
        }
        Err(e) => return Err(e),
    };
    let mut all = Vec::new();
    let mut line = Vec::new();
    loop {
        line.clear();
        if reader.read_until(b'\n', &mut line)? == 0 {
            break;
        }
        all.push(std::mem::take(&mut line));
    }
    Ok(summarize_lines(&all))
}

/// The summary of these lines (each one JSON object, with or without its newline).
pub fn summarize_lines<L: AsRef<[u8]>>(lines: &[L]) -> SessionSummary {
    let mut samples = Vec::new();
    let mut start: Option<EventKind> = None;
    let mut first_t: Option<f64> = None;
    let mut last: Option<(f64, String, [f64; 3])> = None;
    let mut distance_m = 0.0;
    let mut time_in_mode_s: BTreeMap<String, f64> = BTreeMap::new();
    let mut interventions_by_reason: BTreeMap<String, u64> = BTreeMap::new();
    let mut collision_events = 0;
    let mut ignored_lines = 0;
    for line in lines {
        let bytes = line.as_ref();
        if bytes.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        let Ok(parsed) = serde_json::from_slice::<RecordLine>(bytes) else {
            ignored_lines += 1;
            continue;
        };
        match parsed {
            RecordLine::Tick(tick) => {
                first_t.get_or_insert(tick.t);
                if let Some((t, mode, pose)) = &last {
                    let dt = tick.t - t;
                    if dt.is_finite() && dt > 0.0 {
                        *time_in_mode_s.entry(mode.clone()).or_default() += dt;
                    }
                    let d = (tick.pose[0] - pose[0]).hypot(tick.pose[1] - pose[1]);
                    if d.is_finite() {
                        distance_m += d;
                    }
                }
                last = Some((tick.t, tick.mode.clone(), tick.pose));
                samples.push(sample_of(&tick));
            }
            RecordLine::Event(event) => match event.kind {
                EventKind::Start { .. } if start.is_none() => start = Some(event.kind),
                EventKind::Intervention { reason, .. } => {
                    *interventions_by_reason
                        .entry(reason.unwrap_or_else(|| "none".into()))
                        .or_default() += 1;
                }
                EventKind::Collision { .. } => collision_events += 1,
                _ => {}
            },
            RecordLine::Summary(_) => {}
        }
    }
    let metrics = (!samples.is_empty()).then(|| {
        let m = metrics::compute(&samples, &task_of(start.as_ref()), None);
        Box::new(run_metrics(&m))
    });
    SessionSummary {
        duration_s: match (first_t, &last) {
            (Some(a), Some((b, _, _))) => (b - a).max(0.0),
            _ => 0.0,
        },
        ticks: samples.len() as u64,
        distance_m,
        time_in_mode_s,
        interventions_by_reason,
        collisions: metrics.as_ref().map_or(collision_events, |m| m.collisions),
        hard_stops: metrics.as_ref().map_or(0, |m| m.hard_stops),
        metrics,
        ignored_lines,
    }
}
