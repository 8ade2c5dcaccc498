//! The pure control core of the collaborative wheelchair.
//!
//! One control tick flows through these modules in order (see `ARCHITECTURE.md`):
//! [`sensing`] → [`costmap`] → [`planner`] → [`prediction`] → [`supervisor`] →
//! [`assistance`] or [`autonomy`] → [`safety`] → command, driven by
//! [`controller::Controller::step`].
//!
//! This crate knows nothing about clocks, threads, networks or files other than map files:
//! time comes in as numbers on the inputs, and everything it decides comes out as data.

pub mod assistance;
pub mod autonomy;
pub mod config;
pub mod controller;
pub mod costmap;
pub mod footprint;
pub mod geometry;
pub mod goals;
pub mod kinematics;
pub mod map;
pub mod mapping;
pub mod metrics;
pub mod planner;
pub mod prediction;
pub mod refusal;
pub mod safety;
pub mod search;
pub mod sensing;
pub mod supervisor;

pub use geometry::{Pose, Twist};
