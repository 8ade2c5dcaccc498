//! Who else is on the ROS 2 graph: every rmw_zenoh liveliness token of the domain, kept up to
//! date, so the agent can say which node publishes its scan and who listens to its commands,
//! and warn — once per endpoint — about a publisher whose type or type hash differs from the
//! agent's (a Humble robot seen by a Jazzy-configured agent, say), whose samples it would
//! otherwise never receive without knowing why.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use anyhow::{Result, anyhow};
use tokio::sync::watch;
use wheelchair_ros2::msg::MessageType;
use wheelchair_ros2::names::TopicName;
use wheelchair_ros2::rmw_zenoh::{ADMIN_SPACE, EntityKind, EntityToken, TypeHashMode};
use zenoh::Session;
use zenoh::sample::SampleKind;

/// An endpoint the agent has: what it expects to find on the graph across from it.
#[derive(Debug, Clone)]
pub struct Expected {
    pub topic: TopicName,
    pub ty: MessageType,
    /// the kind the counterpart has: a publisher for the agent's subscriptions
    pub counterpart: EntityKind,
}

/// The live tokens of the domain, by key.
#[derive(Debug, Clone)]
pub struct Graph {
    tokens: Arc<Mutex<BTreeMap<String, EntityToken>>>,
    /// counts the changes, for whoever waits for one
    changes: Arc<watch::Sender<u64>>,
}

impl Graph {
    fn new() -> Self {
        Self {
            tokens: Arc::default(),
            changes: Arc::new(watch::channel(0).0),
        }
    }

    /// A receiver that sees every change of the graph (`changed().await`).
    pub fn changes(&self) -> watch::Receiver<u64> {
        self.changes.subscribe()
    }

    /// Endpoints of `kind` on `topic` (another node's or our own).
    pub fn endpoints(&self, kind: EntityKind, topic: &str) -> Vec<EntityToken> {
        let tokens = self
            .tokens
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        tokens
            .values()
            .filter(|t| t.kind == kind && t.topic.as_ref().is_some_and(|x| x.name == topic))
            .cloned()
            .collect()
    }

    /// Fully qualified names of the nodes on the graph.
    pub fn nodes(&self) -> Vec<String> {
        let tokens = self
            .tokens
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        tokens
            .values()
            .filter(|t| t.kind == EntityKind::Node)
            .map(EntityToken::node_fqn)
            .collect()
    }

    /// Watches the domain's tokens (those already there, then changes); `own_zid` is this
    /// session's, whose tokens are recorded but not reported. Returns the subscriber, which
    /// must be kept.
    pub async fn watch(
        session: &Session,
        domain: u32,
        own_zid: String,
        expected: Vec<Expected>,
        mode: TypeHashMode,
    ) -> Result<(Self, zenoh::pubsub::Subscriber<()>)> {
        let graph = Graph::new();
        let tokens = Arc::clone(&graph.tokens);
        let changes = Arc::clone(&graph.changes);
        let key = format!("{ADMIN_SPACE}/{domain}/**");
        let subscriber = session
            .liveliness()
            .declare_subscriber(key.clone())
            .history(true)
            .callback(move |sample| {
                let key = sample.key_expr().as_str().to_string();
                let mut tokens = tokens
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner);
                changes.send_modify(|n| *n += 1);
                if sample.kind() == SampleKind::Delete {
                    if let Some(gone) = tokens.remove(&key)
                        && gone.zid != own_zid
                        && let Some(line) = describe(&gone, &expected, mode)
                    {
                        eprintln!("ros2: gone: {line}");
                    }
                    return;
                }
                let Ok(token) = EntityToken::parse(&key) else {
                    return;
                };
                if token.zid != own_zid
                    && !tokens.contains_key(&key)
                    && let Some(line) = describe(&token, &expected, mode)
                {
                    eprintln!("ros2: {line}");
                }
                tokens.insert(key, token);
            })
            .await
            .map_err(|e| anyhow!("Zenoh: cannot watch the ROS graph ({key}): {e}"))?;
        Ok((graph, subscriber))
    }
}

