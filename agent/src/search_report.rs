//! `wheelchair search-report`: the object search of explore mode on real maps, the POMDP
//! against the nearest-frontier baseline (issue 14 items 3–4).
//!
//! For each map and each of `starts` starts, one start pose and `objects` object places are
//! drawn from a ChaCha8 stream seeded with the map's name and `seed` (the first start), `seed +
//! 1` (the second), …, so a report of two starts holds the reports of seeds `seed` and `seed +
//! 1`. One start per map overstates whichever strategy happens to suit it: every object of a
//! start shares its runs' first part, until the object is seen. The start is on a cell clear of
//! the inflation (cost 0),
//! the objects on free cells whose centre the chair can reach from the start, at least the
//! detector's range away from it. "Reach" here ignores the clearance the planner keeps the
//! padded chair's axle at ([`wheelchair_core::planner::config::Clearance`]): an object needs
//! only to be seen, and so the places and the time limits (from the reachable area) stay those
//! of reports made before the planner kept it, so reports of two builds pair up. Each (map,
//! object) runs once per strategy with the same seed, so the runs pair up. A run is
//! found-and-stopped when it ends with the outcome `found` (the `object_found` event, then the
//! chair at rest) within the time limit (`time_limit_s`, or each map's [`time_limit_for`] its
//! floor area; the map unknown at the start unless `map_known`). The report prints the found
//! rate, the mean time to find and the mean distance driven per strategy with 95 % intervals,
//! and the paired comparison over the objects both strategies found (Student-t on the
//! differences, `wheelchair_core::metrics::paired`), with the ratio of mean times.
//!
//! Runs are pure functions of their scenario, so the report is deterministic whatever the
//! number of threads.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, anyhow};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use wheelchair_core::config::Config;
use wheelchair_core::costmap::LayeredCostmap;
use wheelchair_core::geometry::Pose;
use wheelchair_core::map::map_server::load_map;
use wheelchair_core::metrics::paired;
use wheelchair_core::planner::{CostField, PlannerConfig};
use wheelchair_core::search::Strategy;
use wheelchair_schemas::{EventKind, EventRecord, SummaryRecord, TickRecord};

use crate::record::Recorder;
use crate::scenario::Scenario;
use crate::sim::Simulator;

/// The maps of the full report (folders of `../shared/maps` with one map_server YAML each).
/// (`yujin_ctrl_room` and `nav2_tb3_sandbox` are rooms for a small robot: 37 and 20 m² of free
/// floor, where a chair with a 4 m detector sees nearly everything from its start.)
pub const DEFAULT_MAPS: &[&str] = &["willow_garage", "aws_small_house", "nav2_depot"];

/// What to run.
#[derive(Debug, Clone)]
pub struct ReportSpec {
    /// map folders, each holding one `*.yaml`
    pub maps: Vec<PathBuf>,
    pub objects: usize,
    /// start poses per map, each with its own objects, at least 1
    pub starts: usize,
    pub seed: u64,
    /// a run that has not found the object and stopped by then fails, s; `None`: each map's
    /// [`time_limit_for`]
    pub time_limit_s: Option<f64>,
    pub threads: usize,
    pub strategies: Vec<Strategy>,
    /// whether the chair knows the map (`[map] known`); the search of issue 14 explores a place
    /// it does not know, which is where frontiers mean something
    pub map_known: bool,
    /// also write each run's scenario here (`search-<map>-<object>-<strategy>.toml`, the map by
    /// its absolute path), to replay one with `wheelchair sim --rrd`
    pub scenarios_dir: Option<PathBuf>,
}

/// The time limit of a map whose floor reachable from the start is `area_m2`: the time of a
/// tour that brings every reachable place within the detector's `range_m`, driven at the
/// autonomous `speed_mps`, twice over, and never less than five minutes. Lanes `2·range_m`
/// apart sweep a floor in `area / (2·range·speed)`; a real floor's rooms, doors and dead ends
/// make the tour longer than the lanes, and a search that does not know the floor does not
/// drive the shortest tour: the factor of 4 over the lanes (twice a tour of twice the lanes'
/// length) is what the limit allows for both. The five minutes are a small flat's floor at a
/// person's pace.
pub fn time_limit_for(area_m2: f64, range_m: f64, speed_mps: f64) -> f64 {
    (4.0 * area_m2 / (2.0 * range_m * speed_mps)).max(300.0)
}

