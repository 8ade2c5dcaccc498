//! Recorded sessions on the chair (issue 13): every stretch of driving is kept in a session
//! store on board, with its JSONL recording (SPEC §17), its Rerun `.rrd` (with the `rerun`
//! feature) and its metadata, within a disk budget; the Zenoh side lists the sessions and serves
//! their files in chunks (`crate::bus::node`).
//!
//! - [`store`]: the folder, one sub-folder per session, the metadata, recovery after a crash,
//!   the budget, the chunks.
//! - [`writer`]: the thread that writes the current session, fed by the control loop with
//!   `try_send`, flushing at least every [`writer::FLUSH_PERIOD`]; `ctl/session` requests.
//! - [`summary`]: a session's duration, distance, time per mode, interventions by reason,
//!   collisions, hard stops and the SPEC §14 metrics, from its JSONL.
//!
//! Drivers are pseudonyms, never names ([`wheelchair_schemas::sessions::PSEUDONYM_RULE`]): a
//! start request with anything else is refused, and the refused value is never written down
//! (not in the reply, not in the events, not in the audit line).

pub mod store;
pub mod summary;
pub mod writer;

#[cfg(test)]
mod tests;
