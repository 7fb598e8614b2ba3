//! The twelve benchmark functions of the paper's Table 1 (SPEC §3), their
//! domains and optima, and a [`Problem`] wrapper for them.
//!
//! Definitions follow the standard forms (Yao, Liu & Lin 1999) that the
//! paper cites as [33]; the paper's own table is garbled in our copy.

use crate::optimizer::{BoxRegion, PlannerRng, Problem};
use rand::{Rng, SeedableRng};
use std::f64::consts::{E, PI, TAU};
use std::fmt;
use std::str::FromStr;

/// One of f1..f12.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TestFunction {
    /// Sphere.
    F1,
    /// Schwefel 2.22.
    F2,
    /// Schwefel 1.2.
    F3,
    /// Schwefel 2.21.
    F4,
    /// Rosenbrock.
    F5,
    /// Step.
    F6,
    /// Quartic with uniform noise in [0, 1).
    F7,
    /// Rastrigin.
    F8,
    /// Ackley.
    F9,
    /// Griewank.
    F10,
    /// Generalised penalised function (Yao's f13, `u(x, 5, 100, 4)`).
    F11,
    /// Shekel's Foxholes (always 2-D).
    F12,
}

impl TestFunction {
    /// All twelve, in order.
    pub const ALL: [TestFunction; 12] = [
        Self::F1,
        Self::F2,
        Self::F3,
        Self::F4,
        Self::F5,
        Self::F6,
        Self::F7,
        Self::F8,
        Self::F9,
        Self::F10,
        Self::F11,
        Self::F12,
    ];

