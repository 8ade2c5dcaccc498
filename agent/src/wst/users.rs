//! The simulated users of the battery: user `i` of `n` has the `i`-th tremor level (rising),
//! and a reaction delay and an inattention that rise with it, from a steady, attentive driver
//! to a shaky, slow and distracted one. Every user has its own seed, and the same chance
//! [`DEFAULT_CHANGE_OF_MIND`] of heading first for another goal in a run (drawn per run from
//! its seed: `sim::user::mind`).

/// Default tremor levels for 5 users: from the able-bodied WHILL drivers
/// (`TYPICAL_TREMOR` is 0.03) to a severe tremor (α ≈ 0.6 at 10 Hz).
pub const DEFAULT_TREMOR_LEVELS: [f64; 5] = [0.02, 0.1, 0.2, 0.35, 0.5];
/// Reaction delay of the first and of the last user, s.
pub const DELAY_RANGE_S: (f64, f64) = (0.2, 0.5);
/// Share of time on the secondary task of the first and of the last user.
pub const INATTENTION_RANGE: (f64, f64) = (0.1, 0.3);
/// The chance, per run, that a user first heads for another goal and changes its mind.
pub const DEFAULT_CHANGE_OF_MIND: f64 = 0.2;

/// One simulated user.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct User {
    /// 0-based
    pub index: usize,
    pub tremor: f64,
    pub delay_s: f64,
    pub inattention: f64,
    /// the chance, per run, of a change of mind (`[driver] change_of_mind`)
    pub change_of_mind: f64,
    /// added to the task's seed
    pub seed: u64,
}

/// `n` users at the given tremor levels (one per user), or at [`DEFAULT_TREMOR_LEVELS`] for 5
/// users, or evenly from 0.02 to 0.5 otherwise.
pub fn population(n: usize, tremor_levels: Option<&[f64]>) -> Result<Vec<User>, String> {
    let levels: Vec<f64> = match tremor_levels {
        Some(levels) if levels.len() == n => levels.to_vec(),
        Some(levels) => {
            return Err(format!(
                "{} tremor levels given for {n} users: give one per user",
                levels.len()
            ));
        }
        None if n == DEFAULT_TREMOR_LEVELS.len() => DEFAULT_TREMOR_LEVELS.to_vec(),
        None => (0..n).map(|i| lerp((0.02, 0.5), share(i, n))).collect(),
    };
    if let Some(bad) = levels.iter().find(|l| !(0.0..=1.0).contains(*l)) {
        return Err(format!("tremor level {bad} is not in [0, 1]"));
    }
    Ok(levels
        .iter()
        .enumerate()
        .map(|(i, &tremor)| User {
            index: i,
            tremor,
            delay_s: lerp(DELAY_RANGE_S, share(i, n)),
            inattention: lerp(INATTENTION_RANGE, share(i, n)),
            change_of_mind: DEFAULT_CHANGE_OF_MIND,
            seed: 1000 * (i as u64 + 1),
        })
        .collect())
}

fn share(i: usize, n: usize) -> f64 {
    if n <= 1 {
        0.0
    } else {
        i as f64 / (n - 1) as f64
    }
}

fn lerp((a, b): (f64, f64), s: f64) -> f64 {
    a + (b - a) * s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn users_rise_in_tremor_delay_and_inattention() {
        let users = population(5, None).expect("five");
        let tremor: Vec<f64> = users.iter().map(|u| u.tremor).collect();
        assert_eq!(tremor, DEFAULT_TREMOR_LEVELS.to_vec());
        // delay 0.2 → 0.5 in steps of 0.075; inattention 0.1 → 0.3 in steps of 0.05
        assert!((users[1].delay_s - 0.275).abs() < 1e-12);
        assert!((users[4].inattention - 0.3).abs() < 1e-12);
        let three = population(3, None).expect("three");
        assert_eq!(three[1].tremor, 0.26);
        assert!(population(2, Some(&[0.1])).is_err());
        assert!(population(1, Some(&[1.5])).is_err());
        assert_eq!(population(1, None).expect("one")[0].tremor, 0.02);
    }
}
