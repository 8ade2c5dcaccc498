//! The agent's side of Zenoh: the publisher task, the input subscribers, the control and state
//! queryables and the liveliness token. None of it runs on the control tick: the tick only
//! `try_send`s telemetry into a bounded queue, reads inputs from `watch` channels, and answers
//! requests handed to it through a channel (see [`crate::runtime`]).

use std::sync::Arc;

use anyhow::{Result, anyhow};
use tokio::sync::{mpsc, oneshot, watch};
use wheelchair_schemas::bus::ControlReply;
use wheelchair_schemas::keys::{ChairId, ctl_answer_within, key, suffix};
use zenoh::Session;
use zenoh::bytes::Encoding;
use zenoh::liveliness::LivelinessToken;
use zenoh::qos::Priority;
use zenoh::query::Query;

use super::requests::ControlKind;
use super::telemetry::Topic;
use crate::runtime::inputs::InputSenders;
use crate::sessions::store::{SessionStore, now_unix_ms, parse_chunk_parameters};

/// A request handed to the tick, with where its reply goes.
#[derive(Debug)]
pub struct ControlMsg {
    pub kind: ControlKind,
    pub body: Vec<u8>,
    pub reply: oneshot::Sender<ControlReply>,
}

/// One telemetry message for the publisher task.
pub type Outgoing = (Topic, Vec<u8>);

/// What stays declared while the agent runs.
#[derive(Debug)]
pub struct BusNode {
    pub token: LivelinessToken,
    pub tasks: Vec<tokio::task::JoinHandle<()>>,
}

/// Which `input/*` keys the agent subscribes (with ROS 2, the ROS topics replace them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ZenohInputs {
    pub joystick: bool,
    pub odometry: bool,
    pub scan: bool,
}

impl ZenohInputs {
    pub const ALL: ZenohInputs = ZenohInputs {
        joystick: true,
        odometry: true,
        scan: true,
    };
}

/// Declares everything under `wheelchair/<chair>/` and starts the tasks.
#[allow(clippy::too_many_arguments)]
pub async fn start(
    session: &Session,
    chair: &ChairId,
    outgoing: mpsc::Receiver<Outgoing>,
    control: mpsc::Sender<ControlMsg>,
    inputs: InputSenders,
    zenoh_inputs: ZenohInputs,
    goals: watch::Receiver<Arc<Vec<u8>>>,
    map: watch::Receiver<Arc<Vec<u8>>>,
    sessions: Option<Arc<SessionStore>>,
) -> Result<BusNode> {
    let zerr = |what: String| move |e: zenoh::Error| anyhow!("Zenoh: cannot declare {what}: {e}");
    let mut tasks = Vec::new();

    // telemetry
    let mut publishers = Vec::new();
    for topic in Topic::ALL {
        let k = key(chair, topic.suffix());
        // the motor command and the safety-relevant state leave at once, ahead of bulk
        // telemetry: express (no batching) and a higher priority lane
        let (express, priority) = if topic.is_urgent() {
            (true, Priority::InteractiveHigh)
        } else {
            (false, Priority::DEFAULT)
        };
        let publisher = session
            .declare_publisher(k.clone())
            .encoding(Encoding::APPLICATION_JSON)
            .express(express)
            .priority(priority)
            .await
            .map_err(zerr(format!("publisher {k}")))?;
        publishers.push(publisher);
    }
    tasks.push(tokio::spawn(publish_loop(publishers, outgoing)));

    // inputs
    for (suffix, which, wanted) in [
        (suffix::INPUT_JOYSTICK, 0, zenoh_inputs.joystick),
        (suffix::INPUT_ODOMETRY, 1, zenoh_inputs.odometry),
        (suffix::INPUT_SCAN, 2, zenoh_inputs.scan),
        // the object detector has no ROS topic: always on Zenoh
        (suffix::INPUT_DETECTION, 3, true),
    ] {
        if !wanted {
            continue;
        }
        let k = key(chair, suffix);
        let senders = inputs.clone();
        session
            .declare_subscriber(k.clone())
            .callback(move |sample| {
                let bytes = sample.payload().to_bytes();
                match which {
                    0 => senders.offer(&bytes, &senders.joystick),
                    1 => senders.offer(&bytes, &senders.odometry),
                    2 => senders.offer_scan(&bytes),
                    _ => senders.offer(&bytes, &senders.detection),
                }
            })
            .background()
            .await
            .map_err(zerr(format!("subscriber {k}")))?;
    }

    // control requests
    for (suffix, kind) in [
        (suffix::CTL_GOALS, ControlKind::Goals),
        (suffix::CTL_MODE, ControlKind::Mode),
        (suffix::CTL_STOP, ControlKind::Stop),
        (suffix::CTL_SESSION, ControlKind::Session),
    ] {
        let k = key(chair, suffix);
        let queryable = session
            .declare_queryable(k.clone())
            .await
            .map_err(zerr(format!("queryable {k}")))?;
        let control = control.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(query) = queryable.recv_async().await {
                let reply = forward(&control, kind, &query).await;
                let bytes = serde_json::to_vec(&reply).unwrap_or_default();
                if let Err(e) = query
                    .reply(k.clone(), bytes)
                    .encoding(Encoding::APPLICATION_JSON)
                    .await
                {
                    eprintln!("warning: {k}: cannot reply: {e}");
                }
            }
        }));
    }

    // state queryables: the goal set and the newest map (both cached by the loop)
    let goals_key = key(chair, suffix::GOALS);
    let map_key = key(chair, suffix::MAP);
    for (k, source) in [(goals_key, goals), (map_key, map)] {
        let queryable = session
            .declare_queryable(k.clone())
            .await
            .map_err(zerr(format!("queryable {k}")))?;
        tasks.push(tokio::spawn(async move {
            while let Ok(query) = queryable.recv_async().await {
                let bytes = Arc::clone(&source.borrow());
                let bytes = bytes.as_ref().clone();
                if let Err(e) = query
                    .reply(k.clone(), bytes)
                    .encoding(Encoding::APPLICATION_JSON)
                    .await
                {
                    eprintln!("warning: {k}: cannot reply: {e}");
                }
            }
        }));
    }

    if let Some(store) = sessions {
        tasks.extend(declare_sessions(session, chair, store).await?);
    }

    let alive = key(chair, suffix::ALIVE);
    let token = session
        .liveliness()
        .declare_token(alive.clone())
        .await
        .map_err(zerr(format!("liveliness token {alive}")))?;
    Ok(BusNode { token, tasks })
}

