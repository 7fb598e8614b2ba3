//! One planning step (SPEC §1): minimise the hybrid objective over the disk
//! of radius r around the robot with EABC and return the next reference
//! point.

use crate::objective::{ObstacleTerm, PlanningObjective, Terms, Weights};
use crate::optimizer::{self, Disk, EabcParams, PlannerRng, Problem, Region};
use crate::safety::SafeRegion;
use nalgebra::Vector2;
use rand::SeedableRng;

/// Everything one step depends on.
#[derive(Clone, Copy, Debug)]
pub struct StepRequest<'a> {
    /// The robot's current position X_c.
    pub position: Vector2<f64>,
    /// Its goal.
    pub goal: Vector2<f64>,
    /// The other robots' current positions (and moving obstacles, paper
    /// remark a). May be pre-culled; culling again is harmless.
    pub others: &'a [Vector2<f64>],
    /// The obstacles.
    pub obstacles: &'a [ObstacleTerm],
    /// c1, c2, c3.
    pub weights: Weights,
    /// drobot, the security radius around every other robot.
    pub robot_safety: f64,
    /// r, the radius of the planning disk.
    pub step_radius: f64,
    /// EABC parameters (the paper's: `EabcParams::default()`).
    pub params: &'a EabcParams,
    /// Seed of this step's random stream.
    pub seed: u64,
    /// The safety layer's region for this robot and snapshot (built with
    /// the same position and step radius), or `None` for the paper's disk.
    pub safe_region: Option<&'a SafeRegion>,
}

/// The step's answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResult {
    /// X_r, the next reference position; `||target - position|| <= r`.
    pub target: Vector2<f64>,
    /// g and its terms at the target.
    pub terms: Terms,
    /// Objective evaluations used.
    pub evaluations: u64,
}

/// Whether [`plan_step_with`] culls far robots and obstacles first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Culling {
    /// Drop items farther than `r + s` from X_c (exact; the default).
    On,
    /// Keep every item (for tests and benchmarks of the culling itself).
    Off,
}

/// A step's problem as `plan_step` minimises it: the culled objective over
/// the search region (the step disk, or the safety layer's region).
#[derive(Clone, Debug)]
pub struct StepProblem {
    objective: PlanningObjective,
    region: SafeRegion,
}

impl StepProblem {
    /// The problem of `req`, or `None` for a position that is not finite
    /// (no region to search: `plan_step` holds the robot still).
    pub fn of(req: &StepRequest) -> Option<Self> {
        let region = search_region(req)?.into_owned();
        let mut objective = PlanningObjective::default();
        fill_objective(req, Culling::On, &mut objective);
        Some(Self { objective, region })
    }

    /// The objective g.
    pub fn objective(&self) -> &PlanningObjective {
        &self.objective
    }

    /// The search region.
    pub fn search_region(&self) -> &SafeRegion {
        &self.region
    }
}

impl Problem for StepProblem {
    type Region = SafeRegion;
    fn region(&self) -> &SafeRegion {
        &self.region
    }
    #[inline]
    fn evaluate(&mut self, x: &[f64]) -> f64 {
        self.objective.value(Vector2::new(x[0], x[1]))
    }
}

/// A [`StepRequest`] that owns its lists: one step kept for later study
/// (`fleet gap` replays a run's steps and measures how close each came to
/// the best point).
#[derive(Clone, Debug)]
pub struct OwnedStep {
    pub position: Vector2<f64>,
    pub goal: Vector2<f64>,
    pub others: Vec<Vector2<f64>>,
    pub obstacles: Vec<ObstacleTerm>,
    pub weights: Weights,
    pub robot_safety: f64,
    pub step_radius: f64,
    pub params: EabcParams,
    pub seed: u64,
    pub safe_region: Option<SafeRegion>,
}

