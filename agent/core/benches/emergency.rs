//! Emergency check cost (issue target: ≤ 100 µs with a 4 s horizon, 3 cm pose spacing and
//! 720 laser points).
//!
//! The worst case is a check that finds nothing: every pose of the horizon is tested. The chair
//! drives at 1 m/s down a 1.8 m corridor 12 m long, so the 4 s horizon (4 m, 134 poses) stays
//! clear, with 720 laser returns on the corridor walls around it.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Point2;
use std::hint::black_box;
use wheelchair_core::config::Config;
use wheelchair_core::costmap::LayeredCostmap;
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::map::world::{WorldSpec, rasterize};
use wheelchair_core::safety::collision::{LaserPoints, Obstacles};
use wheelchair_core::safety::emergency::EmergencyLayer;

fn corridor() -> WorldSpec {
    WorldSpec {
        size_m: [14.0, 1.8 + 0.2],
        resolution_m: 0.05,
        walls: vec![],
        boxes: vec![],
        polygons: vec![],
        wall_thickness_m: 0.1,
    }
}

fn bench_emergency(c: &mut Criterion) {
    let config = Config::default();
    let map = rasterize(&corridor()).expect("corridor world");
    let costmap = LayeredCostmap::new(&map, &config.costmap, &config.robot.footprint);
    // 720 returns on the two corridor walls (y = 0.1 and y = 1.9), spread over x ∈ [0, 12]
    let laser_points = LaserPoints::new((0..720).map(|i| {
        let x = 12.0 * (i / 2) as f64 / 360.0;
        Point2::new(x, if i % 2 == 0 { 0.1 } else { 1.9 })
    }));
    let obstacles = Obstacles {
        costmap: costmap.master(),
        laser_points: &laser_points,
        unknown_is_lethal: true,
        inflation_radius_m: config.costmap.inflation_radius_m,
    };
    let layer = EmergencyLayer::new(config.emergency, config.padded_footprint(), 0.1);
    let pose = Pose::new(1.0, 1.0, 0.0);
    let velocity = Twist::new(1.0, 0.0);
    let decision = layer.check(&obstacles, &pose, velocity, Twist::new(1.0, 0.0), 0.02);
    assert!(
        decision.collision_pose.is_none(),
        "the benchmark corridor must be clear"
    );

    c.bench_function("emergency_check/straight_4s_720pts_clear", |b| {
        b.iter(|| {
            layer.check(
                black_box(&obstacles),
                black_box(&pose),
                velocity,
                Twist::new(1.0, 0.0),
                0.02,
            )
        })
    });
    c.bench_function("emergency_check/curved_4s_720pts", |b| {
        b.iter(|| {
            layer.check(
                black_box(&obstacles),
                black_box(&pose),
                velocity,
                Twist::new(1.0, 0.1),
                0.02,
            )
        })
    });
}

criterion_group!(benches, bench_emergency);
criterion_main!(benches);
