//! The controller's side of a map that changes while it runs: the map the chair builds as it
//! drives through a place it does not know (`[map] known = false`, SPEC §15 revision 2), or a
//! robot's own SLAM (`/map` and `map → odom`).
//!
//! The mapper runs beside the tick, as the planner does ([`crate::mapping::MapFeed`]: in the
//! simulator between two ticks, in `wheelchair agent` on a thread of its own); its results come
//! in through [`Controller::install_map`], between two ticks, and the tick never waits for
//! them. An update is a patch of the map (the cells a scan can have changed, on the map's
//! lattice) and the correction `map ← odom`:
//!
//! - a patch inside the controller's map replaces those cells of the static layer
//!   ([`LayeredCostmap::update_static`]): the master is updated around the cells whose cost
//!   changed, and the planner repairs its fields from the changed cells as after a scan;
//! - a patch that reaches outside it grows the map on the same lattice to hold both, plus
//!   `mapping.growth_margin_m` on every side, so growing is rare: the costmap is then rebuilt
//!   (its version goes on, so the planner sees the change and, the geometry being new,
//!   recomputes its fields). Laser marks of the obstacle layer start again from the next scan;
//!   the emergency layer brakes on the scan's own points meanwhile;
//! - a patch off the lattice (another resolution or origin: a SLAM that re-anchored its map)
//!   replaces the whole map and rebuilds.
//!
//! With a correction installed, every pose the controller is given (the odometry pose of
//! [`super::Inputs`], and each scan's sensor pose) is placed in the map frame with it before
//! the tick uses it: the controller's pose, what it plans, publishes and records, is in the map
//! frame ([`super::Outputs::pose`]).
//!
//! A controller that builds its map ([`Controller::building_map`]) starts from a map that is
//! all unknown. Unknown cells are passable there whatever `costmap.unknown_is_lethal` says
//! (otherwise nothing could be planned into the unknown and the chair, whose own cells are
//! unknown before the first scan, could not move): the planner pays `planner.unknown_factor`
//! for them and the emergency layer brakes on the built map's walls and the laser's points.
//! Goals may lie in unknown space or outside the map built so far: the map grows to hold them
//! at once (a goal inside a known obstacle is still refused). A goal that turns out to be
//! inside a wall once the laser sees it becomes unreachable (`goal_indeterminate`).

use std::sync::Arc;

use nalgebra::Point2;
use thiserror::Error;

use super::Controller;
use crate::costmap::LayeredCostmap;
use crate::costmap::window::CellWindow;
use crate::geometry::Pose;
use crate::map::{GridGeometry, OCCUPANCY_UNKNOWN, OccupancyGrid};
use crate::mapping::MapUpdate;

/// What [`Controller::install_map`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapInstalled {
    /// the patch was inside the map: these cells of it were replaced (`changed`: whether any
    /// cost changed)
    Window { window: CellWindow, changed: bool },
    /// the map grew to hold the patch, and the costmap was rebuilt
    Grown { width: usize, height: usize },
    /// the patch was off the map's lattice and replaced the whole map
    Replaced { width: usize, height: usize },
}

/// An update that cannot be installed; nothing changed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MapUpdateError {
    #[error("map update: {0}")]
    Invalid(String),
}

/// How close a patch's offset must be to a whole number of cells to be on the lattice.
const LATTICE_TOLERANCE_CELLS: f64 = 1e-6;

impl Controller {
    /// A controller for a place it does not know: it starts from `start`, normally all unknown
    /// ([`crate::mapping::unknown_grid`]), on the lattice its mapper builds on, and expects
    /// [`Controller::install_map`] to bring the map in as it is built (see the module docs:
    /// unknown is passable, goals in unknown space are accepted).
    pub fn building_map(mut config: crate::config::Config, start: &OccupancyGrid) -> Self {
        config.costmap.unknown_is_lethal = false;
        let mut controller = Controller::new(config, start);
        controller.builds_map = true;
        controller
    }

    /// Whether the controller builds its map as it drives ([`Controller::building_map`]).
    pub fn builds_map(&self) -> bool {
        self.builds_map
    }

    /// The map the costmap's static layer holds now (the map given at the start, with every
    /// update installed since).
    pub fn map(&self) -> &OccupancyGrid {
        &self.map
    }

    /// How many times the map changed since the start: each installed update
    /// ([`Controller::install_map`]) and each growth to hold a goal count one. Equal versions
    /// are the same map; a publisher sends the map again when it grew.
    pub fn map_version(&self) -> u64 {
        self.map_version
    }

