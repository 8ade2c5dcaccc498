//! The agent as a ROS 2 node (SPEC §11, revision 2), speaking rmw_zenoh's own wire format on
//! the agent's Zenoh session: no ROS install, no DDS, no bridge process. The format and the
//! messages are the `wheelchair-ros2` crate; this module puts them on Zenoh.
//!
//! - [`config`]: `[ros2]` of `config/agent.toml` (domain, namespace, topics, frames, the
//!   joystick's axes);
//! - [`convert`]: ROS messages ⇄ the agent's inputs and outputs (pure);
//! - [`node`]: a ROS 2 node on a Zenoh session — tokens, publishers with rmw_zenoh's
//!   attachment, subscriptions, transient-local topics;
//! - [`graph`]: the other nodes of the domain, and warnings about mismatched types;
//! - [`agent`]: the agent's node — `/scan`, `/odom`, `/joy`, `/tf`, `/tf_static`, `/map` in,
//!   `/cmd_vel` out;
//! - [`sim_robot`]: `wheelchair sim-robot --ros2`, the simulator as a ROS 2 base.

pub mod agent;
pub mod config;
pub mod convert;
pub mod graph;
pub mod node;
pub mod sim_robot;
