//! ROS 2 without ROS: what the agent needs to appear on a ROS 2 graph as a node of
//! rmw_zenoh, ROS 2's Zenoh middleware, with no ROS installed and no bridge process.
//!
//! - [`cdr`]: a bounds-checked CDR codec (the serialisation of ROS 2 messages);
//! - [`msg`]: the messages the wheelchair exchanges (`Twist`, `TwistStamped`, `LaserScan`,
//!   `Odometry`, `Joy`, `TFMessage`, `OccupancyGrid`), each with `decode(&[u8]) ->
//!   Result<Msg, CdrError>` and `encode()`, and their RIHS01 type hashes;
//! - [`rmw_zenoh`]: rmw_zenoh's wire format — data keys, liveliness tokens, QoS strings, the
//!   attachment — in one module, because upstream may still change it;
//! - [`names`]: ROS names (namespaces, node names, topic resolution);
//! - [`tf`]: the newest transform per frame and lookups along the tree, seen from above.
//!
//! Nothing here opens a socket: the agent's `ros2` module puts these bytes on Zenoh. The crate
//! depends only on `thiserror` and an XXH3 hash, so the decoders can be fuzzed on their own.

pub mod cdr;
pub mod msg;
pub mod names;
pub mod rmw_zenoh;
pub mod tf;
