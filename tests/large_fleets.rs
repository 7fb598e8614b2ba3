//! Fleets of hundreds to a thousand planners end to end. In a test binary
//! of its own, and one test at a time ([`one_at_a_time`]), so that each
//! runs when no other test does (cargo runs test binaries one after
//! another): a thousand processes on two cores would slow every real-time
//! run beside them, and the real-time tests here count every late plan.

mod common;

use common::*;
use shared::run_dir::Report;
use std::sync::{Mutex, MutexGuard};
use std::time::Duration;

/// Held by every test of this binary while it runs.
fn one_at_a_time() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

#[test]
fn warehouse_1024_arrives_without_a_collision() {
    let _alone = one_at_a_time();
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

/// The fleet of the fault tests: 256 planners at 10 Hz. At this size the
/// world's old work on a death (a scan of every node of the machine to
/// find the dead one, 45 ms, and the removal of its ports, 65 ms, both
/// between two ticks) put it more than half a period behind.
const FAULT_FLEET: [&str; 5] = ["--rate", "10", "--max-ticks", "36", "--no-plot"];

/// The fault fleet's arguments with `faults` added, once this machine is
/// found to allow the fleet's open files.
fn fault_fleet<'a>(faults: &[&'a str]) -> Vec<&'a str> {
    require_open_files_for(256);
    let mut args = FAULT_FLEET.to_vec();
    args.extend_from_slice(faults);
    args
}

/// What a fault must not do to the rest of the fleet: no plan of a robot
/// other than `faulted` late or missing on any tick, and the world never
/// behind its schedule (it says so on stderr when it is).
fn assert_fault_stayed_with(faulted: &[u32], r: &Report, stderr: &str) {
    assert!(
        !stderr.contains("fell behind its real-time schedule"),
        "the world fell behind:\n{stderr}"
    );
    for robot in r.per_robot.iter().filter(|o| !faulted.contains(&o.id)) {
        assert_eq!(
            (robot.plans_late, robot.plans_missing),
            (0, 0),
            "robot {} was never faulted: late and missing plans\n{stderr}",
            robot.id
        );
    }
    assert_eq!(r.collisions, 0, "{r:#?}");
}

/// Two planners killed by the world (`--kill`) and restarted by the
/// launcher (`--restart-after 2`): each outage is its robot's own.
#[test]
fn a_killed_and_restarted_planner_makes_no_other_plan_late() {
    let _alone = one_at_a_time();
    let extra = fault_fleet(&["--kill", "3@10", "--kill", "7@20", "--restart-after", "2"]);
    let dir = tempfile::tempdir().expect("temp dir");
    let run = run_fleet("death-256-restart", "circle-256", &extra, dir.path());
    let r = run.report();
    assert_fault_stayed_with(&[3, 7], &r, &run.stderr);
    let outages: Vec<_> = r
        .planner_outages
        .iter()
        .map(|o| (o.robot, o.killed_tick, o.restarted_tick.is_some()))
        .collect();
    assert_eq!(outages, [(3, 10, true), (7, 20, true)], "{r:#?}");
}

/// A planner killed with no restart, and one started by hand for its robot
/// a few ticks later (`fleet planner --fleet F --robot 3`): neither the
/// death nor the join costs another robot a plan.
#[test]
fn a_killed_planner_and_one_started_by_hand_make_no_other_plan_late() {
    let _alone = one_at_a_time();
    let extra = fault_fleet(&["--kill", "3@10"]);
    let dir = tempfile::tempdir().expect("temp dir");
    let mut bg = start_fleet("death-256-hand", "circle-256", &extra, dir.path());
    bg.wait_for_ticks(14);
    let mut by_hand = start_planner_by_hand(&bg.fleet, 3, &dir.path().join("by-hand.log"));
    let by_hand_pid = by_hand.id();
    bg.guard.wait(Duration::from_secs(60));
    let by_hand_status = by_hand.wait(Duration::from_secs(10));
    let by_hand_log = std::fs::read_to_string(dir.path().join("by-hand.log")).unwrap_or_default();
    assert!(by_hand_status.success(), "{by_hand_log}");
    let stderr = std::fs::read_to_string(dir.path().join("fleet.stderr")).unwrap_or_default();
    let r = bg.report();
    assert_fault_stayed_with(&[3], &r, &stderr);
    let [outage] = &r.planner_outages[..] else {
        panic!("one outage: {r:#?}");
    };
    assert_eq!((outage.robot, outage.killed_tick), (3, 10));
    assert!(outage.restarted_tick.is_some(), "{outage:#?}");
    let mut pids = pids_of(&bg.out);
    pids.push(by_hand_pid);
    assert_nothing_left(&bg.fleet, &pids);
}
