//! `fleet join`: plan some of a fleet's robots on this host. Starts this
//! host's network endpoint ([`remote::link`]) and one ordinary planner
//! process per robot, supervises them as `fleet run` does its own (restarts,
//! Ctrl-C, exit codes) and ends when the fleet ends.

use crate::children::{self, ChildGuard, Output, Program};
use crate::restarts::Restarts;
use crate::timing::{GRACE, LOOK};
use crate::watch::TickWatch;
use planner::process::PlannerArgs;
use remote::link::{LinkArgs, Side};
use runtime::exit::BadInput;
use runtime::{lifecycle, signals};
use shared::args::RobotList;
use shared::{FleetName, Phase};
use std::process::ExitStatus;

/// `fleet join`: run planners for a fleet whose world is on another host.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct JoinArgs {
    /// Where the fleet's host listens: the --listen of its `fleet run`,
    /// e.g. tcp/192.168.1.10:7447.
    pub endpoint: String,
    /// The fleet's name (its `fleet run --fleet`).
    #[arg(long)]
    pub fleet: String,
    /// The robots to plan here (the fleet's --remote list or part of it),
    /// e.g. 3,4 or 0-9.
    #[arg(long)]
    pub robots: RobotList,
    /// This host's name in the fleet's reports (default: the machine's
    /// hostname).
    #[arg(long)]
    pub host: Option<String>,
    /// The name of this host's own iceoryx2 domain of the fleet (default:
    /// the fleet's name). Another name lets a "joined host" share the
    /// fleet's machine, to try it out or to measure the link alone.
    #[arg(long)]
    pub local_fleet: Option<String>,
    /// Restart a planner that died this many of the fleet's ticks later.
    /// Without it, a dead planner stays dead and its robot holds.
    #[arg(long, value_name = "TICKS")]
    pub restart_after: Option<u64>,
    /// How long to wait for the fleet's host at start-up.
    #[arg(long, default_value_t = 30_000)]
    pub startup_timeout_ms: u64,
    /// How long the fleet's host may be unreachable before giving up on it.
    #[arg(long, default_value_t = 30_000)]
    pub world_timeout_ms: u64,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
}

/// The machine's hostname, made fit for keys: anything but letters, digits,
/// '-' and '_' becomes '-'.
fn hostname() -> String {
    let raw = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    let clean: String = raw
        .trim()
        .chars()
        .take(48)
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect();
    if clean.is_empty() {
        "joined".into()
    } else {
        clean
    }
}

struct Joined {
    link: ChildGuard,
    planners: Vec<(u32, ChildGuard)>,
}

impl Joined {
    fn all(&mut self) -> impl Iterator<Item = &mut ChildGuard> {
        std::iter::once(&mut self.link).chain(self.planners.iter_mut().map(|(_, c)| c))
    }

    fn stop(&mut self) -> anyhow::Result<()> {
        for child in self.all() {
            child.signal(libc::SIGTERM)?;
        }
        children::reap_together(self.all(), GRACE)?;
        Ok(())
    }
}

