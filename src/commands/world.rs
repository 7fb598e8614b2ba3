//! `fleet world`.

use crate::commands::execute::Execute;

/// Run the world process alone (normally started by `fleet run`).
///
/// Example: fleet world --fleet demo --scenario paper-4 --out runs/demo
#[derive(clap::Args, Debug)]
pub struct World {
    #[command(flatten)]
    pub args: world::WorldArgs,
}

impl Execute for World {
    fn execute(self) -> anyhow::Result<i32> {
        world::run(self.args).map(world::run::WorldExit::code)
    }
}
