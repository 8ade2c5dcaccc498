//! Recordings of runs: where tick, event and summary lines go.

pub mod events;
pub mod jsonl;
pub mod metrics;
#[cfg(feature = "rerun")]
pub mod rerun;
#[cfg(not(feature = "rerun"))]
mod without_rerun;

use std::io;
use std::path::PathBuf;

use nalgebra::Point2;
use wheelchair_core::controller::PlannedPath;
use wheelchair_core::geometry::Pose;
use wheelchair_core::goals::Goal;
use wheelchair_core::map::OccupancyGrid;
use wheelchair_core::sensing::scan::LaserScan;
use wheelchair_schemas::{EventRecord, RecordLine, SummaryRecord, TickRecord};

use crate::sim::pedestrians::Disc;

#[cfg(feature = "rerun")]
pub use self::rerun::RerunRecorder;
#[cfg(not(feature = "rerun"))]
pub use self::without_rerun::RerunRecorder;
pub use jsonl::JsonlWriter;

/// Where a Rerun recording goes.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RerunSinks {
    /// an `.rrd` file to write
    pub rrd: Option<PathBuf>,
    /// a viewer to stream to, as `rerun+http://HOST:PORT/proxy` (what `rerun` prints when it
    /// starts; the default viewer listens on `rerun+http://127.0.0.1:9876/proxy`)
    pub connect_url: Option<String>,
}

impl RerunSinks {
    pub fn is_empty(&self) -> bool {
        self.rrd.is_none() && self.connect_url.is_none()
    }

    /// Why a build without the `rerun` feature refuses these sinks, naming the flag asked.
    pub fn unsupported(&self) -> io::Error {
        let asked = match (&self.rrd, &self.connect_url) {
            (Some(path), _) => format!("--rrd {}", path.display()),
            (None, Some(url)) => format!("--rerun-connect {url}"),
            (None, None) => "a Rerun recording".to_owned(),
        };
        io::Error::new(
            io::ErrorKind::Unsupported,
            format!(
                "{asked}: this build of `wheelchair` has no Rerun recording (built without the \
                 `rerun` cargo feature); rebuild it with default features, or record JSONL only"
            ),
        )
    }
}

/// A destination for the lines of a run, in order.
///
/// The lines are what the JSONL recording holds. Recorders that draw the run (Rerun) also want
/// the world the lines happen in; they override [`Recorder::world`] and [`Recorder::tick_with`],
/// whose defaults ignore it, so line-only recorders implement just the three line methods.
pub trait Recorder {
    fn tick(&mut self, record: &TickRecord) -> io::Result<()>;
    fn event(&mut self, record: &EventRecord) -> io::Result<()>;
    fn summary(&mut self, record: &SummaryRecord) -> io::Result<()>;

    /// The static world of the run, once, before the first line.
    fn world(&mut self, world: &WorldView<'_>) -> io::Result<()> {
        let _ = world;
        Ok(())
    }

    /// A tick line with what the simulator saw beside it; records the line by default.
    fn tick_with(&mut self, record: &TickRecord, scene: &TickScene) -> io::Result<()> {
        let _ = scene;
        self.tick(record)
    }

    /// How often a caller that reads the planned path down the fields
    /// ([`crate::sim::Simulator::run`]) should hand it to [`Recorder::path`], Hz; `None`, the
    /// default, for recorders that do not draw it (reading a whole path costs more than a tick
    /// needs, so nobody reads it for a recorder that would drop it).
    fn path_rate_hz(&self) -> Option<f64> {
        None
    }

    /// The path the chair plans at tick `tick`, time `t` (SPEC §11 `path`), `None` when it has
    /// none; ignored by default.
    fn path(&mut self, t: f64, tick: u64, path: Option<&PlannedPath>) -> io::Result<()> {
        let _ = (t, tick, path);
        Ok(())
    }
}

/// What does not change during a run, for recorders that draw it.
#[derive(Debug, Clone, Copy)]
pub struct WorldView<'a> {
    /// the scenario's name
    pub scenario: &'a str,
    /// the map the chair drives on (and the controller plans on)
    pub grid: &'a OccupancyGrid,
    /// the unpadded footprint's vertices in the chair frame, m, in order around the polygon
    pub footprint_in_chair: &'a [Point2<f64>],
    /// the goals at the start
    pub goals: &'a [Goal],
}

/// What one tick saw beyond its tick line, for recorders that draw it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TickScene {
    /// the emergency layer's forward-simulated poses of the incoming command, decimated
    pub simulated: Vec<Pose>,
    /// the scan the controller was given on this tick, if one arrived
    pub scan: Option<LaserScan>,
    /// the pedestrians at the tick's time
    pub pedestrians: Vec<Disc>,
    /// the goal set after this tick, when it changed on this tick
    pub goals: Option<Vec<Goal>>,
    /// the map the chair is building (`[map] known = false`), after this tick: when it changed,
    /// at most once per [`crate::sim::BUILT_MAP_PERIOD_S`]
    pub built_map: Option<wheelchair_core::map::OccupancyGrid>,
    /// explore mode's search (belief per block, next pose, find), after this tick: at most
    /// once per [`crate::sim::SEARCH_SNAPSHOT_PERIOD_S`] while searching, and once when it ends
    pub search: Option<std::sync::Arc<wheelchair_core::search::SearchSnapshot>>,
}

