//! `[ros2]` of `config/agent.toml`: the agent's ROS 2 node (`wheelchair agent --ros2`) and the
//! simulated base (`wheelchair sim-robot --ros2`). Raw serde struct with
//! `deny_unknown_fields`, then [`Ros2Config`], whose names are valid ROS names and whose
//! topics are resolved in the namespace; every error names its key.

use std::time::Duration;

use serde::{Deserialize, Serialize};
use wheelchair_ros2::names::{Namespace, NodeName, TopicName};
use wheelchair_ros2::rmw_zenoh::TypeHashMode;

/// Which distribution's type hashes the keys carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RawTypeHash {
    /// Jazzy and later
    Rihs01,
    /// Humble (`TypeHashNotSupported`)
    None,
}

/// What `/cmd_vel` carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CmdVelType {
    /// `geometry_msgs/msg/Twist`
    Twist,
    /// `geometry_msgs/msg/TwistStamped` (Jazzy's `diff_drive_controller`)
    TwistStamped,
}

/// `[ros2]` as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawRos2 {
    pub domain_id: u32,
    pub namespace: String,
    pub node_name: String,
    pub type_hash: RawTypeHash,
    pub scan_topic: String,
    pub odom_topic: String,
    pub joy_topic: String,
    pub tf_topic: String,
    pub tf_static_topic: String,
    pub map_topic: String,
    pub cmd_vel_topic: String,
    pub cmd_vel_type: CmdVelType,
    pub map_frame: String,
    pub base_frame: String,
    pub joy_forward_axis: u32,
    pub joy_turn_axis: u32,
    pub joy_forward_scale: f64,
    pub joy_turn_scale: f64,
    pub joy_enable_button: i32,
    pub map_wait_s: f64,
}

impl Default for RawRos2 {
    fn default() -> Self {
        Self {
            domain_id: 0,
            namespace: "/".into(),
            node_name: "wheelchair_agent".into(),
            type_hash: RawTypeHash::Rihs01,
            scan_topic: "scan".into(),
            odom_topic: "odom".into(),
            joy_topic: "joy".into(),
            tf_topic: "/tf".into(),
            tf_static_topic: "/tf_static".into(),
            map_topic: "map".into(),
            cmd_vel_topic: "cmd_vel".into(),
            cmd_vel_type: CmdVelType::Twist,
            map_frame: "map".into(),
            base_frame: "base_link".into(),
            joy_forward_axis: 1,
            joy_turn_axis: 0,
            joy_forward_scale: 1.0,
            joy_turn_scale: 1.0,
            joy_enable_button: -1,
            map_wait_s: 30.0,
        }
    }
}

/// ROS's domain ids (`ROS_DOMAIN_ID`).
pub const MAX_DOMAIN_ID: u32 = 232;

/// How `/joy` becomes the chair's stick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JoyMapping {
    pub forward_axis: usize,
    pub turn_axis: usize,
    /// forward deflection = `axes[forward_axis] · forward_scale`, clamped to [-1, 1]
    pub forward_scale: f64,
    /// turn deflection (positive turns left) = `axes[turn_axis] · turn_scale`
    pub turn_scale: f64,
    /// the stick reads as centred unless this button is held
    pub enable_button: Option<usize>,
}

/// The resolved topic names.
#[derive(Debug, Clone, PartialEq)]
pub struct Topics {
    pub scan: TopicName,
    pub odom: TopicName,
    /// `None`: the joystick is not on ROS (it comes on Zenoh's `input/joystick`)
    pub joy: Option<TopicName>,
    pub tf: TopicName,
    pub tf_static: TopicName,
    /// `None`: no map topic (`--map` is then required)
    pub map: Option<TopicName>,
    pub cmd_vel: TopicName,
}

/// The validated `[ros2]`, with the command line's overrides.
#[derive(Debug, Clone, PartialEq)]
pub struct Ros2Config {
    pub domain: u32,
    pub namespace: Namespace,
    pub node_name: NodeName,
    pub type_hash: TypeHashMode,
    pub topics: Topics,
    pub cmd_vel_type: CmdVelType,
    pub map_frame: String,
    pub base_frame: String,
    pub joy: JoyMapping,
    pub map_wait: Duration,
}

