//! Sign-in limits (`[sign_in]` in `config/dashboard.toml`): failed sign-ins are counted per
//! client address and per user name, and each count, past its free failures, makes the next
//! attempt wait: the delay doubles with every further failure up to a cap.
//!
//! - **Per address** (the attacker's own connection): `address_free_failures` free, then
//!   `base_delay_s` doubling up to `address_max_delay_s` (15 min by default): the address is
//!   locked out, and an audit line says so.
//! - **Per user**, whatever the address (a guesser spread over many addresses):
//!   `user_free_failures` free, then the same doubling up to `user_max_delay_s` (1 min by
//!   default), also audited when the cap is reached. The cap is short on purpose: this limit
//!   is the one that an attacker elsewhere could use against a clinician, who then waits at
//!   most `user_max_delay_s` after the last failed guess, from a clean address. Their own
//!   address is never slowed by guesses from other addresses.
//!
//! An attempt is counted as a failure when it begins (and forgiven when it succeeds), so a
//! burst of parallel guesses is limited like a sequence. An attempt made while waiting is
//! refused with its `Retry-After`, is not a guess (the password is not checked) and does not
//! lengthen the wait. A success clears its address's and its user's counts; counts are
//! forgotten after `forget_after_s` without a failure. Only user names of the configuration
//! are counted per user, and at most [`MAX_TRACKED`] addresses (the oldest forgotten first),
//! so the tables cannot be grown without bound.

use std::collections::HashMap;
use std::net::IpAddr;
use std::time::{Duration, Instant};

/// The most addresses tracked at once.
pub const MAX_TRACKED: usize = 10_000;

/// `[sign_in]`, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitConfig {
    pub address_free_failures: u32,
    pub address_max_delay: Duration,
    pub user_free_failures: u32,
    pub user_max_delay: Duration,
    pub base_delay: Duration,
    pub forget_after: Duration,
}

impl Default for LimitConfig {
    fn default() -> Self {
        Self {
            address_free_failures: 5,
            address_max_delay: Duration::from_secs(15 * 60),
            user_free_failures: 10,
            user_max_delay: Duration::from_secs(60),
            base_delay: Duration::from_secs(1),
            forget_after: Duration::from_secs(3600),
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Failures {
    count: u32,
    last: Instant,
    /// the lockout (the cap) was reached in this streak and audited
    locked: bool,
}

impl Failures {
    fn delay(&self, free: u32, base: Duration, cap: Duration) -> Duration {
        if self.count < free {
            return Duration::ZERO;
        }
        let doublings = (self.count - free).min(30);
        base.saturating_mul(1u32 << doublings).min(cap)
    }
}

/// Who is kept waiting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Subject {
    Address,
    User,
}

/// Why an attempt may not be made now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wait {
    pub retry_after: Duration,
    pub by: Subject,
}

/// A lockout that just began (to be audited once).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lockout {
    pub by: Subject,
    pub duration: Duration,
}

/// The counts.
#[derive(Debug, Clone)]
pub struct SignInLimits {
    config: LimitConfig,
    addresses: HashMap<IpAddr, Failures>,
    users: HashMap<String, Failures>,
}

impl SignInLimits {
    pub fn new(config: LimitConfig) -> Self {
        Self {
            config,
            addresses: HashMap::new(),
            users: HashMap::new(),
        }
    }

    pub fn config(&self) -> &LimitConfig {
        &self.config
    }

    /// Begins an attempt at `now`: refused with the wait, or allowed and counted as a failure
    /// until [`SignInLimits::succeeded`] (with the lockouts it starts). `known_user` says
    /// whether `user` is a user of the configuration (only those are counted per user).
    pub fn begin(
        &mut self,
        address: IpAddr,
        user: &str,
        known_user: bool,
        now: Instant,
    ) -> Result<Vec<Lockout>, Wait> {
        let c = self.config;
        self.forget(now);
        let wait = |f: Option<&Failures>, free, cap, by| -> Option<Wait> {
            let f = f?;
            let until = f.last + f.delay(free, c.base_delay, cap);
            (until > now).then(|| Wait {
                retry_after: until - now,
                by,
            })
        };
        if let Some(w) = wait(
            self.addresses.get(&address),
            c.address_free_failures,
            c.address_max_delay,
            Subject::Address,
        ) {
            return Err(w);
        }
        if known_user
            && let Some(w) = wait(
                self.users.get(user),
                c.user_free_failures,
                c.user_max_delay,
                Subject::User,
            )
        {
            return Err(w);
        }
        if !self.addresses.contains_key(&address) && self.addresses.len() >= MAX_TRACKED {
            let oldest = self
                .addresses
                .iter()
                .min_by_key(|(_, f)| f.last)
                .map(|(a, _)| *a);
            if let Some(a) = oldest {
                self.addresses.remove(&a);
            }
        }
        let mut lockouts = Vec::new();
        let mut count = |f: &mut Failures, free, cap, by| {
            f.count = f.count.saturating_add(1);
            f.last = now;
            let delay = f.delay(free, c.base_delay, cap);
            if delay >= cap && !f.locked {
                f.locked = true;
                lockouts.push(Lockout {
                    by,
                    duration: delay,
                });
            }
        };
        let fresh = Failures {
            count: 0,
            last: now,
            locked: false,
        };
        count(
            self.addresses.entry(address).or_insert(fresh),
            c.address_free_failures,
            c.address_max_delay,
            Subject::Address,
        );
        if known_user {
            count(
                self.users.entry(user.to_string()).or_insert(fresh),
                c.user_free_failures,
                c.user_max_delay,
                Subject::User,
            );
        }
        Ok(lockouts)
    }

