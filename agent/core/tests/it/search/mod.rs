//! The search of a place the chair does not know (SPEC §15) on real maps of `shared/maps`.

mod frontier;
mod snapshot;
