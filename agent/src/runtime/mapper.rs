//! The mapping thread of `wheelchair agent --build-map` (external inputs, no map): the core's
//! [`MapFeed`] runs beside the control loop on a thread named `mapper`, as the planner does
//! ([`super::planner`]), never on it.
//!
//! After a tick with a new scan the loop offers it with [`MapperThread::offer`]: the scan is
//! handed over with `try_send` on a rendezvous channel (a bounded channel of capacity 0: it
//! takes the scan only when the mapper waits for one), and otherwise kept as the one waiting,
//! replaced by any newer scan (newest wins; the replaced ones are counted as skipped). Between
//! two ticks, [`MapperThread::poll`] installs every finished [`MapUpdate`] with
//! `Controller::install_map` (`try_recv`) and hands over the waiting scan. Neither call ever
//! waits: the tick never waits for the mapper.

use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::time::{Duration, Instant};

use nalgebra::Point2;
use wheelchair_core::controller::Controller;
use wheelchair_core::mapping::{MapFeed, MapUpdate, MappingConfig};
use wheelchair_core::sensing::scan::LaserScan;
use wheelchair_schemas::bus::MapperHealthMsg;

use super::health::Window;

/// Finished updates that may wait for the loop (the mapper blocks on a full queue, the loop
/// never does; one update per scan, and the loop drains them every tick).
const UPDATE_QUEUE: usize = 16;

/// One scan's work: the update and what it cost.
#[derive(Debug)]
struct Mapped {
    update: MapUpdate,
    cost: Duration,
}

/// The `mapper` thread and its two channels.
#[derive(Debug)]
pub struct MapperThread {
    scans: SyncSender<LaserScan>,
    updates: Receiver<Mapped>,
    /// the newest scan the mapper has not taken yet
    waiting: Option<LaserScan>,
    /// scans inserted (their update installed), since start
    pub inserted: u64,
    /// scans replaced by a newer one before the mapper took them, since start
    pub skipped: u64,
    /// updates the controller refused (a bug of the mapper's: the controller keeps its map)
    pub refused: u64,
    /// the mapper's time per scan, over the last scans
    costs: Window,
}

impl MapperThread {
    /// Starts the thread with an empty map on the lattice anchored at `anchor` (that of the
    /// controller's starting grid); it ends when this handle is dropped.
    pub fn spawn(
        config: MappingConfig,
        anchor: Point2<f64>,
        window: usize,
    ) -> std::io::Result<Self> {
        let (scans, scan_rx) = sync_channel::<LaserScan>(0);
        let (update_tx, updates) = sync_channel::<Mapped>(UPDATE_QUEUE);
        std::thread::Builder::new()
            .name("mapper".into())
            .spawn(move || {
                let mut feed = MapFeed::new(config, anchor);
                while let Ok(scan) = scan_rx.recv() {
                    let started = Instant::now();
                    let Some((update, _)) = feed.scan(&scan) else {
                        continue;
                    };
                    let cost = started.elapsed();
                    if update_tx.send(Mapped { update, cost }).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Self {
            scans,
            updates,
            waiting: None,
            inserted: 0,
            skipped: 0,
            refused: 0,
            costs: Window::new(window),
        })
    }

    /// After a tick with a new scan: hands it to the mapper if it is waiting for one, else
    /// keeps it in place of the scan that was waiting (which is skipped). Never blocks.
    pub fn offer(&mut self, scan: LaserScan) {
        if self.waiting.replace(scan).is_some() {
            self.skipped += 1;
        }
        self.hand_over();
    }

    fn hand_over(&mut self) {
        if let Some(scan) = self.waiting.take() {
            match self.scans.try_send(scan) {
                Ok(()) => {}
                Err(TrySendError::Full(scan)) => self.waiting = Some(scan),
                // the thread ended: the chair goes on with the map it has
                Err(TrySendError::Disconnected(_)) => {}
            }
        }
    }

    /// Between two ticks: installs every finished update into `controller`, then hands over
    /// the waiting scan. Returns how many updates were installed. Never blocks.
    pub fn poll(&mut self, controller: &mut Controller) -> usize {
        let mut installed = 0;
        // empty or disconnected: nothing more now
        while let Ok(mapped) = self.updates.try_recv() {
            self.costs.push(mapped.cost);
            match controller.install_map(&mapped.update) {
                Ok(_) => {
                    self.inserted += 1;
                    installed += 1;
                }
                Err(_) => self.refused += 1,
            }
        }
        self.hand_over();
        installed
    }

    /// What `health` says of the mapper.
    pub fn health(&self) -> MapperHealthMsg {
        MapperHealthMsg {
            scans: self.inserted,
            skipped_scans: self.skipped,
            scan_time: self.costs.timing(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wheelchair_core::config::Config;
    use wheelchair_core::geometry::Pose;
    use wheelchair_core::mapping::unknown_grid;

    /// A scan at `(2, 2)` looking east with every beam hitting a wall 2 m away.
    fn scan(stamp_s: f64) -> LaserScan {
        let n = 181;
        LaserScan {
            stamp_s,
            sensor_pose: Pose::new(2.0, 2.0, 0.0),
            angle_min_rad: -std::f64::consts::FRAC_PI_4,
            angle_increment_rad: std::f64::consts::FRAC_PI_2 / (n - 1) as f64,
            range_max_m: 8.0,
            ranges: (0..n)
                .map(|i| {
                    let a = -std::f64::consts::FRAC_PI_4
                        + i as f64 * std::f64::consts::FRAC_PI_2 / (n - 1) as f64;
                    2.0 / a.cos()
                })
                .collect(),
        }
    }

    #[test]
    fn scans_offered_while_the_mapper_is_busy_keep_the_newest_and_the_updates_install() {
        let config = Config::default();
        let anchor = Point2::new(0.0, 0.0);
        let start = unknown_grid(
            config.mapping.resolution_m,
            anchor,
            &[anchor],
            config.mapping.growth_margin_m,
        );
        let mut controller = Controller::building_map(config.clone(), &start);
        let mut mapper = MapperThread::spawn(config.mapping, anchor, 100).expect("spawns");
        // three scans offered at once: at most one reaches the thread at once, the others wait
        // and the newest of them wins
        for k in 0..3 {
            mapper.offer(scan(f64::from(k) * 0.1));
        }
        let deadline = Instant::now() + Duration::from_secs(20);
        while mapper.inserted + mapper.skipped < 3 && Instant::now() < deadline {
            mapper.poll(&mut controller);
            std::thread::yield_now();
        }
        assert_eq!(mapper.inserted + mapper.skipped, 3, "{mapper:?}");
        assert!(mapper.inserted >= 1);
        assert!(controller.map_version() >= 1);
        // the wall at x = 4 is in the controller's map
        let wall = controller.map().value_at(Point2::new(4.02, 2.0));
        assert!(wall.is_some_and(|v| v >= 65), "{wall:?}");
        let h = mapper.health();
        assert_eq!(h.scans, mapper.inserted);
        assert!(h.scan_time.max_ms > 0.0, "{h:?}");
    }
}
