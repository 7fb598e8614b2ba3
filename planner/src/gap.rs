//! How close one planning step came to the best point of its search region
//! (issue 16, `fleet gap`): an exact reference minimiser of the step's
//! objective over its region, and the same problem given to EABC (at any
//! number of generations), to standard ABC and to random search, the last
//! two at EABC's own number of evaluations.
//!
//! The reference is exact in the sense that matters here: far finer than
//! any optimiser's answer. The region is the step disk cut by the safety
//! layer's half-planes (convex), and g is smooth inside it except on the
//! security circles of the penalty terms, where its slope jumps. A minimum
//! is therefore inside the region (found by a grid and a pattern search),
//! or on one of a few curves: the disk's circle, a cut's chord, a security
//! circle (found by dense sampling and golden-section search along each),
//! or at an end of one (found by bisection on where the curve leaves the
//! region).

use crate::abc::{self, AbcParams};
use crate::objective::PlanningObjective;
use crate::optimizer::{PlannerRng, Problem, Region};
use crate::safety::SafeRegion;
use crate::step::{eabc_step, OwnedStep, StepProblem};
use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use std::f64::consts::TAU;

/// How finely the reference looks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Resolution {
    /// Points per side of the square grid over the step disk.
    pub grid: usize,
    /// Samples along each curve (the disk's circle, each cut's chord, each
    /// security circle) before golden-section refinement.
    pub curve: usize,
}

impl Default for Resolution {
    /// 201 × 201 (1.46 mm apart at the paper's r = 0.146 m) and 2048 per
    /// curve (0.45 mm along the disk's circle).
    fn default() -> Self {
        Self {
            grid: 201,
            curve: 2048,
        }
    }
}

/// A point of the region and g there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Minimum {
    pub point: Vector2<f64>,
    pub value: f64,
}

/// One optimiser's answer: g at its point and the evaluations it used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attempt {
    pub value: f64,
    pub evaluations: u64,
}

/// One step compared.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// g* as the reference found it.
    pub reference: f64,
    /// The smallest g* used as the denominator of a relative gap: c1 · r,
    /// the change of the goal term over one whole step (so that a step
    /// whose best point is the goal itself, g* = 0, still has a scale).
    pub scale: f64,
    /// EABC at each number of generations asked for, in order.
    pub eabc: Vec<Attempt>,
    /// Standard ABC (colony 20) stopped at the first entry of `eabc`'s
    /// evaluation count.
    pub abc: Attempt,
    /// Uniform random points of the region, as many.
    pub random: Attempt,
    /// The lowest g seen by anyone: the reference, or an optimiser's
    /// point below it. Gaps are measured from here.
    pub best: f64,
}

impl Comparison {
    /// `(g − g*) / max(|g*|, c1 r)`, never negative.
    pub fn relative_gap(&self, value: f64) -> f64 {
        (value - self.best).max(0.0) / self.best.abs().max(self.scale)
    }

    /// Whether an optimiser found a point lower than the reference by more
    /// than rounding (1e-9 relative): the reference missed the minimum.
    pub fn reference_missed(&self) -> bool {
        (self.reference - self.best) / self.best.abs().max(self.scale) > 1e-9
    }
}

/// Compares EABC (at each of `generations`, the step's own parameters
/// otherwise), ABC and random search with the reference on one step.
/// `generations` must not be empty. Deterministic: the seeds come from the
/// step's. `None` for a step with nothing to measure: a step radius of 0
/// (or a position that is not finite) leaves one point, where every
/// optimiser is exact by construction.
pub fn compare(
    step: &OwnedStep,
    generations: &[usize],
    resolution: Resolution,
) -> Option<Comparison> {
    assert!(
        !generations.is_empty(),
        "at least one number of generations"
    );
    let request = step.request();
    let problem = StepProblem::of(&request).filter(|p| p.search_region().radius() > 0.0)?;
    let reference = reference_minimum(&problem, resolution);
    let eabc: Vec<Attempt> = generations
        .iter()
        .map(|&g| {
            let params = crate::EabcParams {
                generations: g,
                ..step.params.clone()
            };
            let result = eabc_step(&crate::StepRequest {
                params: &params,
                ..request
            });
            Attempt {
                value: problem.objective().value(result.target),
                evaluations: result.evaluations,
            }
        })
        .collect();
    let budget = eabc[0].evaluations.max(1);
    // Other streams than the step's own, fixed by it.
    let abc = abc_at(&problem, budget, step.seed ^ 0xabc0_abc0_abc0_abc0);
    let random = random_at(&problem, budget, step.seed ^ 0x5eed_5eed_5eed_5eed);
    let scale =
        (problem.objective().weights().goal.abs() * problem.search_region().radius()).max(1e-12);
    let best = eabc
        .iter()
        .chain([&abc, &random])
        .fold(reference.value, |m, a| m.min(a.value));
    Some(Comparison {
        reference: reference.value,
        scale,
        eabc,
        abc,
        random,
        best,
    })
}

