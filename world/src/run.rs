//! The world's loop: before each tick the fault schedule acts
//! ([`crate::schedule`]), then the tick is published ([`crate::ports`]), its
//! plans collected ([`crate::collect`]), recorded in `trajectory.csv`, and
//! the simulation stepped ([`crate::sim`]).

use crate::collect::{detect_lost_planners, Closed, Collector};
use crate::ports::Ports;
use crate::reaper::Reaper;
use crate::schedule::FaultSchedule;
use crate::sim::{AcceptedPlan, Sim};
use anyhow::Context;
use runtime::lifecycle;
use runtime::signals;
use shared::run_dir::{MemorySample, RunDir, TableWriter, TrajectoryRow};
use shared::scenario::Scenario;
use shared::services::{self, node_names};
use shared::world_state::WorldWriter;
use shared::{FleetName, Phase, RobotStatus};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tracing::{debug_span, info, warn};

/// How ticks advance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// Wait for every live planner's plan (up to the deadline), then step:
    /// reproducible, as fast as the machine allows.
    Lockstep,
    /// Tick at a fixed rate; a plan that misses its tick is a miss.
    Realtime,
}

impl Mode {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Lockstep => "lockstep",
            Self::Realtime => "realtime",
        }
    }
}

/// `world`: the process that owns the truth.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct WorldArgs {
    /// Fleet name; isolates this fleet's shared memory from every other.
    #[arg(long)]
    pub fleet: String,
    /// Scenario: a .toml path or a built-in name (see `fleet scenarios`).
    #[arg(long)]
    pub scenario: String,
    /// Directory for trajectory.csv; nothing is written without it.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
    /// Tick rate in Hz for real-time mode (implies `--mode realtime`).
    #[arg(long, value_parser = shared::args::tick_rate)]
    pub rate: Option<f64>,
    /// Lockstep: how long to wait for a tick's plans before robots hold.
    #[arg(long, default_value_t = 1000)]
    pub deadline_ms: u64,
    /// How long to wait for every planner (and the monitor) before tick 0.
    #[arg(long, default_value_t = 10_000)]
    pub startup_timeout_ms: u64,
    /// Do not start before a monitor subscribes (the launcher sets this).
    #[arg(long)]
    pub expect_monitor: bool,
    /// Override the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override the scenario's `world.max_ticks`.
    #[arg(long)]
    pub max_ticks: Option<u64>,
    /// SIGKILL robot ROBOT's planner just before tick TICK (repeatable).
    #[arg(long = "kill", value_name = "ROBOT@TICK")]
    pub kills: Vec<shared::faults::Kill>,
    /// SIGSTOP robot ROBOT's planner just before tick TICK and SIGCONT it
    /// just before tick TICK + TICKS (repeatable): a hung planner.
    #[arg(long = "stop", value_name = "ROBOT@TICK:TICKS")]
    pub stops: Vec<shared::faults::Stop>,
    /// A killed planner is restarted (by the launcher) this many ticks
    /// later; in lockstep the world holds that tick until it has joined,
    /// at most one deadline long, so seeded runs stay reproducible.
    #[arg(long, value_name = "TICKS")]
    pub restart_after: Option<u64>,
    /// Write memory.json into --out: the RSS and PSS of every process of
    /// the fleet, taken just before tick TICK is published.
    #[arg(long, value_name = "TICK")]
    pub sample_memory_at: Option<u64>,
}

impl WorldArgs {
    /// Arguments for a fleet with defaults for everything else.
    pub fn new(fleet: &str, scenario: &str) -> Self {
        Self {
            fleet: fleet.to_string(),
            scenario: scenario.to_string(),
            out: None,
            mode: Mode::Lockstep,
            rate: None,
            deadline_ms: 1000,
            startup_timeout_ms: 10_000,
            expect_monitor: false,
            seed: None,
            max_ticks: None,
            kills: Vec::new(),
            stops: Vec::new(),
            restart_after: None,
            sample_memory_at: None,
        }
    }