    /// "f1".."f12".
    pub fn id(self) -> &'static str {
        [
            "f1", "f2", "f3", "f4", "f5", "f6", "f7", "f8", "f9", "f10", "f11", "f12",
        ][self.index()]
    }

    /// 0 for f1 .. 11 for f12.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The function's usual name.
    pub fn name(self) -> &'static str {
        [
            "Sphere",
            "Schwefel 2.22",
            "Schwefel 1.2",
            "Schwefel 2.21",
            "Rosenbrock",
            "Step",
            "Quartic with noise",
            "Rastrigin",
            "Ackley",
            "Griewank",
            "Generalised penalised",
            "Shekel's Foxholes",
        ][self.index()]
    }

    /// The domain `[lo, hi]` of every coordinate.
    pub fn domain(self) -> (f64, f64) {
        match self {
            Self::F1 | Self::F3 | Self::F4 | Self::F6 => (-100.0, 100.0),
            Self::F2 => (-10.0, 10.0),
            Self::F5 => (-30.0, 30.0),
            Self::F7 => (-1.28, 1.28),
            Self::F8 => (-5.12, 5.12),
            Self::F9 => (-32.0, 32.0),
            Self::F10 => (-600.0, 600.0),
            Self::F11 => (-50.0, 50.0),
            Self::F12 => (-65.536, 65.536),
        }
    }

    /// The global minimum (0.998004 for f12, 0 otherwise; f7's is 0 without
    /// its noise).
    pub fn optimum(self) -> f64 {
        if self == Self::F12 {
            0.998_003_837_794_449_3
        } else {
            0.0
        }
    }

    /// The dimension actually used when `requested` is asked for: f12 is
    /// defined in 2-D only.
    pub fn dim_for(self, requested: usize) -> usize {
        if self == Self::F12 {
            2
        } else {
            requested
        }
    }

    /// The value at `x`. `noise` supplies f7's `random[0, 1)` term and is not
    /// touched by the other functions.
    pub fn evaluate<R: Rng + ?Sized>(self, x: &[f64], noise: &mut R) -> f64 {
        let d = x.len() as f64;
        match self {
            Self::F1 => x.iter().map(|v| v * v).sum(),
            Self::F2 => {
                x.iter().map(|v| v.abs()).sum::<f64>() + x.iter().map(|v| v.abs()).product::<f64>()
            }
            Self::F3 => {
                let mut prefix = 0.0;
                let mut sum = 0.0;
                for v in x {
                    prefix += v;
                    sum += prefix * prefix;
                }
                sum
            }
            Self::F4 => x.iter().fold(0.0, |m: f64, v| m.max(v.abs())),
            Self::F5 => x
                .windows(2)
                .map(|w| {
                    let a = w[1] - w[0] * w[0];
                    let b = w[0] - 1.0;
                    100.0 * a * a + b * b
                })
                .sum(),
            Self::F6 => x
                .iter()
                .map(|v| {
                    let s = (v + 0.5).floor();
                    s * s
                })
                .sum(),
            Self::F7 => {
                x.iter()
                    .enumerate()
                    .map(|(i, v)| (i + 1) as f64 * v.powi(4))
                    .sum::<f64>()
                    + noise.gen::<f64>()
            }
            Self::F8 => x
                .iter()
                .map(|v| v * v - 10.0 * (TAU * v).cos() + 10.0)
                .sum(),
            Self::F9 => {
                let sq = x.iter().map(|v| v * v).sum::<f64>() / d;
                let cs = x.iter().map(|v| (TAU * v).cos()).sum::<f64>() / d;
                -20.0 * (-0.2 * sq.sqrt()).exp() - cs.exp() + 20.0 + E
            }
            Self::F10 => {
                let sq = x.iter().map(|v| v * v).sum::<f64>() / 4000.0;
                let pr = x
                    .iter()
                    .enumerate()
                    .map(|(i, v)| (v / ((i + 1) as f64).sqrt()).cos())
                    .product::<f64>();
                sq - pr + 1.0
            }
            Self::F11 => {
                let n = x.len();
                if n == 0 {
                    return 0.0;
                }
                let s3 = |v: f64| (3.0 * PI * v).sin().powi(2);
                let mut inner = s3(x[0]);
                for i in 0..n - 1 {
                    inner += (x[i] - 1.0).powi(2) * (1.0 + s3(x[i + 1]));
                }
                inner += (x[n - 1] - 1.0).powi(2) * (1.0 + (TAU * x[n - 1]).sin().powi(2));
                0.1 * inner + x.iter().map(|&v| penalty_u(v, 5.0, 100.0, 4)).sum::<f64>()
            }
            Self::F12 => {
                let mut s = 1.0 / 500.0;
                for j in 0..25 {
                    let a0 = FOXHOLE_STEPS[j % 5];
                    let a1 = FOXHOLE_STEPS[j / 5];
                    let t = (x[0] - a0).powi(6) + x.get(1).map_or(0.0, |y| (y - a1).powi(6));
                    s += 1.0 / ((j + 1) as f64 + t);
                }
                1.0 / s
            }
        }
    }
}

/// The foxhole grid's coordinates; hole `j` sits at
/// `(STEPS[j % 5], STEPS[j / 5])`.
const FOXHOLE_STEPS: [f64; 5] = [-32.0, -16.0, 0.0, 16.0, 32.0];

/// The penalty `u(x, a, k, m)` of the generalised penalised functions.
pub fn penalty_u(x: f64, a: f64, k: f64, m: i32) -> f64 {
    if x > a {
        k * (x - a).powi(m)
    } else if x < -a {
        k * (-x - a).powi(m)
    } else {
        0.0
    }
}

impl fmt::Display for TestFunction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.id())
    }
}

/// Why a function name was not understood.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
#[error("unknown test function {0:?}: expected f1..f12")]
pub struct TestFunctionParseError(pub String);

impl FromStr for TestFunction {
    type Err = TestFunctionParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|f| f.id().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| TestFunctionParseError(s.to_string()))
    }
}

/// A test function on its box domain, with its own seeded noise stream so
/// that f7 is reproducible.
#[derive(Clone, Debug)]
pub struct FunctionProblem {
    function: TestFunction,
    region: BoxRegion,
    noise: PlannerRng,
}

