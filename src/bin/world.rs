use clap::Parser;

/// The world process of a fleet: publishes the world state every tick and
/// moves the robots by their planners' plans.
///
/// Example: world --fleet demo --scenario paper-4 --out runs/demo
#[derive(Parser)]
#[command(version)]
struct Cli {
    #[command(flatten)]
    args: world::WorldArgs,
}

fn main() {
    runtime::process::init("world");
    std::process::exit(runtime::exit::code_of(
        world::run(Cli::parse().args).map(world::run::WorldExit::code),
    ));
}
