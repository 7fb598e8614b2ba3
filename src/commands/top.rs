//! `fleet top`.

use crate::commands::execute::Execute;
use view::top::TopArgs;

/// A live view of a running fleet: tick, ticks/s and, per robot,
/// status, distance to goal, g, round trip and missed plans; lost
/// planners in red, holding robots in yellow. Without a terminal it
/// prints a plain table at each refresh; --json prints a line per tick.
///
/// Examples:
///   fleet top --fleet demo
///   fleet top --fleet demo --json | head
///
/// Exit codes: 0 the run ended (or the reader of --json left), 1 no
/// fleet appeared or its world died, 2 bad arguments, 130 Ctrl-C,
/// 143 SIGTERM.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Top {
    #[command(flatten)]
    pub args: TopArgs,
}

impl Execute for Top {
    fn execute(self) -> anyhow::Result<i32> {
        view::top::run(self.args)
    }
}