/// The `sessions` queryable (the list) and `sessions/*` (one file's chunk). Both read the disk
/// on tokio's blocking pool, never on the tick.
async fn declare_sessions(
    session: &Session,
    chair: &ChairId,
    store: Arc<SessionStore>,
) -> Result<Vec<tokio::task::JoinHandle<()>>> {
    let list_key = key(chair, suffix::SESSIONS);
    let chunk_key = format!("{list_key}/*");
    let list = session
        .declare_queryable(list_key.clone())
        .await
        .map_err(|e| anyhow!("Zenoh: cannot declare queryable {list_key}: {e}"))?;
    let chunks = session
        .declare_queryable(chunk_key.clone())
        .await
        .map_err(|e| anyhow!("Zenoh: cannot declare queryable {chunk_key}: {e}"))?;
    let list_store = Arc::clone(&store);
    let list_task = tokio::spawn(async move {
        while let Ok(query) = list.recv_async().await {
            let store = Arc::clone(&list_store);
            let bytes = tokio::task::spawn_blocking(move || {
                serde_json::to_vec(&store.list(now_unix_ms())).unwrap_or_default()
            })
            .await
            .unwrap_or_default();
            if let Err(e) = query
                .reply(list_key.clone(), bytes)
                .encoding(Encoding::APPLICATION_JSON)
                .await
            {
                eprintln!("warning: {list_key}: cannot reply: {e}");
            }
        }
    });
    let chunk_task = tokio::spawn(async move {
        while let Ok(query) = chunks.recv_async().await {
            let id = query
                .key_expr()
                .as_str()
                .rsplit('/')
                .next()
                .unwrap_or_default()
                .to_string();
            let parameters: std::collections::HashMap<String, String> = query
                .parameters()
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect();
            let store = Arc::clone(&store);
            let answer = tokio::task::spawn_blocking(move || {
                let (file, offset, len) = parse_chunk_parameters(|k| parameters.get(k).cloned())?;
                store.chunk(&id, file, offset, len)
            })
            .await
            .unwrap_or_else(|e| Err(format!("the chunk could not be read: {e}")));
            let reply_key = query.key_expr().clone();
            let sent = match answer {
                Ok(chunk) => {
                    query
                        .reply(reply_key, serde_json::to_vec(&chunk).unwrap_or_default())
                        .encoding(Encoding::APPLICATION_JSON)
                        .await
                }
                Err(error) => {
                    let refused = ControlReply::refused(error);
                    query
                        .reply_err(serde_json::to_vec(&refused).unwrap_or_default())
                        .encoding(Encoding::APPLICATION_JSON)
                        .await
                }
            };
            if let Err(e) = sent {
                eprintln!("warning: {chunk_key}: cannot reply: {e}");
            }
        }
    });
    Ok(vec![list_task, chunk_task])
}

/// Hands a request to the tick and waits (bounded) for its answer.
async fn forward(
    control: &mpsc::Sender<ControlMsg>,
    kind: ControlKind,
    query: &Query,
) -> ControlReply {
    let body = query
        .payload()
        .map(|p| p.to_bytes().to_vec())
        .unwrap_or_default();
    let (reply, answer) = oneshot::channel();
    let timeout = ctl_answer_within(kind.name());
    match control.try_send(ControlMsg { kind, body, reply }) {
        Ok(()) => match tokio::time::timeout(timeout, answer).await {
            Ok(Ok(reply)) => reply,
            Ok(Err(_)) => ControlReply::refused("the control loop has stopped"),
            Err(_) => ControlReply::refused(format!(
                "the control loop did not answer within {} s",
                timeout.as_secs_f64()
            )),
        },
        Err(mpsc::error::TrySendError::Full(_)) => {
            ControlReply::refused("too many requests waiting for the control loop")
        }
        Err(mpsc::error::TrySendError::Closed(_)) => {
            ControlReply::refused("the control loop has stopped")
        }
    }
}

/// Puts every queued message on its key. A put that fails (no route, a closed session) is
/// dropped: telemetry is best effort, and the tick never sees it.
async fn publish_loop(
    publishers: Vec<zenoh::pubsub::Publisher<'static>>,
    mut outgoing: mpsc::Receiver<Outgoing>,
) {
    while let Some((topic, bytes)) = outgoing.recv().await {
        if let Some(publisher) = publishers.get(topic.index()) {
            let _ = publisher.put(bytes).await;
        }
    }
}