/// A line about a token that concerns one of the agent's endpoints; `None` otherwise.
fn describe(token: &EntityToken, expected: &[Expected], mode: TypeHashMode) -> Option<String> {
    let topic = token.topic.as_ref()?;
    let want = expected
        .iter()
        .find(|e| e.counterpart == token.kind && e.topic.as_str() == topic.name)?;
    let role = match token.kind {
        EntityKind::Publisher => "publisher",
        _ => "subscriber",
    };
    let ours = (want.ty.dds_name(), mode.hash_of(&want.ty));
    if (topic.dds_type.as_str(), topic.hash.as_str()) == (ours.0.as_str(), ours.1) {
        Some(format!(
            "{role} of {} on node {}",
            topic.name,
            token.node_fqn()
        ))
    } else {
        Some(format!(
            "warning: the {role} of {} on node {} has type {} {}; this agent uses {} {}, so they \
             do not hear each other (for a Humble robot set ros2.type_hash = \"none\")",
            topic.name,
            token.node_fqn(),
            topic.dds_type,
            topic.hash,
            ours.0,
            ours.1
        ))
    }
}

#[cfg(test)]
mod tests {
    use wheelchair_ros2::msg::{LaserScan, Message};
    use wheelchair_ros2::names::{Namespace, NodeName};
    use wheelchair_ros2::rmw_zenoh::{Endpoint, NodeIdentity, Qos};

    use super::*;

    fn scan_publisher_token(mode: TypeHashMode) -> EntityToken {
        let node = NodeIdentity {
            domain: 0,
            zid: "1234".into(),
            node_id: 0,
            enclave: "/".into(),
            namespace: Namespace::root(),
            name: NodeName::parse("laser_driver").expect("name"),
        };
        let endpoint = Endpoint {
            entity_id: 3,
            kind: EntityKind::Publisher,
            topic: TopicName::parse("/scan").expect("topic"),
            ty: LaserScan::TYPE,
            qos: Qos::SENSOR_DATA,
        };
        EntityToken::parse(&node.endpoint_token(&endpoint, mode)).expect("parses")
    }

    fn expected() -> Vec<Expected> {
        vec![Expected {
            topic: TopicName::parse("/scan").expect("topic"),
            ty: LaserScan::TYPE,
            counterpart: EntityKind::Publisher,
        }]
    }

    #[test]
    fn a_matching_publisher_is_named() {
        let line = describe(
            &scan_publisher_token(TypeHashMode::Rihs01),
            &expected(),
            TypeHashMode::Rihs01,
        );
        assert_eq!(
            line.as_deref(),
            Some("publisher of /scan on node /laser_driver")
        );
    }

    #[test]
    fn a_humble_publisher_seen_by_a_jazzy_agent_is_a_warning() {
        let line = describe(
            &scan_publisher_token(TypeHashMode::NotSupported),
            &expected(),
            TypeHashMode::Rihs01,
        )
        .expect("concerns /scan");
        assert!(
            line.starts_with("warning: the publisher of /scan"),
            "{line}"
        );
        assert!(line.contains("TypeHashNotSupported"), "{line}");
        assert!(line.contains("ros2.type_hash = \"none\""), "{line}");
        // and an agent set for Humble hears it
        let line = describe(
            &scan_publisher_token(TypeHashMode::NotSupported),
            &expected(),
            TypeHashMode::NotSupported,
        );
        assert_eq!(
            line.as_deref(),
            Some("publisher of /scan on node /laser_driver")
        );
    }

    #[test]
    fn other_topics_and_kinds_are_not_reported() {
        let mut token = scan_publisher_token(TypeHashMode::Rihs01);
        token.kind = EntityKind::Subscription;
        assert_eq!(describe(&token, &expected(), TypeHashMode::Rihs01), None);
        let mut token = scan_publisher_token(TypeHashMode::Rihs01);
        if let Some(topic) = &mut token.topic {
            topic.name = "/other".into();
        }
        assert_eq!(describe(&token, &expected(), TypeHashMode::Rihs01), None);
    }
}
