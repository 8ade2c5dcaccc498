//! The fuzz targets: each parser of outside data, driven the way the outside reaches it.

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use wheelchair_agent::bus::requests::{self, ControlKind};
use wheelchair_agent::config_file::ConfigSource;
use wheelchair_agent::runtime::inputs::input_channels;
use wheelchair_agent::runtime::planner::PlannerThread;
use wheelchair_agent::runtime::tick::AgentTick;
use wheelchair_agent::scenario::Scenario;
use wheelchair_agent::sim::ControlTick;
use wheelchair_core::config::{Config, RawConfig};
use wheelchair_core::controller::{Controller, Inputs};
use wheelchair_core::geometry::{Pose, Twist};
use wheelchair_core::map::map_server::MapMetadata;
use wheelchair_core::map::{GridGeometry, OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OccupancyGrid};
use wheelchair_core::refusal::shorten;
use wheelchair_tests::repo_root;

use super::harness::{Outcome, Target};

fn target(
    name: &'static str,
    seeds: Vec<Vec<u8>>,
    tokens: &[&str],
    run: impl Fn(&[u8]) -> Outcome + Send + Sync + 'static,
) -> Target {
    Target {
        name,
        seeds,
        tokens: tokens.iter().map(|t| t.as_bytes().to_vec()).collect(),
        run: Arc::new(run),
    }
}

fn file(rel: &str) -> Vec<u8> {
    std::fs::read(repo_root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// What the command line prints for a file it refuses.
fn refused(e: impl std::fmt::Display) -> Outcome {
    Outcome::Refused(shorten(&e.to_string()))
}

pub fn scenario_toml() -> Target {
    let seeds = [
        "modes_takeover.toml",
        "emergency_6_pedestrian_crossing.toml",
        "failsafe_laser_dropout.toml",
        "prediction_1_two_goals.toml",
        "demo_collaborative.toml",
    ]
    .iter()
    .map(|f| file(&format!("config/scenarios/{f}")))
    .collect();
    let anchor = repo_root().join("config/scenarios/fuzz.toml");
    target(
        "scenario_toml",
        seeds,
        &[
            "[[walls]]",
            "[[boxes]]",
            "[[pedestrians]]",
            "[[faults]]",
            "[[requests]]",
            "[config.emergency]",
        ],
        move |bytes| {
            let Ok(text) = std::str::from_utf8(bytes) else {
                return Outcome::Refused("not UTF-8".into());
            };
            match Scenario::from_toml(text, &anchor) {
                Ok(_) => Outcome::Accepted,
                Err(e) => refused(e),
            }
        },
    )
}

pub fn agent_config_toml() -> Target {
    let anchor = repo_root().join("config/fuzz-agent.toml");
    target(
        "agent_config_toml",
        vec![
            file("config/agent.toml"),
            b"[robot]\nmax_forward_speed_mps = 0.5\n".to_vec(),
        ],
        &["[telemetry]", "[inputs]", "rate_hz", "footprint"],
        move |bytes| {
            let Ok(text) = std::str::from_utf8(bytes) else {
                return Outcome::Refused("not UTF-8".into());
            };
            let result = ConfigSource::from_text(text, &anchor).and_then(|source| {
                let config = source.config()?;
                source.agent_config(config.control_rate_hz)?;
                Ok(())
            });
            match result {
                Ok(()) => Outcome::Accepted,
                Err(e) => refused(e),
            }
        },
    )
}

pub fn dashboard_config_toml() -> Target {
    let hash = "$argon2id$v=19$m=19456,t=2,p=1$c2FsdHNhbHRzYWx0$0r2b3xXIuCwXmcQ6R5d4J0T9x6QZSTwcVb0L8w2nkHk";
    let users = format!(
        "allowed_origins = [\"https://dash.clinic:8443\"]\nsession_idle_s = 600\n[sign_in]\naddress_free_failures = 3\n[[users]]\nname = \"ana\"\nrole = \"clinician\"\npassword_hash = \"{hash}\"\n"
    );
    target(
        "dashboard_config_toml",
        vec![file("config/dashboard.toml"), users.into_bytes()],
        &[
            "tls_certificate = \"a.pem\"",
            "tls_private_key = \"k.pem\"",
            "role = \"viewer\"",
        ],
        |bytes| {
            let Ok(text) = std::str::from_utf8(bytes) else {
                return Outcome::Refused("not UTF-8".into());
            };
            // the dashboard's own message (it names the key), as it prints it
            match wheelchair_dashboard::config::Config::parse(text) {
                Ok(_) => Outcome::Accepted,
                Err(e) => Outcome::Refused(e),
            }
        },
    )
}

/// A small map image for the YAML target (a PGM, 20 × 10).
fn small_pgm() -> Vec<u8> {
    let mut v = b"P5\n# a room\n20 10\n255\n".to_vec();
    for i in 0..200u32 {
        v.push(if i % 20 == 0 || i < 20 { 0 } else { 254 });
    }
    v
}

fn small_png(colour: png::ColorType, depth: png::BitDepth) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut e = png::Encoder::new(&mut out, 8, 6);
        e.set_color(colour);
        e.set_depth(depth);
        let mut w = e.write_header().expect("png header");
        let channels = match colour {
            png::ColorType::Grayscale => 1,
            png::ColorType::GrayscaleAlpha => 2,
            png::ColorType::Rgb => 3,
            _ => 4,
        };
        let bytes_per = if depth == png::BitDepth::Sixteen {
            2
        } else {
            1
        };
        let data: Vec<u8> = (0..8 * 6 * channels * bytes_per)
            .map(|i| (i * 37 % 256) as u8)
            .collect();
        w.write_image_data(&data).expect("png data");
    }
    out
}

