//! `fleet bench`.

use crate::commands::execute::Execute;
use lab::bench::BenchArgs;

/// Measure latency per hop and fleet size, beside the transport's floor.
///
/// Example: fleet bench --robots 10,100 --ticks 500 --json b.json
#[derive(clap::Args, Debug)]
pub struct Bench {
    #[command(flatten)]
    pub args: BenchArgs,
}

impl Execute for Bench {
    fn execute(self) -> anyhow::Result<i32> {
        lab::bench::run(self.args)
    }
}
