//! `fleet run`: start a fleet as separate OS processes, supervise it
//! ([`fleet`]), stop it in order, and leave a whole run directory.

mod fleet;
pub(crate) mod restarts;

use crate::summary;
use crate::watch::TickWatch;
use anyhow::{bail, Context};
use fleet::{Ended, Fleet};
use planner::fault::Fault;
use runtime::exit::BadInput;
use shared::faults::Kill;
use runtime::lifecycle;
use shared::run_dir::{Outcome, Report, RunDir};
use shared::scenario::Scenario;
use runtime::signals;
use shared::FleetName;
use std::path::PathBuf;
use std::str::FromStr;
use std::time::{Duration, Instant, SystemTime};
use world::run::Mode;

/// `fleet run`: launch a fleet and wait for the end.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct RunArgs {
    /// Scenario: a .toml path or a built-in name (`fleet scenarios` lists them).
    pub scenario: String,
    /// Run directory (default runs/<scenario>-<time>): report.json,
    /// trajectory.csv, latency.csv, pids.json, scenario.toml, plots and
    /// replay.html.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
    /// Tick rate in Hz (implies --mode realtime; default 10 Hz there).
    #[arg(long, value_parser = shared::args::tick_rate)]
    pub rate: Option<f64>,
    /// Override the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override the scenario's world.max_ticks.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_ticks: Option<u64>,
    /// Robots go back and forth between start and goal until max_ticks
    /// (sets the scenario's world.shuttle): a long run that keeps moving.
    /// A robot's first arrival counts as its arrival; `legs` in per_robot
    /// counts every arrival, the first included.
    #[arg(long)]
    pub shuttle: bool,
    /// Fleet name (default <scenario>-<launcher pid>); two fleets with
    /// different names run side by side.
    #[arg(long)]
    pub fleet: Option<String>,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
    /// Do not draw the plots or write the replay page at the end (see
    /// `fleet plot`, `fleet replay`).
    #[arg(long)]
    pub no_plot: bool,
    /// Record the run to run.mcap in the run directory: every world state,
    /// the plans and the monitor's findings, as JSON messages Foxglove
    /// opens. `fleet replay RUN_DIR/run.mcap` checks it again.
    #[arg(long)]
    pub record: bool,
    /// Lockstep: how long the world waits for a tick's plans.
    #[arg(long, default_value_t = 1000)]
    pub deadline_ms: u64,
    /// Fault injection: SIGKILL robot ROBOT's planner just before tick TICK
    /// (repeatable), e.g. --kill 2@3 --kill 4@5.
    #[arg(long = "kill", value_name = "ROBOT@TICK")]
    pub kills: Vec<Kill>,
    /// Fault injection: SIGKILL K distinct planners at random ticks, drawn
    /// from the scenario seed.
    #[arg(long, value_name = "K")]
    pub kill_random: Option<u32>,
    /// Fault injection: SIGKILL random planners throughout the run, RATE
    /// kills per 100 ticks on average (e.g. 2), drawn from the scenario
    /// seed, so a lockstep run is reproducible. Needs --restart-after; a
    /// robot is not killed again before its planner is back.
    #[arg(long, value_name = "RATE", value_parser = shared::args::chaos_rate, requires = "restart_after")]
    pub chaos: Option<f64>,
    /// Fault injection: SIGSTOP robot ROBOT's planner just before tick TICK
    /// and SIGCONT it TICKS ticks later (repeatable), e.g. --stop 3@10:5: a
    /// hung planner. Its robot holds; it is not lost, and is taken back when
    /// it answers again.
    #[arg(long = "stop", value_name = "ROBOT@TICK:TICKS")]
    pub stops: Vec<shared::faults::Stop>,
    /// Fault injection: robot ROBOT's planner answers MS milliseconds late
    /// every tick (repeatable), e.g. --slow 2:300, also after a restart. A
    /// plan later than its tick's deadline is refused and counted.
    #[arg(long = "slow", value_name = "ROBOT:MS")]
    pub slow: Vec<shared::faults::Slow>,
    /// Restart each killed planner this many ticks later (also one killed
    /// by hand). Without it, killed planners stay dead and their robots hold.
    #[arg(long, value_name = "TICKS")]
    pub restart_after: Option<u64>,
    /// Test fixture: start robot ROBOT's planner misbehaving (ROBOT:FAULT,
    /// FAULT one of crash-at=N, exit-at=N, hang, nan, far, wrong-id,
    /// late-ms=N).
    #[arg(long, value_name = "ROBOT:FAULT", hide = true)]
    pub planner_fault: Vec<PlannerFault>,
    /// Write memory.json: the RSS and PSS of every process of the fleet,
    /// taken by the world just before tick TICK.
    #[arg(long, value_name = "TICK")]
    pub sample_memory_at: Option<u64>,
    /// Robots planned on another host, [HOST=]ROBOTS (e.g. hostb=3,4; once
    /// per joined host): no planner starts for them here; `fleet join
    /// ENDPOINT --fleet NAME --robots 3,4 [--host hostb]` there plans them.
    /// The world waits for them as for local planners; reports split
    /// latency by host. Needs --listen and a build with `--features remote`.
    #[arg(long = "remote", value_name = "[HOST=]ROBOTS", requires = "listen")]
    pub remote: Vec<shared::args::HostGroup>,
    /// Where joined hosts reach this fleet, tcp/ADDR:PORT (with --remote).
    #[arg(long, value_name = "ENDPOINT", requires = "remote")]
    pub listen: Option<String>,
}

