//! `fleet foxglove`.

use crate::commands::execute::Execute;
use view::foxglove_live::FoxgloveArgs;

/// Serve a running fleet to Foxglove, live: a WebSocket server speaking
/// the Foxglove protocol, with the topics of a recording (`/world/scene`
/// for the 3D panel, `/world/state`, `/planner/plans`,
/// `/monitor/findings`, `/fleet/run`, `/fleet/outcome`, and `/fleet/log`
/// for lost planners and arrivals). In Foxglove: Open connection,
/// Foxglove WebSocket, the printed ws:// address. It never holds the
/// fleet up: it runs in the idle scheduling class and skips ticks when
/// it falls behind (it counts them). Times are the wall clock in a
/// real-time run and simulated time in lockstep; `/fleet/run` says
/// which. Needs a build with `--features foxglove`. With
/// `fleet run --foxglove`, the run starts it beside the fleet.
///
/// Examples:
///   fleet foxglove --fleet demo
///   fleet foxglove --fleet demo --listen 0.0.0.0:8765
///
/// Exit codes: 0 the run ended, 1 the server could not listen, no fleet
/// appeared or its world died, 2 bad arguments, 130 Ctrl-C, 143 SIGTERM.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Foxglove {
    #[command(flatten)]
    pub args: FoxgloveArgs,
}

impl Execute for Foxglove {
    #[cfg(feature = "foxglove")]
    fn execute(self) -> anyhow::Result<i32> {
        view::foxglove_live::run(self.args)
    }

    #[cfg(not(feature = "foxglove"))]
    fn execute(self) -> anyhow::Result<i32> {
        Err(launch::features::no_foxglove().into())
    }
}
