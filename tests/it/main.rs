//! Integration tests, one binary with a module per concern (STYLE 14): closed-loop scenarios
//! through the simulator with the real controller, asserting the SPEC's numbers.

mod assistance;
mod autonomy;
mod emergency;
mod failsafe;
mod modes;
mod prediction;
mod users;
mod wst;
mod zenoh;
