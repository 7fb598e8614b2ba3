//! `fleet soak`.

use crate::commands::execute::Execute;
use lab::soak::SoakArgs;

/// A long real-time run with planners killed throughout, watched for
/// growth: memory, open files, shared-memory files, ticks/s, round
/// trip and outages, sampled every few seconds.
///
/// The robots shuttle between start and goal until the time is up;
/// `--chaos` kills planners and `--restart-after` brings them back.
/// Writes soak.csv (one row per sample), soak.json (early against late
/// for each quantity, and the run's collisions and outages) and
/// soak.svg, and keeps the run's directory under run/.
///
/// Examples:
///   fleet soak --minutes 30                     # 100 robots, 10 Hz, chaos 2
///   fleet soak crowd-20 --minutes 2 --every-s 5
///
/// Exit codes: 0 nothing grew and nothing collided, 1 something grew,
/// collided or the run failed, 2 bad input, 130 Ctrl-C, 143 SIGTERM.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Soak {
    #[command(flatten)]
    pub args: SoakArgs,
}

impl Execute for Soak {
    fn execute(self) -> anyhow::Result<i32> {
        lab::soak::run(self.args)
    }
}
