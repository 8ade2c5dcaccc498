//! The agent over Zenoh (SPEC §11; its command-line flags are `wheelchair_link::args`): the
//! agent-only configuration sections ([`config`]), what is published ([`telemetry`]), the control
//! requests ([`requests`]) and the Zenoh declarations themselves ([`node`]). Everything but
//! `node` is pure and tested without a network.

pub mod config;
pub mod node;
pub mod requests;
pub mod telemetry;
