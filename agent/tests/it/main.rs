//! The `wheelchair` binary run as its users run it, one module per concern, in one test binary
//! (each integration test file would be a binary of its own, linking the whole dependency tree
//! again).

mod cli;
mod common;
mod restart;
mod ros2;
mod sessions_crash;
