//! `fleet validate`.

use crate::commands::execute::Execute;

/// Check a scenario without running it (`fleet run` does this first).
///
/// Example: fleet validate scenarios/paper-2.toml
///
/// Exit codes: 0 the scenario is valid, 2 it is not (the error names the
/// file, the line and the field).
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Validate {
    /// A .toml path or a built-in name.
    pub scenario: String,
}

impl Execute for Validate {
    fn execute(self) -> anyhow::Result<i32> {
        let s = shared::scenario::Scenario::load(&self.scenario)?;
        println!(
            "ok: {} ({} robots, {} obstacles)",
            s.name,
            s.robots.len(),
            s.obstacles.len()
        );
        Ok(runtime::exit::OK)
    }
}
