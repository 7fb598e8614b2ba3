//! Fleets past a hundred robots: the built-in large scenarios, and the
//! open-file limit such a fleet needs (about eight descriptors per robot in
//! the world), raised or named before anything starts.

mod common;

use common::*;
use std::time::Duration;

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

/// 256 planner processes at once on two cores: every robot crosses the
/// circle's centre, and none touches another.
#[test]
fn circle_256_arrives_without_a_collision() {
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
/// about 85); the launcher raises it to the hard limit its children
/// inherit, and the run is as without the limit.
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
    let need = shared::open_files::needed(32);
    assert!(
        stderr.contains("32 robots") && stderr.contains(&format!("ulimit -n {need}")),
        "{stderr}"
    );
    assert!(stderr.contains("hard limit is 200"), "{stderr}");
    assert!(!out.join("pids.json").exists(), "no process was started");
    assert!(leftovers(&fleet).is_empty());
}