pub fn map_yaml() -> Target {
    let image = wheelchair_core::map::image::decode_image(&small_pgm()).expect("the small PGM");
    let anchor = repo_root().join("tests/fuzz/map.yaml");
    target(
        "map_yaml",
        vec![
            b"image: room.pgm\nresolution: 0.05\norigin: [-1.0, -2.5, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n".to_vec(),
            b"image: \"maps/room.png\"\nmode: scale\nresolution: 0.1\norigin: [0, 0, 0.5]\nnegate: true\noccupied_thresh: 0.9\nfree_thresh: 0.1\n".to_vec(),
        ],
        &["mode: raw", "mode: trinary", "origin: ", "resolution: "],
        move |bytes| {
            let Ok(text) = std::str::from_utf8(bytes) else {
                return Outcome::Refused("not UTF-8".into());
            };
            match MapMetadata::parse(text, &anchor) {
                Ok(meta) => {
                    let grid = meta.occupancy_grid(&image);
                    assert_eq!(grid.data.len(), 200);
                    Outcome::Accepted
                }
                Err(e) => refused(e),
            }
        },
    )
}

/// Decodes an image and turns it into a grid, as `load_map` does.
fn image_target(name: &'static str, seeds: Vec<Vec<u8>>, tokens: &[&str]) -> Target {
    let meta = MapMetadata::parse(
        "image: x.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        Path::new("fuzz.yaml"),
    )
    .expect("metadata");
    target(
        name,
        seeds,
        tokens,
        move |bytes| match wheelchair_core::map::image::decode_image(bytes) {
            Ok(image) => {
                let grid = meta.occupancy_grid(&image);
                assert_eq!(grid.data.len(), image.width() * image.height());
                Outcome::Accepted
            }
            Err(e) => refused(e),
        },
    )
}

pub fn pgm() -> Target {
    let mut ascii = b"P2\n4 3\n# comment\n15\n".to_vec();
    for i in 0..12 {
        ascii.extend(format!("{} ", i).as_bytes());
    }
    let mut sixteen = b"P5 3 2 65535\n".to_vec();
    sixteen.extend((0..12u8).map(|i| i * 20));
    image_target(
        "pgm",
        vec![small_pgm(), ascii, sixteen],
        &[
            "P5",
            "P2",
            "100000 100000 255\n",
            "4294967295 4294967295 255\n",
            "65535\n",
        ],
    )
}

