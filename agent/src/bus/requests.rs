//! Control requests (`ctl/goals`, `ctl/mode`, `ctl/stop`, SPEC §11): the body is parsed and
//! applied to the controller between two ticks, on the tick's thread, and the reply says
//! accepted (with the new state) or names the problem. A refused request changes nothing and
//! is an event: the controller records the ones it refuses itself (unknown goal id, a goal
//! outside the map or in a wall, …), and [`apply`] returns an event for the ones refused before
//! they reach it (malformed JSON, NaN, unknown op or mode, a missing pose).

use wheelchair_core::controller::Controller;
use wheelchair_core::geometry::Pose;
use wheelchair_core::refusal;
use wheelchair_core::supervisor::Mode;
use wheelchair_schemas::EventKind;
use wheelchair_schemas::bus::{ControlReply, GoalOp, GoalRequest, ModeRequestMsg, StopRequest};

use super::telemetry;

/// Which queryable a request came in on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlKind {
    Goals,
    Mode,
    Stop,
    /// handed to the session writer ([`crate::sessions::writer`]), not applied here
    Session,
}

impl ControlKind {
    pub fn name(self) -> &'static str {
        match self {
            ControlKind::Goals => "ctl/goals",
            ControlKind::Mode => "ctl/mode",
            ControlKind::Stop => "ctl/stop",
            ControlKind::Session => "ctl/session",
        }
    }
}

/// What applying a request gave: the reply, and the rejection event when the request was
/// refused before the controller saw it (the controller records its own refusals).
#[derive(Debug, Clone, PartialEq)]
pub struct Applied {
    pub reply: ControlReply,
    pub event: Option<EventKind>,
}

/// Who sent a request: the body's `"by"` string (at most 64 characters), if any, with the body.
/// A body longer than [`MAX_LOGGED_BODY`] bytes is logged as a short excerpt of its text.
pub fn requester(body: &[u8]) -> Option<(String, serde_json::Value)> {
    let value: serde_json::Value = serde_json::from_slice(body).ok()?;
    let by: String = value.get("by")?.as_str()?.chars().take(64).collect();
    if body.len() > MAX_LOGGED_BODY {
        let text = String::from_utf8_lossy(&body[..MAX_LOGGED_BODY]);
        return Some((by, serde_json::Value::String(refusal::shorten(&text))));
    }
    Some((by, value))
}

/// The longest request body an event carries whole, bytes.
pub const MAX_LOGGED_BODY: usize = 1024;

/// Parses a JSON body; the error names the problem, and says so plainly for NaN and
/// Infinity (which JSON cannot carry, but Python's `json.dumps` writes).
pub fn parse_body<T: serde::de::DeserializeOwned>(body: &[u8]) -> Result<T, String> {
    parse(body)
}

fn parse<T: serde::de::DeserializeOwned>(body: &[u8]) -> Result<T, String> {
    let text = std::str::from_utf8(body).map_err(|e| format!("body is not UTF-8: {e}"))?;
    let text = if text.trim().is_empty() { "{}" } else { text };
    let describe = |path: String, inner: serde_json::Error| -> String {
        let non_finite = ["NaN", "Infinity", "inf", "nan"]
            .iter()
            .any(|token| text.contains(token));
        if inner.is_syntax() && non_finite {
            format!("not a finite number: NaN and Infinity are not allowed ({inner})")
        } else if (inner.is_syntax() || inner.is_eof()) && path != "." {
            format!("`{path}`: malformed JSON: {inner}")
        } else if inner.is_syntax() || inner.is_eof() {
            format!("malformed JSON: {inner}")
        } else if path == "." {
            format!("invalid request: {inner}")
        } else {
            format!("`{path}`: {inner}")
        }
    };
    let mut de = serde_json::Deserializer::from_str(text);
    match serde_path_to_error::deserialize::<_, T>(&mut de) {
        Ok(v) => de.end().map(|()| v).map_err(|e| describe(".".into(), e)),
        Err(e) => {
            let path = e.path().to_string();
            Err(describe(path, e.into_inner()))
        }
    }
}

