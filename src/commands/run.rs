//! `fleet run`.

use crate::commands::execute::Execute;
use launch::{RunArgs, RunEnd};
use shared::run_dir::RunDir;

/// Launch a fleet: a world, one planner per robot and a monitor.
///
/// Example: fleet run paper-4 --out runs/demo
///
/// Exit codes: 0 every robot arrived without a collision, 1 a collision,
/// a robot that did not arrive or a failed run, 2 bad input, 130 Ctrl-C,
/// 143 SIGTERM.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Run {
    #[command(flatten)]
    pub args: RunArgs,
}

impl Execute for Run {
    fn execute(self) -> anyhow::Result<i32> {
        let end = launch::run(&self.args)?;
        if let RunEnd::Finished { run_dir, .. } = &end {
            if !self.args.no_plot {
                draw(run_dir, self.args.quiet);
            }
        }
        Ok(end.code())
    }
}

/// The figures and the replay page of a finished run. A run's verdict
/// does not depend on its pictures: a failure here is a warning.
fn draw(run_dir: &RunDir, quiet: bool) {
    match view::plot::plot_run(run_dir.path()) {
        Ok(paths) if !quiet => println!(
            "  plots             {}",
            paths
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(" ")
        ),
        Ok(_) => {}
        Err(e) => eprintln!("warning: no plots: {e:#}"),
    }
    match view::replay::page::write(run_dir.path(), None) {
        Ok(path) if !quiet => println!("  replay            {}", path.display()),
        Ok(_) => {}
        Err(e) => eprintln!("warning: no replay page: {e:#}"),
    }
}
