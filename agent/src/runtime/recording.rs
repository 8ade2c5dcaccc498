//! The agent's Rerun recording (SPEC §13; `wheelchair agent --rrd FILE [--rerun-connect URL]`):
//! the same drawing as `wheelchair sim --rrd`, written on its own thread so that logging never
//! costs the tick. The loop hands each tick's line and scene over a bounded channel with
//! `try_send`; when the recorder falls behind, lines are dropped and counted, never waited for.
//! The planned path goes the same way, on the ticks the loop reads it for the `path` topic
//! (the `path_hz` of `[telemetry]`): the drawing reuses that path and costs the tick nothing
//! more than a move into the channel.

use std::io;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

use wheelchair_core::controller::PlannedPath;
use wheelchair_schemas::{EventRecord, TickRecord};

use crate::record::{Recorder, RerunRecorder, RerunSinks, TickScene, WorldView};

/// Lines that may wait for the recorder thread: two seconds of ticks at 50 Hz.
const QUEUE: usize = 100;

/// A tick's line and scene, shared by the recorder thread and the session writer when both
/// record (no copy of the scan per tick).
pub type TickLine = Arc<(TickRecord, TickScene)>;

/// One line for the recorder thread.
#[derive(Debug)]
pub enum Line {
    Tick(TickLine),
    Event(EventRecord),
    /// the planned path of tick `tick` at time `t`, `None` when there is none
    Path(Box<PathLine>),
}

/// The planned path as the loop read it for the `path` topic.
#[derive(Debug)]
pub struct PathLine {
    pub t: f64,
    pub tick: u64,
    pub path: Option<PlannedPath>,
}

/// The recorder thread and the loop's end of its channel.
#[derive(Debug)]
pub struct RecorderThread {
    lines: SyncSender<Line>,
    /// tick lines dropped because the recorder was behind
    pub dropped_ticks: u64,
    /// event lines dropped because the recorder was behind
    pub dropped_events: u64,
    /// planned paths dropped because the recorder was behind
    pub dropped_paths: u64,
    thread: JoinHandle<io::Result<()>>,
}

impl RecorderThread {
    /// Opens the sinks (an unwritable file or an absent viewer fails here, before the loop
    /// starts), draws the static world, and starts the thread.
    pub fn start(sinks: &RerunSinks, name: &str, world: &WorldView<'_>) -> io::Result<Self> {
        let mut recorder = RerunRecorder::create(sinks, name)?;
        recorder.world(world)?;
        let (lines, rx) = sync_channel(QUEUE);
        let thread = std::thread::Builder::new()
            .name("rerun-recorder".into())
            .spawn(move || draw(recorder, &rx))?;
        Ok(Self {
            lines,
            dropped_ticks: 0,
            dropped_events: 0,
            dropped_paths: 0,
            thread,
        })
    }

    /// Hands a line over without waiting.
    pub fn send(&mut self, line: Line) {
        match self.lines.try_send(line) {
            Ok(()) => {}
            Err(TrySendError::Full(Line::Tick(_))) => self.dropped_ticks += 1,
            Err(TrySendError::Full(Line::Event(_))) => self.dropped_events += 1,
            Err(TrySendError::Full(Line::Path(_))) => self.dropped_paths += 1,
            // the thread ended on an error; `finish` reports it
            Err(TrySendError::Disconnected(_)) => {}
        }
    }

    /// Closes the channel, waits for the thread to draw what it has and flush its sinks.
    pub fn finish(self) -> io::Result<()> {
        drop(self.lines);
        self.thread
            .join()
            .map_err(|_| io::Error::other("the Rerun recorder thread panicked"))?
    }
}

fn draw(mut recorder: RerunRecorder, lines: &Receiver<Line>) -> io::Result<()> {
    while let Ok(line) = lines.recv() {
        match line {
            Line::Tick(tick) => recorder.tick_with(&tick.0, &tick.1)?,
            Line::Event(event) => recorder.event(&event)?,
            Line::Path(line) => recorder.path(line.t, line.tick, line.path.as_ref())?,
        }
    }
    recorder.finish()
}
