//! The run directory: what `fleet run` leaves for people and scripts. The
//! file names, the CSV columns and row types, and the `report.json` and
//! `pids.json` structures are defined here and nowhere else; every writer
//! (world, monitor, launcher) and every reader (summary, plot, bench,
//! suite, tests) goes through this module.
//!
//! Files a user reads are whole after any crash: the CSV files end on a
//! row boundary after every tick ([`TableWriter`]), and the JSON files are
//! written to a temporary file and renamed over the old one, so a reader
//! sees the old file or the new one, never half of one.

mod error;
mod report;
mod table;

pub use error::RunDirError;
pub use report::*;
pub use table::{
    header, parse_table, read_table, read_whole_rows, Cells, Column, HostLatencyRow, LatencyRow,
    RobotLatencyRow, Row, TableWriter, TrajectoryRow,
};

use crate::scenario::Scenario;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

// The files' names; [`FILES`] says what each holds and who writes it.
pub const REPORT: &str = "report.json";
pub const TRAJECTORY: &str = "trajectory.csv";
pub const LATENCY: &str = "latency.csv";
pub const LATENCY_BY_HOST: &str = "latency-by-host.csv";
pub const LATENCY_BY_ROBOT: &str = "latency-by-robot.csv";
pub const PIDS: &str = "pids.json";
pub const SCENARIO: &str = "scenario.toml";
pub const MEMORY: &str = "memory.json";
pub const REPLAY_PAGE: &str = "replay.html";
pub const RECORDING: &str = "run.mcap";
pub const RECORDING_PART: &str = "run.mcap.part";
pub const TRAJECTORIES_FIGURE: &str = "trajectories.svg";
pub const OBJECTIVE_FIGURE: &str = "objective.svg";
pub const DISTANCE_FIGURE: &str = "distance.svg";
pub const LATENCY_FIGURE: &str = "latency.svg";

/// A file of the run directory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunFile {
    pub name: &'static str,
    /// The process that writes it.
    pub writer: &'static str,
    /// What it holds.
    pub holds: &'static str,
}

/// Every file a run directory may hold.
pub const FILES: &[RunFile] = &[
    RunFile {
        name: REPORT,
        writer: "monitor",
        holds: "the monitor's account of the run ([`Report`]): outcome, arrivals, \
                collisions, clearances, plans missing, latency, outages; brought up \
                to date every second while the run goes on",
    },
    RunFile {
        name: TRAJECTORY,
        writer: "world",
        holds: "one row per robot per tick ([`TrajectoryRow`]): position, heading, \
                the plan's objective terms, status",
    },
    RunFile {
        name: LATENCY,
        writer: "monitor",
        holds: "one row per tick ([`LatencyRow`]): the round trip and the slowest \
                planner's hops",
    },
    RunFile {
        name: LATENCY_BY_ROBOT,
        writer: "monitor",
        holds: "one row per plan accepted ([`RobotLatencyRow`]): each robot's hops",
    },
    RunFile {
        name: LATENCY_BY_HOST,
        writer: "monitor",
        holds: "with planners on joined hosts (`--remote`): one row per host per \
                tick ([`HostLatencyRow`])",
    },
    RunFile {
        name: PIDS,
        writer: "launcher",
        holds: "the fleet's process ids ([`Pids`]), rewritten when a planner is \
                restarted",
    },
    RunFile {
        name: SCENARIO,
        writer: "launcher",
        holds: "the scenario as the world ran it, `--seed` and `--max-ticks` applied",
    },
    RunFile {
        name: MEMORY,
        writer: "world",
        holds: "with `--sample-memory-at TICK`: every process's memory at that tick \
                ([`MemorySample`])",
    },
    RunFile {
        name: RECORDING,
        writer: "monitor",
        holds: "with `--record`: every world state, plan and finding, as MCAP \
                (written as run.mcap.part and renamed when whole)",
    },
    RunFile {
        name: REPLAY_PAGE,
        writer: "launcher",
        holds: "the run to play in a browser, one self-contained file (`fleet replay`)",
    },
    RunFile {
        name: TRAJECTORIES_FIGURE,
        writer: "launcher",
        holds: "the paths, bodies and obstacles (`fleet plot`)",
    },
    RunFile {
        name: OBJECTIVE_FIGURE,
        writer: "launcher",
        holds: "each robot's objective g per tick",
    },
    RunFile {
        name: DISTANCE_FIGURE,
        writer: "launcher",
        holds: "the closest pair of robots per tick, against `robot_safety` and contact",
    },
    RunFile {
        name: LATENCY_FIGURE,
        writer: "launcher",
        holds: "the round trip's distribution (CDF)",
    },
];

