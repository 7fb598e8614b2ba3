//! `fleet scenarios`.

use crate::commands::execute::Execute;

/// List the built-in scenarios (they run with no file).
///
/// Example: fleet scenarios
///
/// Exit codes: 0 listed.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Scenarios {}

impl Execute for Scenarios {
    fn execute(self) -> anyhow::Result<i32> {
        for (name, text) in shared::scenario::BUILTIN {
            let about = text
                .lines()
                .next()
                .unwrap_or("")
                .trim_start_matches('#')
                .trim();
            println!("{name:<10} {about}");
        }
        Ok(runtime::exit::OK)
    }
}
