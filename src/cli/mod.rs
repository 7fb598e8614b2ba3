//! The `fleet` command line: one module per subcommand that has logic.

use clap::{Parser, Subcommand};

/// Launch a fleet of robots, each planned by its own EABC planner process,
/// over iceoryx2 shared memory (Liang & Lee 2015).
///
/// Examples:
///   fleet run paper-4                 # the demo: 5 robots, 7 processes
///   fleet run scenarios/crowd-20.toml --rate 10
///   fleet run paper-4 --kill 2@3 --restart-after 3
///   fleet validate my-scenario.toml
///   fleet bench --robots 10,100 --ticks 500
///   fleet suite --planners eabc,orca --json suite.json
///   fleet scenarios
///   fleet soak --minutes 30           # a long run with chaos, watched for growth
///   fleet run paper-4 --remote hostb=3,4 --listen tcp/0.0.0.0:7447   # --features remote
///   fleet join tcp/192.168.1.10:7447 --fleet NAME --robots 3,4       # on hostb
///
/// Exit codes: 0 all robots arrived without collision, 1 collision or a
/// failed run, 2 bad input, 130 Ctrl-C, 143 SIGTERM.
#[derive(Parser, Debug)]
#[command(version, about, long_about, verbatim_doc_comment)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Launch a fleet: a world, one planner per robot and a monitor.
    ///
    /// Example: fleet run paper-4 --out runs/demo
    Run(crate::launch::RunArgs),
    /// List the built-in scenarios (they run with no file).
    ///
    /// Example: fleet scenarios
    Scenarios,
    /// Draw a run's plots (SVG): trajectories, objective, distance, latency.
    ///
    /// Example: fleet plot runs/paper-2-20261214-101500
    Plot(crate::plot::PlotArgs),
    /// Check a scenario without running it (`fleet run` does this first).
    ///
    /// Example: fleet validate scenarios/paper-2.toml
    Validate {
        /// A .toml path or a built-in name.
        scenario: String,
    },
    /// Measure latency per hop and fleet size, beside the transport's floor.
    ///
    /// Example: fleet bench --robots 10,100 --ticks 500 --json b.json
    Bench(crate::bench::BenchArgs),
    /// Run the benchmark scenarios (scenarios/bench) with each planner.
    ///
    /// One lockstep `fleet run` per (scenario, planner), one table row each:
    /// success (every robot arrived), robot-robot and robot-obstacle
    /// collisions, minimum clearance (surface to surface, m), makespan
    /// (ticks), mean path length / straight line, median compute per plan.
    ///
    /// Examples:
    ///   fleet suite --planners eabc,orca --json suite.json
    ///   fleet suite --only circle-8,doorway --planners eabc --keep runs/suite
    ///
    /// Exit codes: 0 every run completed (whatever its result), 1 a run
    /// could not be completed, 2 bad arguments, 130 Ctrl-C, 143 SIGTERM.
    #[command(verbatim_doc_comment)]
    Suite(crate::suite::SuiteArgs),
    /// Measure how close each EABC step of a run came to the best point.
    ///
    /// Replays the run's decisions from its run directory, finds the exact
    /// minimum of each step's objective over its search region (a dense
    /// grid plus refinement along every boundary and security circle), and
    /// reports the relative gap of EABC, and of standard ABC and random
    /// search at EABC's number of evaluations.
    ///
    /// Examples:
    ///   fleet run crossing-16 --out runs/c16 && fleet gap runs/c16
    ///   fleet gap runs/c16 --generations 20,40,80 --json gap.json
    ///
    /// Exit codes: 0 measured, 1 a run directory could not be replayed,
    /// 2 bad arguments.
    #[command(verbatim_doc_comment)]
    Gap(crate::gap::GapArgs),
    /// A long real-time run with planners killed throughout, watched for
    /// growth: memory, open files, shared-memory files, ticks/s, round
    /// trip and outages, sampled every few seconds.
    ///
    /// The robots shuttle between start and goal until the time is up;
    /// `--chaos` kills planners and `--restart-after` brings them back.
    /// Writes soak.csv (one row per sample), soak.json (early against late
    /// for each quantity, and the run's collisions and outages) and
    /// soak.svg, and keeps the run's directory under run/.
    ///
    /// Examples:
    ///   fleet soak --minutes 30                     # 100 robots, 10 Hz, chaos 2
    ///   fleet soak crowd-20 --minutes 2 --every-s 5
    ///
    /// Exit codes: 0 nothing grew and nothing collided, 1 something grew,
    /// collided or the run failed, 2 bad input, 130 Ctrl-C, 143 SIGTERM.
    #[command(verbatim_doc_comment)]
    Soak(crate::soak::SoakArgs),
    /// Write a run's replay page: replay.html, one self-contained file to
    /// open in any browser (no network, no server).
    ///
    /// The page plays the run tick by tick on a canvas: robots with their
    /// heading, security circles, trails and goals, coloured by status
    /// (moving, holding, planner lost, arrived); obstacles as they moved;
    /// markers where robots touched or intruded and where planners were
    /// killed, lost, taken back, stopped or continued. Click a robot for
    /// its g, g1, g2, g3 and round trip over the run. `fleet run` writes
    /// it at the end unless --no-plot.
    ///
    /// Examples:
    ///   fleet replay runs/paper-4-20261217-101500
    ///   fleet replay runs/demo --out /tmp/demo.html
    #[command(verbatim_doc_comment)]
    Replay(crate::replay::ReplayArgs),
    /// A live view of a running fleet: tick, ticks/s and, per robot,
    /// status, distance to goal, g, round trip and missed plans; lost
    /// planners in red, holding robots in yellow. Without a terminal it
    /// prints a plain table at each refresh; --json prints a line per tick.
    ///
    /// Examples:
    ///   fleet top --fleet demo
    ///   fleet top --fleet demo --json | head
    ///
    /// Exit codes: 0 the run ended (or the reader of --json left), 1 no
    /// fleet appeared or its world died, 2 bad arguments, 130 Ctrl-C,
    /// 143 SIGTERM.
    #[command(verbatim_doc_comment)]
    Top(crate::top::TopArgs),
    /// The floor's publisher (started by `fleet bench`).
    #[command(hide = true)]
    FloorPublisher(crate::bench::floor::FloorPublisherArgs),
    /// A floor subscriber (started by `fleet bench`).
    #[command(hide = true)]
    FloorSubscriber(crate::bench::floor::FloorSubscriberArgs),
    /// Plan some robots of a fleet on this host; its world runs on another
    /// (`fleet run --remote ROBOTS --listen ENDPOINT` there).
    ///
    /// Starts this host's network endpoint and one planner per robot,
    /// restarts dead planners with --restart-after, and exits when the
    /// fleet ends. Needs a build with `--features remote`.
    ///
    /// Example: fleet join tcp/192.168.1.10:7447 --fleet demo --robots 3,4
    ///
    /// Exit codes: 0 the fleet ended, 1 the fleet's host was lost or a
    /// process failed, 2 bad input, 130 Ctrl-C, 143 SIGTERM.
    #[command(verbatim_doc_comment)]
    Join(JoinCommand),
    /// A host's network endpoint (started by `fleet run --remote` and
    /// `fleet join`).
    #[cfg(feature = "remote")]
    #[command(hide = true)]
    Link(crate::remote::link::LinkArgs),
    /// One side of the link's floor (started by `fleet bench --remote`).
    #[cfg(feature = "remote")]
    #[command(hide = true)]
    LinkFloor(crate::remote::floor::LinkFloorArgs),
    /// Run the world process alone (normally started by `fleet run`).
    ///
    /// Example: fleet world --fleet demo --scenario paper-4 --out runs/demo
    World(world::WorldArgs),
    /// Run one robot's planner alone (normally started by `fleet run`).
    ///
    /// Example: fleet planner --fleet demo --robot 2
    Planner(planner::process::PlannerArgs),
    /// Run the monitor alone (normally started by `fleet run`).
    ///
    /// Example: fleet monitor --fleet demo --out runs/demo
    Monitor(monitor::MonitorArgs),
}

