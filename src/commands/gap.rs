//! `fleet gap`.

use crate::commands::execute::Execute;
use lab::gap::GapArgs;

/// Measure how close each EABC step of a run came to the best point.
///
/// Replays the run's decisions from its run directory, finds the exact
/// minimum of each step's objective over its search region (a dense
/// grid plus refinement along every boundary and security circle), and
/// reports the relative gap of EABC, and of standard ABC and random
/// search at EABC's number of evaluations.
///
/// Examples:
///   fleet run scenarios/bench/crossing-16.toml --out runs/c16 && fleet gap runs/c16
///   fleet gap runs/c16 --generations 20,40,80 --json gap.json
///
/// Exit codes: 0 measured, 1 a run directory could not be replayed,
/// 2 bad arguments.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Gap {
    #[command(flatten)]
    pub args: GapArgs,
}

impl Execute for Gap {
    fn execute(self) -> anyhow::Result<i32> {
        lab::gap::run(self.args)
    }
}
