//! Online mapping (SPEC §15 revision 2, issue 14 items 1–2) on real maps of `shared/maps`: a
//! chair drives through the true world, a laser is cast exactly against it ([`world`]), and the
//! mapper builds the map from the scans alone.
//!
//! - With perfect odometry the built map agrees with the true one on ≥ 98 % of the cells the
//!   laser saw (cells a beam passed through or ended in, counted from the true beams).
//! - With `[chair] odometry_drift = { translation = 0.02, rotation = 0.01 }` over a drive of
//!   more than 100 m, the scan matcher keeps ≥ 95 % of the built map's wall cells within
//!   0.10 m of a true wall (a true solid cell beside a free one); the same drive mapped from
//!   odometry alone is measured beside it and must be far worse.

pub mod world;

use nalgebra::Point2;
use wheelchair_core::Pose;
use wheelchair_core::map::map_server::load_map;
use wheelchair_core::map::{OCCUPANCY_OCCUPIED, OccupancyGrid};
use wheelchair_core::mapping::{DriftRates, Mapper, MappingConfig, OdometryDrift};

use crate::shared_maps_dir;
use world::{Normals, Truth, WILLOW_WAYPOINTS, agreement, length_m};

fn truth(folder: &str, yaml: &str) -> Truth {
    let path = shared_maps_dir().join(folder).join(yaml);
    Truth::new(&load_map(&path).unwrap_or_else(|e| panic!("{e}")))
}

/// Drives `poses` with perfect odometry; returns the agreement on the seen cells.
fn map_with_perfect_odometry(truth: &Truth, poses: &[Pose], config: MappingConfig) -> (f64, usize) {
    let g = truth.geometry;
    let config = MappingConfig {
        resolution_m: g.resolution_m,
        ..config
    };
    let mut mapper = Mapper::new(config, Point2::new(g.origin.x, g.origin.y));
    let mut seen = vec![false; g.cell_count()];
    for pose in poses {
        let scan = truth.scan(pose, pose, Some(&mut seen));
        mapper.insert(&scan);
    }
    agreement(truth, &seen, &mapper.occupancy_grid())
}

/// The mapper's defaults without scan matching: odometry is perfect here.
fn perfect() -> MappingConfig {
    MappingConfig {
        match_scans: false,
        ..MappingConfig::default()
    }
}

#[test]
fn perfect_odometry_map_agrees_with_willow_garage_where_the_laser_saw() {
    let truth = truth("willow_garage", "willow-2010-02-18-0.10.yaml");
    // a scan every 0.1 m: 1 m/s at the laser's 10 Hz
    let poses = truth.drive(&WILLOW_WAYPOINTS, 0.4, 0.5, 0.1);
    let length = length_m(&poses);
    assert!(length > 80.0, "{length}");
    let (share, seen) = map_with_perfect_odometry(&truth, &poses, perfect());
    eprintln!(
        "willow_garage: {length:.0} m, {} scans, {seen} cells seen, agreement {:.2} %",
        poses.len(),
        100.0 * share
    );
    assert!(seen > 20_000, "{seen}");
    assert!(share >= 0.98, "agreement {share}");
}

/// The scan matcher on, though odometry is perfect: matching must not move the poses off the
/// truth by itself (as on a chair whose odometry is good, or before drift shows).
#[test]
fn perfect_odometry_map_with_the_matcher_on_still_agrees_with_willow_garage() {
    let truth = truth("willow_garage", "willow-2010-02-18-0.10.yaml");
    let poses = truth.drive(&WILLOW_WAYPOINTS, 0.4, 0.5, 0.1);
    let (share, seen) = map_with_perfect_odometry(&truth, &poses, MappingConfig::default());
    eprintln!(
        "willow_garage, matcher on: {} scans, {seen} cells seen, agreement {:.2} %",
        poses.len(),
        100.0 * share
    );
    assert!(seen > 20_000, "{seen}");
    assert!(share >= 0.98, "agreement {share}");
}

#[test]
fn perfect_odometry_map_agrees_with_aws_small_house_where_the_laser_saw() {
    let truth = truth("aws_small_house", "map.yaml");
    let waypoints = [
        (205, 221),
        (315, 205),
        (318, 177),
        (332, 255),
        (216, 315),
        (173, 247),
        (255, 285),
    ];
    let poses = truth.drive(&waypoints, 0.4, 0.5, 0.1);
    let length = length_m(&poses);
    assert!(length > 25.0, "{length}");
    let (share, seen) = map_with_perfect_odometry(&truth, &poses, perfect());
    eprintln!(
        "aws_small_house: {length:.0} m, {} scans, {seen} cells seen, agreement {:.2} %",
        poses.len(),
        100.0 * share
    );
    assert!(seen > 20_000, "{seen}");
    assert!(share >= 0.98, "agreement {share}");
}

