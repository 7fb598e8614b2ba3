//! `fleet monitor`.

use crate::commands::execute::Execute;

/// Run the monitor alone (normally started by `fleet run`).
///
/// Example: fleet monitor --fleet demo --out runs/demo
#[derive(clap::Args, Debug)]
pub struct Monitor {
    #[command(flatten)]
    pub args: monitor::MonitorArgs,
}

impl Execute for Monitor {
    fn execute(self) -> anyhow::Result<i32> {
        monitor::run(self.args)
    }
}
