//! The emergency layer (SPEC §9, thesis §6.4.8 and §7.1). (algorithm being written)

use serde::{Deserialize, Serialize};

use crate::geometry::{Pose, Twist};

/// How strongly the emergency layer changed the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Intervention {
    /// the command passed unchanged
    #[default]
    None,
    /// the command was scaled down so the chair can stop before the obstacle
    Slow,
    /// the command was replaced by zero (full brake)
    Stop,
}

/// Why the layer intervened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InterventionReason {
    /// an obstacle on the commanded arc, far enough to stop gently
    ObstacleAhead,
    /// an obstacle on the commanded arc inside the braking distance
    CannotStopInTime,
    /// the footprint already touches an obstacle; only moves away from it are allowed
    InContact,
}

/// What the emergency layer decided on one tick, with what it simulated (SPEC §9 step 4).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EmergencyDecision {
    /// the command that leaves the layer
    pub command: Twist,
    pub intervention: Intervention,
    pub reason: Option<InterventionReason>,
    /// the forward-simulated poses of the incoming command (decimated for display)
    pub simulated: Vec<Pose>,
    /// the last pose before the first collision
    pub safe_pose: Option<Pose>,
    /// the first pose in collision
    pub collision_pose: Option<Pose>,
    /// where the incoming command would take the chair in 1 s
    pub pose_after_1s: Option<Pose>,
}