    /// The command line that parses back into exactly these arguments.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = vec![
            "--fleet".into(),
            self.fleet.clone(),
            "--scenario".into(),
            self.scenario.clone(),
            "--mode".into(),
            self.mode.name().into(),
            "--deadline-ms".into(),
            self.deadline_ms.to_string(),
            "--startup-timeout-ms".into(),
            self.startup_timeout_ms.to_string(),
        ];
        if let Some(out) = &self.out {
            a.extend(["--out".into(), out.display().to_string()]);
        }
        if let Some(rate) = self.rate {
            a.extend(["--rate".into(), rate.to_string()]);
        }
        if self.expect_monitor {
            a.push("--expect-monitor".into());
        }
        if let Some(seed) = self.seed {
            a.extend(["--seed".into(), seed.to_string()]);
        }
        if let Some(max_ticks) = self.max_ticks {
            a.extend(["--max-ticks".into(), max_ticks.to_string()]);
        }
        for kill in &self.kills {
            a.extend(["--kill".into(), kill.to_string()]);
        }
        for stop in &self.stops {
            a.extend(["--stop".into(), stop.to_string()]);
        }
        if let Some(after) = self.restart_after {
            a.extend(["--restart-after".into(), after.to_string()]);
        }
        if let Some(tick) = self.sample_memory_at {
            a.extend(["--sample-memory-at".into(), tick.to_string()]);
        }
        a
    }

    fn realtime(&self) -> bool {
        self.rate.is_some() || self.mode == Mode::Realtime
    }

    /// The scenario with the overrides of the command line.
    fn scenario(&self) -> anyhow::Result<Scenario> {
        let mut scenario = Scenario::load(&self.scenario)?;
        if let Some(seed) = self.seed {
            scenario.seed = seed;
        }
        if let Some(max_ticks) = self.max_ticks {
            scenario.world.max_ticks = max_ticks;
        }
        Ok(scenario)
    }

    /// How long ticks last: real time ticks every period and a plan is due
    /// within its tick; lockstep waits up to the deadline.
    fn clock(&self) -> TickClock {
        let period = Duration::from_secs_f64(1.0 / self.rate.unwrap_or(10.0));
        TickClock {
            period: self.realtime().then_some(period),
            deadline: if self.realtime() {
                period
            } else {
                Duration::from_millis(self.deadline_ms)
            },
            next_tick_at: Instant::now(),
            behind: false,
        }
    }
}

/// When each tick closes.
struct TickClock {
    /// Real time: the fixed tick period.
    period: Option<Duration>,
    /// How long a tick waits for its plans (a restarted planner, to join).
    deadline: Duration,
    next_tick_at: Instant,
    /// The last tick fell behind the schedule: say so once per streak.
    behind: bool,
}

impl TickClock {
    /// When the tick published now closes: in real time one period after
    /// the last tick closed, on a fixed schedule. A world that fell behind
    /// that schedule (its own work, or the machine, held it up) by more than
    /// half a period gives the tick a whole period from now instead: closing
    /// it early would leave most plans missing, and the world's work on
    /// missing plans would keep it behind for good. The first tick of a
    /// streak behind is a warning, with tick `tick` and how far behind.
    fn close_at(&mut self, tick: u64) -> Instant {
        let now = Instant::now();
        match self.period {
            Some(period) => {
                if tick == 0 {
                    // The schedule starts once tick 0 is out: its publish
                    // is the first to touch the shared memory (55 ms at
                    // 256 robots), which is no slip.
                    self.next_tick_at = now;
                }
                let due = self.next_tick_at;
                self.next_tick_at += period;
                let behind = self.next_tick_at < now + period / 2;
                if behind {
                    self.next_tick_at = now + period;
                    if !self.behind {
                        let late_ms = now.saturating_duration_since(due).as_secs_f64() * 1e3;
                        warn!(
                            tick,
                            late_ms = format_args!("{late_ms:.1}"),
                            "the world fell behind its real-time schedule by over half a \
                             period; the tick gets a whole period from now"
                        );
                    }
                }
                self.behind = behind;
                self.next_tick_at
            }
            None => now + self.deadline,
        }
    }
}

