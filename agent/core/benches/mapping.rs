//! The online mapper's time per scan (issue 14 item 2) on willow_garage: the drive of the
//! mapping tests (`tests/it/mapping/world.rs`: the corridors' loop, a 720-beam 8 m scan every
//! 0.1 m, odometry drifting at `translation = 0.02, rotation = 0.01`), mapped at 5 cm with
//! the default matcher window (±0.2 m, ±0.1 rad). Each scan is timed twice: the whole
//! [`Mapper::insert`] (likelihood grid, correlative match, insertion), and the matcher alone
//! on the same likelihood grid.
//!
//! `cargo bench -p wheelchair-core --bench mapping`. The last line is the summary:
//!
//! `BENCH mapping_willow insert_p50_ms=… insert_p99_ms=… insert_max_ms=… match_p50_ms=… scans=…`

use std::time::Instant;

use nalgebra::Point2;

mod common;
#[path = "../tests/it/mapping/world.rs"]
mod world;

use wheelchair_core::map::map_server::load_map;
use wheelchair_core::mapping::{
    DriftRates, LikelihoodGrid, Mapper, MappingConfig, OdometryDrift, match_scan,
};

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let yaml = common::maps_dir().join("willow_garage/willow-2010-02-18-0.10.yaml");
    let truth = world::Truth::new(&load_map(&yaml).unwrap_or_else(|e| panic!("{e}")));
    let poses = truth.drive(&world::WILLOW_WAYPOINTS, 0.4, 0.5, 0.1);
    let config = MappingConfig::default();
    let mut mapper = Mapper::new(config, Point2::new(0.0, 0.0));
    let mut odometry = OdometryDrift::new(
        DriftRates {
            translation: 0.02,
            rotation: 0.01,
        },
        poses[0],
    );
    let mut normals = world::Normals::new(7);
    let (mut insert_ms, mut match_ms) = (Vec::new(), Vec::new());
    for pose in &poses {
        let odom = odometry.advance(*pose, normals.three());
        let scan = truth.scan(pose, &odom, None);
        // the matcher alone, on the grid the insertion will match against
        let guess = mapper.corrected(&odom);
        let points: Vec<Point2<f64>> = scan
            .ranges
            .iter()
            .enumerate()
            .filter(|&(_, &r)| scan.is_hit(r))
            .map(|(i, &r)| {
                let (s, c) = scan.beam_angle(i).sin_cos();
                Point2::new(r * c, r * s)
            })
            .collect();
        let half = scan.range_max_m + config.search_xy_m + config.resolution_m;
        let t0 = Instant::now();
        let likelihood = LikelihoodGrid::around(
            mapper.grid(),
            guess.position(),
            half,
            config.likelihood_sigma_m,
        );
        let m = match_scan(&points, &guess, &likelihood, &config);
        let matched = t0.elapsed();
        std::hint::black_box(m);
        let t1 = Instant::now();
        let inserted = mapper.insert(&scan);
        let whole = t1.elapsed();
        std::hint::black_box(inserted);
        if mapper.grid().scans_inserted() > config.warmup_scans + 1 {
            insert_ms.push(whole.as_secs_f64() * 1e3);
            match_ms.push(matched.as_secs_f64() * 1e3);
        }
    }
    insert_ms.sort_by(f64::total_cmp);
    match_ms.sort_by(f64::total_cmp);
    let g = mapper.grid().geometry();
    eprintln!(
        "willow_garage drive {:.0} m, {} scans of 720 beams, map {}×{} at {} m",
        world::length_m(&poses),
        poses.len(),
        g.width,
        g.height,
        g.resolution_m
    );
    println!(
        "BENCH mapping_willow insert_p50_ms={:.2} insert_p99_ms={:.2} insert_max_ms={:.2} \
         match_p50_ms={:.2} match_p99_ms={:.2} scans={}",
        percentile(&insert_ms, 0.5),
        percentile(&insert_ms, 0.99),
        insert_ms.last().copied().unwrap_or(f64::NAN),
        percentile(&match_ms, 0.5),
        percentile(&match_ms, 0.99),
        insert_ms.len()
    );
}