/// `--planner-fault ROBOT:FAULT`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlannerFault {
    pub robot: u32,
    pub fault: Fault,
}

impl FromStr for PlannerFault {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (robot, fault) = s
            .split_once(':')
            .ok_or_else(|| format!("{s:?} is not ROBOT:FAULT"))?;
        Ok(Self {
            robot: shared::faults::robot_id(robot, s)?,
            fault: fault.parse()?,
        })
    }
}

impl std::fmt::Display for PlannerFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.robot, self.fault)
    }
}

impl RunArgs {
    /// A run of `scenario` with defaults for everything else.
    pub fn new(scenario: &str) -> Self {
        Self {
            scenario: scenario.to_string(),
            out: None,
            mode: Mode::Lockstep,
            rate: None,
            seed: None,
            max_ticks: None,
            shuttle: false,
            fleet: None,
            quiet: false,
            no_plot: false,
            record: false,
            deadline_ms: 1000,
            kills: Vec::new(),
            kill_random: None,
            chaos: None,
            stops: Vec::new(),
            slow: Vec::new(),
            restart_after: None,
            planner_fault: Vec::new(),
            sample_memory_at: None,
            remote: Vec::new(),
            listen: None,
        }
    }

    /// The command line (after `fleet run`) that parses back into exactly
    /// these arguments: how `fleet suite` and `fleet bench` start runs.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = vec![
            self.scenario.clone(),
            "--mode".into(),
            self.mode.name().into(),
            "--deadline-ms".into(),
            self.deadline_ms.to_string(),
        ];
        let mut opt = |flag: &str, value: Option<String>| {
            if let Some(v) = value {
                a.extend([flag.to_string(), v]);
            }
        };
        opt("--out", self.out.as_ref().map(|p| p.display().to_string()));
        opt("--rate", self.rate.map(|r| r.to_string()));
        opt("--seed", self.seed.map(|s| s.to_string()));
        opt("--max-ticks", self.max_ticks.map(|t| t.to_string()));
        opt("--fleet", self.fleet.clone());
        opt("--kill-random", self.kill_random.map(|k| k.to_string()));
        opt("--chaos", self.chaos.map(|r| r.to_string()));
        opt("--restart-after", self.restart_after.map(|t| t.to_string()));
        opt(
            "--sample-memory-at",
            self.sample_memory_at.map(|t| t.to_string()),
        );
        opt("--listen", self.listen.clone());
        for group in &self.remote {
            a.extend(["--remote".into(), group.to_string()]);
        }
        for kill in &self.kills {
            a.extend(["--kill".into(), kill.to_string()]);
        }
        for stop in &self.stops {
            a.extend(["--stop".into(), stop.to_string()]);
        }
        for slow in &self.slow {
            a.extend(["--slow".into(), slow.to_string()]);
        }
        for fault in &self.planner_fault {
            a.extend(["--planner-fault".into(), fault.to_string()]);
        }
        if self.shuttle {
            a.push("--shuttle".into());
        }
        if self.quiet {
            a.push("--quiet".into());
        }
        if self.no_plot {
            a.push("--no-plot".into());
        }
        if self.record {
            a.push("--record".into());
        }
        a
    }
}

/// How long processes get to exit on their own before being killed.
const GRACE: Duration = Duration::from_millis(1500);

/// Everything a run needs, checked before anything starts: bad input is
/// refused (exit 2) with no process started.
struct Plan {
    scenario: Scenario,
    fleet: FleetName,
    run_dir: RunDir,
    kills: Vec<Kill>,
    stops: Vec<shared::faults::Stop>,
    /// Per robot, the fault its first planner is started with.
    faults: Vec<Option<Fault>>,
    /// Per robot, how many milliseconds late each of its planners answers.
    slow: Vec<Option<u64>>,
    /// Robots planned on joined hosts (all of them, and by host), and
    /// where those hosts reach us.
    remote: Vec<u32>,
    hosts: Vec<shared::args::HostGroup>,
    listen: Option<String>,
}

