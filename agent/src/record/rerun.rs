//! The Rerun recording of a run (SPEC §13): an `.rrd` file, a live viewer, or both, written
//! from the same lines as the JSONL recording (put it beside a [`super::JsonlWriter`] in a
//! [`super::Fanout`]).
//!
//! Every recording carries a blueprint ([`blueprint`]): opened in the Rerun viewer, it shows a
//! top-down map of the run (north up), one plot of every goal's belief, the user's commands
//! against the sent ones, the interventions and the events, on the `sim_time` timeline.
//!
//! Timelines: `sim_time` (a duration, the simulator's virtual clock, s; the agent's clock since
//! it started when it drives a robot) and `tick` (the controller's tick number, a sequence);
//! the SDK adds `log_time` (wall clock) by itself. Events and the summary are logged at their
//! own `t` on `sim_time` and at the latest tick.
//!
//! Entities (map frame, metres and radians):
//!
//! | path | archetype | when |
//! | --- | --- | --- |
//! | `world` | `Transform3D`: scale (1, −1, 1) | static |
//! | `world/map` | `Image` (RGB, the dashboard's colours for free, occupied and unknown cells, its top row the grid's last), placed by a `Transform3D` (the grid's origin and cell size) | static |
//! | `world/built_map` | `Image` as `world/map`, the map the chair builds (`[map] known = false`), drawn over the true one | when it changed, at most once a second |
//! | `world/search/belief` | `Image` (RGBA, a colormap of the object belief per block: dark purple unlikely … yellow the likeliest, transparent outside its support, more opaque where likelier) placed as `world/map`, over it (draw order −9) | explore mode, at most once a second, and once when the search ends |
//! | `world/search/next_pose` | `Arrows2D`: the pose the search drives to, labelled with the strategy (empty when none) | with `world/search/belief` |
//! | `world/search/given_up` | `Points2D`: the poses given up, grey | with `world/search/belief` |
//! | `world/search/object` | `Points2D`: the object's estimated position, labelled with its belief (empty until found) | with `world/search/belief` |
//! | `world/chair` | `Transform3D` (chair pose) | every tick |
//! | `world/chair/footprint` | `LineStrips2D` (unpadded footprint, chair frame) | static |
//! | `world/goals` | `Points2D` with the goal ids as labels | start, and when the goals change |
//! | `world/emergency/simulated` | `LineStrips2D`: footprints at the forward-simulated poses | every tick |
//! | `world/emergency/safe_pose` | `LineStrips2D`: footprint at the safe pose, green | every tick (empty when none) |
//! | `world/emergency/collision_pose` | `LineStrips2D`: footprint at the first pose in collision, red | every tick (empty when none) |
//! | `world/laser` | `Points2D`: the returns, in the map frame | ticks with a scan |
//! | `world/pedestrians` | `Points2D` with radii | every tick, when there are any |
//! | `world/path` | `LineStrips2D`: the path the chair plans (SPEC §11 `path`), labelled with its goal and kind | at the path rate (empty when none) |
//! | `belief/<goal id>` | `Scalars` (nothing while indeterminate) | every tick |
//! | `search/p_max` | `Scalars`: the object belief of the likeliest block of `world/search/belief` | with `world/search/belief` |
//! | `cmd/{user,assisted,safe}/{v,w}` | `Scalars`, m/s and rad/s | every tick |
//! | `velocity/{v,w}`, `joystick/{forward,turn}` | `Scalars` | every tick |
//! | `safety/clearance_m`, `safety/intervention` (0 none, 1 slow, 2 stop) | `Scalars` | every tick |
//! | `events` | `TextLog`, one line per event and the summary | as they happen |
//!
//! Why 2D archetypes under a mirror: the map is a plane, and the viewer's 2D view shows it
//! flat and top-down, where its 3D view shows a small tilted plane. But the 2D view draws y
//! downwards (image convention, and it ignores `ViewCoordinates`), which would put north at the
//! bottom and turn left turns into right turns; the static `Transform3D` at `world` mirrors y,
//! so that everything under it is logged in the map frame (y up) and drawn north up, as the
//! dashboard draws it. (The viewer's hover read-outs are in the view's frame: y negated.) The
//! `GridMap` archetype of earlier recordings is drawn by the 3D view only, so the map is an
//! image instead.
//!
//! Errors of the SDK come back as `io::Error`s, as a [`Recorder`]'s do.

