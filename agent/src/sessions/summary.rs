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

/// The summary of the JSONL file at `path` (an absent file is an empty session), read one line
/// at a time.
pub fn summarize(path: &Path) -> io::Result<SessionSummary> {
    let mut summary = Summarizer::default();
    let mut reader = match File::open(path) {
        Ok(f) => BufReader::with_capacity(1 << 16, f),
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(summary.finish()),
        Err(e) => return Err(e),
    };
    let mut line = Vec::new();
    loop {
        line.clear();
        if reader.read_until(b'\n', &mut line)? == 0 {
            break;
        }
        summary.line(&line);
    }
    Ok(summary.finish())
}

/// The summary of these lines (each one JSON object, with or without its newline).
pub fn summarize_lines<L: AsRef<[u8]>>(lines: &[L]) -> SessionSummary {
    let mut summary = Summarizer::default();
    for line in lines {
        summary.line(line.as_ref());
    }
    summary.finish()
}

/// A summary being read, line by line.
#[derive(Default)]
struct Summarizer {
    samples: Vec<metrics::Sample>,
    start: Option<EventKind>,
    first_t: Option<f64>,
    /// the last tick's time, mode and pose
    last: Option<(f64, String, [f64; 3])>,
    distance_m: f64,
    time_in_mode_s: BTreeMap<String, f64>,
    interventions_by_reason: BTreeMap<String, u64>,
    collision_events: u64,
    ignored_lines: u64,
}

impl Summarizer {
    fn line(&mut self, bytes: &[u8]) {
        if bytes.iter().all(u8::is_ascii_whitespace) {
            return;
        }
        let Ok(parsed) = serde_json::from_slice::<RecordLine>(bytes) else {
            self.ignored_lines += 1;
            return;
        };
        match parsed {
            RecordLine::Tick(tick) => {
                self.first_t.get_or_insert(tick.t);
                if let Some((t, mode, pose)) = &self.last {
                    let dt = tick.t - t;
                    if dt.is_finite() && dt > 0.0 {
                        *self.time_in_mode_s.entry(mode.clone()).or_default() += dt;
                    }
                    let d = (tick.pose[0] - pose[0]).hypot(tick.pose[1] - pose[1]);
                    if d.is_finite() {
                        self.distance_m += d;
                    }
                }
                self.samples.push(sample_of(&tick));
                self.last = Some((tick.t, tick.mode, tick.pose));
            }
            RecordLine::Event(event) => match event.kind {
                EventKind::Start { .. } if self.start.is_none() => self.start = Some(event.kind),
                EventKind::Intervention { reason, .. } => {
                    *self
                        .interventions_by_reason
                        .entry(reason.unwrap_or_else(|| "none".into()))
                        .or_default() += 1;
                }
                EventKind::Collision { .. } => self.collision_events += 1,
                _ => {}
            },
            RecordLine::Summary(_) => {}
        }
    }

    fn finish(self) -> SessionSummary {
        let metrics = (!self.samples.is_empty()).then(|| {
            let m = metrics::compute(&self.samples, &task_of(self.start.as_ref()), None);
            Box::new(run_metrics(&m))
        });
        SessionSummary {
            duration_s: match (self.first_t, &self.last) {
                (Some(a), Some((b, _, _))) => (b - a).max(0.0),
                _ => 0.0,
            },
            ticks: self.samples.len() as u64,
            distance_m: self.distance_m,
            time_in_mode_s: self.time_in_mode_s,
            interventions_by_reason: self.interventions_by_reason,
            collisions: metrics
                .as_ref()
                .map_or(self.collision_events, |m| m.collisions),
            hard_stops: metrics.as_ref().map_or(0, |m| m.hard_stops),
            metrics,
            ignored_lines: self.ignored_lines,
        }
    }
}
