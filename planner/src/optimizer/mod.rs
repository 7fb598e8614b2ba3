//! The optimiser of the paper (Liang & Lee 2015, SPEC §2): a generic
//! efficient artificial bee colony (EABC) over a [`Problem`], with the
//! feasible regions it searches and the one parameter struct.
//!
//! The optimiser knows nothing about robots: the planning step and the test
//! functions are both just problems with a region and an objective.

mod eabc;
mod params;
mod problem;
mod region;

pub use eabc::{run, run_in, run_with_observer, Colony, EabcOutcome};
pub use params::{EabcParams, EabcParamsError};
pub use problem::{PlannerRng, Problem};
pub use region::{BoxRegion, Disk, Region, RegionBuildError};
