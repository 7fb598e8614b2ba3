//! What can go wrong reading or writing a run directory's files.

use crate::scenario::ScenarioError;
use std::path::PathBuf;

/// Why a file of the run directory could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// The file could not be read (missing, unreadable).
    #[error("cannot read {}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file could not be written.
    #[error("cannot write {}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A JSON file does not hold what it should.
    #[error("{} is not a {what}", path.display())]
    Json {
        path: PathBuf,
        what: &'static str,
        #[source]
        source: serde_json::Error,
    },
    /// The last row has no end of line: a crash cut the write it was in
    /// short (the kernel can stop a write between two pages).
    #[error("{}:{line}: the last row is cut short (no end of line): the file was torn", path.display())]
    Torn { path: PathBuf, line: usize },
    /// A CSV row that cannot be read.
    #[error("{}:{line}: {message}", path.display())]
    Row {
        path: PathBuf,
        line: usize,
        message: String,
    },
    /// The run's scenario.toml is not a scenario (it names the line and
    /// the field).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A row names a robot the run's scenario does not have: the files
    /// are of different runs.
    #[error("{}: robot {robot} is not in the scenario, which has {robots} robot(s)", path.display())]
    UnknownRobot {
        path: PathBuf,
        robot: u32,
        robots: usize,
    },
}
