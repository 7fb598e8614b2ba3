//! Criterion benchmarks of the optimiser and the planning step:
//! one objective evaluation, `plan_step` with the paper's parameters on
//! small and large scenes, `plan_step` by neighbour count (culling on),
//! `plan_step` with the safety layer (building the region included),
//! `orca_step` on the same scenes, 1000-generation EABC runs on f1 and
//! f8 (D = 10), and one robot's whole decision (EABC with the safety
//! layer) in a fleet of 1000 against the same robot with only its 20
//! nearest neighbours there: culling through the world's grids should make
//! the fleet's size cost next to nothing; and one robot's decision in the
//! middle of `fleet bench`'s synthetic fleet.
//!
//! Run: `cargo bench -p planner --bench eabc -- --warm-up-time 1 --measurement-time 3`

use criterion::measurement::WallTime;
use criterion::{
    black_box, criterion_group, criterion_main, BatchSize, BenchmarkGroup, BenchmarkId, Criterion,
};
use nalgebra::Vector2;
use planner::decide::{Decider, Method, Snapshot};
use planner::functions::{FunctionProblem, TestFunction};
use planner::objective::{ObstacleTerm, PlanningObjective, Weights};
use planner::optimizer::{self, PlannerRng};
use planner::orca::{orca_step, OrcaNeighbour, OrcaRequest};
use planner::safety::{Body, SafeRegion, SafetyInputs};
use planner::{plan_step, EabcParams, StepRequest};
use rand::{Rng, SeedableRng};
use shared::scenario::PlannerConfig;
use shared::world_state::WorldWriter;
use shared::{PlannerSettings, RobotState, RobotStatus, WorldHeader, WorldView};

const WEIGHTS: Weights = Weights {
    goal: 0.4,
    obstacle: 0.3,
    robot: 0.3,
};

/// A scene around the origin: `robots` other robots and `obstacles`
/// obstacles scattered over [-2.5, 2.5]^2, a fixed share of them close
/// enough to the robot at the origin to matter.
fn scene(robots: usize, obstacles: usize, seed: u64) -> (Vec<Vector2<f64>>, Vec<ObstacleTerm>) {
    let mut rng = PlannerRng::seed_from_u64(seed);
    let mut point = |near: bool| {
        let s = if near { 0.45 } else { 2.5 };
        Vector2::new(rng.gen_range(-s..s), rng.gen_range(-s..s))
    };
    let others = (0..robots).map(|i| point(i % 3 == 0)).collect();
    let obs = (0..obstacles)
        .map(|i| ObstacleTerm {
            center: point(i % 2 == 0),
            safety: 0.25 + 0.05 * (i % 3) as f64,
        })
        .collect();
    (others, obs)
}

fn request<'a>(
    others: &'a [Vector2<f64>],
    obstacles: &'a [ObstacleTerm],
    params: &'a EabcParams,
) -> StepRequest<'a> {
    StepRequest {
        position: Vector2::new(0.0, 0.0),
        goal: Vector2::new(2.0, 2.0),
        others,
        obstacles,
        weights: WEIGHTS,
        robot_safety: 0.25,
        step_radius: 0.146,
        params,
        seed: 12345,
        safe_region: None,
    }
}

fn objective(c: &mut Criterion) {
    let (others, obstacles) = scene(5, 3, 1);
    let o = PlanningObjective::new(Vector2::new(2.0, 2.0), WEIGHTS, 0.25, &others, &obstacles);
    c.bench_function("objective/eval_5r_3o", |b| {
        b.iter(|| o.value(black_box(Vector2::new(0.05, 0.07))))
    });
}

fn step(c: &mut Criterion) {
    let params = EabcParams::default();
    let mut g = c.benchmark_group("plan_step");
    for (robots, obstacles) in [(5, 3), (100, 20)] {
        let (others, obs) = scene(robots, obstacles, 2);
        let req = request(&others, &obs, &params);
        g.bench_function(format!("{robots}r_{obstacles}o"), |b| {
            b.iter(|| plan_step(black_box(&req)))
        });
    }
    for n in [5usize, 20, 100] {
        let (others, _) = scene(n, 0, 3);
        let req = request(&others, &[], &params);
        g.bench_with_input(BenchmarkId::new("neighbours", n), &req, |b, req| {
            b.iter(|| plan_step(black_box(req)))
        });
    }
    g.finish();
}

