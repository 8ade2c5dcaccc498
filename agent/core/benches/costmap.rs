//! Costmap benchmarks (SPEC §4 targets): full build ≤ 20 ms on willow_garage (566 × 608, 10 cm),
//! one obstacle update from a 720-beam 8 m scan ≤ 2 ms on a 5 cm 20 m × 20 m grid, and the
//! emergency layer's ~130 footprint costs per tick.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
mod common;

use wheelchair_core::config::{Config, CostmapConfig};
use wheelchair_core::costmap::{LayeredCostmap, footprint_cost};
use wheelchair_core::footprint::Footprint;
use wheelchair_core::geometry::Pose;
use wheelchair_core::map::map_server::load_map;
use wheelchair_core::map::{
    GridGeometry, OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OCCUPANCY_UNKNOWN, OccupancyGrid,
};
use wheelchair_core::sensing::scan::LaserScan;

/// willow_garage in `../shared/maps` ([`common::maps_dir`]).
fn willow_yaml() -> PathBuf {
    common::maps_dir().join("willow_garage/willow-2010-02-18-0.10.yaml")
}

fn chair() -> Footprint {
    Config::default().padded_footprint()
}

/// A stand-in for willow_garage with its cell counts: 566 × 608 at 10 cm, about 32 % free in
/// one block, 68 % unknown around it, the free block walled (0.4 % occupied; willow has 0.16 %).
fn synthetic_willow() -> OccupancyGrid {
    let geometry = GridGeometry {
        width: 566,
        height: 608,
        resolution_m: 0.10,
        origin: Pose::default(),
    };
    let mut grid = OccupancyGrid::filled(geometry, OCCUPANCY_UNKNOWN);
    let (x0, x1, y0, y1) = (83, 483, 168, 441);
    for y in y0..=y1 {
        for x in x0..=x1 {
            let edge = x == x0 || x == x1 || y == y0 || y == y1;
            let i = geometry.index(x, y);
            grid.data[i] = if edge {
                OCCUPANCY_OCCUPIED
            } else {
                OCCUPANCY_FREE
            };
        }
    }
    grid
}

/// An office: 20 m × 20 m at 5 cm, outer walls, rooms 4 m × 4 m off 2 m corridors, 1 m doors,
/// a few desks.
fn office() -> OccupancyGrid {
    let geometry = GridGeometry {
        width: 400,
        height: 400,
        resolution_m: 0.05,
        origin: Pose::new(-10.0, -10.0, 0.0),
    };
    let mut grid = OccupancyGrid::filled(geometry, OCCUPANCY_FREE);
    let mut set = |x: usize, y: usize| {
        if x < 400 && y < 400 {
            let i = geometry.index(x, y);
            grid.data[i] = OCCUPANCY_OCCUPIED;
        }
    };
    for i in 0..400 {
        for t in 0..3 {
            set(i, t);
            set(i, 399 - t);
            set(t, i);
            set(399 - t, i);
        }
    }
    // a row of rooms every 120 cells (4 m room + 2 m corridor), walls 2 cells thick
    for band in 0..3 {
        let y_wall = 80 + band * 120;
        for x in 0..400 {
            let door = (x % 80) >= 30 && (x % 80) < 50;
            if !door {
                set(x, y_wall);
                set(x, y_wall + 1);
            }
        }
        for x in (0..400).step_by(80) {
            for y in y_wall.saturating_sub(80)..y_wall {
                set(x, y);
                set(x + 1, y);
            }
        }
        // a desk in each room
        for room in 0..5 {
            for y in y_wall.saturating_sub(50)..y_wall.saturating_sub(36) {
                for x in room * 80 + 20..room * 80 + 44 {
                    set(x, y);
                }
            }
        }
    }
    grid
}

/// A 720-beam 8 m scan of `grid` from `pose`, with a person (0.25 m disc) at `person`.
fn cast_scan(grid: &OccupancyGrid, pose: Pose, person: (f64, f64), stamp_s: f64) -> LaserScan {
    let beams = 720;
    let increment = std::f64::consts::TAU / beams as f64;
    let ranges = (0..beams)
        .map(|i| {
            let a = pose.theta - std::f64::consts::PI + increment * i as f64;
            let (s, c) = a.sin_cos();
            let mut r = 0.0;
            while r < 8.0 {
                let (x, y) = (pose.x + c * r, pose.y + s * r);
                let in_person = (x - person.0).hypot(y - person.1) < 0.25;
                let in_wall = grid
                    .value_at(nalgebra::Point2::new(x, y))
                    .is_none_or(|v| v == OCCUPANCY_OCCUPIED);
                if in_person || in_wall {
                    return r;
                }
                r += 0.01;
            }
            f64::INFINITY
        })
        .collect();
    LaserScan {
        stamp_s,
        sensor_pose: pose,
        angle_min_rad: -std::f64::consts::PI,
        angle_increment_rad: increment,
        range_max_m: 8.0,
        ranges,
    }
}

