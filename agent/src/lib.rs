//! The `wheelchair` binary's library: configuration files, scenarios, the simulator and
//! recordings, around the pure core in `wheelchair-core`.