impl Drop for Joined {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

pub fn run(args: JoinArgs) -> anyhow::Result<i32> {
    let fleet = FleetName::new(&args.fleet)?;
    let local = match &args.local_fleet {
        Some(name) => FleetName::new(name)?,
        None => fleet.clone(),
    };
    let host = args.host.clone().unwrap_or_else(hostname);
    shared::remote::check_host(&host).map_err(BadInput)?;
    if args.robots.0.is_empty() {
        return Err(BadInput("--robots lists no robot".into()).into());
    }
    runtime::open_files::ensure_for(args.robots.0.len())?;
    // This host's iceoryx2 domain of the fleet: cleared after any crash,
    // refused if another join of it runs here.
    let claim = lifecycle::claim_fleet(&local)?;
    let output = if args.quiet {
        Output::Quiet
    } else {
        Output::Inherit
    };
    let link = LinkArgs {
        fleet: fleet.to_string(),
        side: Side::Join,
        endpoint: args.endpoint.clone(),
        robots: args.robots.clone(),
        host: host.clone(),
        groups: Vec::new(),
        local_fleet: args.local_fleet.clone(),
        capacity: shared::services::Capacity {
            robots: 0,
            obstacles: 0,
        },
        startup_timeout_ms: args.startup_timeout_ms,
        world_timeout_ms: args.world_timeout_ms,
    };
    let mut joined = Joined {
        link: children::start(Program::Fleet("link"), &link.to_args(), output.clone())?,
        planners: Vec::new(),
    };
    // Planners wait for the world's services, which the link makes once
    // the fleet's host has answered: as long as the link waits.
    let start = |robot: u32| {
        let planner = PlannerArgs {
            connect_timeout_ms: args.startup_timeout_ms
                + lifecycle::startup_timeout(args.robots.0.len()).as_millis() as u64,
            ..PlannerArgs::new(local.as_str(), robot)
        };
        children::start(Program::Role("planner"), &planner.to_args(), output.clone())
    };
    for &robot in &args.robots.0 {
        joined.planners.push((robot, start(robot)?));
    }
    if !args.quiet {
        let pids: Vec<String> = joined
            .planners
            .iter()
            .map(|(r, c)| format!("{r}:{}", c.id()))
            .collect();
        println!(
            "joining fleet {fleet} at {} as host {host}: link pid {}, planner pids {}",
            args.endpoint,
            joined.link.id(),
            pids.join(" ")
        );
    }
    let mut ticks = TickWatch::new(&local, claim);
    let ended = supervise(&mut joined, &args, &mut ticks, start);
    joined.stop()?;
    // The claim goes last, then nothing of this host's domain is alive and
    // its files can go.
    drop(ticks);
    let _ = lifecycle::reset_stale_fleet(&local);
    let code = match ended? {
        Ended::Signal(signal) => signals::exit_code(signal),
        Ended::FleetDone => runtime::exit::OK,
        Ended::Link(status) => {
            eprintln!(
                "error: this host's link to the fleet ended ({status}); see its messages above"
            );
            status
                .code()
                .filter(|&c| c != 0)
                .unwrap_or(runtime::exit::FAILED)
        }
    };
    if !args.quiet && code == runtime::exit::OK {
        println!("fleet {fleet} ended; its report is on the fleet's host");
    }
    Ok(code)
}

enum Ended {
    Signal(i32),
    /// The fleet's last state came and every planner here has left.
    FleetDone,
    /// The link ended on its own.
    Link(ExitStatus),
}

fn supervise(
    joined: &mut Joined,
    args: &JoinArgs,
    ticks: &mut TickWatch,
    start: impl Fn(u32) -> anyhow::Result<ChildGuard>,
) -> anyhow::Result<Ended> {
    let mut restarts = Restarts::new(args.restart_after, &[]);
    let mut done = vec![false; joined.planners.len()];
    loop {
        if let Some(signal) = signals::received() {
            return Ok(Ended::Signal(signal));
        }
        if let Some(status) = joined.link.try_wait()? {
            return Ok(Ended::Link(status));
        }
        let seen = ticks.look();
        let latest = seen.map(|(tick, _)| tick);
        let fleet_done = seen.is_some_and(|(_, phase)| phase != Phase::Running);
        for (k, done) in done.iter_mut().enumerate() {
            if *done {
                continue;
            }
            let (robot, child) = &mut joined.planners[k];
            let Some(status) = child.try_wait()? else {
                continue;
            };
            *done = true;
            if fleet_done || status.success() {
                continue;
            }
            if !args.quiet {
                println!("planner {robot} (pid {}) ended: {status}", child.id());
            }
            restarts.planner_died(k, latest);
        }
        if fleet_done && done.iter().all(|d| *d) {
            return Ok(Ended::FleetDone);
        }
        for k in restarts.take_due(latest) {
            let robot = joined.planners[k].0;
            joined.planners[k].1 = start(robot)?;
            done[k] = false;
            if !args.quiet {
                println!(
                    "planner {robot} restarted (pid {})",
                    joined.planners[k].1.id()
                );
            }
        }
        signals::sleep(LOOK);
    }
}
