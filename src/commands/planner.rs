//! `fleet planner`.

use crate::commands::execute::Execute;

/// Run one robot's planner alone (normally started by `fleet run`).
///
/// Example: fleet planner --fleet demo --robot 2
#[derive(clap::Args, Debug)]
pub struct Planner {
    #[command(flatten)]
    pub args: planner::process::PlannerArgs,
}

impl Execute for Planner {
    fn execute(self) -> anyhow::Result<i32> {
        planner::process::run(self.args)
    }
}
