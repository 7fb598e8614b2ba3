//! `fleet monitor`.

use crate::commands::execute::Execute;

/// Run the monitor alone (normally started by `fleet run`).
///
/// Example: fleet monitor --fleet demo --out runs/demo
///
/// Exit codes: 0 every robot arrived without a collision, 1 a collision,
/// a robot that did not arrive or the world lost, 2 bad input, 130 Ctrl-C
/// (or the run aborted), 143 SIGTERM.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Monitor {
    #[command(flatten)]
    pub args: monitor::MonitorArgs,
}

impl Execute for Monitor {
    fn execute(self) -> anyhow::Result<i32> {
        monitor::run(self.args)
    }
}
