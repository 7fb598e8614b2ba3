//! Fleets past a hundred robots: the built-in large scenarios, and the
//! open-file limit such a fleet needs (about eight descriptors per robot in
//! the world), raised or named before anything starts.

use crate::common::*;
use std::time::Duration;

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

/// 256 planner processes at once on two cores: every robot crosses the
/// circle's centre, and none touches another.
#[test]
fn circle_256_arrives_without_a_collision() {
    require_open_files_for(256);
    let dir = tmp();
    let run = run_fleet("circle-256", "circle-256", &["--no-plot"], dir.path());
    let report = run.report();
    assert_eq!(run.status.code(), Some(0), "{}", run.stderr);
    assert_eq!(report.robots, 256);
    assert!(report.all_arrived, "{report:?}");
    assert_eq!(report.collisions, 0);
    assert_eq!(run.pids().len(), 256 + 2);
    assert_whole_ticks(&run.rows(), 256);
}

/// A soft limit of 64 is too few for even five robots' world (it holds
/// about 85); paper-4 runs as without the limit.
#[test]
fn a_low_soft_limit_on_open_files_is_raised() {
    let dir = tmp();
    let run = run_fleet_with_limits(
        "soft-limit",
        "-Sn 64",
        "paper-4",
        &["--no-plot"],
        dir.path(),
    );
    assert_eq!(run.status.code(), Some(0), "{}", run.stderr);
    assert!(run.report().all_arrived);
}

/// The launcher raises the limit before it starts anything: the monitor,
/// which checks no limit of its own, runs with what the fleet needs.
#[test]
fn the_launcher_raises_the_limit_for_its_children() {
    let dir = tmp();
    let fleet = fleet_name("raised");
    let out = dir.path().join("run");
    let args = [
        "run",
        "crowd-20",
        "--out",
        out.to_str().unwrap(),
        "--fleet",
        &fleet,
        "--quiet",
        "--rate",
        "5",
    ];
    let running = Background {
        guard: start_with_limits("-Sn 64", &args, dir.path()),
        out,
        fleet,
    };
    let pids = running.wait_for_pids();
    running.wait_for_ticks(1);
    let limits = std::fs::read_to_string(format!("/proc/{}/limits", pids.monitor)).unwrap();
    let (soft, _) = soft_and_hard(&limits);
    assert!(soft >= runtime::open_files::needed(20), "{limits}");
    kill(running.guard.id(), libc::SIGINT);
    let mut guard = running.guard;
    assert_eq!(guard.wait(Duration::from_secs(30)).code(), Some(130));
    assert_nothing_left(&running.fleet, &pids.all());
}

/// With a hard limit below what 32 robots need, `fleet run` says which
/// limit to raise and to what, exits 2, and starts nothing.
#[test]
fn a_hard_limit_too_low_is_named_before_anything_starts() {
    let dir = tmp();
    let fleet = fleet_name("hard-limit");
    let out = dir.path().join("run");
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/bench/circle-32.toml"
    );
    let args = [
        "run",
        scenario,
        "--out",
        out.to_str().unwrap(),
        "--fleet",
        &fleet,
        "--quiet",
    ];
    let status = start_with_limits("-n 200", &args, dir.path()).wait(Duration::from_secs(30));
    let stderr = std::fs::read_to_string(dir.path().join("fleet.stderr")).unwrap();
    assert_eq!(status.code(), Some(2), "{stderr}");
    let need = runtime::open_files::needed(32);
    assert!(
        stderr.contains("32 robots") && stderr.contains(&format!("ulimit -n {need}")),
        "{stderr}"
    );
    assert!(stderr.contains("hard limit is 200"), "{stderr}");
    assert!(!out.join("pids.json").exists(), "no process was started");
    assert!(leftovers(&fleet).is_empty());
}
