//! The dashboard's integration tests, one module per concern, in one test binary (each
//! integration test file would be a binary of its own, linking the whole dependency tree again).
//! `load` and `soak` are measurements run on demand (`--ignored`); see their modules.

mod api;
mod audit_crash;
mod load;
mod soak;
