//! The reference (docs/reference/) generated from the code it describes,
//! so that it cannot drift from it: the command line from its clap
//! definition, the scenario keys from the schema's types, the run
//! directory from its contract, the exit codes from each command's help.
//! `fleet reference DIR` writes it; a test compares the committed files.

mod cli;
mod exit_codes;
mod markdown;
mod run_dir;
mod scenario;
mod schema;

use anyhow::Context;
use std::path::{Path, PathBuf};

/// Every reference file, by name, with its text.
pub fn files(cli: &clap::Command) -> Vec<(&'static str, String)> {
    vec![
        ("cli.md", cli::markdown(cli)),
        ("scenario.md", scenario::markdown()),
        ("run-dir.md", run_dir::markdown()),
        ("exit-codes.md", exit_codes::markdown(cli)),
    ]
}

/// Writes every reference file into `dir`; their paths.
pub fn write(dir: &Path, cli: &clap::Command) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut written = Vec::new();
    for (name, text) in files(cli) {
        let path = dir.join(name);
        shared::run_dir::write_atomically(&path, text.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}