pub mod blueprint;

use std::io;
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::time::Duration;

use nalgebra::{Point2, Rotation2, Vector2};
use rerun::components::Radius;
use rerun::datatypes::Angle;
use rerun::external::re_uri;
use rerun::log::ChunkBatcherConfig;
use rerun::sink::{FileSink, GrpcSink, LogSink};
use rerun::{
    Arrows2D, Image, LineStrips2D, Points2D, RecordingStream, RecordingStreamBuilder, Rgba32,
    RotationAxisAngle, Scalars, SeriesLines, TextLog, Transform3D,
};
use wheelchair_core::controller::{PathKind, PlannedPath};
use wheelchair_core::geometry::Pose;
use wheelchair_core::goals::Goal;
use wheelchair_core::map::{GridGeometry, OccupancyGrid};
use wheelchair_core::search::SearchSnapshot;
use wheelchair_core::sensing::scan::LaserScan;
use wheelchair_schemas::{EventRecord, InterventionKind, SummaryRecord, TickRecord};

use super::{Recorder, RerunSinks, TickScene, WorldView};

/// The application id the viewer groups our recordings under.
pub const APPLICATION_ID: &str = "wheelchair";

/// The longest [`RerunRecorder::finish`] waits for the data to reach the file or the viewer.
pub const FLUSH_TIMEOUT: Duration = Duration::from_secs(30);

/// How often [`crate::sim::Simulator::run`] hands the recorder the planned path: the default
/// `path_hz` of `[telemetry]`, the rate at which the agent publishes it (and hands it to its
/// recorder, whatever `path_hz` says).
pub const PATH_RATE_HZ: f64 = 10.0;

/// Batching for a file only: the SDK's default cuts a chunk per entity every 200 ms of wall
/// clock, which for a simulation running many times faster than real time means many small
/// chunks; cutting them by size only (2 MiB) makes the `.rrd` about half as large. A live
/// viewer keeps the SDK's low-latency batching.
const FILE_BATCHING: ChunkBatcherConfig = ChunkBatcherConfig {
    flush_tick: Duration::MAX,
    ..ChunkBatcherConfig::DEFAULT
};

/// How long [`RerunRecorder::create`] tries to reach a viewer before giving up.
const VIEWER_CONNECT_TIMEOUT: Duration = Duration::from_secs(2);

const GREEN: Rgba32 = Rgba32::from_rgb(40, 200, 60);
const RED: Rgba32 = Rgba32::from_rgb(230, 40, 40);
const AMBER: Rgba32 = Rgba32::from_rgb(240, 170, 30);
const BLUE: Rgba32 = Rgba32::from_rgb(60, 120, 230);
const GREY: Rgba32 = Rgba32::from_rgb(150, 150, 150);
/// the dashboard's colour of the planned path
const PURPLE: Rgba32 = Rgba32::from_rgb(130, 80, 223);
/// the search's next pose (the dashboard's colour of it)
const MAGENTA: Rgba32 = Rgba32::from_rgb(214, 51, 132);

/// The map's cells as the dashboard draws them: free, occupied (65 and above), unknown.
const MAP_FREE: [u8; 3] = [250, 251, 252];
const MAP_OCCUPIED: [u8; 3] = [45, 54, 64];
const MAP_UNKNOWN: [u8; 3] = [201, 206, 212];
/// The occupancy from which a cell is drawn occupied (the dashboard's threshold).
const MAP_OCCUPIED_FROM: i8 = 65;

/// Line width of drawn footprints, UI points (the same on screen at any zoom).
const FOOTPRINT_LINE_RADIUS_PT: f32 = 1.0;
/// Line width of the planned path, UI points.
const PATH_LINE_RADIUS_PT: f32 = 2.0;
/// Size of a laser return, m.
const LASER_POINT_RADIUS_M: f32 = 0.02;
/// Size of a goal marker, m.
const GOAL_POINT_RADIUS_M: f32 = 0.08;
/// Length of the search's next-pose arrow, m.
const NEXT_POSE_ARROW_M: f64 = 0.8;
/// Draw order of the belief image: over the maps (images draw at −10), under lines and points.
const BELIEF_DRAW_ORDER: f32 = -9.0;

