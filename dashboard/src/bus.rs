//! The dashboard's side of Zenoh: chairs found by their liveliness tokens, every telemetry key
//! under `wheelchair/*/` cached per chair and fanned out to the browsers as text frames, and
//! the `ctl/*` requests of the browsers sent to the agent, with its reply.
//!
//! Telemetry is forwarded as the agent wrote it (after a check that it is JSON), wrapped as
//! `{"type":"msg","chair":ID,"topic":SUFFIX,"msg":...}`, so the dashboard does not re-encode
//! the 50 Hz streams. The map and the goal set are queried when a chair appears (a late
//! subscriber misses the agent's first puts). A chair that builds its map as it drives
//! publishes `map` again as it grows: the newest version is kept and forwarded, an older one
//! (a query's reply overtaken by a newer put) is dropped.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::sync::{Arc, RwLock};
use std::time::{Duration, Instant};

use anyhow::{Result, anyhow};
use serde::Serialize;
use tokio::sync::broadcast;
use wheelchair_schemas::bus::ControlReply;
use wheelchair_schemas::keys::{ChairId, ROOT, all_alive, key, suffix};
use zenoh::Session;
use zenoh::sample::SampleKind;

/// The telemetry suffixes forwarded to browsers.
pub const TOPICS: [&str; 14] = [
    suffix::STATE,
    suffix::CMD_USER,
    suffix::CMD_ASSISTED,
    suffix::CMD_SAFE,
    suffix::BELIEF,
    suffix::FOOTPRINTS,
    suffix::GOALS,
    suffix::SCAN,
    suffix::MAP,
    suffix::COSTMAP,
    suffix::EVENTS,
    suffix::HEALTH,
    suffix::PATH,
    suffix::SEARCH,
];

/// Events kept per chair for a browser that starts watching late.
const EVENT_HISTORY: usize = 60;

/// One message for the browsers.
#[derive(Debug)]
pub struct Frame {
    pub chair: Arc<str>,
    pub topic: &'static str,
    /// the whole WebSocket text frame
    pub text: Arc<str>,
    /// when the sample reached the dashboard
    pub received: Instant,
}

/// What the dashboard knows about one chair.
#[derive(Debug, Default)]
struct ChairCache {
    alive: bool,
    latest: HashMap<&'static str, Arc<str>>,
    events: VecDeque<Arc<str>>,
    /// the version of the cached `map` (reset when the chair appears: a restarted agent
    /// counts from 0 again)
    map_version: Option<u64>,
}

/// The version of a `map` payload (0 when it has none, as an older agent sends it); `None` when
/// it is not JSON.
fn map_version(text: &str) -> Option<u64> {
    #[derive(serde::Deserialize)]
    struct Versioned {
        #[serde(default)]
        version: u64,
    }
    serde_json::from_str::<Versioned>(text)
        .ok()
        .map(|m| m.version)
}

/// Whether a `map` of `version` replaces the cached one of `cached`: not when it is older.
fn replaces_map(cached: Option<u64>, version: u64) -> bool {
    cached.is_none_or(|c| version >= c)
}

/// A line of the chair list.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ChairSummary {
    pub id: String,
    pub alive: bool,
    pub mode: Option<String>,
    pub pose: Option<[f64; 3]>,
    pub speed_mps: Option<f64>,
    pub intervention: Option<String>,
}

/// Why [`Bus::query`] got no payload.
#[derive(Debug, Clone, PartialEq)]
pub enum QueryError {
    /// the query could not be sent
    Send(String),
    /// nobody answered in time
    Timeout(String),
    /// the answer was an error reply: its payload
    Refused(Vec<u8>),
}

/// The Zenoh session and the per-chair caches.
#[derive(Debug, Clone)]
pub struct Bus {
    session: Session,
    chairs: Arc<RwLock<BTreeMap<String, ChairCache>>>,
    frames: broadcast::Sender<Arc<Frame>>,
    request_timeout: Duration,
}

