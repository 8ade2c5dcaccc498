//! `search` (issue 14 item 5): in explore mode the agent publishes what the object search is
//! doing — its belief as a heat map on a bounded block grid, the next pose, the poses given up
//! and the find — at most once a second. Over Zenoh on loopback with the simulator; and the cost
//! of one message on willow_garage, the largest map of `shared/maps`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use wheelchair_agent::bus::telemetry;
use wheelchair_core::Pose;
use wheelchair_core::map::map_server::load_map;
use wheelchair_core::search::{DISPLAY_MAX_CELLS, Detection, Explorer, SearchConfig, Strategy};
use wheelchair_schemas::bus::{MapMsg, SearchMsg, SearchStateMsg};
use wheelchair_tests::repo_root;

use super::harness::*;

/// The heat map of `msg`, checked against its geometry: one byte per block.
fn heat_of(msg: &SearchMsg) -> Vec<u8> {
    let bytes = BASE64.decode(&msg.heat_base64).expect("heat is base64");
    let g = &msg.geometry;
    assert_eq!(
        bytes.len(),
        g.width as usize * g.height as usize,
        "{}×{} blocks",
        g.width,
        g.height
    );
    assert!(bytes.len() <= DISPLAY_MAX_CELLS);
    bytes
}

/// Explore mode on the simulator: `search` arrives at most once a second, its heat map decodes
/// to its block grid laid on the map's, its likeliest block is 254 and walls are 255; the next
/// pose is on a free cell of the map; the belief changes as the detector sweeps.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn search_messages_carry_a_heat_map_of_the_map_and_the_next_pose() {
    let port = free_port();
    let router = plain_router(port).await;
    let watcher = client(port, None).await;
    let subscriber = within(
        5.0,
        "subscribe",
        watcher.declare_subscriber("wheelchair/chair-s/search"),
    )
    .await
    .expect("subscriber");
    let agent = sim_agent(
        "explore_1_find_in_rooms.toml",
        "chair-s",
        client_config(port, None),
    )
    .await;
    wait_alive(&watcher, "chair-s").await;
    let maps = query_all(&watcher, "wheelchair/chair-s/map", 5.0).await;
    let map: MapMsg = serde_json::from_slice(maps.first().expect("a map reply")).expect("map");
    let cells = BASE64.decode(&map.cells_base64).expect("map cells");

    let mut seen: Vec<SearchMsg> = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(20);
    while seen.len() < 5 || seen.iter().all(|m| m.next_pose.is_none()) {
        let left = deadline
            .saturating_duration_since(Instant::now())
            .as_secs_f64()
            .max(1e-3);
        let sample = within(
            left,
            &format!(
                "5 search messages, one with a next pose; {} so far",
                seen.len()
            ),
            subscriber.recv_async(),
        )
        .await
        .expect("sample");
        let bytes = sample.payload().to_bytes();
        let msg: SearchMsg = serde_json::from_slice(&bytes).unwrap_or_else(|e| {
            panic!(
                "search: not a SearchMsg ({e}): {}",
                String::from_utf8_lossy(&bytes)
            )
        });
        seen.push(msg);
    }

    let g = &map.geometry;
    for msg in &seen {
        assert_eq!(msg.state, SearchStateMsg::Searching, "{}", msg.t);
        assert_eq!(msg.strategy, "pomdp");
        assert!(!msg.found && msg.estimate.is_none());
        // the block grid lies on the map's: same origin, whole blocks covering it
        let b = &msg.geometry;
        let k = msg.block_cells;
        assert!(k >= 1);
        assert_eq!(b.origin, g.origin);
        assert!((b.resolution_m - f64::from(k) * g.resolution_m).abs() < 1e-12);
        assert_eq!(b.width, g.width.div_ceil(k));
        assert_eq!(b.height, g.height.div_ceil(k));
        let heat = heat_of(msg);
        assert!(heat.contains(&254), "the likeliest block is 254");
        assert!(msg.p_max > 0.0 && msg.p_max <= 1.0);
        // an occupied cell's block is outside the support when blocks are cells
        if k == 1 {
            for (i, &c) in cells.iter().enumerate() {
                if (100..=254).contains(&c) {
                    assert_eq!(heat[i], 255, "wall cell {i}");
                }
            }
        }
        if let Some([x, y, _]) = msg.next_pose {
            let ix = ((x - g.origin[0]) / g.resolution_m).floor();
            let iy = ((y - g.origin[1]) / g.resolution_m).floor();
            assert!(
                ix >= 0.0 && iy >= 0.0 && ix < f64::from(g.width) && iy < f64::from(g.height),
                "next pose {x}, {y} outside the map"
            );
            let cell = cells[iy as usize * g.width as usize + ix as usize];
            assert_eq!(cell, 0, "the next pose {x}, {y} is on a free cell");
        }
    }
    for pair in seen.windows(2) {
        assert!(
            pair[1].t - pair[0].t >= 1.0 - 1e-6,
            "two search messages {} s apart",
            pair[1].t - pair[0].t
        );
    }
    let (first, last) = (heat_of(&seen[0]), heat_of(&seen[seen.len() - 1]));
    assert_ne!(first, last, "the belief changed as the detector swept");

    stop_agent(agent).await;
    within(5.0, "close", watcher.close()).await.expect("close");
    within(5.0, "close", router.close()).await.expect("close");
}

fn willow_yaml() -> PathBuf {
    let dir = std::env::var_os("WHEELCHAIR_SHARED_MAPS")
        .map_or_else(|| repo_root().join("../shared/maps"), PathBuf::from);
    dir.join("willow_garage/willow-2010-02-18-0.10.yaml")
}

/// What one `search` message costs the control thread on willow_garage (344 k cells): the
/// snapshot, the bytes, base64 and JSON, timed over 20 messages; its size is bounded.
#[test]
fn a_search_message_of_willow_garage_is_bounded_and_cheap() {
    let map = load_map(&willow_yaml()).unwrap_or_else(|e| panic!("{e}"));
    let mut explorer = Explorer::new(SearchConfig::default(), Strategy::Pomdp, &map);
    let free: Vec<usize> = (0..map.geometry.cell_count())
        .filter(|&i| map.data[i] == 0)
        .collect();
    let mut times = Vec::new();
    let mut size = 0;
    for k in 0..20 {
        let (ix, iy) = map.geometry.cell(free[k * free.len() / 20]);
        let c = map.geometry.cell_center(ix, iy);
        explorer.observe(
            &map,
            &Detection {
                stamp_s: k as f64,
                pose: Pose::new(c.x, c.y, 0.3 * k as f64),
                detected: false,
            },
        );
        let started = Instant::now();
        let msg = telemetry::search(k as f64, k as u64, &explorer.snapshot());
        let bytes = serde_json::to_vec(&msg).expect("json");
        times.push(started.elapsed().as_secs_f64() * 1e3);
        size = bytes.len();
        heat_of(&msg);
    }
    times.sort_by(f64::total_cmp);
    let (median, max) = (times[times.len() / 2], times[times.len() - 1]);
    eprintln!("willow_garage search message: {size} bytes, median {median:.2} ms, max {max:.2} ms");
    assert!(size < 4 * DISPLAY_MAX_CELLS / 3 + 4096, "{size} bytes");
    // a debug build; generous against a loaded machine, the figure is printed
    assert!(median < 50.0, "median {median} ms");
}