impl FunctionProblem {
    /// `function` in `dim` dimensions (f12 ignores `dim` and is 2-D); `dim`
    /// 0 is read as 1. `noise_seed` seeds f7's noise.
    pub fn new(function: TestFunction, dim: usize, noise_seed: u64) -> Self {
        let (lo, hi) = function.domain();
        let dim = function.dim_for(dim).max(1);
        Self {
            function,
            region: BoxRegion::cube(dim, lo, hi).expect("static domains are valid"),
            noise: PlannerRng::seed_from_u64(noise_seed),
        }
    }

    /// The function.
    pub fn function(&self) -> TestFunction {
        self.function
    }
}

impl Problem for FunctionProblem {
    type Region = BoxRegion;
    fn region(&self) -> &BoxRegion {
        &self.region
    }
    fn evaluate(&mut self, x: &[f64]) -> f64 {
        self.function.evaluate(x, &mut self.noise)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::ChaCha8Rng;

    fn at(f: TestFunction, x: &[f64]) -> f64 {
        f.evaluate(x, &mut ChaCha8Rng::seed_from_u64(0))
    }

    #[test]
    fn optima_are_where_the_literature_puts_them() {
        let zero = [0.0; 10];
        let one = [1.0; 10];
        for f in TestFunction::ALL {
            let v = match f {
                TestFunction::F5 | TestFunction::F11 => at(f, &one),
                TestFunction::F7 => at(f, &zero), // noise only
                TestFunction::F12 => at(f, &[-32.0, -32.0]),
                _ => at(f, &zero),
            };
            match f {
                TestFunction::F7 => assert!((0.0..1.0).contains(&v)),
                TestFunction::F12 => assert!((v - f.optimum()).abs() < 1e-6, "{v}"),
                _ => assert!(v.abs() < 1e-12, "{f}: {v}"),
            }
        }
    }

    #[test]
    fn known_values_away_from_the_optimum() {
        let x = [1.0, -2.0, 3.0];
        assert_eq!(at(TestFunction::F1, &x), 14.0);
        assert_eq!(at(TestFunction::F2, &x), 6.0 + 6.0);
        assert_eq!(at(TestFunction::F3, &x), 1.0 + 1.0 + 4.0);
        assert_eq!(at(TestFunction::F4, &x), 3.0);
        assert_eq!(at(TestFunction::F5, &[0.0, 0.0]), 1.0);
        assert_eq!(at(TestFunction::F6, &[0.4, -0.6, 1.5]), 0.0 + 1.0 + 4.0);
        assert!((at(TestFunction::F8, &[0.5]) - 20.25).abs() < 1e-12);
        assert_eq!(penalty_u(6.0, 5.0, 100.0, 4), 100.0);
        assert_eq!(penalty_u(-7.0, 5.0, 100.0, 4), 1600.0);
        assert_eq!(penalty_u(4.0, 5.0, 100.0, 4), 0.0);
    }

    #[test]
    fn f7_noise_comes_from_the_seeded_stream() {
        let mut a = FunctionProblem::new(TestFunction::F7, 10, 5);
        let mut b = FunctionProblem::new(TestFunction::F7, 10, 5);
        let mut c = FunctionProblem::new(TestFunction::F7, 10, 6);
        let x = [0.1; 10];
        let va: Vec<f64> = (0..5).map(|_| a.evaluate(&x)).collect();
        let vb: Vec<f64> = (0..5).map(|_| b.evaluate(&x)).collect();
        let vc: Vec<f64> = (0..5).map(|_| c.evaluate(&x)).collect();
        assert_eq!(va, vb);
        assert_ne!(va, vc);
        assert_ne!(va[0], va[1], "the noise is redrawn every evaluation");
    }

    #[test]
    fn names_round_trip_and_f12_is_two_dimensional() {
        for f in TestFunction::ALL {
            assert_eq!(f.id().parse::<TestFunction>(), Ok(f));
        }
        assert!("f13".parse::<TestFunction>().is_err());
        assert_eq!(TestFunction::F12.dim_for(10), 2);
        assert_eq!(TestFunction::F8.dim_for(10), 10);
    }
}