fn frame_text(chair: &str, topic: &str, payload: &str) -> String {
    // `chair` is a valid ChairId and `topic` one of TOPICS: neither needs escaping
    format!(r#"{{"type":"msg","chair":"{chair}","topic":"{topic}","msg":{payload}}}"#)
}

impl Bus {
    /// Declares the liveliness and telemetry subscribers on `session`.
    pub async fn start(session: Session, request_timeout: Duration) -> Result<Self> {
        let (frames, _) = broadcast::channel(1024);
        let bus = Self {
            session,
            chairs: Arc::default(),
            frames,
            request_timeout,
        };
        let telemetry = bus.clone();
        bus.session
            .declare_subscriber(format!("{ROOT}/*/**"))
            .callback(move |sample| {
                let key = sample.key_expr().as_str().to_string();
                let bytes = sample.payload().to_bytes();
                telemetry.offer(&key, &bytes);
            })
            .background()
            .await
            .map_err(|e| anyhow!("Zenoh: cannot subscribe to {ROOT}/*/**: {e}"))?;
        let alive = bus.clone();
        bus.session
            .liveliness()
            .declare_subscriber(all_alive())
            .history(true)
            .callback(move |sample| {
                let key = sample.key_expr().as_str().to_string();
                let present = sample.kind() == SampleKind::Put;
                alive.liveliness(&key, present);
            })
            .background()
            .await
            .map_err(|e| anyhow!("Zenoh: cannot watch liveliness {}: {e}", all_alive()))?;
        Ok(bus)
    }

    pub fn subscribe(&self) -> broadcast::Receiver<Arc<Frame>> {
        self.frames.subscribe()
    }

    /// Splits `wheelchair/<id>/<suffix>` into a valid chair id and a forwarded topic.
    fn parse_key(key: &str) -> Option<(ChairId, &'static str)> {
        let rest = key.strip_prefix(ROOT)?.strip_prefix('/')?;
        let (id, tail) = rest.split_once('/')?;
        let topic = TOPICS.iter().find(|t| **t == tail)?;
        Some((ChairId::parse(id).ok()?, topic))
    }

    /// A telemetry sample (or a query reply): cached and broadcast when it is JSON.
    fn offer(&self, key: &str, bytes: &[u8]) {
        let Some((chair, topic)) = Self::parse_key(key) else {
            return;
        };
        let Ok(text) = std::str::from_utf8(bytes) else {
            return;
        };
        let version = if topic == suffix::MAP {
            match map_version(text) {
                Some(v) => Some(v),
                None => return,
            }
        } else {
            if serde_json::from_str::<serde::de::IgnoredAny>(text).is_err() {
                return;
            }
            None
        };
        let frame: Arc<str> = frame_text(chair.as_str(), topic, text).into();
        {
            let mut chairs = match self.chairs.write() {
                Ok(c) => c,
                Err(p) => p.into_inner(),
            };
            let cache = chairs.entry(chair.to_string()).or_default();
            if let Some(v) = version {
                if !replaces_map(cache.map_version, v) {
                    return;
                }
                cache.map_version = Some(v);
            }
            if topic == suffix::EVENTS {
                if cache.events.len() == EVENT_HISTORY {
                    cache.events.pop_front();
                }
                cache.events.push_back(Arc::clone(&frame));
            } else {
                cache.latest.insert(topic, Arc::clone(&frame));
            }
        }
        let _ = self.frames.send(Arc::new(Frame {
            chair: chair.as_str().into(),
            topic,
            text: frame,
            received: Instant::now(),
        }));
    }

    fn liveliness(&self, key: &str, present: bool) {
        let Some(id) = key
            .strip_prefix(ROOT)
            .and_then(|r| r.strip_prefix('/'))
            .and_then(|r| r.strip_suffix(suffix::ALIVE))
            .and_then(|r| r.strip_suffix('/'))
        else {
            return;
        };
        let Ok(chair) = ChairId::parse(id) else {
            return;
        };
        {
            let mut chairs = match self.chairs.write() {
                Ok(c) => c,
                Err(p) => p.into_inner(),
            };
            let cache = chairs.entry(chair.to_string()).or_default();
            cache.alive = present;
            cache.map_version = None;
        }
        if present {
            // the map and the goal set are published once or rarely: ask for them
            let bus = self.clone();
            tokio::spawn(async move {
                for s in [suffix::MAP, suffix::GOALS] {
                    bus.fetch(&chair, s).await;
                }
            });
        }
    }

    async fn fetch(&self, chair: &ChairId, suffix: &str) {
        let k = key(chair, suffix);
        let replies = match self.session.get(&k).timeout(self.request_timeout).await {
            Ok(r) => r,
            Err(e) => {
                eprintln!("warning: query {k}: {e}");
                return;
            }
        };
        if let Ok(Ok(reply)) =
            tokio::time::timeout(self.request_timeout, replies.recv_async()).await
            && let Ok(sample) = reply.result()
        {
            self.offer(&k, &sample.payload().to_bytes());
        }
    }

    /// The live chairs, with their latest state.
    pub fn chairs(&self) -> Vec<ChairSummary> {
        let chairs = match self.chairs.read() {
            Ok(c) => c,
            Err(p) => p.into_inner(),
        };
        chairs
            .iter()
            .filter(|(_, c)| c.alive)
            .map(|(id, c)| {
                let state = c.latest.get(suffix::STATE).and_then(|f| {
                    serde_json::from_str::<serde_json::Value>(f)
                        .ok()
                        .and_then(|mut v| v.get_mut("msg").map(serde_json::Value::take))
                });
                let field = |name: &str| state.as_ref().and_then(|s| s.get(name)).cloned();
                ChairSummary {
                    id: id.clone(),
                    alive: c.alive,
                    mode: field("mode").and_then(|v| v.as_str().map(String::from)),
                    pose: field("pose").and_then(|v| serde_json::from_value(v).ok()),
                    speed_mps: field("velocity")
                        .and_then(|v| serde_json::from_value::<[f64; 2]>(v).ok())
                        .map(|v| v[0]),
                    intervention: field("intervention").and_then(|v| v.as_str().map(String::from)),
                }
            })
            .collect()
    }

    pub fn is_alive(&self, chair: &str) -> bool {
        let chairs = match self.chairs.read() {
            Ok(c) => c,
            Err(p) => p.into_inner(),
        };
        chairs.get(chair).is_some_and(|c| c.alive)
    }

    /// How long a request waits for the chair's reply.
    pub fn request_timeout(&self) -> Duration {
        self.request_timeout
    }

    /// Every cached frame of `chair`, map first, then the events in order.
    pub fn snapshot(&self, chair: &str) -> Vec<Arc<str>> {
        let chairs = match self.chairs.read() {
            Ok(c) => c,
            Err(p) => p.into_inner(),
        };
        let Some(c) = chairs.get(chair) else {
            return Vec::new();
        };
        let mut out: Vec<Arc<str>> = TOPICS
            .iter()
            .filter_map(|t| c.latest.get(t).cloned())
            .collect();
        out.extend(c.events.iter().cloned());
        out
    }

    /// Asks `selector` (a key and, after `?`, its parameters) and returns the first reply's
    /// payload, within the request timeout.
    pub async fn query(&self, selector: &str) -> Result<Vec<u8>, QueryError> {
        let replies = self
            .session
            .get(selector)
            .timeout(self.request_timeout)
            .await
            .map_err(|e| QueryError::Send(format!("cannot send the query {selector}: {e}")))?;
        let wait = self.request_timeout + Duration::from_millis(500);
        let reply = match tokio::time::timeout(wait, replies.recv_async()).await {
            Ok(Ok(r)) => r,
            _ => {
                return Err(QueryError::Timeout(format!(
                    "{selector}: no answer within {} s",
                    self.request_timeout.as_secs_f64()
                )));
            }
        };
        match reply.result() {
            Ok(sample) => Ok(sample.payload().to_bytes().to_vec()),
            Err(e) => Err(QueryError::Refused(e.payload().to_bytes().to_vec())),
        }
    }

    /// Sends `body` to `wheelchair/<chair>/<ctl suffix>` and returns the agent's reply.
    pub async fn request(
        &self,
        chair: &ChairId,
        ctl_suffix: &str,
        body: Vec<u8>,
    ) -> Result<ControlReply, String> {
        self.request_within(chair, ctl_suffix, body, self.request_timeout)
            .await
    }

    /// [`Bus::request`] with a timeout of its own (`ctl/session` may take the chair up to
    /// 5 s: it closes and opens files).
    pub async fn request_within(
        &self,
        chair: &ChairId,
        ctl_suffix: &str,
        body: Vec<u8>,
        timeout: Duration,
    ) -> Result<ControlReply, String> {
        let k = key(chair, ctl_suffix);
        let replies = self
            .session
            .get(&k)
            .payload(body)
            .timeout(timeout)
            .await
            .map_err(|e| format!("cannot send the request: {e}"))?;
        let wait = timeout + Duration::from_millis(500);
        let asked = Instant::now();
        let reply = match tokio::time::timeout(wait, replies.recv_async()).await {
            Ok(Ok(r)) => r,
            // the query was closed without a single reply (not even Zenoh's timeout error):
            // nothing answering `k` was reached, which is not the same as a slow chair
            Ok(Err(_)) => {
                return Err(format!(
                    "chair {chair} did not answer: the request ended after {:.1} s without a \
                     reply (nothing answers {k})",
                    asked.elapsed().as_secs_f64()
                ));
            }
            Err(_) => {
                return Err(format!(
                    "chair {chair} did not answer within {} s",
                    timeout.as_secs_f64()
                ));
            }
        };
        let sample = reply
            .result()
            .map_err(|e| format!("chair {chair} replied with an error: {e:?}"))?;
        serde_json::from_slice(&sample.payload().to_bytes())
            .map_err(|e| format!("chair {chair} sent a reply that is not a ControlReply: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A request that nothing answers ends at once, and says so: it is not reported as a chair
    /// that took the whole timeout (which is what a slow chair gets).
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_request_nothing_answers_says_so_at_once() {
        let mut config = zenoh::Config::default();
        for (k, v) in [
            ("mode", r#""peer""#),
            ("scouting/multicast/enabled", "false"),
            ("listen/endpoints", "[]"),
        ] {
            config
                .insert_json5(k, v)
                .unwrap_or_else(|e| panic!("{k}: {e}"));
        }
        let session = tokio::time::timeout(Duration::from_secs(10), zenoh::open(config))
            .await
            .expect("zenoh to open in time")
            .expect("a zenoh session");
        let bus = Bus::start(session, Duration::from_secs(3))
            .await
            .expect("the bus");
        let chair = ChairId::parse("nobody").expect("a chair id");
        let asked = Instant::now();
        let err = tokio::time::timeout(
            Duration::from_secs(10),
            bus.request(&chair, suffix::CTL_GOALS, b"{}".to_vec()),
        )
        .await
        .expect("an answer in time")
        .expect_err("nothing answers");
        assert!(
            asked.elapsed() < Duration::from_secs(2),
            "took {:?}",
            asked.elapsed()
        );
        assert!(
            err.contains("without a reply") && err.contains("wheelchair/nobody/ctl/goals"),
            "{err}"
        );
    }

    #[test]
    fn only_telemetry_keys_of_valid_chairs_are_forwarded() {
        let (id, t) = Bus::parse_key("wheelchair/c-1/cmd/safe").expect("telemetry");
        assert_eq!((id.as_str(), t), ("c-1", "cmd/safe"));
        let (_, t) = Bus::parse_key("wheelchair/c-1/path").expect("the planned path");
        assert_eq!(t, "path");
        let (_, t) = Bus::parse_key("wheelchair/c-1/search").expect("the object search");
        assert_eq!(t, "search");
        for bad in [
            "wheelchair/c1/input/joystick",
            "wheelchair/c1/ctl/goals",
            "wheelchair/c1/alive",
            "other/c1/state",
            "wheelchair/c$1/state",
        ] {
            assert!(Bus::parse_key(bad).is_none(), "{bad}");
        }
        let f = frame_text("c1", "state", r#"{"t":1}"#);
        assert_eq!(map_version(r#"{"version":7,"geometry":{}}"#), Some(7));
        assert_eq!(
            map_version(r#"{"geometry":{}}"#),
            Some(0),
            "an older agent's map"
        );
        assert_eq!(map_version("not json"), None);
        assert!(replaces_map(None, 0));
        assert!(replaces_map(Some(3), 4));
        assert!(
            replaces_map(Some(3), 3),
            "the same map again (a query's reply)"
        );
        assert!(
            !replaces_map(Some(4), 3),
            "an older map never replaces a newer one"
        );
        let v: serde_json::Value = serde_json::from_str(&f).expect("frame is JSON");
        assert_eq!(v["msg"]["t"], 1);
    }
}