impl OwnedStep {
    /// A copy of `req`, keeping only the robots and obstacles that can
    /// matter to it (so that what is kept is small; the step is the same).
    pub fn of(req: &StepRequest) -> Self {
        let r = clean_radius(req.step_radius);
        let reach =
            |c: Vector2<f64>, s: f64| crate::objective::can_contribute(req.position, r, c, s);
        Self {
            position: req.position,
            goal: req.goal,
            others: req
                .others
                .iter()
                .copied()
                .filter(|&c| reach(c, req.robot_safety))
                .collect(),
            obstacles: req
                .obstacles
                .iter()
                .copied()
                .filter(|o| reach(o.center, o.safety))
                .collect(),
            weights: req.weights,
            robot_safety: req.robot_safety,
            step_radius: req.step_radius,
            params: req.params.clone(),
            seed: req.seed,
            safe_region: req.safe_region.cloned(),
        }
    }

    /// The request this step was.
    pub fn request(&self) -> StepRequest<'_> {
        StepRequest {
            position: self.position,
            goal: self.goal,
            others: &self.others,
            obstacles: &self.obstacles,
            weights: self.weights,
            robot_safety: self.robot_safety,
            step_radius: self.step_radius,
            params: &self.params,
            seed: self.seed,
            safe_region: self.safe_region.as_ref(),
        }
    }
}

/// A radius that is negative or not finite is read as 0 (hold).
fn clean_radius(r: f64) -> f64 {
    if r.is_finite() && r > 0.0 {
        r
    } else {
        0.0
    }
}

/// Puts `req`'s objective into `objective`, culled or not, keeping the
/// lists' buffers.
fn fill_objective(req: &StepRequest, culling: Culling, objective: &mut PlanningObjective) {
    let (goal, weights, safety) = (req.goal, req.weights, req.robot_safety);
    match culling {
        Culling::On => objective.reculled(
            req.position,
            clean_radius(req.step_radius),
            goal,
            weights,
            safety,
            req.others,
            req.obstacles,
        ),
        Culling::Off => objective.renew(goal, weights, safety, req.others, req.obstacles),
    }
}

/// The region a step searches: the safety layer's, or the paper's disk;
/// `None` for a position that is not finite.
fn search_region<'a>(req: &StepRequest<'a>) -> Option<std::borrow::Cow<'a, SafeRegion>> {
    let disk = Disk::new(
        [req.position.x, req.position.y],
        clean_radius(req.step_radius),
    )
    .ok()?;
    Some(match req.safe_region {
        Some(safe) => std::borrow::Cow::Borrowed(safe),
        None => std::borrow::Cow::Owned(SafeRegion::disk(disk)),
    })
}

/// What one step builds, kept between steps so that a planner's step
/// allocates nothing once the buffers have grown to its neighbourhood:
/// the culled objective and EABC's colony.
#[derive(Clone, Debug, Default)]
pub struct StepScratch {
    objective: PlanningObjective,
    colony: Option<optimizer::Colony>,
}

impl StepScratch {
    /// Room for `robots` and `obstacles` in the objective.
    pub fn reserve(&mut self, robots: usize, obstacles: usize) {
        self.objective.reserve(robots, obstacles);
    }
}

/// A step's problem in [`StepScratch`]: the objective there, the region
/// borrowed.
struct ScratchProblem<'a> {
    objective: &'a PlanningObjective,
    region: &'a SafeRegion,
}

impl Problem for ScratchProblem<'_> {
    type Region = SafeRegion;
    fn region(&self) -> &SafeRegion {
        self.region
    }
    #[inline]
    fn evaluate(&mut self, x: &[f64]) -> f64 {
        self.objective.value(Vector2::new(x[0], x[1]))
    }
}

