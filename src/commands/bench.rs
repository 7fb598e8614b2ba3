//! `fleet bench`.

use crate::commands::execute::Execute;
use lab::bench::BenchArgs;

/// Measure latency per hop and fleet size, beside the iceoryx2 and OS floors.
///
/// Example: fleet bench --robots 10,100 --ticks 500 --json b.json
///
/// Exit codes: 0 every size measured, 1 a size could not be measured,
/// 2 bad arguments, 130 Ctrl-C, 143 SIGTERM.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Bench {
    #[command(flatten)]
    pub args: BenchArgs,
}

impl Execute for Bench {
    fn execute(self) -> anyhow::Result<i32> {
        lab::bench::run(self.args)
    }
}
