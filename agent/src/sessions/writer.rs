//! The session writer: the thread that owns the current session's files. The control loop hands
//! it every tick and event line with `try_send` (a full queue drops the line and counts it, never
//! waits), and the `ctl/session` requests with their reply channel, in the same queue, so that a
//! session switch falls exactly between two ticks. The JSONL is flushed at least every
//! [`FLUSH_PERIOD`], so a crash loses at most that much; the Rerun recording of the session (with
//! the `rerun` feature) is drawn by a [`RecorderThread`] of its own. Closed sessions' summaries
//! are computed on a third thread (`session-metrics`), so a long session never holds up the next.
//!
//! What the writer does that the dashboard should see (a session started or ended, requests
//! refused, the audit line of a request that named who sent it) comes back to the loop as
//! events, which publishes them on `events`; the writer has already written them into the
//! session's JSONL.

use std::fs::File;
use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use nalgebra::Point2;
use tokio::sync::oneshot;
use wheelchair_core::goals::Goal;
use wheelchair_core::map::OccupancyGrid;
use wheelchair_core::refusal;
use wheelchair_schemas::bus::ControlReply;
use wheelchair_schemas::sessions::{
    PSEUDONYM_RULE, SessionFile, SessionMeta, SessionRequest, is_pseudonym,
};
use wheelchair_schemas::{EventKind, EventRecord};

use super::store::{SessionStore, now_unix_ms};
use super::summary::summarize;
use crate::bus::requests::{parse_body, requester};
use crate::record::{JsonlWriter, RerunSinks, WorldView};
use crate::runtime::recording::{Line, PathLine, RecorderThread, TickLine};

/// The JSONL is flushed at least this often.
pub const FLUSH_PERIOD: Duration = Duration::from_millis(500);
/// The disk budget is checked this often (and whenever a session closes).
const BUDGET_PERIOD: Duration = Duration::from_secs(30);
/// Lines that may wait for the writer: five seconds of ticks at 50 Hz.
const QUEUE: usize = 256;
/// The longest purpose, characters.
pub const MAX_PURPOSE: usize = 200;
/// The longest notes, characters.
pub const MAX_NOTES: usize = 2000;
/// The request's name in events.
const REQUEST: &str = "ctl/session";

/// One item for the writer.
#[derive(Debug)]
pub enum SessionLine {
    Tick(TickLine),
    Event(EventRecord),
    /// the planned path, for the session's Rerun recording
    Path(Box<PathLine>),
    /// a `ctl/session` body at controller time `t`, and where its reply goes
    Request {
        body: Vec<u8>,
        t: f64,
        reply: oneshot::Sender<ControlReply>,
    },
}

/// What does not change during a run, owned, for each session's Rerun recording.
#[derive(Debug, Clone)]
pub struct OwnedWorld {
    pub name: String,
    pub grid: OccupancyGrid,
    pub footprint_in_chair: Vec<Point2<f64>>,
    pub goals: Vec<Goal>,
}

/// What each session's JSONL starts with, besides its `session_started` event: a `start` event
/// for the metrics (the scenario's own for the first session of a simulator run).
#[derive(Debug, Clone)]
pub struct SessionStart {
    /// the first session's `start` event
    pub first: Option<EventRecord>,
    pub max_speed_mps: f64,
    pub dead_band: f64,
    /// the mode the chair starts in
    pub mode: String,
}

/// The loop's end of the writer.
#[derive(Debug)]
pub struct SessionThread {
    lines: SyncSender<SessionLine>,
    /// lines dropped because the writer was behind (also counted into the session's metadata)
    pub dropped: Arc<AtomicU64>,
    /// whether each session also has a Rerun recording (which wants the planned path)
    pub rrd: bool,
    events: Receiver<EventRecord>,
    thread: JoinHandle<()>,
}

impl SessionThread {
    /// Starts the writer, which begins the automatic session at once (before the first tick).
    pub fn start(
        store: Arc<SessionStore>,
        world: OwnedWorld,
        start: SessionStart,
        rrd: bool,
    ) -> io::Result<Self> {
        let (lines, rx) = sync_channel(QUEUE);
        let (events_tx, events) = std::sync::mpsc::channel();
        let dropped = Arc::new(AtomicU64::new(0));
        let rrd = rrd && cfg!(feature = "rerun");
        let metrics = MetricsWorker::spawn(Arc::clone(&store))?;
        for id in store.pending_summaries() {
            metrics.compute(id);
        }
        let mut writer = Writer {
            store,
            world,
            start,
            rrd,
            current: None,
            last_t: 0.0,
            events: events_tx,
            dropped: Arc::clone(&dropped),
            metrics,
            last_budget: Instant::now(),
        };
        writer.begin(None, "automatic".into(), String::new(), 0.0)?;
        writer.enforce_budget();
        let thread = std::thread::Builder::new()
            .name("session-writer".into())
            .spawn(move || writer.run(&rx))?;
        Ok(Self {
            lines,
            dropped,
            rrd,
            events,
            thread,
        })
    }

