//! `fleet run`: start a fleet as separate OS processes and supervise it.

use crate::{signals, summary};
use anyhow::{bail, Context};
use shared::exit::BadInput;
use shared::scenario::Scenario;
use shared::FleetName;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant, SystemTime};
use world::run::Mode;

/// `fleet run`: launch a fleet and wait for the end.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// Scenario: a .toml path or a built-in name (`fleet scenarios` lists them).
    pub scenario: String,
    /// Run directory (default runs/<scenario>-<time>): report.json,
    /// trajectory.csv, pids.json, scenario.toml.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
    /// Tick rate in Hz (implies --mode realtime; default 10 Hz there).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Override the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override the scenario's world.max_ticks.
    #[arg(long)]
    pub max_ticks: Option<u64>,
    /// Fleet name (default <scenario>-<launcher pid>); two fleets with
    /// different names run side by side.
    #[arg(long)]
    pub fleet: Option<String>,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
    /// Do not draw the plots at the end (see `fleet plot`).
    #[arg(long)]
    pub no_plot: bool,
    /// Lockstep: how long the world waits for a tick's plans.
    #[arg(long, default_value_t = 1000)]
    pub deadline_ms: u64,
    /// Fault injection: SIGKILL robot ROBOT's planner just before tick TICK
    /// (repeatable), e.g. --kill 2@3 --kill 4@5.
    #[arg(long = "kill", value_name = "ROBOT@TICK")]
    pub kills: Vec<shared::faults::Kill>,
    /// Fault injection: SIGKILL K distinct planners at random ticks, drawn
    /// from the scenario seed.
    #[arg(long, value_name = "K")]
    pub kill_random: Option<u32>,
    /// Restart each killed planner this many ticks later (also one killed
    /// by hand). Without it, killed planners stay dead and their robots hold.
    #[arg(long, value_name = "TICKS")]
    pub restart_after: Option<u64>,
    /// Test fixture: start robot ROBOT's planner misbehaving (ROBOT:FAULT,
    /// FAULT one of crash-at=N, hang, nan, far, wrong-id, late-ms=N).
    #[arg(long, value_name = "ROBOT:FAULT", hide = true)]
    pub planner_fault: Vec<String>,
}

/// How long processes get to exit on their own before being killed.
const GRACE: Duration = Duration::from_millis(1500);
const POLL: Duration = Duration::from_millis(20);

/// The processes of one fleet. Dropping it kills whatever still runs, so
/// no error path leaves an orphan.
struct Fleet {
    world: Child,
    monitor: Child,
    planners: Vec<Child>,
}

impl Fleet {
    fn all_mut(&mut self) -> impl Iterator<Item = &mut Child> {
        std::iter::once(&mut self.world)
            .chain(std::iter::once(&mut self.monitor))
            .chain(self.planners.iter_mut())
    }
}

impl Drop for Fleet {
    fn drop(&mut self) {
        for child in self.all_mut() {
            if child.try_wait().ok().flatten().is_none() {
                let _ = child.kill();
                let _ = child.wait();
            }
        }
    }
}

/// Starts a process of the fleet, named (argv[0]) by its role so `ps` shows
/// one `planner` per robot. The small role binary next to `fleet` is used
/// when it was built (`cargo build` builds it): it touches fewer pages than
/// the whole launcher, which is most of a planner's resident set. Otherwise
/// `fleet <role>` does the same job.
pub(crate) fn spawn(role: &str, args: &[String], quiet: bool) -> anyhow::Result<Child> {
    let exe = std::env::current_exe().context("cannot find the fleet executable")?;
    let launcher = std::process::id() as libc::pid_t;
    let sibling = exe.with_file_name(role);
    let mut command = if sibling.is_file() {
        Command::new(sibling)
    } else {
        let mut c = Command::new(exe);
        c.arg(role);
        c
    };
    command.arg0(role).args(args).stdin(Stdio::null());
    if quiet {
        command.stdout(Stdio::null());
        // --quiet: only errors, unless the user asked for logs.
        if std::env::var_os("RUST_LOG").is_none() {
            command.env("RUST_LOG", "error");
        }
    }
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        command.pre_exec(move || {
            // Own process group: a terminal's Ctrl-C reaches the launcher
            // only, which then shuts the fleet down in order.
            libc::setpgid(0, 0);
            // If the launcher dies, even by SIGKILL, the child is told to
            // terminate; iceoryx2's handler then exits it cleanly.
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            if libc::getppid() != launcher {
                libc::_exit(shared::exit::FAILED);
            }
            Ok(())
        });
    }
    command
        .spawn()
        .with_context(|| format!("cannot start the {role} process"))
}