/// Draws a run into a Rerun recording stream (see the module docs for what goes where).
#[derive(Debug)]
pub struct RerunRecorder {
    stream: RecordingStream,
    /// the unpadded footprint as a closed polygon in the chair frame
    footprint_in_chair: Vec<Point2<f64>>,
    /// the goal ids that have a belief series, so each gets its style once
    belief_series: Vec<String>,
    /// the tick of the latest tick line (events are logged at it)
    last_tick: u64,
    /// whether `search/p_max` has its series style
    search_series: bool,
}

impl RerunRecorder {
    /// Opens the sinks and sends the review layout ([`blueprint::review`]) first, so that the
    /// file or the viewer opens on it. `recording_name` names the recording in the viewer
    /// (the scenario).
    pub fn create(sinks: &RerunSinks, recording_name: &str) -> io::Result<Self> {
        let mut outputs: Vec<Box<dyn LogSink>> = Vec::new();
        if let Some(path) = &sinks.rrd {
            outputs.push(Box::new(FileSink::new(path).map_err(|e| {
                io::Error::other(format!("{}: cannot create the .rrd: {e}", path.display()))
            })?));
        }
        if let Some(url) = &sinks.connect_url {
            let uri: re_uri::ProxyUri = url.parse().map_err(|e| {
                io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!(
                        "{url:?}: not a Rerun viewer address (rerun+http://HOST:PORT/proxy): {e}"
                    ),
                )
            })?;
            check_listening(&uri, url)?;
            outputs.push(Box::new(GrpcSink::new(uri)));
        }
        let mut builder = RecordingStreamBuilder::new(APPLICATION_ID)
            .recording_name(recording_name)
            .with_blueprint(blueprint::review());
        if sinks.connect_url.is_none() {
            builder = builder.batcher_config(FILE_BATCHING);
        }
        let stream = builder.set_sinks(outputs).map_err(io::Error::other)?;
        Ok(Self::with_stream(stream))
    }

    /// Draws into a stream made elsewhere (tests use a memory sink); sends no blueprint.
    pub fn with_stream(stream: RecordingStream) -> Self {
        Self {
            stream,
            footprint_in_chair: Vec::new(),
            belief_series: Vec::new(),
            last_tick: 0,
            search_series: false,
        }
    }

    /// Waits until everything logged reached the sinks (at most [`FLUSH_TIMEOUT`]).
    pub fn finish(self) -> io::Result<()> {
        self.stream
            .flush_with_timeout(FLUSH_TIMEOUT)
            .map_err(io::Error::other)
    }

    fn set_time(&self, t_s: f64, tick: u64) {
        self.stream.set_duration_secs("sim_time", t_s);
        self.stream
            .set_time_sequence("tick", i64::try_from(tick).unwrap_or(i64::MAX));
    }

    fn log(&self, path: &str, archetype: &impl rerun::AsComponents) -> io::Result<()> {
        self.stream.log(path, archetype).map_err(io::Error::other)
    }

    fn log_static(&self, path: &str, archetype: &impl rerun::AsComponents) -> io::Result<()> {
        self.stream
            .log_static(path, archetype)
            .map_err(io::Error::other)
    }

    fn scalar(&self, path: &str, value: f64) -> io::Result<()> {
        self.log(path, &Scalars::single(value))
    }

    /// The footprint at `pose` as one closed strip in the map frame.
    fn footprint_at(&self, pose: &Pose) -> Vec<[f32; 2]> {
        let (sin, cos) = pose.theta.sin_cos();
        closed(&self.footprint_in_chair)
            .map(|p| {
                to_plane(Point2::new(
                    pose.x + cos * p.x - sin * p.y,
                    pose.y + sin * p.x + cos * p.y,
                ))
            })
            .collect()
    }

    fn log_footprint(&self, path: &str, pose: Option<[f64; 3]>, color: Rgba32) -> io::Result<()> {
        let strips: Vec<Vec<[f32; 2]>> = pose
            .map(|[x, y, theta]| self.footprint_at(&Pose::new(x, y, theta)))
            .into_iter()
            .collect();
        self.log(
            path,
            &LineStrips2D::new(strips)
                .with_colors([color])
                .with_radii([Radius::new_ui_points(FOOTPRINT_LINE_RADIUS_PT)]),
        )
    }

    fn log_goals(&self, goals: &[Goal]) -> io::Result<()> {
        self.log(
            "world/goals",
            &Points2D::new(
                goals
                    .iter()
                    .map(|g| to_plane(Point2::new(g.pose.x, g.pose.y))),
            )
            .with_labels(goals.iter().map(|g| g.id.clone()))
            .with_radii([GOAL_POINT_RADIUS_M])
            .with_colors([BLUE])
            .with_show_labels(true),
        )
    }

    /// Explore mode's search: the belief as a heat map over the map, the next pose, the poses
    /// given up and the object once found.
    fn log_search(&mut self, search: &SearchSnapshot) -> io::Result<()> {
        let g = search.belief.geometry;
        let too_big = |_| io::Error::other(format!("belief of {}×{} blocks", g.width, g.height));
        let width = u32::try_from(g.width).map_err(too_big)?;
        let height = u32::try_from(g.height).map_err(too_big)?;
        let image = Image::from_rgba32(
            belief_rgba_top_row_first(&search.belief.heat_bytes(), g.width),
            [width, height],
        )
        .with_draw_order(BELIEF_DRAW_ORDER);
        self.log("world/search/belief", &grid_placement(&g))?;
        self.log("world/search/belief", &image)?;
        if !self.search_series {
            self.log_series_style("search/p_max", "object belief, likeliest block", None)?;
            self.search_series = true;
        }
        self.scalar("search/p_max", search.belief.max_probability())?;
        let strategy = serde_json::to_value(search.strategy)
            .ok()
            .and_then(|v| v.as_str().map(str::to_owned))
            .unwrap_or_default();
        let next: Vec<Pose> = search.next_pose.into_iter().collect();
        self.log(
            "world/search/next_pose",
            &Arrows2D::from_vectors(next.iter().map(|p| {
                [
                    (NEXT_POSE_ARROW_M * p.theta.cos()) as f32,
                    (NEXT_POSE_ARROW_M * p.theta.sin()) as f32,
                ]
            }))
            .with_origins(next.iter().map(|p| to_plane(p.position())))
            .with_labels(next.iter().map(|_| format!("next pose ({strategy})")))
            .with_colors([MAGENTA])
            .with_radii([Radius::new_ui_points(PATH_LINE_RADIUS_PT)])
            .with_show_labels(true),
        )?;
        self.log(
            "world/search/given_up",
            &Points2D::new(search.given_up.iter().copied().map(to_plane))
                .with_radii([GOAL_POINT_RADIUS_M])
                .with_colors([GREY]),
        )?;
        let found: Vec<_> = search.found.into_iter().collect();
        self.log(
            "world/search/object",
            &Points2D::new(found.iter().map(|f| to_plane(f.object)))
                .with_labels(
                    found
                        .iter()
                        .map(|f| format!("object found (belief {:.2})", f.belief)),
                )
                .with_radii([2.0 * GOAL_POINT_RADIUS_M])
                .with_colors([GREEN])
                .with_show_labels(true),
        )
    }

    fn log_series_style(&self, path: &str, name: &str, color: Option<Rgba32>) -> io::Result<()> {
        let mut style = SeriesLines::new().with_names([name]);
        if let Some(color) = color {
            style = style.with_colors([color]);
        }
        self.log_static(path, &style)
    }
}