    /// The correction `map ← odom` the poses are placed with (`None`: poses are taken as given,
    /// in the map frame).
    pub fn map_from_odom(&self) -> Option<Pose> {
        self.map_from_odom
    }

    /// A pose as the controller uses it: the given (odometry) pose placed in the map frame with
    /// the installed correction, if any.
    pub fn in_map_frame(&self, pose: &Pose) -> Pose {
        match &self.map_from_odom {
            Some(correction) => crate::mapping::compose(correction, pose),
            None => *pose,
        }
    }

    /// Installs a map update between two ticks (see the module docs). A bad update changes
    /// nothing.
    pub fn install_map(&mut self, update: &MapUpdate) -> Result<MapInstalled, MapUpdateError> {
        let patch = &update.patch;
        let g = patch.geometry;
        if patch.data.len() != g.cell_count() {
            return Err(MapUpdateError::Invalid(format!(
                "the patch has {} cells for {} × {}",
                patch.data.len(),
                g.width,
                g.height
            )));
        }
        if !(g.resolution_m.is_finite() && g.resolution_m > 0.0 && g.origin.is_finite()) {
            return Err(MapUpdateError::Invalid(
                "the patch's resolution or origin is not finite".into(),
            ));
        }
        if let Some(c) = update.map_from_odom
            && !c.is_finite()
        {
            return Err(MapUpdateError::Invalid(
                "the correction map ← odom is not finite".into(),
            ));
        }
        if let Some(c) = update.map_from_odom {
            self.map_from_odom = Some(c);
        }
        let installed = match lattice_offset(&self.map.geometry, &g) {
            None => {
                self.map = Arc::new(patch.clone());
                self.rebuild_costmap();
                MapInstalled::Replaced {
                    width: g.width,
                    height: g.height,
                }
            }
            Some((ox, oy)) => {
                let m = self.map.geometry;
                let inside = ox >= 0
                    && oy >= 0
                    && ox + g.width as i64 <= m.width as i64
                    && oy + g.height as i64 <= m.height as i64;
                if inside {
                    let (ox, oy) = (ox as usize, oy as usize);
                    paste(Arc::make_mut(&mut self.map), patch, ox, oy);
                    let window = CellWindow {
                        x_min: ox,
                        y_min: oy,
                        x_max: ox + g.width,
                        y_max: oy + g.height,
                    };
                    let changed = self.costmap.update_static(&self.map, window);
                    MapInstalled::Window { window, changed }
                } else {
                    let lo = (ox.min(0), oy.min(0));
                    let hi = (
                        (ox + g.width as i64).max(m.width as i64),
                        (oy + g.height as i64).max(m.height as i64),
                    );
                    self.grow(lo, hi);
                    let (px, py) = lattice_offset(&self.map.geometry, &g).unwrap_or((0, 0));
                    paste(
                        Arc::make_mut(&mut self.map),
                        patch,
                        px as usize,
                        py as usize,
                    );
                    self.rebuild_costmap();
                    MapInstalled::Grown {
                        width: self.map.geometry.width,
                        height: self.map.geometry.height,
                    }
                }
            }
        };
        self.search_map_stale = true;
        self.map_version += 1;
        Ok(installed)
    }

    /// For a controller that builds its map: grows the map (unknown) to hold `point` with the
    /// growth margin around it, and rebuilds the costmap if it grew. Returns whether it grew.
    pub(super) fn cover_point(&mut self, point: Point2<f64>) -> bool {
        if !self.builds_map || self.map.geometry.cell_of(point).is_some() {
            return false;
        }
        let m = self.map.geometry;
        let (gx, gy) = m.grid_coords(point);
        let (cx, cy) = (gx.floor() as i64, gy.floor() as i64);
        let lo = (cx.min(0), cy.min(0));
        let hi = ((cx + 1).max(m.width as i64), (cy + 1).max(m.height as i64));
        self.grow(lo, hi);
        self.rebuild_costmap();
        self.search_map_stale = true;
        self.map_version += 1;
        true
    }

