//! The simulator: the world around the controller, behind the same shapes as the hardware
//! (STYLE 3). Each tick it reads the simulated joystick and laser into the core's
//! [`Inputs`], calls [`Controller::step`] — the same tick that runs on the robot — and applies
//! `cmd_safe` to a simulated chair.
//!
//! Time is a virtual clock: tick `k` happens at `t = k / rate_hz` (a division, not a running
//! sum, so scripted times such as 3.5 s land exactly on a tick). Everything random comes from a
//! ChaCha8 generator seeded with the scenario's `seed`, so a run is a pure function of the
//! scenario and the configuration: the same inputs write the same recording, byte for byte.
//!
//! One tick at time `t`:
//! 1. faults start or end ([`faults`]);
//! 2. the driver's stick is sampled and delivered with stamp `t` unless the joystick drops out;
//!    the controller is always given the newest delivered sample ([`driver`]);
//! 3. on laser periods (every `control_rate / laser_rate` ticks, from tick 0) a scan is taken
//!    at the current pose with stamp `t`, unless the laser drops out or freezes ([`laser`]);
//! 4. the controller steps; its `cmd_safe` goes to the chair's motors ([`chair`]);
//! 5. physics advances the chair and the pedestrians over the tick in [`PHYSICS_SUBSTEPS`]
//!    steps; a step that would make the unpadded footprint overlap an obstacle is not taken, the
//!    chair stops dead and the tick records a collision ([`collision`]); contacts less than
//!    [`COLLISION_EPISODE_GAP_S`] apart are one collision (one event, one count);
//! 6. success is checked at the new pose.
//!
//! With `[chair] odometry_drift` the controller's `pose`, and each scan's `sensor_pose`, come
//! from odometry that drifts from the true pose as the chair drives
//! (`wheelchair_core::mapping::drift`, its normals from a ChaCha8 stream of its own, so the run's
//! other random draws stay as they were); the laser is still cast from the true pose.
//!
//! The tick record holds the state at `t` as the controller saw it, what it decided, the
//! clearance at that pose, whether a contact happened during the tick and, with a simulated
//! user, whether the user attended to driving, what it was doing (driving, backing off from a
//! stall, fighting the chair, …) and the goal it was heading for. Beside it, the tick's
//! [`TickScene`] carries what a drawing needs and the JSONL line leaves out: the emergency
//! layer's forward-simulated poses, the scan, the pedestrians, and the goals when they
//! changed.
//!
//! Metrics (SPEC §14): the start event carries the task facts the metrics need (the driver's
//! goal, the shortest path to it — [`optimal_path_m`] — the top speed and the dead band); each
//! tick record is also kept as a metrics sample, and the summary carries the metrics computed
//! from them by the same functions `wheelchair metrics` uses on the file
//! ([`crate::record::metrics`]).

pub mod chair;
pub mod collision;
pub mod driver;
pub mod faults;
pub mod laser;
pub mod pedestrians;
pub mod solid_map;
pub mod user;

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use thiserror::Error;
use wheelchair_core::config::Config;
use wheelchair_core::controller::{
    Controller, ControllerEvent, Inputs, JoystickSample, Outputs, PlannedPath,
};
use wheelchair_core::costmap::layered::LayeredCostmap;
use wheelchair_core::geometry::{Pose, angle_diff};
use wheelchair_core::goals::Goal;
use wheelchair_core::map::OccupancyGrid;
use wheelchair_core::map::map_server::{MapError, load_map};
use wheelchair_core::map::world::{WorldError, rasterize};
use wheelchair_core::mapping::{MapFeed, MapUpdate, OdometryDrift, compose, unknown_grid};
use wheelchair_core::metrics::{Sample, TaskFacts};
use wheelchair_core::planner::field::CostField;
use wheelchair_core::search::{Detection, SearchPhase, SearchSnapshot, SnapshotPacer, detector};
use wheelchair_core::sensing::scan::LaserScan;
use wheelchair_schemas::{
    EventKind, EventRecord, InterventionCounts, InterventionKind, Summary, SummaryRecord,
    TickRecord,
};

use crate::record::events::{event_kind, intervention_kind, pose_array, tick_record};
use crate::record::metrics::{run_metrics, sample_of};
use crate::record::{Recorder, TickScene, WorldView};
use crate::scenario::{DriverSpec, MapKnowledge, MapSource, RequestAction, Scenario};
use chair::Chair;
use collision::{Contact, clearance_m, contact};
use driver::Driver;
use faults::{FaultSchedule, LaserDelivery};
use laser::Laser;
use pedestrians::Crowd;
use solid_map::SolidMap;