fn accepted(controller: &Controller) -> ControlReply {
    ControlReply {
        ok: true,
        error: None,
        mode: Some(controller.mode().name().to_string()),
        goal: match controller.mode() {
            Mode::Autonomous { goal } => Some(goal.clone()),
            _ => None,
        },
        goals: Some(telemetry::goals(controller)),
        session: None,
    }
}

fn pose_of(pose: [f64; 3]) -> Pose {
    Pose::new(pose[0], pose[1], pose[2])
}

/// Parses and applies one request.
pub fn apply(controller: &mut Controller, kind: ControlKind, body: &[u8]) -> Applied {
    // a refusal quotes at most a short excerpt of what it refuses
    let refused_early = |error: String| {
        let error = refusal::shorten(&error);
        Applied {
            event: Some(EventKind::RequestRejected {
                request: kind.name().to_string(),
                error: error.clone(),
            }),
            reply: ControlReply::refused(error),
        }
    };
    let refused = |error: String| Applied {
        reply: ControlReply::refused(refusal::shorten(&error)),
        event: None,
    };
    match kind {
        ControlKind::Goals => {
            let request: GoalRequest = match parse(body) {
                Ok(r) => r,
                Err(e) => return refused_early(e),
            };
            let result = match (request.op, request.pose) {
                (GoalOp::Add, Some(p)) => controller.add_goal(&request.id, pose_of(p)),
                (GoalOp::Move, Some(p)) => controller.move_goal(&request.id, pose_of(p)),
                (GoalOp::Remove, _) => controller.remove_goal(&request.id),
                (op, None) => {
                    let op = if op == GoalOp::Add { "add" } else { "move" };
                    return refused_early(format!("`pose`: required for op {op:?}"));
                }
            };
            match result {
                Ok(()) => Applied {
                    reply: accepted(controller),
                    event: None,
                },
                Err(e) => refused(e.to_string()),
            }
        }
        ControlKind::Mode => {
            let request: ModeRequestMsg = match parse(body) {
                Ok(r) => r,
                Err(e) => return refused_early(e),
            };
            match controller.set_mode(request.mode, request.goal.as_deref()) {
                Ok(_) => Applied {
                    reply: accepted(controller),
                    event: None,
                },
                Err(e) => refused(e.to_string()),
            }
        }
        ControlKind::Stop => match parse::<StopRequest>(body) {
            Ok(StopRequest {}) => {
                controller.stop();
                Applied {
                    reply: accepted(controller),
                    event: None,
                }
            }
            Err(e) => refused_early(e),
        },
        ControlKind::Session => {
            refused_early("this agent keeps no sessions (no sessions.dir, no --sessions)".into())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wheelchair_core::config::{Config, RawConfig};
    use wheelchair_core::map::{GridGeometry, OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OccupancyGrid};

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
        Controller::new(config, &grid)
    }

    fn error_of(a: &Applied) -> String {
        assert!(!a.reply.ok, "{a:?}");
        a.reply.error.clone().expect("an error")
    }

    #[test]
    fn bad_bodies_name_the_problem_and_change_nothing() {
        let mut c = controller();
        let ok = apply(
            &mut c,
            ControlKind::Goals,
            br#"{"op": "add", "id": "door", "pose": [1, 1, 0]}"#,
        );
        assert!(ok.reply.ok, "{ok:?}");
        assert_eq!(ok.reply.goals.as_ref().map(|g| g.goals.len()), Some(1));
        let before = telemetry::goals(&c);
        let cases: [(ControlKind, &[u8], &str, bool); 8] = [
            (ControlKind::Goals, b"{not json", "malformed JSON", true),
            (
                ControlKind::Goals,
                br#"{"op": "add", "id": "x", "pose": [NaN, 0, 0]}"#,
                "NaN",
                true,
            ),
            (
                ControlKind::Goals,
                br#"{"op": "teleport", "id": "x"}"#,
                "unknown variant `teleport`",
                true,
            ),
            (
                ControlKind::Goals,
                br#"{"op": "move", "id": "nope", "pose": [1, 1, 0]}"#,
                "no goal with id \"nope\"",
                false,
            ),
            (
                ControlKind::Goals,
                br#"{"op": "add", "id": "far", "pose": [50, 1, 0]}"#,
                "outside the map",
                false,
            ),
            (
                ControlKind::Goals,
                br#"{"op": "add", "id": "wall", "pose": [4.02, 1, 0]}"#,
                "inside an obstacle",
                false,
            ),
            (
                ControlKind::Mode,
                br#"{"mode": "turbo"}"#,
                "unknown variant `turbo`",
                true,
            ),
            (
                ControlKind::Goals,
                br#"{"op": "add", "id": "x"}"#,
                "`pose`: required",
                true,
            ),
        ];
        for (kind, body, expected, early) in cases {
            let a = apply(&mut c, kind, body);
            let error = error_of(&a);
            assert!(
                error.contains(expected),
                "{}: expected {expected:?} in {error:?}",
                String::from_utf8_lossy(body)
            );
            assert_eq!(a.event.is_some(), early, "{error}");
            assert_eq!(telemetry::goals(&c), before);
        }
    }

    #[test]
    fn refusals_quote_a_short_excerpt_of_hostile_values() {
        let mut c = controller();
        let huge_id = "g".repeat(100_000);
        let cases = [
            (
                r#"{"op": "add", "id": "far", "pose": [1e308, 0, 0]}"#.to_string(),
                "1.000e308",
            ),
            (
                format!(r#"{{"op": "remove", "id": "{huge_id}"}}"#),
                "no goal",
            ),
            (
                format!(r#"{{"op": "{huge_id}", "id": "x"}}"#),
                "unknown variant",
            ),
            (
                format!(
                    r#"{{"op": "add", "id": "x", "pose": [{}, 0, 0]}}"#,
                    "9".repeat(400)
                ),
                "pose",
            ),
        ];
        for (body, expected) in cases {
            let a = apply(&mut c, ControlKind::Goals, body.as_bytes());
            let e = a.reply.error.expect("refused");
            assert!(e.contains(expected), "{e}");
            assert!(e.chars().count() < 200, "{} characters: {e}", e.len());
            assert!(wheelchair_core::refusal::is_short(&e), "{e}");
        }
        // the agent's own log of a huge body is an excerpt too
        let body = format!(r#"{{"by": "ana", "op": "remove", "id": "{huge_id}"}}"#);
        let (by, logged) = requester(body.as_bytes()).expect("a requester");
        assert_eq!(by, "ana");
        assert!(
            logged.to_string().len() < 2 * MAX_LOGGED_BODY,
            "{}",
            logged.to_string().len()
        );
    }

    #[test]
    fn the_requester_is_read_from_the_body() {
        let (by, body) = requester(br#"{"op": "remove", "id": "a", "by": "clara"}"#).expect("by");
        assert_eq!(by, "clara");
        assert_eq!(body["id"], "a");
        assert!(requester(br#"{"op": "remove", "id": "a"}"#).is_none());
        assert!(requester(br#"{"by": 3}"#).is_none());
        assert!(requester(b"{not json").is_none());
    }

    #[test]
    fn accepted_requests_reply_with_the_new_state() {
        let mut c = controller();
        apply(
            &mut c,
            ControlKind::Goals,
            br#"{"op": "add", "id": "a", "pose": [1, 1, 0]}"#,
        );
        let a = apply(&mut c, ControlKind::Stop, b"{}");
        assert!(a.reply.ok);
        assert_eq!(a.reply.mode.as_deref(), Some("stopped"));
        let a = apply(&mut c, ControlKind::Mode, br#"{"mode": "collaborative"}"#);
        assert_eq!(a.reply.mode.as_deref(), Some("collaborative"));
        let a = apply(
            &mut c,
            ControlKind::Goals,
            br#"{"op": "remove", "id": "a"}"#,
        );
        assert_eq!(a.reply.goals.map(|g| g.goals.len()), Some(0));
    }
}