/// `--ros-domain` and `--ros-namespace`, which win over the file.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Ros2Overrides {
    pub domain: Option<u32>,
    pub namespace: Option<String>,
}

impl Ros2Config {
    /// Validates `[ros2]` with the command line's overrides; the error is `(key, message)`,
    /// the key a dotted key of the file or the flag that set the value.
    pub fn from_raw(raw: &RawRos2, overrides: &Ros2Overrides) -> Result<Self, (String, String)> {
        let err = |key: &str, message: String| (key.to_string(), message);
        let (domain, domain_key) = match overrides.domain {
            Some(d) => (d, "--ros-domain"),
            None => (raw.domain_id, "ros2.domain_id"),
        };
        if domain > MAX_DOMAIN_ID {
            return Err(err(
                domain_key,
                format!("{domain}: must be in [0, {MAX_DOMAIN_ID}]"),
            ));
        }
        let (namespace, namespace_key) = match &overrides.namespace {
            Some(ns) => (ns.as_str(), "--ros-namespace"),
            None => (raw.namespace.as_str(), "ros2.namespace"),
        };
        let namespace =
            Namespace::parse(namespace).map_err(|e| err(namespace_key, e.to_string()))?;
        let node_name =
            NodeName::parse(&raw.node_name).map_err(|e| err("ros2.node_name", e.to_string()))?;
        let topic = |key: &str, text: &str| {
            TopicName::resolve(text, &namespace, &node_name)
                .map_err(|e| err(&format!("ros2.{key}"), e.to_string()))
        };
        let optional = |key: &str, text: &str| {
            if text.is_empty() {
                Ok(None)
            } else {
                topic(key, text).map(Some)
            }
        };
        let topics = Topics {
            scan: topic("scan_topic", &raw.scan_topic)?,
            odom: topic("odom_topic", &raw.odom_topic)?,
            joy: optional("joy_topic", &raw.joy_topic)?,
            tf: topic("tf_topic", &raw.tf_topic)?,
            tf_static: topic("tf_static_topic", &raw.tf_static_topic)?,
            map: optional("map_topic", &raw.map_topic)?,
            cmd_vel: topic("cmd_vel_topic", &raw.cmd_vel_topic)?,
        };
        let frame = |key: &str, text: &str| {
            let text = text.strip_prefix('/').unwrap_or(text);
            if text.is_empty() || text.contains(char::is_whitespace) {
                Err(err(
                    &format!("ros2.{key}"),
                    format!("{text:?}: a frame id is a non-empty name without spaces"),
                ))
            } else {
                Ok(text.to_string())
            }
        };
        let map_frame = frame("map_frame", &raw.map_frame)?;
        let base_frame = frame("base_frame", &raw.base_frame)?;
        let scale = |key: &str, v: f64| {
            if v.is_finite() && v != 0.0 && v.abs() <= 100.0 {
                Ok(v)
            } else {
                Err(err(
                    &format!("ros2.{key}"),
                    format!("{v}: must be non-zero and in [-100, 100] (negative flips the axis)"),
                ))
            }
        };
        let enable_button = match raw.joy_enable_button {
            -1 => None,
            b if b >= 0 => Some(b as usize),
            b => {
                return Err(err(
                    "ros2.joy_enable_button",
                    format!("{b}: a button index ≥ 0, or -1 for none"),
                ));
            }
        };
        let joy = JoyMapping {
            forward_axis: raw.joy_forward_axis as usize,
            turn_axis: raw.joy_turn_axis as usize,
            forward_scale: scale("joy_forward_scale", raw.joy_forward_scale)?,
            turn_scale: scale("joy_turn_scale", raw.joy_turn_scale)?,
            enable_button,
        };
        if joy.forward_axis == joy.turn_axis {
            return Err(err(
                "ros2.joy_turn_axis",
                format!(
                    "{}: the same axis as ros2.joy_forward_axis",
                    raw.joy_turn_axis
                ),
            ));
        }
        let wait = raw.map_wait_s;
        if !(wait.is_finite() && wait > 0.0 && wait <= 3600.0) {
            return Err(err(
                "ros2.map_wait_s",
                format!("{wait}: must be in (0, 3600] s"),
            ));
        }
        Ok(Self {
            domain,
            namespace,
            node_name,
            type_hash: match raw.type_hash {
                RawTypeHash::Rihs01 => TypeHashMode::Rihs01,
                RawTypeHash::None => TypeHashMode::NotSupported,
            },
            topics,
            cmd_vel_type: raw.cmd_vel_type,
            map_frame,
            base_frame,
            joy,
            map_wait: Duration::from_secs_f64(wait),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(raw: RawRos2) -> Result<Ros2Config, (String, String)> {
        Ros2Config::from_raw(&raw, &Ros2Overrides::default())
    }

    #[test]
    fn defaults_resolve_to_the_usual_topics() {
        let c = check(RawRos2::default()).expect("valid");
        assert_eq!(c.topics.scan.as_str(), "/scan");
        assert_eq!(c.topics.cmd_vel.as_str(), "/cmd_vel");
        assert_eq!(c.topics.tf.as_str(), "/tf");
        assert_eq!(c.topics.joy.as_ref().map(TopicName::as_str), Some("/joy"));
        assert_eq!(c.joy.enable_button, None);
        assert_eq!(c.type_hash, TypeHashMode::Rihs01);
    }

    #[test]
    fn the_namespace_flag_wins_and_relative_topics_follow_it() {
        let overrides = Ros2Overrides {
            domain: Some(7),
            namespace: Some("/chair2".into()),
        };
        let c = Ros2Config::from_raw(&RawRos2::default(), &overrides).expect("valid");
        assert_eq!(c.domain, 7);
        assert_eq!(c.topics.odom.as_str(), "/chair2/odom");
        assert_eq!(c.topics.tf.as_str(), "/tf", "absolute names stay");
        let bad = Ros2Overrides {
            namespace: Some("chair2".into()),
            ..Ros2Overrides::default()
        };
        let (key, message) = Ros2Config::from_raw(&RawRos2::default(), &bad).expect_err("bad");
        assert_eq!(key, "--ros-namespace");
        assert!(message.contains("starts with `/`"), "{message}");
    }

    #[test]
    fn empty_joy_and_map_topics_mean_none() {
        let c = check(RawRos2 {
            joy_topic: String::new(),
            map_topic: String::new(),
            ..RawRos2::default()
        })
        .expect("valid");
        assert_eq!(c.topics.joy, None);
        assert_eq!(c.topics.map, None);
    }

    #[test]
    fn bad_values_name_their_key() {
        let cases: Vec<(RawRos2, &str, &str)> = vec![
            (
                RawRos2 {
                    domain_id: 233,
                    ..RawRos2::default()
                },
                "ros2.domain_id",
                "233: must be in [0, 232]",
            ),
            (
                RawRos2 {
                    scan_topic: "sc an".into(),
                    ..RawRos2::default()
                },
                "ros2.scan_topic",
                "token",
            ),
            (
                RawRos2 {
                    node_name: "a/b".into(),
                    ..RawRos2::default()
                },
                "ros2.node_name",
                "no `/`",
            ),
            (
                RawRos2 {
                    joy_forward_scale: 0.0,
                    ..RawRos2::default()
                },
                "ros2.joy_forward_scale",
                "non-zero",
            ),
            (
                RawRos2 {
                    joy_turn_axis: 1,
                    ..RawRos2::default()
                },
                "ros2.joy_turn_axis",
                "same axis",
            ),
            (
                RawRos2 {
                    joy_enable_button: -2,
                    ..RawRos2::default()
                },
                "ros2.joy_enable_button",
                "-1 for none",
            ),
            (
                RawRos2 {
                    map_wait_s: f64::NAN,
                    ..RawRos2::default()
                },
                "ros2.map_wait_s",
                "(0, 3600]",
            ),
            (
                RawRos2 {
                    base_frame: String::new(),
                    ..RawRos2::default()
                },
                "ros2.base_frame",
                "non-empty",
            ),
        ];
        for (raw, key, needle) in cases {
            let (k, message) = check(raw).expect_err(key);
            assert_eq!(k, key);
            assert!(message.contains(needle), "{key}: {message}");
        }
    }
}