/// One run's result.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    pub map: String,
    /// which of the map's starts (0 for the first)
    pub start: usize,
    pub object: usize,
    pub strategy: Strategy,
    pub object_at: [f64; 2],
    /// found and at rest within the time limit
    pub found: bool,
    /// the time of the `object_found` event, s
    pub time_s: Option<f64>,
    /// distance driven up to the end of the run, m
    pub distance_m: f64,
    /// the search's choices of a next pose
    pub poses: usize,
    /// the run's time limit, s
    pub time_limit_s: f64,
}

/// One (map, object, strategy) to run.
#[derive(Debug, Clone)]
struct Job {
    map: String,
    yaml: PathBuf,
    /// which of the map's starts, and its pose
    start_index: usize,
    object: usize,
    start: Pose,
    object_at: [f64; 2],
    strategy: Strategy,
    seed: u64,
    time_limit_s: f64,
}

fn strategy_name(s: Strategy) -> &'static str {
    match s {
        Strategy::Pomdp => "pomdp",
        Strategy::Frontier => "frontier",
    }
}

fn map_yaml(folder: &Path) -> Result<PathBuf> {
    let mut yamls: Vec<PathBuf> = std::fs::read_dir(folder)
        .with_context(|| format!("{}: cannot list the map folder", folder.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
        .collect();
    yamls.sort();
    yamls
        .into_iter()
        .next()
        .ok_or_else(|| anyhow!("{}: no map_server YAML in the folder", folder.display()))
}

/// The start and object places of one map (see the module docs).
/// The start, the object places and the floor area reachable from the start, m².
fn places(
    yaml: &Path,
    name: &str,
    config: &Config,
    objects: usize,
    seed: u64,
) -> Result<(Pose, Vec<[f64; 2]>, f64)> {
    let grid = load_map(yaml).with_context(|| format!("{}", yaml.display()))?;
    let costmap = LayeredCostmap::new(&grid, &config.costmap, &config.robot.footprint);
    let master = costmap.master();
    // without the planner's clearance (see the module docs)
    let unpadded = PlannerConfig {
        clearance: None,
        ..config.planner
    };
    let g = grid.geometry;
    let name_hash = name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    });
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ name_hash);
    let clear: Vec<usize> = (0..g.cell_count())
        .filter(|&i| master.cells[i] == 0 && grid.data[i] == 0)
        .collect();
    // the start: a clear cell from which a good part of the map is reachable
    let std_arc = std::sync::Arc::new(master.clone());
    let mut best_share = 0.0_f64;
    for _ in 0..50 {
        if clear.is_empty() {
            break;
        }
        let i = clear[rng.random_range(0..clear.len())];
        let (ix, iy) = g.cell(i);
        let c = g.cell_center(ix, iy);
        let theta = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let start = Pose::new(c.x, c.y, theta);
        let field = CostField::compute(std::sync::Arc::clone(&std_arc), start, &unpadded);
        let range = config.search.detector.range_m;
        let area_m2 = (0..g.cell_count())
            .filter(|&j| grid.data[j] == 0 && field.values_m()[j].is_finite())
            .count() as f64
            * g.resolution_m
            * g.resolution_m;
        let reachable: Vec<usize> = (0..g.cell_count())
            .filter(|&j| {
                grid.data[j] == 0 && field.values_m()[j].is_finite() && {
                    let (jx, jy) = g.cell(j);
                    (g.cell_center(jx, jy) - c).norm() >= range
                }
            })
            .collect();
        // a start in a closet would make a poor test: at least a fifth of the free cells
        let free = grid.data.iter().filter(|&&v| v == 0).count();
        best_share = best_share.max(reachable.len() as f64 / free.max(1) as f64);
        if reachable.len() * 5 < free {
            continue;
        }
        let mut out = Vec::with_capacity(objects);
        for _ in 0..objects {
            let j = reachable[rng.random_range(0..reachable.len())];
            let (jx, jy) = g.cell(j);
            let p = g.cell_center(jx, jy);
            out.push([p.x, p.y]);
        }
        return Ok((start, out, area_m2));
    }
    Err(anyhow!(
        "{}: no start pose among 50 drawn from which a fifth of the free cells is reachable \
         farther than the detector's {} m (at best {:.0} %): the map is too small or too \
         narrow for the chair's footprint",
        yaml.display(),
        config.search.detector.range_m,
        100.0 * best_share
    ))
}

