//! The wire format of rmw_zenoh (ROS 2 Jazzy and later), all in one place because upstream
//! may still change it (rmw_zenoh issue 643 proposes shorter keys). Read from
//! `ros2/rmw_zenoh`: `docs/design.md`, `rmw_zenoh_cpp/src/detail/liveliness_utils.cpp`
//! (keys, tokens, QoS strings), `attachment_helpers.cpp` (the attachment), `qos.cpp` (the
//! defaults a QoS string leaves out), `rmw_publisher_data.cpp` and `rmw_subscription_data.cpp`
//! (which keys are declared, and that a sample without an attachment is dropped).
//!
//! - Data key: `<domain>/<topic without its leading slash>/<dds type>/<type hash>`, e.g.
//!   `0/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45…`; Humble's rmw_zenoh puts
//!   `TypeHashNotSupported` in the hash slot ([`TypeHashMode`]).
//! - Liveliness tokens: `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/<NN|MP|MS>/<enclave>/
//!   <namespace>/<node>[/<topic>/<dds type>/<hash>/<qos>]`, each name with `/` mangled to `%`.
//! - The attachment of every sample: sequence number, source timestamp and publisher GID, in
//!   zenoh-ext's serialisation ([`Attachment`]).

use thiserror::Error;

use crate::msg::MessageType;
use crate::names::{Namespace, NodeName, TopicName};

/// The first chunk of every liveliness token.
pub const ADMIN_SPACE: &str = "@ros2_lv";

/// What Humble's rmw_zenoh puts where later distributions put the RIHS01 hash.
pub const TYPE_HASH_NOT_SUPPORTED: &str = "TypeHashNotSupported";

/// Which distribution's type-hash slot to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TypeHashMode {
    /// Jazzy and later: the RIHS01 hash of the type
    #[default]
    Rihs01,
    /// Humble: the constant [`TYPE_HASH_NOT_SUPPORTED`]
    NotSupported,
}

impl TypeHashMode {
    /// The hash slot for `ty`.
    pub fn hash_of(self, ty: &MessageType) -> &'static str {
        match self {
            TypeHashMode::Rihs01 => ty.hash,
            TypeHashMode::NotSupported => TYPE_HASH_NOT_SUPPORTED,
        }
    }
}

/// A name with every `/` replaced by `%` (so it fits in one chunk of a key).
pub fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

/// The inverse of [`mangle`].
pub fn demangle(chunk: &str) -> String {
    chunk.replace('%', "/")
}

/// The key a topic's samples are put on.
pub fn topic_key(domain: u32, topic: &TopicName, ty: &MessageType, mode: TypeHashMode) -> String {
    format!(
        "{domain}/{}/{}/{}",
        topic.as_str().trim_matches('/'),
        ty.dds_name(),
        mode.hash_of(ty)
    )
}

/// QoS reliability, with rmw's enum values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    Reliable = 1,
    BestEffort = 2,
}

/// QoS durability, with rmw's enum values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    TransientLocal = 1,
    Volatile = 2,
}

/// The QoS of an endpoint as far as this agent uses it: keep-last history of `depth`, no
/// deadline, lifespan or liveliness lease (all "infinite", rmw_zenoh's defaults).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub reliability: Reliability,
    pub durability: Durability,
    pub depth: u32,
}

impl Qos {
    /// rclcpp's default: reliable, volatile, keep last 10.
    pub const DEFAULT: Qos = Qos {
        reliability: Reliability::Reliable,
        durability: Durability::Volatile,
        depth: 10,
    };
    /// rclcpp's `SensorDataQoS`: best effort, volatile, keep last 5 (laser drivers publish so).
    pub const SENSOR_DATA: Qos = Qos {
        reliability: Reliability::BestEffort,
        durability: Durability::Volatile,
        depth: 5,
    };
    /// A latched map, as Nav2's map_server and slam_toolbox publish it: reliable, transient
    /// local, keep last 1.
    pub const LATCHED: Qos = Qos {
        reliability: Reliability::Reliable,
        durability: Durability::TransientLocal,
        depth: 1,
    };
    /// tf2's listener on `/tf`: reliable, volatile, keep last 100.
    pub const TF: Qos = Qos {
        reliability: Reliability::Reliable,
        durability: Durability::Volatile,
        depth: 100,
    };
    /// tf2's listener on `/tf_static`: reliable, transient local, keep last 100.
    pub const TF_STATIC: Qos = Qos {
        reliability: Reliability::Reliable,
        durability: Durability::TransientLocal,
        depth: 100,
    };

