//! The `wheelchair` binary's library: configuration files, scenarios, the simulator and
//! recordings, around the pure core in `wheelchair-core`.
//!
//! - [`config_file`]: `config/agent.toml` (and a scenario's `[config]` overrides) → `Config`;
//! - [`scenario`]: scenario files (SPEC §16) → a validated `Scenario`;
//! - [`sim`]: the deterministic simulator that drives `Controller::step`;
//! - [`record`]: where the recording lines go (JSONL, memory), and the metrics of a recording;
//! - [`wst`]: the Wheelchair Skills Test battery and its report;
//! - [`runtime`]: `wheelchair agent`, the fixed-rate loop on the simulator or external inputs;
//! - [`bus`]: its Zenoh side: key space, telemetry, control requests (the flags and the
//!   certificates are `wheelchair-link`'s);
//! - [`ros2`]: its ROS 2 side (rmw_zenoh on the same session), and the simulator as a ROS 2
//!   base.

pub mod bus;
pub mod config_file;
pub mod record;
pub mod ros2;
pub mod runtime;
pub mod scenario;
pub mod search_report;
pub mod sessions;
pub mod sim;
pub mod wst;