/// A problem that remembers the lowest value among its first `budget`
/// evaluations: an optimiser stopped exactly at the budget, whatever its
/// own loop structure.
struct Budgeted<'a> {
    problem: &'a StepProblem,
    budget: u64,
    used: u64,
    best: f64,
}

impl Problem for Budgeted<'_> {
    type Region = SafeRegion;
    fn region(&self) -> &SafeRegion {
        self.problem.search_region()
    }
    fn evaluate(&mut self, x: &[f64]) -> f64 {
        let v = self.problem.objective().value(Vector2::new(x[0], x[1]));
        self.used += 1;
        if self.used <= self.budget && v < self.best {
            self.best = v;
        }
        v
    }
}

/// Standard ABC (colony 20, limit SN·D) stopped after `budget` evaluations.
fn abc_at(problem: &StepProblem, budget: u64, seed: u64) -> Attempt {
    let mut budgeted = Budgeted {
        problem,
        budget,
        used: 0,
        best: f64::INFINITY,
    };
    let params = AbcParams {
        colony_size: 20,
        // A cycle takes at least 20 evaluations: enough cycles to spend it.
        cycles: (budget / 20 + 2) as usize,
        limit: None,
    };
    abc::run(&mut budgeted, &params, &mut PlannerRng::seed_from_u64(seed));
    Attempt {
        value: budgeted.best,
        evaluations: budgeted.used.min(budget),
    }
}

/// The best of `budget` points drawn uniformly (by area) from the region.
fn random_at(problem: &StepProblem, budget: u64, seed: u64) -> Attempt {
    let region = problem.search_region();
    let (c, r) = (region.center(), region.radius());
    let mut rng = PlannerRng::seed_from_u64(seed);
    let mut best = f64::INFINITY;
    for _ in 0..budget {
        let mut x = None;
        // Uniform in the disk, kept if in the region; a sliver of a region
        // falls back on the region's own draw after a few misses.
        for _ in 0..64 {
            let (t, u) = (rng.gen::<f64>() * TAU, rng.gen::<f64>().sqrt());
            let y = c + Vector2::new(t.cos(), t.sin()) * (u * r);
            if region.contains_point(y) {
                x = Some(y);
                break;
            }
        }
        let x = x.unwrap_or_else(|| {
            let mut out = [0.0; 2];
            region.sample(&mut rng, &mut out);
            Vector2::new(out[0], out[1])
        });
        best = best.min(problem.objective().value(x));
    }
    Attempt {
        value: best,
        evaluations: budget,
    }
}

/// The minimum of the step's g over its region, to far below any
/// optimiser's error (see the module's comment for the method).
pub fn reference_minimum(problem: &StepProblem, resolution: Resolution) -> Minimum {
    let region = problem.search_region();
    let mut search = Search {
        objective: problem.objective(),
        region,
        best: Minimum {
            point: region.anchor(),
            value: f64::INFINITY,
        },
    };
    search.offer(region.anchor());
    let r = region.radius();
    if r <= 0.0 {
        return search.best;
    }
    let spacing = search.grid(resolution.grid.max(2));
    for curve in curves(problem) {
        search.along(&curve, resolution.curve.max(8));
    }
    // A minimum on a curve can still slide into the interior downhill.
    let best = search.best.point;
    search.pattern(best, spacing);
    search.best
}

struct Search<'a> {
    objective: &'a PlanningObjective,
    region: &'a SafeRegion,
    best: Minimum,
}

/// Where a candidate may be refined along.
enum Curve {
    /// The whole circle, parameter t in [0, 1) once round.
    Circle { center: Vector2<f64>, radius: f64 },
    /// The segment from `a` (t = 0) to `b` (t = 1).
    Segment { a: Vector2<f64>, b: Vector2<f64> },
}

