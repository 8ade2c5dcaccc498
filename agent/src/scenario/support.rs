//! What the simulator can run *yet*. This is the one place that refuses scenarios whose keys
//! parse and validate but whose features are not built: lift a rule here when its feature lands.

use super::{Mode, Scenario, ScenarioError};

/// Refuses what is not supported yet, naming the key:
/// - `mode = "autonomous"` without goals.
///
/// (`driver.kind = "simulated"` runs: the user model of `sim::user`.)
pub fn ensure_supported(scenario: &Scenario) -> Result<(), ScenarioError> {
    if scenario.mode == Mode::Autonomous && scenario.goals.is_empty() {
        return Err(scenario.invalid("mode", "mode `autonomous` needs at least one `[[goals]]`"));
    }
    Ok(())
}
