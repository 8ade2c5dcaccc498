//! The metrics of a recording (SPEC §14): recording lines → the core's plain
//! [`Sample`]s and [`TaskFacts`], and the core's [`Metrics`] → the schema's [`RunMetrics`].
//! The simulator's summary line and `wheelchair metrics FILE` both go through
//! [`sample_of`], [`task_of`] and [`run_metrics`], so they agree to the last digit.

use std::path::{Path, PathBuf};

use thiserror::Error;
use wheelchair_core::metrics::{self, Metrics, Sample, TaskFacts};
use wheelchair_schemas::{
    EventKind, EventRecord, InterventionKind, RecordLine, RunMetrics, Summary, TickRecord,
};

/// The sample of a tick line: the most probable goal is the one of highest determinate belief
/// (none when the top is tied or there are no goals); a hard stop is an intervention `stop`;
/// the simulated user's goal, fights and stalls come from its `user_goal` and `user_action`.
pub fn sample_of(tick: &TickRecord) -> Sample {
    let mut best: Option<(&str, f64)> = None;
    let mut is_tied = false;
    for (id, p) in &tick.belief {
        let Some(p) = *p else { continue };
        match best {
            Some((_, q)) if p < q => {}
            Some((_, q)) if p == q => is_tied = true,
            _ => {
                best = Some((id, p));
                is_tied = false;
            }
        }
    }
    Sample {
        t_s: tick.t,
        pose: tick.pose,
        velocity: tick.velocity,
        joystick: tick.joystick,
        cmd_user: tick.cmd_user,
        cmd_safe: tick.cmd_safe,
        is_collision: tick.collision,
        is_attending: tick.attending,
        predicted_goal: if is_tied {
            None
        } else {
            best.map(|(id, _)| id.to_string())
        },
        is_hard_stop: tick.intervention == InterventionKind::Stop,
        intended_goal: tick.user_goal.clone(),
        is_in_fight: tick.user_action.map(|a| a.is_fight()),
        is_in_stall: tick.user_action.map(|a| a.is_stall()),
    }
}

/// The task facts of a recording's start event (defaults for recordings that predate them:
/// no goal, no optimal path, 1 m/s, dead band 0.1).
pub fn task_of(start: Option<&EventKind>) -> TaskFacts {
    match start {
        Some(EventKind::Start {
            goal,
            optimal_path_m,
            max_speed_mps,
            dead_band,
            ..
        }) => TaskFacts {
            true_goal: goal.clone(),
            optimal_path_m: *optimal_path_m,
            max_speed_mps: max_speed_mps.unwrap_or(1.0),
            dead_band: dead_band.unwrap_or(0.1),
        },
        _ => TaskFacts {
            true_goal: None,
            optimal_path_m: None,
            max_speed_mps: 1.0,
            dead_band: 0.1,
        },
    }
}

/// The schema form of the core's metrics.
pub fn run_metrics(m: &Metrics) -> RunMetrics {
    RunMetrics {
        time_spent_s: m.time_spent_s,
        time_optimal_s: m.time_optimal_s,
        time_ratio: m.time_ratio,
        collisions: m.collisions,
        collision_ticks: m.collision_ticks,
        hard_stops: m.hard_stops,
        fights: m.fights,
        stalls: m.stalls,
        inputs: m.inputs,
        inputs_per_min: m.inputs_per_min,
        alpha_run: m.alpha_run,
        alpha: m.alpha,
        alpha_source: m.alpha_source.as_str().to_string(),
        entropy: m.entropy,
        entropy_pct: m.entropy_pct,
        error_bins: m.error_bins,
        neglect_rate: m.neglect_rate,
        secondary_tasks: m.secondary_tasks,
        secondary_tasks_per_min: m.secondary_tasks_per_min,
        prediction_accuracy: m.prediction_accuracy,
        prediction_accuracy_by_decile: m.prediction_accuracy_by_decile,
        joystick_samples: m.joystick_samples,
    }
}

