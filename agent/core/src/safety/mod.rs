//! Safety: the emergency layer (SPEC §9) and the fail-safes (SPEC §10).
//!
//! Every rule proposes a limit on the command; the most restrictive wins, and the decision is
//! published as data with a typed reason.

pub mod collision;
pub mod emergency;
pub mod episodes;
pub mod failsafe;

use emergency::{Intervention, InterventionReason};

/// The safety decision of a tick: the strongest intervention of the fail-safe limit, the
/// emergency layer and the final sanitising wins; on a tie, the stage nearest the motors
/// names it. A limit that did not intervene has no reason.
pub fn strongest(
    failsafe: (Intervention, Option<InterventionReason>),
    emergency: (Intervention, Option<InterventionReason>),
    was_sanitized: bool,
) -> (Intervention, Option<InterventionReason>) {
    let mut safety = (
        failsafe.0,
        failsafe.1.filter(|_| failsafe.0 != Intervention::None),
    );
    if emergency.0 >= safety.0 && emergency.0 != Intervention::None {
        safety = emergency;
    }
    if was_sanitized && safety.0 == Intervention::None {
        safety = (Intervention::Slow, Some(InterventionReason::InvalidCommand));
    }
    safety
}
