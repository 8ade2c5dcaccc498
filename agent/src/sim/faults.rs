//! Scripted faults (SPEC §10 fail-safe tests), each active during `[from_s, to_s)`:
//! - `joystick_dropout`: no joystick samples are delivered; the controller keeps the last one it
//!   got, with its old stamp, and must notice that it is stale;
//! - `laser_dropout`: no scans are delivered;
//! - `laser_freeze`: a frozen driver: at every laser period the last scan taken before the
//!   fault began is delivered again, with its original stamp (none if no scan was taken yet).
//!
//! A dropout wins over a freeze when both are active.

use crate::scenario::{Fault, FaultKind};

/// What the laser delivers on a laser period.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LaserDelivery {
    Fresh,
    Nothing,
    Frozen,
}

/// A fault starting or ending on a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultChange {
    pub kind: FaultKind,
    pub started: bool,
}

/// The faults of a run and which of them are active.
#[derive(Debug, Clone)]
pub struct FaultSchedule {
    faults: Vec<Fault>,
    active: Vec<bool>,
}

impl FaultSchedule {
    pub fn new(faults: &[Fault]) -> Self {
        Self {
            faults: faults.to_vec(),
            active: vec![false; faults.len()],
        }
    }

    /// Moves the schedule to time `t_s`; returns the faults that started or ended.
    pub fn advance(&mut self, t_s: f64) -> Vec<FaultChange> {
        let mut changes = Vec::new();
        for (fault, active) in self.faults.iter().zip(self.active.iter_mut()) {
            let now = fault.is_active(t_s);
            if now != *active {
                changes.push(FaultChange {
                    kind: fault.kind,
                    started: now,
                });
                *active = now;
            }
        }
        changes
    }

    fn is_active(&self, kind: FaultKind) -> bool {
        self.faults
            .iter()
            .zip(&self.active)
            .any(|(f, &a)| a && f.kind == kind)
    }

    /// Whether a joystick sample taken now reaches the controller.
    pub fn joystick_delivered(&self) -> bool {
        !self.is_active(FaultKind::JoystickDropout)
    }

    pub fn laser_delivery(&self) -> LaserDelivery {
        if self.is_active(FaultKind::LaserDropout) {
            LaserDelivery::Nothing
        } else if self.is_active(FaultKind::LaserFreeze) {
            LaserDelivery::Frozen
        } else {
            LaserDelivery::Fresh
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_are_half_open_and_report_changes() {
        let mut s = FaultSchedule::new(&[
            Fault {
                kind: FaultKind::JoystickDropout,
                from_s: 2.0,
                to_s: 3.5,
            },
            Fault {
                kind: FaultKind::LaserFreeze,
                from_s: 3.0,
                to_s: 4.0,
            },
            Fault {
                kind: FaultKind::LaserDropout,
                from_s: 3.5,
                to_s: 3.6,
            },
        ]);
        assert!(s.advance(1.98).is_empty());
        assert!(s.joystick_delivered());
        let c = s.advance(2.0);
        assert_eq!(
            c,
            vec![FaultChange {
                kind: FaultKind::JoystickDropout,
                started: true
            }]
        );
        assert!(!s.joystick_delivered());
        assert_eq!(s.laser_delivery(), LaserDelivery::Fresh);
        s.advance(3.0);
        assert_eq!(s.laser_delivery(), LaserDelivery::Frozen);
        let c = s.advance(3.5);
        assert_eq!(c.len(), 2);
        assert!(s.joystick_delivered());
        assert_eq!(s.laser_delivery(), LaserDelivery::Nothing);
        s.advance(3.6);
        assert_eq!(s.laser_delivery(), LaserDelivery::Frozen);
        s.advance(4.0);
        assert_eq!(s.laser_delivery(), LaserDelivery::Fresh);
    }
}