#[cfg(feature = "remote")]
pub type JoinCommand = crate::remote::join::JoinArgs;

/// What `fleet join` takes in a build without remote planners: anything,
/// so that it can say what is missing.
#[cfg(not(feature = "remote"))]
#[derive(clap::Args, Debug)]
pub struct JoinCommand {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<String>,
}

/// The error of a remote command in a build without them.
pub fn no_remote() -> runtime::exit::BadInput {
    runtime::exit::BadInput(
        "this fleet was built without remote planners; build it with \
         `cargo build --release --features remote`"
            .into(),
    )
}

pub fn main() -> i32 {
    let cli = Cli::parse();
    let role = match &cli.command {
        Command::World(_) => "world",
        Command::Planner(_) => "planner",
        Command::Monitor(_) => "monitor",
        _ => "fleet",
    };
    // Commands that wait on processes or a fleet stop in order on a
    // signal; the quick ones that only read files keep the default, so
    // Ctrl-C ends them at once. A child of the launcher starts with the
    // signals blocked, so parsing first loses none.
    if cli.command.stops_in_order() {
        runtime::process::init(role);
    } else {
        runtime::logging::init(role);
    }
    runtime::exit::code_of(run(cli))
}

impl Command {
    /// Whether this command handles SIGINT/SIGTERM itself
    /// ([`runtime::signals`]) to stop what it started in order.
    fn stops_in_order(&self) -> bool {
        !matches!(
            self,
            Self::Scenarios | Self::Plot(_) | Self::Validate { .. } | Self::Replay(_)
        )
    }
}

pub fn run(cli: Cli) -> anyhow::Result<i32> {
    match cli.command {
        Command::Run(args) => crate::launch::run(args),
        Command::Scenarios => {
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
        Command::Validate { scenario } => {
            let s = shared::scenario::Scenario::load(&scenario)?;
            println!(
                "ok: {} ({} robots, {} obstacles)",
                s.name,
                s.robots.len(),
                s.obstacles.len()
            );
            Ok(runtime::exit::OK)
        }
        Command::Plot(args) => crate::plot::run(args),
        Command::Bench(args) => crate::bench::run(args),
        Command::Suite(args) => crate::suite::run(args),
        Command::Gap(args) => crate::gap::run(args),
        Command::Soak(args) => crate::soak::run(args),
        Command::Replay(args) => crate::replay::run(args),
        Command::Top(args) => crate::top::run(args),
        Command::FloorPublisher(args) => crate::bench::floor::publisher(args),
        Command::FloorSubscriber(args) => crate::bench::floor::subscriber(args),
        #[cfg(feature = "remote")]
        Command::Join(args) => crate::remote::join::run(args),
        #[cfg(not(feature = "remote"))]
        Command::Join(_) => Err(no_remote().into()),
        #[cfg(feature = "remote")]
        Command::Link(args) => crate::remote::link::run(args),
        #[cfg(feature = "remote")]
        Command::LinkFloor(args) => crate::remote::floor::run(args),
        Command::World(args) => world::run(args).map(world::run::WorldExit::code),
        Command::Planner(args) => planner::process::run(args),
        Command::Monitor(args) => monitor::run(args),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_is_well_formed() {
        Cli::command().debug_assert();
    }
}
