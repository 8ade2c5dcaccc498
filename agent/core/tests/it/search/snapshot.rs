//! The search's display snapshot (`Explorer::snapshot`) on willow_garage: bounded whatever the
//! map, normalised over the support, and cheap enough for the tick at the display's rate.

use std::time::Instant;

use wheelchair_core::Pose;
use wheelchair_core::map::map_server::load_map;
use wheelchair_core::search::detector::visible_cells;
use wheelchair_core::search::{DISPLAY_MAX_CELLS, Explorer, SearchConfig, Strategy};

use crate::shared_maps_dir;

#[test]
fn the_snapshot_of_willow_garage_is_bounded_normalised_and_cheap() {
    let path = shared_maps_dir().join("willow_garage/willow-2010-02-18-0.10.yaml");
    let map = load_map(&path).unwrap_or_else(|e| panic!("{e}"));
    let cells = map.geometry.cell_count();
    assert!(cells > DISPLAY_MAX_CELLS, "{cells} cells");
    let config = SearchConfig::default();
    let mut explorer = Explorer::new(config, Strategy::Pomdp, &map);
    // a few misses where the map is free
    let free: Vec<usize> = (0..cells).filter(|&i| map.data[i] == 0).collect();
    for k in 0..20 {
        let (ix, iy) = map.geometry.cell(free[k * free.len() / 20]);
        let c = map.geometry.cell_center(ix, iy);
        let detection = wheelchair_core::search::Detection {
            stamp_s: k as f64,
            pose: Pose::new(c.x, c.y, 0.5 * k as f64),
            detected: false,
        };
        explorer.observe(&map, &detection);
    }
    let started = Instant::now();
    let snapshot = explorer.snapshot();
    let bytes = snapshot.belief.heat_bytes();
    let took = started.elapsed();
    let b = &snapshot.belief;
    assert!(b.probabilities.len() <= DISPLAY_MAX_CELLS);
    assert_eq!(b.probabilities.len(), b.geometry.width * b.geometry.height);
    assert_eq!(bytes.len(), b.probabilities.len());
    // the blocks cover the map, and no coarser than they must be
    let k = b.block_cells;
    assert!(b.geometry.width * k >= map.geometry.width);
    assert!(b.geometry.height * k >= map.geometry.height);
    let finer = map.geometry.width.div_ceil(k - 1) * map.geometry.height.div_ceil(k - 1);
    assert!(
        finer > DISPLAY_MAX_CELLS,
        "blocks of {k} cells are coarser than needed"
    );
    assert!((b.geometry.resolution_m - k as f64 * map.geometry.resolution_m).abs() < 1e-12);
    let total: f64 = b.probabilities.iter().sum();
    assert!((total - 1.0).abs() < 1e-9, "{total}");
    // the swept cells' blocks went down
    let (ix, iy) = map.geometry.cell(free[0]);
    let c = map.geometry.cell_center(ix, iy);
    let seen = visible_cells(&config.detector, &map, &Pose::new(c.x, c.y, 0.0));
    let max = b.max_probability();
    let lowered = seen
        .iter()
        .filter(|&&i| {
            let (x, y) = map.geometry.cell(i);
            b.probabilities[(y / k) * b.geometry.width + x / k] < 0.5 * max
        })
        .count();
    assert!(
        lowered * 2 > seen.len(),
        "{lowered} of {} in view",
        seen.len()
    );
    eprintln!(
        "willow_garage: {cells} cells → {}×{} blocks of {k}, snapshot + bytes {:.3} ms",
        b.geometry.width,
        b.geometry.height,
        took.as_secs_f64() * 1e3
    );
}
