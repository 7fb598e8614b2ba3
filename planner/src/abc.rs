//! Karaboga's standard artificial bee colony (Karaboga & Basturk 2007,
//! Karaboga & Akay 2009), the baseline the paper compares EABC against.
//!
//! A colony of `colony_size` bees tends `SN = colony_size / 2` food sources.
//! Each cycle: every employed bee changes one random coordinate of its
//! source, `v_j = x_ij + phi (x_ij - x_kj)`, `phi ~ U[-1,1)`, `k != i`
//! uniform, and keeps it greedily; SN onlookers pick sources by roulette on
//! `f = 1/(1+g)` and do the same; a source not improved for more than
//! `limit` trials is abandoned and its bee scouts a random point (at most
//! one per cycle).

use crate::optimizer::{Problem, Region};
use rand::Rng;

/// Standard-ABC parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct AbcParams {
    /// Colony size (employed + onlooker bees). The paper's baselines use 20,
    /// so 10 food sources.
    pub colony_size: usize,
    /// Cycles (the paper's "generations").
    pub cycles: usize,
    /// Abandonment limit; `None` means Karaboga & Akay's standard
    /// `SN * D`.
    pub limit: Option<u64>,
}

impl Default for AbcParams {
    fn default() -> Self {
        Self {
            colony_size: 20,
            cycles: 1000,
            limit: None,
        }
    }
}

/// What one ABC run returns.
#[derive(Clone, Debug, PartialEq)]
pub struct AbcOutcome {
    /// The best point found.
    pub best: Vec<f64>,
    /// Its value.
    pub value: f64,
    /// Objective evaluations used.
    pub evaluations: u64,
}

fn fitness(g: f64) -> f64 {
    if g >= 0.0 {
        1.0 / (1.0 + g)
    } else {
        1.0 + g.abs()
    }
}

struct Sources {
    dim: usize,
    xs: Vec<f64>,
    gs: Vec<f64>,
    trials: Vec<u64>,
    trial: Vec<f64>,
    best_x: Vec<f64>,
    best_g: f64,
    evaluations: u64,
}

impl Sources {
    fn eval<P: Problem>(&mut self, problem: &mut P, slot: Option<usize>) -> f64 {
        self.evaluations += 1;
        let x = match slot {
            Some(i) => &self.xs[i * self.dim..(i + 1) * self.dim],
            None => &self.trial[..],
        };
        let g = problem.evaluate(x);
        if g.is_nan() {
            f64::INFINITY
        } else {
            g
        }
    }

    fn memorize(&mut self, i: usize) {
        if self.gs[i] < self.best_g {
            self.best_g = self.gs[i];
            self.best_x
                .copy_from_slice(&self.xs[i * self.dim..(i + 1) * self.dim]);
        }
    }

    fn scout<P: Problem, R: Rng + ?Sized>(&mut self, problem: &mut P, rng: &mut R, i: usize) {
        let d = self.dim;
        problem
            .region()
            .sample(rng, &mut self.xs[i * d..(i + 1) * d]);
        self.gs[i] = self.eval(problem, Some(i));
        self.trials[i] = 0;
        self.memorize(i);
    }

    /// One neighbourhood move of source `i`. Greedy selection compares g
    /// itself rather than Karaboga's fitness `1/(1+g)`, which is the same
    /// order but does not lose every difference below 1e-16 to rounding.
    fn search<P: Problem, R: Rng + ?Sized>(&mut self, problem: &mut P, rng: &mut R, i: usize) {
        let (n, d) = (self.gs.len(), self.dim);
        let j = rng.gen_range(0..d);
        let mut k = rng.gen_range(0..n - 1);
        if k >= i {
            k += 1;
        }
        let phi = rng.gen::<f64>() * 2.0 - 1.0;
        self.trial.copy_from_slice(&self.xs[i * d..(i + 1) * d]);
        let xij = self.xs[i * d + j];
        self.trial[j] = xij + phi * (xij - self.xs[k * d + j]);
        problem.region().project(&mut self.trial);
        let g = self.eval(problem, None);
        if g < self.gs[i] {
            self.xs[i * d..(i + 1) * d].copy_from_slice(&self.trial);
            self.gs[i] = g;
            self.trials[i] = 0;
            self.memorize(i);
        } else {
            self.trials[i] += 1;
        }
    }
}