/// The built map goes to recorders at most this often (when it changed), s.
pub const BUILT_MAP_PERIOD_S: f64 = 1.0;

/// Explore mode's search snapshot goes to recorders at most this often (and once when the
/// search ends), s.
pub const SEARCH_SNAPSHOT_PERIOD_S: f64 = 1.0;

/// The ChaCha8 stream of the odometry's drift (stream 0 is the run's other randomness).
const ODOMETRY_STREAM: u64 = 1;
/// The ChaCha8 stream of the object detector's draws.
const DETECTOR_STREAM: u64 = 2;

/// Physics steps per control tick (2 at the default 50 Hz: 100 Hz physics, ≤ 1 cm per step at
/// full speed, far below the 0.1 m walls, so nothing tunnels).
pub const PHYSICS_SUBSTEPS: u32 = 2;

/// A contact that follows the previous one within this time is the same collision (a chair
/// pressed against a box slides along it, touching and freeing itself tick by tick), s.
pub const COLLISION_EPISODE_GAP_S: f64 = 1.0;

/// A scenario that cannot be simulated; names the file and the key.
#[derive(Debug, Error)]
pub enum SimError {
    #[error(transparent)]
    Map(#[from] MapError),
    #[error("{}: {source}", file.display())]
    World {
        file: std::path::PathBuf,
        source: WorldError,
    },
    #[error("{}: `{key}`: {message}", file.display())]
    Invalid {
        file: std::path::PathBuf,
        key: String,
        message: String,
    },
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// the `[success]` criterion was met
    Success,
    /// `duration_s` elapsed
    Duration,
    /// explore mode found the object and the chair came to rest
    Found,
}

impl Outcome {
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Success => "success",
            Outcome::Duration => "duration",
            Outcome::Found => "found",
        }
    }
}

/// What one tick produced: its record and the events that happened during it, in time order,
/// and what the simulator saw beside them (for recorders that draw the run).
#[derive(Debug, Clone, PartialEq)]
pub struct TickOutput {
    pub record: TickRecord,
    pub events: Vec<EventRecord>,
    pub scene: TickScene,
}

/// The mapper of a `[map] known = false` run and what it cost (wall-clock time, which is not
/// recorded: a run stays a pure function of its scenario).
#[derive(Debug)]
pub struct MapperStats {
    pub feed: MapFeed,
    /// wall-clock time of each scan's insertion, s
    pub insert_s: Vec<f64>,
    /// whether the map changed since it last went to the recorders, and when that was
    changed: bool,
    recorded_at_s: Option<f64>,
}

/// Running totals for the summary.
#[derive(Debug, Clone, Default)]
struct Stats {
    collisions: u64,
    collision_ticks: u64,
    min_clearance_m: f64,
    interventions: InterventionCounts,
    distance_m: f64,
}

/// The control tick the simulator drives: the core's [`Controller`] on every real run; tests
/// may put a stand-in behind the same call.
pub trait ControlTick {
    fn step(&mut self, inputs: &Inputs) -> Outputs;

    /// Work that runs beside the tick (the cost-to-go fields), given the time.
    fn plan(&mut self, now_s: f64) {
        let _ = now_s;
    }

    /// A client's request (the scenario's `[[requests]]`), between two ticks.
    fn request(&mut self, action: &RequestAction) {
        let _ = action;
    }

    /// The goal set now, for recordings (none by default).
    fn goal_list(&self) -> &[Goal] {
        &[]
    }

    /// The path the chair plans from `pose`, for recordings that draw it (none by default).
    fn planned_path(&self, pose: &Pose) -> Option<PlannedPath> {
        let _ = pose;
        None
    }

    /// What the mapper built from the last scan (`[map] known = false`), between two ticks.
    fn install_map(&mut self, update: &MapUpdate) {
        let _ = update;
    }

    /// The map the control tick holds now, when it builds it as it drives (none by default).
    fn built_map(&self) -> Option<&OccupancyGrid> {
        None
    }

    /// Whether the object detector should observe at `now_s` (explore mode; never by default).
    fn detection_due(&self, now_s: f64) -> bool {
        let _ = now_s;
        false
    }

    /// One observation of the object detector, between two ticks.
    fn detect(&mut self, detection: &Detection) {
        let _ = detection;
    }

    /// Whether explore mode has found the object.
    fn object_found(&self) -> bool {
        false
    }

    /// Where explore mode's search is (idle by default).
    fn search_phase(&self) -> SearchPhase {
        SearchPhase::Idle
    }