/// Keeps the events and the summary of a run.
#[derive(Default)]
struct Keep {
    events: Vec<EventRecord>,
    summary: Option<SummaryRecord>,
}

impl Recorder for Keep {
    fn tick(&mut self, _record: &TickRecord) -> std::io::Result<()> {
        Ok(())
    }
    fn event(&mut self, record: &EventRecord) -> std::io::Result<()> {
        self.events.push(record.clone());
        Ok(())
    }
    fn summary(&mut self, record: &SummaryRecord) -> std::io::Result<()> {
        self.summary = Some(record.clone());
        Ok(())
    }
}

/// The scenario of one job, as a scenario file would say it.
/// `yaml` as the scenario names it: relative to the scenario's own folder, or absolute.
fn scenario_text(job: &Job, map_known: bool, yaml: &str) -> String {
    format!(
        "name = \"{name}\"\nmode = \"explore\"\nduration_s = {limit}\nseed = {seed}\n\
         [map]\nyaml = {yaml:?}\nknown = {known}\n[chair]\nstart = [{x}, {y}, {th}]\n[driver]\nkind = \"none\"\n\
         [search]\nobject = [{ox}, {oy}]\nstrategy = \"{s}\"\n",
        name = scenario_name(job),
        s = strategy_name(job.strategy),
        seed = job.seed,
        yaml = yaml,
        x = job.start.x,
        y = job.start.y,
        th = job.start.theta,
        ox = job.object_at[0],
        oy = job.object_at[1],
        known = map_known,
        limit = job.time_limit_s,
    )
}

/// `search-<map>-<object>-<strategy>`, with `-start<n>` after the map for starts after the
/// first (the first's names are those of a one-start report).
fn scenario_name(job: &Job) -> String {
    let start = match job.start_index {
        0 => String::new(),
        n => format!("-start{n}"),
    };
    format!(
        "search-{}{start}-{}-{}",
        job.map,
        job.object,
        strategy_name(job.strategy)
    )
}

fn run_job(job: &Job, config: &Config, spec: &ReportSpec) -> Result<RunResult> {
    let file = job
        .yaml
        .with_file_name(format!("{}.toml", scenario_name(job)));
    // the scenario "file" sits beside the map's YAML, and its paths are relative to it
    let yaml = job
        .yaml
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let scenario = Scenario::from_toml(&scenario_text(job, spec.map_known, &yaml), &file)?;
    let mut sim = Simulator::new(scenario, config.clone())?;
    sim.discard_samples();
    let mut keep = Keep::default();
    sim.run(&mut keep)?;
    let summary = keep
        .summary
        .ok_or_else(|| anyhow!("a run ends with a summary"))?;
    let time_s = keep.events.iter().find_map(|e| match e.kind {
        EventKind::ObjectFound { .. } => Some(e.t),
        _ => None,
    });
    let poses = keep
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::SearchPose { .. }))
        .count();
    Ok(RunResult {
        map: job.map.clone(),
        start: job.start_index,
        object: job.object,
        strategy: job.strategy,
        object_at: job.object_at,
        found: summary.summary.outcome == "found",
        time_s,
        distance_m: summary.summary.distance_m,
        poses,
        time_limit_s: job.time_limit_s,
    })
}

/// The jobs of `spec`: per map, per start, per object, per strategy.
fn jobs(spec: &ReportSpec, config: &Config) -> Result<Vec<Job>> {
    let mut jobs = Vec::new();
    for folder in &spec.maps {
        let name = folder
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let yaml = map_yaml(folder)?;
        for start_index in 0..spec.starts.max(1) {
            let seed = spec.seed + start_index as u64;
            let (start, objects, area_m2) = places(&yaml, &name, config, spec.objects, seed)?;
            let time_limit_s = spec.time_limit_s.unwrap_or_else(|| {
                time_limit_for(
                    area_m2,
                    config.search.detector.range_m,
                    config.autonomy.max_speed_mps,
                )
            });
            for (k, object_at) in objects.into_iter().enumerate() {
                for &strategy in &spec.strategies {
                    jobs.push(Job {
                        map: name.clone(),
                        yaml: yaml.clone(),
                        start_index,
                        object: k,
                        start,
                        object_at,
                        strategy,
                        seed: seed + k as u64,
                        time_limit_s,
                    });
                }
            }
        }
    }
    Ok(jobs)
}