fn costmap_config(unknown_is_lethal: bool) -> CostmapConfig {
    let mut c = Config::default().costmap;
    c.unknown_is_lethal = unknown_is_lethal;
    c
}

fn full_build(c: &mut Criterion) {
    let (willow, source) = match load_map(&willow_yaml()) {
        Ok(grid) => (grid, "willow"),
        Err(e) => {
            eprintln!("willow_garage not loaded ({e}); using a synthetic grid of its size");
            (synthetic_willow(), "synthetic_willow")
        }
    };
    let footprint = chair();
    for unknown_is_lethal in [true, false] {
        let config = costmap_config(unknown_is_lethal);
        c.bench_function(
            &format!("full_build/{source}/unknown_is_lethal={unknown_is_lethal}"),
            |b| b.iter(|| LayeredCostmap::new(black_box(&willow), &config, &footprint)),
        );
    }
    let office = office();
    let config = costmap_config(true);
    c.bench_function("full_build/office_20m_5cm", |b| {
        b.iter(|| LayeredCostmap::new(black_box(&office), &config, &footprint))
    });
}

fn obstacle_update(c: &mut Criterion) {
    let office = office();
    let config = costmap_config(true);
    let footprint = chair();
    let scans = [
        cast_scan(&office, Pose::new(-5.0, -7.0, 0.3), (-3.0, -6.5), 0.0),
        cast_scan(&office, Pose::new(-4.9, -7.0, 0.3), (-3.0, -6.2), 0.0),
    ];
    let fresh = LayeredCostmap::new(&office, &config, &footprint);

    // Steady state: the chair creeps and a person walks; alternate two scans 0.1 s apart.
    let mut layered = fresh.clone();
    let mut k = 0usize;
    c.bench_function("obstacle_update/office_5cm/steady_moving_person", |b| {
        b.iter(|| {
            let mut scan = scans[k % 2].clone();
            scan.stamp_s = 0.1 * k as f64;
            k += 1;
            layered.update_scan(black_box(&scan));
        })
    });

    // Worst case: every return is new (first scan into an empty obstacle layer).
    c.bench_function("obstacle_update/office_5cm/first_scan_all_new", |b| {
        b.iter_batched(
            || fresh.clone(),
            |mut layered| {
                layered.update_scan(black_box(&scans[0]));
                layered
            },
            BatchSize::LargeInput,
        )
    });

    // Worst case in open space: a ring of returns 5.9 m or 5.5 m around the sensor,
    // alternating, so every mark changes each scan.
    let open = OccupancyGrid::filled(office.geometry, OCCUPANCY_FREE);
    let mut open_layered = LayeredCostmap::new(&open, &config, &footprint);
    let mut k = 0usize;
    c.bench_function("obstacle_update/open_5cm/ring_at_5_5_or_5_9m", |b| {
        b.iter(|| {
            let ring = if k.is_multiple_of(2) { 5.9 } else { 5.5 };
            let scan = LaserScan {
                stamp_s: 0.1 * k as f64,
                sensor_pose: Pose::new(0.0, 0.0, 0.0),
                angle_min_rad: -std::f64::consts::PI,
                angle_increment_rad: std::f64::consts::TAU / 720.0,
                range_max_m: 8.0,
                ranges: vec![ring; 720],
            };
            k += 1;
            open_layered.update_scan(black_box(&scan));
        })
    });
}

fn footprint_costs(c: &mut Criterion) {
    let office = office();
    let layered = LayeredCostmap::new(&office, &costmap_config(true), &chair());
    let footprint = chair();
    // one emergency-layer tick: 130 poses along an arc
    let poses: Vec<Pose> = (0..130)
        .map(|i| {
            let t = i as f64 * 0.03;
            Pose::new(-5.0 + t, -7.0 + 0.2 * t * t, 0.3 + 0.1 * t)
        })
        .collect();
    c.bench_function("footprint_cost/130_poses", |b| {
        b.iter(|| {
            poses
                .iter()
                .map(|p| footprint_cost(layered.master(), &footprint, black_box(p)))
                .max()
        })
    });
}

criterion_group!(benches, full_build, obstacle_update, footprint_costs);
criterion_main!(benches);
