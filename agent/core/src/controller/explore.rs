//! The controller's side of the object search (explore mode, [`crate::search`]): detector
//! observations in ([`Controller::detect`]), the next pose chosen off the tick
//! ([`Controller::search_request`], run by the caller like [`Controller::planning_request`],
//! and [`Controller::install_search`]), autonomous driving toward it, and the stop when the
//! object is found. The pose is not a goal: it joins neither the clinician's goal set nor
//! prediction.

use std::sync::Arc;

use super::{Controller, ControllerEvent};
use crate::autonomy::Leg;
use crate::geometry::{Pose, Twist};
use crate::planner::{Goal, GoalId};
use crate::safety::emergency::ArcMemo;
use crate::search::explore::{Explorer, SearchEvent};
use crate::search::{Detection, SearchPhase, SearchPlan, SearchRequest, SearchSnapshot, Strategy};
use crate::supervisor::{Mode, braking_command};

/// The planner's key of the search's next pose (goals count their keys up from 0).
const SEARCH_GOAL: GoalId = GoalId(u32::MAX);

impl Controller {
    /// The search's state: belief, target, the find.
    pub fn explorer(&self) -> &Explorer {
        &self.explorer
    }

    /// What the search is doing, for display ([`Explorer::snapshot`]: the belief per block,
    /// the next pose, the poses given up, the find).
    pub fn search_snapshot(&self) -> SearchSnapshot {
        self.explorer.snapshot()
    }

    /// Where the search is: over (found, exhausted), going on in explore mode, or idle.
    pub fn search_phase(&self) -> SearchPhase {
        if self.explorer.found().is_some() {
            SearchPhase::Found
        } else if self.explorer.is_over() {
            SearchPhase::Exhausted
        } else if *self.supervisor.mode() == Mode::Explore {
            SearchPhase::Searching
        } else {
            SearchPhase::Idle
        }
    }

    /// Chooses how explore mode picks its next pose (the scenario's `[search] strategy`).
    pub fn set_search_strategy(&mut self, strategy: Strategy) {
        self.explorer.set_strategy(strategy);
    }

    /// Whether a detector observation is due at `now_s` (`search.rate_hz`), in explore mode.
    pub fn detection_due(&self, now_s: f64) -> bool {
        *self.supervisor.mode() == Mode::Explore && self.explorer.observation_due(now_s)
    }

    /// One detector observation (a real chair's detector, or the simulator's from the true
    /// world), taken between ticks in explore mode (ignored in the other modes): the Bayes
    /// update of the belief over what the detector saw on the controller's map, and, when the
    /// object is found, the `object_found` event and the stop (the mode goes to `stopped`).
    pub fn detect(&mut self, detection: &Detection) {
        if *self.supervisor.mode() != Mode::Explore {
            return;
        }
        // the view is cast on the map as it is now, so the belief must share its lattice; the
        // rest of a map's changes (walls found, space cut off) wait for the next request
        if self.explorer.belief().geometry() != &self.map.geometry {
            self.follow_map_in_search();
        }
        // the detector's pose as given (odometry), placed in the map like every input pose
        let detection = Detection {
            pose: self.in_map_frame(&detection.pose),
            ..*detection
        };
        if self.explorer.observe(&self.map, &detection).is_some() {
            self.autonomy.reset();
            self.supervisor.search_over();
        }
        self.tell_search_events();
        self.tell_mode_changes();
    }

    /// The choice of the next pose, when explore mode needs one. Run it off the tick
    /// ([`SearchRequest::run`]) and hand the result to [`Controller::install_search`].
    pub fn search_request(&mut self) -> Option<SearchRequest> {
        if *self.supervisor.mode() != Mode::Explore || !self.explorer.wants_request() {
            return None;
        }
        let pose = self.last_pose?;
        self.follow_map_in_search();
        let costmap = Arc::new(self.costmap.master().clone());
        let footprint = self.config.padded_footprint();
        self.explorer
            .request(&self.map, &costmap, pose, &self.config.planner, &footprint)
    }

    /// The belief follows the map installed since it last did (the map built online): new
    /// space gets its prior mass, cells found occupied lose theirs. It walks the whole map
    /// (tens of ms on a building's), so not per installed scan nor per detection: when a next
    /// pose is requested, and when a detection finds the map grown.
    fn follow_map_in_search(&mut self) {
        if std::mem::take(&mut self.search_map_stale) {
            self.explorer.follow_map(&self.map);
        }
    }

    /// The search's next pose as one more goal of the planner's, keyed apart from the goals:
    /// its field is then repaired with every scan like theirs. The field that came with the
    /// pose was computed once, on the costmap of its request; on a map being built, the way it
    /// leads through unknown space meets walls, and a chair that followed it pushed along them
    /// until the pose timed out. `None` out of explore mode or without a target. Counts the
    /// changes of the pose, for the planner's request.
    pub(super) fn search_goal(&mut self) -> Option<Goal> {
        let pose = if *self.supervisor.mode() == Mode::Explore {
            self.explorer.target().map(|t| t.pose)
        } else {
            None
        };
        if pose != self.search_goal {
            self.search_goal = pose;
            self.search_goal_version += 1;
        }
        pose.map(|pose| Goal {
            id: SEARCH_GOAL,
            pose,
        })
    }

