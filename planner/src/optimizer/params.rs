//! The EABC parameters, with the paper's planning values as defaults.

use thiserror::Error;

/// Every EABC parameter in one place. `Default` gives the values the paper
/// uses for planning (§4): PS = 10, PS_min = 2, PS_max = 20, G = 20,
/// dm = 0.1, rm = 0.0292 m.
#[derive(Clone, Debug, PartialEq)]
pub struct EabcParams {
    /// Initial population size PS.
    pub population: usize,
    /// Smallest population PS_min (at least 2: a bee needs a partner `k != i`).
    pub min_population: usize,
    /// Largest population PS_max.
    pub max_population: usize,
    /// Generations G per run.
    pub generations: usize,
    /// Relative objective threshold dm of the similarity test.
    pub similarity_threshold: f64,
    /// Distance threshold rm of the similarity test (in the problem's units).
    pub similarity_distance: f64,
}

/// The paper's planning values (SPEC §2), taken from the scenario schema's
/// defaults so they are written down once.
impl Default for EabcParams {
    fn default() -> Self {
        let paper = shared::scenario::PlannerConfig::default();
        Self {
            population: paper.population as usize,
            min_population: paper.min_population as usize,
            max_population: paper.max_population as usize,
            generations: paper.generations as usize,
            similarity_threshold: paper.similarity_threshold,
            similarity_distance: paper.similarity_distance,
        }
    }
}

/// The parameters a world publishes to its planners with each state.
impl From<&shared::PlannerSettings> for EabcParams {
    fn from(s: &shared::PlannerSettings) -> Self {
        Self {
            population: s.population as usize,
            min_population: s.min_population as usize,
            max_population: s.max_population as usize,
            generations: s.generations as usize,
            similarity_threshold: s.similarity_threshold,
            similarity_distance: s.similarity_distance,
        }
    }
}

/// Why a set of [`EabcParams`] was rejected by [`EabcParams::validate`].
#[derive(Clone, Debug, Error, PartialEq)]
pub enum EabcParamsError {
    /// PS_min is below 2, so a bee could find no partner.
    #[error("min_population must be at least 2, got {0}")]
    MinTooSmall(usize),
    /// PS_min exceeds PS_max.
    #[error("min_population {min} exceeds max_population {max}")]
    MinAboveMax {
        /// PS_min as given.
        min: usize,
        /// PS_max as given.
        max: usize,
    },
    /// The initial population lies outside [PS_min, PS_max].
    #[error("population {population} is outside [{min}, {max}]")]
    PopulationOutOfBounds {
        /// PS as given.
        population: usize,
        /// PS_min as given.
        min: usize,
        /// PS_max as given.
        max: usize,
    },
    /// dm or rm is negative or not a number.
    #[error("similarity thresholds must be finite or +inf and >= 0 (dm {dm}, rm {rm})")]
    BadSimilarity {
        /// dm as given.
        dm: f64,
        /// rm as given.
        rm: f64,
    },
}

impl EabcParams {
    /// Checks the parameters; callers that take parameters from users should
    /// call this and report the error.
    pub fn validate(&self) -> Result<(), EabcParamsError> {
        if self.min_population < 2 {
            return Err(EabcParamsError::MinTooSmall(self.min_population));
        }
        if self.min_population > self.max_population {
            return Err(EabcParamsError::MinAboveMax {
                min: self.min_population,
                max: self.max_population,
            });
        }
        if !(self.min_population..=self.max_population).contains(&self.population) {
            return Err(EabcParamsError::PopulationOutOfBounds {
                population: self.population,
                min: self.min_population,
                max: self.max_population,
            });
        }
        let ok = |v: f64| v >= 0.0; // false for NaN
        if !ok(self.similarity_threshold) || !ok(self.similarity_distance) {
            return Err(EabcParamsError::BadSimilarity {
                dm: self.similarity_threshold,
                rm: self.similarity_distance,
            });
        }
        Ok(())
    }

    /// The nearest valid parameters. The optimiser runs on these so that it
    /// never panics (the planner must answer every tick): PS_min is raised to
    /// 2, PS_max to PS_min, PS clamped into the bounds, and a bad similarity
    /// threshold becomes 0, which switches similarity removal off.
    pub fn sanitized(&self) -> Self {
        let min_population = self.min_population.max(2);
        let max_population = self.max_population.max(min_population);
        let fix = |v: f64| if v >= 0.0 { v } else { 0.0 };
        Self {
            population: self.population.clamp(min_population, max_population),
            min_population,
            max_population,
            generations: self.generations,
            similarity_threshold: fix(self.similarity_threshold),
            similarity_distance: fix(self.similarity_distance),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_planning_values() {
        let p = EabcParams::default();
        assert_eq!(
            (
                p.population,
                p.min_population,
                p.max_population,
                p.generations
            ),
            (10, 2, 20, 20)
        );
        assert_eq!(p.similarity_threshold, 0.1);
        assert_eq!(p.similarity_distance, 0.0292);
        assert_eq!(p.validate(), Ok(()));
        assert_eq!(p.sanitized(), p);
    }

    #[test]
    fn invalid_params_are_rejected_and_sanitized_into_bounds() {
        let bad = EabcParams {
            population: 50,
            min_population: 1,
            max_population: 0,
            similarity_threshold: f64::NAN,
            ..EabcParams::default()
        };
        assert_eq!(bad.validate(), Err(EabcParamsError::MinTooSmall(1)));
        let s = bad.sanitized();
        assert_eq!(s.validate(), Ok(()));
        assert_eq!(
            (s.population, s.min_population, s.max_population),
            (2, 2, 2)
        );
        assert_eq!(s.similarity_threshold, 0.0);
        let inverted = EabcParams {
            min_population: 5,
            max_population: 4,
            ..EabcParams::default()
        };
        assert!(matches!(
            inverted.validate(),
            Err(EabcParamsError::MinAboveMax { .. })
        ));
        let outside = EabcParams {
            population: 30,
            ..EabcParams::default()
        };
        assert!(matches!(
            outside.validate(),
            Err(EabcParamsError::PopulationOutOfBounds { .. })
        ));
    }
}
