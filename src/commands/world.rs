//! `fleet world`.

use crate::commands::execute::Execute;

/// Run the world process alone (normally started by `fleet run`).
///
/// Example: fleet world --fleet demo --scenario paper-4 --out runs/demo
///
/// Exit codes: 0 the run finished (whether the robots arrived is the
/// monitor's verdict), 1 it failed, 2 bad input, 130 Ctrl-C, 143 SIGTERM.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct World {
    #[command(flatten)]
    pub args: world::WorldArgs,
}

impl Execute for World {
    fn execute(self) -> anyhow::Result<i32> {
        world::run(self.args).map(world::run::WorldExit::code)
    }
}