impl Recorder for RerunRecorder {
    /// Tick lines without a scene (a recorder that is not driven by the simulator): the pose,
    /// the emergency poses and the scalars.
    fn tick(&mut self, record: &TickRecord) -> io::Result<()> {
        self.tick_with(record, &TickScene::default())
    }

    fn event(&mut self, record: &EventRecord) -> io::Result<()> {
        self.set_time(record.t, self.last_tick);
        let (name, details) = event_text(record);
        let level = match name.as_str() {
            "collision" => "ERROR",
            "intervention" | "watchdog" | "fault_start" | "request_rejected"
            | "goal_indeterminate" => "WARN",
            _ => "INFO",
        };
        self.log(
            "events",
            &TextLog::new(format!("{name} {details}")).with_level(level),
        )
    }

    fn summary(&mut self, record: &SummaryRecord) -> io::Result<()> {
        let text = serde_json::to_string(&record.summary).map_err(io::Error::other)?;
        self.set_time(record.summary.time_s, self.last_tick);
        self.log(
            "events",
            &TextLog::new(format!("summary {text}")).with_level("INFO"),
        )
    }

    fn world(&mut self, world: &WorldView<'_>) -> io::Result<()> {
        self.footprint_in_chair = world.footprint_in_chair.to_vec();
        self.log_static("world", &Transform3D::from_scale([1.0, -1.0, 1.0]))?;
        let (image, placement) = map_image(world.grid)?;
        self.log_static("world/map", &placement)?;
        self.log_static("world/map", &image)?;
        let outline: Vec<[f32; 2]> = closed(&self.footprint_in_chair).map(to_plane).collect();
        self.log_static(
            "world/chair/footprint",
            &LineStrips2D::new([outline])
                .with_colors([BLUE])
                .with_radii([Radius::new_ui_points(FOOTPRINT_LINE_RADIUS_PT)]),
        )?;
        for (path, name, color) in [
            ("cmd/user/v", "user v (m/s)", Some(BLUE)),
            ("cmd/user/w", "user w (rad/s)", Some(BLUE)),
            ("cmd/assisted/v", "assisted v (m/s)", Some(AMBER)),
            ("cmd/assisted/w", "assisted w (rad/s)", Some(AMBER)),
            ("cmd/safe/v", "sent v (m/s)", Some(GREEN)),
            ("cmd/safe/w", "sent w (rad/s)", Some(GREEN)),
            ("velocity/v", "velocity v (m/s)", None),
            ("velocity/w", "velocity w (rad/s)", None),
            ("joystick/forward", "joystick forward", None),
            ("joystick/turn", "joystick turn", None),
            ("safety/clearance_m", "clearance (m)", None),
            (
                "safety/intervention",
                "intervention (0 none, 1 slow, 2 stop)",
                Some(RED),
            ),
        ] {
            self.log_series_style(path, name, color)?;
        }
        self.set_time(0.0, 0);
        self.log_goals(world.goals)
    }

