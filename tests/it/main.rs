//! Integration tests, one binary with a module per concern (STYLE 14): closed-loop scenarios
//! through the simulator with the real controller, asserting the SPEC's numbers; the agent over
//! Zenoh and as a ROS 2 node.

mod assistance;
mod autonomy;
mod emergency;
mod failsafe;
mod mapping;
mod modes;
mod planned_path;
mod prediction;
mod ros2;
mod search;
mod users;
mod wst;
mod zenoh;
