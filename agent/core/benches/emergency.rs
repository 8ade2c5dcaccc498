//! Emergency check cost (budget: ≤ 100 µs with a 4 s horizon, 3 cm pose spacing and 720 laser
//! points).
//!
//! A check that finds nothing tests every pose of the horizon (4 m at 1 m/s, 134 poses). Two
//! corridors:
//!
//! - `straight_4s_720pts_clear` and `curved_4s_720pts`, a best case: a 1.8 m corridor whose walls
//!   lie beyond the inflation radius of the footprint, so the clear-margin shortcut reads the map
//!   only every ~0.48 m, and no laser point is within reach, so no point test runs;
//! - `worst_4s_720pts`, the budget's case: a 1.0 m corridor, its walls so close along the whole
//!   arc that no pose has a clear margin on the map (the edges lie within the inscribed radius of
//!   the walls, so every pose reads the footprint's edges on the map) and 720 returns on them
//!   within reach of the footprint at every pose. The bench asserts both before timing. The
//!   returns lie 0.2 m beside the padded footprint, so the laser points' own margin lets the
//!   point test run at about one pose in seven (`safety/collision.rs`); returns closer than two
//!   poses' travel (6 cm) make it run at every pose, as before that margin, for about 6 % more
//!   work than then (the margins tried in between).
//!
//! Besides criterion's report, each case prints a `BENCH` line (median of its own timing loop)
//! for `scripts/bench`.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Point2;
use std::hint::black_box;
use std::time::Instant;
use wheelchair_core::config::Config;
use wheelchair_core::costmap::LayeredCostmap;
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::map::world::{WorldSpec, rasterize};
use wheelchair_core::safety::collision::{CollisionWorld, LaserPoints, Obstacles};
use wheelchair_core::safety::emergency::EmergencyLayer;

/// A corridor of `width_m` between two 0.1 m walls, 14 m long.
fn corridor(width_m: f64) -> WorldSpec {
    WorldSpec {
        size_m: [14.0, width_m + 0.2],
        resolution_m: 0.05,
        walls: vec![],
        boxes: vec![],
        polygons: vec![],
        wall_thickness_m: 0.1,
    }
}

/// The median of `f`'s time over a timing loop, µs.
fn median_us(mut f: impl FnMut()) -> f64 {
    for _ in 0..200 {
        f();
    }
    let mut samples: Vec<f64> = (0..2000)
        .map(|_| {
            let started = Instant::now();
            f();
            started.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

fn bench_emergency(c: &mut Criterion) {
    bench_best_case(c);
    bench_worst_case(c);
}

fn bench_best_case(c: &mut Criterion) {
    let config = Config::default();
    let map = rasterize(&corridor(1.8)).expect("corridor world");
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
        inflation: costmap.inflation(),
    };
    let layer = EmergencyLayer::new(config.emergency, config.padded_footprint(), 0.1);
    let pose = Pose::new(1.0, 1.0, 0.0);
    let velocity = Twist::new(1.0, 0.0);
    let decision = layer.check(&obstacles, &pose, velocity, Twist::new(1.0, 0.0), 0.02);
    assert!(
        decision.collision_pose.is_none(),
        "the benchmark corridor must be clear"
    );

    let us = median_us(|| {
        black_box(layer.check(
            black_box(&obstacles),
            &pose,
            velocity,
            Twist::new(1.0, 0.0),
            0.02,
        ));
    });
    println!("BENCH emergency_best_case median_us={us:.1}");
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

fn bench_worst_case(c: &mut Criterion) {
    let config = Config::default();
    let map = rasterize(&corridor(1.0)).expect("corridor world");
    let costmap = LayeredCostmap::new(&map, &config.costmap, &config.robot.footprint);
    // 720 returns on the two walls (y = 0.1 and y = 1.1) over the 4 m ahead and a little more
    let laser_points = LaserPoints::new((0..720).map(|i| {
        let x = 0.5 + 5.0 * (i / 2) as f64 / 360.0;
        Point2::new(x, if i % 2 == 0 { 0.1 } else { 1.1 })
    }));
    let obstacles = Obstacles {
        costmap: costmap.master(),
        laser_points: &laser_points,
        unknown_is_lethal: true,
        inflation: costmap.inflation(),
    };
    let layer = EmergencyLayer::new(config.emergency, config.padded_footprint(), 0.1);
    let pose = Pose::new(1.0, 0.6, 0.0);
    let velocity = Twist::new(1.0, 0.0);
    let command = Twist::new(1.0, 0.0);
    let decision = layer.check(&obstacles, &pose, velocity, command, 0.02);
    assert!(
        decision.collision_pose.is_none(),
        "the worst case must be clear: every pose of the horizon is then tested"
    );
    // every pose of the horizon is fully checked: no clear margin (its edges are too close to
    // the walls for one), and laser points within reach of the footprint
    let footprint = config.padded_footprint();
    let reach_m = footprint.circumscribed_radius_m() + 0.05;
    let poses = (4.0 / config.emergency.pose_spacing_m).ceil() as usize;
    for i in 0..=poses {
        let p =
            wheelchair_core::kinematics::transition(pose, command, 4.0 * i as f64 / poses as f64);
        assert_eq!(
            obstacles.margin_after_clear(&footprint, &p),
            Some(0.0),
            "pose {i}: it must have no clear margin"
        );
        let near = (0..720).any(|k| {
            let x = 0.5 + 5.0 * (k / 2) as f64 / 360.0;
            let y = if k % 2 == 0 { 0.1 } else { 1.1 };
            (Point2::new(x, y) - p.position()).norm() < reach_m
        });
        assert!(near, "pose {i}: laser points must be within reach");
    }
    let us = median_us(|| {
        black_box(layer.check(black_box(&obstacles), &pose, velocity, command, 0.02));
    });
    println!("BENCH emergency_worst_case median_us={us:.1}");
    c.bench_function("emergency_check/worst_4s_720pts", |b| {
        b.iter(|| {
            layer.check(
                black_box(&obstacles),
                black_box(&pose),
                velocity,
                command,
                0.02,
            )
        })
    });
}

criterion_group!(benches, bench_emergency);
criterion_main!(benches);