    /// Grows the map (never shrinks it) to the cells `[lo, hi)` of its own lattice plus the
    /// growth margin; new cells are unknown. The costmap is not rebuilt here.
    fn grow(&mut self, lo: (i64, i64), hi: (i64, i64)) {
        let m = self.map.geometry;
        let r = m.resolution_m;
        let margin = (self.config.mapping.growth_margin_m / r).ceil() as i64;
        let (x0, y0) = (lo.0 - margin, lo.1 - margin);
        let (x1, y1) = (hi.0 + margin, hi.1 + margin);
        let geometry = GridGeometry {
            width: (x1 - x0) as usize,
            height: (y1 - y0) as usize,
            resolution_m: r,
            origin: Pose::new(
                m.origin.x + x0 as f64 * r,
                m.origin.y + y0 as f64 * r,
                m.origin.theta,
            ),
        };
        let mut grown = OccupancyGrid::filled(geometry, OCCUPANCY_UNKNOWN);
        paste(&mut grown, &self.map, (-x0) as usize, (-y0) as usize);
        self.map = Arc::new(grown);
    }

    /// A new costmap on the current map, its version carried on from the old one.
    fn rebuild_costmap(&mut self) {
        let version = self.costmap.version();
        self.costmap = LayeredCostmap::new(
            &self.map,
            &self.config.costmap,
            &self.config.robot.footprint,
        );
        self.costmap.continue_versions_from(version);
    }
}

/// The offset in cells of `patch`'s cell (0, 0) in `map`'s grid, when both are on one lattice
/// (same resolution and yaw, the origins a whole number of cells apart).
fn lattice_offset(map: &GridGeometry, patch: &GridGeometry) -> Option<(i64, i64)> {
    let r = map.resolution_m;
    let same_resolution = (patch.resolution_m - r).abs() <= 1e-9 * r;
    if !same_resolution || patch.origin.theta != map.origin.theta || map.origin.theta != 0.0 {
        return None;
    }
    let fx = (patch.origin.x - map.origin.x) / r;
    let fy = (patch.origin.y - map.origin.y) / r;
    let (ox, oy) = (fx.round(), fy.round());
    let on_lattice = (fx - ox).abs() <= LATTICE_TOLERANCE_CELLS
        && (fy - oy).abs() <= LATTICE_TOLERANCE_CELLS
        && ox.abs() < 1e9
        && oy.abs() < 1e9;
    on_lattice.then_some((ox as i64, oy as i64))
}

