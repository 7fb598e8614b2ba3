use clap::Parser;

/// The monitor of a fleet: checks separation and arrival every tick and
/// writes report.json; exits 1 on a collision or when a robot did not arrive.
///
/// Example: monitor --fleet demo --out runs/demo
#[derive(Parser)]
#[command(version)]
struct Cli {
    #[command(flatten)]
    args: monitor::MonitorArgs,
}

fn main() {
    runtime::process::init("monitor");
    std::process::exit(runtime::exit::code_of(monitor::run(Cli::parse().args)));
}