    /// rmw_zenoh's QoS chunk of a token:
    /// `reliability:durability:history,depth:deadline_s,deadline_ns:lifespan_s,lifespan_ns:
    /// liveliness,lease_s,lease_ns`, each field left empty when it equals rmw_zenoh's default
    /// (reliable, volatile, keep last, depth 42, infinite durations, automatic liveliness).
    pub fn to_token_chunk(&self) -> String {
        let reliability = match self.reliability {
            Reliability::Reliable => String::new(),
            other => (other as u8).to_string(),
        };
        let durability = match self.durability {
            Durability::Volatile => String::new(),
            other => (other as u8).to_string(),
        };
        let depth = if self.depth == RMW_ZENOH_DEFAULT_DEPTH {
            String::new()
        } else {
            self.depth.to_string()
        };
        format!("{reliability}:{durability}:,{depth}:,:,:,,")
    }
}

/// The depth rmw_zenoh assumes when a QoS string leaves it out (`qos.cpp`).
pub const RMW_ZENOH_DEFAULT_DEPTH: u32 = 42;

/// The kind of a graph entity, as the token's sixth chunk names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntityKind {
    Node,
    Publisher,
    Subscription,
    Service,
    Client,
}

impl EntityKind {
    pub fn as_str(self) -> &'static str {
        match self {
            EntityKind::Node => "NN",
            EntityKind::Publisher => "MP",
            EntityKind::Subscription => "MS",
            EntityKind::Service => "SS",
            EntityKind::Client => "SC",
        }
    }

    fn parse(chunk: &str) -> Option<Self> {
        Some(match chunk {
            "NN" => EntityKind::Node,
            "MP" => EntityKind::Publisher,
            "MS" => EntityKind::Subscription,
            "SS" => EntityKind::Service,
            "SC" => EntityKind::Client,
            _ => return None,
        })
    }
}

/// Who a node is on the graph.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    pub domain: u32,
    /// the Zenoh session id, as `ZenohId`'s `Display` writes it (lowercase hex)
    pub zid: String,
    /// the node's id in its context (rmw_zenoh numbers nodes and their entities from one
    /// counter per context)
    pub node_id: u64,
    /// the security enclave, `/` by default
    pub enclave: String,
    pub namespace: Namespace,
    pub name: NodeName,
}

impl NodeIdentity {
    fn prefix(&self, entity_id: u64, kind: EntityKind) -> String {
        format!(
            "{ADMIN_SPACE}/{}/{}/{}/{entity_id}/{}/{}/{}/{}",
            self.domain,
            self.zid,
            self.node_id,
            kind.as_str(),
            mangle(&self.enclave),
            mangle(self.namespace.as_str()),
            mangle(self.name.as_str()),
        )
    }

    /// The node's own token (its entity id is its node id).
    pub fn node_token(&self) -> String {
        self.prefix(self.node_id, EntityKind::Node)
    }

    /// The token of one of the node's publishers or subscriptions.
    pub fn endpoint_token(&self, endpoint: &Endpoint, mode: TypeHashMode) -> String {
        format!(
            "{}/{}/{}/{}/{}",
            self.prefix(endpoint.entity_id, endpoint.kind),
            mangle(endpoint.topic.as_str()),
            mangle(&endpoint.ty.dds_name()),
            mode.hash_of(&endpoint.ty),
            endpoint.qos.to_token_chunk()
        )
    }
}

