//! A build without the `rerun` cargo feature (an on-board build that records JSONL only):
//! there is no Rerun recorder, and asking for one is refused with an error that says so.

use std::io;

use wheelchair_schemas::{EventRecord, SummaryRecord, TickRecord};

use super::{Recorder, RerunSinks};

/// No Rerun recorder can exist in this build: [`RerunRecorder::create`] always refuses.
#[derive(Debug)]
pub enum RerunRecorder {}

impl RerunRecorder {
    /// Refuses: this build cannot write `.rrd` files nor stream to a viewer.
    pub fn create(sinks: &RerunSinks, _recording_name: &str) -> io::Result<Self> {
        Err(sinks.unsupported())
    }

    pub fn finish(self) -> io::Result<()> {
        match self {}
    }
}

impl Recorder for RerunRecorder {
    fn tick(&mut self, _record: &TickRecord) -> io::Result<()> {
        match *self {}
    }

    fn event(&mut self, _record: &EventRecord) -> io::Result<()> {
        match *self {}
    }

    fn summary(&mut self, _record: &SummaryRecord) -> io::Result<()> {
        match *self {}
    }
}
