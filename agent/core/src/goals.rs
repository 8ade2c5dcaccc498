//! The goal set: destinations placed by the user or a clinician, by id (SPEC §6, §11).
//!
//! Requests that would break the set (a duplicate id, an unknown id, a non-finite pose) are
//! refused with an error that names the problem, and change nothing. Whether a pose is inside
//! the map or an obstacle is the controller's question, since it owns the costmap.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::geometry::Pose;
use crate::refusal::{number, quote};

/// A destination.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Goal {
    pub id: String,
    pub pose: Pose,
}

/// Why a goal request was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GoalError {
    #[error("goal id must be 1–64 characters of letters, digits, '-', '_' or '.', got {}", quote(.0))]
    BadId(String),
    #[error("a goal with id {} already exists", quote(.0))]
    DuplicateId(String),
    #[error("no goal with id {}", quote(.0))]
    UnknownId(String),
    #[error("goal pose must be three finite numbers, got [{}, {}, {}]", number(.0[0]), number(.0[1]), number(.0[2]))]
    NotFinite([f64; 3]),
    #[error("goal {} at ({}, {}) is outside the map", quote(.id), number(*.x), number(*.y))]
    OutsideMap { id: String, x: f64, y: f64 },
    #[error("goal {} at ({}, {}) is inside an obstacle (cost {cost})", quote(.id), number(*.x), number(*.y))]
    InObstacle {
        id: String,
        x: f64,
        y: f64,
        cost: u8,
    },
    #[error("at most {0} goals")]
    TooMany(usize),
}

/// The most goals a set holds (each costs a cost-to-go field per recomputation).
pub const MAX_GOALS: usize = 32;

/// An ordered set of goals with unique ids; `version` changes with every accepted change.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GoalSet {
    goals: Vec<Goal>,
    version: u64,
}

/// What an accepted change did, so the belief can follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalChange {
    Added(usize),
    Moved(usize),
    Removed(usize),
}

fn check_id(id: &str) -> Result<(), GoalError> {
    let ok = !id.is_empty()
        && id.len() <= 64
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if ok {
        Ok(())
    } else {
        Err(GoalError::BadId(id.to_string()))
    }
}

fn check_pose(pose: &Pose) -> Result<(), GoalError> {
    if pose.is_finite() {
        Ok(())
    } else {
        Err(GoalError::NotFinite([pose.x, pose.y, pose.theta]))
    }
}

impl GoalSet {
    pub fn goals(&self) -> &[Goal] {
        &self.goals
    }

    pub fn len(&self) -> usize {
        self.goals.len()
    }

    pub fn is_empty(&self) -> bool {
        self.goals.is_empty()
    }

    /// Changes with every accepted change; never for a refused one.
    pub fn version(&self) -> u64 {
        self.version
    }

    pub fn index_of(&self, id: &str) -> Option<usize> {
        self.goals.iter().position(|g| g.id == id)
    }

    pub fn get(&self, id: &str) -> Option<&Goal> {
        self.goals.iter().find(|g| g.id == id)
    }

    /// Checks an add without applying it.
    pub fn check_add(&self, id: &str, pose: &Pose) -> Result<(), GoalError> {
        check_id(id)?;
        check_pose(pose)?;
        if self.index_of(id).is_some() {
            return Err(GoalError::DuplicateId(id.to_string()));
        }
        if self.goals.len() >= MAX_GOALS {
            return Err(GoalError::TooMany(MAX_GOALS));
        }
        Ok(())
    }

    /// Checks a move without applying it.
    pub fn check_move(&self, id: &str, pose: &Pose) -> Result<usize, GoalError> {
        check_pose(pose)?;
        self.index_of(id)
            .ok_or_else(|| GoalError::UnknownId(id.to_string()))
    }

    pub fn add(&mut self, id: &str, pose: Pose) -> Result<GoalChange, GoalError> {
        self.check_add(id, &pose)?;
        self.goals.push(Goal {
            id: id.to_string(),
            pose,
        });
        self.version += 1;
        Ok(GoalChange::Added(self.goals.len() - 1))
    }

    pub fn move_goal(&mut self, id: &str, pose: Pose) -> Result<GoalChange, GoalError> {
        let i = self.check_move(id, &pose)?;
        self.goals[i].pose = pose;
        self.version += 1;
        Ok(GoalChange::Moved(i))
    }

    pub fn remove(&mut self, id: &str) -> Result<GoalChange, GoalError> {
        let i = self
            .index_of(id)
            .ok_or_else(|| GoalError::UnknownId(id.to_string()))?;
        self.goals.remove(i);
        self.version += 1;
        Ok(GoalChange::Removed(i))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refused_requests_change_nothing() {
        let mut set = GoalSet::default();
        set.add("kitchen", Pose::new(1.0, 2.0, 0.0)).expect("added");
        let before = set.clone();
        assert_eq!(
            set.add("kitchen", Pose::default()),
            Err(GoalError::DuplicateId("kitchen".into()))
        );
        assert_eq!(
            set.move_goal("bath", Pose::default()),
            Err(GoalError::UnknownId("bath".into()))
        );
        assert!(matches!(
            set.move_goal("kitchen", Pose::new(f64::NAN, 0.0, 0.0)),
            Err(GoalError::NotFinite(_))
        ));
        assert!(matches!(
            set.add("a b", Pose::default()),
            Err(GoalError::BadId(_))
        ));
        assert_eq!(set.remove("nope"), Err(GoalError::UnknownId("nope".into())));
        assert_eq!(set, before);
    }

    #[test]
    fn accepted_changes_bump_the_version() {
        let mut set = GoalSet::default();
        assert_eq!(set.add("a", Pose::default()), Ok(GoalChange::Added(0)));
        assert_eq!(set.add("b", Pose::default()), Ok(GoalChange::Added(1)));
        assert_eq!(
            set.move_goal("a", Pose::new(1.0, 0.0, 0.0)),
            Ok(GoalChange::Moved(0))
        );
        assert_eq!(set.remove("a"), Ok(GoalChange::Removed(0)));
        assert_eq!(set.version(), 4);
        assert_eq!(set.goals()[0].id, "b");
    }
}