/// `pids.json`: the processes of a running fleet.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct Pids {
    /// The world's pid.
    pub world: u32,
    /// The monitor's pid.
    pub monitor: u32,
    /// Robot id → pid of its current planner (keys are strings in JSON);
    /// robots planned on joined hosts are not here.
    pub planners: BTreeMap<u32, u32>,
    /// The network endpoint for joined hosts, with `--remote`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<u32>,
    /// The Foxglove view, with `fleet run --foxglove`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub foxglove: Option<u32>,
}

impl Pids {
    /// Every pid: world, monitor, the link, the Foxglove view, then the
    /// planners in robot order.
    pub fn all(&self) -> Vec<u32> {
        [self.world, self.monitor]
            .into_iter()
            .chain(self.link)
            .chain(self.foxglove)
            .chain(self.planners.values().copied())
            .collect()
    }
}

/// `memory.json`: the memory of every live process of the fleet, taken by
/// the world just before it published `tick`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct MemorySample {
    /// The tick before which the sample was taken.
    pub tick: u64,
    /// Every live process of the fleet.
    pub processes: Vec<ProcessMemory>,
}

/// One process's memory.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct ProcessMemory {
    /// Its iceoryx2 node name: `world`, `monitor`, `launcher`, `planner-<id>`.
    pub node: String,
    /// Its process id.
    pub pid: u32,
    /// Resident set, KiB.
    pub rss_kib: u64,
    /// Proportional set (each shared page divided among the processes that
    /// share it), KiB: what the process adds to the machine's memory.
    pub pss_kib: u64,
}

impl MemorySample {
    /// The processes whose node name starts with `prefix`.
    pub fn of<'a>(&'a self, prefix: &'a str) -> impl Iterator<Item = &'a ProcessMemory> + 'a {
        self.processes
            .iter()
            .filter(move |p| p.node.starts_with(prefix))
    }
}

/// Says on stderr that a crash tore the last row of `path` (at `line`), if
/// it did: the readers of a run leave that row out and go on.
pub fn warn_torn(path: &Path, line: Option<usize>) {
    if let Some(line) = line {
        eprintln!(
            "warning: {}:{line}: the last row is cut short (a crash); left out",
            path.display()
        );
    }
}

/// Writes `bytes` to `path` so that a reader never sees a partial file: to
/// a temporary file beside it, then renamed over it.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), RunDirError> {
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    let temp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let error = |source| RunDirError::Write {
        path: path.to_path_buf(),
        source,
    };
    if let Err(e) = std::fs::write(&temp, bytes) {
        let _ = std::fs::remove_file(&temp);
        return Err(error(e));
    }
    std::fs::rename(&temp, path).map_err(|e| {
        let _ = std::fs::remove_file(&temp);
        error(e)
    })
}

fn read_json<T: serde::de::DeserializeOwned>(
    path: &Path,
    what: &'static str,
) -> Result<T, RunDirError> {
    let text = std::fs::read_to_string(path).map_err(|source| RunDirError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|source| RunDirError::Json {
        path: path.to_path_buf(),
        what,
        source,
    })
}

/// Writes `value` as the run directory's JSON files are written (pretty,
/// whole: [`write_atomically`]), to any path.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), RunDirError> {
    let text = serde_json::to_string_pretty(value).expect("run-directory types serialise") + "\n";
    write_atomically(path, text.as_bytes())
}

/// A run directory, and the one way to read and write its files.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunDir(PathBuf);

