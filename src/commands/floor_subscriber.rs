//! `fleet floor-subscriber` (hidden): one side of `fleet bench`'s floor.

use crate::commands::execute::Execute;
use lab::bench::floor::FloorSubscriberArgs;

/// A floor subscriber (started by `fleet bench`).
#[derive(clap::Args, Debug)]
pub struct FloorSubscriber {
    #[command(flatten)]
    pub args: FloorSubscriberArgs,
}

impl Execute for FloorSubscriber {
    fn execute(self) -> anyhow::Result<i32> {
        lab::bench::floor::subscriber(self.args)
    }
}
