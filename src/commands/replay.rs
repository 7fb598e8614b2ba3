//! `fleet replay`.

use crate::commands::execute::Execute;
use runtime::exit::BadInput;
use std::path::PathBuf;

/// Write a run's replay page: replay.html, one self-contained file to
/// open in any browser (no network, no server).
///
/// The page plays the run tick by tick on a canvas: robots with their
/// heading, security circles, trails and goals, coloured by status
/// (moving, holding, planner lost, arrived); obstacles as they moved;
/// markers where robots touched or intruded and where planners were
/// killed, lost, taken back, stopped or continued. Click a robot for
/// its g, g1, g2, g3 and round trip over the run. `fleet run` writes
/// it at the end unless --no-plot.
///
/// Given a recording (run.mcap, `fleet run --record`) instead, the
/// monitor checks it again and writes the report it gives; exit 1 if
/// that differs from the live report beside it.
///
/// Examples:
///   fleet replay runs/paper-4-20261217-101500
///   fleet replay runs/demo --out /tmp/demo.html
///   fleet replay runs/demo/run.mcap --out /tmp
///
/// Exit codes: 0 the page was written, or the recording replayed to the
/// live report beside it (or there is none); 1 the page could not be
/// written, or the replayed report differs from the live one; 2 no such
/// run directory or recording, or its scenario.toml is not a scenario.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Replay {
    /// A run directory written by `fleet run` (writes its replay.html), or
    /// a recording, run.mcap (`fleet run --record`): checked again by the
    /// monitor, which writes the report it gives.
    pub run: PathBuf,
    /// For a run directory: where to write the page, a file or a
    /// directory (default RUN_DIR/replay.html). For a recording: where to
    /// write the report, a file or a directory (its report.json; default:
    /// stdout).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

impl Execute for Replay {
    fn execute(self) -> anyhow::Result<i32> {
        if self.run.is_dir() {
            let path = view::replay::page::write(&self.run, self.out.as_deref())?;
            println!("{}", path.display());
            return Ok(runtime::exit::OK);
        }
        if !self.run.exists() {
            return Err(BadInput(format!(
                "{}: no such run directory or recording",
                self.run.display()
            ))
            .into());
        }
        view::replay::recording::check(&self.run, self.out.as_deref())
    }
}
