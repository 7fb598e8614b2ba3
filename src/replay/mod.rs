//! `fleet replay`: a run directory as one self-contained HTML page
//! ([`page`]), or a recording (`run.mcap`) checked again by the monitor.

pub mod page;

use anyhow::Result;
use shared::run_dir::{self, Report, RunDir};
use std::path::{Path, PathBuf};

/// `fleet replay`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReplayArgs {
    /// A run directory written by `fleet run` (writes its replay.html), or
    /// a recording, run.mcap (`fleet run --record`): checked again by the
    /// monitor, which writes the report it gives.
    pub run: PathBuf,
    /// For a run directory: where to write the page (default
    /// RUN_DIR/replay.html). For a recording: where to write the report
    /// (default: stdout).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(args: ReplayArgs) -> Result<i32> {
    if args.run.is_dir() {
        let path = page::write(&args.run, args.out.as_deref())?;
        println!("{}", path.display());
        return Ok(runtime::exit::OK);
    }
    if !args.run.exists() {
        return Err(runtime::exit::BadInput(format!(
            "{}: no such run directory or recording",
            args.run.display()
        ))
        .into());
    }
    recording(&args.run, args.out.as_deref())
}

/// Checks a recording again and compares the report with the live one
/// beside it, if there is one: exit 1 if they differ.
fn recording(path: &Path, out: Option<&Path>) -> Result<i32> {
    let replayed = monitor::recording::replay(path)?;
    if replayed.torn {
        eprintln!(
            "warning: {} ends before the run did (its monitor died?): the report is of the {} states it holds",
            path.display(),
            replayed.states
        );
    }
    let report = &replayed.report;
    match out {
        Some(out) => {
            run_dir::write_json(out, report)?;
            eprintln!(
                "{} states checked; report: {}",
                replayed.states,
                out.display()
            );
        }
        None => println!("{}", serde_json::to_string_pretty(report)?),
    }
    let live_dir = path.parent().unwrap_or(Path::new("."));
    let live: PathBuf = live_dir.join(run_dir::REPORT);
    if !live.exists() {
        return Ok(runtime::exit::OK);
    }
    let live_report = RunDir::new(live_dir).report()?;
    let differing = differing_keys(&live_report, report)?;
    if differing.is_empty() {
        eprintln!("same as the live report {}", live.display());
        Ok(runtime::exit::OK)
    } else {
        eprintln!(
            "differs from the live report {} in: {}",
            live.display(),
            differing.join(", ")
        );
        Ok(runtime::exit::FAILED)
    }
}

/// The top-level keys whose values differ.
fn differing_keys(a: &Report, b: &Report) -> Result<Vec<String>> {
    let (a, b) = (serde_json::to_value(a)?, serde_json::to_value(b)?);
    let (Some(a), Some(b)) = (a.as_object(), b.as_object()) else {
        return Ok(vec!["(not objects)".into()]);
    };
    Ok(a.iter()
        .filter(|(k, v)| b.get(*k) != Some(*v))
        .map(|(k, _)| k.clone())
        .collect())
}
