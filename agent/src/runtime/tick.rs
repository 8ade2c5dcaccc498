//! [`AgentTick`]: the core's controller as the agent runs it — fields planned on the planning
//! thread, the map built on the mapping thread (`--build-map`), the joystick overridable and
//! the object detector's observations (`input/detection`) given over Zenoh, and the newest
//! inputs and outputs kept for telemetry. It sits behind the simulator's [`ControlTick`] so
//! `--sim` drives exactly the tick that runs on external inputs (with `[map] known = false`
//! the simulator runs the mapper and installs its updates through
//! [`ControlTick::install_map`]).

use wheelchair_core::controller::{Controller, Inputs, Outputs};
use wheelchair_core::map::OccupancyGrid;
use wheelchair_core::mapping::MapUpdate;
use wheelchair_core::search::Detection;
use wheelchair_core::sensing::scan::LaserScan;
use wheelchair_core::supervisor::Mode;

use super::inputs::InputBoard;
use super::mapper::MapperThread;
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
    /// the mapping thread, when the agent builds its map from external inputs
    pub mapper: Option<MapperThread>,
    /// `input/detection` observations given to the search, and ignored
    pub detections: DetectionCounts,
}

/// What became of the `input/detection` messages.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DetectionCounts {
    pub used: u64,
    /// outside explore mode, or stamped not after the previous one, or ahead of the clock
    pub ignored: u64,
    last_stamp_s: Option<f64>,
}

impl AgentTick {
    pub fn new(controller: Controller, planner: PlannerThread, inputs: InputBoard) -> Self {
        Self {
            controller,
            planner,
            inputs,
            last_scan: None,
            last: None,
            mapper: None,
            detections: DetectionCounts::default(),
        }
    }

    /// The tick with a mapping thread that builds the controller's map from its scans.
    pub fn with_mapper(mut self, mapper: MapperThread) -> Self {
        self.mapper = Some(mapper);
        self
    }

    /// A new `input/detection` message, after the tick: in explore mode, the observation from
    /// the pose the tick used (the controller places it in the map frame); otherwise ignored.
    fn take_detection(&mut self, inputs: &Inputs) {
        let Some((stamp_s, detected)) = self.inputs.new_detection(inputs.now_s) else {
            return;
        };
        // a little slack for a detector stamping with a clock read just before the tick's
        const AHEAD_S: f64 = 0.05;
        let usable = *self.controller.mode() == Mode::Explore
            && inputs.pose.is_finite()
            && stamp_s.is_finite()
            && stamp_s <= inputs.now_s + AHEAD_S
            && self.detections.last_stamp_s.is_none_or(|t| stamp_s > t);
        if !usable {
            self.detections.ignored += 1;
            return;
        }
        self.detections.last_stamp_s = Some(stamp_s);
        self.detections.used += 1;
        self.controller.detect(&Detection {
            stamp_s,
            pose: inputs.pose,
            detected,
        });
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
            if let Some(mapper) = &mut self.mapper {
                mapper.offer(scan.clone());
            }
        }
        self.take_detection(&inputs);
        self.last = Some(LastTick {
            inputs,
            outputs: outputs.clone(),
            joystick: trace,
        });
        outputs
    }

    /// Between two ticks: the mapper's finished updates first (the fields are planned on the
    /// map they make), then the planner's work.
    fn plan(&mut self, now_s: f64) {
        if let Some(mapper) = &mut self.mapper {
            mapper.poll(&mut self.controller);
        }
        self.planner.poll(&mut self.controller, now_s);
    }

    fn install_map(&mut self, update: &MapUpdate) {
        ControlTick::install_map(&mut self.controller, update);
    }

    fn built_map(&self) -> Option<&OccupancyGrid> {
        ControlTick::built_map(&self.controller)
    }

    fn request(&mut self, action: &RequestAction) {
        ControlTick::request(&mut self.controller, action);
    }

    fn detection_due(&self, now_s: f64) -> bool {
        self.controller.detection_due(now_s)
    }

    fn detect(&mut self, detection: &Detection) {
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