    /// Hands a line over without waiting; a request that finds the queue full is refused.
    pub fn send(&self, line: SessionLine) {
        match self.lines.try_send(line) {
            Ok(()) => {}
            Err(TrySendError::Full(SessionLine::Request { reply, .. })) => {
                let _ = reply.send(ControlReply::refused(
                    "the session store is busy; try again in a moment",
                ));
            }
            Err(TrySendError::Full(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Disconnected(SessionLine::Request { reply, .. })) => {
                let _ = reply.send(ControlReply::refused("the session store has stopped"));
            }
            Err(TrySendError::Disconnected(_)) => {}
        }
    }

    /// The events the writer made since the last call (to publish; they are already recorded).
    pub fn drain_events(&self) -> Vec<EventRecord> {
        self.events.try_iter().collect()
    }

    /// Closes the channel: the writer ends the session (`agent_stopped`), flushes, and waits
    /// for its summary.
    pub fn finish(self) -> io::Result<()> {
        drop(self.lines);
        self.thread
            .join()
            .map_err(|_| io::Error::other("the session writer thread panicked"))
    }
}

/// The session being written.
struct Open {
    meta: SessionMeta,
    jsonl: JsonlWriter<File>,
    rrd: Option<RecorderThread>,
    ticks: u64,
    dirty: bool,
    last_flush: Instant,
    dropped_at_start: u64,
}

struct Writer {
    store: Arc<SessionStore>,
    world: OwnedWorld,
    start: SessionStart,
    rrd: bool,
    current: Option<Open>,
    last_t: f64,
    events: Sender<EventRecord>,
    dropped: Arc<AtomicU64>,
    metrics: MetricsWorker,
    last_budget: Instant,
}

impl Writer {
    fn run(mut self, rx: &Receiver<SessionLine>) {
        loop {
            match rx.recv_timeout(FLUSH_PERIOD) {
                Ok(line) => self.handle(line),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            if let Some(open) = &mut self.current
                && open.dirty
                && open.last_flush.elapsed() >= FLUSH_PERIOD
            {
                if let Err(e) = open.jsonl.flush() {
                    eprintln!("error: session {}: cannot write: {e}", open.meta.id);
                }
                open.dirty = false;
                open.last_flush = Instant::now();
            }
            if self.last_budget.elapsed() >= BUDGET_PERIOD {
                self.enforce_budget();
            }
        }
        self.end("agent_stopped", self.last_t);
        self.metrics.finish();
    }

    fn handle(&mut self, line: SessionLine) {
        match line {
            SessionLine::Tick(tick) => {
                self.last_t = tick.0.t;
                if let Some(goals) = &tick.1.goals {
                    self.world.goals.clone_from(goals);
                }
                if let Some(open) = &mut self.current {
                    write_line(open, &tick.0);
                    open.ticks += 1;
                    if let Some(r) = &mut open.rrd {
                        r.send(Line::Tick(tick));
                    }
                }
            }
            SessionLine::Event(event) => {
                self.last_t = event.t;
                self.record(&event);
            }
            SessionLine::Path(path) => {
                if let Some(r) = self.current.as_mut().and_then(|open| open.rrd.as_mut()) {
                    r.send(Line::Path(path));
                }
            }
            SessionLine::Request { body, t, reply } => {
                self.last_t = t;
                let answer = self.request(&body, t);
                let _ = reply.send(answer);
            }
        }
    }

    /// Writes an event into the current session (JSONL and Rerun).
    fn record(&mut self, event: &EventRecord) {
        if let Some(open) = &mut self.current {
            write_line(open, event);
            if let Some(r) = &mut open.rrd {
                r.send(Line::Event(event.clone()));
            }
        }
    }

    /// Records an event of the writer's own and hands it to the loop to publish.
    fn tell(&mut self, event: EventRecord) {
        self.record(&event);
        let _ = self.events.send(event);
    }

    /// Starts a session: its folder, its files, its first lines.
    fn begin(
        &mut self,
        driver: Option<String>,
        purpose: String,
        notes: String,
        t: f64,
    ) -> io::Result<SessionMeta> {
        let meta = self.store.begin(driver, purpose, notes, now_unix_ms())?;
        let jsonl = JsonlWriter::new(File::create(
            self.store.file_path(&meta.id, SessionFile::Jsonl),
        )?);
        let rrd = if self.rrd {
            let sinks = RerunSinks {
                rrd: Some(self.store.file_path(&meta.id, SessionFile::Rrd)),
                connect_url: None,
            };
            let view = WorldView {
                scenario: &self.world.name,
                grid: &self.world.grid,
                footprint_in_chair: &self.world.footprint_in_chair,
                goals: &self.world.goals,
            };
            match RecorderThread::start(&sinks, &format!("{} {}", self.world.name, meta.id), &view)
            {
                Ok(r) => Some(r),
                Err(e) => {
                    eprintln!("warning: session {}: no Rerun recording: {e}", meta.id);
                    None
                }
            }
        } else {
            None
        };
        self.current = Some(Open {
            meta: meta.clone(),
            jsonl,
            rrd,
            ticks: 0,
            dirty: false,
            last_flush: Instant::now(),
            dropped_at_start: self.dropped.load(Ordering::Relaxed),
        });
        let start = match self.start.first.take() {
            Some(first) => first,
            None => EventRecord {
                t,
                kind: EventKind::Start {
                    scenario: self.world.name.clone(),
                    seed: 0,
                    mode: self.start.mode.clone(),
                    goal: None,
                    optimal_path_m: None,
                    max_speed_mps: Some(self.start.max_speed_mps),
                    dead_band: Some(self.start.dead_band),
                },
            },
        };
        self.record(&start);
        self.tell(EventRecord {
            t,
            kind: EventKind::SessionStarted {
                id: meta.id.clone(),
                driver: meta.driver.clone(),
                purpose: meta.purpose.clone(),
            },
        });
        Ok(meta)
    }

    /// Ends the current session, if any; its summary follows on the metrics thread. An
    /// automatic session without a single tick is not kept.
    fn end(&mut self, reason: &str, t: f64) -> Option<SessionMeta> {
        let id = self.current.as_ref()?.meta.id.clone();
        self.tell(EventRecord {
            t,
            kind: EventKind::SessionEnded {
                id: id.clone(),
                reason: reason.to_string(),
            },
        });
        let mut open = self.current.take()?;
        if let Err(e) = open.jsonl.sync() {
            eprintln!("error: session {id}: cannot write: {e}");
        }
        if let Some(r) = open.rrd.take()
            && let Err(e) = r.finish()
        {
            eprintln!("error: session {id}: the Rerun recording is incomplete: {e}");
        }
        let dropped = self
            .dropped
            .load(Ordering::Relaxed)
            .saturating_sub(open.dropped_at_start);
        let meta = match self.store.end(&id, reason, dropped, now_unix_ms()) {
            Ok(meta) => meta,
            Err(e) => {
                eprintln!("error: session {id}: cannot write its metadata: {e}");
                return None;
            }
        };
        if open.ticks == 0 && meta.driver.is_none() && !meta.pinned {
            if let Err(e) = self.store.delete(&id) {
                eprintln!("warning: session {id}: cannot delete the empty session: {e}");
            }
        } else {
            self.metrics.compute(id);
        }
        self.enforce_budget();
        Some(meta)
    }

    fn enforce_budget(&mut self) {
        self.last_budget = Instant::now();
        let (deleted, errors) = self.store.enforce_budget();
        for id in deleted {
            eprintln!(
                "sessions: {id} deleted: the store was over its budget of {} MB",
                self.store.budget_bytes() / 1_000_000
            );
        }
        for e in errors {
            eprintln!("warning: {e}");
        }
    }

    /// Applies one `ctl/session` request; a refused request changes nothing and is an event.
    fn request(&mut self, body: &[u8], t: f64) -> ControlReply {
        let reply = match parse_body::<SessionRequest>(body) {
            Ok(request) => self.apply(request, t),
            Err(e) => Err(e),
        };
        let reply = match reply {
            Ok(meta) => ControlReply {
                ok: true,
                error: None,
                mode: None,
                goal: None,
                goals: None,
                session: Some(Box::new(meta)),
            },
            Err(error) => {
                let error = refusal::shorten(&error);
                self.tell(EventRecord {
                    t,
                    kind: EventKind::RequestRejected {
                        request: REQUEST.into(),
                        error: error.clone(),
                    },
                });
                ControlReply::refused(error)
            }
        };
        if let Some((by, logged)) = requester(&redact_driver(body)) {
            self.tell(EventRecord {
                t,
                kind: EventKind::ControlRequest {
                    request: REQUEST.into(),
                    by,
                    body: logged,
                    ok: reply.ok,
                    error: reply.error.clone(),
                },
            });
        }
        reply
    }

    fn apply(&mut self, request: SessionRequest, t: f64) -> Result<SessionMeta, String> {
        match request {
            SessionRequest::Start {
                driver,
                purpose,
                notes,
            } => {
                if let Some(d) = &driver
                    && !is_pseudonym(d)
                {
                    // the value is not quoted back: it may be a name
                    return Err(format!("`driver`: must be {PSEUDONYM_RULE}"));
                }
                let purpose = purpose.unwrap_or_else(|| "unspecified".into());
                check_length("purpose", &purpose, MAX_PURPOSE)?;
                let notes = notes.unwrap_or_default();
                check_length("notes", &notes, MAX_NOTES)?;
                self.end("new_session", t);
                self.begin(driver, purpose, notes, t)
                    .map_err(|e| format!("cannot start a session: {e}"))
            }
            SessionRequest::End {} => {
                let ended = self.end("request", t);
                self.begin(None, "automatic".into(), String::new(), t)
                    .map_err(|e| format!("cannot start the next session: {e}"))?;
                ended.ok_or_else(|| "no session was being recorded".to_string())
            }
            SessionRequest::Pin { id } => self.store.set_pinned(&id, true),
            SessionRequest::Unpin { id } => self.store.set_pinned(&id, false),
            SessionRequest::Annotate { id, notes } => {
                check_length("notes", &notes, MAX_NOTES)?;
                let meta = self.store.annotate(&id, notes)?;
                if let Some(open) = &mut self.current
                    && open.meta.id == meta.id
                {
                    open.meta.notes.clone_from(&meta.notes);
                }
                Ok(meta)
            }
        }
    }
}

/// The body with a driver that is not a pseudonym replaced: it may be a name, and is never
/// written down (the audit line quotes the body).
fn redact_driver(body: &[u8]) -> std::borrow::Cow<'_, [u8]> {
    let Ok(mut value) = serde_json::from_slice::<serde_json::Value>(body) else {
        return std::borrow::Cow::Borrowed(body);
    };
    match value.get_mut("driver") {
        Some(driver) if !driver.is_null() && !driver.as_str().is_some_and(is_pseudonym) => {
            *driver = serde_json::Value::String("<refused: not a pseudonym>".into());
            std::borrow::Cow::Owned(serde_json::to_vec(&value).unwrap_or_default())
        }
        _ => std::borrow::Cow::Borrowed(body),
    }
}

fn check_length(key: &str, text: &str, max: usize) -> Result<(), String> {
    let n = text.chars().count();
    if n > max {
        return Err(format!("`{key}`: {n} characters: at most {max}"));
    }
    Ok(())
}

fn write_line(open: &mut Open, value: &impl serde::Serialize) {
    if let Err(e) = open.jsonl.line(value) {
        eprintln!("error: session {}: cannot write: {e}", open.meta.id);
    }
    open.dirty = true;
}

/// Computes closed sessions' summaries, one at a time, off the writer.
struct MetricsWorker {
    ids: Option<Sender<String>>,
    thread: Option<JoinHandle<()>>,
}

impl MetricsWorker {
    fn spawn(store: Arc<SessionStore>) -> io::Result<Self> {
        let (ids, rx) = std::sync::mpsc::channel::<String>();
        let thread = std::thread::Builder::new()
            .name("session-metrics".into())
            .spawn(move || {
                while let Ok(id) = rx.recv() {
                    let path = store.file_path(&id, SessionFile::Jsonl);
                    match summarize(&path) {
                        Ok(summary) => {
                            // the session may have been deleted by the budget meanwhile
                            if store.get(&id).is_some()
                                && let Err(e) = store.set_summary(&id, summary)
                            {
                                eprintln!("warning: {e}");
                            }
                        }
                        Err(e) => {
                            eprintln!("warning: session {id}: cannot read {}: {e}", path.display());
                        }
                    }
                }
            })?;
        Ok(Self {
            ids: Some(ids),
            thread: Some(thread),
        })
    }

    fn compute(&self, id: String) {
        if let Some(ids) = &self.ids {
            let _ = ids.send(id);
        }
    }

    /// Waits for what is queued.
    fn finish(&mut self) {
        self.ids = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