impl Plan {
    fn is_remote(&self, robot: usize) -> bool {
        self.remote.contains(&(robot as u32))
    }
}

impl Plan {
    fn new(args: &RunArgs) -> anyhow::Result<Self> {
        let mut scenario = Scenario::load(&args.scenario)?;
        if let Some(seed) = args.seed {
            scenario.seed = seed;
        }
        if let Some(max_ticks) = args.max_ticks {
            scenario.world.max_ticks = max_ticks;
        }
        scenario.world.shuttle |= args.shuttle;
        let robots = scenario.robots.len();
        // Before any child starts: a world that runs out of descriptors
        // half-way through its services would leave planners waiting.
        runtime::open_files::ensure_for(robots)?;
        in_fleet("--kill", &args.kills, |k| k.robot, robots)?;
        in_fleet("--planner-fault", &args.planner_fault, |f| f.robot, robots)?;
        in_fleet("--stop", &args.stops, |s| s.robot, robots)?;
        in_fleet("--slow", &args.slow, |s| s.robot, robots)?;
        let mut kills = args.kills.clone();
        if let Some(k) = args.kill_random {
            kills.extend(shared::faults::random_kills(
                scenario.seed,
                robots as u32,
                k,
                longest_straight_run(&scenario),
            ));
        }
        if let (Some(rate), Some(after)) = (args.chaos, args.restart_after) {
            kills.extend(shared::faults::chaos_kills(
                scenario.seed,
                robots as u32,
                rate,
                scenario.world.max_ticks,
                after + 1,
            ));
            kills.sort_by_key(|k| (k.tick, k.robot));
        }
        let mut faults = vec![None; robots];
        for f in &args.planner_fault {
            faults[f.robot as usize] = Some(f.fault);
        }
        let mut slow = vec![None; robots];
        for s in &args.slow {
            let slot = &mut slow[s.robot as usize];
            if slot.is_some() || faults[s.robot as usize].is_some() {
                return Err(BadInput(format!(
                    "--slow {s}: robot {} has another --slow or fault already",
                    s.robot
                ))
                .into());
            }
            *slot = Some(s.ms);
        }
        let mut remote: Vec<u32> = Vec::new();
        for group in &args.remote {
            if let Some(r) = group.robots.0.iter().find(|r| remote.contains(r)) {
                return Err(BadInput(format!(
                    "--remote {group}: robot {r} is in another --remote group already"
                ))
                .into());
            }
            remote.extend(&group.robots.0);
        }
        if !remote.is_empty() && !cfg!(feature = "remote") {
            return Err(crate::cli::no_remote().into());
        }
        in_fleet("--remote", &remote, |&r| r, robots)?;
        if (args.kill_random.is_some() || args.chaos.is_some()) && !remote.is_empty() {
            return Err(BadInput(
                "--kill-random and --chaos draw from every robot, some of which plan on \
                 joined hosts; with --remote, give --kill ROBOT@TICK for local robots"
                    .into(),
            )
            .into());
        }
        planned_here(
            "--kill",
            &kills,
            |k| k.robot,
            &remote,
            "; kill its planner there",
        )?;
        planned_here(
            "--stop",
            &args.stops,
            |s| s.robot,
            &remote,
            "; stop its planner there",
        )?;
        planned_here("--slow", &args.slow, |s| s.robot, &remote, "")?;
        let fleet = FleetName::new(
            &args
                .fleet
                .clone()
                .unwrap_or_else(|| fleet_name_for(&scenario.name)),
        )?;
        let run_dir = RunDir::new(
            args.out
                .clone()
                .unwrap_or_else(|| default_out_dir(&scenario.name)),
        );
        Ok(Self {
            scenario,
            fleet,
            run_dir,
            kills,
            stops: args.stops.clone(),
            faults,
            slow,
            remote,
            hosts: args.remote.clone(),
            listen: args.listen.clone(),
        })
    }
}

/// Refuses the first of `items` (given with `flag`) aimed at a robot a
/// fleet of `robots` does not have.
fn in_fleet<T: std::fmt::Display>(
    flag: &str,
    items: &[T],
    robot: impl Fn(&T) -> u32,
    robots: usize,
) -> Result<(), BadInput> {
    match items.iter().find(|item| robot(item) as usize >= robots) {
        Some(bad) => Err(BadInput(format!(
            "{flag} {bad}: the scenario has {robots} robots (ids 0..{})",
            robots - 1
        ))),
        None => Ok(()),
    }
}