/// Runs every job of `spec` on `spec.threads` threads; results in job order.
pub fn run(spec: &ReportSpec, config: &Config) -> Result<Vec<RunResult>> {
    let jobs = jobs(spec, config)?;
    if let Some(dir) = &spec.scenarios_dir {
        write_scenarios(dir, &jobs, spec.map_known)?;
    }
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<RunResult>>>> =
        Mutex::new((0..jobs.len()).map(|_| None).collect());
    std::thread::scope(|scope| -> Result<()> {
        let mut handles = Vec::new();
        for w in 0..spec.threads.max(1) {
            let (jobs, next, done, results) = (&jobs, &next, &done, &results);
            let handle = std::thread::Builder::new()
                .name(format!("search-report-{w}"))
                .spawn_scoped(scope, move || {
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(job) = jobs.get(i) else { break };
                        let r = run_job(job, config, spec);
                        // a long report tells how far it is, on stderr
                        let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                        let how = match &r {
                            Ok(r) => match (r.found, r.time_s) {
                                (true, Some(t)) => format!("found at {t:.0} s"),
                                _ => format!("not found within {:.0} s", r.time_limit_s),
                            },
                            Err(e) => format!("failed: {e:#}"),
                        };
                        eprintln!(
                            "search-report: {k}/{} {} start {} object {} {}: {how}",
                            jobs.len(),
                            job.map,
                            job.start_index,
                            job.object,
                            strategy_name(job.strategy)
                        );
                        if let Ok(mut all) = results.lock() {
                            all[i] = Some(r);
                        }
                    }
                })
                .context("cannot start a worker thread")?;
            handles.push(handle);
        }
        for h in handles {
            h.join().map_err(|_| anyhow!("a worker thread panicked"))?;
        }
        Ok(())
    })?;
    let results = results
        .into_inner()
        .map_err(|_| anyhow!("a worker thread panicked"))?;
    results
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err(anyhow!("a job did not run"))))
        .collect()
}

/// Each job's scenario in `dir`, naming its map by an absolute path.
fn write_scenarios(dir: &Path, jobs: &[Job], map_known: bool) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("{}: cannot create the scenarios folder", dir.display()))?;
    for job in jobs {
        let yaml =
            std::fs::canonicalize(&job.yaml).with_context(|| format!("{}", job.yaml.display()))?;
        let path = dir.join(format!("{}.toml", scenario_name(job)));
        let text = scenario_text(job, map_known, &yaml.to_string_lossy());
        std::fs::write(&path, text)
            .with_context(|| format!("{}: cannot write the scenario", path.display()))?;
    }
    Ok(())
}

fn mean_ci(values: &[f64]) -> String {
    let zeros = vec![0.0; values.len()];
    match paired::difference(&zeros, values) {
        Some(d) => match d.ci95 {
            Some((lo, hi)) => format!("{:.1} [{lo:.1}, {hi:.1}]", d.mean_difference),
            None => format!("{:.1}", d.mean_difference),
        },
        None => "–".into(),
    }
}

