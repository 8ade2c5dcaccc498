//! The secondary task (SPEC §14, thesis §6.5.3): the **neglect rate** `η = T_task / T_spent`,
//! the share of the run the driver spent on the secondary task, and the **secondary-task
//! rate**, the task periods begun per minute (the thesis counts arithmetic questions answered
//! per minute; a simulated user's task period — a glance, a question — is its analogue).
//! Both come from a per-tick "attending" flag at a fixed tick rate, so shares of ticks are
//! shares of time.

/// Neglect and task periods of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attention {
    pub neglect_rate: f64,
    /// periods on the task begun (a run that starts on the task counts one)
    pub tasks_begun: u64,
}

/// Measures the flags of the ticks that have one; `None` when none has (nobody is known to
/// drive, e.g. autonomous mode without a user).
pub fn measure(is_attending: &[Option<bool>]) -> Option<Attention> {
    let known: Vec<bool> = is_attending.iter().flatten().copied().collect();
    if known.is_empty() {
        return None;
    }
    let on_task = known.iter().filter(|a| !**a).count();
    let mut tasks_begun = 0;
    let mut was_attending = true;
    for &a in &known {
        if was_attending && !a {
            tasks_begun += 1;
        }
        was_attending = a;
    }
    Some(Attention {
        neglect_rate: on_task as f64 / known.len() as f64,
        tasks_begun,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neglect_is_the_share_of_ticks_on_the_task() {
        // 10 ticks: on the task at ticks 0–1 (a period begun at the start) and 5–7: 5 of 10
        // → η = 0.5, 2 periods begun
        let flags: Vec<Option<bool>> = [
            false, false, true, true, true, false, false, false, true, true,
        ]
        .into_iter()
        .map(Some)
        .collect();
        let a = measure(&flags).expect("flags");
        assert_eq!(a.neglect_rate, 0.5);
        assert_eq!(a.tasks_begun, 2);
        assert_eq!(measure(&[None, None]), None);
        let always = measure(&[Some(true); 4]).expect("flags");
        assert_eq!((always.neglect_rate, always.tasks_begun), (0.0, 0));
    }
}