/// A publisher or subscription of a node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Endpoint {
    pub entity_id: u64,
    pub kind: EntityKind,
    pub topic: TopicName,
    pub ty: MessageType,
    pub qos: Qos,
}

/// rmw_zenoh's GID of an entity: the XXH3-128 of its liveliness token, low 64 bits then high
/// 64 bits, each little-endian (any unique 16 bytes would interoperate; these are the ones
/// rmw_zenoh itself would give the entity).
pub fn gid(token: &str) -> [u8; 16] {
    let hash = xxhash_rust::xxh3::xxh3_128(token.as_bytes());
    let mut out = [0u8; 16];
    out[..8].copy_from_slice(&(hash as u64).to_le_bytes());
    out[8..].copy_from_slice(&((hash >> 64) as u64).to_le_bytes());
    out
}

/// The attachment rmw_zenoh puts on every sample (and without which its subscribers drop the
/// sample): zenoh-ext's serialisation of `(i64 sequence number, i64 source timestamp, [u8; 16]
/// GID)`, i.e. two little-endian `i64`, the LEB128 length 16 and the 16 bytes: 33 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    /// per publisher, from 1
    pub sequence_number: i64,
    /// when the sample was published, ns since the UNIX epoch
    pub source_timestamp_ns: i64,
    pub gid: [u8; 16],
}

/// The length of an [`Attachment`] as rmw_zenoh writes it.
pub const ATTACHMENT_LEN: usize = 8 + 8 + 1 + 16;

/// An attachment that is not rmw_zenoh's.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum AttachmentError {
    #[error("attachment of {0} bytes: too short for a sequence number, a timestamp and a GID")]
    TooShort(usize),
    #[error("attachment GID length {announced} with {left} bytes left")]
    BadGid { announced: u64, left: usize },
}

impl Attachment {
    pub fn encode(&self) -> [u8; ATTACHMENT_LEN] {
        let mut out = [0u8; ATTACHMENT_LEN];
        out[..8].copy_from_slice(&self.sequence_number.to_le_bytes());
        out[8..16].copy_from_slice(&self.source_timestamp_ns.to_le_bytes());
        out[16] = 16;
        out[17..].copy_from_slice(&self.gid);
        out
    }

    /// Reads an attachment. The GID may have any length (distributions differ in its size):
    /// its first 16 bytes are kept, zero-padded.
    pub fn decode(bytes: &[u8]) -> Result<Self, AttachmentError> {
        let (Some(seq), Some(ts)) = (bytes.get(..8), bytes.get(8..16)) else {
            return Err(AttachmentError::TooShort(bytes.len()));
        };
        let rest = bytes.get(16..).unwrap_or_default();
        // LEB128 length (zenoh-ext's VarInt), at most 10 bytes
        let mut announced: u64 = 0;
        let mut used = 0;
        loop {
            let Some(&b) = rest.get(used) else {
                return Err(AttachmentError::TooShort(bytes.len()));
            };
            if used >= 10 {
                return Err(AttachmentError::BadGid {
                    announced: u64::MAX,
                    left: rest.len(),
                });
            }
            announced |= u64::from(b & 0x7f) << (7 * used);
            used += 1;
            if b & 0x80 == 0 {
                break;
            }
        }
        let left = rest.len() - used;
        if announced != left as u64 {
            return Err(AttachmentError::BadGid { announced, left });
        }
        let mut gid = [0u8; 16];
        let body = &rest[used..];
        let n = body.len().min(16);
        gid[..n].copy_from_slice(&body[..n]);
        let word = |s: &[u8]| {
            let mut a = [0u8; 8];
            a.copy_from_slice(s);
            i64::from_le_bytes(a)
        };
        Ok(Self {
            sequence_number: word(seq),
            source_timestamp_ns: word(ts),
            gid,
        })
    }
}

