//! The motor command as the tick hands it to a robot's drive (ROS 2's `/cmd_vel`): a `watch`
//! channel, so the newest command always wins and a slow publisher never queues old ones.
//! The loop writes one every tick, and a zero marked final when it stops; the publisher
//! publishes each, and a zero if the loop disappears without saying so.

use wheelchair_core::geometry::Twist;

/// One tick's command for the motors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorCommand {
    /// the controller's tick (0 before the first)
    pub tick: u64,
    /// `cmd_safe`: finite and within the limits
    pub cmd: Twist,
    /// the loop has stopped: this zero is the last command
    pub is_final: bool,
}

impl MotorCommand {
    /// What the drive gets before the first tick.
    pub const IDLE: MotorCommand = MotorCommand {
        tick: 0,
        cmd: Twist::ZERO,
        is_final: false,
    };

    /// The last command, when the loop stops.
    pub fn shutdown(tick: u64) -> Self {
        Self {
            tick,
            cmd: Twist::ZERO,
            is_final: true,
        }
    }
}
