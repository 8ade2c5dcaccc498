//! Episodes of a per-tick flag: hard stops of the emergency layer, and the simulated user's
//! fights and stalls (SPEC §14, issue 10). An **episode** is a run of ticks with the flag set;
//! two runs less than `merge_gap_s` apart (from the last flagged tick of one to the first of
//! the next) are one episode, so a flag that flickers on and off counts once.
//!
//! - **Hard stops** ([`HARD_STOP_GAP_S`]): ticks whose intervention is `stop` (the command
//!   replaced by zero). The emergency layer that holds a chair against a table can alternate
//!   `stop` and `slow` from tick to tick; that is one stop, not fifty.
//! - **Fights** and **stalls**: ticks on which the simulated user was fighting a chair that
//!   pulled the wrong way (pushing harder, then letting go), or recovering from a chair that
//!   would not move (backing off, turning); consecutive ticks only (gap 0): the user model
//!   already decides when one begins and ends.

/// Stop ticks less than this apart are one hard stop, s.
pub const HARD_STOP_GAP_S: f64 = 0.5;

/// Counts the episodes of `(t, flag)` ticks in time order.
pub fn count(ticks: impl IntoIterator<Item = (f64, bool)>, merge_gap_s: f64) -> u64 {
    let mut episodes = 0;
    let mut last_flagged_s: Option<f64> = None;
    let mut was_flagged = false;
    for (t, is_flagged) in ticks {
        if is_flagged {
            let is_continued =
                was_flagged || last_flagged_s.is_some_and(|last| t - last < merge_gap_s - 1e-9);
            if !is_continued {
                episodes += 1;
            }
            last_flagged_s = Some(t);
        }
        was_flagged = is_flagged;
    }
    episodes
}

/// As [`count`] for flags that may be unknown (`None`: no simulated user on that tick);
/// `None` when no tick has one.
pub fn count_known(ticks: impl IntoIterator<Item = (f64, Option<bool>)>) -> Option<u64> {
    let mut is_known = false;
    let n = count(
        ticks.into_iter().filter_map(|(t, flag)| {
            is_known |= flag.is_some();
            flag.map(|f| (t, f))
        }),
        0.0,
    );
    is_known.then_some(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_50_hz(flags: &[bool]) -> Vec<(f64, bool)> {
        flags
            .iter()
            .enumerate()
            .map(|(k, &f)| (k as f64 * 0.02, f))
            .collect()
    }

    #[test]
    fn runs_closer_than_the_gap_are_one_episode() {
        // ticks 0.02 s apart: stop on 1–2, off on 3–10 (0.16 s gap), stop on 11, off on 12–50
        // (0.78 s gap), stop on 51
        let mut flags = vec![false; 52];
        for k in [1, 2, 11, 51] {
            flags[k] = true;
        }
        let ticks = at_50_hz(&flags);
        assert_eq!(count(ticks.iter().copied(), HARD_STOP_GAP_S), 2);
        // without merging: three runs
        assert_eq!(count(ticks.iter().copied(), 0.0), 3);
        assert_eq!(count(at_50_hz(&[false; 10]), HARD_STOP_GAP_S), 0);
        // a stop held from the first tick to the last is one
        assert_eq!(count(at_50_hz(&[true; 10]), HARD_STOP_GAP_S), 1);
    }

    #[test]
    fn unknown_flags_are_skipped_and_all_unknown_is_none() {
        let ticks = [
            (0.0, Some(false)),
            (0.02, Some(true)),
            (0.04, None),
            (0.06, Some(true)),
            (0.08, Some(false)),
            (0.1, Some(true)),
        ];
        // the unknown tick does not split the first run: 2 episodes
        assert_eq!(count_known(ticks), Some(2));
        assert_eq!(count_known([(0.0, None), (0.02, None)]), None);
        assert_eq!(count_known([(0.0, Some(false))]), Some(0));
    }
}
