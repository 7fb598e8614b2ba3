//! What the optimiser minimises, and the one random generator of every
//! seeded run.

use crate::optimizer::region::Region;

/// The generator every seeded run in this crate uses (`plan_step`, the
/// experiments, f7's noise). Xoshiro256++ rather than ChaCha: the optimiser
/// draws 2D numbers per trial, and this is several times cheaper per draw
/// while its output is fixed by its definition, so a seed means the same
/// stream on every platform and every release.
pub type PlannerRng = rand_xoshiro::Xoshiro256PlusPlus;

/// A minimisation problem: a feasible region and an objective on it.
///
/// `evaluate` takes `&mut self` so that a problem can own state that must
/// advance with every evaluation, such as the seeded noise stream of the
/// noisy quartic f7; the optimiser calls it exactly once per point it counts
/// as an evaluation.
pub trait Problem {
    /// The region every candidate point is kept inside.
    type Region: Region;
    /// The feasible region; its dimension is the problem's dimension.
    fn region(&self) -> &Self::Region;
    /// The objective at `x` (`x.len()` equals the region's dimension).
    fn evaluate(&mut self, x: &[f64]) -> f64;
}
