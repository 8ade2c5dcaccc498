//! The controller's events and ticks in the recording's vocabulary (`wheelchair_schemas`).
//! The core knows nothing about wire formats; this is the one place that translates.

use wheelchair_core::controller::{ControllerEvent, Outputs};
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::safety::emergency::Intervention;
use wheelchair_schemas::{EventKind, InterventionKind, TickRecord};

/// `[x, y, θ]`.
pub fn pose_array(pose: &Pose) -> [f64; 3] {
    [pose.x, pose.y, pose.theta]
}

/// The tick line of what the controller saw (`pose`, `velocity` at `t`) and decided (`out`).
/// What only a simulator knows is left as on a real chair: no contact seen, clearance not
/// measured (NaN), attention unknown; the simulator fills them in.
pub fn tick_record(t: f64, pose: &Pose, velocity: Twist, out: &Outputs) -> TickRecord {
    TickRecord {
        t,
        tick: out.tick,
        mode: out.mode.name().into(),
        pose: pose_array(pose),
        velocity: velocity.as_array(),
        joystick: out.joystick.as_array(),
        cmd_user: out.cmd_user.as_array(),
        cmd_assisted: out.cmd_assisted.as_array(),
        cmd_safe: out.cmd_safe.as_array(),
        belief: out
            .belief
            .iter()
            .map(|g| (g.id.clone(), g.probability))
            .collect(),
        intervention: intervention_kind(out.intervention),
        reason: out.reason.as_ref().map(serde_name),
        collision: false,
        clearance_m: f64::NAN,
        safe_pose: out.emergency.safe_pose.as_ref().map(pose_array),
        collision_pose: out.emergency.collision_pose.as_ref().map(pose_array),
        attending: None,
        authority: out.assisted.map(|a| a.authority),
        unsteadiness: out.assisted.map(|a| a.unsteadiness),
        escaping: out.assisted.is_some_and(|a| a.escaping),
        user_action: None,
        user_goal: None,
    }
}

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
        ControllerEvent::InterventionEnded {
            intervention,
            reason,
            duration_s,
            message,
        } => EventKind::InterventionEnded {
            intervention: intervention_kind(*intervention),
            reason: reason.as_ref().map(serde_name),
            duration_s: *duration_s,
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
        ControllerEvent::ObjectFound {
            pose,
            object,
            belief,
            stamp_s,
        } => EventKind::ObjectFound {
            pose: [pose.x, pose.y, pose.theta],
            object: *object,
            belief: *belief,
            stamp_s: *stamp_s,
        },
        ControllerEvent::SearchPose {
            pose,
            reward,
            value,
        } => EventKind::SearchPose {
            pose: [pose.x, pose.y, pose.theta],
            reward: *reward,
            value: *value,
        },
        ControllerEvent::SearchPoseGivenUp { pose, why } => EventKind::SearchPoseGivenUp {
            pose: [pose.x, pose.y, pose.theta],
            why: why.clone(),
        },
        ControllerEvent::SearchExhausted => EventKind::SearchExhausted {},
    }
}
