//! End-to-end: the safety layer (buffered Voronoi cells, obstacle
//! half-planes, deadlock breaking) in real fleets of real processes.

use crate::common::*;
use shared::run_dir::TrajectoryRow;
use shared::run_dir::{Outcome, Report};
use shared::scenario::{Algorithm, Kinematics, Scenario};
use shared::world_state::RobotStatus;
use std::collections::HashMap;

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn bench_scenario(name: &str) -> String {
    format!("{}/scenarios/bench/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

/// The robot–robot clearance the report gives is surface to surface.
fn assert_safe_and_arrived(r: &Report) {
    assert!(r.all_arrived, "{r:#?}");
    assert_eq!(r.robot_collisions, 0, "{r:#?}");
    assert_eq!(r.obstacle_collisions, 0, "{r:#?}");
    assert_eq!(r.plans_rejected, 0, "{r:#?}");
    let clearance = r.min_robot_clearance.unwrap();
    assert!(clearance >= 0.0, "bodies touched: {clearance}");
}

/// The 32-robot antipodal swap: every robot heads through the centre at
/// once. With the cells nobody overlaps, and deadlock breaking gets every
/// robot through.
#[test]
fn circle_32_swap_arrives_without_a_collision() {
    let dir = tmp();
    let run = run_fleet("circle32", &bench_scenario("circle-32"), &[], dir.path());
    let r = run.report();
    assert!(run.status.success(), "{r:#?}\n{}", run.stderr);
    assert_safe_and_arrived(&r);
    assert_eq!(r.robots, 32);
}

/// Planners killed at random ticks and restarted while the swap is at its
/// densest: a robot without a plan holds, holding is inside every cell, so
/// there is still no collision and every robot arrives.
#[test]
fn the_safety_layer_holds_while_planners_are_killed_and_restarted() {
    let dir = tmp();
    let run = run_fleet(
        "circle-kills",
        &bench_scenario("circle-16"),
        &[
            "--kill-random",
            "5",
            "--restart-after",
            "4",
            "--deadline-ms",
            "300",
        ],
        dir.path(),
    );
    let r = run.report();
    assert!(run.status.success(), "{r:#?}\n{}", run.stderr);
    assert_safe_and_arrived(&r);
    assert_eq!(r.planner_outages.len(), 5, "{r:#?}");
    // While its planner was down, each robot stood still.
    let at: HashMap<(u64, u32), (f64, f64)> = run
        .rows()
        .iter()
        .map(|r| ((r.tick, r.robot), (r.x, r.y)))
        .collect();
    for o in &r.planner_outages {
        let (robot, from) = (o.robot, o.killed_tick);
        let to = o.restarted_tick.unwrap();
        let held = at[&(from, robot)];
        for t in from..=to {
            assert_eq!(at[&(t, robot)], held, "robot {robot} moved at tick {t}");
        }
    }
}

/// Obstacles crossing the flows, some on straight lines and some patrolling
/// waypoints: planners treat them as robots that do not cooperate.
#[test]
fn robots_cross_moving_obstacles_without_a_collision() {
    let dir = tmp();
    let run = run_fleet(
        "moving",
        &bench_scenario("moving-crossing"),
        &[],
        dir.path(),
    );
    let r = run.report();
    assert!(run.status.success(), "{r:#?}\n{}", run.stderr);
    assert_safe_and_arrived(&r);
    assert!(r.min_obstacle_clearance.unwrap() >= 0.0);
}

/// The same swap planned by ORCA in the same planner processes: only the
/// decision differs, so plans arrive, are checked and applied alike. ORCA
/// lets bodies overlap here (that is what the safety layer is for): the
/// lockstep run is the same every time, every robot arrives with 10
/// contacts on the way (docs/benchmarks.md), and the launcher's verdict is
/// a failure, exit 1; the run itself must be sound.
#[test]
fn orca_plans_in_the_same_fleet() {
    let dir = tmp();
    let mut orca = Scenario::load(&bench_scenario("circle-8")).unwrap();
    orca.planner.algorithm = Algorithm::Orca;
    let scenario = dir.path().join("circle-8-orca.toml");
    std::fs::write(&scenario, orca.to_toml()).unwrap();
    let run = run_fleet("orca", scenario.to_str().unwrap(), &[], dir.path());
    let r = run.report();
    assert_eq!(r.outcome, Outcome::Finished, "{r:#?}");
    assert!(r.all_arrived, "{r:#?}");
    assert_eq!(r.plans_rejected, 0, "{r:#?}");
    // Every plan in time: the run is the deterministic one.
    assert_eq!(r.plans_missing, 0, "{r:#?}");
    assert!(r.robot_collisions > 0, "ORCA's swap touched nobody: {r:#?}");
    assert!(!r.passed(), "{r:#?}");
    assert_eq!(
        run.status.code(),
        Some(runtime::exit::FAILED),
        "{r:#?}\n{}",
        run.stderr
    );
}

/// Five robots converge on a small pentagon; the last must pass two robots
/// already parked on its edge (`converging-5`). The parked robots step
/// aside and come back, so it finishes within 1.1x of ORCA in both
/// kinematics and never stands still for more than 5 ticks, and nobody
/// touches.
#[test]
fn parked_robots_make_way_for_the_last_to_arrive() {
    let text = Scenario::load("converging-5").unwrap().to_toml();
    for kinematics in [Kinematics::Unicycle, Kinematics::Point] {
        let mut makespans = Vec::new();
        for algorithm in [Algorithm::Eabc, Algorithm::Orca] {
            let mut scene = Scenario::parse(&text, "converging-5").unwrap();
            scene.planner.algorithm = algorithm;
            scene.world.kinematics = kinematics;
            let dir = tmp();
            let file = dir.path().join("scene.toml");
            std::fs::write(&file, scene.to_toml()).unwrap();
            let run = run_fleet(
                &format!("make-way-{kinematics:?}-{algorithm:?}"),
                &file.display().to_string(),
                &[],
                dir.path(),
            );
            let r = run.report();
            makespans.push(r.makespan_ticks.expect("every robot arrived"));
            if algorithm == Algorithm::Orca {
                continue;
            }
            assert_safe_and_arrived(&r);
            let moves: u64 = r.per_robot.iter().map(|p| p.make_way_moves).sum();
            assert!(moves > 0, "no parked robot moved: {r:#?}");
            // The last robot never stands still for long on its way.
            let mut still = 0;
            let mut last: Option<(f64, f64)> = None;
            let on_its_way =
                |row: &&TrajectoryRow| row.robot == 0 && row.status != Some(RobotStatus::Arrived);
            for row in run.rows().iter().filter(on_its_way) {
                let moved = last.is_none_or(|(x, y)| (row.x - x).hypot(row.y - y) > 1e-3);
                still = if moved { 0 } else { still + 1 };
                assert!(still <= 5, "robot 0 stood still to tick {}", row.tick);
                last = Some((row.x, row.y));
            }
        }
        let (eabc, orca) = (makespans[0] as f64, makespans[1] as f64);
        assert!(
            eabc <= 1.1 * orca,
            "{kinematics:?}: EABC {eabc} ticks, ORCA {orca}"
        );
    }
}
