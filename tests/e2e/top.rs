//! End-to-end: `fleet top` attached to real fleets, as a user or a script
//! would run it: what it prints, how it ends, and that it leaves nothing
//! behind, in the fleet or in shared memory.

use crate::common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// How long a test waits for a process that should end by itself.
const ENDS_WITHIN: Duration = Duration::from_secs(180);

/// A `fleet top` running with its stdout and stderr in files (so not on
/// a terminal).
struct Top {
    guard: Guard,
    pid: u32,
    stdout: PathBuf,
    stderr: PathBuf,
}

/// Starts `fleet top --fleet <fleet> <extra>`, output into `dir`.
fn start_top(fleet: &str, extra: &[&str], dir: &Path) -> Top {
    let (stdout, stderr) = (dir.join("top.stdout"), dir.join("top.stderr"));
    let child = Command::new(FLEET)
        .args(["top", "--fleet", fleet])
        .args(extra)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&stdout).unwrap())
        .stderr(std::fs::File::create(&stderr).unwrap())
        .spawn()
        .expect("start fleet top");
    Top {
        pid: child.id(),
        guard: Guard(Some(child)),
        stdout,
        stderr,
    }
}

impl Top {
    /// Nothing of the fleet (its processes `pids`) or of top is left.
    fn assert_nothing_left_with(&self, fleet: &str, mut pids: Vec<u32>) {
        pids.push(self.pid);
        assert_nothing_left(fleet, &pids);
    }

    fn output(&self) -> String {
        std::fs::read_to_string(&self.stdout).unwrap_or_default()
    }

    fn errors(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }

    /// Every whole line so far, parsed; a line that is not JSON fails.
    fn json_lines(&self) -> Vec<Value> {
        let out = self.output();
        let whole = &out[..out.rfind('\n').map_or(0, |i| i + 1)];
        whole
            .lines()
            .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
            .collect()
    }

