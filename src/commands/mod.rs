//! The `fleet` command line: one module per subcommand, whose arguments
//! execute themselves ([`Execute`]).

mod bench;
mod completions;
mod execute;
mod floor_publisher;
mod floor_subscriber;
mod foxglove;
mod gap;
mod join;
#[cfg(feature = "remote")]
mod link;
#[cfg(feature = "remote")]
mod link_floor;
mod man;
mod monitor;
mod os_floor_child;
mod planner;
mod plot;
mod reference;
mod replay;
mod run;
mod scenarios;
mod soak;
mod suite;
mod top;
mod validate;
mod world;

pub use execute::Execute;

use clap::{CommandFactory, Parser, Subcommand};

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
///   fleet run crowd-20 --rate 10 --foxglove   # watch it in Foxglove (--features foxglove)
///   fleet run paper-4 --remote hostb=3,4 --listen tcp/0.0.0.0:7447   # --features remote
///   fleet join tcp/192.168.1.10:7447 --fleet NAME --robots 3,4       # on hostb
///
/// Every command answers --help; `fleet man COMMAND | man -l -` is its
/// manual page.
///
/// Exit codes: 0 success, 1 failure (for `fleet run`: a collision or a
/// robot that did not arrive), 2 bad input, 130 Ctrl-C, 143 SIGTERM;
/// each command's --help says what success is for it.
#[derive(Parser, Debug)]
#[command(version, about, long_about, verbatim_doc_comment)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    Run(run::Run),
    Scenarios(scenarios::Scenarios),
    Plot(plot::Plot),
    Validate(validate::Validate),
    Bench(bench::Bench),
    Suite(suite::Suite),
    Gap(gap::Gap),
    Soak(soak::Soak),
    Replay(replay::Replay),
    Top(top::Top),
    Foxglove(foxglove::Foxglove),
    #[command(hide = true)]
    FloorPublisher(floor_publisher::FloorPublisher),
    #[command(hide = true)]
    FloorSubscriber(floor_subscriber::FloorSubscriber),
    #[command(hide = true)]
    OsFloorChild(os_floor_child::OsFloorChild),
    Join(join::Join),
    #[cfg(feature = "remote")]
    #[command(hide = true)]
    Link(link::Link),
    #[cfg(feature = "remote")]
    #[command(hide = true)]
    LinkFloor(link_floor::LinkFloor),
    World(world::World),
    Planner(planner::Planner),
    Monitor(monitor::Monitor),
    Completions(completions::Completions),
    Man(man::Man),
    #[command(hide = true)]
    Reference(reference::Reference),
}

impl Execute for Command {
    fn execute(self) -> anyhow::Result<i32> {
        match self {
            Self::Run(c) => c.execute(),
            Self::Scenarios(c) => c.execute(),
            Self::Plot(c) => c.execute(),
            Self::Validate(c) => c.execute(),
            Self::Bench(c) => c.execute(),
            Self::Suite(c) => c.execute(),
            Self::Gap(c) => c.execute(),
            Self::Soak(c) => c.execute(),
            Self::Replay(c) => c.execute(),
            Self::Top(c) => c.execute(),
            Self::Foxglove(c) => c.execute(),
            Self::FloorPublisher(c) => c.execute(),
            Self::FloorSubscriber(c) => c.execute(),
            Self::OsFloorChild(c) => c.execute(),
            Self::Join(c) => c.execute(),
            #[cfg(feature = "remote")]
            Self::Link(c) => c.execute(),
            #[cfg(feature = "remote")]
            Self::LinkFloor(c) => c.execute(),
            Self::World(c) => c.execute(),
            Self::Planner(c) => c.execute(),
            Self::Monitor(c) => c.execute(),
            // These describe the command line itself, so they are given it.
            Self::Completions(c) => c.execute(Cli::command()),
            Self::Man(c) => c.execute(Cli::command()),
            Self::Reference(c) => c.execute(Cli::command()),
        }
    }
}

impl Command {
    /// The role a process running this command logs as.
    fn role(&self) -> &'static str {
        match self {
            Self::World(_) => "world",
            Self::Planner(_) => "planner",
            Self::Monitor(_) => "monitor",
            _ => "fleet",
        }
    }

    /// Whether this command handles SIGINT/SIGTERM itself
    /// ([`runtime::signals`]) to stop what it started in order. The quick
    /// ones that only read files keep the default, so Ctrl-C ends them at
    /// once.
    fn stops_in_order(&self) -> bool {
        !matches!(
            self,
            Self::Scenarios(_)
                | Self::Plot(_)
                | Self::Validate(_)
                | Self::Replay(_)
                | Self::Completions(_)
                | Self::Man(_)
                | Self::Reference(_)
        )
    }
}

/// Runs a parsed command line: the process's exit code. A child of the
/// launcher starts with the signals blocked, so parsing first loses none.
pub fn main(cli: Cli) -> i32 {
    let role = cli.command.role();
    if cli.command.stops_in_order() {
        runtime::process::init(role);
    } else {
        runtime::logging::init(role);
    }
    runtime::exit::code_of(cli.command.execute())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cli_is_well_formed() {
        Cli::command().debug_assert();
    }
}
