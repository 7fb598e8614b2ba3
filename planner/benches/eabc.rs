//! Criterion benchmarks of the optimiser and the planning step:
//! one objective evaluation, `plan_step` with the paper's parameters on
//! small and large scenes, `plan_step` by neighbour count (culling on), and
//! 1000-generation EABC runs on f1 and f8 (D = 10).
//!
//! Run: `cargo bench -p planner --bench eabc -- --warm-up-time 1 --measurement-time 3`

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::Vector2;
use planner::functions::{FunctionProblem, TestFunction};
use planner::objective::{ObstacleTerm, PlanningObjective, Weights};
use planner::optimizer::{self, PlannerRng};
use planner::{plan_step, EabcParams, StepRequest};
use rand::{Rng, SeedableRng};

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

criterion_group!(benches, objective, step, eabc_runs);
criterion_main!(benches);