/// Refuses the first of `items` aimed at a robot planned on a joined host
/// (`remote`), where this launcher has no planner to act on.
fn planned_here<T: std::fmt::Display>(
    flag: &str,
    items: &[T],
    robot: impl Fn(&T) -> u32,
    remote: &[u32],
    hint: &str,
) -> Result<(), BadInput> {
    match items.iter().find(|item| remote.contains(&robot(item))) {
        Some(bad) => Err(BadInput(format!(
            "{flag} {bad}: robot {} is planned on a joined host{hint}",
            robot(bad)
        ))),
        None => Ok(()),
    }
}

/// Ticks the longest straight path of the scenario takes (at most
/// `max_ticks`): random kills fall inside the run.
fn longest_straight_run(scenario: &Scenario) -> u64 {
    scenario
        .robots
        .iter()
        .map(|r| {
            ((r.goal[0] - r.start[0]).hypot(r.goal[1] - r.start[1]) / scenario.planner.step_radius)
                .ceil() as u64
        })
        .max()
        .unwrap_or(1)
        .min(scenario.world.max_ticks)
        .max(1)
}

pub(crate) fn default_out_dir(name: &str) -> PathBuf {
    let secs = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    PathBuf::from("runs").join(format!(
        "{name}-{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    ))
}

fn fleet_name_for(scenario: &str) -> String {
    let clean: String = scenario
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '-'
            }
        })
        .take(32)
        .collect();
    format!("{clean}-{}", std::process::id())
}

pub fn run(args: RunArgs) -> anyhow::Result<i32> {
    let plan = Plan::new(&args)?;
    let dir = plan.run_dir.path();
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the run directory {}", dir.display()))?;
    // A reused directory must not pass off an earlier run's files as this
    // one's (say, a report if the monitor dies before writing its first).
    plan.run_dir.clear()?;
    crate::plot::clear(dir)?;

    let scenario_path = plan.run_dir.file(shared::run_dir::SCENARIO);
    std::fs::write(&scenario_path, plan.scenario.to_toml())
        .with_context(|| format!("cannot write {}", scenario_path.display()))?;

    // After any crash of a fleet of this name, start from nothing; refuse
    // if one is running. The claim keeps the name visibly in use until the
    // children have made their own nodes.
    let claim = lifecycle::claim_fleet(&plan.fleet)?;
    let started = Instant::now();
    // Whatever happens in there, every child has been reaped when it
    // returns, so the fleet's files are ours to remove (refused,
    // harmlessly, if a process of the fleet still lived) and the report
    // can be settled, on the error path too.
    let outcome = run_fleet(&plan, &args, claim);
    let _ = lifecycle::reset_stale_fleet(&plan.fleet);
    let monitor_lost = settle_report(&plan)?;
    let (ended, monitor_status) = outcome?;
    let elapsed = started.elapsed();

    let signal = match ended {
        Ended::Signal(signal) => Some(signal),
        Ended::World(_) | Ended::Link(_) => signals::received(),
    };
    if let Some(signal) = signal {
        if !args.quiet {
            eprintln!(
                "interrupted; the report holds what happened up to now: {}",
                plan.run_dir.file(shared::run_dir::REPORT).display()
            );
        }
        return Ok(signals::exit_code(signal));
    }
    match ended {
        Ended::World(s) if !s.success() => {
            bail!("the world process failed ({s}); see its messages above")
        }
        Ended::Link(s) => bail!(
            "the network endpoint for joined hosts ended ({s}) before the world; \
             the run was stopped (see its messages above)"
        ),
        _ => {}
    }
    if let Some(seen) = monitor_lost {
        eprintln!(
            "error: the monitor died ({}) before the end; {} holds what it saw up to tick {seen}, marked monitor-lost",
            monitor_status.map_or("killed after the grace period".to_string(), |s| s.to_string()),
            plan.run_dir.file(shared::run_dir::REPORT).display()
        );
        return Ok(runtime::exit::FAILED);
    }
    if !args.quiet {
        summary::print(&plan.run_dir, elapsed)?;
    }
    if !args.no_plot {
        match crate::plot::plot_run(plan.run_dir.path()) {
            Ok(paths) if !args.quiet => println!(
                "  plots             {}",
                paths
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(" ")
            ),
            Ok(_) => {}
            // A run's verdict does not depend on its pictures.
            Err(e) => eprintln!("warning: no plots: {e:#}"),
        }
        match crate::replay::page::write(plan.run_dir.path(), None) {
            Ok(path) if !args.quiet => println!("  replay            {}", path.display()),
            Ok(_) => {}
            Err(e) => eprintln!("warning: no replay page: {e:#}"),
        }
    }
    Ok(match monitor_status {
        Some(s) if s.success() => runtime::exit::OK,
        _ => runtime::exit::FAILED,
    })
}

