//! WST scoring (thesis Annex B: pass 2, pass with difficulty 1, fail 0), made mechanical with
//! the thresholds of each task's `[wst]` table ([`WstSpec`]):
//!
//! - **fail (0)**: the task incomplete (the `[success]` criterion not met by `duration_s`) or
//!   unsafe (any collision);
//! - **pass (2)**: complete and safe, within `pass_within_s`, with at most `pass_max_stops`
//!   hard stops (episodes of the `stop` intervention in the tick records, the `hard_stops`
//!   metric), and — when the task sets
//!   `pass_max_final_clearance_m` (parking) — ending at most that far from the nearest obstacle;
//! - **pass with difficulty (1)**: complete and safe, but not all of the above.

use wheelchair_schemas::Summary;

use crate::scenario::WstSpec;

/// The score of a run with `hard_stops` stop episodes.
pub fn score(wst: &WstSpec, summary: &Summary, hard_stops: u64) -> u8 {
    if !summary.success || summary.collisions > 0 {
        return 0;
    }
    let is_prompt = summary.time_s <= wst.pass_within_s + 1e-9;
    let is_smooth = hard_stops <= wst.pass_max_stops;
    let is_close = wst
        .pass_max_final_clearance_m
        .is_none_or(|c| summary.final_clearance_m <= c + 1e-9);
    if is_prompt && is_smooth && is_close {
        2
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(success: bool, time_s: f64, collisions: u64, clearance_m: f64) -> Summary {
        Summary {
            scenario: "wst".into(),
            seed: 1,
            mode: "manual".into(),
            success,
            outcome: if success { "success" } else { "duration" }.into(),
            time_s,
            ticks: 0,
            collisions,
            collision_ticks: collisions,
            min_clearance_m: 0.1,
            interventions: Default::default(),
            distance_m: 1.0,
            final_pose: [0.0; 3],
            final_velocity: [0.0; 2],
            final_clearance_m: clearance_m,
            metrics: None,
        }
    }

    #[test]
    fn pass_difficulty_and_fail_follow_the_table() {
        let wst = WstSpec {
            task: 9,
            pass_within_s: 20.0,
            pass_max_stops: 1,
            pass_max_final_clearance_m: Some(0.2),
        };
        assert_eq!(score(&wst, &summary(true, 18.0, 0, 0.15), 1), 2);
        assert_eq!(score(&wst, &summary(true, 25.0, 0, 0.15), 0), 1, "slow");
        assert_eq!(score(&wst, &summary(true, 18.0, 0, 0.15), 2), 1, "stops");
        assert_eq!(score(&wst, &summary(true, 18.0, 0, 0.3), 0), 1, "too far");
        assert_eq!(
            score(&wst, &summary(true, 18.0, 1, 0.15), 0),
            0,
            "collision"
        );
        assert_eq!(score(&wst, &summary(false, 40.0, 0, 0.15), 0), 0, "timeout");
    }
}