/// The report as Markdown.
pub fn report(spec: &ReportSpec, results: &[RunResult]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Object search: POMDP against nearest frontier\n\n{} map(s), {}, {} start(s) per map with \
         {} object(s) each, seed {}, time limit {}; found = the `object_found` event, then the chair at rest (outcome \
         `found`), within the limit. Means with 95 % Student-t intervals.\n",
        spec.maps.len(),
        if spec.map_known {
            "the map known"
        } else {
            "the map unknown at the start and built as the chair drives"
        },
        spec.starts.max(1),
        spec.objects,
        match spec.starts {
            0 | 1 => spec.seed.to_string(),
            n => format!("{}–{}", spec.seed, spec.seed + n as u64 - 1),
        },
        match spec.time_limit_s {
            Some(t) => format!("{t} s"),
            None => "per map: 4 × floor area / (2 × detector range × autonomous speed), at least \
                     300 s (`time_limit_for`)"
                .into(),
        }
    );
    let mut maps: Vec<String> = results.iter().map(|r| r.map.clone()).collect();
    maps.dedup();
    maps.push("all".into());
    let _ = writeln!(
        out,
        "| map | limit, s | strategy | found and stopped | mean time to find, s | mean distance, m | poses chosen |\n|---|---|---|---|---|---|---|"
    );
    for map in &maps {
        for &s in &spec.strategies {
            let runs: Vec<&RunResult> = results
                .iter()
                .filter(|r| r.strategy == s && (map == "all" || &r.map == map))
                .collect();
            let found: Vec<&RunResult> = runs.iter().copied().filter(|r| r.found).collect();
            let times: Vec<f64> = found.iter().filter_map(|r| r.time_s).collect();
            let dist: Vec<f64> = found.iter().map(|r| r.distance_m).collect();
            let poses: usize = runs.iter().map(|r| r.poses).sum();
            // each start has its own reachable floor, and so its own limit
            let lo = runs
                .iter()
                .map(|r| r.time_limit_s)
                .fold(f64::INFINITY, f64::min);
            let hi = runs.iter().map(|r| r.time_limit_s).fold(0.0, f64::max);
            let limit = if map == "all" || runs.is_empty() {
                "–".into()
            } else if hi - lo < 0.5 {
                format!("{lo:.0}")
            } else {
                format!("{lo:.0}–{hi:.0}")
            };
            let _ = writeln!(
                out,
                "| {map} | {limit} | {} | {}/{} ({:.0} %) | {} | {} | {:.1} |",
                strategy_name(s),
                found.len(),
                runs.len(),
                100.0 * found.len() as f64 / runs.len().max(1) as f64,
                mean_ci(&times),
                mean_ci(&dist),
                poses as f64 / runs.len().max(1) as f64,
            );
        }
    }
    if spec.strategies.contains(&Strategy::Pomdp) && spec.strategies.contains(&Strategy::Frontier) {
        let _ = writeln!(
            out,
            "\n## Paired (same map, start, seed and object; pairs both found)\n\n| map | pairs | time: frontier → pomdp, s (Δ, 95 %) | ratio of mean times | geometric-mean ratio (95 %) | distance Δ, m (95 %) |\n|---|---|---|---|---|---|"
        );
        for map in &maps {
            let mut ft = Vec::new();
            let mut pt = Vec::new();
            let mut fd = Vec::new();
            let mut pd = Vec::new();
            for p in results.iter().filter(|r| {
                r.strategy == Strategy::Pomdp && r.found && (map == "all" || &r.map == map)
            }) {
                if let Some(f) = results.iter().find(|r| {
                    r.strategy == Strategy::Frontier
                        && r.found
                        && r.map == p.map
                        && r.start == p.start
                        && r.object == p.object
                }) && let (Some(a), Some(b)) = (f.time_s, p.time_s)
                {
                    ft.push(a);
                    pt.push(b);
                    fd.push(f.distance_m);
                    pd.push(p.distance_m);
                }
            }
            let time = paired::difference(&ft, &pt);
            let rel = paired::relative_difference(&ft, &pt);
            let dist = paired::difference(&fd, &pd);
            let fmt_d = |d: Option<paired::PairedDifference>| match d {
                Some(d) => match d.ci95 {
                    Some((lo, hi)) => format!(
                        "{:.1} → {:.1} ({:+.1} [{lo:+.1}, {hi:+.1}])",
                        d.mean_a, d.mean_b, d.mean_difference
                    ),
                    None => format!("{:.1} → {:.1}", d.mean_a, d.mean_b),
                },
                None => "–".into(),
            };
            let ratio = time
                .map(|d| format!("{:.2}", d.mean_b / d.mean_a))
                .unwrap_or_else(|| "–".into());
            let geo = match rel {
                Some(r) => match r.ci95 {
                    Some((lo, hi)) => {
                        format!("{:.2} [{:.2}, {:.2}]", 1.0 + r.relative, 1.0 + lo, 1.0 + hi)
                    }
                    None => format!("{:.2}", 1.0 + r.relative),
                },
                None => "–".into(),
            };
            let _ = writeln!(
                out,
                "| {map} | {} | {} | {ratio} | {geo} | {} |",
                ft.len(),
                fmt_d(time),
                fmt_d(dist)
            );
        }
    }
    let _ = writeln!(
        out,
        "\n## Runs\n\n| map | start | object | at | strategy | found | time, s | distance, m | poses |\n|---|---|---|---|---|---|---|---|---|"
    );
    for r in results {
        let _ = writeln!(
            out,
            "| {} | {} | {} | ({:.2}, {:.2}) | {} | {} | {} | {:.1} | {} |",
            r.map,
            r.start,
            r.object,
            r.object_at[0],
            r.object_at[1],
            strategy_name(r.strategy),
            if r.found { "yes" } else { "no" },
            r.time_s.map_or("–".into(), |t| format!("{t:.1}")),
            r.distance_m,
            r.poses
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn maps() -> PathBuf {
        // `../shared` beside the repository; unit tests run in `agent/`
        let maps = std::env::var_os("WHEELCHAIR_SHARED_MAPS")
            .map_or_else(|| PathBuf::from("../../shared/maps"), Into::into);
        assert!(maps.is_dir(), "real maps not found at {}", maps.display());
        maps
    }

    fn spec(starts: usize, seed: u64) -> ReportSpec {
        ReportSpec {
            maps: vec![maps().join("aws_small_house")],
            objects: 2,
            starts,
            seed,
            time_limit_s: None,
            threads: 1,
            strategies: vec![Strategy::Pomdp, Strategy::Frontier],
            map_known: false,
            scenarios_dir: None,
        }
    }

    /// What a job runs: its start, object, seed and limit.
    fn what(job: &Job) -> (Pose, [f64; 2], u64, u64, Strategy, usize) {
        (
            job.start,
            job.object_at,
            job.seed,
            job.time_limit_s.to_bits(),
            job.strategy,
            job.object,
        )
    }

    #[test]
    fn a_report_of_two_starts_holds_the_reports_of_two_seeds() {
        let config = Config::default();
        let both = jobs(&spec(2, 1), &config).unwrap_or_else(|e| panic!("{e:#}"));
        let first = jobs(&spec(1, 1), &config).unwrap_or_else(|e| panic!("{e:#}"));
        let second = jobs(&spec(1, 2), &config).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(both.len(), 8);
        let of = |k: usize| -> Vec<_> {
            both.iter()
                .filter(|j| j.start_index == k)
                .map(what)
                .collect()
        };
        assert_eq!(of(0), first.iter().map(what).collect::<Vec<_>>());
        assert_eq!(of(1), second.iter().map(what).collect::<Vec<_>>());
        // two starts, not one drawn twice; and the first start's scenarios keep their names
        assert_ne!(first[0].start, second[0].start);
        assert_eq!(scenario_name(&both[0]), "search-aws_small_house-0-pomdp");
        assert_eq!(
            scenario_name(&both[4]),
            "search-aws_small_house-start1-0-pomdp"
        );
    }

    #[test]
    fn runs_pair_up_within_a_start() {
        let run = |start: usize, strategy: Strategy, time_s: Option<f64>| RunResult {
            map: "m".into(),
            start,
            object: 0,
            strategy,
            object_at: [0.0, 0.0],
            found: time_s.is_some(),
            time_s,
            distance_m: 1.0,
            poses: 1,
            time_limit_s: 300.0,
        };
        let results = [
            run(0, Strategy::Pomdp, Some(10.0)),
            run(0, Strategy::Frontier, Some(20.0)),
            run(1, Strategy::Pomdp, Some(30.0)),
            run(1, Strategy::Frontier, None),
        ];
        let text = report(&spec(2, 1), &results);
        // object 0 of the second start has no frontier find to pair with
        assert!(text.contains("| all | 1 | 20.0 → 10.0 |"), "{text}");
        assert!(text.contains("| m | 300 | pomdp | 2/2 (100 %)"), "{text}");
    }
}