    fn tick_with(&mut self, record: &TickRecord, scene: &TickScene) -> io::Result<()> {
        self.last_tick = record.tick;
        self.set_time(record.t, record.tick);

        if let Some(built) = &scene.built_map {
            let (image, placement) = map_image(built)?;
            self.log("world/built_map", &placement)?;
            self.log("world/built_map", &image)?;
        }
        if let Some(search) = &scene.search {
            self.log_search(search)?;
        }
        let [x, y, theta] = record.pose;
        self.log(
            "world/chair",
            &Transform3D::from_translation_rotation(
                [x as f32, y as f32, 0.0],
                RotationAxisAngle::new([0.0, 0.0, 1.0], Angle::from_radians(theta as f32)),
            ),
        )?;
        let simulated: Vec<Vec<[f32; 2]>> = scene
            .simulated
            .iter()
            .map(|p| self.footprint_at(p))
            .collect();
        self.log(
            "world/emergency/simulated",
            &LineStrips2D::new(simulated)
                .with_colors([AMBER])
                .with_radii([Radius::new_ui_points(FOOTPRINT_LINE_RADIUS_PT * 0.5)]),
        )?;
        self.log_footprint("world/emergency/safe_pose", record.safe_pose, GREEN)?;
        self.log_footprint("world/emergency/collision_pose", record.collision_pose, RED)?;
        if let Some(scan) = &scene.scan {
            self.log(
                "world/laser",
                &Points2D::new(laser_points(scan))
                    .with_radii([LASER_POINT_RADIUS_M])
                    .with_colors([RED]),
            )?;
        }
        if !scene.pedestrians.is_empty() {
            self.log(
                "world/pedestrians",
                &Points2D::new(scene.pedestrians.iter().map(|d| to_plane(d.centre)))
                    .with_radii(scene.pedestrians.iter().map(|d| d.radius_m as f32))
                    .with_colors([GREY]),
            )?;
        }
        if let Some(goals) = &scene.goals {
            self.log_goals(goals)?;
        }

        for (id, probability) in &record.belief {
            let path = format!("belief/{id}");
            if !self.belief_series.contains(id) {
                self.log_series_style(&path, &format!("P({id})"), None)?;
                self.belief_series.push(id.clone());
            }
            if let Some(p) = probability {
                self.scalar(&path, *p)?;
            }
        }
        for (prefix, [v, w]) in [
            ("cmd/user", record.cmd_user),
            ("cmd/assisted", record.cmd_assisted),
            ("cmd/safe", record.cmd_safe),
            ("velocity", record.velocity),
        ] {
            self.scalar(&format!("{prefix}/v"), v)?;
            self.scalar(&format!("{prefix}/w"), w)?;
        }
        self.scalar("joystick/forward", record.joystick[0])?;
        self.scalar("joystick/turn", record.joystick[1])?;
        self.scalar("safety/clearance_m", record.clearance_m)?;
        self.scalar(
            "safety/intervention",
            match record.intervention {
                InterventionKind::None => 0.0,
                InterventionKind::Slow => 1.0,
                InterventionKind::Stop => 2.0,
            },
        )
    }

