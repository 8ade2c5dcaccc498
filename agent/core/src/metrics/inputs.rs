//! Joystick inputs per minute (SPEC §14, thesis fig. 6.11). An **input** is a departure of the
//! stick from the dead band: a sample of the fixed-period series whose radial deflection
//! `√(forward² + turn²)` exceeds the dead band while the previous sample's did not (the first
//! sample counts when it is already outside). Holding the stick is one input however long it
//! lasts; letting go and pushing again is two. Counting on the 10 Hz series (not on the 50 Hz
//! ticks) means a shaking hand that grazes the dead band's edge counts at most ten times a
//! second, like the thesis' logger.

/// The inputs of a series of `[forward, turn]` samples.
pub fn count(axes: &[[f64; 2]], dead_band: f64) -> u64 {
    let mut was_outside = false;
    let mut inputs = 0;
    for [forward, turn] in axes {
        let is_outside = forward.hypot(*turn) > dead_band;
        if is_outside && !was_outside {
            inputs += 1;
        }
        was_outside = is_outside;
    }
    inputs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_departure_from_the_dead_band_is_one_input() {
        // dead band 0.1: out (0.5), held out (0.08, 0.08 → 0.113), back in (0.05), out again
        // (0, −0.2), in (0), out (0.3, 0.3) → 3 departures
        let axes = [
            [0.5, 0.0],
            [0.08, 0.08],
            [0.05, 0.0],
            [0.0, -0.2],
            [0.0, 0.0],
            [0.3, 0.3],
        ];
        assert_eq!(count(&axes, 0.1), 3);
        assert_eq!(count(&[[0.1, 0.0], [0.0, 0.0]], 0.1), 0);
        assert_eq!(count(&[], 0.1), 0);
    }
}
