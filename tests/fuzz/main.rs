//! Fuzzing of every parser of outside data (issue 12), on the stable toolchain: property-based
//! with proptest, structure-aware by mutation. Each target starts from valid inputs (its
//! seeds), applies up to eight random mutations (bit flips, deletions, duplications, and
//! insertions or replacements from a dictionary of hostile tokens — `1e308`, `NaN`, a
//! 300-digit number, 100000 × 100000, deep nesting — plus the words of its seeds), or feeds
//! random bytes, and checks that the parser never panics and that a refusal quotes at most a
//! short excerpt (`wheelchair_core::refusal::is_short`).
//!
//! `FUZZ_CASES` sets the cases per target (default 1000; `scripts/test-all` runs this binary
//! on its own step with 10000); `FUZZ_SEED` replays a run (the seed is printed). A failing input is
//! shrunk by proptest and written to `target/fuzz-failures/<target>.bin`: once fixed, copy it
//! into `tests/fuzz/regressions/<target>/`, where every file is replayed first on each run.
//!
//! Adding a target: a function `fn(&[u8]) -> Outcome` and its seeds in `targets.rs`, and one
//! line in `fuzz_targets!` below.

mod harness;
mod targets;

use harness::Target;

macro_rules! fuzz_targets {
    ($($name:ident),* $(,)?) => {
        $(
            #[test]
            fn $name() {
                harness::fuzz(&targets::$name());
            }
        )*
        /// Every target, for the regression replay.
        fn all_targets() -> Vec<Target> {
            vec![$(targets::$name()),*]
        }
    };
}

fuzz_targets!(
    scenario_toml,
    agent_config_toml,
    dashboard_config_toml,
    map_yaml,
    pgm,
    png,
    ctl_goals,
    ctl_mode,
    ctl_stop,
    ctl_session,
    session_chunk_parameters,
    input_joystick,
    input_scan,
    input_odometry,
    input_detection,
    goals_file,
    dashboard_api,
);

#[test]
fn regression_inputs_are_replayed() {
    let names: Vec<&str> = all_targets().iter().map(|t| t.name).collect();
    let dir = harness::regressions_dir();
    for entry in std::fs::read_dir(&dir).expect("tests/fuzz/regressions") {
        let entry = entry.expect("entry");
        if !entry.path().is_dir() {
            continue;
        }
        let name = entry.file_name().to_string_lossy().into_owned();
        assert!(
            names.contains(&name.as_str()),
            "tests/fuzz/regressions/{name}: no such target (targets: {names:?})"
        );
    }
}
