//! The joystick at a fixed period, by sample-and-hold: the value at `t_0 + k·period` is the
//! newest sample stamped at or before it (what a 10 Hz logger reading the stick would have
//! written). The first output is the first sample; the last is at or before the last sample.
//! Series already at the period come out unchanged.

/// Resamples `(t, value)` pairs (in time order) every `period_s` from the first stamp, up to
/// the last slot at or before the last stamp. Returns nothing for no samples or a period that
/// is not positive.
pub fn hold<T: Copy>(samples: impl IntoIterator<Item = (f64, T)>, period_s: f64) -> Vec<T> {
    // a microsecond of slack, so that a 50 Hz tick at 0.1 s (0.1000000001) lands on its slot
    const SLACK_S: f64 = 1e-6;
    let samples: Vec<(f64, T)> = samples.into_iter().collect();
    let (Some(&(t0, first)), Some(&(t_last, _))) = (samples.first(), samples.last()) else {
        return Vec::new();
    };
    if period_s.is_nan() || period_s <= 0.0 || t_last.is_nan() || t_last < t0 {
        return Vec::new();
    }
    let slots = ((t_last - t0 + SLACK_S) / period_s).floor() as usize + 1;
    let mut out = Vec::with_capacity(slots);
    let mut held = first;
    let mut next = 0;
    for k in 0..slots {
        let due_s = t0 + k as f64 * period_s;
        while let Some(&(t, value)) = samples.get(next) {
            if t > due_s + SLACK_S {
                break;
            }
            held = value;
            next += 1;
        }
        out.push(held);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifty_hertz_becomes_ten_hertz_by_holding_the_newest_sample() {
        // ticks at 0, 0.02, …, 0.48 with value = tick index; 10 Hz slots at 0, 0.1, …, 0.4
        // hold the ticks 0, 5, 10, 15, 20 (0.4 s is tick 20; ticks 21–24 come after it)
        let ticks: Vec<(f64, u32)> = (0..25).map(|k| (k as f64 / 50.0, k)).collect();
        assert_eq!(hold(ticks, 0.1), vec![0, 5, 10, 15, 20]);
    }

    #[test]
    fn a_series_at_the_period_is_unchanged_and_gaps_hold_the_last_value() {
        let same: Vec<(f64, i32)> = (0..4).map(|k| (k as f64 * 0.1, k)).collect();
        assert_eq!(hold(same, 0.1), vec![0, 1, 2, 3]);
        // a sample at 0 and the next at 0.35: slots 0, 0.1, 0.2, 0.3 hold 7, none yet at 0.35
        assert_eq!(hold([(0.0, 7), (0.35, 9)], 0.1), vec![7, 7, 7, 7]);
        assert!(hold(Vec::<(f64, i32)>::new(), 0.1).is_empty());
        assert!(hold([(0.0, 1)], 0.0).is_empty());
    }
}
