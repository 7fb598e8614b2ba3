//! `fleet run`'s arguments, and the command line that parses back into
//! them: how `fleet suite`, `fleet bench` and `fleet soak` start runs.

use planner::fault::Fault;
use shared::faults::Kill;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::str::FromStr;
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
    /// the plans and the monitor's findings, on the topics `fleet foxglove`
    /// serves (the scene as the Foxglove SDK's SceneUpdate, the rest JSON),
    /// for Foxglove to open. `fleet replay RUN_DIR/run.mcap` checks it
    /// again.
    #[arg(long)]
    pub record: bool,
    /// Serve the run to Foxglove, live, at ADDR (default 127.0.0.1:8765;
    /// give it after the scenario): `fleet foxglove` started beside the
    /// fleet, which prints the ws:// address to open (not with --quiet:
    /// give a port then, not 0). Needs a build with `--features foxglove`.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = shared::args::FOXGLOVE_LISTEN)]
    pub foxglove: Option<SocketAddr>,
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
    /// wrong-tick, non-finite-terms, negative-term, late-ms=N, leak).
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
            foxglove: None,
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
        opt("--foxglove", self.foxglove.map(|a| a.to_string()));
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
            foxglove: Some("127.0.0.1:9000".parse().unwrap()),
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
