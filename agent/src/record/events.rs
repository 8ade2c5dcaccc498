//! The controller's events in the recording's vocabulary (`wheelchair_schemas::EventKind`).
//! The core knows nothing about wire formats; this is the one place that translates.

use wheelchair_core::controller::ControllerEvent;
use wheelchair_core::safety::emergency::Intervention;
use wheelchair_schemas::{EventKind, InterventionKind};

/// The serde name of a core enum value (its `snake_case` name).
pub fn serde_name(value: &impl serde::Serialize) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(name)) => name,
        Ok(other) => other.to_string(),
        Err(e) => format!("<{e}>"),
    }
}

/// The recording's kind of an intervention.
pub fn intervention_kind(intervention: Intervention) -> InterventionKind {
    match intervention {
        Intervention::None => InterventionKind::None,
        Intervention::Slow => InterventionKind::Slow,
        Intervention::Stop => InterventionKind::Stop,
    }
}

/// A controller event as a recording event.
pub fn event_kind(event: &ControllerEvent) -> EventKind {
    match event {
        ControllerEvent::Intervention {
            intervention,
            reason,
            message,
        } => EventKind::Intervention {
            intervention: intervention_kind(*intervention),
            reason: reason.as_ref().map(serde_name),
            message: message.clone(),
        },
        ControllerEvent::Watchdog { watchdogs } => EventKind::Watchdog {
            joystick: serde_name(&watchdogs.joystick),
            laser: serde_name(&watchdogs.laser),
        },
        ControllerEvent::ModeChanged {
            from,
            to,
            goal,
            cause,
        } => EventKind::ModeChanged {
            from: from.clone(),
            to: to.clone(),
            goal: goal.clone(),
            cause: serde_name(cause),
        },
        ControllerEvent::GoalsChanged { op, id } => EventKind::GoalsChanged {
            op: op.clone(),
            id: id.clone(),
        },
        ControllerEvent::GoalReached { id } => EventKind::GoalReached { id: id.clone() },
        ControllerEvent::GoalIndeterminate { id } => {
            EventKind::GoalIndeterminate { id: id.clone() }
        }
        ControllerEvent::GoalReachable { id } => EventKind::GoalReachable { id: id.clone() },
        ControllerEvent::RequestRejected { request, error } => EventKind::RequestRejected {
            request: request.clone(),
            error: error.clone(),
        },
    }
}
