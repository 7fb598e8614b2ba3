//! `fleet plot`.

use crate::commands::execute::Execute;
use std::path::PathBuf;

/// Draw a run's plots (SVG): trajectories, objective, distance, latency.
///
/// Example: fleet plot runs/paper-2-20261214-101500
///
/// Exit codes: 0 drawn, 1 the run directory could not be read or a figure
/// not written, 2 its scenario.toml is not a scenario.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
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