impl RunDir {
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self(path.into())
    }

    pub fn path(&self) -> &Path {
        &self.0
    }

    /// The path of one of its files ([`REPORT`], [`TRAJECTORY`], ...).
    pub fn file(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// Removes the files a run writes (not the scenario), so that a
    /// directory used again holds nothing of an earlier run.
    pub fn clear(&self) -> Result<(), RunDirError> {
        let names = FILES.iter().map(|f| f.name).chain([RECORDING_PART]);
        for name in names.filter(|&n| n != SCENARIO) {
            let path = self.file(name);
            match std::fs::remove_file(&path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(RunDirError::Write { path, source: e })
                }
                _ => {}
            }
        }
        Ok(())
    }

    pub fn report(&self) -> Result<Report, RunDirError> {
        read_json(&self.file(REPORT), "report")
    }

    pub fn write_report(&self, report: &Report) -> Result<(), RunDirError> {
        write_json(&self.file(REPORT), report)
    }

    pub fn pids(&self) -> Result<Pids, RunDirError> {
        read_json(&self.file(PIDS), "pid table")
    }

    pub fn write_pids(&self, pids: &Pids) -> Result<(), RunDirError> {
        write_json(&self.file(PIDS), pids)
    }

    pub fn memory(&self) -> Result<MemorySample, RunDirError> {
        read_json(&self.file(MEMORY), "memory sample")
    }

    pub fn write_memory(&self, sample: &MemorySample) -> Result<(), RunDirError> {
        write_json(&self.file(MEMORY), sample)
    }

    pub fn trajectory(&self) -> Result<Vec<TrajectoryRow>, RunDirError> {
        read_table(&self.file(TRAJECTORY))
    }

    /// The scenario as the world ran it ([`SCENARIO`]).
    pub fn scenario(&self) -> Result<Scenario, RunDirError> {
        let path = self.file(SCENARIO);
        let text = std::fs::read_to_string(&path).map_err(|source| RunDirError::Read {
            path: path.clone(),
            source,
        })?;
        Ok(Scenario::parse(&text, &path.display().to_string())?)
    }

    /// trajectory.csv's whole rows, as a reader of a finished or crashed
    /// run takes them: a torn last row is left out (its line is returned,
    /// for [`warn_torn`]), and a row naming a robot beyond the scenario's
    /// `robots` is refused.
    pub fn whole_trajectory(
        &self,
        robots: usize,
    ) -> Result<(Vec<TrajectoryRow>, Option<usize>), RunDirError> {
        let path = self.file(TRAJECTORY);
        let (rows, torn) = read_whole_rows::<TrajectoryRow>(&path)?;
        if let Some(r) = rows.iter().find(|r| r.robot as usize >= robots) {
            return Err(RunDirError::UnknownRobot {
                path,
                robot: r.robot,
                robots,
            });
        }
        Ok((rows, torn))
    }

    pub fn latency(&self) -> Result<Vec<LatencyRow>, RunDirError> {
        read_table(&self.file(LATENCY))
    }

    pub fn create_trajectory(&self) -> Result<TableWriter<TrajectoryRow>, RunDirError> {
        TableWriter::create(&self.file(TRAJECTORY))
    }

    pub fn create_latency(&self) -> Result<TableWriter<LatencyRow>, RunDirError> {
        TableWriter::create(&self.file(LATENCY))
    }

    pub fn latency_by_host(&self) -> Result<Vec<HostLatencyRow>, RunDirError> {
        read_table(&self.file(LATENCY_BY_HOST))
    }

    pub fn latency_by_robot(&self) -> Result<Vec<RobotLatencyRow>, RunDirError> {
        read_table(&self.file(LATENCY_BY_ROBOT))
    }

    pub fn create_latency_by_robot(&self) -> Result<TableWriter<RobotLatencyRow>, RunDirError> {
        TableWriter::create(&self.file(LATENCY_BY_ROBOT))
    }

    pub fn create_latency_by_host(&self) -> Result<TableWriter<HostLatencyRow>, RunDirError> {
        TableWriter::create(&self.file(LATENCY_BY_HOST))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn sample_report() -> Report {
        let p = |x: f64| Percentiles {
            p50: x,
            p90: 2.0 * x,
            p99: 3.0 * x,
            p999: 4.0 * x,
            max: 5.0 * x,
        };
        Report {
            scenario: "paper-4".into(),
            fleet: "demo".into(),
            outcome: Outcome::WorldLost,
            robots: 2,
            ticks: 30,
            all_arrived: false,
            arrived: 1,
            collisions: 1,
            robot_collisions: 1,
            obstacle_collisions: 0,
            safety_intrusions: 2,
            min_robot_distance: Some(0.19),
            min_robot_clearance: Some(-0.01),
            min_obstacle_clearance: None,
            makespan_ticks: None,
            per_robot: vec![
                RobotReport::new(0, Some(12), 1.5, 1.4),
                RobotReport {
                    plans_missing: 5,
                    plans_late: 1,
                    plans_rejected: 1,
                    stopped_ticks: 5,
                    round_trip_mean_us: 300_000.0,
                    round_trip_max_us: 301_000.5,
                    ..RobotReport::new(1, None, 0.3, 2.0)
                },
            ],
            plans_missing: 3,
            plans_rejected: 1,
            plans_late: 1,
            stalls: 1,
            ticks_unobserved: 0,
            ticks_per_s: 812.5,
            tick0_publish_ns: Some(123_456_789),
            latency_us: Latency {
                down: p(1.0),
                compute: p(2.0),
                up: p(3.0),
                round_trip: p(4.0),
            },
            latency_by_host: vec![HostLatency {
                host: "b".into(),
                robots: vec![1],
                latency_us: Latency::default(),
            }],
            planner_outages: vec![Outage {
                robot: 1,
                host: "b".into(),
                killed_tick: 5,
                detected_tick: 5,
                restarted_tick: None,
            }],
            planner_stops: vec![PlannerStop {
                robot: 1,
                stopped_tick: 10,
                continued_tick: Some(15),
                answered_tick: None,
            }],
            collision_events: vec![ContactEvent {
                tick: 9,
                kind: ContactKind::RobotRobot,
                a: 0,
                b: 1,
                distance: 0.19,
            }],
        }
    }

    /// A report goes to disk and comes back unchanged, with exactly the
    /// documented keys, in order, and the wire names of its enums.
    #[test]
    fn a_report_round_trips_with_every_documented_key() {
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::new(dir.path());
        let report = sample_report();
        run.write_report(&report).unwrap();
        assert_eq!(run.report().unwrap(), report);
        let text = std::fs::read_to_string(run.file(REPORT)).unwrap();
        let value: serde_json::Value = serde_json::from_str(&text).unwrap();
        let keys: Vec<&str> = value
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        let mut documented = REPORT_KEYS.to_vec();
        documented.sort();
        assert_eq!(keys, documented, "serde_json sorts keys");
        assert_eq!(value["outcome"], "world-lost");
        assert_eq!(value["collision_events"][0]["kind"], "robot-robot");
        for hop in ["down", "compute", "up", "round_trip"] {
            for q in ["p50", "p90", "p99", "p999", "max"] {
                assert!(value["latency_us"][hop][q].is_f64(), "{hop}.{q}");
            }
        }
        for key in ["host", "robots", "latency_us"] {
            assert!(value["latency_by_host"][0].get(key).is_some(), "{key}");
        }
        for key in [
            "robot",
            "host",
            "killed_tick",
            "detected_tick",
            "restarted_tick",
        ] {
            assert!(value["planner_outages"][0].get(key).is_some(), "{key}");
        }
        for key in ["id", "arrived_tick", "path_length", "straight_line"] {
            assert!(value["per_robot"][0].get(key).is_some(), "{key}");
        }
        for o in [
            Outcome::Running,
            Outcome::Finished,
            Outcome::Aborted,
            Outcome::WorldLost,
            Outcome::MonitorLost,
        ] {
            assert_eq!(serde_json::to_value(o).unwrap(), o.name());
        }
    }

    /// A report written before `ticks_per_s` and `tick0_publish_ns` were
    /// added still reads.
    #[test]
    fn an_older_report_still_reads() {
        let mut value = serde_json::to_value(sample_report()).unwrap();
        let object = value.as_object_mut().unwrap();
        object.remove("ticks_per_s");
        object.remove("tick0_publish_ns");
        let old: Report = serde_json::from_value(value).unwrap();
        assert_eq!((old.ticks_per_s, old.tick0_publish_ns), (0.0, None));
    }

    /// A missing key is an error that names it and the file.
    #[test]
    fn a_report_without_a_key_is_refused_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::new(dir.path());
        std::fs::write(run.file(REPORT), r#"{"scenario": "s"}"#).unwrap();
        let e = run.report().unwrap_err();
        let text = format!("{:#}", anyhow::Error::from(e));
        assert!(
            text.contains("report.json") && text.contains("fleet"),
            "{text}"
        );
    }

    #[test]
    fn pids_keep_their_json_shape() {
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::new(dir.path());
        let pids = Pids {
            world: 10,
            monitor: 11,
            planners: [(0, 12), (1, 13), (10, 14)].into_iter().collect(),
            link: None,
            foxglove: None,
        };
        run.write_pids(&pids).unwrap();
        let value: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run.file(PIDS)).unwrap()).unwrap();
        assert_eq!(value["planners"]["10"], 14);
        assert!(value.get("link").is_none(), "only with --remote");
        assert!(value.get("foxglove").is_none(), "only with --foxglove");
        assert_eq!(value["world"], 10);
        assert_eq!(run.pids().unwrap(), pids);
        assert_eq!(pids.all(), vec![10, 11, 12, 13, 14]);
        let remote = Pids {
            link: Some(15),
            ..pids.clone()
        };
        run.write_pids(&remote).unwrap();
        assert_eq!(run.pids().unwrap(), remote);
        assert_eq!(remote.all(), vec![10, 11, 15, 12, 13, 14]);
        let viewed = Pids {
            foxglove: Some(16),
            ..remote
        };
        run.write_pids(&viewed).unwrap();
        assert_eq!(run.pids().unwrap(), viewed);
        assert_eq!(viewed.all(), vec![10, 11, 15, 16, 12, 13, 14]);
    }

    /// The temporary file is gone after the rename; an old file is
    /// replaced whole.
    #[test]
    fn atomic_writes_leave_only_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.json");
        write_atomically(&path, b"old").unwrap();
        write_atomically(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("x.json")]);
    }
}
