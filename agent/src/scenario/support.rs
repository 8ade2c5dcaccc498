//! What the simulator can run *yet*. This is the one place that refuses scenarios whose keys
//! parse and validate but whose features are not built: lift a rule here when its feature lands.

use super::{DriverSpec, Mode, Scenario, ScenarioError};

/// Refuses what is not supported yet, naming the key:
/// - `mode` other than `manual` (collaborative and autonomous arrive with goal prediction and
///   the planner);
/// - `driver.kind = "simulated"` (the simulated user model arrives with the WST battery).
pub fn ensure_supported(scenario: &Scenario) -> Result<(), ScenarioError> {
    match scenario.mode {
        Mode::Manual => {}
        Mode::Collaborative | Mode::Autonomous => {
            return Err(scenario.invalid(
                "mode",
                format!(
                    "mode `{}` arrives with goal prediction; only `manual` is supported yet",
                    scenario.mode.as_str()
                ),
            ));
        }
    }
    if let DriverSpec::Simulated(_) = scenario.driver {
        return Err(scenario.invalid(
            "driver.kind",
            "driver kind `simulated` arrives with the simulated user model; only `script` and \
             `none` are supported yet",
        ));
    }
    Ok(())
}
