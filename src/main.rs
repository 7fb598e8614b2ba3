//! `fleet`: launch and study a fleet of EABC-planned robots, one process
//! per robot (`fleet --help`).

use clap::Parser;

fn main() {
    let cli = fleet::commands::Cli::parse();
    std::process::exit(fleet::commands::main(cli));
}
