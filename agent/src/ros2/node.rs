//! A ROS 2 node on a Zenoh session, declared exactly as rmw_zenoh declares one: a liveliness
//! token for the node and one per publisher and subscription (so `ros2 node list` and `ros2
//! topic list` show them), samples on rmw_zenoh's data keys with its attachment, and zenoh-ext's
//! advanced publisher and subscriber for transient-local topics (`/map`, `/tf_static`), whose
//! late joiners get the latched sample. The format itself is `wheelchair_ros2::rmw_zenoh`.

use std::marker::PhantomData;
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::{Result, anyhow};
use wheelchair_ros2::cdr::CdrError;
use wheelchair_ros2::msg::Message;
use wheelchair_ros2::names::{Namespace, NodeName, TopicName};
use wheelchair_ros2::rmw_zenoh::{
    Attachment, Durability, Endpoint, EntityKind, NodeIdentity, Qos, Reliability, TypeHashMode,
    gid, topic_key,
};
use zenoh::Session;
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::qos::{CongestionControl, Priority};
use zenoh_ext::{
    AdvancedPublisher, AdvancedPublisherBuilderExt, AdvancedSubscriber,
    AdvancedSubscriberBuilderExt, CacheConfig, HistoryConfig, MissDetectionConfig, RecoveryConfig,
};

/// The period of the heartbeat a reliable transient-local publisher sends so that
/// subscribers notice a missed sample (rmw_zenoh's `SAMPLE_MISS_DETECTION_HEARTBEAT_PERIOD`).
const HEARTBEAT: Duration = Duration::from_millis(500);

/// Nanoseconds since the UNIX epoch on this computer's clock (rmw_zenoh's source timestamp).
pub fn now_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

/// One node: its identity on the graph and its entity counter.
#[derive(Debug)]
pub struct RosNode {
    session: Session,
    identity: NodeIdentity,
    mode: TypeHashMode,
    next_entity_id: AtomicU64,
    _token: LivelinessToken,
}

/// A declared publisher of `M`.
#[derive(Debug)]
pub struct RosPublisher<M> {
    inner: PublisherKind,
    key: String,
    token_key: String,
    gid: [u8; 16],
    sequence: AtomicI64,
    _token: LivelinessToken,
    _message: PhantomData<fn(&M)>,
}

enum PublisherKind {
    Plain(zenoh::pubsub::Publisher<'static>),
    Advanced(AdvancedPublisher<'static>),
}

impl std::fmt::Debug for PublisherKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PublisherKind::Plain(_) => "Plain",
            PublisherKind::Advanced(_) => "Advanced",
        })
    }
}

/// A declared subscription; dropping it undeclares it.
#[derive(Debug)]
pub struct RosSubscription {
    pub key: String,
    pub token_key: String,
    _inner: SubscriptionKind,
    _token: LivelinessToken,
}

/// Held for its `Drop`, which undeclares the subscriber.
enum SubscriptionKind {
    Plain {
        _subscriber: zenoh::pubsub::Subscriber<()>,
    },
    Advanced {
        _subscriber: AdvancedSubscriber<()>,
    },
}

impl std::fmt::Debug for SubscriptionKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SubscriptionKind::Plain { .. } => "Plain",
            SubscriptionKind::Advanced { .. } => "Advanced",
        })
    }
}

/// What a subscription hands its callback: the decoded message (or why it could not be
/// decoded) and the sample's attachment, when it has a valid one.
pub type Received<M> = (Result<M, CdrError>, Option<Attachment>);

impl RosNode {
    /// Declares the node on the graph (its `NN` token). Its id is 0 and its entities count
    /// from 1, as in a context with one node.
    pub async fn declare(
        session: &Session,
        domain: u32,
        namespace: Namespace,
        name: NodeName,
        mode: TypeHashMode,
    ) -> Result<Self> {
        let identity = NodeIdentity {
            domain,
            zid: session.zid().to_string(),
            node_id: 0,
            enclave: "/".into(),
            namespace,
            name,
        };
        let key = identity.node_token();
        let token = session
            .liveliness()
            .declare_token(key.clone())
            .await
            .map_err(|e| anyhow!("Zenoh: cannot declare the ROS node's token {key}: {e}"))?;
        Ok(Self {
            session: session.clone(),
            identity,
            mode,
            next_entity_id: AtomicU64::new(1),
            _token: token,
        })
    }

    pub fn identity(&self) -> &NodeIdentity {
        &self.identity
    }

    /// The node's fully qualified name, `/ns/name`.
    pub fn fqn(&self) -> String {
        let ns = self.identity.namespace.as_str();
        let name = self.identity.name.as_str();
        if ns == "/" {
            format!("/{name}")
        } else {
            format!("{ns}/{name}")
        }
    }

    fn endpoint<M: Message>(
        &self,
        kind: EntityKind,
        topic: &TopicName,
        qos: Qos,
    ) -> (Endpoint, String, String) {
        let endpoint = Endpoint {
            entity_id: self.next_entity_id.fetch_add(1, Ordering::Relaxed),
            kind,
            topic: topic.clone(),
            ty: M::TYPE,
            qos,
        };
        let key = topic_key(self.identity.domain, topic, &M::TYPE, self.mode);
        let token = self.identity.endpoint_token(&endpoint, self.mode);
        (endpoint, key, token)
    }

