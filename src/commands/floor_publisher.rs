//! `fleet floor-publisher` (hidden): one side of `fleet bench`'s floor.

use crate::commands::execute::Execute;
use lab::bench::floor::FloorPublisherArgs;

/// The floor's publisher (started by `fleet bench`).
#[derive(clap::Args, Debug)]
pub struct FloorPublisher {
    #[command(flatten)]
    pub args: FloorPublisherArgs,
}

impl Execute for FloorPublisher {
    fn execute(self) -> anyhow::Result<i32> {
        lab::bench::floor::publisher(self.args)
    }
}
