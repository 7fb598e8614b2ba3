//! The EABC loop of SPEC §2: evaluate and rank, onlooker bees (roulette)
//! and employed bees (uniform partner), both with solution sharing and
//! instant update, the scout, and population adjustment by similarity and by
//! evolution status.
//!
//! The population is one flat `Vec<f64>` with stride D plus a value per
//! individual; every buffer is sized for PS_max when the colony is built, so
//! a generation allocates nothing.

use crate::optimizer::params::EabcParams;
use crate::optimizer::problem::Problem;
use crate::optimizer::region::Region;
use rand::Rng;

/// What one EABC run returns.
#[derive(Clone, Debug, PartialEq)]
pub struct EabcOutcome {
    /// X_best, the best point seen.
    pub best: Vec<f64>,
    /// g(X_best).
    pub value: f64,
    /// Objective evaluations used (initial population, trials, scouts, new
    /// individuals).
    pub evaluations: u64,
    /// Generations run.
    pub generations: usize,
    /// Population size PS after the last generation.
    pub population: usize,
}

/// The state of one EABC run: the population, its values and X_best.
#[derive(Clone, Debug)]
pub struct Colony {
    params: EabcParams,
    dim: usize,
    /// PS, the number of live individuals.
    len: usize,
    xs: Vec<f64>,
    gs: Vec<f64>,
    /// Fitness `f = 1/(1+g)` of each individual as ranked at the start of
    /// the generation; the roulette reads these (SPEC §2 step 2).
    fit: Vec<f64>,
    best_x: Vec<f64>,
    best_g: f64,
    trial: Vec<f64>,
    tmp_xs: Vec<f64>,
    tmp_gs: Vec<f64>,
    order: Vec<usize>,
    evaluations: u64,
    /// Successes `cd` and failures `ci` of the last onlooker phase.
    cd: usize,
    ci: usize,
}

/// Evaluates once, counting it. A NaN objective is read as `+inf` so that a
/// broken point is never preferred and comparisons stay total.
fn evaluate<P: Problem>(problem: &mut P, evaluations: &mut u64, x: &[f64]) -> f64 {
    *evaluations += 1;
    let g = problem.evaluate(x);
    if g.is_nan() {
        f64::INFINITY
    } else {
        g
    }
}

/// Fitness of paper eq. 7, `1/(1+g)`, with Karaboga's `1+|g|` for negative
/// objectives so that ranking by fitness still agrees with ranking by g.
fn fitness(g: f64) -> f64 {
    if g >= 0.0 {
        1.0 / (1.0 + g)
    } else {
        1.0 + g.abs()
    }
}

/// A uniformly random index in `0..len` other than `i` (`len >= 2`).
fn uniform_other<R: Rng + ?Sized>(rng: &mut R, len: usize, i: usize) -> usize {
    let k = rng.gen_range(0..len - 1);
    if k >= i {
        k + 1
    } else {
        k
    }
}

impl Colony {
    /// Step 1: a random initial population of PS points drawn from the
    /// problem's region (for the planning disk that is the paper's eq. 2).
    pub fn new<P: Problem, R: Rng + ?Sized>(
        problem: &mut P,
        params: &EabcParams,
        rng: &mut R,
    ) -> Self {
        let params = params.sanitized();
        let mut colony = Self::sized(problem.region().dim(), params);
        colony.restart(problem, rng);
        colony
    }

    /// Empty buffers for a colony of up to PS_max points of dimension
    /// `dim`; `params` must be sanitized.
    fn sized(dim: usize, params: EabcParams) -> Self {
        let cap = params.max_population;
        Self {
            dim,
            len: 0,
            xs: vec![0.0; cap * dim],
            gs: vec![f64::INFINITY; cap],
            fit: vec![0.0; cap],
            best_x: vec![0.0; dim],
            best_g: f64::INFINITY,
            trial: vec![0.0; dim],
            tmp_xs: vec![0.0; cap * dim],
            tmp_gs: vec![0.0; cap],
            order: vec![0; cap],
            evaluations: 0,
            cd: 0,
            ci: 0,
            params,
        }
    }