fn default_out_dir(name: &str) -> PathBuf {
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

/// Waits for `child` up to `timeout`; None if it is still running.
fn wait_for(child: &mut Child, timeout: Duration) -> anyhow::Result<Option<ExitStatus>> {
    let until = Instant::now() + timeout;
    loop {
        if let Some(status) = child.try_wait()? {
            return Ok(Some(status));
        }
        if Instant::now() >= until {
            return Ok(None);
        }
        std::thread::sleep(POLL);
    }
}

/// Waits for all `children` up to `timeout` together, then kills those
/// still running.
fn reap_together(children: &mut [Child], timeout: Duration) -> anyhow::Result<()> {
    let until = Instant::now() + timeout;
    loop {
        let mut running = 0;
        for child in children.iter_mut() {
            if child.try_wait()?.is_none() {
                running += 1;
            }
        }
        if running == 0 {
            return Ok(());
        }
        if Instant::now() >= until {
            break;
        }
        std::thread::sleep(POLL);
    }
    for child in children.iter_mut() {
        if child.try_wait()?.is_none() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
    Ok(())
}

fn write_pids(path: &Path, fleet: &Fleet) -> anyhow::Result<()> {
    let planners: serde_json::Map<String, serde_json::Value> = fleet
        .planners
        .iter()
        .enumerate()
        .map(|(i, c)| (i.to_string(), c.id().into()))
        .collect();
    let json = serde_json::json!({ "world": fleet.world.id(), "monitor": fleet.monitor.id(), "planners": planners });
    std::fs::write(path, serde_json::to_string_pretty(&json)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Watches the fleet's ticks through its own subscriber, to time restarts.
/// Signals stay with the launcher's own handler.
pub(crate) struct TickWatch {
    fleet: FleetName,
    node: Option<iceoryx2::node::Node<shared::services::Ipc>>,
    subscriber: Option<shared::services::WorldStateSubscriber>,
    latest: Option<u64>,
}

impl TickWatch {
    pub(crate) fn new(fleet: &FleetName) -> Self {
        Self {
            fleet: fleet.clone(),
            node: None,
            subscriber: None,
            latest: None,
        }
    }

    /// Watches through `node`, the launcher's claim on the fleet, instead
    /// of making a second node of its own.
    pub(crate) fn with_node(
        fleet: &FleetName,
        node: iceoryx2::node::Node<shared::services::Ipc>,
    ) -> Self {
        Self {
            node: Some(node),
            ..Self::new(fleet)
        }
    }

    /// Stops watching (the subscriber goes) and gives the node back.
    pub(crate) fn into_node(self) -> Option<iceoryx2::node::Node<shared::services::Ipc>> {
        self.node
    }

    /// The newest tick published so far, if any.
    pub(crate) fn latest(&mut self) -> Option<u64> {
        use iceoryx2::prelude::SignalHandlingMode;
        use shared::services::{self, node_names, Access};
        if self.node.is_none() {
            self.node = services::node(
                &self.fleet,
                node_names::LAUNCHER,
                SignalHandlingMode::Disabled,
            )
            .ok();
        }
        if let (Some(node), None) = (&self.node, &self.subscriber) {
            // The world creates the service; until then there is no tick.
            if let Ok(service) = services::world_state(node, &self.fleet, Access::Open) {
                self.subscriber = service.subscriber_builder().create().ok();
            }
        }
        if let Some(sub) = &self.subscriber {
            while let Ok(Some(sample)) = sub.receive() {
                self.latest = Some(sample.user_header().tick);
            }
        }
        self.latest
    }
}

/// The planner restarts the launcher owes.
struct Restarts {
    after: Option<u64>,
    /// Scheduled kills not yet seen to happen.
    scheduled: Vec<shared::faults::Kill>,
    /// (robot, tick at which it must be back).
    due: Vec<(usize, u64)>,
}

impl Restarts {
    /// A planner died. A scheduled kill is restarted on the world's schedule
    /// (the world holds that tick for it); any other death `after` ticks
    /// from the last tick seen.
    fn planner_died(&mut self, robot: usize, latest: Option<u64>) {
        let Some(after) = self.after else { return };
        let tick_now = latest.unwrap_or(0);
        let scheduled = self
            .scheduled
            .iter()
            .position(|k| k.robot as usize == robot && k.tick <= tick_now + 1);
        let back_at = match scheduled {
            Some(i) => self.scheduled.remove(i).tick + after,
            None => tick_now + after,
        };
        self.due.push((robot, back_at));
    }

    /// Robots whose planner must start now: one tick early, so it has
    /// joined when the world publishes the tick it is due back at.
    fn take_due(&mut self, latest: Option<u64>) -> Vec<usize> {
        let Some(tick) = latest else {
            return Vec::new();
        };
        let (now, later): (Vec<_>, Vec<_>) = self.due.iter().partition(|(_, at)| tick + 1 >= *at);
        self.due = later;
        now.into_iter().map(|(r, _)| r).collect()
    }
}

fn parse_planner_faults(specs: &[String], robots: usize) -> anyhow::Result<Vec<Option<String>>> {
    let mut faults = vec![None; robots];
    for spec in specs {
        let (robot, fault) = spec
            .split_once(':')
            .ok_or_else(|| BadInput(format!("--planner-fault {spec:?} is not ROBOT:FAULT")))?;
        let robot: usize = robot
            .parse()
            .map_err(|_| BadInput(format!("--planner-fault {spec:?}: bad robot id")))?;
        if robot >= robots {
            return Err(BadInput(format!(
                "--planner-fault {spec:?}: the scenario has {robots} robots"
            ))
            .into());
        }
        faults[robot] = Some(fault.to_string());
    }
    Ok(faults)
}

fn planner_args(fleet: &str, robot: usize, fault: Option<&String>) -> Vec<String> {
    let mut args = vec![
        "--fleet".into(),
        fleet.to_string(),
        "--robot".into(),
        robot.to_string(),
    ];
    if let Some(f) = fault {
        args.extend(["--fault".into(), f.clone()]);
    }
    args
}

pub fn run(args: RunArgs) -> anyhow::Result<i32> {
    let mut scenario = Scenario::load(&args.scenario)?;
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    if let Some(max_ticks) = args.max_ticks {
        if max_ticks == 0 {
            return Err(BadInput("--max-ticks must be at least 1".into()).into());
        }
        scenario.world.max_ticks = max_ticks;
    }
    if let Some(rate) = args.rate {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(BadInput(format!(
                "--rate must be a positive number of Hz, got {rate}"
            ))
            .into());
        }
    }
    let robots = scenario.robots.len();
    let mut kills = args.kills.clone();
    if let Some(bad) = kills.iter().find(|k| k.robot as usize >= robots) {
        return Err(BadInput(format!(
            "--kill {bad}: the scenario has {robots} robots (ids 0..{})",
            robots - 1
        ))
        .into());
    }
    if let Some(k) = args.kill_random {
        // Kill ticks fall inside the run: up to the time the longest
        // straight path needs.
        let longest = scenario
            .robots
            .iter()
            .map(|r| {
                ((r.goal[0] - r.start[0]).hypot(r.goal[1] - r.start[1])
                    / scenario.planner.step_radius)
                    .ceil() as u64
            })
            .max()
            .unwrap_or(1)
            .min(scenario.world.max_ticks);
        kills.extend(shared::faults::random_kills(
            scenario.seed,
            robots as u32,
            k,
            longest.max(1),
        ));
    }
    let faults = parse_planner_faults(&args.planner_fault, robots)?;
    let fleet_name = args
        .fleet
        .clone()
        .unwrap_or_else(|| fleet_name_for(&scenario.name));
    let fleet = FleetName::new(&fleet_name)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out_dir(&scenario.name));
    std::fs::create_dir_all(&out)
        .with_context(|| format!("cannot create the run directory {}", out.display()))?;
    let scenario_path = out.join("scenario.toml");
    std::fs::write(&scenario_path, scenario.to_toml())
        .with_context(|| format!("cannot write {}", scenario_path.display()))?;

    // After any crash of a fleet of this name, start from nothing; refuse
    // if one is running. The claim keeps the name visibly in use until the
    // children have made their own nodes.
    let claim = shared::services::claim_fleet(&fleet)?;
    signals::install();
    let out_arg = out.display().to_string();
    let mut world_args = vec![
        "--fleet".into(),
        fleet_name.clone(),
        "--scenario".into(),
        scenario_path.display().to_string(),
        "--out".into(),
        out_arg.clone(),
        "--expect-monitor".into(),
        "--deadline-ms".into(),
        args.deadline_ms.to_string(),
    ];
    for kill in &kills {
        world_args.extend(["--kill".into(), kill.to_string()]);
    }
    if let Some(after) = args.restart_after {
        world_args.extend(["--restart-after".into(), after.to_string()]);
    }
    if let Some(rate) = args.rate {
        world_args.extend(["--rate".into(), rate.to_string()]);
    } else if args.mode == Mode::Realtime {
        world_args.extend(["--mode".into(), "realtime".into()]);
    }
    let started = Instant::now();
    let world = spawn("world", &world_args, args.quiet)?;
    let mut monitor_args = vec![
        "--fleet".into(),
        fleet_name.clone(),
        "--out".into(),
        out_arg,
        "--scenario-name".into(),
        scenario.name.clone(),
    ];
    if args.quiet {
        monitor_args.push("--quiet".into());
    }
    let monitor = spawn("monitor", &monitor_args, args.quiet);
    let mut fleet_procs = Fleet {
        world,
        monitor: monitor?,
        planners: Vec::new(),
    };
    for (robot, fault) in faults.iter().enumerate() {
        let planner = spawn(
            "planner",
            &planner_args(&fleet_name, robot, fault.as_ref()),
            args.quiet,
        )?;
        fleet_procs.planners.push(planner);
    }
    write_pids(&out.join("pids.json"), &fleet_procs)?;
    if !args.quiet {
        println!(
            "fleet {fleet} ({} robots): world pid {}, monitor pid {}, planner pids {}",
            scenario.robots.len(),
            fleet_procs.world.id(),
            fleet_procs.monitor.id(),
            fleet_procs
                .planners
                .iter()
                .enumerate()
                .map(|(i, c)| format!("{i}:{}", c.id()))
                .collect::<Vec<_>>()
                .join(" ")
        );
        println!("run directory: {}", out.display());
    }

    if !args.quiet && !kills.is_empty() {
        let list: Vec<String> = kills.iter().map(|k| k.to_string()).collect();
        println!("fault injection: SIGKILL planners at {}", list.join(" "));
    }

    // Supervise until the world ends or a signal arrives.
    let mut ticks = TickWatch::with_node(&fleet, claim);
    let mut restarts = Restarts {
        after: args.restart_after,
        scheduled: kills.clone(),
        due: Vec::new(),
    };
    let mut planner_done = vec![false; robots];
    let mut interrupted = None;
    let world_status = loop {
        if let Some(signal) = signals::received() {
            interrupted = Some(signal);
            // The world publishes an Aborted state; everyone else follows.
            unsafe { libc::kill(fleet_procs.world.id() as libc::pid_t, libc::SIGTERM) };
            break wait_for(&mut fleet_procs.world, GRACE)?;
        }
        if let Some(status) = fleet_procs.world.try_wait()? {
            break Some(status);
        }
        let latest = ticks.latest();
        for (robot, done) in planner_done.iter_mut().enumerate() {
            if !*done {
                if let Some(status) = fleet_procs.planners[robot].try_wait()? {
                    *done = true;
                    // A planner exits 0 when the world finishes; anything
                    // else is a death the fleet has to survive.
                    if !status.success() {
                        if !args.quiet {
                            println!(
                                "planner {robot} (pid {}) died: {status}",
                                fleet_procs.planners[robot].id()
                            );
                        }
                        restarts.planner_died(robot, latest);
                    }
                }
            }
        }
        let due = restarts.take_due(latest);
        for &robot in &due {
            // A restarted planner is a healthy one: no fault fixture.
            fleet_procs.planners[robot] = spawn(
                "planner",
                &planner_args(&fleet_name, robot, None),
                args.quiet,
            )?;
            planner_done[robot] = false;
            if !args.quiet {
                println!(
                    "planner {robot} restarted (pid {})",
                    fleet_procs.planners[robot].id()
                );
            }
        }
        if !due.is_empty() {
            write_pids(&out.join("pids.json"), &fleet_procs)?;
        }
        std::thread::sleep(POLL);
    };
    let claim = ticks.into_node();
    // The monitor writes the report once it sees the last state (or notices
    // the world is gone), then exits.
    let monitor_status = wait_for(&mut fleet_procs.monitor, GRACE + Duration::from_secs(1))?;
    if interrupted.is_some() {
        // A planner still starting up has no world to hear the abort from.
        // Waiting for the monitor first gives it time to finish making its
        // node, and with it iceoryx2's handler: a planner signalled while
        // making its node dies half-way and leaves an empty node directory.
        for planner in &mut fleet_procs.planners {
            if planner.try_wait()?.is_none() {
                // SAFETY: kill(2) on a child of ours that has not been
                // reaped, so its pid cannot have been reused.
                unsafe { libc::kill(planner.id() as libc::pid_t, libc::SIGTERM) };
            }
        }
    }
    // One grace period for all of them, not one each: a hundred planners
    // must not take minutes to stop.
    reap_together(&mut fleet_procs.planners, GRACE)?;
    drop(fleet_procs);
    drop(claim);
    // Every process of the fleet has been reaped: iceoryx2's management
    // file in /dev/shm and whatever a killed process left in /tmp/iceoryx2
    // are ours to remove (refused, harmlessly, if one still lived).
    let _ = shared::services::reset_stale_fleet(&fleet);
    let elapsed = started.elapsed();

    if let Some(signal) = interrupted {
        if !args.quiet {
            eprintln!(
                "interrupted; the report holds what happened up to now: {}",
                out.join("report.json").display()
            );
        }
        return Ok(signals::exit_code(signal));
    }
    match world_status {
        Some(s) if s.success() => {}
        other => bail!("the world process failed ({other:?}); see its messages above"),
    }
    if !args.quiet {
        summary::print(&out, elapsed)?;
    }
    if !args.no_plot {
        match crate::plot::plot_run(&out) {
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
    }
    Ok(match monitor_status {
        Some(s) if s.success() => shared::exit::OK,
        Some(_) => shared::exit::FAILED,
        None => bail!("the monitor did not finish; no trustworthy report"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::faults::Kill;

    #[test]
    fn scheduled_kills_restart_on_schedule_others_after_the_tick_seen() {
        let mut r = Restarts {
            after: Some(3),
            scheduled: vec![Kill { robot: 2, tick: 5 }],
            due: Vec::new(),
        };
        r.planner_died(2, Some(4)); // the world killed it before publishing 5
        r.planner_died(1, Some(6)); // killed by hand
        assert_eq!(r.due, vec![(2, 8), (1, 9)]);
        assert!(r.take_due(Some(6)).is_empty());
        assert_eq!(r.take_due(Some(7)), vec![2], "started one tick early");
        assert_eq!(r.take_due(Some(8)), vec![1]);
        assert!(r.due.is_empty());
    }

    #[test]
    fn without_restart_after_nothing_restarts() {
        let mut r = Restarts {
            after: None,
            scheduled: vec![],
            due: Vec::new(),
        };
        r.planner_died(0, Some(3));
        assert!(r.take_due(Some(100)).is_empty());
    }
}
