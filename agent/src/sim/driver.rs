//! Who holds the joystick in a simulated run. The joystick is read every tick, like the
//! hardware's, and the reading is stamped with the tick's time.
//!
//! - `script`: piecewise-constant axes; each entry holds from its `t` until the next entry, and
//!   the stick is centred before the first entry;
//! - `none`: the stick stays centred;
//! - `simulated`: a goal-directed user model ([`super::user`]).
//!
//! Every driver is given the run's random source, so a simulated user (tremor, delays) stays
//! deterministic from the scenario seed; the drivers here draw nothing from it.

use rand_chacha::ChaCha8Rng;
use wheelchair_core::config::Config;
use wheelchair_core::map::OccupancyGrid;
use wheelchair_core::sensing::joystick::Joystick;

use super::chair::ChairState;
use super::user::SimulatedUser;
use crate::scenario::{DriverSpec, Goal, ScriptEntry};

/// What a driver may know of the world: the map, the goals and the chair's configuration.
#[derive(Debug, Clone, Copy)]
pub struct DriverWorld<'a> {
    pub grid: &'a OccupancyGrid,
    pub goals: &'a [Goal],
    pub config: &'a Config,
}

/// The driver of a run.
#[derive(Debug, Clone)]
pub enum Driver {
    Script(Vec<ScriptEntry>),
    Centred,
    Simulated(Box<SimulatedUser>),
}

impl Driver {
    /// The driver for a scenario's `[driver]`; the error says what is wrong (e.g. a simulated
    /// user's goal that is not among the scenario's goals).
    pub fn from_spec(spec: &DriverSpec, world: &DriverWorld<'_>) -> Result<Self, String> {
        Ok(match spec {
            DriverSpec::Script(entries) => Driver::Script(entries.clone()),
            DriverSpec::None => Driver::Centred,
            DriverSpec::Simulated(user) => {
                Driver::Simulated(Box::new(SimulatedUser::new(user, world)?))
            }
        })
    }

    /// Whether a simulated user attended to driving on the latest tick; `None` for other
    /// drivers.
    pub fn is_attending(&self) -> Option<bool> {
        match self {
            Driver::Simulated(user) => Some(user.is_attending()),
            Driver::Script(_) | Driver::Centred => None,
        }
    }

    /// What a simulated user was doing on the latest tick, and the goal it was heading for;
    /// `None` for other drivers.
    pub fn user_state(&self) -> Option<(wheelchair_schemas::UserAction, &str)> {
        match self {
            Driver::Simulated(user) => Some((user.action(), user.goal())),
            Driver::Script(_) | Driver::Centred => None,
        }
    }

    /// The stick at time `t_s`, with the chair as the driver perceives it.
    pub fn axes_at(&mut self, t_s: f64, chair: &ChairState, rng: &mut ChaCha8Rng) -> Joystick {
        match self {
            Driver::Simulated(user) => user.axes_at(t_s, chair, rng),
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
        let chair = ChairState::default();
        assert_eq!(d.axes_at(0.98, &chair, &mut rng), Joystick::CENTERED);
        assert_eq!(d.axes_at(1.0, &chair, &mut rng), Joystick::new(1.0, 0.0));
        assert_eq!(d.axes_at(5.98, &chair, &mut rng), Joystick::new(1.0, 0.0));
        assert_eq!(d.axes_at(6.0, &chair, &mut rng), Joystick::new(0.0, 0.5));
        assert_eq!(d.axes_at(60.0, &chair, &mut rng), Joystick::new(0.0, 0.5));
        assert_eq!(
            Driver::Centred.axes_at(3.0, &chair, &mut rng),
            Joystick::CENTERED
        );
    }
}