    /// Step 1 again, in this colony's buffers: the colony [`Self::new`]
    /// would build from the same arguments, bit for bit, without
    /// allocating when the dimension and PS_max are the ones it was built
    /// for (a planner runs one colony a tick).
    pub fn renew<P: Problem, R: Rng + ?Sized>(
        &mut self,
        problem: &mut P,
        params: &EabcParams,
        rng: &mut R,
    ) {
        let params = params.sanitized();
        let dim = problem.region().dim();
        if dim != self.dim || params.max_population != self.params.max_population {
            *self = Self::sized(dim, params);
        } else {
            self.params = params;
            self.xs.fill(0.0);
            self.gs.fill(f64::INFINITY);
            self.fit.fill(0.0);
            self.best_x.fill(0.0);
            self.best_g = f64::INFINITY;
            self.trial.fill(0.0);
            self.tmp_xs.fill(0.0);
            self.tmp_gs.fill(0.0);
            self.order.fill(0);
            (self.evaluations, self.cd, self.ci) = (0, 0, 0);
        }
        self.restart(problem, rng);
    }

    /// Draws PS points from the region into the emptied buffers and
    /// evaluates them.
    fn restart<P: Problem, R: Rng + ?Sized>(&mut self, problem: &mut P, rng: &mut R) {
        let dim = self.dim;
        self.len = self.params.population;
        for i in 0..self.len {
            problem
                .region()
                .sample(rng, &mut self.xs[i * dim..(i + 1) * dim]);
        }
        self.evaluate_all(problem);
    }

    /// A colony whose population is exactly `points` (flat, stride D),
    /// projected into the region and evaluated; PS is `points.len() / D`,
    /// which must lie in the sanitized `[PS_min, PS_max]`. For tests.
    #[cfg(test)]
    pub(crate) fn with_points<P: Problem>(
        problem: &mut P,
        params: &EabcParams,
        points: &[f64],
    ) -> Self {
        let params = params.sanitized();
        let dim = problem.region().dim();
        let len = points.len().checked_div(dim).unwrap_or(params.population);
        assert!(
            (params.min_population..=params.max_population).contains(&len),
            "with_points needs PS in [PS_min, PS_max]"
        );
        let mut colony = Self::sized(dim, params);
        colony.len = len;
        colony.xs[..len * dim].copy_from_slice(&points[..len * dim]);
        colony.evaluate_all(problem);
        colony
    }

    /// Projects the live points into the region and evaluates them, in
    /// order, keeping the best.
    fn evaluate_all<P: Problem>(&mut self, problem: &mut P) {
        let dim = self.dim;
        for i in 0..self.len {
            let x = &mut self.xs[i * dim..(i + 1) * dim];
            problem.region().project(x);
            let g = evaluate(problem, &mut self.evaluations, x);
            self.gs[i] = g;
            if i == 0 || g <= self.best_g {
                self.best_g = g;
                self.best_x
                    .copy_from_slice(&self.xs[i * dim..(i + 1) * dim]);
            }
        }
    }

    /// One generation, in the order of the paper's flowchart (Fig. 4).
    pub fn generation<P: Problem, R: Rng + ?Sized>(&mut self, problem: &mut P, rng: &mut R) {
        self.rank();
        self.onlooker_phase(problem, rng);
        self.employed_phase(problem, rng);
        self.scout(problem, rng);
        self.sort();
        self.remove_similar();
        self.adjust_by_status(problem, rng);
    }

    /// The population size PS.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: PS never drops below PS_min >= 2.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The dimension D.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Individual `i`'s point.
    pub fn point(&self, i: usize) -> &[f64] {
        &self.xs[i * self.dim..(i + 1) * self.dim]
    }

    /// Individual `i`'s objective value.
    pub fn value(&self, i: usize) -> f64 {
        self.gs[i]
    }

    /// X_best.
    pub fn best(&self) -> &[f64] {
        &self.best_x
    }

    /// g(X_best).
    pub fn best_value(&self) -> f64 {
        self.best_g
    }

    /// Objective evaluations so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// `(cd, ci)`: trials kept and trials rejected in the last onlooker phase.
    pub fn onlooker_counts(&self) -> (usize, usize) {
        (self.cd, self.ci)
    }

    /// The run's result so far.
    pub fn outcome(&self, generations: usize) -> EabcOutcome {
        EabcOutcome {
            best: self.best_x.clone(),
            value: self.best_g,
            evaluations: self.evaluations,
            generations,
            population: self.len,
        }
    }