    fn path_rate_hz(&self) -> Option<f64> {
        Some(PATH_RATE_HZ)
    }

    /// The planned path as one strip labelled "goal (predicted)" or "goal (followed)"; no
    /// path clears the strip.
    fn path(&mut self, t: f64, tick: u64, path: Option<&PlannedPath>) -> io::Result<()> {
        self.set_time(t, tick);
        let strips: Vec<Vec<[f32; 2]>> = path
            .map(|p| p.path.points.iter().copied().map(to_plane).collect())
            .into_iter()
            .collect();
        let labels: Vec<String> = path
            .map(|p| {
                let kind = match p.kind {
                    PathKind::Predicted => "predicted",
                    PathKind::Followed => "followed",
                };
                format!("{} ({kind})", p.goal)
            })
            .into_iter()
            .collect();
        self.log(
            "world/path",
            &LineStrips2D::new(strips)
                .with_labels(labels)
                .with_colors([PURPLE])
                .with_radii([Radius::new_ui_points(PATH_LINE_RADIUS_PT)]),
        )
    }
}

/// Fails unless something accepts TCP connections at the viewer's address. The SDK's gRPC sink
/// retries forever and, once its queue is full, blocks the logging thread, so a run streaming
/// to a viewer that is not there would stall instead of failing.
fn check_listening(uri: &re_uri::ProxyUri, url: &str) -> io::Result<()> {
    let host = uri.origin.host.to_string();
    let host = host.trim_start_matches('[').trim_end_matches(']');
    let addresses: Vec<SocketAddr> = (host, uri.origin.port).to_socket_addrs()?.collect();
    let reachable = addresses
        .iter()
        .any(|address| TcpStream::connect_timeout(address, VIEWER_CONNECT_TIMEOUT).is_ok());
    if reachable {
        Ok(())
    } else {
        Err(io::Error::new(
            io::ErrorKind::ConnectionRefused,
            format!(
                "no Rerun viewer at {url} (start one with `rerun`, or `rerun --serve-grpc` \
                 to buffer for a later viewer)"
            ),
        ))
    }
}

/// The polygon's vertices with the first repeated at the end.
fn closed(vertices: &[Point2<f64>]) -> impl Iterator<Item = Point2<f64>> + '_ {
    vertices.iter().chain(vertices.first()).copied()
}

/// A point of the map frame as the 2D archetypes take it (the mirror at `world` turns it
/// north up on screen).
fn to_plane(p: Point2<f64>) -> [f32; 2] {
    [p.x as f32, p.y as f32]
}

/// The returns of a scan in the map frame (beams without a hit are left out).
fn laser_points(scan: &LaserScan) -> Vec<[f32; 2]> {
    let sensor = scan.sensor_pose;
    scan.ranges
        .iter()
        .enumerate()
        .filter(|(_, r)| scan.is_hit(**r))
        .map(|(i, r)| {
            let bearing_rad = sensor.theta + scan.beam_angle(i);
            to_plane(Point2::new(
                sensor.x + r * bearing_rad.cos(),
                sensor.y + r * bearing_rad.sin(),
            ))
        })
        .collect()
}