/// Plans one step. A pure function of `req`: the same request gives the same
/// result, bit for bit.
///
/// With the safety layer the step straight at the goal (a full step, or
/// the rest of the way) is offered beside EABC's best point, and taken
/// when it is inside the region and no worse. The objective is flat
/// across that point: a point turned by a small angle θ from it on the
/// step disk's rim costs only about `c1·r·θ²/2` more, so EABC's 20
/// generations leave the heading a degree or two off the goal at every
/// tick, and a unicycle turns in place to follow each change. Where nothing
/// penalises the straight step it is the exact minimiser, and EABC's
/// point is the one kept wherever it is better. The paper's planner
/// (no layer) is EABC alone.
pub fn plan_step(req: &StepRequest) -> StepResult {
    plan_step_with(req, Culling::On)
}

/// [`plan_step`] in `scratch`'s buffers, with the same result: what a
/// planner calls every tick, allocating nothing once the buffers are
/// grown.
pub fn plan_step_in(req: &StepRequest, scratch: &mut StepScratch) -> StepResult {
    fill_objective(req, Culling::On, &mut scratch.objective);
    solve_with(req, scratch, req.safe_region.is_some())
}

/// [`plan_step`] with culling chosen explicitly; both choices give the same
/// result.
///
/// Degenerate requests answer without panicking: a radius that is negative
/// or not finite is read as 0 (the robot stays put), and a position that is
/// not finite is returned unchanged with no evaluations.
pub fn plan_step_with(req: &StepRequest, culling: Culling) -> StepResult {
    solve(req, culling, req.safe_region.is_some())
}

/// EABC's own answer to `req`, without the straight step that
/// [`plan_step`] offers beside it with the safety layer: what `fleet gap`
/// measures.
pub fn eabc_step(req: &StepRequest) -> StepResult {
    solve(req, Culling::On, false)
}

/// The point a full step (or the rest of the way) straight from `position`
/// at `goal`, a hair inside the step disk (on its rim, rounding alone would
/// decide whether it is in); `None` at the goal.
pub(crate) fn straight_step(
    position: Vector2<f64>,
    goal: Vector2<f64>,
    r: f64,
) -> Option<Vector2<f64>> {
    let to_goal = goal - position;
    let distance = to_goal.norm();
    (distance > 0.0 && distance.is_finite())
        .then(|| position + to_goal * (r.min(distance) * (1.0 - 1e-9) / distance))
}

fn solve(req: &StepRequest, culling: Culling, offer_straight: bool) -> StepResult {
    let mut scratch = StepScratch::default();
    fill_objective(req, culling, &mut scratch.objective);
    solve_with(req, &mut scratch, offer_straight)
}