    /// Sorts the live individuals by g, ascending; ties keep their order.
    /// Insertion sort: PS <= PS_max is small and this allocates nothing.
    pub(crate) fn sort(&mut self) {
        let (n, d) = (self.len, self.dim);
        let order = &mut self.order[..n];
        for (i, o) in order.iter_mut().enumerate() {
            *o = i;
        }
        for i in 1..n {
            let mut j = i;
            while j > 0 && self.gs[order[j - 1]] > self.gs[order[j]] {
                order.swap(j - 1, j);
                j -= 1;
            }
        }
        if order.iter().enumerate().all(|(slot, &src)| slot == src) {
            return; // already sorted: nothing to move
        }
        for (slot, &src) in order.iter().enumerate() {
            self.tmp_gs[slot] = self.gs[src];
            self.tmp_xs[slot * d..(slot + 1) * d].copy_from_slice(&self.xs[src * d..(src + 1) * d]);
        }
        std::mem::swap(&mut self.xs, &mut self.tmp_xs);
        std::mem::swap(&mut self.gs, &mut self.tmp_gs);
    }

    /// Step 2: rank by g and take the fitness snapshot the roulette uses.
    pub(crate) fn rank(&mut self) {
        self.sort();
        for i in 0..self.len {
            self.fit[i] = fitness(self.gs[i]);
        }
    }

    /// Roulette wheel on `PV = f / sum f` over every individual but `i`.
    ///
    /// Open point "roulette when all fitness values are equal" (SPEC §2):
    /// then every `k != i` is equally likely, which is what the proportional
    /// rule already gives. If the wheel is degenerate (every other fitness
    /// is 0, i.e. every g is infinite, or the sum is not finite) we fall back
    /// to a uniform `k != i` instead of dividing by zero.
    pub(crate) fn roulette<R: Rng + ?Sized>(&self, rng: &mut R, i: usize) -> usize {
        let n = self.len;
        let total: f64 = (0..n).filter(|&j| j != i).map(|j| self.fit[j]).sum();
        if !(total > 0.0 && total.is_finite()) {
            return uniform_other(rng, n, i);
        }
        let u = rng.gen::<f64>() * total;
        let mut acc = 0.0;
        let mut last = if i == 0 { 1 } else { 0 };
        for j in (0..n).filter(|&j| j != i) {
            acc += self.fit[j];
            last = j;
            if u < acc {
                return j;
            }
        }
        last // only reached through rounding of `acc`
    }

    /// One bee's move with solution sharing (paper eqs. 9-10), then instant
    /// update (eqs. 11-12): `V = X_i + phi1 .* (X_k - X_i) + phi2 .* (X_best -
    /// X_i)`, `phi1 ~ U[-1,1)^D`, `phi2 ~ U[0,1)^D` drawn per dimension, V
    /// projected into the region; keep V if `g(V) <= g(X_i)` and copy it to
    /// X_best at once if `g(V) <= g(X_best)`, so the very next bee builds its
    /// trial from the new best. Returns whether V was kept.
    pub(crate) fn try_bee<P: Problem, R: Rng + ?Sized>(
        &mut self,
        problem: &mut P,
        rng: &mut R,
        i: usize,
        k: usize,
    ) -> bool {
        let d = self.dim;
        let xi = &self.xs[i * d..(i + 1) * d];
        let xk = &self.xs[k * d..(k + 1) * d];
        for (((v, &a), &b), &best) in self.trial.iter_mut().zip(xi).zip(xk).zip(&self.best_x) {
            let phi1 = rng.gen::<f64>() * 2.0 - 1.0;
            let phi2 = rng.gen::<f64>();
            *v = a + phi1 * (b - a) + phi2 * (best - a);
        }
        problem.region().project(&mut self.trial);
        let g = evaluate(problem, &mut self.evaluations, &self.trial);
        if g <= self.gs[i] {
            self.xs[i * d..(i + 1) * d].copy_from_slice(&self.trial);
            self.gs[i] = g;
            if g <= self.best_g {
                self.best_g = g;
                self.best_x.copy_from_slice(&self.trial);
            }
            true
        } else {
            false
        }
    }

