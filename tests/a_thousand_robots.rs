//! The largest built-in scenario end to end: `fleet run warehouse-1024`
//! starts 1026 processes and every robot arrives without a collision. In
//! a test binary of its own, so that it runs when no other test does
//! (cargo runs test binaries one after another): a thousand processes on
//! two cores would slow every real-time run beside it.

mod common;

use common::*;

#[test]
fn warehouse_1024_arrives_without_a_collision() {
    require_open_files_for(1024);
    let dir = tempfile::tempdir().expect("temp dir");
    let run = run_fleet("warehouse", "warehouse-1024", &["--no-plot"], dir.path());
    let report = run.report();
    assert_eq!(run.status.code(), Some(0), "{}", run.stderr);
    assert_eq!(report.robots, 1024);
    assert!(report.all_arrived, "{} of 1024 arrived", report.arrived);
    assert_eq!(report.collisions, 0);
    assert_eq!(report.plans_missing, 0);
    // The world, the monitor and a planner per robot.
    assert_eq!(run.pids().len(), 1024 + 2);
    assert_whole_ticks(&run.rows(), 1024);
}
