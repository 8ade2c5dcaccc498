//! Helpers for the integration tests: run a scenario through the simulator with the real
//! controller and look at what was recorded.

use std::path::{Path, PathBuf};

use wheelchair_agent::config_file::ConfigSource;
use wheelchair_agent::record::MemoryRecorder;
use wheelchair_agent::scenario::Scenario;
use wheelchair_agent::sim::Simulator;
use wheelchair_schemas::{EventKind, EventRecord, RecordLine, Summary, TickRecord};

/// The repository root (the tests crate sits in `tests/`).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A scenario file under `config/scenarios/`.
/// A simulator of `scenario` under the committed `config/agent.toml` with the scenario's
/// overrides, as `wheelchair sim` builds it.
pub fn simulator_for(scenario: Scenario) -> Simulator {
    let source = ConfigSource::read(&repo_root().join("config/agent.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let config = source
        .config_with_overrides(&scenario.config_overrides, &scenario.file)
        .unwrap_or_else(|e| panic!("{e}"));
    Simulator::new(scenario, config).unwrap_or_else(|e| panic!("{e}"))
}

pub fn scenario_path(name: &str) -> PathBuf {
    repo_root().join("config/scenarios").join(name)
}

/// Everything one run recorded.
#[derive(Debug)]
pub struct Run {
    pub ticks: Vec<TickRecord>,
    pub events: Vec<EventRecord>,
    pub summary: Summary,
}

impl Run {
    /// Runs a scenario file with the repository's `config/agent.toml` and its overrides.
    pub fn file(path: &Path) -> Self {
        let scenario = Scenario::load(path).unwrap_or_else(|e| panic!("{e}"));
        Self::scenario(scenario)
    }

    /// Runs a scenario given as TOML text (paths in it are relative to `tests/`).
    pub fn toml(text: &str) -> Self {
        let file = repo_root().join("tests/inline.toml");
        let scenario = Scenario::from_toml(text, &file).unwrap_or_else(|e| panic!("{e}"));
        Self::scenario(scenario)
    }

    /// Runs a parsed scenario.
    pub fn scenario(scenario: Scenario) -> Self {
        let mut sim = simulator_for(scenario);
        let mut recorder = MemoryRecorder::default();
        sim.run(&mut recorder)
            .unwrap_or_else(|e| panic!("recording failed: {e}"));
        let mut ticks = Vec::new();
        let mut events = Vec::new();
        let mut summary = None;
        for line in recorder.lines {
            match line {
                RecordLine::Tick(t) => ticks.push(*t),
                RecordLine::Event(e) => events.push(e),
                RecordLine::Summary(s) => summary = Some(s.summary),
            }
        }
        Self {
            ticks,
            events,
            summary: summary.unwrap_or_else(|| panic!("a run ends with a summary")),
        }
    }

    pub fn collision_ticks(&self) -> usize {
        self.ticks.iter().filter(|t| t.collision).count()
    }

    /// The smallest clearance over the run, m.
    pub fn min_clearance_m(&self) -> f64 {
        self.ticks
            .iter()
            .map(|t| t.clearance_m)
            .fold(f64::INFINITY, f64::min)
    }

    pub fn last(&self) -> &TickRecord {
        self.ticks
            .last()
            .unwrap_or_else(|| panic!("a run has ticks"))
    }

    /// The first tick at or after `t_s`.
    pub fn at(&self, t_s: f64) -> &TickRecord {
        self.ticks
            .iter()
            .find(|t| t.t >= t_s - 1e-9)
            .unwrap_or_else(|| panic!("no tick at {t_s} s"))
    }

    /// The belief of `goal` on a tick (`None` when indeterminate or absent).
    pub fn belief(tick: &TickRecord, goal: &str) -> Option<f64> {
        tick.belief.get(goal).copied().flatten()
    }

    /// The first time the belief of `goal` reaches `p`.
    pub fn time_belief_reaches(&self, goal: &str, p: f64) -> Option<f64> {
        self.ticks
            .iter()
            .find(|t| Self::belief(t, goal).is_some_and(|b| b >= p))
            .map(|t| t.t)
    }

    /// Events of a kind, by a predicate on the kind.
    pub fn events_where(&self, pick: impl Fn(&EventKind) -> bool) -> Vec<&EventRecord> {
        self.events.iter().filter(|e| pick(&e.kind)).collect()
    }

    /// Distance from the final pose to a point, m.
    pub fn final_distance_to(&self, x: f64, y: f64) -> f64 {
        let p = self.last().pose;
        (p[0] - x).hypot(p[1] - y)
    }
}

/// The geodesic distance to a goal of a scenario from any point, m: the cost-to-go field of
/// the goal with `w_cost = 0` on the static costmap of the scenario's map (the unpadded
/// footprint's inflation, as the planner sees it).
pub fn geodesic_to(scenario: &Scenario, goal: &str) -> impl Fn([f64; 2]) -> f64 + use<> {
    use std::sync::Arc;
    use wheelchair_core::costmap::layered::LayeredCostmap;
    use wheelchair_core::planner::CostField;

    let config = ConfigSource::read(&repo_root().join("config/agent.toml"))
        .and_then(|s| s.config_with_overrides(&scenario.config_overrides, &scenario.file))
        .unwrap_or_else(|e| panic!("{e}"));
    let grid = wheelchair_agent::sim::scenario_grid(scenario).unwrap_or_else(|e| panic!("{e}"));
    let pose = scenario
        .goal(goal)
        .unwrap_or_else(|| panic!("no goal {goal:?}"))
        .pose;
    let costmap = LayeredCostmap::new(&grid, &config.costmap, &config.robot.footprint);
    let mut planner = config.planner;
    planner.w_cost = 0.0;
    let field = CostField::compute(Arc::new(costmap.master().clone()), pose, &planner);
    move |p: [f64; 2]| field.value_at(nalgebra::Point2::new(p[0], p[1]))
}