/// Copies `patch` into `map` with its cell (0, 0) at `(ox, oy)`; what falls outside is left out.
fn paste(map: &mut OccupancyGrid, patch: &OccupancyGrid, ox: usize, oy: usize) {
    let (m, p) = (map.geometry, patch.geometry);
    if ox >= m.width || oy >= m.height {
        return;
    }
    let n = p.width.min(m.width - ox);
    for y in 0..p.height.min(m.height - oy) {
        let src = p.index(0, y);
        let dst = m.index(ox, oy + y);
        map.data[dst..dst + n].copy_from_slice(&patch.data[src..src + n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::costmap::{FREE, LETHAL, NO_INFORMATION};
    use crate::goals::GoalError;
    use crate::map::{OCCUPANCY_FREE, OCCUPANCY_OCCUPIED};
    use crate::mapping::unknown_grid;

    fn controller() -> Controller {
        let start = unknown_grid(0.1, Point2::new(0.0, 0.0), &[Point2::new(5.0, 5.0)], 2.0);
        Controller::building_map(Config::default(), &start)
    }

    /// A 2 m × 2 m patch at (4, 4): free, with a wall along x = 5.5.
    fn patch(origin: (f64, f64)) -> OccupancyGrid {
        let geometry = GridGeometry {
            width: 20,
            height: 20,
            resolution_m: 0.1,
            origin: Pose::new(origin.0, origin.1, 0.0),
        };
        let mut p = OccupancyGrid::filled(geometry, OCCUPANCY_FREE);
        for y in 0..20 {
            p.data[geometry.index(15, y)] = OCCUPANCY_OCCUPIED;
        }
        p
    }

    #[test]
    fn a_patch_inside_replaces_its_window_and_a_patch_outside_grows_the_map() {
        let mut c = controller();
        let g = c.map().geometry;
        assert_eq!((g.width, g.height), (40, 40), "{g:?}");
        assert_eq!(
            c.costmap().master().cost_at(Point2::new(5.0, 5.0)),
            NO_INFORMATION
        );
        let correction = Pose::new(0.1, -0.2, 0.05);
        let update = MapUpdate {
            patch: patch((4.0, 4.0)),
            map_from_odom: Some(correction),
        };
        let v = c.costmap().version();
        assert_eq!(c.map_version(), 0);
        let installed = c.install_map(&update).expect("installs");
        assert_eq!(
            c.map_version(),
            1,
            "an installed update is a new map version"
        );
        // the map's cell (0, 0) is at (3, 3): the patch is cells 10..30
        assert_eq!(
            installed,
            MapInstalled::Window {
                window: CellWindow {
                    x_min: 10,
                    y_min: 10,
                    x_max: 30,
                    y_max: 30
                },
                changed: true
            }
        );
        assert!(c.costmap().version() > v);
        assert_eq!(c.map().geometry, g, "not grown");
        assert_eq!(c.costmap().master().cost_at(Point2::new(5.55, 5.0)), LETHAL);
        assert_eq!(c.costmap().master().cost_at(Point2::new(4.2, 5.0)), FREE);
        assert_eq!(
            c.costmap().master().cost_at(Point2::new(6.5, 5.0)),
            NO_INFORMATION
        );
        assert_eq!(*c.costmap().master(), c.costmap().full_master());
        assert_eq!(c.map_from_odom(), Some(correction));
        let p = c.in_map_frame(&Pose::new(1.0, 0.0, 0.0));
        assert!((p.x - (0.1 + 0.05f64.cos())).abs() < 1e-12, "{p:?}");

        // the same patch 3 m further east reaches outside: the map grows on its lattice, by the
        // growth margin, and the costmap is rebuilt with the version carried on
        let v = c.costmap().version();
        let installed = c
            .install_map(&MapUpdate {
                patch: patch((7.0, 4.0)),
                map_from_odom: None,
            })
            .expect("installs");
        let grown = c.map().geometry;
        let margin = (c.config().mapping.growth_margin_m / 0.1).ceil() as usize;
        assert_eq!(
            installed,
            MapInstalled::Grown {
                width: 60 + 2 * margin,
                height: 40 + 2 * margin
            }
        );
        assert_eq!(
            (grown.width, grown.height),
            (60 + 2 * margin, 40 + 2 * margin)
        );
        assert!((grown.origin.y - (3.0 - 0.1 * margin as f64)).abs() < 1e-9);
        assert!(c.costmap().version() > v);
        assert_eq!(c.costmap().master().geometry, grown);
        // both patches are there, the correction kept
        assert_eq!(c.costmap().master().cost_at(Point2::new(5.55, 5.0)), LETHAL);
        assert_eq!(c.costmap().master().cost_at(Point2::new(8.55, 5.0)), LETHAL);
        assert_eq!(c.map_from_odom(), Some(correction));

        // a patch of the wrong size changes nothing
        let mut bad = patch((4.0, 4.0));
        bad.data.pop();
        let before = c.map().clone();
        assert!(
            c.install_map(&MapUpdate {
                patch: bad,
                map_from_odom: None
            })
            .is_err()
        );
        assert_eq!(*c.map(), before);
        assert_eq!(c.map_version(), 2, "a refused update is no new version");
    }

    #[test]
    fn goals_in_unknown_space_and_outside_the_built_map_are_accepted_but_not_in_a_known_wall() {
        let mut c = controller();
        c.install_map(&MapUpdate {
            patch: patch((4.0, 4.0)),
            map_from_odom: None,
        })
        .expect("installs");
        // unknown space inside the map
        assert_eq!(c.add_goal("unknown", Pose::new(6.5, 6.5, 0.0)), Ok(()));
        // far outside: the map grows to hold it
        assert!(c.map().geometry.cell_of(Point2::new(20.0, 5.0)).is_none());
        assert_eq!(c.add_goal("far", Pose::new(20.0, 5.0, 0.0)), Ok(()));
        assert!(c.map().geometry.cell_of(Point2::new(20.0, 5.0)).is_some());
        assert_eq!(
            c.costmap().master().cost_at(Point2::new(20.0, 5.0)),
            NO_INFORMATION
        );
        // inside the wall the laser saw: refused, nothing changed
        let map = c.map().clone();
        let refused = c.add_goal("wall", Pose::new(5.55, 5.0, 0.0));
        assert!(
            matches!(refused, Err(GoalError::InObstacle { .. })),
            "{refused:?}"
        );
        assert_eq!(c.goals().goals().len(), 2);
        assert_eq!(*c.map(), map);
        // a controller on a known map still refuses goals outside it
        let mut known = Controller::new(Config::default(), &patch((4.0, 4.0)));
        let outside = known.add_goal("far", Pose::new(20.0, 5.0, 0.0));
        assert!(
            matches!(outside, Err(GoalError::OutsideMap { .. })),
            "{outside:?}"
        );
    }
}