    /// What explore mode's search is doing, for recordings and telemetry (none by default).
    fn search_snapshot(&self) -> Option<SearchSnapshot> {
        None
    }
}

impl ControlTick for Controller {
    fn step(&mut self, inputs: &Inputs) -> Outputs {
        Controller::step(self, inputs)
    }

    /// Recomputes the fields when the controller asks for it, between two ticks. On the robot
    /// this runs on a planning thread while ticks go on; here it runs to completion before the
    /// next tick, which keeps a run deterministic (the tick itself never waits for it either
    /// way).
    fn plan(&mut self, now_s: f64) {
        if let Some(request) = self.planning_request(now_s) {
            let planned = request.run();
            self.install_fields(planned);
        }
        if let Some(request) = self.search_request() {
            let plan = request.run();
            self.install_search(plan, now_s);
        }
    }

    fn detection_due(&self, now_s: f64) -> bool {
        Controller::detection_due(self, now_s)
    }

    fn detect(&mut self, detection: &Detection) {
        Controller::detect(self, detection);
    }

    fn object_found(&self) -> bool {
        self.explorer().found().is_some()
    }

    fn search_phase(&self) -> SearchPhase {
        Controller::search_phase(self)
    }

    fn search_snapshot(&self) -> Option<SearchSnapshot> {
        Some(Controller::search_snapshot(self))
    }

    /// Refusals need no handling here: the controller records them as events.
    fn request(&mut self, action: &RequestAction) {
        let _refused = match action {
            RequestAction::Stop => {
                self.stop();
                Ok(())
            }
            RequestAction::Mode { mode, goal } => self
                .set_mode(*mode, goal.as_deref())
                .map(drop)
                .map_err(|e| e.to_string()),
            RequestAction::AddGoal { id, pose } => {
                self.add_goal(id, *pose).map_err(|e| e.to_string())
            }
            RequestAction::MoveGoal { id, pose } => {
                self.move_goal(id, *pose).map_err(|e| e.to_string())
            }
            RequestAction::RemoveGoal { id } => self.remove_goal(id).map_err(|e| e.to_string()),
        };
    }

    fn goal_list(&self) -> &[Goal] {
        self.goals().goals()
    }

    fn planned_path(&self, pose: &Pose) -> Option<PlannedPath> {
        Controller::planned_path(self, pose)
    }

    /// A patch of the mapper's own lattice always installs; an error would be a bug of the
    /// mapper's, and the controller then keeps the map it had.
    fn install_map(&mut self, update: &MapUpdate) {
        let _kept = Controller::install_map(self, update);
    }

    fn built_map(&self) -> Option<&OccupancyGrid> {
        self.builds_map().then(|| self.map())
    }
}

/// One simulated chair in one scenario, driven by the controller `C`.
#[derive(Debug)]
pub struct Simulator<C: ControlTick = Controller> {
    scenario: Scenario,
    config: Config,
    /// the map as loaded, kept for recordings that draw it
    grid: OccupancyGrid,
    map: SolidMap,
    controller: C,
    chair: Chair,
    laser: Laser,
    crowd: Crowd,
    driver: Driver,
    faults: FaultSchedule,
    rng: ChaCha8Rng,
    /// the object detector's draws (a stream of their own: the rest of a run is unchanged)
    detector_rng: ChaCha8Rng,
    /// `[chair] odometry_drift`: the drifting odometry the controller is given, and its own
    /// random stream (so that drift leaves every other random draw of a run as it was)
    odometry: Option<(OdometryDrift, ChaCha8Rng)>,
    /// `[map] known = false`: the mapper beside the controller, and the time its scans took
    mapper: Option<MapperStats>,
    /// when explore mode's search snapshot is next due in a [`TickScene`]
    search_pacer: SnapshotPacer,
    /// index of the next tick
    tick_index: u64,
    last_joystick: Option<JoystickSample>,
    last_scan: Option<LaserScan>,
    frozen_scan: Option<LaserScan>,
    /// time of the latest contact
    last_contact_s: Option<f64>,
    /// index of the next `[[requests]]` entry to apply
    next_request: usize,
    stats: Stats,
    outcome: Option<Outcome>,
    /// what the metrics know of the task (also written in the start event)
    task: TaskFacts,
    /// every tick so far, as metrics samples (none when `keep_samples` is off)
    samples: Vec<Sample>,
    keep_samples: bool,
    /// α of the driver's manual baseline, for the summary's entropy
    baseline_alpha: Option<[f64; 2]>,
}

