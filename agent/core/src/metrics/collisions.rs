//! Collisions (SPEC §14): contact *episodes*. A chair pressed against an obstacle touches it on
//! many ticks; a contact less than [`EPISODE_GAP_S`] after the previous contact tick belongs to
//! the same episode (the simulator counts its `collisions` the same way, at its physics steps).

/// Contacts closer in time than this are one collision, s.
pub const EPISODE_GAP_S: f64 = 1.0;

/// Contact episodes and ticks in contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Contacts {
    pub episodes: u64,
    pub ticks: u64,
}

/// Counts the contacts of `(t, is_collision)` ticks in time order.
pub fn count(ticks: &[(f64, bool)]) -> Contacts {
    let mut contacts = Contacts::default();
    let mut last_s: Option<f64> = None;
    for &(t, is_collision) in ticks {
        if !is_collision {
            continue;
        }
        contacts.ticks += 1;
        if last_s.is_none_or(|last| t - last >= EPISODE_GAP_S + 1e-9) {
            contacts.episodes += 1;
        }
        last_s = Some(t);
    }
    contacts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contacts_within_a_second_are_one_episode() {
        // contacts at 1.0, 1.02, 1.5 (one episode: gaps 0.02, 0.48), then 3.0 (gap 1.5: a
        // second), then 3.9 (gap 0.9: same) → 2 episodes, 5 ticks
        let ticks = [
            (0.98, false),
            (1.0, true),
            (1.02, true),
            (1.5, true),
            (2.0, false),
            (3.0, true),
            (3.9, true),
        ];
        assert_eq!(
            count(&ticks),
            Contacts {
                episodes: 2,
                ticks: 5
            }
        );
        assert_eq!(count(&[(0.0, false)]), Contacts::default());
    }
}