/// How the world's run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WorldExit {
    /// Every robot arrived or `max_ticks` was reached.
    Finished,
    /// A signal stopped it; the last sample said `Aborted`.
    Signalled(i32),
}

impl WorldExit {
    /// The world's exit code: whether robots arrived is the monitor's verdict.
    pub fn code(self) -> i32 {
        match self {
            Self::Finished => runtime::exit::OK,
            Self::Signalled(signal) => signals::exit_code(signal),
        }
    }
}

/// Writes tick `sim.tick` to `trajectory.csv`, whole: the positions
/// published at the tick, each robot's status, and, from `accepted` (robot
/// by robot), the terms of each plan accepted for it.
pub fn record(
    trajectory: &mut TableWriter<TrajectoryRow>,
    sim: &Sim,
    accepted: Option<&[Option<AcceptedPlan>]>,
) -> anyhow::Result<()> {
    for (i, r) in sim.robots().iter().enumerate() {
        let plan = accepted.and_then(|a| a[i]);
        trajectory.push(&TrajectoryRow {
            tick: sim.tick,
            robot: r.id,
            x: r.position[0],
            y: r.position[1],
            theta: r.heading,
            terms: plan.map(|a| [a.plan.g, a.plan.g1, a.plan.g2, a.plan.g3]),
            status: RobotStatus::from_wire(r.status),
        });
    }
    trajectory.commit()?;
    Ok(())
}