fn bodies(points: &[Vector2<f64>], radius: f64) -> Vec<Body> {
    points
        .iter()
        .map(|&center| Body::still(center, radius))
        .collect()
}

/// The safety layer and the baseline, on the scenes of `step`.
fn safe_step_and_orca(c: &mut Criterion) {
    let params = EabcParams::default();
    let mut g = c.benchmark_group("decision");
    for (robots, obstacles) in [(5, 3), (100, 20)] {
        let (others, obs) = scene(robots, obstacles, 2);
        let robot_bodies = bodies(&others, 0.1);
        let obstacle_centres: Vec<Vector2<f64>> = obs.iter().map(|o| o.center).collect();
        let obstacle_bodies = bodies(&obstacle_centres, 0.1);
        g.bench_function(format!("eabc_bvc_{robots}r_{obstacles}o"), |b| {
            b.iter(|| {
                let region = SafeRegion::new(&SafetyInputs {
                    position: Vector2::zeros(),
                    radius: 0.1,
                    step_radius: 0.146,
                    robots: black_box(&robot_bodies),
                    obstacles: &obstacle_bodies,
                    dt: 1.0,
                    margin: 0.01,
                    turn_around: 1.0,
                    velocity: Vector2::zeros(),
                });
                let mut req = request(&others, &obs, &params);
                req.safe_region = Some(&region);
                plan_step(&req)
            })
        });
        let neighbours: Vec<OrcaNeighbour> = robot_bodies
            .iter()
            .map(|b| (b, true))
            .chain(obstacle_bodies.iter().map(|b| (b, false)))
            .map(|(b, cooperative)| OrcaNeighbour {
                position: b.center,
                velocity: Vector2::zeros(),
                radius: b.radius,
                cooperative,
            })
            .collect();
        g.bench_function(format!("orca_{robots}r_{obstacles}o"), |b| {
            b.iter(|| {
                orca_step(&OrcaRequest {
                    position: Vector2::zeros(),
                    velocity: Vector2::zeros(),
                    radius: 0.1,
                    goal: Vector2::new(2.0, 2.0),
                    step_radius: 0.146,
                    dt: 1.0,
                    time_horizon: 5.0,
                    neighbours: black_box(&neighbours),
                    margin: 0.01,
                    jitter: Vector2::zeros(),
                })
            })
        });
    }
    g.finish();
}

fn eabc_runs(c: &mut Criterion) {
    let params = EabcParams {
        generations: 1000,
        ..EabcParams::default()
    };
    let mut g = c.benchmark_group("eabc_1000gen_d10");
    g.sample_size(20);
    for f in [TestFunction::F1, TestFunction::F8] {
        g.bench_function(f.id(), |b| {
            b.iter(|| {
                let mut p = FunctionProblem::new(f, 10, 0);
                let mut rng = PlannerRng::seed_from_u64(7);
                optimizer::run(&mut p, black_box(&params), &mut rng).value
            })
        });
    }
    g.finish();
}

/// 1000 robots in a 60 m square (one per 3.6 m², as crowded as the
/// warehouse), moving at random; robot 0 in the middle.
fn fleet_of(robots: usize) -> Vec<RobotState> {
    let mut rng = PlannerRng::seed_from_u64(11);
    (0..robots as u32)
        .map(|id| {
            let position = if id == 0 {
                [30.0, 30.0]
            } else {
                [rng.gen_range(0.0..60.0), rng.gen_range(0.0..60.0)]
            };
            let angle: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            RobotState {
                id,
                status: RobotStatus::Moving as u32,
                position,
                heading: angle,
                velocity: [0.1 * angle.cos(), 0.1 * angle.sin()],
                goal: [rng.gen_range(0.0..60.0), rng.gen_range(0.0..60.0)],
                radius: 0.1,
                ..RobotState::EMPTY
            }
        })
        .collect()
}

