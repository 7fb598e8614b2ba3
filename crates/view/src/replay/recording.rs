//! A recording (`run.mcap`, `fleet run --record`) checked again: the
//! monitor replays every state it holds and writes the report it gives,
//! which must match the live report beside the recording.

use anyhow::Result;
use shared::run_dir::{self, Report, RunDir};
use std::path::{Path, PathBuf};

/// Checks a recording again and compares the report with the live one
/// beside it, if there is one: exit 1 if they differ. The report goes to
/// `out` (a file, or `report.json` in a directory), else to stdout.
pub fn check(path: &Path, out: Option<&Path>) -> Result<i32> {
    let replayed = monitor::recording::replay(path)?;
    if replayed.torn {
        eprintln!(
            "warning: {} ends before the run did (its monitor died?): the report is of the {} states it holds",
            path.display(),
            replayed.states
        );
    }
    let report = &replayed.report;
    let out = out.map(|o| {
        if o.is_dir() {
            o.join(run_dir::REPORT)
        } else {
            o.to_path_buf()
        }
    });
    match out {
        Some(out) => {
            run_dir::write_json(&out, report)?;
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