pub fn png() -> Target {
    use png::{BitDepth, ColorType};
    image_target(
        "png",
        vec![
            small_png(ColorType::Grayscale, BitDepth::Eight),
            small_png(ColorType::Rgba, BitDepth::Eight),
            small_png(ColorType::GrayscaleAlpha, BitDepth::Sixteen),
            small_png(ColorType::Rgb, BitDepth::Eight),
        ],
        &[
            "IHDR",
            "IDAT",
            "IEND",
            "\u{0}\u{1}\u{86}\u{a0}\u{0}\u{1}\u{86}\u{a0}",
        ],
    )
}

/// A 5 m × 3 m room with a wall at x = 4 m.
fn controller() -> Controller {
    let geometry = GridGeometry {
        width: 100,
        height: 60,
        resolution_m: 0.05,
        origin: Pose::new(0.0, 0.0, 0.0),
    };
    let mut grid = OccupancyGrid::filled(geometry, OCCUPANCY_FREE);
    for iy in 0..60 {
        grid.data[geometry.index(80, iy)] = OCCUPANCY_OCCUPIED;
    }
    let config = Config::from_raw(&RawConfig::default()).expect("defaults");
    let mut c = Controller::new(config, &grid);
    c.add_goal("door", Pose::new(3.0, 1.5, 0.0)).expect("goal");
    c
}

fn ctl_target(name: &'static str, kind: ControlKind, seeds: &[&str]) -> Target {
    let controller = Mutex::new(controller());
    target(
        name,
        seeds.iter().map(|s| s.as_bytes().to_vec()).collect(),
        &[
            "\"add\"",
            "\"move\"",
            "\"remove\"",
            "\"autonomous\"",
            "\"manual\"",
            "\"collaborative\"",
            "\"by\": \"x\"",
        ],
        move |body| {
            let mut c = match controller.lock() {
                Ok(c) => c,
                Err(poisoned) => poisoned.into_inner(),
            };
            let before = (c.goals().clone(), c.mode().clone());
            let applied = requests::apply(&mut c, kind, body);
            // and the agent's own audit line of it
            let _ = requests::requester(body);
            if applied.reply.ok {
                // back to a known state now and then, so goals do not pile up to the limit
                if c.goals().len() > 8 {
                    *c = controller_fresh();
                }
                Outcome::Accepted
            } else {
                assert_eq!(
                    (c.goals().clone(), c.mode().clone()),
                    before,
                    "a refused request changed something"
                );
                Outcome::Refused(applied.reply.error.unwrap_or_default())
            }
        },
    )
}

fn controller_fresh() -> Controller {
    controller()
}

pub fn ctl_goals() -> Target {
    ctl_target(
        "ctl_goals",
        ControlKind::Goals,
        &[
            r#"{"op": "add", "id": "window", "pose": [2.0, 1.0, 1.57], "by": "ana"}"#,
            r#"{"op": "move", "id": "door", "pose": [3.5, 1.2, 0.0]}"#,
            r#"{"op": "add", "id": "g2", "pose": [1.0, 2.0, -0.5]}"#,
        ],
    )
}

pub fn ctl_mode() -> Target {
    ctl_target(
        "ctl_mode",
        ControlKind::Mode,
        &[
            r#"{"mode": "manual", "by": "ana"}"#,
            r#"{"mode": "collaborative"}"#,
            r#"{"mode": "autonomous", "goal": "door"}"#,
        ],
    )
}

