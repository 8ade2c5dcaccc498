//! The goal set on disk (`wheelchair agent --goals-file FILE`), so that a clinician's goals
//! survive a restart of the agent (a crash, a reboot of the chair's computer).
//!
//! Written atomically: the whole set to `FILE.tmp`, `fsync`, rename over `FILE`, `fsync` of the
//! folder; a crash at any moment leaves either the old set or the new one. Written off the tick,
//! on the `goals-store` thread, and a `ctl/goals` request is answered only once its change is
//! on disk. Read at start: the set replaces the configured goals, with a `goals_restored` event;
//! a file that cannot be used is reported (`goals_file_unusable`), renamed aside to
//! `FILE.corrupt-<unix time>` for a person to look at, and the agent starts with the configured
//! goals.

use std::path::{Path, PathBuf};
use std::sync::mpsc;

use anyhow::{Context, Result, anyhow};
use serde::{Deserialize, Serialize};
use wheelchair_core::controller::Controller;
use wheelchair_core::geometry::Pose;
use wheelchair_core::goals::Goal;
use wheelchair_schemas::EventKind;
use wheelchair_schemas::bus::ControlReply;

/// The file's format version.
const VERSION: u32 = 1;
/// The largest file read, bytes (32 goals take about 3 kB).
const MAX_FILE: u64 = 1 << 20;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StoredGoal {
    id: String,
    /// x, y (m), θ (rad)
    pose: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GoalsFile {
    version: u32,
    chair: String,
    goals: Vec<StoredGoal>,
}

/// What reading the file at start found.
#[derive(Debug, Clone, PartialEq)]
pub enum Restored {
    /// no file: the configured goals stand
    Absent,
    /// the stored goals replaced the configured ones; `refused` lists those the map no longer
    /// allows (id and why)
    Goals {
        restored: usize,
        refused: Vec<String>,
    },
    /// the file could not be used: kept aside, the configured goals stand
    Unusable { error: String, kept_as: PathBuf },
}

impl Restored {
    /// The event saying what happened, `None` without a file.
    pub fn event(&self, file: &Path) -> Option<EventKind> {
        let file = file.display().to_string();
        match self {
            Restored::Absent => None,
            Restored::Goals { restored, refused } => Some(EventKind::GoalsRestored {
                file,
                goals: *restored,
                refused: refused.clone(),
            }),
            Restored::Unusable { error, kept_as } => Some(EventKind::GoalsFileUnusable {
                file,
                error: error.clone(),
                kept_as: kept_as.display().to_string(),
            }),
        }
    }
}

fn parse(bytes: &[u8], chair: &str) -> Result<Vec<StoredGoal>, String> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let file: GoalsFile = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        wheelchair_core::refusal::shorten(&format!("`{}`: {}", e.path(), e.inner()))
    })?;
    de.end()
        .map_err(|e| wheelchair_core::refusal::shorten(&e.to_string()))?;
    if file.version != VERSION {
        return Err(format!(
            "`version`: {} is not {VERSION}",
            file.version.min(1_000_000)
        ));
    }
    if file.chair != chair {
        return Err(format!(
            "`chair`: the file is {}'s, this is {chair}",
            wheelchair_core::refusal::quote(&file.chair)
        ));
    }
    Ok(file.goals)
}

/// Reads `file` and, when it holds a goal set for `chair`, makes it the controller's.
pub fn restore(file: &Path, chair: &str, controller: &mut Controller) -> Restored {
    let bytes = match read_bounded(file) {
        Ok(Some(b)) => b,
        Ok(None) => return Restored::Absent,
        Err(error) => return set_aside(file, error),
    };
    let stored = match parse(&bytes, chair) {
        Ok(s) => s,
        Err(error) => return set_aside(file, error),
    };
    let configured: Vec<String> = controller
        .goals()
        .goals()
        .iter()
        .map(|g| g.id.clone())
        .collect();
    for id in configured {
        let _ = controller.remove_goal(&id);
    }
    let mut refused = Vec::new();
    let mut restored = 0;
    for g in stored {
        let pose = Pose::new(g.pose[0], g.pose[1], g.pose[2]);
        match controller.add_goal(&g.id, pose) {
            Ok(()) => restored += 1,
            Err(e) => refused.push(wheelchair_core::refusal::shorten(&e.to_string())),
        }
    }
    Restored::Goals { restored, refused }
}

fn read_bounded(file: &Path) -> Result<Option<Vec<u8>>, String> {
    use std::io::Read;
    let f = match std::fs::File::open(file) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("cannot read: {e}")),
    };
    let mut bytes = Vec::new();
    f.take(MAX_FILE + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read: {e}"))?;
    if bytes.len() as u64 > MAX_FILE {
        return Err(format!("larger than {MAX_FILE} bytes"));
    }
    Ok(Some(bytes))
}

fn set_aside(file: &Path, error: String) -> Restored {
    let mut name = file.as_os_str().to_owned();
    name.push(format!(".corrupt-{}", wheelchair_link::tls::now_unix()));
    let kept_as = PathBuf::from(name);
    match std::fs::rename(file, &kept_as) {
        Ok(()) => Restored::Unusable { error, kept_as },
        Err(e) => Restored::Unusable {
            error: format!("{error}; and it cannot be renamed aside: {e}"),
            kept_as: file.to_path_buf(),
        },
    }
}

