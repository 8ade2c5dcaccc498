//! The planning thread: cost-to-go fields are computed beside the control loop (SPEC §2), never
//! on it. The tick hands over [`Controller::planning_request`] when the thread is idle and
//! installs finished fields when it polls; neither side ever waits for the other.

use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError, sync_channel};

use wheelchair_core::controller::{Controller, PlannedFields, PlanningRequest};

/// A named planning thread and its two channels.
#[derive(Debug)]
pub struct PlannerThread {
    requests: SyncSender<PlanningRequest>,
    results: Receiver<PlannedFields>,
    busy: bool,
}

impl PlannerThread {
    /// Starts the thread; it ends when this handle is dropped.
    pub fn spawn() -> std::io::Result<Self> {
        let (requests, request_rx) = sync_channel::<PlanningRequest>(1);
        let (result_tx, results) = sync_channel::<PlannedFields>(1);
        std::thread::Builder::new()
            .name("planner".into())
            .spawn(move || {
                while let Ok(request) = request_rx.recv() {
                    if result_tx.send(request.run()).is_err() {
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

    /// Between two ticks: installs finished fields, and when the thread is idle hands it the
    /// controller's next request, if any. Never blocks.
    pub fn poll(&mut self, controller: &mut Controller, now_s: f64) {
        match self.results.try_recv() {
            Ok(planned) => {
                controller.install_fields(planned);
                self.busy = false;
            }
            Err(TryRecvError::Empty) => {}
            Err(TryRecvError::Disconnected) => self.busy = false,
        }
        if self.busy {
            return;
        }
        if let Some(request) = controller.planning_request(now_s) {
            match self.requests.try_send(request) {
                Ok(()) => self.busy = true,
                // the thread died or is somehow full: the loop goes on with the fields it has
                Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {}
            }
        }
    }

    pub fn is_busy(&self) -> bool {
        self.busy
    }
}
