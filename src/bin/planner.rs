use clap::Parser;

/// The planner process for one robot of a running fleet: waits for each
/// world state, runs one EABC step, publishes the plan.
///
/// Example: planner --fleet demo --robot 2
#[derive(Parser)]
#[command(version)]
struct Cli {
    #[command(flatten)]
    args: planner::process::PlannerArgs,
}

fn main() {
    runtime::process::init("planner");
    std::process::exit(runtime::exit::code_of(planner::process::run(
        Cli::parse().args,
    )));
}
