//! The object search (SPEC §15, issue 14): the sector detector, the object belief and the
//! search POMDP that chooses where the chair looks next.
//!
//! - [`config`]: `[search]` (detector, lattice, discount), validated;
//! - [`detector`]: what the sector detector sees from a pose on a map (range, field of view,
//!   occlusion), and the simulated detection with the caller's random draw;
//! - [`belief`]: the object belief over free and unknown space, Bayes-updated by each
//!   observation, following a growing map;
//! - [`pomdp`]: states = reachable lattice cells × headings, rewards = expected detection,
//!   value iteration with travel costs, the next pose;
//! - [`frontier`]: nearest-frontier exploration (Yamauchi 1997, explore_lite), the baseline for
//!   maps built online;
//! - [`explore`]: the search as the controller runs it — observations on the tick, the next
//!   pose chosen off the tick, the found decision.
//!
//! Pure: no clocks, threads or files; draws and time come from the caller.

pub mod belief;
pub mod config;
pub mod detector;
pub mod explore;
pub mod frontier;
pub mod pomdp;

pub use belief::{BeliefSnapshot, DISPLAY_MAX_CELLS, ObjectBelief};
pub use config::{DetectorConfig, RawSearchConfig, SearchConfig};
pub use detector::Detection;
pub use explore::{
    Explorer, Found, SearchEvent, SearchPhase, SearchPlan, SearchRequest, SearchSnapshot,
    SnapshotPacer, Strategy,
};
