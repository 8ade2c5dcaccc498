//! [`AgentTick`]: the core's controller as the agent runs it — fields planned on the planning
//! thread, the joystick overridable over Zenoh, and the newest inputs and outputs kept for
//! telemetry. It sits behind the simulator's [`ControlTick`] so `--sim` drives exactly the
//! tick that runs on external inputs.

use wheelchair_core::controller::{Controller, Inputs, Outputs};
use wheelchair_core::sensing::scan::LaserScan;

use super::inputs::InputBoard;
use super::planner::PlannerThread;
use crate::bus::telemetry::JoystickTrace;
use crate::scenario::RequestAction;
use crate::sim::ControlTick;

/// What the newest tick saw and decided.
#[derive(Debug, Clone)]
pub struct LastTick {
    pub inputs: Inputs,
    pub outputs: Outputs,
    /// the remote joystick message the tick used, if one did
    pub joystick: Option<JoystickTrace>,
}

/// The controller, its planning thread and the Zenoh inputs.
#[derive(Debug)]
pub struct AgentTick {
    pub controller: Controller,
    pub planner: PlannerThread,
    pub inputs: InputBoard,
    /// the newest scan the tick received (for `scan` telemetry)
    pub last_scan: Option<LaserScan>,
    pub last: Option<LastTick>,
}

impl AgentTick {
    pub fn new(controller: Controller, planner: PlannerThread, inputs: InputBoard) -> Self {
        Self {
            controller,
            planner,
            inputs,
            last_scan: None,
            last: None,
        }
    }
}

impl ControlTick for AgentTick {
    /// A remote joystick (`input/joystick`) younger than the joystick timeout replaces the
    /// simulated one; otherwise the tick uses what it was given.
    fn step(&mut self, inputs: &Inputs) -> Outputs {
        let mut inputs = inputs.clone();
        let mut trace = None;
        if let Some((sample, t)) = self.inputs.joystick(inputs.now_s) {
            let timeout_s = self.controller.config().failsafe.joystick_timeout_s;
            if inputs.now_s - sample.stamp_s <= timeout_s {
                inputs.joystick = Some(sample);
                trace = Some(t);
            }
        }
        let outputs = self.controller.step(&inputs);
        if let Some(scan) = &inputs.scan {
            self.last_scan = Some(scan.clone());
        }
        self.last = Some(LastTick {
            inputs,
            outputs: outputs.clone(),
            joystick: trace,
        });
        outputs
    }

    fn plan(&mut self, now_s: f64) {
        self.planner.poll(&mut self.controller, now_s);
    }

    fn request(&mut self, action: &RequestAction) {
        ControlTick::request(&mut self.controller, action);
    }

    fn detection_due(&self, now_s: f64) -> bool {
        self.controller.detection_due(now_s)
    }

    fn detect(&mut self, detection: &wheelchair_core::search::Detection) {
        self.controller.detect(detection);
    }

    fn object_found(&self) -> bool {
        self.controller.explorer().found().is_some()
    }

    fn search_phase(&self) -> wheelchair_core::search::SearchPhase {
        self.controller.search_phase()
    }

    fn search_snapshot(&self) -> Option<wheelchair_core::search::SearchSnapshot> {
        Some(self.controller.search_snapshot())
    }
}