    /// Installs the next pose computed by a [`SearchRequest`]; with nothing left to see the
    /// search is over and the chair stops.
    pub fn install_search(&mut self, plan: SearchPlan, now_s: f64) {
        self.explorer.install(plan, now_s);
        self.tell_search_events();
    }

    /// Explore mode's command: autonomous driving toward the search's next pose; braking to
    /// rest while there is none yet, and while a detection waits for its confirmation
    /// ([`Explorer::confirming`]).
    pub(super) fn explore_drive(
        &mut self,
        now_s: f64,
        pose: &Pose,
        velocity: Twist,
        arcs: &ArcMemo,
    ) -> (Twist, Option<Leg>) {
        // the planner's field once it has one (repaired as the map grows), else the request's
        let fields = Arc::clone(self.replanner.fields());
        let fresh = self
            .explorer
            .target()
            .and_then(|t| fields.get(SEARCH_GOAL).filter(|f| f.goal() == t.pose));
        let target = self.explorer.target_at(now_s, pose, fresh).cloned();
        self.tell_search_events();
        let Some(target) = target.filter(|_| !self.explorer.confirming(now_s)) else {
            self.autonomy.reset();
            let e = &self.config.emergency;
            let tick_s = self.config.tick_s();
            let braking =
                braking_command(velocity, e.brake_decel_mps2, e.brake_decel_radps2, tick_s);
            return (braking, None);
        };
        let field = fresh.unwrap_or(&target.field);
        let arrival = self.explorer.arrival();
        let driven = self.drive_along(now_s, pose, velocity, field, arrival, arcs);
        if driven.arrived {
            self.explorer.arrived(pose);
            self.autonomy.reset();
        }
        (driven.command, Some(driven.leg))
    }

    /// The search's events as the controller's; an exhausted search stops the chair.
    fn tell_search_events(&mut self) {
        for event in self.explorer.take_events() {
            let event = match event {
                SearchEvent::Found(f) => ControllerEvent::ObjectFound {
                    pose: f.chair,
                    object: [f.object.x, f.object.y],
                    belief: f.belief,
                    stamp_s: f.stamp_s,
                },
                SearchEvent::NextPose {
                    pose,
                    reward,
                    value,
                } => ControllerEvent::SearchPose {
                    pose,
                    reward,
                    value,
                },
                SearchEvent::GivenUp { pose, why } => ControllerEvent::SearchPoseGivenUp {
                    pose,
                    why: why.to_string(),
                },
                SearchEvent::Exhausted => {
                    self.supervisor.search_over();
                    ControllerEvent::SearchExhausted
                }
            };
            self.pending_events.push(event);
        }
        self.tell_mode_changes();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::controller::Inputs;
    use crate::search::explore::tests::open_room;
    use crate::supervisor::ModeName;

    /// Driving to its next pose, the chair brakes on a detection that waits for its
    /// confirmation, and drives on once a miss has ended the wait.
    #[test]
    fn the_chair_holds_still_while_a_detection_waits_for_its_confirmation() {
        let mut c = Controller::new(Config::default(), &open_room());
        c.set_mode(ModeName::Explore, None).expect("explore mode");
        let pose = Pose::new(1.0, 1.0, 0.0);
        let moving = Twist::new(0.5, 0.0);
        let tick = |c: &mut Controller, now_s: f64| {
            c.step(&Inputs {
                now_s,
                joystick: None,
                scan: None,
                pose,
                velocity: moving,
            })
            .cmd_assisted
        };
        tick(&mut c, 0.0);
        let request = c.search_request().expect("a request");
        c.install_search(request.run(), 0.0);
        let target = c.explorer().target().expect("a next pose").pose;
        let look = |c: &mut Controller, stamp_s: f64, detected: bool| {
            c.detect(&Detection {
                stamp_s,
                pose,
                detected,
            })
        };
        let driving = tick(&mut c, 0.02);
        assert!(!driving.is_zero(), "drives to its next pose: {driving:?}");
        look(&mut c, 0.03, true);
        let held = tick(&mut c, 0.04);
        let tick_s = c.config().tick_s();
        let e = c.config().emergency;
        assert!(
            (held.v_mps - (moving.v_mps - e.brake_decel_mps2 * tick_s)).abs() < 1e-9,
            "brakes: {held:?}"
        );
        assert_eq!(c.explorer().target().map(|t| t.pose), Some(target));
        look(&mut c, 0.53, false);
        let again = tick(&mut c, 0.54);
        assert!(!again.is_zero(), "drives on: {again:?}");
        assert!(
            again.v_mps > held.v_mps || again.w_radps != 0.0,
            "{again:?}"
        );
    }
}