impl Simulator<Controller> {
    /// Builds the world of a scenario (rasterising `[world]` or loading `[map]`) and the
    /// controller on the same map. `config` is the agent configuration with the scenario's
    /// overrides already applied.
    pub fn new(scenario: Scenario, config: Config) -> Result<Self, SimError> {
        let grid = scenario_grid(&scenario)?;
        Self::with_grid(scenario, config, grid)
    }

    /// As [`Simulator::new`], with the map given.
    pub fn with_grid(
        scenario: Scenario,
        config: Config,
        grid: OccupancyGrid,
    ) -> Result<Self, SimError> {
        let controller = scenario_controller(&scenario, &config, &grid)?;
        Simulator::with_controller(scenario, config, grid, controller)
    }
}

/// The lattice anchor of the map a `[map] known = false` run builds: the true map's origin.
fn map_anchor(grid: &OccupancyGrid) -> nalgebra::Point2<f64> {
    nalgebra::Point2::new(grid.geometry.origin.x, grid.geometry.origin.y)
}

/// The map of a scenario: `[world]` rasterised, or `[map]` loaded.
pub fn scenario_grid(scenario: &Scenario) -> Result<OccupancyGrid, SimError> {
    Ok(match &scenario.map {
        MapSource::World(spec) => rasterize(spec).map_err(|source| SimError::World {
            file: scenario.file.clone(),
            source,
        })?,
        MapSource::Yaml(path) => load_map(path)?,
    })
}

/// The core's controller on a scenario's map, with the scenario's goals and mode. With
/// `[map] known = false` the controller is given no map: it starts from an all-unknown grid
/// around the start and the goals, on the lattice of `mapping.resolution_m` anchored at the
/// true map's origin (so that built and true cells coincide), and builds it as it drives.
pub fn scenario_controller(
    scenario: &Scenario,
    config: &Config,
    grid: &OccupancyGrid,
) -> Result<Controller, SimError> {
    let mut controller = match scenario.map_knowledge {
        MapKnowledge::Known => Controller::new(config.clone(), grid),
        MapKnowledge::Unknown => {
            let mut points = vec![scenario.chair.pose.position()];
            points.extend(scenario.goals.iter().map(|g| g.pose.position()));
            let start = unknown_grid(
                config.mapping.resolution_m,
                map_anchor(grid),
                &points,
                config.mapping.growth_margin_m,
            );
            Controller::building_map(config.clone(), &start)
        }
    };
    if let Some(search) = &scenario.search {
        controller.set_search_strategy(search.strategy);
    }
    let invalid = |key: String, message: String| SimError::Invalid {
        file: scenario.file.clone(),
        key,
        message,
    };
    for (i, goal) in scenario.goals.iter().enumerate() {
        controller
            .add_goal(&goal.id, goal.pose)
            .map_err(|e| invalid(format!("goals[{i}].pose"), e.to_string()))?;
    }
    controller
        .set_mode(scenario.mode, scenario.autonomous_goal.as_deref())
        .map_err(|e| invalid("mode".into(), e.to_string()))?;
    Ok(controller)
}

impl<C: ControlTick> Simulator<C> {
    /// Explore mode's search snapshot after the tick at `t`, when one is due (at most once per
    /// [`SEARCH_SNAPSHOT_PERIOD_S`] while searching, and once when the search ends).
    fn search_snapshot_due(&mut self, t: f64) -> Option<Arc<SearchSnapshot>> {
        let phase = self.controller.search_phase();
        if self.search_pacer.due(t, phase) {
            self.controller.search_snapshot().map(Arc::new)
        } else {
            None
        }
    }

