//! The agent over real Zenoh on loopback (SPEC §10, §11; issue 4): telemetry on every key,
//! control requests accepted and refused, the planned path, recorded sessions, the clinic router's access control and
//! authentication, losing the router mid-run, and a Python client from PyPI.
//!
//! Every test picks free loopback ports, bounds every await with [`within`], and never sleeps
//! to synchronise: it waits for the message, reply or tick it needs, or fails at a timeout.

mod acl;
pub(crate) mod harness;
mod interop;
mod live_map;
mod path;
mod requests;
mod router_loss;
mod search;
mod sessions;
mod telemetry;
mod tls;
