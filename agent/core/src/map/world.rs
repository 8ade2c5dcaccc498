//! Worlds built from shapes (SPEC §16), rasterised to an occupancy grid. (being written)

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::OccupancyGrid;

/// `[world]` of a scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSpec {
    /// the world spans [0, w] × [0, h]; its border is a wall
    pub size_m: [f64; 2],
    #[serde(default = "default_resolution_m")]
    pub resolution_m: f64,
    /// wall segments, `wall_thickness_m` thick
    #[serde(default)]
    pub walls: Vec<[[f64; 2]; 2]>,
    #[serde(default)]
    pub boxes: Vec<BoxSpec>,
    /// filled polygons (any simple polygon), vertices in order
    #[serde(default)]
    pub polygons: Vec<Vec<[f64; 2]>>,
    #[serde(default = "default_wall_thickness_m")]
    pub wall_thickness_m: f64,
}

/// A filled rectangle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    pub center: [f64; 2],
    pub size: [f64; 2],
    #[serde(default)]
    pub yaw: f64,
}

fn default_resolution_m() -> f64 {
    0.05
}

fn default_wall_thickness_m() -> f64 {
    0.1
}

#[derive(Debug, Error, PartialEq)]
pub enum WorldError {
    #[error("`world.{key}`: {message}")]
    Invalid { key: String, message: String },
}

/// Rasterises a world description into an occupancy grid (occupied = 100, free = 0).
pub fn rasterize(spec: &WorldSpec) -> Result<OccupancyGrid, WorldError> {
    Err(WorldError::Invalid {
        key: "size_m".into(),
        message: format!("rasterising {spec:?} is being written"),
    })
}
