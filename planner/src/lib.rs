//! The planner crate: the EABC optimiser (Liang & Lee 2015, SPEC §2), the
//! standard ABC baseline, the paper's test functions, the hybrid planning
//! objective (SPEC §1) with `plan_step`, one robot's whole decision at a
//! tick ([`decide`]), and the per-robot planner process ([`process`]).

pub mod abc;
pub mod deadlock;
pub mod decide;
pub mod fault;
pub mod functions;
pub mod gap;
pub mod lookahead;
pub mod make_way;
pub mod objective;
pub mod optimizer;
pub mod orca;
pub mod process;
pub mod safety;
pub mod sight;

pub mod step;
pub mod table2;

pub use optimizer::EabcParams;
pub use step::{plan_step, StepRequest, StepResult};