impl Curve {
    fn at(&self, t: f64) -> Vector2<f64> {
        match *self {
            Curve::Circle { center, radius } => {
                center + Vector2::new((TAU * t).cos(), (TAU * t).sin()) * radius
            }
            Curve::Segment { a, b } => a + (b - a) * t,
        }
    }
}

/// The curves a constrained or kinked minimum lies on.
fn curves(problem: &StepProblem) -> Vec<Curve> {
    let region = problem.search_region();
    let objective = problem.objective();
    let (c, r) = (region.center(), region.radius());
    // A hair inside each boundary, so that rounding keeps the points in.
    let inside = 1e-12 * r;
    let mut curves = vec![Curve::Circle {
        center: c,
        radius: r - inside,
    }];
    for h in region.planes() {
        let offset = h.offset - inside;
        if offset.abs() < r {
            let half = (r * r - offset * offset).sqrt();
            let along = Vector2::new(-h.normal.y, h.normal.x);
            let foot = c + h.normal * offset;
            curves.push(Curve::Segment {
                a: foot - along * half,
                b: foot + along * half,
            });
        }
    }
    let w = objective.weights();
    if w.obstacle != 0.0 {
        curves.extend(objective.obstacles().iter().map(|o| Curve::Circle {
            center: o.center,
            radius: o.safety,
        }));
    }
    if w.robot != 0.0 {
        curves.extend(objective.robots().iter().map(|&center| Curve::Circle {
            center,
            radius: objective.robot_safety(),
        }));
    }
    curves
        .into_iter()
        .filter(|curve| match *curve {
            // Only circles that reach the disk matter.
            Curve::Circle { center, radius } => {
                radius > 0.0
                    && (center - c).norm() <= r + radius
                    && (center - c).norm() + r >= radius
            }
            Curve::Segment { .. } => true,
        })
        .collect()
}

