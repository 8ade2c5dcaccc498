//! One full control tick in collaborative mode with 8 goals: prediction + assistance +
//! emergency layer (issue target ≤ 200 µs). The cost-to-go fields are installed beforehand
//! (they are computed off the tick), and the scan that fills the laser points arrives on the
//! first tick only, so the measured ticks are the ones between scans (9 out of 10 at 50 Hz
//! with a 10 Hz laser; the obstacle-layer update has its own benchmark in `costmap`).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use wheelchair_core::config::Config;
use wheelchair_core::controller::{Controller, Inputs, JoystickSample, ModeRequest};
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::map::world::{BoxSpec, WorldSpec, rasterize};
use wheelchair_core::sensing::joystick::Joystick;
use wheelchair_core::sensing::scan::LaserScan;

const ROOM_M: [f64; 2] = [20.0, 14.0];

/// An exact 720-beam scan of the room's walls from `pose` (boxes are not in it; they are in the
/// map).
fn room_scan(pose: &Pose, stamp_s: f64) -> LaserScan {
    let beams = 720;
    let increment = std::f64::consts::TAU / beams as f64;
    let ranges = (0..beams)
        .map(|i| {
            let a = pose.theta + increment * i as f64;
            let (dx, dy) = (a.cos(), a.sin());
            let tx = if dx > 1e-12 {
                (ROOM_M[0] - 0.1 - pose.x) / dx
            } else if dx < -1e-12 {
                (0.1 - pose.x) / dx
            } else {
                f64::INFINITY
            };
            let ty = if dy > 1e-12 {
                (ROOM_M[1] - 0.1 - pose.y) / dy
            } else if dy < -1e-12 {
                (0.1 - pose.y) / dy
            } else {
                f64::INFINITY
            };
            let r = tx.min(ty);
            if r <= 8.0 { r } else { f64::INFINITY }
        })
        .collect();
    LaserScan {
        stamp_s,
        sensor_pose: *pose,
        angle_min_rad: 0.0,
        angle_increment_rad: increment,
        range_max_m: 8.0,
        ranges,
    }
}

fn bench_tick(c: &mut Criterion) {
    let config = Config::default();
    let world = WorldSpec {
        size_m: ROOM_M,
        resolution_m: 0.05,
        walls: vec![[[10.0, 0.0], [10.0, 9.0]]],
        boxes: vec![
            BoxSpec {
                center: [6.0, 4.0],
                size: [1.0, 1.0],
                yaw: 0.0,
            },
            BoxSpec {
                center: [14.0, 10.0],
                size: [2.0, 0.6],
                yaw: 0.4,
            },
        ],
        polygons: vec![],
        wall_thickness_m: 0.1,
    };
    let map = rasterize(&world).expect("world");
    let mut controller = Controller::new(config.clone(), &map);
    let goals = [
        (3.0, 12.0),
        (8.0, 12.0),
        (13.0, 12.5),
        (18.0, 12.0),
        (18.0, 2.0),
        (13.0, 2.0),
        (16.0, 6.0),
        (4.0, 2.0),
    ];
    for (i, (x, y)) in goals.iter().enumerate() {
        controller
            .add_goal(&format!("g{i}"), Pose::new(*x, *y, 0.0))
            .expect("goal");
    }
    controller
        .set_mode(ModeRequest::Collaborative)
        .expect("mode");
    let request = controller.planning_request(0.0).expect("fields to plan");
    controller.install_fields(request.run());

    let pose = Pose::new(2.0, 7.0, 0.3);
    let joystick = Some(JoystickSample {
        stamp_s: 0.0,
        axes: Joystick::new(0.9, 0.2),
    });
    let first = Inputs {
        now_s: 0.0,
        joystick,
        scan: Some(room_scan(&pose, 0.0)),
        pose,
        velocity: Twist::new(0.8, 0.1),
    };
    controller.step(&first);
    let mut t = 0.0;
    c.bench_function("tick/collaborative_8_goals", |b| {
        b.iter(|| {
            t += 0.02;
            // keep the scan fresh in the watchdog's eyes without a new one: stay within 0.3 s
            let now = t % 0.28;
            let inputs = Inputs {
                now_s: now,
                joystick: Some(JoystickSample {
                    stamp_s: now,
                    axes: Joystick::new(0.9, 0.2),
                }),
                scan: None,
                pose,
                velocity: Twist::new(0.8, 0.1),
            };
            black_box(controller.step(black_box(&inputs)))
        })
    });
}

fn bench_parts(c: &mut Criterion) {
    use std::sync::Arc;
    use wheelchair_core::costmap::LayeredCostmap;
    use wheelchair_core::costmap::footprint_cost::footprint_edge_cost_with_outside;
    use wheelchair_core::planner::{CostField, PlannerConfig};
    let config = Config::default();
    let map = rasterize(&WorldSpec {
        size_m: ROOM_M,
        resolution_m: 0.05,
        walls: vec![[[10.0, 0.0], [10.0, 9.0]]],
        boxes: vec![],
        polygons: vec![],
        wall_thickness_m: 0.1,
    })
    .expect("world");
    let layered = LayeredCostmap::new(&map, &config.costmap, &config.robot.footprint);
    let master = Arc::new(layered.master().clone());
    let field = CostField::compute(
        Arc::clone(&master),
        Pose::new(18.0, 2.0, 0.0),
        &PlannerConfig::default(),
    );
    let pose = Pose::new(2.0, 7.0, 0.3);
    c.bench_function("parts/lookahead_target", |b| {
        b.iter(|| field.lookahead_target(black_box(&pose), 0.9))
    });
    c.bench_function("parts/value_at", |b| {
        b.iter(|| field.value_at(black_box(pose.position())))
    });
    let fp = config.padded_footprint();
    c.bench_function("parts/footprint_edge_cost", |b| {
        b.iter(|| footprint_edge_cost_with_outside(&master, &fp, black_box(&pose), 254))
    });
}

criterion_group!(benches, bench_tick, bench_parts);
criterion_main!(benches);