    async fn token(&self, key: &str) -> Result<LivelinessToken> {
        self.session
            .liveliness()
            .declare_token(key.to_string())
            .await
            .map_err(|e| anyhow!("Zenoh: cannot declare the liveliness token {key}: {e}"))
    }

    /// Declares a publisher of `M` on `topic`. `urgent` publishers (the motor command) are
    /// sent unbatched on a higher-priority lane.
    pub async fn publisher<M: Message>(
        &self,
        topic: &TopicName,
        qos: Qos,
        urgent: bool,
    ) -> Result<RosPublisher<M>> {
        let (_, key, token_key) = self.endpoint::<M>(EntityKind::Publisher, topic, qos);
        let zerr = |e: zenoh::Error| anyhow!("Zenoh: cannot declare the publisher {key}: {e}");
        let reliability = match qos.reliability {
            Reliability::Reliable => zenoh::qos::Reliability::Reliable,
            Reliability::BestEffort => zenoh::qos::Reliability::BestEffort,
        };
        let priority = if urgent {
            Priority::InteractiveHigh
        } else {
            Priority::DEFAULT
        };
        let builder = self
            .session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Drop)
            .reliability(reliability)
            .priority(priority)
            .express(urgent);
        let inner = match qos.durability {
            Durability::Volatile => PublisherKind::Plain(builder.await.map_err(zerr)?),
            Durability::TransientLocal => {
                let mut advanced = builder
                    .cache(CacheConfig::default().max_samples(qos.depth.max(1) as usize))
                    .publisher_detection();
                if qos.reliability == Reliability::Reliable {
                    advanced = advanced.sample_miss_detection(
                        MissDetectionConfig::default().sporadic_heartbeat(HEARTBEAT),
                    );
                }
                PublisherKind::Advanced(advanced.await.map_err(zerr)?)
            }
        };
        let token = self.token(&token_key).await?;
        Ok(RosPublisher {
            inner,
            gid: gid(&token_key),
            key,
            token_key,
            sequence: AtomicI64::new(1),
            _token: token,
            _message: PhantomData,
        })
    }

    /// Declares a subscription to `M` on `topic`; `callback` runs on Zenoh's threads for every
    /// sample, so it must be quick and must not block.
    pub async fn subscribe<M, F>(
        &self,
        topic: &TopicName,
        qos: Qos,
        callback: F,
    ) -> Result<RosSubscription>
    where
        M: Message + 'static,
        F: Fn(Received<M>) + Send + Sync + 'static,
    {
        let (_, key, token_key) = self.endpoint::<M>(EntityKind::Subscription, topic, qos);
        let zerr = |e: zenoh::Error| anyhow!("Zenoh: cannot declare the subscriber {key}: {e}");
        let on_sample = move |sample: zenoh::sample::Sample| {
            let attachment = sample
                .attachment()
                .and_then(|a| Attachment::decode(&a.to_bytes()).ok());
            let bytes = sample.payload().to_bytes();
            callback((M::decode(&bytes), attachment));
        };
        let builder = self.session.declare_subscriber(key.clone());
        let inner = match qos.durability {
            Durability::Volatile => SubscriptionKind::Plain {
                _subscriber: builder.callback(on_sample).await.map_err(zerr)?,
            },
            Durability::TransientLocal => {
                let mut advanced = builder
                    .history(
                        HistoryConfig::default()
                            .detect_late_publishers()
                            .max_samples(qos.depth.max(1) as usize),
                    )
                    .subscriber_detection()
                    .query_timeout(Duration::from_secs(3600));
                if qos.reliability == Reliability::Reliable {
                    advanced = advanced.recovery(RecoveryConfig::default().heartbeat());
                }
                SubscriptionKind::Advanced {
                    _subscriber: advanced.callback(on_sample).await.map_err(zerr)?,
                }
            }
        };
        let token = self.token(&token_key).await?;
        Ok(RosSubscription {
            key,
            token_key,
            _inner: inner,
            _token: token,
        })
    }
}

impl<M: Message> RosPublisher<M> {
    /// Publishes one message with rmw_zenoh's attachment. Never waits on the network
    /// (congestion drops the sample, as rmw_zenoh's keep-last publishers do); fails only when
    /// the session is closed.
    pub fn publish(&self, msg: &M) -> Result<()> {
        let attachment = Attachment {
            sequence_number: self.sequence.fetch_add(1, Ordering::Relaxed),
            source_timestamp_ns: now_ns(),
            gid: self.gid,
        }
        .encode()
        .to_vec();
        let payload = msg.encode();
        match &self.inner {
            PublisherKind::Plain(p) => p.put(payload).attachment(attachment).wait(),
            PublisherKind::Advanced(p) => p.put(payload).attachment(attachment).wait(),
        }
        .map_err(|e| anyhow!("Zenoh: cannot put on {}: {e}", self.key))
    }

    /// The data key samples go on.
    pub fn key(&self) -> &str {
        &self.key
    }

    /// The liveliness token of the publisher.
    pub fn token_key(&self) -> &str {
        &self.token_key
    }
}