impl Search<'_> {
    /// g at `x`, or +inf outside the region.
    fn value(&self, x: Vector2<f64>) -> f64 {
        if self.region.contains_point(x) {
            self.objective.value(x)
        } else {
            f64::INFINITY
        }
    }

    fn offer(&mut self, x: Vector2<f64>) -> f64 {
        let v = self.value(x);
        if v < self.best.value {
            self.best = Minimum { point: x, value: v };
        }
        v
    }

    /// A `side` × `side` grid over the disk's square; the lowest local
    /// minima are refined by pattern search. Returns the grid's spacing.
    fn grid(&mut self, side: usize) -> f64 {
        let (c, r) = (self.region.center(), self.region.radius());
        let h = 2.0 * r / (side - 1) as f64;
        let at = |i: usize, j: usize| c + Vector2::new(-r + i as f64 * h, -r + j as f64 * h);
        let values: Vec<f64> = (0..side * side)
            .map(|k| self.offer(at(k / side, k % side)))
            .collect();
        let v = |i: isize, j: isize| {
            if i < 0 || j < 0 || i >= side as isize || j >= side as isize {
                f64::INFINITY
            } else {
                values[i as usize * side + j as usize]
            }
        };
        let mut minima: Vec<(f64, usize, usize)> = Vec::new();
        for i in 0..side as isize {
            for j in 0..side as isize {
                let here = v(i, j);
                let lowest = here.is_finite()
                    && (-1..=1)
                        .flat_map(|di| (-1..=1).map(move |dj| (di, dj)))
                        .all(|(di, dj)| here <= v(i + di, j + dj));
                if lowest {
                    minima.push((here, i as usize, j as usize));
                }
            }
        }
        minima.sort_by(|a, b| a.0.total_cmp(&b.0));
        for &(_, i, j) in minima.iter().take(8) {
            self.pattern(at(i, j), h);
        }
        h
    }

    /// Compass search in 16 directions from `start`, halving the step from
    /// `step` down to a billionth of a micrometre.
    fn pattern(&mut self, start: Vector2<f64>, step: f64) {
        let directions: [Vector2<f64>; 16] = std::array::from_fn(|k| {
            let a = TAU * k as f64 / 16.0;
            Vector2::new(a.cos(), a.sin())
        });
        let (mut x, mut v) = (start, self.value(start));
        if !v.is_finite() {
            return;
        }
        let mut h = step;
        let floor = 1e-15 * self.region.radius().max(start.norm());
        let mut moves = 0;
        while h > floor && moves < 100_000 {
            moves += 1;
            let best = directions
                .iter()
                .map(|d| {
                    let y = x + d * h;
                    (self.value(y), y)
                })
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .expect("16 directions");
            if best.0 < v {
                (v, x) = best;
            } else {
                h *= 0.5;
            }
        }
        self.offer(x);
    }

    /// Samples `curve` at `samples` points, refines the lowest local
    /// minima by golden section, and finds where the curve leaves the
    /// region (a vertex) by bisection.
    fn along(&mut self, curve: &Curve, samples: usize) {
        let closed = matches!(curve, Curve::Circle { .. });
        let n = if closed { samples } else { samples + 1 };
        let t_of = |k: usize| k as f64 / samples as f64;
        let values: Vec<f64> = (0..n).map(|k| self.offer(curve.at(t_of(k)))).collect();
        let neighbour = |k: usize, forward: bool| -> Option<usize> {
            match (forward, closed) {
                (true, true) => Some((k + 1) % n),
                (false, true) => Some((k + n - 1) % n),
                (true, false) => (k + 1 < n).then_some(k + 1),
                (false, false) => k.checked_sub(1),
            }
        };
        let mut minima: Vec<(f64, usize)> = (0..n)
            .filter(|&k| {
                values[k].is_finite()
                    && [true, false]
                        .iter()
                        .all(|&f| neighbour(k, f).is_none_or(|m| values[k] <= values[m]))
            })
            .map(|k| (values[k], k))
            .collect();
        minima.sort_by(|a, b| a.0.total_cmp(&b.0));
        let step = 1.0 / samples as f64;
        for &(_, k) in minima.iter().take(4) {
            let t = t_of(k);
            self.golden(curve, t - step, t + step);
        }
        // Ends of the curve's part inside the region.
        for k in 0..n {
            let Some(m) = neighbour(k, true) else {
                continue;
            };
            let (a, b) = (values[k].is_finite(), values[m].is_finite());
            if a != b {
                let (mut inside, mut outside) = if a {
                    (t_of(k), t_of(k) + step)
                } else {
                    (t_of(k) + step, t_of(k))
                };
                for _ in 0..64 {
                    let mid = 0.5 * (inside + outside);
                    if self.value(curve.at(mid)).is_finite() {
                        inside = mid;
                    } else {
                        outside = mid;
                    }
                }
                self.offer(curve.at(inside));
            }
        }
    }

    /// Golden-section search for the lowest g along `curve` on [lo, hi].
    fn golden(&mut self, curve: &Curve, mut lo: f64, mut hi: f64) {
        const INV_PHI: f64 = 0.618_033_988_749_894_8;
        let mut x1 = hi - INV_PHI * (hi - lo);
        let mut x2 = lo + INV_PHI * (hi - lo);
        let (mut f1, mut f2) = (self.offer(curve.at(x1)), self.offer(curve.at(x2)));
        for _ in 0..200 {
            if hi - lo < 1e-16 {
                break;
            }
            if f1 <= f2 {
                hi = x2;
                (x2, f2) = (x1, f1);
                x1 = hi - INV_PHI * (hi - lo);
                f1 = self.offer(curve.at(x1));
            } else {
                lo = x1;
                (x1, f1) = (x2, f2);
                x2 = lo + INV_PHI * (hi - lo);
                f2 = self.offer(curve.at(x2));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objective::{ObstacleTerm, Weights};
    use crate::EabcParams;

    fn step(
        goal: Vector2<f64>,
        obstacles: Vec<ObstacleTerm>,
        others: Vec<Vector2<f64>>,
    ) -> OwnedStep {
        OwnedStep {
            position: Vector2::new(0.0, 0.0),
            goal,
            others,
            obstacles,
            weights: Weights {
                goal: 0.4,
                obstacle: 0.3,
                robot: 0.3,
            },
            robot_safety: 0.25,
            step_radius: 0.146,
            params: EabcParams::default(),
            seed: 3,
            safe_region: None,
        }
    }

    fn reference(s: &OwnedStep) -> Minimum {
        reference_minimum(
            &StepProblem::of(&s.request()).unwrap(),
            Resolution::default(),
        )
    }

    #[test]
    fn a_free_step_is_the_boundary_point_towards_the_goal() {
        let s = step(Vector2::new(3.0, 4.0), vec![], vec![]);
        let m = reference(&s);
        let ideal = Vector2::new(0.6, 0.8) * 0.146;
        assert!((m.point - ideal).norm() < 1e-9, "{:?}", m.point);
        assert!((m.value - 0.4 * (5.0 - 0.146)).abs() < 1e-10, "{}", m.value);
    }

    #[test]
    fn a_goal_inside_the_disk_is_reached_exactly() {
        let s = step(Vector2::new(0.05, -0.03), vec![], vec![]);
        let m = reference(&s);
        assert!(m.value < 1e-12, "{}", m.value);
    }

    #[test]
    fn a_minimum_on_a_security_circle_is_found() {
        // The goal is straight through an obstacle's security circle, whose
        // penalty slope (c2 / d^2 ~ 12) beats the goal's pull (0.4): the
        // best point is where the line to the goal meets the circle, or
        // beside it; either way on the circle and below every grid point.
        let obstacle = ObstacleTerm {
            center: Vector2::new(0.25, 0.0),
            safety: 0.2,
        };
        let s = step(Vector2::new(5.0, 0.0), vec![obstacle], vec![]);
        let problem = StepProblem::of(&s.request()).unwrap();
        let m = reference_minimum(&problem, Resolution::default());
        let d = (m.point - obstacle.center).norm();
        assert!((d - 0.2).abs() < 1e-9, "on the circle: d = {d}");
        let coarse = reference_minimum(
            &problem,
            Resolution {
                grid: 201,
                curve: 8,
            },
        );
        assert!(m.value <= coarse.value);
    }

    #[test]
    fn a_cut_region_puts_the_minimum_on_the_cut() {
        // A robot ahead: the safety layer's plane at x <= 0.05 holds the
        // step to the chord, and the best point is its middle.
        let others = vec![Vector2::new(0.6, 0.0)];
        let mut s = step(Vector2::new(5.0, 0.0), vec![], others.clone());
        let body = crate::safety::Body::still(others[0], 0.15);
        s.safe_region = Some(SafeRegion::new(&crate::safety::SafetyInputs {
            position: s.position,
            radius: 0.15,
            step_radius: 0.146,
            robots: &[body],
            obstacles: &[],
            dt: 1.0,
            margin: 0.2,
            turn_around: 0.0,
            velocity: Vector2::zeros(),
        }));
        let region = s.safe_region.as_ref().unwrap();
        assert_eq!(region.planes().len(), 1, "one cut");
        let m = reference(&s);
        let cut = region.planes()[0].offset;
        assert!(
            (m.point.x - cut).abs() < 1e-9 && m.point.y.abs() < 1e-6,
            "{:?} cut {cut}",
            m.point
        );
    }

    #[test]
    fn no_optimiser_beats_the_reference_on_cluttered_steps() {
        let mut rng = PlannerRng::seed_from_u64(11);
        for case in 0..40 {
            let obstacles = (0..4)
                .map(|_| ObstacleTerm {
                    center: Vector2::new(rng.gen_range(-0.5..0.5), rng.gen_range(-0.5..0.5)),
                    safety: rng.gen_range(0.1..0.4),
                })
                .collect();
            let others = (0..3)
                .map(|_| Vector2::new(rng.gen_range(-0.4..0.4), rng.gen_range(-0.4..0.4)))
                .collect();
            let goal = Vector2::new(rng.gen_range(-3.0..3.0), rng.gen_range(-3.0..3.0));
            let mut s = step(goal, obstacles, others);
            s.seed = case;
            let c = compare(&s, &[20, 2000], Resolution::default()).unwrap();
            assert!(!c.reference_missed(), "case {case}: {c:?}");
            // With a hundred times the generations EABC gets there too.
            assert!(c.relative_gap(c.eabc[1].value) < 1e-3, "case {case}: {c:?}");
            assert!(c.abc.evaluations == c.eabc[0].evaluations);
            assert_eq!(c.random.evaluations, c.eabc[0].evaluations);
        }
    }

    #[test]
    fn comparisons_are_reproducible() {
        let s = step(
            Vector2::new(2.0, 1.0),
            vec![ObstacleTerm {
                center: Vector2::new(0.1, 0.1),
                safety: 0.3,
            }],
            vec![Vector2::new(-0.1, 0.2)],
        );
        let a = compare(&s, &[20], Resolution::default());
        assert!(a.is_some());
        assert_eq!(a, compare(&s, &[20], Resolution::default()));
    }
}