    /// The attempt begun with the same address and user succeeded: both counts are cleared.
    pub fn succeeded(&mut self, address: IpAddr, user: &str) {
        self.addresses.remove(&address);
        self.users.remove(user);
    }

    fn forget(&mut self, now: Instant) {
        let keep = self.config.forget_after;
        self.addresses
            .retain(|_, f| now.saturating_duration_since(f.last) < keep);
        self.users
            .retain(|_, f| now.saturating_duration_since(f.last) < keep);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ip(n: u32) -> IpAddr {
        IpAddr::V4(std::net::Ipv4Addr::from(0x0a00_0000 + n))
    }

    /// Guesses that get a password check in `span`, trying every `every` from `address(i)`.
    fn guesses(span: Duration, every: Duration, address: impl Fn(u32) -> IpAddr) -> u32 {
        let mut limits = SignInLimits::new(LimitConfig::default());
        let start = Instant::now();
        let mut checked = 0;
        let mut i = 0;
        let mut t = Duration::ZERO;
        while t < span {
            if limits.begin(address(i), "ana", true, start + t).is_ok() {
                checked += 1;
            }
            i += 1;
            t += every;
        }
        checked
    }

    #[test]
    fn guesses_per_hour_against_one_user() {
        let hour = Duration::from_secs(3600);
        // one address, trying ten times a second: 5 free, 10 doublings up to 15 min (17 min),
        // then one every 15 min
        let one = guesses(hour, Duration::from_millis(100), |_| ip(1));
        // every attempt from a new address: the user's limit, 10 free then ≤ 1 a minute
        let many = guesses(hour, Duration::from_millis(100), ip);
        println!("guesses per hour against one user: {one} from one address, {many} from many");
        assert_eq!(one, 5 + 10 + 2, "from one address");
        assert!((60..=80).contains(&many), "from many addresses: {many}");
        // and in a second hour the single address gets 4 (one per 15 min)
        let two = guesses(2 * hour, Duration::from_millis(100), |_| ip(1));
        assert_eq!(two - one, 4);
    }

    #[test]
    fn a_clinician_elsewhere_waits_at_most_the_user_cap() {
        let mut limits = SignInLimits::new(LimitConfig::default());
        let t0 = Instant::now();
        let mut lockouts = Vec::new();
        // a distributed attack: 40 guesses from 40 addresses, as fast as allowed
        let mut t = t0;
        let mut made = 0;
        while made < 40 {
            match limits.begin(ip(100 + made), "ana", true, t) {
                Ok(l) => {
                    lockouts.extend(l);
                    made += 1;
                }
                Err(w) => {
                    assert_eq!(w.by, Subject::User);
                    assert!(w.retry_after <= Duration::from_secs(60));
                    t += w.retry_after;
                }
            }
        }
        assert_eq!(
            lockouts,
            [Lockout {
                by: Subject::User,
                duration: Duration::from_secs(60)
            }]
        );
        // the clinician, from their own address, right after the last guess
        let w = limits
            .begin(ip(1), "ana", true, t)
            .expect_err("the user is locked");
        assert_eq!(w.by, Subject::User);
        assert!(w.retry_after <= Duration::from_secs(60), "{w:?}");
        // a minute later they get in, and their success clears the user's count
        assert!(limits.begin(ip(1), "ana", true, t + w.retry_after).is_ok());
        limits.succeeded(ip(1), "ana");
        assert!(limits.begin(ip(2), "ana", true, t + w.retry_after).is_ok());
        // another user is never slowed by guesses against ana
        assert!(limits.begin(ip(3), "ben", true, t).is_ok());
    }

    #[test]
    fn parallel_attempts_count_before_their_outcome_and_unknown_users_by_address_only() {
        let mut limits = SignInLimits::new(LimitConfig::default());
        let t = Instant::now();
        let allowed = (0..50)
            .filter(|_| limits.begin(ip(7), "mallory", false, t).is_ok())
            .count();
        assert_eq!(allowed, 5);
        assert!(limits.users.is_empty());
        // forgotten after an hour of quiet
        assert!(
            limits
                .begin(ip(7), "mallory", false, t + Duration::from_secs(3601))
                .is_ok()
        );
    }
}
