//! `fleet link` (hidden, `--features remote`).

use crate::commands::execute::Execute;
use remote::link::LinkArgs;

/// A host's network endpoint (started by `fleet run --remote` and
/// `fleet join`).
#[derive(clap::Args, Debug)]
pub struct Link {
    #[command(flatten)]
    pub args: LinkArgs,
}

impl Execute for Link {
    fn execute(self) -> anyhow::Result<i32> {
        remote::link::run(self.args)
    }
}