/// Robot 0 and its `n` nearest, renumbered 0..=n.
fn nearest(fleet: &[RobotState], n: usize) -> Vec<RobotState> {
    let d = |r: &RobotState| {
        (r.position[0] - fleet[0].position[0]).hypot(r.position[1] - fleet[0].position[1])
    };
    let mut by_distance: Vec<&RobotState> = fleet.iter().collect();
    by_distance.sort_by(|a, b| d(a).total_cmp(&d(b)));
    by_distance[..=n]
        .iter()
        .enumerate()
        .map(|(id, r)| RobotState {
            id: id as u32,
            ..**r
        })
        .collect()
}

/// Benchmarks robot `me`'s decision at tick 1 among `robots` (read
/// through the world's grids, or every one without `grid`), each time by
/// a fresh decider that has planned tick 0. One that has seen tick 1 keeps
/// state (stalls, detours) that would make later calls differ; and the
/// first call gives the lists room for the whole fleet, which a running
/// planner did long ago.
fn decision(
    g: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    settings: PlannerSettings,
    robots: &[RobotState],
    grid: bool,
    me: usize,
) {
    let mut header = WorldHeader {
        tick: 1,
        planner: settings,
        ..WorldHeader::default()
    };
    // The world's cell: two steps and two bodies, plus the margin.
    let min_cell = 2.0 * settings.step_radius + 2.0 * 0.1 + 0.01;
    let words = WorldWriter::default()
        .write(&mut header, robots, &[], min_cell)
        .to_vec();
    let view = WorldView::new(&header, &words).expect("a valid sample");
    let at = |tick| Snapshot {
        tick,
        settings: &settings,
        robots,
        obstacles: &[],
        index: grid.then_some(&view),
    };
    let (before, snapshot, me) = (at(0), at(1), &robots[me]);
    let decide = |decider: &mut Decider, snapshot: &Snapshot| {
        decider
            .decide(Method::Eabc { safe: true }, snapshot, me)
            .expect("the grid is whole")
    };
    let warm = || {
        let mut decider = Decider::default();
        decide(&mut decider, &before);
        decider
    };
    g.bench_function(name, |b| {
        b.iter_batched(
            warm,
            |mut decider| decide(&mut decider, black_box(&snapshot)),
            BatchSize::SmallInput,
        )
    });
}

fn culling(c: &mut Criterion) {
    let settings = PlannerSettings {
        weights: [0.4, 0.3, 0.3],
        ..PlannerConfig::default().settings(5, 1.0, 1.0)
    };
    let fleet = fleet_of(1000);
    let mut g = c.benchmark_group("decision_in_a_fleet");
    // The last reads every robot, as before the grids: what culling saves.
    for (name, robots, grid) in [
        ("1000_robots", fleet.clone(), true),
        ("20_nearest", nearest(&fleet, 20), true),
        ("1000_robots_no_grid", fleet.clone(), false),
    ] {
        decision(&mut g, name, settings, &robots, grid, 0);
    }
    g.finish();
}

/// One robot's decision in the middle of `fleet bench`'s synthetic fleet:
/// 1024 robots on a grid 0.5 m apart, all driving east at full speed, the
/// scene whose compute `fleet bench` reports.
fn bench_grid(c: &mut Criterion) {
    let settings = PlannerSettings {
        weights: [0.4, 0.3, 0.3],
        ..PlannerConfig::default().settings(1, 1.0, 0.0)
    };
    let side = 32;
    let robots: Vec<RobotState> = (0..side * side)
        .map(|i| {
            let (x, y) = ((i % side) as f64 * 0.5, (i / side) as f64 * 0.5);
            RobotState {
                id: i,
                status: RobotStatus::Moving as u32,
                position: [x, y],
                velocity: [settings.step_radius / settings.dt, 0.0],
                goal: [x + 1000.0, y],
                radius: 0.1,
                ..RobotState::EMPTY
            }
        })
        .collect();
    let mut g = c.benchmark_group("decision_in_the_bench_grid");
    let middle = (side * side / 2 + side / 2) as usize;
    decision(&mut g, "1024_robots", settings, &robots, true, middle);
    g.finish();
}

criterion_group!(
    benches,
    objective,
    step,
    safe_step_and_orca,
    eabc_runs,
    culling,
    bench_grid
);
criterion_main!(benches);