    /// Step 3: the better half, `PO = ceil(PS/2)`, partner by roulette.
    ///
    /// `cd` counts trials kept (`g(V) <= g(X_i)`, the SPEC's "trial kept",
    /// equal values included), `ci` trials rejected; both are reset here and
    /// counted over this phase only (paper §3 (7)(b)).
    pub(crate) fn onlooker_phase<P: Problem, R: Rng + ?Sized>(
        &mut self,
        problem: &mut P,
        rng: &mut R,
    ) {
        let po = self.len.div_ceil(2);
        self.cd = 0;
        self.ci = 0;
        for i in 0..po {
            let k = self.roulette(rng, i);
            if self.try_bee(problem, rng, i, k) {
                self.cd += 1;
            } else {
                self.ci += 1;
            }
        }
    }

    /// Step 4: the worse half, `PE = floor(PS/2)`, partner uniform `k != i`.
    pub(crate) fn employed_phase<P: Problem, R: Rng + ?Sized>(
        &mut self,
        problem: &mut P,
        rng: &mut R,
    ) {
        let po = self.len.div_ceil(2);
        for i in po..self.len {
            let k = uniform_other(rng, self.len, i);
            self.try_bee(problem, rng, i, k);
        }
    }

    /// Step 6: the worst individual is replaced by a random point of the
    /// region (paper eq. 13 for boxes).
    ///
    /// Open point "may the scout replace the best when PS is 2" (SPEC §2):
    /// never. The first individual with the lowest g is protected and the
    /// worst of the others (the last one on ties) is replaced, so the best
    /// value always stays in the population, whatever PS is.
    pub(crate) fn scout<P: Problem, R: Rng + ?Sized>(&mut self, problem: &mut P, rng: &mut R) {
        let n = self.len;
        let mut best = 0;
        for j in 1..n {
            if self.gs[j] < self.gs[best] {
                best = j;
            }
        }
        let mut worst = usize::MAX;
        for j in (0..n).filter(|&j| j != best) {
            if worst == usize::MAX || self.gs[j] >= self.gs[worst] {
                worst = j;
            }
        }
        if worst == usize::MAX {
            return; // unreachable with PS >= 2
        }
        self.replace_with_random(problem, rng, worst);
    }

    fn replace_with_random<P: Problem, R: Rng + ?Sized>(
        &mut self,
        problem: &mut P,
        rng: &mut R,
        slot: usize,
    ) {
        let d = self.dim;
        let x = &mut self.xs[slot * d..(slot + 1) * d];
        problem.region().sample(rng, x);
        let g = evaluate(problem, &mut self.evaluations, x);
        self.gs[slot] = g;
        if g <= self.best_g {
            self.best_g = g;
            self.best_x
                .copy_from_slice(&self.xs[slot * d..(slot + 1) * d]);
        }
    }

    /// Whether `j` is redundant next to the better individual `k` (paper eq.
    /// 14): `|g_j - g_k| / |g_k| < dm` and `||X_j - X_k|| < rm`.
    ///
    /// Open point "`g(X_k) = 0`" (SPEC §2): the ratio is taken as 0 when both
    /// values are 0 (equal values are as similar as can be) and as infinite
    /// when only `g_k` is 0, so nothing is divided by zero. `k` is always the
    /// better of the pair, so the denominator is the value we keep.
    pub(crate) fn similar(&self, j: usize, k: usize) -> bool {
        let (gj, gk) = (self.gs[j], self.gs[k]);
        let close_value = if gk == 0.0 {
            gj == 0.0
        } else {
            (gj - gk).abs() < self.params.similarity_threshold * gk.abs()
        };
        if !close_value {
            return false;
        }
        // Squared distances against rm^2, stopping as soon as the pair is
        // known to be too far apart (this runs for every pair, every
        // generation).
        let rm2 = self.params.similarity_distance * self.params.similarity_distance;
        let mut dist2 = 0.0;
        for (a, b) in self.point(j).iter().zip(self.point(k)) {
            dist2 += (a - b) * (a - b);
            if dist2 >= rm2 {
                return false;
            }
        }
        dist2 < rm2
    }

