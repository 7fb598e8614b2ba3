//! `fleet planner`.

use crate::commands::execute::Execute;

/// Run one robot's planner alone (normally started by `fleet run`).
///
/// Example: fleet planner --fleet demo --robot 2
///
/// Exit codes: 0 the world finished the run, 1 no world appeared, the
/// world was lost or the planner failed, 2 bad input, 130 Ctrl-C (or the
/// world aborted the run), 143 SIGTERM.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Planner {
    #[command(flatten)]
    pub args: planner::process::PlannerArgs,
}

impl Execute for Planner {
    fn execute(self) -> anyhow::Result<i32> {
        planner::process::run(self.args)
    }
}