    /// A simulator around any control tick (the core's controller, or a test stand-in).
    pub fn with_controller(
        scenario: Scenario,
        config: Config,
        grid: OccupancyGrid,
        controller: C,
    ) -> Result<Self, SimError> {
        let invalid = |key: &str, message: String| SimError::Invalid {
            file: scenario.file.clone(),
            key: key.into(),
            message,
        };
        let world = driver::DriverWorld {
            grid: &grid,
            goals: &scenario.goals,
            config: &config,
        };
        let driver =
            Driver::from_spec(&scenario.driver, &world).map_err(|e| invalid("driver", e))?;
        let map = SolidMap::new(&grid);
        let crowd = Crowd::new(&scenario.pedestrians);
        let start = scenario.chair;
        if let Some(what) = contact(&map, &config.robot.footprint, &start.pose, &crowd.at(0.0)) {
            return Err(invalid(
                "chair.start",
                format!(
                    "the footprint at {:?} overlaps {} (an occupied or unknown cell, the map's \
                     edge, or a pedestrian)",
                    [start.pose.x, start.pose.y, start.pose.theta],
                    match what {
                        Contact::Map => "the map",
                        Contact::Pedestrian => "a pedestrian",
                    }
                ),
            ));
        }
        if let Some(search) = &scenario.search
            && grid.value_at(search.object) != Some(0)
        {
            return Err(invalid(
                "search.object",
                format!(
                    "{:?} is not a free cell of the map",
                    [search.object.x, search.object.y]
                ),
            ));
        }
        let chair = Chair::new(start.pose, start.velocity, config.robot.limits);
        let true_goal = match &scenario.driver {
            DriverSpec::Simulated(user) => Some(user.goal.clone()),
            _ => scenario
                .success
                .as_ref()
                .map(|s| s.goal.clone())
                .or_else(|| scenario.autonomous_goal.clone()),
        };
        let optimal_path_m = true_goal
            .as_deref()
            .and_then(|id| scenario.goal(id))
            .and_then(|goal| optimal_path_m(&grid, &config, &start.pose, &goal.pose));
        let task = TaskFacts {
            true_goal,
            optimal_path_m,
            max_speed_mps: config.robot.limits.max_forward_speed_mps,
            dead_band: config.joystick_dead_band,
        };
        let expected_ticks = (scenario.duration_s * config.control_rate_hz).ceil() as usize;
        Ok(Self {
            rng: ChaCha8Rng::seed_from_u64(scenario.seed),
            detector_rng: {
                let mut rng = ChaCha8Rng::seed_from_u64(scenario.seed);
                rng.set_stream(DETECTOR_STREAM);
                rng
            },
            odometry: start.odometry_drift.map(|rates| {
                let mut rng = ChaCha8Rng::seed_from_u64(scenario.seed);
                rng.set_stream(ODOMETRY_STREAM);
                (OdometryDrift::new(rates, start.pose), rng)
            }),
            mapper: (scenario.map_knowledge == MapKnowledge::Unknown).then(|| MapperStats {
                feed: MapFeed::new(config.mapping, map_anchor(&grid)),
                insert_s: Vec::new(),
                changed: false,
                recorded_at_s: None,
            }),
            search_pacer: SnapshotPacer::new(SEARCH_SNAPSHOT_PERIOD_S),
            laser: Laser::new(config.laser),
            faults: FaultSchedule::new(&scenario.faults),
            scenario,
            config,
            grid,
            map,
            controller,
            chair,
            crowd,
            driver,
            tick_index: 0,
            last_joystick: None,
            last_scan: None,
            frozen_scan: None,
            last_contact_s: None,
            next_request: 0,
            stats: Stats {
                min_clearance_m: collision::CLEARANCE_CAP_M,
                ..Stats::default()
            },
            outcome: None,
            task,
            samples: Vec::with_capacity(expected_ticks.min(1 << 20)),
            keep_samples: true,
            baseline_alpha: None,
        })
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The control tick the simulator drives.
    pub fn controller(&self) -> &C {
        &self.controller
    }

    /// The control tick, for a client's request between two ticks (the agent's Zenoh
    /// requests).
    pub fn controller_mut(&mut self) -> &mut C {
        &mut self.controller
    }

    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The pose the controller is given with `[chair] odometry_drift` (`None` without: the
    /// true pose).
    pub fn odometry_pose(&self) -> Option<Pose> {
        self.odometry.as_ref().map(|(odometry, _)| odometry.pose())
    }

    /// The mapper of a `[map] known = false` run.
    pub fn mapper(&self) -> Option<&MapperStats> {
        self.mapper.as_ref()
    }

    /// The virtual clock: the time of the next tick, s.
    pub fn time_s(&self) -> f64 {
        self.tick_time_s(self.tick_index)
    }

    fn tick_time_s(&self, k: u64) -> f64 {
        k as f64 / self.config.control_rate_hz
    }

    /// The chair's true pose and velocity now.
    pub fn chair(&self) -> chair::ChairState {
        self.chair.state()
    }

    /// How the run ended, once it has.
    pub fn outcome(&self) -> Option<Outcome> {
        self.outcome
    }

    pub fn is_finished(&self) -> bool {
        self.outcome.is_some()
    }

    /// Clearance of the unpadded footprint at the current pose, m.
    pub fn clearance_m(&self) -> f64 {
        clearance_m(
            &self.map,
            &self.config.robot.footprint,
            &self.chair.state().pose,
            &self.crowd.at(self.time_s()),
        )
    }

    /// What does not change during the run, for recorders that draw it.
    pub fn world_view(&self) -> WorldView<'_> {
        WorldView {
            scenario: &self.scenario.name,
            grid: &self.grid,
            footprint_in_chair: self.config.robot.footprint.vertices(),
            goals: self.controller.goal_list(),
        }
    }

    /// The event that opens a recording.
    pub fn start_event(&self) -> EventRecord {
        EventRecord {
            t: self.time_s(),
            kind: EventKind::Start {
                scenario: self.scenario.name.clone(),
                seed: self.scenario.seed,
                mode: self.scenario.mode.as_str().into(),
                goal: self.task.true_goal.clone(),
                optimal_path_m: self.task.optimal_path_m,
                max_speed_mps: Some(self.task.max_speed_mps),
                dead_band: Some(self.task.dead_band),
            },
        }
    }

    fn is_laser_period(&self, k: u64) -> bool {
        let ratio = self.config.laser.rate_hz / self.config.control_rate_hz;
        let scans_by = |k: u64| (k as f64 * ratio + 1e-9).floor() as u64;
        k == 0 || scans_by(k) != scans_by(k - 1)
    }

    /// Runs one tick (see the module docs). Calling it after the run finished runs another tick
    /// anyway; [`Simulator::run`] stops at the end.
    pub fn step(&mut self) -> TickOutput {
        let k = self.tick_index;
        let t = self.tick_time_s(k);
        let dt = self.config.tick_s();
        let mut events = Vec::new();

        for change in self.faults.advance(t) {
            let fault = change.kind.as_str().to_string();
            events.push(EventRecord {
                t,
                kind: if change.started {
                    EventKind::FaultStart { fault }
                } else {
                    EventKind::FaultEnd { fault }
                },
            });
        }

        // sensors
        let axes = self.driver.axes_at(t, &self.chair.state(), &mut self.rng);
        if self.faults.joystick_delivered() {
            self.last_joystick = Some(JoystickSample { stamp_s: t, axes });
        }
        let state = self.chair.state();
        let pedestrians_now = self.crowd.at(t);
        let scan = if self.is_laser_period(k) {
            match self.faults.laser_delivery() {
                LaserDelivery::Fresh => {
                    self.frozen_scan = None;
                    let mut scan = self.laser.scan(&self.map, &state.pose, &pedestrians_now, t);
                    if let Some((odometry, _)) = &self.odometry {
                        // cast from the true pose, placed where the odometry says the chair is
                        scan.sensor_pose = compose(&odometry.pose(), &self.config.laser.mount);
                    }
                    self.last_scan = Some(scan.clone());
                    Some(scan)
                }
                LaserDelivery::Nothing => None,
                LaserDelivery::Frozen => {
                    if self.frozen_scan.is_none() {
                        self.frozen_scan = self.last_scan.clone();
                    }
                    self.frozen_scan.clone()
                }
            }
        } else {
            None
        };
        let clearance_now_m = clearance_m(
            &self.map,
            &self.config.robot.footprint,
            &state.pose,
            &pedestrians_now,
        );

        // the control tick
        let inputs = Inputs {
            now_s: t,
            joystick: self.last_joystick,
            scan,
            pose: self.odometry_pose().unwrap_or(state.pose),
            velocity: state.velocity,
        };
        while let Some(request) = self.scenario.requests.get(self.next_request) {
            if request.t_s > t + 1e-9 {
                break;
            }
            self.controller.request(&request.action);
            self.next_request += 1;
        }
        if self.controller.detection_due(t) {
            // the detector sees the true world from the true pose; the controller is told the
            // pose it believes
            let draw: f64 = self.detector_rng.random();
            let detected = match &self.scenario.search {
                Some(search) => detector::simulate(
                    &self.config.search.detector,
                    &self.grid,
                    &state.pose,
                    search.object,
                    draw,
                ),
                None => draw < self.config.search.detector.p_false_alarm,
            };
            self.controller.detect(&Detection {
                stamp_s: t,
                pose: inputs.pose,
                detected,
            });
        }
        self.controller.plan(t);
        let mut out = self.controller.step(&inputs);
        self.chair.set_command(out.cmd_safe);
        // the mapper runs beside the tick: here, to completion before the next one
        if let (Some(mapper), Some(scan)) = (&mut self.mapper, &inputs.scan) {
            let started = std::time::Instant::now();
            if let Some((update, _)) = mapper.feed.scan(scan) {
                mapper.insert_s.push(started.elapsed().as_secs_f64());
                self.controller.install_map(&update);
                mapper.changed = true;
            }
        }

        // intervention bookkeeping: ticks here, episodes as the controller tells them
        let counts = &mut self.stats.interventions;
        match intervention_kind(out.intervention) {
            InterventionKind::None => {}
            InterventionKind::Slow => counts.slow_ticks += 1,
            InterventionKind::Stop => counts.stop_ticks += 1,
        }
        for event in &out.events {
            if let ControllerEvent::Intervention { intervention, .. } = event {
                match intervention_kind(*intervention) {
                    InterventionKind::None => {}
                    InterventionKind::Slow => counts.slow += 1,
                    InterventionKind::Stop => counts.stop += 1,
                }
            }
        }
        events.extend(out.events.iter().map(|e| EventRecord {
            t,
            kind: event_kind(e),
        }));
        let goals_changed = out
            .events
            .iter()
            .any(|e| matches!(e, ControllerEvent::GoalsChanged { .. }));
        let built_map = match &mut self.mapper {
            Some(mapper)
                if mapper.changed
                    && mapper
                        .recorded_at_s
                        .is_none_or(|at| t - at >= BUILT_MAP_PERIOD_S - 1e-9) =>
            {
                mapper.changed = false;
                mapper.recorded_at_s = Some(t);
                self.controller.built_map().cloned()
            }
            _ => None,
        };
        let search = self.search_snapshot_due(t);
        let scene = TickScene {
            simulated: std::mem::take(&mut out.emergency.simulated),
            scan: inputs.scan,
            pedestrians: pedestrians_now,
            goals: goals_changed.then(|| self.controller.goal_list().to_vec()),
            built_map,
            search,
        };
        // physics
        let h = dt / f64::from(PHYSICS_SUBSTEPS);
        let mut touched: Option<(Contact, Pose, f64)> = None;
        for s in 1..=PHYSICS_SUBSTEPS {
            let t_sub = t + h * f64::from(s);
            let next = self.chair.predict(h);
            let people = self.crowd.at(t_sub);
            match contact(&self.map, &self.config.robot.footprint, &next.pose, &people) {
                Some(what) => {
                    self.chair.stop_at_contact();
                    if touched.is_none() {
                        touched = Some((what, self.chair.state().pose, t_sub));
                    }
                }
                None => {
                    self.stats.distance_m += next.pose.distance_to(&self.chair.state().pose);
                    self.chair.commit(next);
                    if let Some((odometry, rng)) = &mut self.odometry {
                        let n = [(); 3].map(|()| rng.sample::<f64, _>(StandardNormal));
                        odometry.advance(next.pose, n);
                    }
                }
            }
        }
        let collision = touched.is_some();
        if let Some((what, pose, t_hit)) = touched {
            self.stats.collision_ticks += 1;
            let same_episode = self
                .last_contact_s
                .is_some_and(|last| t_hit - last < COLLISION_EPISODE_GAP_S + 1e-9);
            self.last_contact_s = Some(t_hit);
            if !same_episode {
                self.stats.collisions += 1;
                events.push(EventRecord {
                    t: t_hit,
                    kind: EventKind::Collision {
                        pose: pose_array(&pose),
                        obstacle: what.as_str().into(),
                    },
                });
            }
        }

        self.stats.min_clearance_m = self.stats.min_clearance_m.min(clearance_now_m);

        self.tick_index += 1;
        let t_next = self.time_s();
        if let Some(success) = &self.scenario.success {
            let pose = self.chair.state().pose;
            let position_ok = pose.distance_to(&success.pose) <= success.position_tolerance_m;
            let heading_ok =
                angle_diff(pose.theta, success.pose.theta).abs() <= success.heading_tolerance_rad;
            if position_ok && heading_ok {
                self.outcome = Some(Outcome::Success);
                events.push(EventRecord {
                    t: t_next,
                    kind: EventKind::Success {
                        goal: success.goal.clone(),
                    },
                });
            }
        }
        let at_rest = {
            let v = self.chair.state().velocity;
            v.v_mps.abs() < 1e-3 && v.w_radps.abs() < 1e-3
        };
        if self.outcome.is_none() && self.controller.object_found() && at_rest {
            self.outcome = Some(Outcome::Found);
        }
        if self.outcome.is_none() && t_next >= self.scenario.duration_s - 1e-9 {
            self.outcome = Some(Outcome::Duration);
        }
        if let Some(outcome) = self.outcome {
            let final_clearance = self.clearance_m();
            self.stats.min_clearance_m = self.stats.min_clearance_m.min(final_clearance);
            events.push(EventRecord {
                t: t_next,
                kind: EventKind::End {
                    reason: outcome.as_str().into(),
                },
            });
        }

        let user = self.driver.user_state();
        let record = TickRecord {
            collision,
            clearance_m: clearance_now_m,
            attending: self.driver.is_attending(),
            user_action: user.map(|(action, _)| action),
            user_goal: user.map(|(_, goal)| goal.to_string()),
            ..tick_record(t, &state.pose, state.velocity, &out)
        };
        if self.keep_samples {
            self.samples.push(sample_of(&record));
        }
        TickOutput {
            record,
            events,
            scene,
        }
    }

    /// The summary of the run so far.
    pub fn summary(&self) -> SummaryRecord {
        let state = self.chair.state();
        SummaryRecord {
            summary: Summary {
                scenario: self.scenario.name.clone(),
                seed: self.scenario.seed,
                mode: self.scenario.mode.as_str().into(),
                success: self.outcome == Some(Outcome::Success),
                outcome: self.outcome.map_or("running", Outcome::as_str).to_string(),
                time_s: self.time_s(),
                ticks: self.tick_index,
                collisions: self.stats.collisions,
                collision_ticks: self.stats.collision_ticks,
                min_clearance_m: self.stats.min_clearance_m,
                interventions: self.stats.interventions,
                distance_m: self.stats.distance_m,
                final_pose: pose_array(&state.pose),
                final_velocity: state.velocity.as_array(),
                final_clearance_m: self.clearance_m(),
                metrics: Some(Box::new(run_metrics(&self.metrics(self.baseline_alpha)))),
            },
        }
    }

    /// Scales the summary's entropy bins with the α of the same driver's manual baseline
    /// (SPEC §14) instead of the run's own.
    pub fn set_baseline_alpha(&mut self, alpha: Option<[f64; 2]>) {
        self.baseline_alpha = alpha;
    }

    /// Stops keeping a metrics sample of every tick, and forgets those kept: for a simulator
    /// that runs for as long as the agent does, whose memory must stay flat. The summary's
    /// metrics then cover no ticks.
    pub fn discard_samples(&mut self) {
        self.keep_samples = false;
        self.samples = Vec::new();
    }

    /// What the metrics know of the task.
    pub fn task(&self) -> &TaskFacts {
        &self.task
    }

    /// The ticks so far as metrics samples.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// The metrics of the run so far (SPEC §14), α from `baseline_alpha` when given.
    pub fn metrics(&self, baseline_alpha: Option<[f64; 2]>) -> wheelchair_core::metrics::Metrics {
        wheelchair_core::metrics::compute(&self.samples, &self.task, baseline_alpha)
    }

    /// Runs until `duration_s` or success, writing every line to `recorder`: the start event,
    /// each tick followed by its events, and the summary last. A recorder that draws the
    /// planned path ([`Recorder::path_rate_hz`]) also gets it after the tick line, read at the
    /// tick's pose once the tick ran (as the agent publishes it), from tick 0 every
    /// `control_rate_hz / path_rate_hz` ticks (rounded, at least 1). Reading it changes
    /// nothing: the run is the same with or without it.
    pub fn run(&mut self, recorder: &mut dyn Recorder) -> std::io::Result<SummaryRecord> {
        let path_every = recorder
            .path_rate_hz()
            .filter(|hz| *hz > 0.0)
            .map(|hz| ((self.config.control_rate_hz / hz).round() as u64).max(1));
        recorder.world(&self.world_view())?;
        recorder.event(&self.start_event())?;
        while !self.is_finished() {
            let out = self.step();
            recorder.tick_with(&out.record, &out.scene)?;
            if let Some(every) = path_every
                && out.record.tick.is_multiple_of(every)
            {
                let [x, y, theta] = out.record.pose;
                let path = self.controller.planned_path(&Pose::new(x, y, theta));
                recorder.path(out.record.t, out.record.tick, path.as_ref())?;
            }
            for event in &out.events {
                recorder.event(event)?;
            }
        }
        let summary = self.summary();
        recorder.summary(&summary)?;
        Ok(summary)
    }
}

/// The length of the shortest collision-free path from `start` to `goal` for the time ratio
/// (SPEC §14), m: the smoothed steepest-descent path of a cost-to-go field with `w_cost = 0`
/// (metres, not cost) on the static costmap of the map and the unpadded footprint — the
/// costmap the simulated user plans on. `None` when the goal cannot be reached from the start.
pub fn optimal_path_m(
    grid: &OccupancyGrid,
    config: &Config,
    start: &Pose,
    goal: &Pose,
) -> Option<f64> {
    let costmap = LayeredCostmap::new(grid, &config.costmap, &config.robot.footprint);
    let mut planner = config.planner;
    planner.w_cost = 0.0;
    let field = CostField::compute(Arc::new(costmap.master().clone()), *goal, &planner);
    field.path_from(start).map(|p| p.length_m())
}

#[cfg(test)]
mod tests;
