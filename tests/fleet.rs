//! End-to-end: real fleets of real processes over real iceoryx2 shared memory.

mod common;

use common::*;
use std::time::{Duration, Instant};

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Asserts the paper example passes within ±25% of the paper's tick count.
fn paper_example(test: &str, scenario: &str, paper_ticks: f64) {
    let dir = tmp();
    let run = run_fleet(test, scenario, &[], dir.path());
    let r = run.report();
    assert!(
        run.status.success(),
        "{scenario} failed: {r:#}\n{}",
        run.stderr
    );
    assert_eq!(r["all_arrived"], true, "{r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    assert_eq!(r["plans_rejected"], 0, "{r:#}");
    let ticks = r["makespan_ticks"].as_f64().unwrap();
    assert!(
        (ticks - paper_ticks).abs() <= 0.25 * paper_ticks,
        "{scenario}: {ticks} ticks, the paper reports about {paper_ticks}"
    );
}

/// Paper example 1: one robot, goal term only, about 20 steps.
#[test]
fn paper_1_drives_straight_to_its_goal() {
    paper_example("p1", "paper-1", 20.0);
}

/// Paper example 2: one robot around three obstacles, about 30 steps.
#[test]
fn paper_2_avoids_every_obstacle() {
    paper_example("p2", "paper-2", 30.0);
}

/// A run draws its four plots unless told not to.
#[test]
fn a_run_draws_its_plots() {
    let dir = tmp();
    let run = run_fleet("plots", "paper-2", &[], dir.path());
    assert!(run.status.success());
    for name in [
        "trajectories.svg",
        "objective.svg",
        "distance.svg",
        "latency.svg",
    ] {
        let svg =
            std::fs::read_to_string(run.out.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(svg.contains("<svg"), "{name}");
    }
    assert!(std::fs::read_to_string(run.out.join("trajectories.svg"))
        .unwrap()
        .contains("x (m)"));
    // latency.csv: a header and one row per tick that had plans.
    let latency = std::fs::read_to_string(run.out.join("latency.csv")).unwrap();
    assert!(latency.lines().count() > 20, "{latency}");
    let none = tmp();
    let run = run_fleet("no-plots", "paper-1", &["--no-plot"], none.path());
    assert!(run.status.success());
    assert!(!run.out.join("trajectories.svg").exists());
}

/// Paper example 3: two robots swap places, about 20 steps.
#[test]
fn paper_3_robots_swap_without_collision() {
    paper_example("p3", "paper-3", 20.0);
}

/// Paper example 4: five robots, obstacles, about 10 steps.
#[test]
fn paper_4_five_robots_reach_the_goal_region() {
    paper_example("p4", "paper-4", 10.0);
}

/// The same seed gives a byte-identical trajectory; another seed does not.
#[test]
fn same_seed_same_trajectory() {
    let (a, b, c) = (tmp(), tmp(), tmp());
    let first = run_fleet("det-a", "paper-4", &["--seed", "5"], a.path());
    let second = run_fleet("det-b", "paper-4", &["--seed", "5"], b.path());
    let other = run_fleet("det-c", "paper-4", &["--seed", "6"], c.path());
    assert!(first.trajectory().lines().count() > 10);
    assert_eq!(first.trajectory(), second.trajectory());
    assert_ne!(first.trajectory(), other.trajectory());
}

/// Two fleets at once neither see nor slow each other: each gives the
/// trajectory it gives alone.
#[test]
fn two_fleets_run_side_by_side() {
    let (a, b, solo) = (tmp(), tmp(), tmp());
    let (pa, pb) = (a.path().to_path_buf(), b.path().to_path_buf());
    let ta = std::thread::spawn(move || run_fleet("side-a", "paper-3", &[], &pa));
    let tb = std::thread::spawn(move || run_fleet("side-b", "paper-3", &[], &pb));
    let (ra, rb) = (ta.join().unwrap(), tb.join().unwrap());
    assert!(
        ra.status.success() && rb.status.success(),
        "{}\n{}",
        ra.stderr,
        rb.stderr
    );
    let alone = run_fleet("side-solo", "paper-3", &[], solo.path());
    assert_eq!(ra.trajectory(), alone.trajectory());
    assert_eq!(rb.trajectory(), alone.trajectory());
}

/// Twenty robots crossing through obstacles run to the end with a full report.
#[test]
fn crowd_of_twenty_runs_to_the_end() {
    let dir = tmp();
    let run = run_fleet("crowd", "crowd-20", &[], dir.path());
    let r = run.report();
    assert_eq!(r["robots"], 20);
    assert_eq!(r["per_robot"].as_array().unwrap().len(), 20);
    assert_eq!(r["outcome"], "finished");
    assert!(r["ticks"].as_u64().unwrap() > 0);
    assert_eq!(r["ticks_unobserved"], 0);
    // Trajectory: a header plus 20 rows per observed tick.
    let rows = run.trajectory().lines().count() - 1;
    assert_eq!(rows as u64, 20 * (r["ticks"].as_u64().unwrap() + 1));
    for key in [
        "min_robot_distance",
        "min_obstacle_clearance",
        "makespan_ticks",
        "plans_missing",
        "safety_intrusions",
    ] {
        assert!(r.get(key).is_some(), "report lacks {key}");
    }
    assert!(r["latency_us"]["round_trip"]["p50"].as_f64().unwrap() > 0.0);
}

/// While a fleet runs, every robot has its own planner process.
#[test]
fn one_planner_process_per_robot() {
    let dir = tmp();
    let fleet = fleet_name("ps");
    let out = dir.path().join("run");
    let out_s = out.display().to_string();
    // Real time at 5 Hz keeps the fleet up long enough to look at it.
    let mut guard = start(
        &[
            "run",
            "crowd-20",
            "--out",
            &out_s,
            "--fleet",
            &fleet,
            "--quiet",
            "--rate",
            "5",
            "--max-ticks",
            "10",
        ],
        dir.path(),
    );
    let until = Instant::now() + Duration::from_secs(20);
    while !out.join("pids.json").exists() {
        assert!(Instant::now() < until, "no pids.json");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(100));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("pids.json")).unwrap()).unwrap();
    let planners: Vec<u32> = v["planners"]
        .as_object()
        .unwrap()
        .values()
        .map(|p| p.as_u64().unwrap() as u32)
        .collect();
    assert_eq!(planners.len(), 20);
    for pid in &planners {
        assert_eq!(process_name(*pid).as_deref(), Some("planner"), "pid {pid}");
    }
    assert_eq!(
        process_name(v["world"].as_u64().unwrap() as u32).as_deref(),
        Some("world")
    );
    assert_eq!(
        process_name(v["monitor"].as_u64().unwrap() as u32).as_deref(),
        Some("monitor")
    );
    let status = guard.wait(Duration::from_secs(60));
    assert!(status.code().is_some());
    assert_nothing_left(&fleet, &pids_of(&out));
}

/// A bad scenario is refused before anything starts, naming file and line.
#[test]
fn bad_scenario_is_refused_with_its_location() {
    let dir = tmp();
    let path = dir.path().join("bad.toml");
    std::fs::write(
        &path,
        "name = \"bad\"\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\nradius = -1.0\n",
    )
    .unwrap();
    let out = std::process::Command::new(FLEET)
        .args([
            "run",
            path.to_str().unwrap(),
            "--out",
            dir.path().join("run").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("bad.toml:5"), "{stderr}");
    assert!(stderr.contains("robots[0].radius"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
