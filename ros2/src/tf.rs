//! Transforms between frames (tf2; REP 105's `map → odom → base_link → laser`), reduced to
//! what a planar chair needs: the newest transform per child frame, lookups along the tree,
//! and the projection of a 3-D transform onto the floor.
//!
//! The buffer keeps no history (no interpolation at a stamp): the agent uses the newest
//! `map → odom` and the mounting of its laser, which change slowly or never. Frame ids are
//! compared without a leading `/`, as tf2 does. The tree is bounded ([`TfBuffer::new`]'s
//! `max_frames`) so that a flood of made-up frame names cannot grow it without end, and a
//! lookup walks at most [`MAX_DEPTH`] parents, so that a cycle sent by a broken publisher
//! cannot hang it.

use std::collections::HashMap;

use thiserror::Error;

use crate::msg;

/// A lookup gives up after this many parents.
pub const MAX_DEPTH: usize = 64;

/// A rigid transform `parent_from_child`: a point `p` in the child frame is
/// `rotation · p + translation` in the parent frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform3 {
    pub translation: [f64; 3],
    /// unit quaternion `[x, y, z, w]`
    pub rotation: [f64; 4],
}

/// A transform seen from above: where the child's origin is and which way its x axis points
/// in the parent's floor plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Planar {
    pub x: f64,
    pub y: f64,
    /// heading of the child's x axis, rad
    pub yaw_rad: f64,
    /// the child's z axis points down (a laser mounted upside down): its angles turn the
    /// other way
    pub upside_down: bool,
}

fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let u = [q[0], q[1], q[2]];
    let c = cross(u, v);
    let t = [2.0 * c[0], 2.0 * c[1], 2.0 * c[2]];
    let d = cross(u, t);
    [
        v[0] + q[3] * t[0] + d[0],
        v[1] + q[3] * t[1] + d[1],
        v[2] + q[3] * t[2] + d[2],
    ]
}

impl Transform3 {
    pub const IDENTITY: Transform3 = Transform3 {
        translation: [0.0; 3],
        rotation: [0.0, 0.0, 0.0, 1.0],
    };

    /// A transform from a message; `None` when a value is not finite or the quaternion has
    /// no length (it is normalised otherwise, as tf2 does).
    pub fn from_parts(translation: msg::Vector3, rotation: msg::Quaternion) -> Option<Self> {
        let t = [translation.x, translation.y, translation.z];
        let q = [rotation.x, rotation.y, rotation.z, rotation.w];
        if !t.iter().chain(&q).all(|v| v.is_finite()) {
            return None;
        }
        let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm < 1e-9 {
            return None;
        }
        Some(Self {
            translation: t,
            rotation: q.map(|v| v / norm),
        })
    }

    /// The planar transform `(x, y, yaw)`.
    pub fn from_planar(x: f64, y: f64, yaw_rad: f64) -> Self {
        let (s, c) = (yaw_rad / 2.0).sin_cos();
        Self {
            translation: [x, y, 0.0],
            rotation: [0.0, 0.0, s, c],
        }
    }

    /// `a_from_c = a_from_b.then(b_from_c)`.
    pub fn then(&self, b_from_c: &Transform3) -> Transform3 {
        let moved = rotate(self.rotation, b_from_c.translation);
        Transform3 {
            translation: [
                self.translation[0] + moved[0],
                self.translation[1] + moved[1],
                self.translation[2] + moved[2],
            ],
            rotation: quat_mul(self.rotation, b_from_c.rotation),
        }
    }

    /// `child_from_parent` of this `parent_from_child`.
    pub fn inverse(&self) -> Transform3 {
        let [x, y, z, w] = self.rotation;
        let conj = [-x, -y, -z, w];
        let t = rotate(conj, self.translation);
        Transform3 {
            translation: [-t[0], -t[1], -t[2]],
            rotation: conj,
        }
    }

    /// A point of the child frame in the parent frame.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let r = rotate(self.rotation, p);
        [
            r[0] + self.translation[0],
            r[1] + self.translation[1],
            r[2] + self.translation[2],
        ]
    }

    /// Seen from above (a tilted child is projected onto the floor).
    pub fn planar(&self) -> Planar {
        let x_axis = rotate(self.rotation, [1.0, 0.0, 0.0]);
        let z_axis = rotate(self.rotation, [0.0, 0.0, 1.0]);
        Planar {
            x: self.translation[0],
            y: self.translation[1],
            yaw_rad: x_axis[1].atan2(x_axis[0]),
            upside_down: z_axis[2] < 0.0,
        }
    }
}