    /// Waits until top has printed a whole line: it has joined the fleet.
    fn wait_for_first_line(&self) {
        let until = Instant::now() + Duration::from_secs(60);
        while !self.output().contains('\n') {
            assert!(
                Instant::now() < until,
                "top printed nothing: {}",
                self.errors()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn wait(&mut self) -> ExitStatus {
        self.guard.wait(ENDS_WITHIN)
    }
}

fn robot_status(line: &Value, robot: usize) -> &str {
    line["robots"][robot]["status"].as_str().unwrap()
}

/// `--json` beside a real-time fleet: a line per tick, in order, every
/// robot in each, missed ticks accounted for; top ends by itself (exit 0)
/// when the run does, and its last line agrees with the run's report.
#[test]
fn json_follows_a_real_time_fleet_to_its_end() {
    let dir = tmp();
    let mut fleet = start_fleet("top-json", "crowd-20", &["--rate", "10"], dir.path());
    let mut top = start_top(&fleet.fleet, &["--json"], dir.path());
    let status = top.wait();
    assert_eq!(status.code(), Some(0), "{}", top.errors());
    fleet.guard.wait(ENDS_WITHIN);
    let report = fleet.report();
    let lines = top.json_lines();
    assert!(lines.len() >= 2, "{lines:?}");
    for line in &lines {
        assert_eq!(line["robots_total"], 20);
        let ids: Vec<u64> = line["robots"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["id"].as_u64().unwrap())
            .collect();
        assert_eq!(ids, (0..20).collect::<Vec<_>>());
    }
    let tick = |l: &Value| l["tick"].as_u64().unwrap();
    for pair in lines.windows(2) {
        assert!(
            tick(&pair[1]) > tick(&pair[0]),
            "{} then {}",
            pair[0],
            pair[1]
        );
        assert_eq!(
            pair[1]["missed_ticks"].as_u64().unwrap(),
            tick(&pair[1]) - tick(&pair[0]) - 1
        );
    }
    let last = lines.last().unwrap();
    assert_eq!(last["phase"], "finished");
    assert!(lines[..lines.len() - 1]
        .iter()
        .all(|l| l["phase"] == "running"));
    assert_eq!(tick(last), report.ticks);
    assert_eq!(last["arrived"].as_u64().unwrap() as usize, report.arrived);
    if report.all_arrived {
        assert_eq!(report.makespan_ticks, Some(tick(last)));
    }
    for key in ["plans_missing", "plans_rejected", "plans_late"] {
        let reported = match key {
            "plans_missing" => report.plans_missing,
            "plans_rejected" => report.plans_rejected,
            _ => report.plans_late,
        };
        assert_eq!(last[key].as_u64(), Some(reported), "{key}");
    }
    top.assert_nothing_left_with(&fleet.fleet, pids_of(&fleet.out));
}

/// A planner killed by hand (SIGKILL, no restarts) shows as planner-lost
/// in top from then on, as the run's report has it.
#[test]
fn a_planner_killed_by_hand_shows_as_lost() {
    let dir = tmp();
    let mut fleet = start_fleet(
        "top-lost",
        "crowd-20",
        &["--rate", "10", "--max-ticks", "60"],
        dir.path(),
    );
    let pids = fleet.wait_for_pids();
    fleet.wait_for_ticks(3);
    let mut top = start_top(&fleet.fleet, &["--json"], dir.path());
    top.wait_for_first_line();
    kill(pids.planners[&3], libc::SIGKILL);
    assert_eq!(top.wait().code(), Some(0), "{}", top.errors());
    fleet.guard.wait(ENDS_WITHIN);
    let lines = top.json_lines();
    assert_ne!(robot_status(&lines[0], 3), "planner-lost");
    let last = lines.last().unwrap();
    assert_eq!(robot_status(last, 3), "planner-lost", "{last}");
    assert_eq!(last["lost_planners"], 1);
    assert!(last["robots"][3]["distance_to_goal"].as_f64().unwrap() > 0.0);
    // Once lost, lost to the end: no restart was asked for.
    let first_lost = lines
        .iter()
        .position(|l| robot_status(l, 3) == "planner-lost")
        .unwrap();
    assert!(lines[first_lost..]
        .iter()
        .all(|l| robot_status(l, 3) == "planner-lost"));
    let report = fleet.report();
    assert!(
        report.planner_outages.iter().any(|o| o.robot == 3),
        "{:?}",
        report.planner_outages
    );
    top.assert_nothing_left_with(&fleet.fleet, pids.all());
}

/// A fleet that never appears: top gives up after --connect-timeout-ms
/// with an error naming the fleet (exit 1), having made nothing.
#[test]
fn a_fleet_that_is_not_there_is_an_error_naming_it() {
    let fleet = fleet_name("top-none");
    let out = Command::new(FLEET)
        .args(["top", "--fleet", &fleet, "--connect-timeout-ms", "300"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains(&fleet), "{stderr}");
    assert_nothing_left(&fleet, &[]);
}

/// Bad arguments are usage errors (exit 2): no --fleet, a name that is
/// not a fleet name, a refresh interval out of range.
#[test]
fn bad_arguments_are_usage_errors() {
    for args in [
        &["top"][..],
        &["top", "--fleet", "a/b"],
        &["top", "--fleet", "x", "--interval-ms", "0"],
    ] {
        let out = Command::new(FLEET).args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    }
    let out = Command::new(FLEET).arg("top").output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("--fleet"));
}

/// Not on a terminal and without --json, top prints the whole table at
/// each refresh, with its header and no escape codes; the last is the
/// run's end.
#[test]
fn without_a_terminal_top_prints_plain_tables() {
    let dir = tmp();
    let mut fleet = start_fleet("top-plain", "crowd-20", &["--rate", "10"], dir.path());
    let mut top = start_top(&fleet.fleet, &["--interval-ms", "100"], dir.path());
    assert_eq!(top.wait().code(), Some(0), "{}", top.errors());
    fleet.guard.wait(ENDS_WITHIN);
    let out = top.output();
    assert!(!out.contains('\x1b'), "escape codes in a file");
    let title = format!("fleet {}  tick ", fleet.fleet);
    let tables: Vec<&str> = out.split("\n\n").filter(|t| !t.is_empty()).collect();
    assert!(tables.len() >= 2, "{out}");
    for table in &tables {
        let lines: Vec<&str> = table.lines().collect();
        assert!(lines[0].starts_with(&title), "{table}");
        assert!(lines[1].starts_with("arrived "), "{table}");
        assert!(lines[2].starts_with("plans missing "), "{table}");
        assert!(lines[3].trim_start().starts_with("robot status"), "{table}");
        assert_eq!(lines.len(), 4 + 20, "{table}");
    }
    let last = tables.last().unwrap();
    assert!(
        last.lines().next().unwrap().contains("(finished)"),
        "{last}"
    );
    let report = fleet.report();
    assert!(
        last.contains(&format!("arrived {}/20", report.arrived)),
        "{last}"
    );
    top.assert_nothing_left_with(&fleet.fleet, pids_of(&fleet.out));
}

/// Ctrl-C stops top (exit 130) and nothing else: the fleet runs on to
/// its end.
#[test]
fn ctrl_c_stops_top_and_leaves_the_fleet_alone() {
    let dir = tmp();
    let mut fleet = start_fleet("top-int", "crowd-20", &["--rate", "10"], dir.path());
    let mut top = start_top(&fleet.fleet, &["--json"], dir.path());
    top.wait_for_first_line();
    wait_for_signal_handler(top.pid);
    kill(top.pid, libc::SIGINT);
    assert_eq!(top.wait().code(), Some(130), "{}", top.errors());
    let seen = top.json_lines();
    fleet.guard.wait(ENDS_WITHIN);
    let report = fleet.report();
    assert_eq!(report.outcome, shared::run_dir::Outcome::Finished);
    let last_seen = seen.last().unwrap()["tick"].as_u64().unwrap();
    assert!(report.ticks > last_seen, "the fleet went on after top");
    top.assert_nothing_left_with(&fleet.fleet, pids_of(&fleet.out));
}

/// A world killed outright (no last state) ends top with an error naming
/// the fleet (exit 1), and top, the last of the fleet, leaves nothing of
/// it behind.
#[test]
fn a_dead_world_ends_top_with_an_error() {
    let dir = tmp();
    let mut fleet = start_fleet(
        "top-dead",
        "crowd-20",
        &["--rate", "10", "--max-ticks", "400"],
        dir.path(),
    );
    let pids = fleet.wait_for_pids();
    let mut top = start_top(&fleet.fleet, &["--json"], dir.path());
    top.wait_for_first_line();
    kill(pids.world, libc::SIGKILL);
    let status = top.wait();
    let errors = top.errors();
    assert_eq!(status.code(), Some(1), "{errors}");
    assert!(
        errors.contains("world") && errors.contains(&fleet.fleet),
        "{errors}"
    );
    fleet.guard.wait(ENDS_WITHIN);
    let last = top.json_lines().pop().unwrap();
    assert_eq!(last["phase"], "running");
    top.assert_nothing_left_with(&fleet.fleet, pids.all());
}
