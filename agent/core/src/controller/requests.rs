//! The requests a client may make between two ticks (SPEC §11: `ctl/goals`, `ctl/mode`,
//! `ctl/stop`). A refused request changes nothing and is told as an event.

use super::{Controller, ControllerEvent};
use crate::costmap::{INSCRIBED, LETHAL, NO_INFORMATION};
use crate::geometry::Pose;
use crate::goals::{GoalChange, GoalError};
use crate::supervisor::{Mode, ModeError, ModeName, ReachTracker};

impl Controller {
    fn reject<T, E: std::fmt::Display>(&mut self, request: String, error: E) -> Result<T, E> {
        self.pending_events.push(ControllerEvent::RequestRejected {
            request,
            error: error.to_string(),
        });
        Err(error)
    }

    /// Refuses a goal pose outside the map or inside (or within the inscribed radius of) an
    /// obstacle in the current costmap. A controller that builds its map accepts goals outside
    /// the map built so far and in unknown space (`controller/mapping.rs`).
    fn check_goal_position(&self, id: &str, pose: &Pose) -> Result<(), GoalError> {
        let master = self.costmap.master();
        let Some((ix, iy)) = master.geometry.cell_of(pose.position()) else {
            if self.builds_map && pose.is_finite() {
                // outside the map built so far: the map grows to hold it (see `mapping`)
                return Ok(());
            }
            return Err(GoalError::OutsideMap {
                id: id.to_string(),
                x: pose.x,
                y: pose.y,
            });
        };
        let cost = master.get(ix, iy).unwrap_or(LETHAL);
        let blocked = cost == LETHAL
            || cost == INSCRIBED
            || (cost == NO_INFORMATION && self.config.costmap.unknown_is_lethal);
        if blocked {
            return Err(GoalError::InObstacle {
                id: id.to_string(),
                x: pose.x,
                y: pose.y,
                cost,
            });
        }
        Ok(())
    }

    fn goal_changed(&mut self, op: &str, id: &str) {
        self.pending_events.push(ControllerEvent::GoalsChanged {
            op: op.into(),
            id: id.into(),
        });
    }

    /// Adds a goal; it starts at its uniform share of the belief. Refused requests change
    /// nothing.
    pub fn add_goal(&mut self, id: &str, pose: Pose) -> Result<(), GoalError> {
        let checked = self
            .goals
            .check_add(id, &pose)
            .and_then(|()| self.check_goal_position(id, &pose));
        if let Err(e) = checked {
            return self.reject(format!("add goal {id:?}"), e);
        }
        self.goals.add(id, pose)?;
        self.cover_point(pose.position());
        self.goal_keys.push(self.next_goal_key);
        self.next_goal_key += 1;
        self.tracker.push(&self.config.prediction);
        self.reach.push(ReachTracker::default());
        self.goal_changed("add", id);
        Ok(())
    }

    /// Moves a goal; its belief restarts at its uniform share.
    pub fn move_goal(&mut self, id: &str, pose: Pose) -> Result<(), GoalError> {
        let checked = self
            .goals
            .check_move(id, &pose)
            .and_then(|_| self.check_goal_position(id, &pose));
        if let Err(e) = checked {
            return self.reject(format!("move goal {id:?}"), e);
        }
        self.cover_point(pose.position());
        if let GoalChange::Moved(i) = self.goals.move_goal(id, pose)? {
            self.tracker.reset(i, &self.config.prediction);
            self.reach[i] = ReachTracker::default();
        }
        self.goal_changed("move", id);
        Ok(())
    }

    /// Removes a goal. Removing the autonomous goal stops the chair.
    pub fn remove_goal(&mut self, id: &str) -> Result<(), GoalError> {
        let i = match self.goals.remove(id) {
            Ok(GoalChange::Removed(i)) => i,
            Ok(_) => return Ok(()),
            Err(e) => return self.reject(format!("remove goal {id:?}"), e),
        };
        self.goal_keys.remove(i);
        self.tracker.remove(i, &self.config.prediction);
        self.reach.remove(i);
        self.goal_changed("remove", id);
        self.supervisor.goal_removed(id);
        self.tell_mode_changes();
        Ok(())
    }

    /// Switches mode by name. Autonomous needs a goal: `goal`, or the most probable one; the
    /// other modes ignore `goal`.
    pub fn set_mode(&mut self, name: ModeName, goal: Option<&str>) -> Result<Mode, ModeError> {
        let view = super::goals_view(&self.goals, &self.tracker);
        let result = self.supervisor.request(name, goal, &view);
        let mode = match result {
            Ok(mode) => mode,
            Err(e) => {
                let what = match goal {
                    Some(g) if name == ModeName::Autonomous => format!("mode autonomous to {g:?}"),
                    _ => format!("mode {}", name.as_str()),
                };
                return self.reject(what, e);
            }
        };
        if let Mode::Autonomous { goal } = &mode
            && let Some(i) = self.goals.index_of(goal)
        {
            self.reach[i] = ReachTracker::default();
        }
        if mode == Mode::Explore {
            self.explorer.restart();
        }
        self.autonomy.reset();
        self.tell_mode_changes();
        Ok(mode)
    }

    /// Brings the chair to rest with the braking deceleration and holds it until a mode is
    /// chosen again.
    pub fn stop(&mut self) {
        self.supervisor.stop();
        self.tell_mode_changes();
    }
}