pub fn run(args: WorldArgs) -> anyhow::Result<WorldExit> {
    let fleet = FleetName::new(&args.fleet)?;
    let scenario = args.scenario()?;
    // Run without the launcher, the world checks its own limit.
    runtime::open_files::ensure_for(scenario.robots.len())?;
    let mut clock = args.clock();

    // Stopped before it got going: nothing made, nothing to undo.
    if let Some(signal) = signals::received() {
        return Ok(WorldExit::Signalled(signal));
    }
    // Scanning for dead nodes on every service it creates would read every
    // planner's node a thousand times over: once, here, is enough.
    let node = services::node_with(
        &fleet,
        node_names::WORLD,
        services::DeadNodeCleanup::Explicit,
    )?;
    node.try_cleanup_dead_nodes();
    let mut reaper = Reaper::new(node.config());
    let n = scenario.robots.len();
    let Some(ports) = Ports::create(&node, &fleet, &scenario)? else {
        let signal = signals::received().expect("creation stops only for a signal");
        return Ok(WorldExit::Signalled(signal));
    };
    let waitset = services::waitset().context("cannot create a WaitSet")?;
    let _signal_guard = signals::attach(&waitset).context("cannot watch for signals")?;
    let ready_guard = waitset
        .attach_notification(&ports.ready)
        .context("cannot attach the plan listener")?;
    let run_dir = args.out.as_ref().map(RunDir::new);
    let mut trajectory = run_dir
        .as_ref()
        .map(RunDir::create_trajectory)
        .transpose()?;
    let mut schedule = FaultSchedule::new(&args.kills, &args.stops, args.restart_after, n);
    let mut sim = Sim::new(scenario);
    let mut collector = Collector::new(n);
    let mut writer = WorldWriter::default();

    let startup = Duration::from_millis(args.startup_timeout_ms);
    let mut stop = !ports.wait_for_fleet(&waitset, args.expect_monitor, startup)?;
    info!(fleet = %fleet, robots = n, realtime = args.realtime(), "world starts ticking");
    let mut recorded = None;
    loop {
        stop |= signals::received().is_some();
        if !stop {
            let lockstep = clock.period.is_none();
            let _span = debug_span!(target: "tick", "faults", tick = sim.tick).entered();
            schedule.before_publish(&waitset, &ports, &mut sim, clock.deadline, lockstep);
            if let (Some(dir), true) = (&run_dir, args.sample_memory_at == Some(sim.tick)) {
                // Between ticks: the sample's cost lands in no round trip.
                dir.write_memory(&MemorySample {
                    tick: sim.tick,
                    processes: lifecycle::fleet_memory(&node),
                })?;
            }
        }
        ports.rejoin_planners(&mut sim);
        let phase = if stop {
            Phase::Aborted
        } else if sim.finished() {
            Phase::Finished
        } else {
            Phase::Running
        };
        let publish_ns = {
            let _span = debug_span!(target: "tick", "publish", tick = sim.tick).entered();
            ports.publish(&mut writer, &sim, phase, clock.period.is_some())?
        };
        if phase != Phase::Running {
            // A run stopped mid-tick has recorded this tick already.
            if let (Some(t), false) = (trajectory.as_mut(), recorded == Some(sim.tick)) {
                record(t, &sim, None)?;
            }
            if phase == Phase::Finished && args.expect_monitor {
                ports.await_monitor_leaving(Duration::from_secs(2));
            }
            info!(tick = sim.tick, ?phase, "world done");
            return Ok(match signals::received() {
                Some(signal) if phase == Phase::Aborted => WorldExit::Signalled(signal),
                _ => WorldExit::Finished,
            });
        }
        let close_at = clock.close_at(sim.tick);
        let realtime = clock.period.is_some();
        let closed = {
            let _span = debug_span!(target: "tick", "collect", tick = sim.tick).entered();
            collector.collect(&waitset, &ready_guard, &ports, &mut sim, close_at, realtime)?
        };
        stop |= closed == Closed::BySignal;
        if !stop {
            let lost = {
                let _span = debug_span!(target: "tick", "detect_lost", tick = sim.tick).entered();
                detect_lost_planners(&mut sim, &ports, collector.missing())
            };
            if lost {
                reaper.request();
            }
            for i in collector.replaced_planners(&ports, &sim) {
                warn!(
                    robot = i,
                    tick = sim.tick,
                    "planner process was replaced (restarted before its death was seen): an outage"
                );
                sim.mark_lost(i);
            }
            collector.forget_lost(&sim);
        }
        sim.previous_round_trip_ns = collector.round_trip_ns(publish_ns);
        if let Some(t) = trajectory.as_mut() {
            let _span = debug_span!(target: "tick", "record", tick = sim.tick).entered();
            record(t, &sim, Some(collector.accepted()))?;
            recorded = Some(sim.tick);
        }
        if !stop {
            let _span = debug_span!(target: "tick", "step", tick = sim.tick).entered();
            sim.step(collector.accepted());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: WorldArgs,
    }

    fn parse(args: &[String]) -> WorldArgs {
        Cli::try_parse_from(std::iter::once("world".to_string()).chain(args.iter().cloned()))
            .unwrap()
            .args
    }

    /// The launcher builds a world's command line from these arguments;
    /// what the world parses is what the launcher meant.
    #[test]
    fn arguments_survive_the_command_line() {
        let plain = WorldArgs::new("f", "paper-4");
        assert_eq!(parse(&plain.to_args()), plain);
        let full = WorldArgs {
            out: Some(PathBuf::from("/tmp/run dir")),
            mode: Mode::Realtime,
            rate: Some(12.5),
            deadline_ms: 300,
            startup_timeout_ms: 50,
            expect_monitor: true,
            seed: Some(u64::MAX),
            max_ticks: Some(7),
            kills: vec!["2@3".parse().unwrap(), "0@1".parse().unwrap()],
            stops: vec!["3@10:5".parse().unwrap()],
            restart_after: Some(4),
            sample_memory_at: Some(15),
            ..plain
        };
        assert_eq!(parse(&full.to_args()), full);
    }

    /// `new` gives exactly what the command line gives with nothing but the
    /// required arguments: the defaults are the same in both.
    #[test]
    fn new_has_the_command_line_defaults() {
        let args = ["--fleet", "f", "--scenario", "paper-4"].map(String::from);
        assert_eq!(parse(&args), WorldArgs::new("f", "paper-4"));
    }

    #[test]
    fn a_rate_out_of_range_is_a_usage_error() {
        for rate in ["0", "-3", "inf"] {
            let e =
                Cli::try_parse_from(["world", "--fleet", "f", "--scenario", "s", "--rate", rate])
                    .err()
                    .expect("refused");
            assert_eq!(e.exit_code(), 2, "{rate}: {e}");
        }
    }
}
