//! The time ratio of SPEC §14 (thesis §6.5.4): `T_ratio = T_optimal / T_spent`, with
//! `T_optimal` = the shortest path length over the chair's top speed ("assuming the maximum
//! velocity to travel the full distance"). 1 is a chair that drove the shortest path at full
//! speed from the first tick; turning on the spot and accelerating are not in `T_optimal`, so a
//! real run stays below 1.
//!
//! Where the length comes from is the caller's business; the simulator takes the smoothed
//! steepest-descent path of a cost-to-go field with `w_cost = 0` on the static costmap of the
//! unpadded footprint (so: the shortest path the axle can follow without the footprint touching
//! a wall, in metres, not in cost).

/// `path_m / max_speed_mps`; `None` unless both are finite and the speed positive.
pub fn optimal_time_s(path_m: f64, max_speed_mps: f64) -> Option<f64> {
    (path_m.is_finite() && path_m >= 0.0 && max_speed_mps.is_finite() && max_speed_mps > 0.0)
        .then(|| path_m / max_speed_mps)
}

/// `optimal_s / spent_s`; `None` when no time was spent.
pub fn ratio(optimal_s: f64, spent_s: f64) -> Option<f64> {
    (spent_s > 0.0 && optimal_s.is_finite()).then(|| optimal_s / spent_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ten_metres_at_one_metre_per_second_in_twenty_five_seconds_is_forty_percent() {
        // T_optimal = 10 m / 1 m/s = 10 s; 10 / 25 = 0.4
        let optimal = optimal_time_s(10.0, 1.0).expect("finite");
        assert_eq!(optimal, 10.0);
        assert_eq!(ratio(optimal, 25.0), Some(0.4));
        assert_eq!(optimal_time_s(3.0, 0.0), None);
        assert_eq!(optimal_time_s(f64::INFINITY, 1.0), None);
        assert_eq!(ratio(10.0, 0.0), None);
    }
}
