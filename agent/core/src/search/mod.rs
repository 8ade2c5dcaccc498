//! Searching a place the chair does not know (SPEC §15): where to drive next to see what is
//! not yet seen.
//!
//! - [`frontier`]: nearest-frontier exploration (Yamauchi 1997, explore_lite), the baseline.
//!
//! This module knows nothing about threads or clocks: the caller runs it off the tick.

pub mod frontier;