/// A liveliness token read back (another node's, found on the graph).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EntityToken {
    pub domain: u32,
    pub zid: String,
    pub node_id: String,
    pub entity_id: String,
    pub kind: EntityKind,
    pub enclave: String,
    pub namespace: String,
    pub node_name: String,
    /// publishers, subscriptions, services and clients: what they are on
    pub topic: Option<TokenTopic>,
}

/// The topic part of an endpoint's token.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TokenTopic {
    /// the fully qualified name, `/scan`
    pub name: String,
    /// the DDS-style type name, `sensor_msgs::msg::dds_::LaserScan_`
    pub dds_type: String,
    /// `RIHS01_…` or [`TYPE_HASH_NOT_SUPPORTED`]
    pub hash: String,
    /// the QoS chunk as written
    pub qos: String,
}

/// A key that is not an rmw_zenoh liveliness token.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum TokenError {
    #[error("not under {ADMIN_SPACE}")]
    AdminSpace,
    #[error("{0} chunks: a token has 9 (a node) or 13 (an endpoint)")]
    Chunks(usize),
    #[error("domain {0:?} is not a number")]
    Domain(String),
    #[error("entity kind {0:?} is none of NN, MP, MS, SS, SC")]
    Kind(String),
    #[error("an empty chunk")]
    Empty,
}

impl EntityToken {
    /// Reads a token as rmw_zenoh's `Entity::make(keyexpr)` does.
    pub fn parse(key: &str) -> Result<Self, TokenError> {
        let chunks: Vec<&str> = key.split('/').collect();
        if chunks.first() != Some(&ADMIN_SPACE) {
            return Err(TokenError::AdminSpace);
        }
        if chunks.len() != 9 && chunks.len() != 13 {
            return Err(TokenError::Chunks(chunks.len()));
        }
        if chunks.iter().any(|c| c.is_empty()) {
            return Err(TokenError::Empty);
        }
        let domain = chunks[1]
            .parse()
            .map_err(|_| TokenError::Domain(chunks[1].to_string()))?;
        let kind =
            EntityKind::parse(chunks[5]).ok_or_else(|| TokenError::Kind(chunks[5].into()))?;
        let topic = (chunks.len() == 13).then(|| TokenTopic {
            name: demangle(chunks[9]),
            dds_type: demangle(chunks[10]),
            hash: demangle(chunks[11]),
            qos: chunks[12].to_string(),
        });
        Ok(Self {
            domain,
            zid: chunks[2].into(),
            node_id: chunks[3].into(),
            entity_id: chunks[4].into(),
            kind,
            enclave: demangle(chunks[6]),
            namespace: demangle(chunks[7]),
            node_name: demangle(chunks[8]),
            topic,
        })
    }