    /// Step 7a: on a sorted population, drop every individual that is similar
    /// to a better one still kept (the worse of each pair goes), never below
    /// PS_min.
    pub(crate) fn remove_similar(&mut self) {
        let mut j = 1;
        while j < self.len && self.len > self.params.min_population {
            if (0..j).any(|k| self.similar(j, k)) {
                self.remove(j);
            } else {
                j += 1;
            }
        }
    }

    fn remove(&mut self, j: usize) {
        let (n, d) = (self.len, self.dim);
        self.xs.copy_within((j + 1) * d..n * d, j * d);
        self.gs.copy_within(j + 1..n, j);
        self.len -= 1;
    }

    /// Step 7b, on a sorted population: if `cd > ci` and PS > PS_min, drop the
    /// `cd - ci` worst (not below PS_min); else if `cd < ci` and PS < PS_max,
    /// add one random individual. `cd == ci` leaves PS alone.
    pub(crate) fn adjust_by_status<P: Problem, R: Rng + ?Sized>(
        &mut self,
        problem: &mut P,
        rng: &mut R,
    ) {
        let (cd, ci) = (self.cd, self.ci);
        let (min, max) = (self.params.min_population, self.params.max_population);
        if cd > ci && self.len > min {
            self.len = self.len.saturating_sub(cd - ci).max(min);
        } else if cd < ci && self.len < max {
            let slot = self.len;
            self.len += 1;
            self.replace_with_random(problem, rng, slot);
        }
    }
}

/// Runs EABC for `params.generations` generations and returns X_best,
/// g(X_best) and the evaluation count. Invalid parameters are sanitized
/// (see [`EabcParams::sanitized`]); the same RNG state gives bit-identical
/// results.
pub fn run<P: Problem, R: Rng + ?Sized>(
    problem: &mut P,
    params: &EabcParams,
    rng: &mut R,
) -> EabcOutcome {
    run_with_observer(problem, params, rng, |_| {})
}

/// [`run`], calling `observe` after initialisation and after every
/// generation (used by the property tests).
pub fn run_with_observer<P, R, F>(
    problem: &mut P,
    params: &EabcParams,
    rng: &mut R,
    mut observe: F,
) -> EabcOutcome
where
    P: Problem,
    R: Rng + ?Sized,
    F: FnMut(&Colony),
{
    let params = params.sanitized();
    let mut colony = Colony::new(problem, &params, rng);
    observe(&colony);
    for _ in 0..params.generations {
        colony.generation(problem, rng);
        observe(&colony);
    }
    colony.outcome(params.generations)
}

