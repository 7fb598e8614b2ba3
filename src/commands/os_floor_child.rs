//! `fleet os-floor-child` (hidden): one process of `fleet bench`'s OS floor.

use crate::commands::execute::Execute;
use lab::bench::os_floor::OsFloorChildArgs;

/// One process of the OS floor (started by `fleet bench`).
#[derive(clap::Args, Debug)]
pub struct OsFloorChild {
    #[command(flatten)]
    pub args: OsFloorChildArgs,
}

impl Execute for OsFloorChild {
    fn execute(self) -> anyhow::Result<i32> {
        lab::bench::os_floor::child(self.args)
    }
}
