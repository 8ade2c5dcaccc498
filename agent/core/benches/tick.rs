//! One full control tick in collaborative mode with 8 goals: prediction + assistance (with its
//! candidates checked against the emergency layer) + emergency layer, budget ≤ 200 µs.
//!
//! The ticks measured are those of a recorded 10 s drive: the chair moves as an ideal chair
//! would under the command the controller sends, the user pushes forward and to the left, and
//! a 10 Hz scan of the room's walls arrives every fifth tick (obstacle layer, inflation window
//! and laser points included). The cost-to-go fields are installed beforehand (they are
//! computed off the tick). `tick/collaborative_8_goals` is the mean over the sequence; the
//! p50, p99 and worst tick of five replays are printed beside it, for all ticks and for the
//! ticks with and without a scan.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use wheelchair_core::config::Config;
use wheelchair_core::controller::{Controller, Inputs, JoystickSample};
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::map::world::{BoxSpec, WorldSpec, rasterize};
use wheelchair_core::sensing::joystick::Joystick;
use wheelchair_core::sensing::scan::LaserScan;
use wheelchair_core::supervisor::ModeName;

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
        .set_mode(ModeName::Collaborative, None)
        .expect("mode");
    let request = controller.planning_request(0.0).expect("fields to plan");
    controller.install_fields(request.run());

    // record the drive: inputs tick by tick, the chair following cmd_safe ideally
    let tick_s = config.tick_s();
    let limits = config.robot.limits;
    let mut pose = Pose::new(2.0, 7.0, 0.3);
    let mut velocity = Twist::ZERO;
    let mut sequence = Vec::new();
    for k in 0..500 {
        let now_s = k as f64 * tick_s;
        let inputs = Inputs {
            now_s,
            joystick: Some(JoystickSample {
                stamp_s: now_s,
                axes: Joystick::new(0.9, 0.2),
            }),
            scan: (k % 5 == 0).then(|| room_scan(&pose, now_s)),
            pose,
            velocity,
        };
        let out = controller.step(&inputs);
        let step = |v: f64, target: f64, a: f64| v + (target - v).clamp(-a * tick_s, a * tick_s);
        velocity = Twist::new(
            step(velocity.v_mps, out.cmd_safe.v_mps, limits.accel_limit_mps2),
            step(
                velocity.w_radps,
                out.cmd_safe.w_radps,
                limits.angular_accel_limit_radps2,
            ),
        );
        pose = wheelchair_core::kinematics::transition(pose, velocity, tick_s);
        sequence.push(inputs);
    }
    // replay on a controller that has seen the sequence before, with the clock running on
    let duration_s = sequence.len() as f64 * tick_s;
    let mut lap = 0u64;
    let mut replay = |controller: &mut Controller, k: usize| {
        let mut inputs = sequence[k % sequence.len()].clone();
        if k.is_multiple_of(sequence.len()) {
            lap += 1;
        }
        let offset_s = lap as f64 * duration_s;
        inputs.now_s += offset_s;
        if let Some(j) = &mut inputs.joystick {
            j.stamp_s += offset_s;
        }
        if let Some(scan) = &mut inputs.scan {
            scan.stamp_s += offset_s;
        }
        black_box(controller.step(black_box(&inputs)))
    };
    // five replays, the ticks with a scan apart from the others
    let laps = 5;
    let mut with_scan = Vec::new();
    let mut without = Vec::new();
    for k in 0..laps * sequence.len() {
        let started = std::time::Instant::now();
        replay(&mut controller, k);
        let us = started.elapsed().as_secs_f64() * 1e6;
        if sequence[k % sequence.len()].scan.is_some() {
            with_scan.push(us);
        } else {
            without.push(us);
        }
    }
    let mut all: Vec<f64> = with_scan.iter().chain(&without).copied().collect();
    for (name, key, timings) in [
        ("all ticks", "all", &mut all),
        ("ticks with a scan", "scan", &mut with_scan),
        ("ticks without", "no_scan", &mut without),
    ] {
        timings.sort_by(f64::total_cmp);
        let at = |q: f64| timings[((timings.len() - 1) as f64 * q).round() as usize];
        println!(
            "tick/collaborative_8_goals, {name} ({} over {laps} replays of the recorded 10 s): p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs",
            timings.len(),
            at(0.5),
            at(0.99),
            at(1.0)
        );
        println!(
            "BENCH tick_8_goals_{key} p50_us={:.1} p99_us={:.1} max_us={:.1} ticks={}",
            at(0.5),
            at(0.99),
            at(1.0),
            timings.len()
        );
    }
    let mut k = 0usize;
    c.bench_function("tick/collaborative_8_goals", |b| {
        b.iter(|| {
            k += 1;
            replay(&mut controller, k)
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
