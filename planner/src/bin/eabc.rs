//! `eabc`: the paper's Table 2 and single runs. See `eabc --help`.

use clap::Parser;
use planner::table2::{run, Cli};
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli, &mut std::io::stdout().lock()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("eabc: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