    /// The node's fully qualified name, `/ns/name`.
    pub fn node_fqn(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.node_name)
        } else {
            format!("{}/{}", self.namespace, self.node_name)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{LaserScan, Message, Twist};

    fn node() -> NodeIdentity {
        NodeIdentity {
            domain: 0,
            zid: "1f2e3d4c".into(),
            node_id: 0,
            enclave: "/".into(),
            namespace: Namespace::parse("/").expect("ns"),
            name: NodeName::parse("wheelchair_agent").expect("name"),
        }
    }

    #[test]
    fn data_keys_strip_the_leading_slash_only() {
        let topic = TopicName::parse("/chair1/cmd_vel").expect("topic");
        assert_eq!(
            topic_key(3, &topic, &Twist::TYPE, TypeHashMode::Rihs01),
            "3/chair1/cmd_vel/geometry_msgs::msg::dds_::Twist_/\
             RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"
        );
        assert_eq!(
            topic_key(0, &topic, &Twist::TYPE, TypeHashMode::NotSupported),
            "0/chair1/cmd_vel/geometry_msgs::msg::dds_::Twist_/TypeHashNotSupported"
        );
    }

    #[test]
    fn qos_chunks_match_rmw_zenoh() {
        assert_eq!(Qos::DEFAULT.to_token_chunk(), "::,10:,:,:,,");
        assert_eq!(Qos::SENSOR_DATA.to_token_chunk(), "2::,5:,:,:,,");
        assert_eq!(Qos::LATCHED.to_token_chunk(), ":1:,1:,:,:,,");
        let depth_42 = Qos {
            depth: 42,
            ..Qos::DEFAULT
        };
        assert_eq!(depth_42.to_token_chunk(), "::,:,:,:,,");
    }

    #[test]
    fn tokens_mangle_every_name() {
        let node = NodeIdentity {
            namespace: Namespace::parse("/chair1").expect("ns"),
            ..node()
        };
        assert_eq!(
            node.node_token(),
            "@ros2_lv/0/1f2e3d4c/0/0/NN/%/%chair1/wheelchair_agent"
        );
        let endpoint = Endpoint {
            entity_id: 4,
            kind: EntityKind::Subscription,
            topic: TopicName::parse("/chair1/scan").expect("topic"),
            ty: LaserScan::TYPE,
            qos: Qos::SENSOR_DATA,
        };
        let token = node.endpoint_token(&endpoint, TypeHashMode::Rihs01);
        assert_eq!(
            token,
            "@ros2_lv/0/1f2e3d4c/0/4/MS/%/%chair1/wheelchair_agent/%chair1%scan/\
             sensor_msgs::msg::dds_::LaserScan_/\
             RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828/2::,5:,:,:,,"
        );
        let back = EntityToken::parse(&token).expect("parses");
        assert_eq!(back.kind, EntityKind::Subscription);
        assert_eq!(back.node_fqn(), "/chair1/wheelchair_agent");
        let topic = back.topic.expect("topic");
        assert_eq!(topic.name, "/chair1/scan");
        assert_eq!(topic.dds_type, "sensor_msgs::msg::dds_::LaserScan_");
        assert_eq!(
            EntityToken::parse(&node.node_token()).map(|t| t.topic),
            Ok(None)
        );
    }

    #[test]
    fn bad_tokens_are_named() {
        assert_eq!(EntityToken::parse("x/0"), Err(TokenError::AdminSpace));
        assert_eq!(
            EntityToken::parse("@ros2_lv/0/a"),
            Err(TokenError::Chunks(3))
        );
        assert_eq!(
            EntityToken::parse("@ros2_lv/x/z/0/0/NN/%/%/n"),
            Err(TokenError::Domain("x".into()))
        );
        assert_eq!(
            EntityToken::parse("@ros2_lv/0/z/0/0/XX/%/%/n"),
            Err(TokenError::Kind("XX".into()))
        );
    }

    #[test]
    fn attachment_is_33_bytes_and_round_trips() {
        let a = Attachment {
            sequence_number: 1,
            source_timestamp_ns: 1_700_000_000_123_456_789,
            gid: gid("@ros2_lv/0/1f2e3d4c/0/0/NN/%/%/wheelchair_agent"),
        };
        let bytes = a.encode();
        assert_eq!(bytes.len(), 33);
        assert_eq!(&bytes[..8], &1i64.to_le_bytes());
        assert_eq!(bytes[16], 0x10);
        assert_eq!(Attachment::decode(&bytes), Ok(a));
        for len in 0..bytes.len() {
            assert!(Attachment::decode(&bytes[..len]).is_err(), "{len}");
        }
        // a longer GID (other distributions) keeps its first 16 bytes
        let mut long = bytes[..16].to_vec();
        long.push(24);
        long.extend(0..24u8);
        let back = Attachment::decode(&long).expect("24-byte GID");
        assert_eq!(back.gid[..], (0..16u8).collect::<Vec<_>>()[..]);
    }

    #[test]
    fn gid_is_xxh3_128_low_then_high() {
        // XXH3-128 of the empty input: 0x99aa06d3014798d86001c324468d497f (reference value)
        let g = gid("");
        assert_eq!(&g[..8], &0x6001_c324_468d_497f_u64.to_le_bytes());
        assert_eq!(&g[8..], &0x99aa_06d3_0147_98d8_u64.to_le_bytes());
    }
}
