//! `fleet suite`: run every benchmark scenario of `scenarios/bench/` with
//! each planner, one `fleet run` per (scenario, planner), and tabulate what
//! their reports say: success, collisions, clearance, makespan, path
//! length and compute time.

pub mod ablation;
pub mod args;
pub mod catalogue;
pub mod distinct;
pub mod families;
pub mod figure;
pub mod row;
pub mod run;
pub mod scenarios;
pub mod setting;
pub mod summary;

pub use args::SuiteArgs;
pub use row::{Row, JSON_KEYS};
pub use run::run;
