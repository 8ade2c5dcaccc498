//! Goal-prediction accuracy over time (SPEC §14, thesis §6.5.5): the share of ticks whose most
//! probable goal is the true one, overall and per tenth of the path. The **fraction of the path
//! done** at a tick is the distance the axle has driven so far over the distance it drives in
//! the whole run (so it does not need the map; a chair that stands still stays in its decile).
//! Ticks without a prediction (no goals, or a tie at the top) count as wrong: the system did not
//! name the goal. The true goal is given per tick: a user who changes its mind, or tours
//! several goals, means another goal from then on.

/// Number of path fractions accuracy is reported by.
pub const DECILES: usize = 10;

/// Accuracy overall and by decile of the path (`None` where no tick falls).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accuracy {
    pub overall: Option<f64>,
    pub by_decile: [Option<f64>; DECILES],
}

/// Measures `(position, predicted goal, true goal)` ticks in time order.
pub fn measure<'a>(
    ticks: impl IntoIterator<Item = ([f64; 2], Option<&'a str>, &'a str)>,
) -> Accuracy {
    let ticks: Vec<([f64; 2], Option<&str>, &str)> = ticks.into_iter().collect();
    let mut driven_m = Vec::with_capacity(ticks.len());
    let mut total_m = 0.0;
    let mut previous: Option<[f64; 2]> = None;
    for (p, _, _) in &ticks {
        if let Some(q) = previous {
            total_m += (p[0] - q[0]).hypot(p[1] - q[1]);
        }
        driven_m.push(total_m);
        previous = Some(*p);
    }
    let mut hits = [0u64; DECILES];
    let mut counts = [0u64; DECILES];
    for ((_, predicted, true_goal), done_m) in ticks.iter().zip(&driven_m) {
        let fraction = if total_m > 0.0 { done_m / total_m } else { 0.0 };
        let decile = ((fraction * DECILES as f64).floor() as usize).min(DECILES - 1);
        if let (Some(c), Some(h)) = (counts.get_mut(decile), hits.get_mut(decile)) {
            *c += 1;
            if predicted == &Some(*true_goal) {
                *h += 1;
            }
        }
    }
    let share = |h: u64, c: u64| (c > 0).then(|| h as f64 / c as f64);
    let mut by_decile = [None; DECILES];
    for (slot, (h, c)) in by_decile.iter_mut().zip(hits.iter().zip(&counts)) {
        *slot = share(*h, *c);
    }
    Accuracy {
        overall: share(hits.iter().sum(), counts.iter().sum()),
        by_decile,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accuracy_by_the_distance_driven() {
        // 11 ticks 1 m apart along x: tick k has driven k of 10 m, fraction k/10 → decile k
        // (tick 10, fraction 1.0, joins decile 9). Wrong ("b") on ticks 0–2, right after.
        let ticks: Vec<([f64; 2], Option<&str>, &str)> = (0..=10)
            .map(|k| ([k as f64, 0.0], Some(if k < 3 { "b" } else { "a" }), "a"))
            .collect();
        let a = measure(ticks);
        // 8 of 11 right
        assert!((a.overall.expect("ticks") - 8.0 / 11.0).abs() < 1e-12);
        assert_eq!(a.by_decile[0], Some(0.0));
        assert_eq!(a.by_decile[2], Some(0.0));
        assert_eq!(a.by_decile[3], Some(1.0));
        assert_eq!(a.by_decile[9], Some(1.0)); // ticks 9 and 10
        // a tie (None) counts as wrong; a chair at rest keeps every tick in decile 0
        let still = measure([([0.0, 0.0], None, "a"), ([0.0, 0.0], Some("a"), "a")]);
        assert_eq!(still.overall, Some(0.5));
        assert_eq!(still.by_decile[0], Some(0.5));
        assert_eq!(still.by_decile[1], None);
        // a change of mind: "b" was right while the user meant "b"
        let changed = measure([
            ([0.0, 0.0], Some("b"), "b"),
            ([1.0, 0.0], Some("b"), "a"),
            ([2.0, 0.0], Some("a"), "a"),
        ]);
        assert!((changed.overall.expect("ticks") - 2.0 / 3.0).abs() < 1e-12);
    }
}
