//! End-to-end: real fleets of real processes over real iceoryx2 shared memory.

use crate::common::*;
use shared::run_dir::Outcome;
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
        "{scenario} failed: {r:#?}\n{}",
        run.stderr
    );
    assert!(r.all_arrived, "{r:#?}");
    assert_eq!(r.collisions, 0, "{r:#?}");
    assert_eq!(r.plans_rejected, 0, "{r:#?}");
    let ticks = r.makespan_ticks.unwrap() as f64;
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
    assert!(run.status.success(), "{:?}: {}", run.status, run.stderr);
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
    // latency.csv: one row per tick that had plans.
    let latency = shared::run_dir::RunDir::new(&run.out).latency().unwrap();
    assert!(latency.len() > 20, "{latency:?}");
    let none = tmp();
    let run = run_fleet("no-plots", "paper-1", &["--no-plot"], none.path());
    assert!(
        run.status.success(),
        "{:?}: {}\n{:#?}",
        run.status,
        run.stderr,
        run.report()
    );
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

/// Fleets `X` and `X_b` side by side: a whole run of `X` (which clears
/// fleet `X` at its start and end) leaves `X_b` untouched, and a planner of
/// `X_b` killed afterwards and started again by hand still rejoins, which
/// needs every one of `X_b`'s service files.
#[test]
fn resetting_a_fleet_spares_the_fleet_whose_name_it_starts() {
    let (long_dir, short_dir) = (tmp(), tmp());
    // The old prefix `fleet_<name>_` of the short name was the start of
    // the long one's.
    let short = fleet_name("iso");
    let long = start_named_fleet(
        &format!("{short}_b"),
        "crowd-20",
        &["--rate", "5"],
        long_dir.path(),
    );
    let pids = long.wait_for_pids();
    long.wait_for_ticks(2);
    // The lookup finds the running fleet's files: equal lists before and
    // after would prove nothing if both were empty.
    let mut files = wait_for_fleet_files(&long.fleet);
    files.sort();
    let out = short_dir.path().join("run");
    let mut g = start(
        &[
            "run",
            "paper-1",
            "--fleet",
            &short,
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ],
        short_dir.path(),
    );
    let status = g.wait(Duration::from_secs(60));
    let stderr = std::fs::read_to_string(short_dir.path().join("fleet.stderr")).unwrap_or_default();
    assert!(status.success(), "{status:?}: {stderr}");
    assert_nothing_left(&short, &pids_of(&out));
    let mut after = leftovers(&long.fleet);
    after.sort();
    assert_eq!(after, files, "fleet {short} touched {}", long.fleet);
    kill(pids.planners[&3], libc::SIGKILL);
    wait_all_dead(&[pids.planners[&3]], Duration::from_secs(30));
    let mut by_hand = start_planner_by_hand(&long.fleet, 3, &long_dir.path().join("by-hand.log"));
    let mut long = long;
    let status = long.guard.wait(Duration::from_secs(60));
    assert!(
        by_hand.wait(Duration::from_secs(5)).success(),
        "the planner by hand rejoined and saw the end"
    );
    let r = long.report();
    assert!(status.success(), "{r:#?}");
    assert_eq!(r.planner_outages.len(), 1, "{r:#?}");
    assert!(r.planner_outages[0].restarted_tick.is_some(), "{r:#?}");
    assert_nothing_left(&long.fleet, &pids_of(&long.out));
}

/// Twenty robots crossing through obstacles run to the end with a full report.
#[test]
fn crowd_of_twenty_runs_to_the_end() {
    let dir = tmp();
    let run = run_fleet("crowd", "crowd-20", &[], dir.path());
    let r = run.report();
    assert_eq!(r.robots, 20);
    assert_eq!(r.per_robot.len(), 20);
    assert_eq!(r.outcome, Outcome::Finished);
    assert!(r.ticks > 0);
    assert_eq!(r.ticks_unobserved, 0);
    // Trajectory: 20 rows per observed tick, every tick whole.
    let rows = run.rows();
    assert_eq!(rows.len() as u64, 20 * (r.ticks + 1));
    assert!(r.min_robot_distance.is_some() && r.min_obstacle_clearance.is_some());
    assert!(r.latency_us.round_trip.p50 > 0.0);
    assert!(
        r.ticks_per_s > 0.0 && r.tick0_publish_ns.is_some(),
        "{r:#?}"
    );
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
    let pids = shared::run_dir::RunDir::new(&out).pids().unwrap();
    assert_eq!(pids.planners.len(), 20);
    for pid in pids.planners.values() {
        assert_eq!(process_name(*pid).as_deref(), Some("planner"), "pid {pid}");
    }
    assert_eq!(process_name(pids.world).as_deref(), Some("world"));
    assert_eq!(process_name(pids.monitor).as_deref(), Some("monitor"));
    let status = guard.wait(Duration::from_secs(60));
    // Cut at 10 ticks, long before the crowd is across (its first robot
    // arrives at about tick 34): the run finishes with robots short of
    // their goals, which `fleet run` reports as a failure, exit 1.
    let r = report_of(&out, "");
    assert_eq!(r.outcome, Outcome::Finished, "{r:#?}");
    assert_eq!(r.ticks, 10, "{r:#?}");
    assert!(!r.all_arrived, "{r:#?}");
    assert_eq!(status.code(), Some(runtime::exit::FAILED), "{r:#?}");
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
