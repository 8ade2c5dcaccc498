//! Who holds the joystick in a simulated run. The joystick is read every tick, like the
//! hardware's, and the reading is stamped with the tick's time.
//!
//! - `script`: piecewise-constant axes; each entry holds from its `t` until the next entry, and
//!   the stick is centred before the first entry;
//! - `none`: the stick stays centred.
//!
//! Every driver is given the run's random source, so a simulated user (tremor, delays) stays
//! deterministic from the scenario seed; the drivers here draw nothing from it.

use rand_chacha::ChaCha8Rng;
use wheelchair_core::sensing::joystick::Joystick;

use crate::scenario::{DriverSpec, ScriptEntry};

/// The driver of a run.
#[derive(Debug, Clone)]
pub enum Driver {
    Script(Vec<ScriptEntry>),
    Centred,
}

impl Driver {
    /// The driver for a scenario's `[driver]`; `None` when the kind is not simulated yet
    /// (the scenario loader refuses those first, see `scenario::support`).
    pub fn from_spec(spec: &DriverSpec) -> Option<Self> {
        match spec {
            DriverSpec::Script(entries) => Some(Driver::Script(entries.clone())),
            DriverSpec::None => Some(Driver::Centred),
            DriverSpec::Simulated(_) => None,
        }
    }

    /// The stick at time `t_s`.
    pub fn axes_at(&mut self, t_s: f64, rng: &mut ChaCha8Rng) -> Joystick {
        let _ = rng;
        match self {
            Driver::Script(entries) => {
                let held = entries.partition_point(|e| e.t_s <= t_s);
                held.checked_sub(1)
                    .and_then(|i| entries.get(i))
                    .map_or(Joystick::CENTERED, |e| e.axes)
            }
            Driver::Centred => Joystick::CENTERED,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn script_is_piecewise_constant() {
        let mut d = Driver::Script(vec![
            ScriptEntry {
                t_s: 1.0,
                axes: Joystick::new(1.0, 0.0),
            },
            ScriptEntry {
                t_s: 6.0,
                axes: Joystick::new(0.0, 0.5),
            },
        ]);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert_eq!(d.axes_at(0.98, &mut rng), Joystick::CENTERED);
        assert_eq!(d.axes_at(1.0, &mut rng), Joystick::new(1.0, 0.0));
        assert_eq!(d.axes_at(5.98, &mut rng), Joystick::new(1.0, 0.0));
        assert_eq!(d.axes_at(6.0, &mut rng), Joystick::new(0.0, 0.5));
        assert_eq!(d.axes_at(60.0, &mut rng), Joystick::new(0.0, 0.5));
        assert_eq!(Driver::Centred.axes_at(3.0, &mut rng), Joystick::CENTERED);
    }
}