pub fn ctl_stop() -> Target {
    ctl_target(
        "ctl_stop",
        ControlKind::Stop,
        &["{}", r#"{"by": "ana"}"#, ""],
    )
}

/// The agent's path for external inputs: the subscriber's parse into the board, then the
/// tick reads the board and steps the controller (as `control_loop` does with `--map`).
struct InputRig {
    senders: wheelchair_agent::runtime::inputs::InputSenders,
    tick: AgentTick,
    now_s: f64,
}

thread_local! {
    static RIG: RefCell<Option<InputRig>> = const { RefCell::new(None) };
}

fn with_rig<T>(f: impl FnOnce(&mut InputRig) -> T) -> T {
    RIG.with(|rig| {
        let mut rig = rig.borrow_mut();
        let rig = rig.get_or_insert_with(|| {
            let (senders, board) = input_channels();
            let planner = PlannerThread::spawn().expect("planner");
            InputRig {
                senders,
                tick: AgentTick::new(controller(), planner, board),
                now_s: 0.0,
            }
        });
        f(rig)
    })
}

fn input_target(
    name: &'static str,
    seeds: &[&str],
    offer: fn(&wheelchair_agent::runtime::inputs::InputSenders, &[u8]),
) -> Target {
    target(
        name,
        seeds.iter().map(|s| s.as_bytes().to_vec()).collect(),
        &[
            "\"forward\"",
            "\"turn\"",
            "\"ranges_m\"",
            "\"pose\"",
            "\"velocity\"",
            "\"detected\"",
            "\"stamp_s\"",
        ],
        move |bytes| {
            with_rig(|rig| {
                let invalid = rig
                    .senders
                    .invalid
                    .load(std::sync::atomic::Ordering::Relaxed);
                offer(&rig.senders, bytes);
                // a valid odometry, unless this target is the odometry
                if name != "input_odometry" {
                    rig.senders.offer::<wheelchair_schemas::bus::OdometryMsg>(
                        br#"{"pose": [1.0, 1.5, 0.0], "velocity": [0.2, 0.0]}"#,
                        &rig.senders.odometry,
                    );
                }
                rig.now_s += 0.02;
                let now_s = rig.now_s;
                let tick = &mut rig.tick;
                let odometry = tick.inputs.odometry(1.0);
                let (pose, velocity) =
                    odometry.unwrap_or((Pose::new(f64::NAN, f64::NAN, f64::NAN), Twist::ZERO));
                let mount = tick.controller.config().laser.mount;
                let scan =
                    odometry.and_then(|(pose, _)| tick.inputs.new_scan(now_s, &pose, &mount));
                let inputs = Inputs {
                    now_s,
                    joystick: None,
                    scan,
                    pose,
                    velocity,
                };
                tick.plan(now_s);
                let out = ControlTick::step(tick, &inputs);
                let [v, w] = out.cmd_safe.as_array();
                assert!(v.is_finite() && w.is_finite(), "a non-finite motor command");
                let now_invalid = rig
                    .senders
                    .invalid
                    .load(std::sync::atomic::Ordering::Relaxed);
                if now_invalid > invalid {
                    Outcome::Refused(String::new())
                } else {
                    Outcome::Accepted
                }
            })
        },
    )
}

pub fn input_joystick() -> Target {
    input_target(
        "input_joystick",
        &[
            r#"{"forward": 0.5, "turn": -0.2}"#,
            r#"{"forward": 1.0, "turn": 1.0, "seq": 42}"#,
        ],
        |s, b| s.offer::<wheelchair_schemas::bus::JoystickMsg>(b, &s.joystick),
    )
}

pub fn input_scan() -> Target {
    input_target(
        "input_scan",
        &[
            r#"{"angle_min_rad": -1.57, "angle_increment_rad": 0.35, "range_max_m": 10.0, "ranges_m": [1.0, 2.5, null, 0.3, 4.0, 9.9, 10.5, 0.05, 3.0, 2.0]}"#,
            r#"{"angle_min_rad": 0.0, "angle_increment_rad": 0.0087, "range_max_m": 30.0, "ranges_m": []}"#,
        ],
        |s, b| s.offer_scan(b),
    )
}

pub fn input_odometry() -> Target {
    input_target(
        "input_odometry",
        &[
            r#"{"pose": [1.0, 1.5, 0.0], "velocity": [0.2, 0.0]}"#,
            r#"{"pose": [4.9, 0.1, 3.1], "velocity": [-0.1, 0.5]}"#,
        ],
        |s, b| s.offer::<wheelchair_schemas::bus::OdometryMsg>(b, &s.odometry),
    )
}

pub fn input_detection() -> Target {
    input_target(
        "input_detection",
        &[
            r#"{"detected": true}"#,
            r#"{"detected": false, "stamp_s": 0.5}"#,
            r#"{"detected": true, "stamp_s": null}"#,
        ],
        |s, b| s.offer::<wheelchair_schemas::bus::DetectionMsg>(b, &s.detection),
    )
}

pub fn goals_file() -> Target {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("goals.json");
    let dir = Arc::new(dir);
    target(
        "goals_file",
        vec![
            br#"{"version": 1, "chair": "chair-1", "goals": [{"id": "window", "pose": [2.0, 1.0, 1.5]}]}"#.to_vec(),
            br#"{"version": 1, "chair": "chair-1", "goals": []}"#.to_vec(),
        ],
        &["\"version\"", "\"chair\"", "\"goals\"", "\"id\"", "\"pose\""],
        move |bytes| {
            let _keep = &dir;
            std::fs::write(&file, bytes).expect("write the goals file");
            let mut c = controller();
            let restored =
                wheelchair_agent::runtime::goals_store::restore(&file, "chair-1", &mut c);
            use wheelchair_agent::runtime::goals_store::Restored;
            match restored {
                Restored::Absent => panic!("the file was written"),
                Restored::Goals { refused, .. } => {
                    for r in &refused {
                        assert!(wheelchair_core::refusal::is_short(r), "{r}");
                    }
                    Outcome::Accepted
                }
                Restored::Unusable { error, kept_as } => {
                    assert_eq!(c.goals().len(), 1, "the configured goals must stand");
                    let _ = std::fs::remove_file(kept_as);
                    Outcome::Refused(error)
                }
            }
        },
    )
}

/// The dashboard's API in-process: one signed-in clinician; the first byte of an input picks
/// the endpoint, the rest is the body.
struct Api {
    runtime: tokio::runtime::Runtime,
    router: axum::Router,
    cookie: String,
    csrf: String,
    _dir: tempfile::TempDir,
}

const ORIGIN: &str = "http://127.0.0.1:9";
const ENDPOINTS: [&str; 4] = [
    "/api/login",
    "/api/chairs/chair-1/goals",
    "/api/chairs/chair-1/mode",
    "/api/chairs/chair-1/stop",
];

fn api() -> &'static Mutex<Api> {
    static API: OnceLock<Mutex<Api>> = OnceLock::new();
    API.get_or_init(|| {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("runtime");
        let dir = tempfile::tempdir().expect("tempdir");
        let audit: PathBuf = dir.path().join("audit.jsonl");
        let text = format!(
            "audit_log = {audit:?}\n[[users]]\nname = \"clara\"\nrole = \"clinician\"\npassword_hash = \"{}\"\n",
            wheelchair_dashboard::config::hash_password("clara-pw").expect("hash")
        );
        let config = wheelchair_dashboard::config::Config::parse(&text).expect("config");
        let (router, cookie, csrf) = runtime.block_on(async {
            let mut z = zenoh::Config::default();
            for (k, v) in [
                ("mode", "\"peer\""),
                ("scouting/multicast/enabled", "false"),
                ("listen/endpoints", "[]"),
            ] {
                z.insert_json5(k, v).expect("zenoh config");
            }
            let session = tokio::time::timeout(Duration::from_secs(10), zenoh::open(z))
                .await
                .expect("zenoh in time")
                .expect("zenoh");
            let bus = wheelchair_dashboard::bus::Bus::start(session, Duration::from_millis(200))
                .await
                .expect("bus");
            let state = wheelchair_dashboard::web::AppState::new(config, bus, vec![ORIGIN.into()])
                .expect("state");
            let router = wheelchair_dashboard::web::router(state);
            let (status, headers, body) =
                call(&router, "/api/login", None, br#"{"user": "clara", "password": "clara-pw"}"#)
                    .await;
            assert_eq!(status, 200, "sign-in: {body}");
            let cookie = headers
                .split(';')
                .next()
                .expect("a session cookie")
                .to_string();
            let csrf = body["csrf"].as_str().expect("csrf").to_string();
            (router, cookie, csrf)
        });
        Mutex::new(Api {
            runtime,
            router,
            cookie,
            csrf,
            _dir: dir,
        })
    })
}

async fn call(
    router: &axum::Router,
    path: &str,
    session: Option<(&str, &str)>,
    body: &[u8],
) -> (u16, String, serde_json::Value) {
    use tower::ServiceExt;
    let mut req = axum::http::Request::builder()
        .method("POST")
        .uri(path)
        .header("origin", ORIGIN)
        .header("content-type", "application/json");
    if let Some((cookie, csrf)) = session {
        req = req.header("cookie", cookie).header("x-csrf-token", csrf);
    }
    let req = req
        .body(axum::body::Body::from(body.to_vec()))
        .expect("request");
    let res = tokio::time::timeout(Duration::from_secs(10), router.clone().oneshot(req))
        .await
        .expect("a reply in time")
        .expect("infallible");
    let status = res.status().as_u16();
    let cookie = res
        .headers()
        .get("set-cookie")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    let bytes = axum::body::to_bytes(res.into_body(), 1 << 20)
        .await
        .expect("body");
    let json = serde_json::from_slice(&bytes).unwrap_or(serde_json::Value::Null);
    (status, cookie, json)
}

pub fn dashboard_api() -> Target {
    let seeds: Vec<Vec<u8>> = [
        (0u8, r#"{"user": "clara", "password": "wrong"}"#),
        (
            1,
            r#"{"op": "add", "id": "window", "pose": [2.0, 1.0, 1.57]}"#,
        ),
        (2, r#"{"mode": "autonomous", "goal": "door"}"#),
        (3, "{}"),
    ]
    .iter()
    .map(|(e, body)| {
        let mut v = vec![*e];
        v.extend_from_slice(body.as_bytes());
        v
    })
    .collect();
    target(
        "dashboard_api",
        seeds,
        &["\"user\"", "\"password\"", "\"op\"", "\"mode\""],
        |bytes| {
            let Some((&which, body)) = bytes.split_first() else {
                return Outcome::Accepted;
            };
            let api = match api().lock() {
                Ok(a) => a,
                Err(poisoned) => poisoned.into_inner(),
            };
            let path = ENDPOINTS[usize::from(which) % ENDPOINTS.len()];
            // sign-in attempts come without the session (a success would replace it)
            let session =
                (path != "/api/login").then_some((api.cookie.as_str(), api.csrf.as_str()));
            let (status, _, reply) = api.runtime.block_on(call(&api.router, path, session, body));
            assert!(status < 500, "{path}: status {status}: {reply}");
            match status {
                // accepted, or refused for a reason that is not the body's (no live chair,
                // too many sign-ins)
                200 | 404 | 429 => Outcome::Accepted,
                401 if path == "/api/login" => Outcome::Accepted,
                _ => Outcome::Refused(reply["error"].as_str().unwrap_or("").to_string()),
            }
        },
    )
}

/// A session writer on a store of its own (renewed when sessions pile up), which holds one
/// closed session, `19700101-000000`, for the seeds to pin and annotate.
struct SessionRig {
    _dir: tempfile::TempDir,
    store: Arc<wheelchair_agent::sessions::store::SessionStore>,
    writer: Option<wheelchair_agent::sessions::writer::SessionThread>,
}

impl SessionRig {
    fn new() -> Self {
        use wheelchair_agent::sessions::store::SessionStore;
        use wheelchair_agent::sessions::writer::{OwnedWorld, SessionStart, SessionThread};
        let dir = tempfile::tempdir().expect("tempdir");
        let (store, _) = SessionStore::open(dir.path(), "chair-1", 1 << 40).expect("store");
        let closed = store
            .begin(Some("P-1".into()), "fuzz".into(), String::new(), 0)
            .expect("a session");
        store.end(&closed.id, "request", 0, 1000).expect("ended");
        let store = Arc::new(store);
        let grid = OccupancyGrid::filled(
            GridGeometry {
                width: 10,
                height: 10,
                resolution_m: 0.1,
                origin: Pose::new(0.0, 0.0, 0.0),
            },
            OCCUPANCY_FREE,
        );
        let writer = SessionThread::start(
            Arc::clone(&store),
            OwnedWorld {
                name: "fuzz".into(),
                grid,
                footprint_in_chair: Vec::new(),
                goals: Vec::new(),
            },
            SessionStart {
                first: None,
                max_speed_mps: 1.0,
                dead_band: 0.1,
                mode: "manual".into(),
            },
            false,
        )
        .expect("writer");
        Self {
            _dir: dir,
            store,
            writer: Some(writer),
        }
    }
}

impl Drop for SessionRig {
    /// The writer ends its session before the folder goes.
    fn drop(&mut self) {
        if let Some(w) = self.writer.take() {
            w.finish().expect("the writer finishes");
        }
    }
}

/// The metadata of every session, without the files' sizes (which grow).
/// The current session and every session's metadata, less the summaries: those the metrics
/// thread fills in on its own, after a session closed, whatever request comes next.
fn session_metas(
    store: &wheelchair_agent::sessions::store::SessionStore,
) -> (
    Option<String>,
    Vec<wheelchair_schemas::sessions::SessionMeta>,
) {
    let list = store.list(0);
    (
        list.current,
        list.sessions
            .into_iter()
            .map(|e| wheelchair_schemas::sessions::SessionMeta {
                summary: None,
                ..e.meta
            })
            .collect(),
    )
}

pub fn ctl_session() -> Target {
    use wheelchair_agent::sessions::writer::SessionLine;
    let rig = Mutex::new(SessionRig::new());
    target(
        "ctl_session",
        [
            r#"{"op": "start", "driver": "P-014", "purpose": "WST task 3", "notes": "n", "by": "ana"}"#,
            r#"{"op": "start"}"#,
            r#"{"op": "end", "by": "ana"}"#,
            r#"{"op": "pin", "id": "19700101-000000"}"#,
            r#"{"op": "unpin", "id": "19700101-000000"}"#,
            r#"{"op": "annotate", "id": "19700101-000000", "notes": "y"}"#,
        ]
        .iter()
        .map(|s| s.as_bytes().to_vec())
        .collect(),
        &[
            "\"start\"",
            "\"end\"",
            "\"pin\"",
            "\"unpin\"",
            "\"annotate\"",
            "\"driver\": \"Maria Lopez\"",
            "\"driver\": \"P-1\"",
            "\"by\": \"x\"",
        ],
        move |body| {
            let mut rig = match rig.lock() {
                Ok(r) => r,
                Err(poisoned) => poisoned.into_inner(),
            };
            if rig.store.list(0).sessions.len() > 40 {
                *rig = SessionRig::new();
            }
            let before = session_metas(&rig.store);
            let (reply, answer) = tokio::sync::oneshot::channel();
            rig.writer.as_ref().expect("a writer").send(SessionLine::Request {
                body: body.to_vec(),
                t: 0.0,
                reply,
            });
            let reply = answer.blocking_recv().expect("a reply");
            if reply.ok {
                Outcome::Accepted
            } else {
                assert_eq!(
                    session_metas(&rig.store),
                    before,
                    "a refused request changed something"
                );
                Outcome::Refused(reply.error.unwrap_or_default())
            }
        },
    )
}

/// `sessions/<id>?…`'s parameters, as Zenoh parses a selector's.
pub fn session_chunk_parameters() -> Target {
    target(
        "session_chunk_parameters",
        vec![
            b"file=jsonl;offset=0;len=65536".to_vec(),
            b"file=rrd".to_vec(),
            b"".to_vec(),
        ],
        &["file=", "offset=", "len=", ";", "jsonl", "rrd"],
        |bytes| {
            let text = String::from_utf8_lossy(bytes);
            let parameters = zenoh::query::Parameters::from(text.as_ref());
            match wheelchair_agent::sessions::store::parse_chunk_parameters(|k| {
                parameters.get(k).map(str::to_string)
            }) {
                Ok((_, _, len)) => {
                    assert!((1..=wheelchair_schemas::sessions::MAX_CHUNK_BYTES).contains(&len));
                    Outcome::Accepted
                }
                Err(e) => Outcome::Refused(e),
            }
        },
    )
}
