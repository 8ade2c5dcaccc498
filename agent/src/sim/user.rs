//! The simulated wheelchair user (SPEC §14). (being written)

use rand_chacha::ChaCha8Rng;
use wheelchair_core::sensing::joystick::Joystick;

use super::chair::ChairState;
use super::driver::DriverWorld;
use crate::scenario::SimulatedDriverSpec;

/// A goal-directed user model.
#[derive(Debug, Clone)]
pub struct SimulatedUser {
    spec: SimulatedDriverSpec,
}

impl SimulatedUser {
    pub fn new(spec: &SimulatedDriverSpec, world: &DriverWorld<'_>) -> Result<Self, String> {
        let _ = world;
        Ok(Self { spec: spec.clone() })
    }

    /// The stick at `t_s`.
    pub fn axes_at(&mut self, t_s: f64, chair: &ChairState, rng: &mut ChaCha8Rng) -> Joystick {
        let _ = (t_s, chair, rng, &self.spec);
        Joystick::CENTERED
    }
}
