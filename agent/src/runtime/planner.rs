//! The planning thread: cost-to-go fields are computed beside the control loop (SPEC §2), never
//! on it. The tick hands over [`Controller::planning_request`] — and in explore mode
//! [`Controller::search_request`], the choice of the next pose — when the thread is idle and
//! installs finished work when it polls; neither side ever waits for the other.

use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError, sync_channel};

use wheelchair_core::controller::{Controller, PlannedFields, PlanningRequest};
use wheelchair_core::search::{SearchPlan, SearchRequest};

/// Work for the thread.
#[derive(Debug)]
#[allow(clippy::large_enum_variant)] // one at a time through a channel of one
enum Work {
    Fields(PlanningRequest),
    /// with the time it was asked at
    Search(SearchRequest, f64),
}

/// Finished work.
#[derive(Debug)]
enum Done {
    Fields(PlannedFields),
    Search(Box<SearchPlan>, f64),
}

/// A named planning thread and its two channels.
#[derive(Debug)]
pub struct PlannerThread {
    requests: SyncSender<Work>,
    results: Receiver<Done>,
    busy: bool,
}

impl PlannerThread {
    /// Starts the thread; it ends when this handle is dropped.
    pub fn spawn() -> std::io::Result<Self> {
        let (requests, request_rx) = sync_channel::<Work>(1);
        let (result_tx, results) = sync_channel::<Done>(1);
        std::thread::Builder::new()
            .name("planner".into())
            .spawn(move || {
                while let Ok(work) = request_rx.recv() {
                    let done = match work {
                        Work::Fields(request) => Done::Fields(request.run()),
                        Work::Search(request, t) => Done::Search(Box::new(request.run()), t),
                    };
                    if result_tx.send(done).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Self {
            requests,
            results,
            busy: false,
        })
    }

    /// Between two ticks: installs finished work, and when the thread is idle hands it the
    /// controller's next request, if any (the fields first). Never blocks.
    pub fn poll(&mut self, controller: &mut Controller, now_s: f64) {
        match self.results.try_recv() {
            Ok(Done::Fields(planned)) => {
                controller.install_fields(planned);
                self.busy = false;
            }
            Ok(Done::Search(plan, t)) => {
                controller.install_search(*plan, t);
                self.busy = false;
            }
            Err(TryRecvError::Empty) => {}
            Err(TryRecvError::Disconnected) => self.busy = false,
        }
        if self.busy {
            return;
        }
        let work = match controller.planning_request(now_s) {
            Some(request) => Some(Work::Fields(request)),
            None => controller.search_request().map(|r| Work::Search(r, now_s)),
        };
        if let Some(work) = work {
            match self.requests.try_send(work) {
                Ok(()) => self.busy = true,
                // the thread died or is somehow full: the loop goes on with what it has
                Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {}
            }
        }
    }

    pub fn is_busy(&self) -> bool {
        self.busy
    }
}
