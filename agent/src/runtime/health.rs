//! Tick timing for `health`: work time and period over a sliding window (p50, p99, max),
//! overruns and missed ticks since start.

use std::collections::VecDeque;
use std::time::Duration;

use wheelchair_schemas::bus::TimingMsg;

/// A sliding window of durations.
#[derive(Debug, Clone)]
pub struct Window {
    samples: VecDeque<f64>,
    capacity: usize,
}

impl Window {
    pub fn new(capacity: usize) -> Self {
        Self {
            samples: VecDeque::with_capacity(capacity),
            capacity: capacity.max(1),
        }
    }

    pub fn push(&mut self, d: Duration) {
        if self.samples.len() == self.capacity {
            self.samples.pop_front();
        }
        self.samples.push_back(d.as_secs_f64() * 1e3);
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Nearest-rank percentiles; zeros for an empty window.
    pub fn timing(&self) -> TimingMsg {
        let mut v: Vec<f64> = self.samples.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        let rank = |p: f64| -> f64 {
            if v.is_empty() {
                return 0.0;
            }
            let i = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
            v.get(i).copied().unwrap_or(0.0)
        };
        TimingMsg {
            p50_ms: rank(0.5),
            p99_ms: rank(0.99),
            max_ms: v.last().copied().unwrap_or(0.0),
        }
    }
}

/// Everything `health` reports about the loop's timing.
#[derive(Debug, Clone)]
pub struct TickTiming {
    pub period: Duration,
    pub work: Window,
    pub intervals: Window,
    pub overruns: u64,
    pub missed_ticks: u64,
    last_scheduled: Option<tokio::time::Instant>,
}

impl TickTiming {
    pub fn new(period: Duration, window_ticks: usize) -> Self {
        Self {
            period,
            work: Window::new(window_ticks),
            intervals: Window::new(window_ticks),
            overruns: 0,
            missed_ticks: 0,
            last_scheduled: None,
        }
    }

    /// A tick scheduled at `scheduled` started at `started`. With `MissedTickBehavior::Skip`
    /// the schedule jumps over missed ticks: a gap of k periods means k − 1 were skipped.
    pub fn started(&mut self, scheduled: tokio::time::Instant, started: tokio::time::Instant) {
        if let Some(last) = self.last_scheduled {
            let gap = scheduled.saturating_duration_since(last);
            let periods = (gap.as_secs_f64() / self.period.as_secs_f64()).round() as u64;
            self.missed_ticks += periods.saturating_sub(1);
        }
        self.last_scheduled = Some(scheduled);
        let _ = started;
    }

    /// The interval since the previous tick's start, and this tick's work time.
    pub fn finished(&mut self, since_previous_start: Option<Duration>, work: Duration) {
        if let Some(d) = since_previous_start {
            self.intervals.push(d);
        }
        self.work.push(work);
        if work > self.period {
            self.overruns += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_by_nearest_rank() {
        let mut w = Window::new(100);
        for ms in 1..=100 {
            w.push(Duration::from_millis(ms));
        }
        let t = w.timing();
        assert!((t.p50_ms - 50.0).abs() < 1e-9, "{t:?}");
        assert!((t.p99_ms - 99.0).abs() < 1e-9, "{t:?}");
        assert!((t.max_ms - 100.0).abs() < 1e-9, "{t:?}");
        w.push(Duration::from_millis(1));
        assert_eq!(w.len(), 100);
    }

    #[test]
    fn skipped_ticks_and_overruns_are_counted() {
        let period = Duration::from_millis(20);
        let mut t = TickTiming::new(period, 10);
        let t0 = tokio::time::Instant::now();
        t.started(t0, t0);
        t.started(t0 + period, t0 + period);
        t.started(t0 + period * 4, t0 + period * 4);
        assert_eq!(t.missed_ticks, 2);
        t.finished(None, Duration::from_millis(25));
        t.finished(None, Duration::from_millis(5));
        assert_eq!(t.overruns, 1);
    }
}
