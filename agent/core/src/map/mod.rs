//! Occupancy maps: the ROS map_server format ([`map_server`]) and worlds built from shapes
//! ([`world`]), both producing an [`OccupancyGrid`].

pub mod grid;
pub mod image;
pub mod map_server;
pub mod world;

pub use grid::{
    GridGeometry, OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OCCUPANCY_UNKNOWN, OccupancyGrid,
};