/// A transform the buffer refused.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum TfError {
    #[error("{0:?} → {0:?}: a frame cannot be its own parent")]
    SelfParent(String),
    #[error("an empty frame id")]
    EmptyFrame,
    #[error("{parent:?} → {child:?}: not finite, or a zero quaternion")]
    Invalid { parent: String, child: String },
    #[error("{0:?}: the tree already holds {1} frames")]
    Full(String, usize),
}

/// A frame id as tf2 compares it: without a leading `/`.
pub fn frame_key(frame_id: &str) -> &str {
    frame_id.strip_prefix('/').unwrap_or(frame_id)
}

#[derive(Debug, Clone)]
struct Edge {
    parent: String,
    parent_from_child: Transform3,
    is_static: bool,
}

/// The newest transform of every child frame.
#[derive(Debug, Clone)]
pub struct TfBuffer {
    edges: HashMap<String, Edge>,
    max_frames: usize,
}

impl TfBuffer {
    pub fn new(max_frames: usize) -> Self {
        Self {
            edges: HashMap::new(),
            max_frames,
        }
    }

    /// Number of child frames known.
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// Records `parent_from_child`, replacing the child's previous parent and transform. A
    /// dynamic transform never replaces a static one of the same child (tf2 reports that as
    /// a conflict; here the static one, from `/tf_static`, wins).
    pub fn insert(&mut self, ts: &msg::TransformStamped, is_static: bool) -> Result<(), TfError> {
        let parent = frame_key(&ts.header.frame_id);
        let child = frame_key(&ts.child_frame_id);
        if parent.is_empty() || child.is_empty() {
            return Err(TfError::EmptyFrame);
        }
        if parent == child {
            return Err(TfError::SelfParent(child.to_string()));
        }
        let t = &ts.transform;
        let parent_from_child =
            Transform3::from_parts(t.translation, t.rotation).ok_or_else(|| TfError::Invalid {
                parent: parent.to_string(),
                child: child.to_string(),
            })?;
        match self.edges.get_mut(child) {
            Some(edge) => {
                if edge.is_static && !is_static {
                    return Ok(());
                }
                edge.parent = parent.to_string();
                edge.parent_from_child = parent_from_child;
                edge.is_static = is_static;
            }
            None => {
                if self.edges.len() >= self.max_frames {
                    return Err(TfError::Full(child.to_string(), self.max_frames));
                }
                self.edges.insert(
                    child.to_string(),
                    Edge {
                        parent: parent.to_string(),
                        parent_from_child,
                        is_static,
                    },
                );
            }
        }
        Ok(())
    }