/// The step of `req` over the objective already in `scratch`.
fn solve_with(req: &StepRequest, scratch: &mut StepScratch, offer_straight: bool) -> StepResult {
    let r = clean_radius(req.step_radius);
    let objective = &scratch.objective;
    let Some(region) = search_region(req) else {
        return StepResult {
            target: req.position,
            terms: objective.terms(req.position),
            evaluations: 0,
        };
    };
    let region = region.as_ref();
    let mut problem = ScratchProblem { objective, region };
    let mut rng = PlannerRng::seed_from_u64(req.seed);
    let colony = optimizer::run_in(&mut scratch.colony, &mut problem, req.params, &mut rng);
    let (best, value) = (colony.best(), colony.best_value());
    let mut target = Vector2::new(best[0], best[1]);
    let mut evaluations = colony.evaluations();
    if let Some(straight) = straight_step(req.position, req.goal, r).filter(|_| offer_straight) {
        if region.contains(&[straight.x, straight.y]) {
            evaluations += 1;
            if objective.value(straight) <= value {
                target = straight;
            }
        }
    }
    // The disk's own test and nalgebra's norm could in principle round
    // differently; the promise is stated with the latter, so check it.
    if (target - req.position).norm() > r {
        target = req.position + (target - req.position) * (1.0 - 1e-12);
        if (target - req.position).norm() > r {
            target = req.position;
        }
    }
    // The optimiser only keeps points of its region; a safe region built
    // for another position would break that, so fall back to its anchor.
    if !region.contains(&[target.x, target.y]) {
        target = region.anchor();
    }
    StepResult {
        target,
        terms: objective.terms(target),
        evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn scene() -> (Vec<Vector2<f64>>, Vec<ObstacleTerm>) {
        let others = vec![
            Vector2::new(0.2, 0.1),
            Vector2::new(-0.1, 0.25),
            Vector2::new(3.0, 3.0),
            Vector2::new(-5.0, 1.0),
        ];
        let obstacles = vec![
            ObstacleTerm {
                center: Vector2::new(0.35, 0.35),
                safety: 0.3,
            },
            ObstacleTerm {
                center: Vector2::new(2.0, -1.0),
                safety: 0.35,
            },
            ObstacleTerm {
                center: Vector2::new(-3.0, -3.0),
                safety: 0.25,
            },
        ];
        (others, obstacles)
    }

    fn request<'a>(
        others: &'a [Vector2<f64>],
        obstacles: &'a [ObstacleTerm],
        params: &'a EabcParams,
        seed: u64,
    ) -> StepRequest<'a> {
        StepRequest {
            position: Vector2::new(0.0, 0.0),
            goal: Vector2::new(2.0, 2.0),
            others,
            obstacles,
            weights: Weights {
                goal: 0.4,
                obstacle: 0.3,
                robot: 0.3,
            },
            robot_safety: 0.25,
            step_radius: 0.146,
            params,
            seed,
            safe_region: None,
        }
    }

    #[test]
    fn a_free_robot_heads_straight_for_its_goal() {
        let params = EabcParams::default();
        let mut req = request(&[], &[], &params, 1);
        req.weights = Weights {
            goal: 1.0,
            obstacle: 0.0,
            robot: 0.0,
        };
        let res = plan_step(&req);
        // The best point of the disk is on the boundary towards (2, 2).
        let ideal = Vector2::new(1.0, 1.0).normalize() * 0.146;
        assert!((res.target - ideal).norm() < 0.01, "{:?}", res.target);
        assert!(res.terms.g1 < 2.0 * 2f64.sqrt() - 0.13);
        assert_eq!(res.terms.g, res.terms.g1);
        assert!(res.evaluations >= 10 + 20 * 3);
    }

    #[test]
    fn with_the_safety_layer_an_open_step_goes_exactly_straight() {
        let params = EabcParams::default();
        let layer = SafeRegion::disk(Disk::new([0.0, 0.0], 0.146).unwrap());
        let straight = Vector2::new(1.0, 1.0).normalize() * 0.146;
        let heading = |v: Vector2<f64>| v.y.atan2(v.x);
        let mut eabc_off = 0.0f64;
        for seed in 0..20 {
            let mut req = request(&[], &[], &params, seed);
            req.safe_region = Some(&layer);
            let res = plan_step(&req);
            assert!((res.target - straight).norm() < 1e-9, "{:?}", res.target);
            // EABC alone is the paper's point, a little off the heading
            // (what `fleet gap` measures), and never better.
            let alone = eabc_step(&req);
            assert!(alone.terms.g >= res.terms.g);
            eabc_off = eabc_off.max((heading(alone.target) - heading(straight)).abs());
            // Without the layer, the paper's planner is EABC alone.
            req.safe_region = None;
            assert_eq!(plan_step(&req).target, alone.target);
        }
        assert!(eabc_off > 1e-4, "{eabc_off}");
        // A straight step that the region does not hold is not taken: a
        // robot 0.25 m along the way leaves this one 0.02 m of it.
        let ahead = [crate::safety::Body::still(straight.normalize() * 0.25, 0.1)];
        let cut = SafeRegion::new(&crate::safety::SafetyInputs {
            position: Vector2::zeros(),
            radius: 0.1,
            step_radius: 0.146,
            velocity: Vector2::zeros(),
            robots: &ahead,
            obstacles: &[],
            dt: 1.0,
            margin: 0.01,
            turn_around: 0.0,
        });
        let mut req = request(&[], &[], &params, 1);
        req.safe_region = Some(&cut);
        let target = plan_step(&req).target;
        assert!(
            cut.contains_point(target) && target.norm() < 0.1,
            "{target:?}"
        );
    }

    #[test]
    fn plan_step_is_a_pure_function_of_its_request() {
        let (others, obstacles) = scene();
        let params = EabcParams::default();
        let a = plan_step(&request(&others, &obstacles, &params, 42));
        let b = plan_step(&request(&others, &obstacles, &params, 42));
        assert_eq!(a, b);
        assert_eq!(a.target.x.to_bits(), b.target.x.to_bits());
        let c = plan_step(&request(&others, &obstacles, &params, 43));
        assert_ne!(a.target, c.target);
    }

    #[test]
    fn culling_and_pre_culling_change_nothing() {
        let (others, obstacles) = scene();
        let params = EabcParams::default();
        let req = request(&others, &obstacles, &params, 7);
        let on = plan_step_with(&req, Culling::On);
        let off = plan_step_with(&req, Culling::Off);
        assert_eq!(on, off);
        // A caller that already dropped the far items gets the same answer.
        let near_others = &others[..2];
        let near_obstacles = &obstacles[..1];
        let pre = plan_step(&request(near_others, near_obstacles, &params, 7));
        assert_eq!(pre, on);
    }

    #[test]
    fn degenerate_requests_answer_without_panicking() {
        let params = EabcParams {
            population: 0,
            min_population: 0,
            max_population: 0,
            ..EabcParams::default()
        };
        let mut req = request(&[], &[], &params, 1);
        req.step_radius = f64::NAN;
        let res = plan_step(&req);
        assert_eq!(res.target, req.position);
        req.step_radius = 0.146;
        let res = plan_step(&req);
        assert!((res.target - req.position).norm() <= 0.146);
        req.position = Vector2::new(f64::INFINITY, 0.0);
        let res = plan_step(&req);
        assert_eq!((res.target, res.evaluations), (req.position, 0));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Whatever the scene, the target is inside the disk, the terms are
        /// the objective's at the target, and culling changes nothing.
        #[test]
        fn target_stays_in_the_disk(
            px in -50.0..50.0f64, py in -50.0..50.0f64,
            gx in -50.0..50.0f64, gy in -50.0..50.0f64,
            r in 0.0..1.0f64, seed: u64,
            items in proptest::collection::vec((-1.0..1.0f64, -1.0..1.0f64, 0.0..0.6f64), 0..12),
            c in (0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64),
        ) {
            let p = Vector2::new(px, py);
            let others: Vec<Vector2<f64>> = items.iter().map(|&(x, y, _)| p + Vector2::new(y, x)).collect();
            let obstacles: Vec<ObstacleTerm> = items
                .iter()
                .map(|&(x, y, s)| ObstacleTerm { center: p + Vector2::new(x, y) * 2.0, safety: s })
                .collect();
            let sum = c.0 + c.1 + c.2 + 1e-9;
            let params = EabcParams { generations: 8, ..EabcParams::default() };
            let req = StepRequest {
                position: p,
                goal: Vector2::new(gx, gy),
                others: &others,
                obstacles: &obstacles,
                weights: Weights { goal: c.0 / sum, obstacle: c.1 / sum, robot: c.2 / sum },
                robot_safety: 0.25,
                step_radius: r,
                params: &params,
                seed,
                safe_region: None,
            };
            let on = plan_step(&req);
            prop_assert!((on.target - p).norm() <= r, "{:?} from {:?}", on.target, p);
            let full = PlanningObjective::new(req.goal, req.weights, 0.25, &others, &obstacles);
            prop_assert_eq!(on.terms, full.terms(on.target));
            prop_assert_eq!(on, plan_step_with(&req, Culling::Off));
        }
    }
}
