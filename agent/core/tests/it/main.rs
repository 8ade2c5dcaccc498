//! Integration tests of the pure core: one binary, one module per concern.

use std::path::PathBuf;

mod emergency;
mod mapping;
mod maps;
mod planner;
mod search;

/// The real maps of `shared/maps` (see its SOURCES.md), which sits beside the repository:
/// `<repo>/agent/core/../../../shared/maps`. `WHEELCHAIR_SHARED_MAPS` overrides the location
/// (e.g. for a worktree that is not next to `shared/`). Panics, rather than skipping, when the
/// folder is missing.
pub fn shared_maps_dir() -> PathBuf {
    let dir = std::env::var_os("WHEELCHAIR_SHARED_MAPS").map_or_else(
        || PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/maps")),
        PathBuf::from,
    );
    assert!(
        dir.is_dir(),
        "real maps not found at {} (expected shared/ beside the repository; \
         set WHEELCHAIR_SHARED_MAPS to override)",
        dir.display()
    );
    dir
}