/// The occupancy grid as an RGB image in the dashboard's colours, its row 0 the grid's top
/// row (its last), and the transform that lays it on the map frame: image pixel (u, v), v
/// counted downwards, covers the cell of column u and row `height − 1 − v`, i.e. the map
/// point origin + R(θ)·(u·res, (height − v)·res) — a scale (res, −res) after a translation to
/// the grid's top-left corner.
fn map_image(grid: &OccupancyGrid) -> io::Result<(Image, Transform3D)> {
    let g = grid.geometry;
    let too_big = |_| {
        io::Error::other(format!(
            "map of {}×{} cells is too large",
            g.width, g.height
        ))
    };
    let width = u32::try_from(g.width).map_err(too_big)?;
    let height = u32::try_from(g.height).map_err(too_big)?;
    let image = Image::from_rgb24(grid_rgb_top_row_first(grid), [width, height]);
    Ok((image, grid_placement(&g)))
}

/// The transform that lays an image of grid `g` (its top row the grid's last) on the map frame.
fn grid_placement(g: &GridGeometry) -> Transform3D {
    let res = g.resolution_m;
    let top_left = map_top_left(g);
    Transform3D::from_translation_rotation_scale(
        [top_left.x as f32, top_left.y as f32, 0.0],
        RotationAxisAngle::new([0.0, 0.0, 1.0], Angle::from_radians(g.origin.theta as f32)),
        [res as f32, -(res as f32), 1.0],
    )
}

/// The belief's bytes (`BeliefSnapshot::heat_bytes`: 0..=254 linear in p / p_max, 255 outside
/// the support) as RGBA pixels through [`heat_color`], the top row (the grid's last) first.
fn belief_rgba_top_row_first(bytes: &[u8], width: usize) -> Vec<u8> {
    let mut rgba = Vec::with_capacity(bytes.len() * 4);
    for row in bytes.chunks(width.max(1)).rev() {
        for &v in row {
            rgba.extend(heat_color(v));
        }
    }
    rgba
}

/// A colormap of the belief (inferno-like: dark purple, red, orange, yellow), more opaque where
/// likelier; transparent for 255 (outside the support).
fn heat_color(v: u8) -> [u8; 4] {
    const STOPS: [[f64; 3]; 5] = [
        [40.0, 11.0, 84.0],
        [120.0, 28.0, 109.0],
        [200.0, 60.0, 70.0],
        [245.0, 140.0, 30.0],
        [250.0, 230.0, 90.0],
    ];
    if v == 255 {
        return [0, 0, 0, 0];
    }
    let x = f64::from(v) / 254.0 * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let c = |k: usize| (STOPS[i][k] + f * (STOPS[i + 1][k] - STOPS[i][k])).round() as u8;
    let alpha = (70.0 + 150.0 * f64::from(v) / 254.0).round() as u8;
    [c(0), c(1), c(2), alpha]
}

/// The map point of the grid's top-left corner (the far corner of its last row's first cell):
/// the origin plus the grid's height along its rotated y axis.
fn map_top_left(g: &GridGeometry) -> Vector2<f64> {
    Vector2::new(g.origin.x, g.origin.y)
        + Rotation2::new(g.origin.theta) * Vector2::new(0.0, g.height as f64 * g.resolution_m)
}

/// The cells as RGB pixels in the dashboard's colours (unknown: any negative value), the
/// grid's top row (its last) first, as images are stored.
fn grid_rgb_top_row_first(grid: &OccupancyGrid) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(grid.data.len() * 3);
    for row in grid.data.chunks(grid.geometry.width.max(1)).rev() {
        for &v in row {
            bytes.extend(match v {
                ..0 => MAP_UNKNOWN,
                MAP_OCCUPIED_FROM.. => MAP_OCCUPIED,
                _ => MAP_FREE,
            });
        }
    }
    bytes
}

/// An event as its name and its other fields (JSON).
fn event_text(record: &EventRecord) -> (String, String) {
    let mut value = match serde_json::to_value(&record.kind) {
        Ok(value) => value,
        Err(e) => return ("unprintable".into(), e.to_string()),
    };
    let name = value
        .as_object_mut()
        .and_then(|fields| fields.remove("event"))
        .and_then(|name| name.as_str().map(str::to_owned))
        .unwrap_or_else(|| "event".into());
    (name, value.to_string())
}

#[cfg(test)]
mod tests;
