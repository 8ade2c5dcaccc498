//! Safety: the emergency layer (SPEC §9) and the fail-safes (SPEC §10).
//!
//! Every rule proposes a limit on the command; the most restrictive wins, and the decision is
//! published as data with a typed reason.

pub mod collision;
pub mod emergency;
pub mod failsafe;