/// For each occupied cell of the built map, the distance from its centre to the nearest true
/// wall cell (a solid cell beside a free one; distance to the cell's square), capped at
/// `cap_m`.
fn wall_distances(truth: &Truth, built: &OccupancyGrid, cap_m: f64) -> Vec<f64> {
    let g = &truth.geometry;
    let r = g.resolution_m;
    let reach = (cap_m / r).ceil() as i64 + 1;
    let bg = &built.geometry;
    let mut out = Vec::new();
    for (i, &v) in built.data.iter().enumerate() {
        if v != OCCUPANCY_OCCUPIED {
            continue;
        }
        let (bx, by) = bg.cell(i);
        let c = bg.cell_center(bx, by);
        let (gx, gy) = ((c.x - g.origin.x) / r, (c.y - g.origin.y) / r);
        let (cx, cy) = (gx.floor() as i64, gy.floor() as i64);
        let mut best = cap_m;
        for dy in -reach..=reach {
            for dx in -reach..=reach {
                let (x, y) = (cx + dx, cy + dy);
                if !truth.is_wall(x, y) {
                    continue;
                }
                // distance from the point to the square [x, x+1] × [y, y+1] (cells)
                let ex = (x as f64 - gx).max(0.0).max(gx - (x + 1) as f64);
                let ey = (y as f64 - gy).max(0.0).max(gy - (y + 1) as f64);
                best = best.min(ex.hypot(ey) * r);
            }
        }
        out.push(best);
    }
    out
}

/// The drift test's drive: willow_garage's loop out and back (≈ 180 m), a scan every 0.1 m,
/// odometry drifting at the rates; the map built with `config`. Returns the share of
/// built wall cells within 0.10 m of a true wall, the median distance (capped at 2 m), and the
/// largest pose error of the mapper's corrected pose.
fn drift_run(config: MappingConfig, seed: u64) -> (f64, f64, f64, f64) {
    let truth = truth("willow_garage", "willow-2010-02-18-0.10.yaml");
    let mut way: Vec<(usize, usize)> = WILLOW_WAYPOINTS.to_vec();
    way.extend(WILLOW_WAYPOINTS.iter().rev().skip(1));
    let poses = truth.drive(&way, 0.4, 0.5, 0.1);
    let length = length_m(&poses);
    assert!(length >= 100.0, "{length}");
    let rates = DriftRates {
        translation: 0.02,
        rotation: 0.01,
    };
    let mut odometry = OdometryDrift::new(rates, poses[0]);
    let mut normals = Normals::new(seed);
    let mut mapper = Mapper::new(config, Point2::new(0.0, 0.0));
    let (mut worst, mut odometry_worst) = (0.0f64, 0.0f64);
    for pose in &poses {
        let odom = odometry.advance(*pose, normals.three());
        let scan = truth.scan(pose, &odom, None);
        let inserted = mapper.insert(&scan);
        worst = worst.max(inserted.pose.distance_to(pose));
        odometry_worst = odometry_worst.max(odom.distance_to(pose));
    }
    let d = wall_distances(&truth, &mapper.occupancy_grid(), 2.0);
    let within = d.iter().filter(|&&x| x <= 0.10).count() as f64 / d.len().max(1) as f64;
    let mut sorted = d.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN);
    eprintln!(
        "drift (seed {seed}, matcher {}): {length:.0} m, {} scans, {} wall cells, {:.1} % within \
         0.10 m, median {median:.3} m (capped at 2 m), worst pose error {worst:.2} m \
         (odometry {odometry_worst:.2} m)",
        config.match_scans,
        poses.len(),
        d.len(),
        100.0 * within
    );
    (within, median, worst, odometry_worst)
}

#[test]
fn with_odometry_drift_the_matched_map_keeps_its_walls_within_10_cm() {
    for seed in [1, 2] {
        let (within, _, worst, odometry_worst) = drift_run(MappingConfig::default(), seed);
        assert!(within >= 0.95, "seed {seed}: {within}");
        assert!(worst < 0.3, "seed {seed}: pose error {worst}");
        assert!(
            odometry_worst > 0.5,
            "seed {seed}: the drift drifted ({odometry_worst})"
        );
        let (unmatched, median, _, _) = drift_run(perfect(), seed);
        assert!(
            unmatched < within - 0.2,
            "seed {seed}: odometry alone {unmatched} vs matched {within} (median {median})"
        );
    }
}
