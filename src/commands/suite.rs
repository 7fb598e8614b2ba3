//! `fleet suite`.

use crate::commands::execute::Execute;
use lab::suite::SuiteArgs;

/// Run the benchmark scenarios (scenarios/bench) with each planner.
///
/// One lockstep `fleet run` per (scenario, planner), one table row each:
/// success (every robot arrived), robot-robot and robot-obstacle
/// collisions, minimum clearance (surface to surface, m), makespan
/// (ticks), mean path length / straight line, median compute per plan.
///
/// Examples:
///   fleet suite --planners eabc,orca --json suite.json
///   fleet suite --only circle-8,doorway --planners eabc --keep runs/suite
///
/// Exit codes: 0 every run completed (whatever its result), 1 a run
/// could not be completed, 2 bad arguments, 130 Ctrl-C, 143 SIGTERM.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Suite {
    #[command(flatten)]
    pub args: SuiteArgs,
}

impl Execute for Suite {
    fn execute(self) -> anyhow::Result<i32> {
        lab::suite::run(self.args)
    }
}
