//! Goal prediction (SPEC §6; MaxEnt IOC, thesis §6.4.2–6.4.4, §6.4.6): which goal is the user
//! heading for?
//!
//! [`huber`] is the user's cost model, [`goal_value`] turns a goal's cost-to-go field into
//! `V_g` and `Q_g`, [`view`] evaluates each goal once per tick with its targets, [`belief`]
//! keeps `b(g)` and [`tracker`] updates it with each tick's evidence and reachability. This
//! module knows nothing about how the fields are computed or where the joystick comes from.

pub mod belief;
pub mod config;
pub mod goal_value;
pub mod huber;
pub mod tracker;
pub mod view;

pub use belief::Belief;
pub use config::PredictionConfig;
pub use goal_value::{GoalField, GoalValue, evidence};
pub use tracker::{GoalTracker, Reachability};
pub use view::{GoalState, TargetCache};
