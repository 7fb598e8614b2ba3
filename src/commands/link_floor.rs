//! `fleet link-floor` (hidden, `--features remote`).

use crate::commands::execute::Execute;
use remote::floor::LinkFloorArgs;

/// One side of the link's floor (started by `fleet bench --remote`).
#[derive(clap::Args, Debug)]
pub struct LinkFloor {
    #[command(flatten)]
    pub args: LinkFloorArgs,
}

impl Execute for LinkFloor {
    fn execute(self) -> anyhow::Result<i32> {
        remote::floor::run(self.args)
    }
}