/// Writes the goal set of `chair` to `file` atomically (temporary file, fsync, rename, fsync of
/// the folder).
pub fn save(file: &Path, chair: &str, goals: &[Goal]) -> Result<()> {
    use std::io::Write;
    let content = GoalsFile {
        version: VERSION,
        chair: chair.to_string(),
        goals: goals
            .iter()
            .map(|g| StoredGoal {
                id: g.id.clone(),
                pose: [g.pose.x, g.pose.y, g.pose.theta],
            })
            .collect(),
    };
    let mut bytes = serde_json::to_vec_pretty(&content)?;
    bytes.push(b'\n');
    let mut tmp = file.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let mut f =
        std::fs::File::create(&tmp).with_context(|| format!("{}: cannot create", tmp.display()))?;
    f.write_all(&bytes)
        .and_then(|()| f.sync_all())
        .with_context(|| format!("{}: cannot write", tmp.display()))?;
    drop(f);
    std::fs::rename(&tmp, file)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), file.display()))?;
    let dir = file
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if let Ok(d) = std::fs::File::open(dir) {
        d.sync_all()
            .with_context(|| format!("{}: cannot sync the folder", dir.display()))?;
    }
    Ok(())
}

/// One save: the set to write and the replies that wait for it.
#[derive(Debug)]
pub struct SaveJob {
    pub goals: Vec<Goal>,
    pub replies: Vec<(tokio::sync::oneshot::Sender<ControlReply>, ControlReply)>,
}

/// The `goals-store` thread: saves the newest set it is given, then sends the replies that
/// waited for it. A failed save is reported on stderr and the requests are still answered
/// (the change is made in memory; it will be lost at a restart).
#[derive(Debug)]
pub struct GoalsStore {
    tx: mpsc::Sender<SaveJob>,
}

impl GoalsStore {
    pub fn spawn(file: PathBuf, chair: String) -> Result<Self> {
        let (tx, rx) = mpsc::channel::<SaveJob>();
        std::thread::Builder::new()
            .name("goals-store".into())
            .spawn(move || {
                while let Ok(first) = rx.recv() {
                    // the newest set wins; every waiting reply goes after it is written
                    let mut jobs = vec![first];
                    jobs.extend(rx.try_iter());
                    let goals = jobs.last().map(|j| j.goals.as_slice()).unwrap_or_default();
                    if let Err(e) = save(&file, &chair, goals) {
                        eprintln!("error: the goals are not saved: {e:#}");
                    }
                    for job in jobs {
                        for (to, reply) in job.replies {
                            let _ = to.send(reply);
                        }
                    }
                }
            })
            .map_err(|e| anyhow!("cannot start the goals-store thread: {e}"))?;
        Ok(Self { tx })
    }

    /// Queues a save; never blocks. Returns the job if the thread is gone.
    pub fn send(&self, job: SaveJob) -> Result<(), SaveJob> {
        self.tx.send(job).map_err(|e| e.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wheelchair_core::config::{Config, RawConfig};
    use wheelchair_core::map::{GridGeometry, OCCUPANCY_FREE, OccupancyGrid};

    fn controller() -> Controller {
        let config = Config::from_raw(&RawConfig::default()).expect("defaults");
        let geometry = GridGeometry {
            width: 100,
            height: 100,
            resolution_m: 0.05,
            origin: Pose::new(0.0, 0.0, 0.0),
        };
        let grid = OccupancyGrid::filled(geometry, OCCUPANCY_FREE);
        let mut c = Controller::new(config, &grid);
        c.add_goal("configured", Pose::new(1.0, 1.0, 0.0))
            .expect("goal");
        c
    }

    fn ids(c: &Controller) -> Vec<String> {
        c.goals().goals().iter().map(|g| g.id.clone()).collect()
    }

    #[test]
    fn a_saved_set_replaces_the_configured_goals() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("goals.json");
        let mut c = controller();
        assert_eq!(restore(&file, "chair-1", &mut c), Restored::Absent);
        assert_eq!(ids(&c), ["configured"]);
        let goals = vec![
            Goal {
                id: "window".into(),
                pose: Pose::new(4.0, 2.0, 1.5),
            },
            Goal {
                id: "outside".into(),
                pose: Pose::new(40.0, 2.0, 0.0),
            },
        ];
        save(&file, "chair-1", &goals).expect("save");
        assert!(!dir.path().join("goals.json.tmp").exists());
        let r = restore(&file, "chair-1", &mut c);
        let Restored::Goals { restored, refused } = &r else {
            panic!("{r:?}")
        };
        assert_eq!(*restored, 1);
        assert_eq!(refused.len(), 1, "{refused:?}");
        assert!(refused[0].contains("outside the map"), "{refused:?}");
        assert_eq!(ids(&c), ["window"]);
        assert_eq!(c.goals().goals()[0].pose, Pose::new(4.0, 2.0, 1.5));
        assert!(r.event(&file).is_some());
    }

    #[test]
    fn an_unusable_file_is_kept_aside_and_the_configured_goals_stand() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("goals.json");
        for (content, expected) in [
            (
                &b"{\"version\": 1, \"chair\": \"chair-1\", \"goals\": [{\"id\": "[..],
                "goals",
            ),
            (
                &b"{\"version\": 1, \"chair\": \"chair-2\", \"goals\": []}"[..],
                "chair-2",
            ),
            (
                &b"{\"version\": 7, \"chair\": \"chair-1\", \"goals\": []}"[..],
                "version",
            ),
            (&b"\xff\xfe garbage"[..], "expected value"),
        ] {
            std::fs::write(&file, content).expect("write");
            let mut c = controller();
            let r = restore(&file, "chair-1", &mut c);
            let Restored::Unusable { error, kept_as } = &r else {
                panic!("{r:?}")
            };
            assert!(error.contains(expected), "{error}");
            assert!(!file.exists(), "the file is still in the way");
            assert_eq!(std::fs::read(kept_as).expect("kept"), content);
            assert_eq!(ids(&c), ["configured"]);
            std::fs::remove_file(kept_as).expect("clean");
        }
    }
}
