//! The clinician dashboard (SPEC §12): an axum server that joins the Zenoh network, finds the
//! chairs by their liveliness tokens, forwards their telemetry to browsers over WebSocket and
//! turns a clinician's actions into the agent's `ctl/*` requests.
//!
//! [`config`] reads `config/dashboard.toml` (users, roles, password hashes, origins);
//! [`bus`] is the Zenoh side; [`web`] the HTTP side (page, sign-in, CSRF and origin checks,
//! the API, the WebSocket); [`audit`] the durable audit log; [`limits`] the sign-in limits;
//! [`sessions`] the live sign-in sessions (idle expiry, closing their WebSockets); [`drives`]
//! the sessions of driving recorded on the chairs (list, replay, export); [`tls`] HTTPS. The
//! page itself is plain HTML, CSS and JS under `dashboard/web/`, compiled into the binary.

pub mod audit;
pub mod bus;
pub mod config;
pub mod drives;
pub mod limits;
pub mod sessions;
pub mod tls;
pub mod web;
