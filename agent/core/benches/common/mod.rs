//! What the map benchmarks share: where `../shared/maps` is.

use std::path::{Path, PathBuf};

/// `WHEELCHAIR_SHARED_MAPS` (as in the integration tests), else `shared/maps` beside the
/// repository or beside its parent folder (a worktree under `/work`).
pub fn maps_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("WHEELCHAIR_SHARED_MAPS") {
        return PathBuf::from(dir);
    }
    let base = Path::new(env!("CARGO_MANIFEST_DIR"));
    ["../../../shared/maps", "../../../../shared/maps"]
        .iter()
        .map(|rel| base.join(rel))
        .find(|p| p.is_dir())
        .unwrap_or_else(|| base.join("../../../shared/maps"))
}
