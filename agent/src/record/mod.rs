//! Recordings of runs: where tick, event and summary lines go.

pub mod events;
pub mod jsonl;
pub mod metrics;

use std::io;

use wheelchair_schemas::{EventRecord, RecordLine, SummaryRecord, TickRecord};

pub use jsonl::JsonlWriter;

/// A destination for the lines of a run, in order.
pub trait Recorder {
    fn tick(&mut self, record: &TickRecord) -> io::Result<()>;
    fn event(&mut self, record: &EventRecord) -> io::Result<()>;
    fn summary(&mut self, record: &SummaryRecord) -> io::Result<()>;
}

/// Keeps every line in memory (tests, tools).
#[derive(Debug, Default)]
pub struct MemoryRecorder {
    pub lines: Vec<RecordLine>,
}

impl MemoryRecorder {
    pub fn ticks(&self) -> impl Iterator<Item = &TickRecord> {
        self.lines.iter().filter_map(|l| match l {
            RecordLine::Tick(t) => Some(t.as_ref()),
            _ => None,
        })
    }

    pub fn events(&self) -> impl Iterator<Item = &EventRecord> {
        self.lines.iter().filter_map(|l| match l {
            RecordLine::Event(e) => Some(e),
            _ => None,
        })
    }
}

impl Recorder for MemoryRecorder {
    fn tick(&mut self, record: &TickRecord) -> io::Result<()> {
        self.lines.push(RecordLine::Tick(Box::new(record.clone())));
        Ok(())
    }

    fn event(&mut self, record: &EventRecord) -> io::Result<()> {
        self.lines.push(RecordLine::Event(record.clone()));
        Ok(())
    }

    fn summary(&mut self, record: &SummaryRecord) -> io::Result<()> {
        self.lines.push(RecordLine::Summary(record.clone()));
        Ok(())
    }
}

/// Drops every line (benchmarks).
#[derive(Debug, Default, Clone, Copy)]
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn tick(&mut self, _: &TickRecord) -> io::Result<()> {
        Ok(())
    }

    fn event(&mut self, _: &EventRecord) -> io::Result<()> {
        Ok(())
    }

    fn summary(&mut self, _: &SummaryRecord) -> io::Result<()> {
        Ok(())
    }
}
