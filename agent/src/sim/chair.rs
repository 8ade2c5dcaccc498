//! The simulated differential-drive chair: its velocity follows the motor command within the
//! acceleration limits, and its pose follows the velocity on exact arcs (SPEC §3).
//!
//! Like a real motor controller, the chair clamps what it is sent to its speed limits and reads
//! a non-finite command as zero. Localisation is perfect: the controller is given the true pose
//! and velocity (with `[chair] odometry_drift` the simulator gives it a drifting odometry pose
//! instead: see `super`).

use wheelchair_core::config::Limits;
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::kinematics::transition;

/// Pose and velocity of the chair.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChairState {
    pub pose: Pose,
    pub velocity: Twist,
}

/// The simulated chair.
#[derive(Debug, Clone)]
pub struct Chair {
    state: ChairState,
    command: Twist,
    limits: Limits,
}

impl Chair {
    pub fn new(pose: Pose, velocity: Twist, limits: Limits) -> Self {
        Self {
            state: ChairState { pose, velocity },
            command: Twist::ZERO,
            limits,
        }
    }

    pub fn state(&self) -> ChairState {
        self.state
    }

    /// The command the motors are following (after clamping).
    pub fn command(&self) -> Twist {
        self.command
    }

    /// Sends a motor command: non-finite reads as zero, each component clamped to the limits.
    pub fn set_command(&mut self, command: Twist) {
        let l = &self.limits;
        let v = if command.v_mps.is_finite() {
            command
                .v_mps
                .clamp(-l.max_reverse_speed_mps, l.max_forward_speed_mps)
        } else {
            0.0
        };
        let w = if command.w_radps.is_finite() {
            command
                .w_radps
                .clamp(-l.max_turn_rate_radps, l.max_turn_rate_radps)
        } else {
            0.0
        };
        self.command = Twist::new(v, w);
    }

    /// The state after `dt_s` following the command, without committing it: each velocity
    /// component moves toward the command by at most its acceleration limit × `dt_s`, and the
    /// pose advances on the arc of the mean of the old and new velocities (exact for a
    /// constant-acceleration straight line).
    pub fn predict(&self, dt_s: f64) -> ChairState {
        let l = &self.limits;
        let toward =
            |from: f64, to: f64, max_step: f64| from + (to - from).clamp(-max_step, max_step);
        let old = self.state.velocity;
        let new = Twist::new(
            toward(old.v_mps, self.command.v_mps, l.accel_limit_mps2 * dt_s),
            toward(
                old.w_radps,
                self.command.w_radps,
                l.angular_accel_limit_radps2 * dt_s,
            ),
        );
        let mean = Twist::new(
            0.5 * (old.v_mps + new.v_mps),
            0.5 * (old.w_radps + new.w_radps),
        );
        ChairState {
            pose: transition(self.state.pose, mean, dt_s),
            velocity: new,
        }
    }

    /// Commits a predicted state.
    pub fn commit(&mut self, state: ChairState) {
        self.state = state;
    }

    /// The chair hit something: it stays where it is, at rest.
    pub fn stop_at_contact(&mut self) {
        self.state.velocity = Twist::ZERO;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wheelchair_core::config::Config;

    fn chair(velocity: Twist) -> Chair {
        Chair::new(Pose::default(), velocity, Config::default().robot.limits)
    }

    fn step(c: &mut Chair, dt_s: f64, n: usize) {
        for _ in 0..n {
            let next = c.predict(dt_s);
            c.commit(next);
        }
    }

    #[test]
    fn speed_ramps_at_the_acceleration_limit() {
        let mut c = chair(Twist::ZERO);
        c.set_command(Twist::new(1.0, 0.8));
        step(&mut c, 0.01, 50);
        let s = c.state();
        // 1.0 m/s² for 0.5 s, 1.5 rad/s² capped at the command 0.8 rad/s after 0.533 s
        assert!((s.velocity.v_mps - 0.5).abs() < 1e-9, "{s:?}");
        assert!((s.velocity.w_radps - 0.75).abs() < 1e-9, "{s:?}");
        step(&mut c, 0.01, 100);
        assert!((c.state().velocity.v_mps - 1.0).abs() < 1e-9);
        assert!((c.state().velocity.w_radps - 0.8).abs() < 1e-9);
    }

    #[test]
    fn distance_of_a_ramp_is_exact() {
        let mut c = chair(Twist::ZERO);
        c.set_command(Twist::new(1.0, 0.0));
        step(&mut c, 0.02, 50);
        // ½·a·t² for 1 s at 1 m/s²
        assert!((c.state().pose.x - 0.5).abs() < 1e-9, "{:?}", c.state());
    }

    #[test]
    fn braking_is_limited_too() {
        let mut c = chair(Twist::new(1.0, 0.0));
        c.set_command(Twist::ZERO);
        step(&mut c, 0.02, 10);
        assert!((c.state().velocity.v_mps - 0.8).abs() < 1e-9);
    }

    #[test]
    fn commands_are_clamped_and_sanitised() {
        let mut c = chair(Twist::ZERO);
        c.set_command(Twist::new(3.0, -9.0));
        assert_eq!(c.command(), Twist::new(1.0, -0.8));
        c.set_command(Twist::new(-3.0, 0.0));
        assert_eq!(c.command(), Twist::new(-0.5, 0.0));
        c.set_command(Twist::new(f64::NAN, f64::INFINITY));
        assert_eq!(c.command(), Twist::new(0.0, 0.0));
    }
}
