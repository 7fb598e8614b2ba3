//! Reading a finished run's directory the way `fleet plot` and `fleet gap`
//! both need it: the scenario as the world ran it, and trajectory.csv's
//! whole rows checked against it.

use anyhow::{bail, Context, Result};
use shared::run_dir::{self, RunDir, TrajectoryRow};
use shared::scenario::Scenario;

/// scenario.toml of the run.
pub fn scenario(run: &RunDir) -> Result<Scenario> {
    let path = run.file(run_dir::SCENARIO);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    Scenario::parse(&text, &path.display().to_string()).map_err(|e| anyhow::anyhow!("{e}"))
}

/// Says on stderr that a crash tore the last row of `name`, if it did.
pub fn warn_torn(run: &RunDir, name: &str, line: Option<usize>) {
    if let Some(line) = line {
        eprintln!(
            "warning: {}:{line}: the last row is cut short (a crash); left out",
            run.file(name).display()
        );
    }
}

/// trajectory.csv's whole rows (a torn last row is left out, with a
/// warning), refused if a row names a robot the scenario does not have.
pub fn trajectory(run: &RunDir, robots: usize) -> Result<Vec<TrajectoryRow>> {
    let path = run.file(run_dir::TRAJECTORY);
    let (rows, torn) = run_dir::read_whole_rows::<TrajectoryRow>(&path)?;
    warn_torn(run, run_dir::TRAJECTORY, torn);
    if let Some(r) = rows.iter().find(|r| r.robot as usize >= robots) {
        bail!(
            "{}: robot {} is not in the scenario, which has {robots} robot(s)",
            path.display(),
            r.robot
        );
    }
    Ok(rows)
}
