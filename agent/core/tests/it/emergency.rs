//! The emergency layer over real costmaps (SPEC §9, STYLE 11): over random box worlds, start
//! poses and commands, no command that leaves the layer takes the footprint into a lethal cell
//! within its stopping distance, and a chair following the layer's commands never touches one.

use proptest::prelude::*;
use wheelchair_core::config::Config;
use wheelchair_core::costmap::footprint_cost::footprint_cost_with_outside;
use wheelchair_core::costmap::{LETHAL, LayeredCostmap};
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::kinematics::transition;
use wheelchair_core::map::world::{BoxSpec, WorldSpec, rasterize};
use wheelchair_core::safety::collision::{CollisionWorld, LaserPoints, Obstacles};
use wheelchair_core::safety::emergency::EmergencyLayer;

fn world(boxes: &[(f64, f64, f64, f64, f64)]) -> WorldSpec {
    WorldSpec {
        size_m: [8.0, 8.0],
        resolution_m: 0.05,
        walls: vec![],
        boxes: boxes
            .iter()
            .map(|&(x, y, w, h, yaw)| BoxSpec {
                center: [x, y],
                size: [w, h],
                yaw,
            })
            .collect(),
        polygons: vec![],
        wall_thickness_m: 0.1,
    }
}

fn box_strategy() -> impl Strategy<Value = Vec<(f64, f64, f64, f64, f64)>> {
    proptest::collection::vec(
        (
            1.0..7.0f64,
            1.0..7.0f64,
            0.05..1.0f64,
            0.05..1.0f64,
            -1.6..1.6f64,
        ),
        1..6,
    )
}

fn touches_lethal(
    costmap: &wheelchair_core::costmap::Costmap,
    config: &Config,
    pose: &Pose,
) -> bool {
    footprint_cost_with_outside(costmap, &config.robot.footprint, pose, LETHAL) == LETHAL
}

/// The same obstacles, asked the full question at every pose (no shortcuts).
struct EveryPoseInFull<'a>(Obstacles<'a>);

impl CollisionWorld for EveryPoseInFull<'_> {
    fn is_in_collision(
        &self,
        footprint: &wheelchair_core::footprint::Footprint,
        pose: &Pose,
    ) -> bool {
        self.0.is_in_collision(footprint, pose)
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// The emergency layer's shortcuts (edges only after a clear sample, skipping the map
    /// within a clear margin) decide exactly what checking every pose in full decides.
    #[test]
    fn shortcuts_decide_as_the_full_check_does(
        mut boxes in box_strategy(),
        ahead_m in 0.8..4.0f64,
        points in proptest::collection::vec((0.5..7.5f64, 0.5..7.5f64), 0..40),
        x in 2.0..6.0f64, y in 2.0..6.0f64, th in -3.2..3.2f64,
        v0 in -0.5..1.0f64, w0 in -0.8..0.8f64, v in -0.5..1.0f64, w in -0.8..0.8f64,
    ) {
        // one box on the way, so the arcs do meet the map beyond the clear margins
        boxes.push((x + ahead_m * th.cos(), y + ahead_m * th.sin(), 0.3, 0.3, 0.0));
        let config = Config::default();
        let map = rasterize(&world(&boxes)).expect("world");
        let layered = LayeredCostmap::new(&map, &config.costmap, &config.robot.footprint);
        let points = LaserPoints::new(points.into_iter().map(|(a, b)| nalgebra::Point2::new(a, b)));
        let obstacles = Obstacles { costmap: layered.master(), laser_points: &points, unknown_is_lethal: true, inflation: layered.inflation() };
        let layer = EmergencyLayer::new(config.emergency, config.padded_footprint(), 0.1);
        let pose = Pose::new(x, y, th);
        let fast = layer.check(&obstacles, &pose, Twist::new(v0, w0), Twist::new(v, w), config.tick_s());
        let full = layer.check(&EveryPoseInFull(obstacles), &pose, Twist::new(v0, w0), Twist::new(v, w), config.tick_s());
        prop_assert_eq!(fast, full);
    }

    /// The braking path of every command out (braking deceleration, same arc) stays off lethal
    /// cells.
    #[test]
    fn no_command_out_leads_into_a_lethal_cell_within_its_stopping_distance(
        boxes in box_strategy(),
        x in 2.0..6.0f64, y in 2.0..6.0f64, th in -3.2..3.2f64,
        v0 in -0.5..1.0f64, w0 in -0.8..0.8f64, v in -0.5..1.0f64, w in -0.8..0.8f64,
    ) {
        let config = Config::default();
        let map = rasterize(&world(&boxes)).expect("world");
        let layered = LayeredCostmap::new(&map, &config.costmap, &config.robot.footprint);
        let points = LaserPoints::default();
        let obstacles = Obstacles { costmap: layered.master(), laser_points: &points, unknown_is_lethal: true, inflation: layered.inflation() };
        let layer = EmergencyLayer::new(config.emergency, config.padded_footprint(), 0.1);
        let pose = Pose::new(x, y, th);
        prop_assume!(!obstacles.is_in_collision(layer.footprint(), &pose));
        let d = layer.check(&obstacles, &pose, Twist::new(v0, w0), Twist::new(v, w), config.tick_s());
        let out = d.command;
        if out.is_zero() {
            return Ok(());
        }
        let e = &config.emergency;
        let t_brake = (out.v_mps.abs() / e.brake_decel_mps2).max(out.w_radps.abs() / e.brake_decel_radps2);
        for i in 1..=100 {
            let t = t_brake * f64::from(i) / 100.0;
            let p = transition(pose, out, t - t * t / (2.0 * t_brake));
            prop_assert!(!touches_lethal(layered.master(), &config, &p), "braking path of {out:?} meets a lethal cell at {p:?}");
        }
    }

    /// Closed loop: a chair that follows the layer's commands (within its acceleration limits)
    /// under a held joystick command never puts its footprint on a lethal cell.
    #[test]
    fn closed_loop_never_enters_a_lethal_cell(
        boxes in box_strategy(),
        x in 2.0..6.0f64, y in 2.0..6.0f64, th in -3.2..3.2f64,
        v in -0.5..1.0f64, w in -0.8..0.8f64,
    ) {
        let config = Config::default();
        let map = rasterize(&world(&boxes)).expect("world");
        let layered = LayeredCostmap::new(&map, &config.costmap, &config.robot.footprint);
        let points = LaserPoints::default();
        let obstacles = Obstacles { costmap: layered.master(), laser_points: &points, unknown_is_lethal: true, inflation: layered.inflation() };
        let layer = EmergencyLayer::new(config.emergency, config.padded_footprint(), 0.1);
        let mut pose = Pose::new(x, y, th);
        prop_assume!(!obstacles.is_in_collision(layer.footprint(), &pose));
        let limits = config.robot.limits;
        let dt = config.tick_s();
        let mut velocity = Twist::ZERO;
        for _ in 0..250 {
            let cmd = layer.check(&obstacles, &pose, velocity, Twist::new(v, w), dt).command;
            let follow = |now: f64, target: f64, a: f64| now + (target - now).clamp(-a * dt, a * dt);
            velocity = Twist::new(
                follow(velocity.v_mps, cmd.v_mps, limits.accel_limit_mps2),
                follow(velocity.w_radps, cmd.w_radps, limits.angular_accel_limit_radps2),
            );
            pose = transition(pose, velocity, dt);
            prop_assert!(!touches_lethal(layered.master(), &config, &pose), "on a lethal cell at {pose:?}");
        }
    }
}
