//! `fleet plot`.

use crate::commands::execute::Execute;
use std::path::PathBuf;

/// Draw a run's plots (SVG): trajectories, objective, distance, latency.
///
/// Example: fleet plot runs/paper-2-20261214-101500
#[derive(clap::Args, Debug)]
pub struct Plot {
    /// Run directory written by `fleet run`.
    pub run_dir: PathBuf,
}

impl Execute for Plot {
    fn execute(self) -> anyhow::Result<i32> {
        for path in view::plot::plot_run(&self.run_dir)? {
            println!("{}", path.display());
        }
        Ok(runtime::exit::OK)
    }
}
