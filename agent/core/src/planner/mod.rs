//! The planner (SPEC §5): one cost-to-go field per goal over the costmap, the steepest-descent
//! path from the chair to each goal, and the targets along it (thesis §6.4.6) that goal
//! prediction (SPEC §6) reads.
//!
//! - [`search`]: the generic 8-connected Dijkstra ([`search::cost_to_go`]) over a closure giving
//!   the cost of entering a cell, with a bucket queue;
//! - [`field`]: a goal's field over a [`Costmap`](crate::costmap::Costmap), the value at a
//!   point (`d_trans`), reachability, paths, targets and the look-ahead target;
//! - [`path`]: the grid descent and its cost-aware smoothing; [`targets`]: poses along a path;
//! - [`repair`]: the incremental repair of a field when a few cells' weights changed (raise
//!   and lower waves), exactly equal to a full search;
//! - [`field_set`]: the fields of a set of goals on one costmap version, repaired when only
//!   the costmap changed, recomputed when the goals or the config did;
//! - [`schedule`]: when to update them (goal changes at once, costmap changes with every scan,
//!   or at most every `replan_period_s` when that is set), as requests the caller runs off the
//!   tick;
//! - [`octile`] and [`movingai`]: the plain octile grid and the MovingAI benchmark format,
//!   which check the search against published optimal lengths;
//! - [`config`]: the `[planner]` settings.
//!
//! This module knows nothing about threads or clocks: time arrives as numbers, and the caller
//! runs the requests of [`schedule`] where it likes.

pub mod config;
pub mod field;
pub mod field_set;
pub mod movingai;
pub mod octile;
pub mod path;
pub mod repair;
pub mod schedule;
pub mod search;
pub mod targets;

#[cfg(test)]
mod properties;

pub use config::{PlannerConfig, RawPlannerConfig};
pub use field::{CostField, CostWeights};
pub use field_set::{FieldSet, Goal, GoalId};
pub use path::GridPath;
