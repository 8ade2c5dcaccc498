//! The signed-in sessions, by their own id (kept in the session cookie's data): who, when last
//! active, and a channel that closes the session's WebSockets. A session ends when its user
//! signs out or after `session_idle_s` without activity (an HTTP request with its cookie, or a
//! message from its page over the WebSocket; what the dashboard pushes is not activity), and
//! its WebSockets are closed at that moment with [`CLOSE_SIGNED_OUT`].

use std::collections::HashMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use tokio::sync::watch;

/// The WebSocket close code a page gets when its session ends (4000–4999: the application's).
pub const CLOSE_SIGNED_OUT: u16 = 4401;

/// Why a session ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    SignedOut,
    Expired,
}

impl Ended {
    /// The close reason the page shows.
    pub fn reason(self) -> &'static str {
        match self {
            Ended::SignedOut => "signed out",
            Ended::Expired => "session expired: sign in again",
        }
    }
}

#[derive(Debug)]
struct Live {
    user: String,
    role: &'static str,
    last_seen: Instant,
    ended: watch::Sender<Option<Ended>>,
}

/// A session that expired, for its audit line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Expired {
    pub user: String,
    pub role: &'static str,
}

/// The live sessions.
#[derive(Debug)]
pub struct Sessions {
    idle: Duration,
    live: Mutex<HashMap<String, Live>>,
}

impl Sessions {
    pub fn new(idle: Duration) -> Self {
        Self {
            idle,
            live: Mutex::new(HashMap::new()),
        }
    }

    fn live(&self) -> std::sync::MutexGuard<'_, HashMap<String, Live>> {
        match self.live.lock() {
            Ok(g) => g,
            Err(poisoned) => poisoned.into_inner(),
        }
    }

    /// A new session `sid` for `user`.
    pub fn begin(&self, sid: &str, user: &str, role: &'static str, now: Instant) {
        let (ended, _) = watch::channel(None);
        self.live().insert(
            sid.to_string(),
            Live {
                user: user.to_string(),
                role,
                last_seen: now,
                ended,
            },
        );
    }

    /// Activity of `sid` at `now`: `false` if it is not live (ended, or idle too long: the
    /// once-a-second expiry then ends it, with its audit line, within a second).
    pub fn touch(&self, sid: &str, now: Instant) -> bool {
        let mut live = self.live();
        let Some(s) = live.get_mut(sid) else {
            return false;
        };
        if now.saturating_duration_since(s.last_seen) >= self.idle {
            return false;
        }
        s.last_seen = now;
        true
    }

    /// Ends `sid` (signed out): its WebSockets close.
    pub fn sign_out(&self, sid: &str) {
        end(&mut self.live(), sid, Ended::SignedOut);
    }

    /// A receiver that changes when `sid` ends; `None` if it is not live.
    pub fn watch(&self, sid: &str) -> Option<watch::Receiver<Option<Ended>>> {
        self.live().get(sid).map(|s| s.ended.subscribe())
    }

    /// The sessions idle for `session_idle_s` at `now` (still live: audit, then
    /// [`Sessions::end_expired`] each, so its line is on disk before its pages are told).
    pub fn idle(&self, now: Instant) -> Vec<(String, Expired)> {
        self.live()
            .iter()
            .filter(|(_, s)| now.saturating_duration_since(s.last_seen) >= self.idle)
            .map(|(sid, s)| {
                let e = Expired {
                    user: s.user.clone(),
                    role: s.role,
                };
                (sid.clone(), e)
            })
            .collect()
    }

    /// Ends `sid` as expired: its WebSockets close.
    pub fn end_expired(&self, sid: &str) {
        end(&mut self.live(), sid, Ended::Expired);
    }

    /// How many sessions are live.
    pub fn len(&self) -> usize {
        self.live().len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

fn end(live: &mut HashMap<String, Live>, sid: &str, why: Ended) {
    if let Some(s) = live.remove(sid) {
        s.ended.send_replace(Some(why));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sessions_end_on_sign_out_and_after_the_idle_time() {
        let sessions = Sessions::new(Duration::from_secs(60));
        let t = Instant::now();
        sessions.begin("a", "ana", "clinician", t);
        sessions.begin("b", "ben", "viewer", t);
        let mut a = sessions.watch("a").expect("live");
        let mut b = sessions.watch("b").expect("live");
        // activity keeps a session
        assert!(sessions.touch("a", t + Duration::from_secs(50)));
        sessions.sign_out("a");
        assert_eq!(*a.borrow_and_update(), Some(Ended::SignedOut));
        assert!(!sessions.touch("a", t));
        // an idle session is not live, even before it is ended
        assert!(!sessions.touch("b", t + Duration::from_secs(61)));
        // b has been idle a minute
        assert!(!b.has_changed().expect("open"));
        assert!(sessions.idle(t + Duration::from_secs(59)).is_empty());
        let idle = sessions.idle(t + Duration::from_secs(60));
        assert_eq!(
            idle,
            [(
                "b".to_string(),
                Expired {
                    user: "ben".into(),
                    role: "viewer"
                }
            )]
        );
        sessions.end_expired("b");
        assert_eq!(*b.borrow_and_update(), Some(Ended::Expired));
        assert!(sessions.is_empty());
    }
}