/// Runs standard ABC. The colony is at least 4 bees (2 sources) so every
/// source has a partner.
pub fn run<P: Problem, R: Rng + ?Sized>(
    problem: &mut P,
    params: &AbcParams,
    rng: &mut R,
) -> AbcOutcome {
    let dim = problem.region().dim();
    let sn = (params.colony_size / 2).max(2);
    let limit = params.limit.unwrap_or((sn * dim) as u64);
    let mut s = Sources {
        dim,
        xs: vec![0.0; sn * dim],
        gs: vec![f64::INFINITY; sn],
        trials: vec![0; sn],
        trial: vec![0.0; dim],
        best_x: vec![0.0; dim],
        best_g: f64::INFINITY,
        evaluations: 0,
    };
    for i in 0..sn {
        s.scout(problem, rng, i);
    }
    if s.best_g == f64::INFINITY {
        s.best_x.copy_from_slice(&s.xs[..dim]);
    }
    let mut fit = vec![0.0; sn];
    for _ in 0..params.cycles {
        for i in 0..sn {
            s.search(problem, rng, i);
        }
        for (f, &g) in fit.iter_mut().zip(&s.gs) {
            *f = fitness(g);
        }
        let total: f64 = fit.iter().sum();
        for _ in 0..sn {
            let i = if total > 0.0 && total.is_finite() {
                let u = rng.gen::<f64>() * total;
                let mut acc = 0.0;
                fit.iter()
                    .position(|f| {
                        acc += f;
                        u < acc
                    })
                    .unwrap_or(sn - 1)
            } else {
                rng.gen_range(0..sn)
            };
            s.search(problem, rng, i);
        }
        let (worst, &t) = s
            .trials
            .iter()
            .enumerate()
            .max_by_key(|&(_, t)| *t)
            .expect("sn >= 2");
        if t > limit {
            s.scout(problem, rng, worst);
        }
    }
    AbcOutcome {
        best: s.best_x,
        value: s.best_g,
        evaluations: s.evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::functions::{FunctionProblem, TestFunction};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn counts_evaluations_and_converges_on_the_sphere() {
        let mut p = FunctionProblem::new(TestFunction::F1, 5, 0);
        let params = AbcParams {
            cycles: 200,
            ..AbcParams::default()
        };
        let out = run(&mut p, &params, &mut ChaCha8Rng::seed_from_u64(3));
        // 10 initial + 20 per cycle + at most one scout per cycle.
        assert!((10 + 200 * 20..=10 + 200 * 21).contains(&out.evaluations));
        assert!(out.value < 1e-3, "{}", out.value);
        assert!(p.region().contains(&out.best));
        let again = run(
            &mut FunctionProblem::new(TestFunction::F1, 5, 0),
            &params,
            &mut ChaCha8Rng::seed_from_u64(3),
        );
        assert_eq!(out, again);
    }

    #[test]
    fn the_limit_triggers_scouts() {
        // A flat function never improves, so with limit 0 every cycle scouts.
        struct Flat(crate::optimizer::BoxRegion);
        impl Problem for Flat {
            type Region = crate::optimizer::BoxRegion;
            fn region(&self) -> &Self::Region {
                &self.0
            }
            fn evaluate(&mut self, _: &[f64]) -> f64 {
                1.0
            }
        }
        let mut flat = Flat(crate::optimizer::BoxRegion::cube(2, 0.0, 1.0).unwrap());
        let params = AbcParams {
            colony_size: 20,
            cycles: 50,
            limit: Some(0),
        };
        let out = run(&mut flat, &params, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(out.evaluations, 10 + 50 * 21);
        let params = AbcParams {
            limit: Some(1_000_000),
            ..params
        };
        let out = run(&mut flat, &params, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(out.evaluations, 10 + 50 * 20);
    }
}