    /// `frame`, its parent, its grandparent… with `ancestor_from_frame` for each.
    fn ancestors<'a>(&'a self, frame: &'a str) -> Vec<(&'a str, Transform3)> {
        let mut chain = vec![(frame, Transform3::IDENTITY)];
        let mut current = frame;
        let mut from_frame = Transform3::IDENTITY;
        while let Some(edge) = self.edges.get(current) {
            if chain.len() > MAX_DEPTH || chain.iter().any(|(f, _)| *f == edge.parent) {
                break;
            }
            from_frame = edge.parent_from_child.then(&from_frame);
            current = &edge.parent;
            chain.push((current, from_frame));
        }
        chain
    }

    /// `target_from_source`: where points of `source` are in `target`; `None` when the two
    /// frames are not connected. A frame is connected to itself (identity).
    pub fn lookup(&self, target: &str, source: &str) -> Option<Transform3> {
        let (target, source) = (frame_key(target), frame_key(source));
        if target == source {
            return Some(Transform3::IDENTITY);
        }
        let up_from_source = self.ancestors(source);
        let up_from_target = self.ancestors(target);
        for (frame, common_from_source) in &up_from_source {
            if let Some((_, common_from_target)) = up_from_target.iter().find(|(f, _)| f == frame) {
                return Some(common_from_target.inverse().then(common_from_source));
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stamped(parent: &str, child: &str, t: Transform3) -> msg::TransformStamped {
        msg::TransformStamped {
            header: msg::Header {
                frame_id: parent.into(),
                ..Default::default()
            },
            child_frame_id: child.into(),
            transform: msg::Transform {
                translation: msg::Vector3::new(
                    t.translation[0],
                    t.translation[1],
                    t.translation[2],
                ),
                rotation: msg::Quaternion {
                    x: t.rotation[0],
                    y: t.rotation[1],
                    z: t.rotation[2],
                    w: t.rotation[3],
                },
            },
        }
    }

    fn close(a: Planar, x: f64, y: f64, yaw: f64) -> bool {
        (a.x - x).abs() < 1e-9 && (a.y - y).abs() < 1e-9 && (a.yaw_rad - yaw).abs() < 1e-9
    }

    #[test]
    fn rep105_chain_composes() {
        let mut tf = TfBuffer::new(16);
        let map_from_odom = Transform3::from_planar(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        let odom_from_base = Transform3::from_planar(3.0, 0.0, 0.0);
        let base_from_laser = Transform3::from_planar(0.2, 0.0, 0.0);
        tf.insert(&stamped("map", "odom", map_from_odom), false)
            .expect("ok");
        tf.insert(&stamped("/odom", "base_link", odom_from_base), false)
            .expect("ok");
        tf.insert(&stamped("base_link", "laser", base_from_laser), true)
            .expect("ok");
        let map_from_laser = tf.lookup("map", "laser").expect("connected").planar();
        // odom is turned 90° at (1, 2): 3.2 m along odom's x is 3.2 m along map's y
        assert!(
            close(map_from_laser, 1.0, 5.2, std::f64::consts::FRAC_PI_2),
            "{map_from_laser:?}"
        );
        let laser_from_map = tf.lookup("laser", "map").expect("connected");
        let p = laser_from_map.apply(map_from_laser_point(&tf));
        assert!(p.iter().all(|v| v.abs() < 1e-9), "{p:?}");
        assert_eq!(tf.lookup("map", "map"), Some(Transform3::IDENTITY));
        assert_eq!(tf.lookup("map", "nowhere"), None);
    }

    fn map_from_laser_point(tf: &TfBuffer) -> [f64; 3] {
        tf.lookup("map", "laser")
            .expect("connected")
            .apply([0.0; 3])
    }

    #[test]
    fn sibling_frames_meet_at_their_common_parent() {
        let mut tf = TfBuffer::new(16);
        tf.insert(
            &stamped("base_link", "laser", Transform3::from_planar(0.5, 0.0, 0.0)),
            true,
        )
        .expect("ok");
        tf.insert(
            &stamped("base_link", "imu", Transform3::from_planar(0.0, 0.3, 0.0)),
            true,
        )
        .expect("ok");
        let imu_from_laser = tf.lookup("imu", "laser").expect("connected").planar();
        assert!(close(imu_from_laser, 0.5, -0.3, 0.0), "{imu_from_laser:?}");
    }

    #[test]
    fn upside_down_lasers_are_seen() {
        // rolled by π about x: x stays forward, z points down
        let t = Transform3 {
            translation: [0.3, 0.0, 0.2],
            rotation: [1.0, 0.0, 0.0, 0.0],
        };
        let p = t.planar();
        assert!(p.upside_down);
        assert!(p.yaw_rad.abs() < 1e-9);
        assert!(!Transform3::from_planar(0.0, 0.0, 3.0).planar().upside_down);
    }

    #[test]
    fn bad_transforms_and_floods_are_refused_and_cycles_end() {
        let mut tf = TfBuffer::new(2);
        let id = Transform3::IDENTITY;
        assert!(matches!(
            tf.insert(&stamped("a", "a", id), false),
            Err(TfError::SelfParent(_))
        ));
        assert_eq!(
            tf.insert(&stamped("", "a", id), false),
            Err(TfError::EmptyFrame)
        );
        let mut nan = stamped("a", "b", id);
        nan.transform.translation.x = f64::NAN;
        assert!(matches!(
            tf.insert(&nan, false),
            Err(TfError::Invalid { .. })
        ));
        let mut zero = stamped("a", "b", id);
        zero.transform.rotation = msg::Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert!(matches!(
            tf.insert(&zero, false),
            Err(TfError::Invalid { .. })
        ));
        tf.insert(&stamped("a", "b", id), false).expect("ok");
        tf.insert(&stamped("b", "a", id), false)
            .expect("a cycle is stored");
        assert!(matches!(
            tf.insert(&stamped("a", "c", id), false),
            Err(TfError::Full(_, 2))
        ));
        // the cycle a → b → a does not hang a lookup
        assert_eq!(tf.lookup("a", "zzz"), None);
        assert!(tf.lookup("a", "b").is_some());
    }

    #[test]
    fn a_static_transform_is_not_overwritten_by_a_dynamic_one() {
        let mut tf = TfBuffer::new(4);
        tf.insert(
            &stamped("base_link", "laser", Transform3::from_planar(0.5, 0.0, 0.0)),
            true,
        )
        .expect("ok");
        tf.insert(
            &stamped("base_link", "laser", Transform3::from_planar(9.0, 0.0, 0.0)),
            false,
        )
        .expect("ok");
        let p = tf.lookup("base_link", "laser").expect("known").planar();
        assert!(close(p, 0.5, 0.0, 0.0));
    }
}