/// [`run`] in `colony`'s buffers (built on the first call): it allocates
/// nothing once the colony exists. The result is the colony's
/// [`Colony::best`], [`Colony::best_value`] and [`Colony::evaluations`],
/// the same as [`run`]'s outcome.
pub fn run_in<'c, P: Problem, R: Rng + ?Sized>(
    colony: &'c mut Option<Colony>,
    problem: &mut P,
    params: &EabcParams,
    rng: &mut R,
) -> &'c Colony {
    let colony = match colony {
        Some(c) => {
            c.renew(problem, params, rng);
            c
        }
        None => colony.insert(Colony::new(problem, params, rng)),
    };
    for _ in 0..colony.params.generations {
        colony.generation(problem, rng);
    }
    colony
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::functions::{FunctionProblem, TestFunction};
    use crate::optimizer::{BoxRegion, Disk};
    use proptest::prelude::*;
    use rand::{RngCore, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `g(x) = |x|` on [-100, 100], remembering every point it evaluates.
    struct Abs {
        region: BoxRegion,
        seen: Vec<f64>,
    }

    impl Abs {
        fn new() -> Self {
            Self {
                region: BoxRegion::cube(1, -100.0, 100.0).unwrap(),
                seen: Vec::new(),
            }
        }
    }

    impl Problem for Abs {
        type Region = BoxRegion;
        fn region(&self) -> &BoxRegion {
            &self.region
        }
        fn evaluate(&mut self, x: &[f64]) -> f64 {
            self.seen.push(x[0]);
            x[0].abs()
        }
    }

    /// Wraps a problem, failing the test if a point outside the region is
    /// ever evaluated, and counting evaluations.
    struct Checked<P> {
        inner: P,
        calls: u64,
    }

    impl<P: Problem> Problem for Checked<P> {
        type Region = P::Region;
        fn region(&self) -> &P::Region {
            self.inner.region()
        }
        fn evaluate(&mut self, x: &[f64]) -> f64 {
            assert!(self.inner.region().contains(x), "evaluated {x:?} outside");
            self.calls += 1;
            self.inner.evaluate(x)
        }
    }

    /// An RNG stuck on one value: every `gen::<f64>()` is 0.5, so
    /// `phi1 = 0` and `phi2 = 0.5` and a trial is the midpoint of X_i and X_best.
    struct Half;

    impl RngCore for Half {
        fn next_u32(&mut self) -> u32 {
            1 << 31
        }
        fn next_u64(&mut self) -> u64 {
            1 << 63
        }
        fn fill_bytes(&mut self, dest: &mut [u8]) {
            dest.fill(0x80);
        }
        fn try_fill_bytes(&mut self, dest: &mut [u8]) -> Result<(), rand::Error> {
            self.fill_bytes(dest);
            Ok(())
        }
    }

    fn params(min: usize, max: usize) -> EabcParams {
        EabcParams {
            population: min,
            min_population: min,
            max_population: max,
            similarity_threshold: 0.1,
            similarity_distance: 0.0292,
            generations: 0,
        }
    }

    fn colony(points: &[f64], min: usize, max: usize) -> (Abs, Colony) {
        let mut p = Abs::new();
        let c = Colony::with_points(&mut p, &params(min, max), points);
        (p, c)
    }

    fn values(c: &Colony) -> Vec<f64> {
        (0..c.len()).map(|i| c.value(i)).collect()
    }

    #[test]
    fn instant_update_lets_the_next_bee_see_the_new_best() {
        let (mut p, mut c) = colony(&[1.0, -2.0, 4.0, 8.0], 2, 20);
        c.rank();
        p.seen.clear();
        c.onlooker_phase(&mut p, &mut Half);
        // Onlooker 0 is the best: its midpoint trial is itself (kept, equal).
        // Onlooker 1 moves to (-2 + 1) / 2 = -0.5, a new best at once.
        assert_eq!(p.seen, [1.0, -0.5]);
        assert_eq!((c.best(), c.best_value()), (&[-0.5][..], 0.5));
        c.employed_phase(&mut p, &mut Half);
        // The employed bees aim at the new best -0.5, not at the old best 1.0
        // (which would give 2.5 and 4.5).
        assert_eq!(p.seen[2..], [1.75, 3.75]);
        assert_eq!(c.point(2), [1.75]);
    }

    #[test]
    fn onlookers_are_the_better_half_and_alone_set_cd_and_ci() {
        for n in 2usize..=7 {
            let pts: Vec<f64> = (0..n).map(|i| 10.0 * i as f64 + 1.0).collect();
            let (mut p, mut c) = colony(&pts, 2, 20);
            let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
            c.rank();
            p.seen.clear();
            c.onlooker_phase(&mut p, &mut rng);
            let (cd, ci) = c.onlooker_counts();
            assert_eq!(cd + ci, n.div_ceil(2));
            assert_eq!(p.seen.len(), n.div_ceil(2));
            c.employed_phase(&mut p, &mut rng);
            assert_eq!(c.onlooker_counts(), (cd, ci));
            assert_eq!(p.seen.len(), n);
        }
    }

    #[test]
    fn roulette_prefers_fitter_partners_and_never_picks_itself() {
        // g = 0, 0, 9, 99: fitness 1, 1, 0.1, 0.01.
        let (_, mut c) = colony(&[0.0, 0.0, 9.0, 99.0], 2, 20);
        c.rank();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut counts = [0usize; 4];
        for _ in 0..20_000 {
            counts[c.roulette(&mut rng, 0)] += 1;
        }
        assert_eq!(counts[0], 0);
        let ratio = counts[1] as f64 / counts[2] as f64;
        assert!((8.0..12.5).contains(&ratio), "{counts:?}");
        assert!(counts[3] < counts[2] / 5, "{counts:?}");
    }

    #[test]
    fn roulette_on_equal_or_degenerate_fitness_is_uniform() {
        for g in [3.0, f64::INFINITY] {
            let mut c = colony(&[3.0, -3.0, 3.0, -3.0, 3.0], 2, 20).1;
            for i in 0..5 {
                c.gs[i] = g;
            }
            c.rank();
            let mut rng = ChaCha8Rng::seed_from_u64(2);
            let mut counts = [0usize; 5];
            for _ in 0..40_000 {
                counts[c.roulette(&mut rng, 2)] += 1;
            }
            assert_eq!(counts[2], 0);
            for k in [0, 1, 3, 4] {
                assert!((9_000..11_000).contains(&counts[k]), "g {g}: {counts:?}");
            }
        }
    }

    #[test]
    fn scout_replaces_the_worst_and_never_the_best() {
        // PS = 2: the only candidate is the non-best, whatever its index.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for pts in [[0.0, 50.0], [50.0, 0.0]] {
            let (mut p, mut c) = colony(&pts, 2, 20);
            for _ in 0..100 {
                c.scout(&mut p, &mut rng);
                assert!((0..2).any(|i| c.point(i) == [0.0]), "best replaced");
            }
        }
        // Equal values: one of them is kept.
        let (mut p, mut c) = colony(&[7.0, -7.0], 2, 20);
        c.scout(&mut p, &mut rng);
        assert!(values(&c).contains(&7.0));
        // PS = 4: exactly the worst goes.
        let (mut p, mut c) = colony(&[2.0, -90.0, 1.0, 3.0], 2, 20);
        c.scout(&mut p, &mut rng);
        assert_eq!([c.point(0), c.point(2), c.point(3)], [[2.0], [1.0], [3.0]]);
        assert_ne!(c.point(1), [-90.0]);
    }

    #[test]
    fn similarity_removal_drops_the_worse_of_a_similar_pair() {
        // 1.0 and 1.01: values 1% apart, 0.01 apart (< rm 0.0292).
        // 5.0 is far from both; 1.2 is close in value (20%) to nothing.
        let (_, mut c) = colony(&[1.01, 5.0, 1.0, 1.2], 2, 20);
        c.sort();
        c.remove_similar();
        assert_eq!(values(&c), [1.0, 1.2, 5.0]);
        // Similar values but 0.04 apart (> rm): both stay.
        let (_, mut c) = colony(&[1.0, -1.04], 2, 20);
        c.sort();
        c.remove_similar();
        assert_eq!(c.len(), 2);
    }

    #[test]
    fn similarity_guards_a_zero_denominator() {
        // Both 0: identical values count as similar, one goes.
        let (_, mut c) = colony(&[0.0, 0.0, 50.0], 2, 20);
        c.sort();
        c.remove_similar();
        assert_eq!(values(&c), [0.0, 50.0]);
        // g_k = 0, g_j = 1e-3 (infinitely far in ratio) though 1e-3 apart: kept.
        let (_, mut c) = colony(&[1e-3, 0.0, 50.0], 2, 20);
        c.sort();
        c.remove_similar();
        assert_eq!(values(&c), [0.0, 1e-3, 50.0]);
        assert!(values(&c).iter().all(|v| v.is_finite()));
    }

    #[test]
    fn similarity_removal_stops_at_the_minimum_population() {
        let (_, mut c) = colony(&[1.0, 1.0, 1.0, 1.0], 3, 20);
        c.sort();
        c.remove_similar();
        assert_eq!(c.len(), 3);
    }

    #[test]
    fn evolution_status_shrinks_grows_and_respects_the_bounds() {
        let pts: Vec<f64> = (1..=10).map(f64::from).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let run = |cd: usize, ci: usize, min: usize, max: usize, rng: &mut ChaCha8Rng| {
            let (mut p, mut c) = colony(&pts, min, max);
            c.sort();
            (c.cd, c.ci) = (cd, ci);
            c.adjust_by_status(&mut p, rng);
            c
        };
        // cd > ci: drop the cd - ci worst.
        let c = run(4, 1, 2, 20, &mut rng);
        assert_eq!(values(&c), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        // ... but never below PS_min.
        assert_eq!(run(5, 0, 8, 20, &mut rng).len(), 8);
        assert_eq!(run(5, 0, 10, 20, &mut rng).len(), 10);
        // cd < ci: one random individual more, up to PS_max.
        let c = run(1, 4, 2, 20, &mut rng);
        assert_eq!(c.len(), 11);
        assert_eq!(values(&c)[..10], pts[..]);
        assert_eq!(run(0, 5, 2, 10, &mut rng).len(), 10);
        // cd == ci: unchanged.
        assert_eq!(run(2, 2, 2, 20, &mut rng).len(), 10);
    }

    #[test]
    fn same_seed_gives_bit_identical_runs() {
        let go = |seed| {
            let mut p = FunctionProblem::new(TestFunction::F7, 6, 99);
            let params = EabcParams {
                generations: 60,
                ..EabcParams::default()
            };
            run(&mut p, &params, &mut ChaCha8Rng::seed_from_u64(seed))
        };
        let (a, b, c) = (go(5), go(5), go(6));
        assert_eq!(a.value.to_bits(), b.value.to_bits());
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn every_evaluation_is_counted_and_the_colony_improves() {
        let mut p = Checked {
            inner: FunctionProblem::new(TestFunction::F1, 5, 0),
            calls: 0,
        };
        let params = EabcParams {
            generations: 200,
            ..EabcParams::default()
        };
        let out = run(&mut p, &params, &mut ChaCha8Rng::seed_from_u64(8));
        assert_eq!(out.evaluations, p.calls);
        assert_eq!(out.generations, 200);
        assert!(out.value < 1.0, "{}", out.value);
    }

    fn check_run<P: Problem>(
        problem: P,
        params: &EabcParams,
        seed: u64,
    ) -> Result<(), TestCaseError> {
        let mut p = Checked {
            inner: problem,
            calls: 0,
        };
        let s = params.sanitized();
        let mut last = f64::INFINITY;
        let mut failure = None;
        let out = run_with_observer(&mut p, params, &mut ChaCha8Rng::seed_from_u64(seed), |c| {
            let mut check = || -> Result<(), String> {
                if !(s.min_population..=s.max_population).contains(&c.len()) {
                    return Err(format!("PS {} outside bounds", c.len()));
                }
                let mut min = f64::INFINITY;
                for i in 0..c.len() {
                    min = min.min(c.value(i));
                }
                if c.best_value() > last {
                    return Err(format!("best got worse: {last} -> {}", c.best_value()));
                }
                if min != c.best_value() {
                    return Err(format!(
                        "best {} left the population (min {min})",
                        c.best_value()
                    ));
                }
                last = c.best_value();
                Ok(())
            };
            if failure.is_none() {
                failure = check().err();
            }
        });
        if let Some(f) = failure {
            return Err(TestCaseError::fail(f));
        }
        prop_assert!(p.inner.region().contains(&out.best));
        prop_assert_eq!(out.evaluations, p.calls);
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// On every test function and random parameters: no evaluated, kept
        /// or returned point leaves the box, PS stays in its bounds, and the
        /// best never gets worse nor leaves the population.
        #[test]
        fn box_runs_keep_their_invariants(
            f in 0usize..12, dim in 1usize..6, seed: u64,
            min in 2usize..5, extra in 0usize..8, start in 0usize..8,
            generations in 0usize..40, dm in 0.0..0.5f64, rm in 0.0..5.0f64,
        ) {
            let max = min + extra;
            let params = EabcParams {
                population: min + start.min(extra),
                min_population: min,
                max_population: max,
                generations,
                similarity_threshold: dm,
                similarity_distance: rm,
            };
            check_run(FunctionProblem::new(TestFunction::ALL[f], dim, seed), &params, seed)?;
        }

        /// The same on the planning disk, with a goal far outside it so that
        /// trials keep overshooting the boundary.
        #[test]
        fn disk_runs_keep_their_invariants(
            cx in -10.0..10.0f64, cy in -10.0..10.0f64, r in 0.0..0.5f64,
            gx in -100.0..100.0f64, gy in -100.0..100.0f64,
            seed: u64, generations in 0usize..40,
        ) {
            struct ToGoal(Disk, [f64; 2]);
            impl Problem for ToGoal {
                type Region = Disk;
                fn region(&self) -> &Disk { &self.0 }
                fn evaluate(&mut self, x: &[f64]) -> f64 {
                    (x[0] - self.1[0]).hypot(x[1] - self.1[1])
                }
            }
            let params = EabcParams { generations, ..EabcParams::default() };
            check_run(ToGoal(Disk::new([cx, cy], r).unwrap(), [gx, gy]), &params, seed)?;
        }
    }
}