/// Starts the fleet under the claim, supervises it to its end and reaps
/// every child: how it ended and the monitor's exit status (None if it had
/// to be killed). On an error the fleet is stopped in order on the way out
/// ([`Fleet`]'s drop).
fn run_fleet(
    plan: &Plan,
    args: &RunArgs,
    claim: iceoryx2::node::Node<shared::services::Ipc>,
) -> anyhow::Result<(Ended, Option<std::process::ExitStatus>)> {
    let mut procs = Fleet::start(plan, args)?;
    plan.run_dir.write_pids(&procs.pids())?;
    if !args.quiet {
        procs.announce(plan);
    }
    let mut ticks = TickWatch::new(&plan.fleet, claim);
    let ended = procs.supervise(plan, args, &mut ticks)?;
    if let Ended::World(_) = ended {
        // The monitor writes the report once it sees the last state (or
        // notices the world is gone), then exits; planners leave on the
        // last state too. A signal meanwhile cuts the wait short.
        procs
            .monitor
            .wait_unless_signalled(GRACE + Duration::from_secs(1))?;
    }
    // What is still running goes now, all at once: after a signal, the
    // world publishes its last state, the monitor writes what it saw and
    // planners leave, whatever stage of start-up each was in.
    procs.stop()?;
    Ok((ended, procs.monitor.try_wait()?))
}

/// Makes sure `report.json` says how the run ended. A monitor that died
/// left its last checkpoint (outcome `running`) or nothing: the report is
/// then marked `monitor-lost`, and this returns the last tick it saw.
fn settle_report(plan: &Plan) -> anyhow::Result<Option<u64>> {
    let report = match plan.run_dir.report() {
        Ok(r) if r.outcome != Outcome::Running => return Ok(None),
        Ok(r) => r,
        Err(_) => Report::nothing_seen(
            &plan.scenario.name,
            plan.fleet.as_str(),
            Outcome::MonitorLost,
        ),
    };
    let seen = report.ticks;
    plan.run_dir.write_report(&Report {
        outcome: Outcome::MonitorLost,
        ..report
    })?;
    Ok(Some(seen))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: RunArgs,
    }

    /// `fleet suite` and `fleet bench` build `fleet run`'s command line from
    /// these arguments: what the run parses is what they meant.
    #[test]
    fn arguments_survive_the_command_line() {
        let plain = RunArgs::new("paper-4");
        let full = RunArgs {
            out: Some(PathBuf::from("runs/a b")),
            mode: Mode::Realtime,
            rate: Some(7.5),
            seed: Some(3),
            max_ticks: Some(40),
            fleet: Some("f-1".into()),
            shuttle: true,
            quiet: true,
            no_plot: true,
            record: true,
            deadline_ms: 300,
            kills: vec!["2@3".parse().unwrap()],
            kill_random: Some(2),
            chaos: Some(2.5),
            stops: vec!["3@10:5".parse().unwrap()],
            slow: vec!["2:300".parse().unwrap()],
            restart_after: Some(3),
            planner_fault: vec!["1:late-ms=250".parse().unwrap(), "0:hang".parse().unwrap()],
            sample_memory_at: Some(9),
            remote: vec!["hostb=3,4".parse().unwrap(), "7".parse().unwrap()],
            listen: Some("tcp/127.0.0.1:7447".into()),
            ..plain.clone()
        };
        for args in [plain, full] {
            let argv = std::iter::once("run".to_string()).chain(args.to_args());
            assert_eq!(Cli::try_parse_from(argv).unwrap().args, args);
        }
    }

    /// `new` has the command line's defaults.
    #[test]
    fn new_has_the_command_line_defaults() {
        let parsed = Cli::try_parse_from(["run", "paper-4"]).unwrap().args;
        assert_eq!(parsed, RunArgs::new("paper-4"));
    }

    #[test]
    fn bad_values_are_usage_errors() {
        for argv in [
            &["run", "paper-1", "--rate", "0"][..],
            &["run", "paper-1", "--max-ticks", "0"],
            &["run", "paper-1", "--planner-fault", "1"],
            &["run", "paper-1", "--planner-fault", "1:explode"],
        ] {
            let e = Cli::try_parse_from(argv).err().expect("refused");
            assert_eq!(e.exit_code(), 2, "{argv:?}: {e}");
        }
    }
}