/// A recording that cannot be read; names the file and, for a bad line, its number (from 1).
#[derive(Debug, Error)]
pub enum RecordingError {
    #[error("{}: cannot read: {source}", file.display())]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{}:{line}: not a recording line: {message}", file.display())]
    Line {
        file: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{}: no tick lines", file.display())]
    Empty { file: PathBuf },
}

/// The lines of a JSONL recording.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub ticks: Vec<TickRecord>,
    pub events: Vec<EventRecord>,
    pub summary: Option<Summary>,
}

impl Recording {
    /// Reads a recording; blank lines are skipped, any other line must be a recording line.
    pub fn read(file: &Path) -> Result<Self, RecordingError> {
        let text = std::fs::read_to_string(file).map_err(|source| RecordingError::Io {
            file: file.to_path_buf(),
            source,
        })?;
        let mut recording = Recording::default();
        for (i, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let parsed: RecordLine =
                serde_json::from_str(line).map_err(|e| RecordingError::Line {
                    file: file.to_path_buf(),
                    line: i + 1,
                    message: e.to_string(),
                })?;
            match parsed {
                RecordLine::Tick(t) => recording.ticks.push(*t),
                RecordLine::Event(e) => recording.events.push(e),
                RecordLine::Summary(s) => recording.summary = Some(s.summary),
            }
        }
        if recording.ticks.is_empty() {
            return Err(RecordingError::Empty {
                file: file.to_path_buf(),
            });
        }
        Ok(recording)
    }

    pub fn samples(&self) -> Vec<Sample> {
        self.ticks.iter().map(sample_of).collect()
    }

    pub fn task(&self) -> TaskFacts {
        task_of(
            self.events
                .iter()
                .map(|e| &e.kind)
                .find(|k| matches!(k, EventKind::Start { .. })),
        )
    }

    /// The metrics of the recording, α from `baseline_alpha` when given.
    pub fn metrics(&self, baseline_alpha: Option<[f64; 2]>) -> Metrics {
        metrics::compute(&self.samples(), &self.task(), baseline_alpha)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;
    use wheelchair_schemas::InterventionKind;

    fn tick(belief: &[(&str, Option<f64>)]) -> TickRecord {
        TickRecord {
            t: 0.0,
            tick: 1,
            mode: "manual".into(),
            pose: [0.0; 3],
            velocity: [0.0; 2],
            joystick: [0.0; 2],
            cmd_user: [0.0; 2],
            cmd_assisted: [0.0; 2],
            cmd_safe: [0.0; 2],
            belief: belief
                .iter()
                .map(|(id, p)| (id.to_string(), *p))
                .collect::<BTreeMap<_, _>>(),
            intervention: InterventionKind::None,
            reason: None,
            collision: false,
            clearance_m: 1.0,
            safe_pose: None,
            collision_pose: None,
            attending: Some(true),
            authority: None,
            unsteadiness: None,
            escaping: false,
            user_action: None,
            user_goal: None,
        }
    }

    #[test]
    fn the_predicted_goal_is_the_top_belief_and_a_tie_names_none() {
        let top = |b: &[(&str, Option<f64>)]| sample_of(&tick(b)).predicted_goal;
        assert_eq!(top(&[("a", Some(0.3)), ("b", Some(0.7))]), Some("b".into()));
        assert_eq!(top(&[("a", Some(0.5)), ("b", Some(0.5))]), None);
        assert_eq!(top(&[("a", None), ("b", Some(0.1))]), Some("b".into()));
        assert_eq!(top(&[]), None);
    }

    #[test]
    fn a_bad_line_is_named_by_file_and_number() {
        let dir = tempfile::tempdir().expect("temp dir");
        let file = dir.path().join("r.jsonl");
        let good = serde_json::to_string(&tick(&[])).expect("serialises");
        std::fs::write(&file, format!("{good}\n\n{{\"t\": \"oops\"}}\n")).expect("written");
        let e = Recording::read(&file)
            .expect_err("line 3 is bad")
            .to_string();
        assert!(e.contains("r.jsonl:3:"), "{e}");
        std::fs::write(&file, format!("{good}\n")).expect("written");
        let r = Recording::read(&file).expect("one tick");
        assert_eq!(r.ticks.len(), 1);
        assert_eq!(r.task().max_speed_mps, 1.0);
    }
}