/// Sends every line to two recorders, `first` then `second` (a JSONL file and a Rerun
/// recording of the same run).
#[derive(Debug)]
pub struct Fanout<A, B> {
    pub first: A,
    pub second: B,
}

impl<A: Recorder, B: Recorder> Recorder for Fanout<A, B> {
    fn tick(&mut self, record: &TickRecord) -> io::Result<()> {
        self.first.tick(record)?;
        self.second.tick(record)
    }

    fn event(&mut self, record: &EventRecord) -> io::Result<()> {
        self.first.event(record)?;
        self.second.event(record)
    }

    fn summary(&mut self, record: &SummaryRecord) -> io::Result<()> {
        self.first.summary(record)?;
        self.second.summary(record)
    }

    fn world(&mut self, world: &WorldView<'_>) -> io::Result<()> {
        self.first.world(world)?;
        self.second.world(world)
    }

    fn tick_with(&mut self, record: &TickRecord, scene: &TickScene) -> io::Result<()> {
        self.first.tick_with(record, scene)?;
        self.second.tick_with(record, scene)
    }

    /// The faster of the two rates.
    fn path_rate_hz(&self) -> Option<f64> {
        match (self.first.path_rate_hz(), self.second.path_rate_hz()) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        }
    }

    fn path(&mut self, t: f64, tick: u64, path: Option<&PlannedPath>) -> io::Result<()> {
        self.first.path(t, tick, path)?;
        self.second.path(t, tick, path)
    }
}

/// Keeps every line in memory (tests, tools).
#[derive(Debug, Default)]
pub struct MemoryRecorder {
    pub lines: Vec<RecordLine>,
}

impl MemoryRecorder {
    pub fn ticks(&self) -> impl Iterator<Item = &TickRecord> {
        self.lines.iter().filter_map(|l| match l {
            RecordLine::Tick(t) => Some(t.as_ref()),
            _ => None,
        })
    }

    pub fn events(&self) -> impl Iterator<Item = &EventRecord> {
        self.lines.iter().filter_map(|l| match l {
            RecordLine::Event(e) => Some(e),
            _ => None,
        })
    }
}

impl Recorder for MemoryRecorder {
    fn tick(&mut self, record: &TickRecord) -> io::Result<()> {
        self.lines.push(RecordLine::Tick(Box::new(record.clone())));
        Ok(())
    }

    fn event(&mut self, record: &EventRecord) -> io::Result<()> {
        self.lines.push(RecordLine::Event(record.clone()));
        Ok(())
    }

    fn summary(&mut self, record: &SummaryRecord) -> io::Result<()> {
        self.lines.push(RecordLine::Summary(record.clone()));
        Ok(())
    }
}

/// An optional recorder: `None` drops every line.
impl<R: Recorder> Recorder for Option<R> {
    fn tick(&mut self, record: &TickRecord) -> io::Result<()> {
        self.as_mut().map_or(Ok(()), |r| r.tick(record))
    }

    fn event(&mut self, record: &EventRecord) -> io::Result<()> {
        self.as_mut().map_or(Ok(()), |r| r.event(record))
    }

    fn summary(&mut self, record: &SummaryRecord) -> io::Result<()> {
        self.as_mut().map_or(Ok(()), |r| r.summary(record))
    }

    fn world(&mut self, world: &WorldView<'_>) -> io::Result<()> {
        self.as_mut().map_or(Ok(()), |r| r.world(world))
    }

    fn tick_with(&mut self, record: &TickRecord, scene: &TickScene) -> io::Result<()> {
        self.as_mut().map_or(Ok(()), |r| r.tick_with(record, scene))
    }

    fn path_rate_hz(&self) -> Option<f64> {
        self.as_ref().and_then(Recorder::path_rate_hz)
    }

    fn path(&mut self, t: f64, tick: u64, path: Option<&PlannedPath>) -> io::Result<()> {
        self.as_mut().map_or(Ok(()), |r| r.path(t, tick, path))
    }
}

/// Drops every line (benchmarks).
#[derive(Debug, Default, Clone, Copy)]
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn tick(&mut self, _: &TickRecord) -> io::Result<()> {
        Ok(())
    }

    fn event(&mut self, _: &EventRecord) -> io::Result<()> {
        Ok(())
    }

    fn summary(&mut self, _: &SummaryRecord) -> io::Result<()> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_build_without_rerun_names_the_flag_it_refuses() {
        let rrd = RerunSinks {
            rrd: Some(PathBuf::from("out/run.rrd")),
            connect_url: None,
        };
        let e = rrd.unsupported();
        assert_eq!(e.kind(), io::ErrorKind::Unsupported);
        let text = e.to_string();
        assert!(
            text.starts_with("--rrd out/run.rrd:") && text.contains("`rerun` cargo feature"),
            "{text}"
        );
        let viewer = RerunSinks {
            rrd: None,
            connect_url: Some("rerun+http://127.0.0.1:9876/proxy".into()),
        };
        assert!(
            viewer
                .unsupported()
                .to_string()
                .starts_with("--rerun-connect rerun+http://127.0.0.1:9876/proxy:")
        );
    }
}
