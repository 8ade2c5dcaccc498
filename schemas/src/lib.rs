//! Message and recording types shared by the agent, the dashboard and tools.
//!
//! This crate holds plain serde types only: no algorithms and no dependency on the control core,
//! so a tool can read a recording without linking the controller.

pub mod bus;
pub mod json_schema;
pub mod keys;
pub mod recording;
pub mod sessions;

pub use recording::{
    EventKind, EventRecord, InterventionCounts, InterventionKind, RecordLine, RunMetrics, Summary,
    SummaryRecord, TickRecord, UserAction,
};
