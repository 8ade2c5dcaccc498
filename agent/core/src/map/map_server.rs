//! Loader for ROS map_server maps (YAML + PGM/PNG). (being written)

use std::path::{Path, PathBuf};

use thiserror::Error;

use super::OccupancyGrid;

/// A map file that could not be loaded; always names the file.
#[derive(Debug, Error)]
pub enum MapError {
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

/// Loads a map_server YAML file and the image it names.
pub fn load_map(yaml_path: &Path) -> Result<OccupancyGrid, MapError> {
    Err(MapError::Invalid {
        path: yaml_path.to_path_buf(),
        message: "map loading is being written".into(),
    })
}
