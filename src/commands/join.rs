//! `fleet join`.

use crate::commands::execute::Execute;

/// Plan some robots of a fleet on this host; its world runs on another
/// (`fleet run --remote ROBOTS --listen ENDPOINT` there).
///
/// Starts this host's network endpoint and one planner per robot,
/// restarts dead planners with --restart-after, and exits when the
/// fleet ends. Needs a build with `--features remote`.
///
/// Example: fleet join tcp/192.168.1.10:7447 --fleet demo --robots 3,4
///
/// Exit codes: 0 the fleet ended, 1 the fleet's host was lost or a
/// process failed, 2 bad input, 130 Ctrl-C, 143 SIGTERM.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Join {
    #[cfg(feature = "remote")]
    #[command(flatten)]
    pub args: launch::join::JoinArgs,
    /// In a build without remote planners: anything, so that it can say
    /// what is missing.
    #[cfg(not(feature = "remote"))]
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<String>,
}

impl Execute for Join {
    #[cfg(feature = "remote")]
    fn execute(self) -> anyhow::Result<i32> {
        launch::join::run(self.args)
    }

    #[cfg(not(feature = "remote"))]
    fn execute(self) -> anyhow::Result<i32> {
        Err(launch::features::no_remote().into())
    }
}
