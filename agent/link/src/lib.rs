//! How a program joins the clinic's Zenoh network, shared by the agent and the dashboard
//! without the agent's library (its simulator, recordings and Rerun):
//!
//! - [`args`]: the Zenoh command-line flags (SPEC §11) and the rule that plain TCP stays on
//!   loopback;
//! - [`tls`]: the pilot CA and host certificates (`wheelchair certs`), and the expiry of the
//!   certificates a Zenoh configuration uses.

pub mod args;
pub mod tls;
