//! The monitor's loop: wake on each tick, check every new world state in
//! order, keep `latency.csv` whole after every tick and `report.json`
//! current now and then, and write the final report however the run ends.

use crate::check::Observer;
use crate::recording::Recorder;
use crate::topics::RunInfo;
use anyhow::Context;

use iceoryx2::prelude::*;
use runtime::lifecycle::{self, WorldWatch};
use runtime::signals;
use shared::run_dir::{HostLatencyRow, LatencyRow, Outcome, RobotLatencyRow, RunDir, TableWriter};
use shared::services::{self, node_names, Access, Ipc, WorldStateService, WorldStateSubscriber};
use shared::{FleetName, WorldView};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// `monitor`: watches a fleet and writes its report.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct MonitorArgs {
    /// Fleet name, as given to the world.
    #[arg(long)]
    pub fleet: String,
    /// Directory for report.json and latency.csv; without it the report
    /// goes to stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Scenario name for the report.
    #[arg(long, default_value = "unknown")]
    pub scenario_name: String,
    /// Print no progress.
    #[arg(long)]
    pub quiet: bool,
    /// How long to wait for the world to appear.
    #[arg(long, default_value_t = 10_000)]
    pub connect_timeout_ms: u64,
    /// Robots planned on a joined host, HOST=ROBOTS (repeatable): latency
    /// is split by host in report.json and latency-by-host.csv.
    #[arg(long = "host", value_name = "HOST=ROBOTS")]
    pub hosts: Vec<shared::args::HostGroup>,
    /// Record every world state checked, the plans and the findings to
    /// this MCAP file (written as PATH.part, renamed when whole); `fleet
    /// replay PATH` checks it again.
    #[arg(long, value_name = "PATH")]
    pub record: Option<PathBuf>,
}

impl MonitorArgs {
    /// Arguments for a fleet with defaults for everything else.
    pub fn new(fleet: &str) -> Self {
        Self {
            fleet: fleet.to_string(),
            out: None,
            scenario_name: "unknown".into(),
            quiet: false,
            connect_timeout_ms: 10_000,
            hosts: Vec::new(),
            record: None,
        }
    }

    /// The command line that parses back into exactly these arguments.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = vec![
            "--fleet".into(),
            self.fleet.clone(),
            "--scenario-name".into(),
            self.scenario_name.clone(),
            "--connect-timeout-ms".into(),
            self.connect_timeout_ms.to_string(),
        ];
        if let Some(out) = &self.out {
            a.extend(["--out".into(), out.display().to_string()]);
        }
        if self.quiet {
            a.push("--quiet".into());
        }
        for host in &self.hosts {
            a.extend(["--host".into(), host.to_string()]);
        }
        if let Some(path) = &self.record {
            a.extend(["--record".into(), path.display().to_string()]);
        }
        a
    }
}

/// How often, at most, report.json is brought up to date while the run
/// goes on: what a crash of the monitor would lose.
const CHECKPOINT: Duration = Duration::from_secs(1);
/// Without a terminal, a plain progress line every this many ticks.
const PLAIN_EVERY: u64 = 25;

pub fn run(args: MonitorArgs) -> anyhow::Result<i32> {
    let fleet = FleetName::new(&args.fleet)?;
    let run_dir = args.out.as_ref().map(RunDir::new);
    let node = services::node(&fleet, node_names::MONITOR)?;
    let mut observer = Observer::new(0.0).with_hosts(&args.hosts);
    let mut recorder = match &args.record {
        Some(path) => Some(Recorder::create(
            path,
            &RunInfo {
                format: crate::topics::FORMAT,
                scenario: args.scenario_name.clone(),
                fleet: fleet.as_str().to_string(),
                hosts: args.hosts.iter().map(ToString::to_string).collect(),
                clock: Some(crate::topics::Clock::Simulated),
            },
        )?),
        None => None,
    };
    let timeout = Duration::from_millis(args.connect_timeout_ms);
    // A monitor stopped before the world appeared still leaves a report,
    // of nothing, saying why.
    let watched = match lifecycle::await_service(&fleet, timeout, || {
        services::monitor_state(&node, &fleet, Access::Open)
    }) {
        Ok(None) => Ok(Outcome::Aborted),
        Ok(Some(service)) => watch(
            &node,
            &fleet,
            &service,
            &args,
            run_dir.as_ref(),
            &mut observer,
            &mut recorder,
        ),
        Err(e) => Err(e.into()),
    };
    // However watching ended, the report says what was seen. A stopping
    // world removes its services, which can fail an open the monitor was
    // making at that moment: with a signal or without a world, that is how
    // the run ended, not an error of the monitor's.
    let outcome = match watched {
        Ok(outcome) => outcome,
        Err(_) if signals::received().is_some() => Outcome::Aborted,
        Err(_) if lifecycle::live_node_pid(&node, node_names::WORLD).is_none() => {
            Outcome::WorldLost
        }
        Err(e) => return Err(e),
    };
    let report = observer.report(&args.scenario_name, fleet.as_str(), outcome);
    match &run_dir {
        Some(dir) => dir.write_report(&report)?,
        None => println!("{}", serde_json::to_string_pretty(&report)?),
    }
    if let Some(recorder) = recorder {
        let path = recorder.finish(outcome)?;
        info!(recording = %path.display(), "recording written");
    }
    info!(%outcome, passed = observer.passed(), "monitor done");
    Ok(match (outcome, signals::received()) {
        (_, Some(signal)) => signals::exit_code(signal),
        (Outcome::Aborted, None) => runtime::exit::INTERRUPTED,
        _ if observer.passed() => runtime::exit::OK,
        _ => runtime::exit::FAILED,
    })
}

/// Watches the world's stream until the run ends; returns why it ended.
fn watch(
    node: &Node<Ipc>,
    fleet: &FleetName,
    service: &WorldStateService,
    args: &MonitorArgs,
    run_dir: Option<&RunDir>,
    observer: &mut Observer,
    recorder: &mut Option<Recorder>,
) -> anyhow::Result<Outcome> {
    let mut stream = Stream::open(service, run_dir, !args.hosts.is_empty())?;
    let ticks = services::world_tick(node, fleet, Access::Open)?
        .listener_builder()
        .create()
        .context("cannot listen for ticks")?;
    let waitset = services::waitset().context("cannot create a WaitSet")?;
    let _signal_guard = signals::attach(&waitset).context("cannot watch for signals")?;
    let tick_guard = waitset
        .attach_notification(&ticks)
        .context("cannot attach the tick listener")?;
    let check_guard = waitset
        .attach_interval(lifecycle::WORLD_CHECK)
        .context("cannot attach the world check")?;
    let mut world = WorldWatch::of_world_state(service);
    let mut progress = Progress::new(args.quiet);
    let mut checkpoint = Checkpoint::new(run_dir, &args.scenario_name, fleet);
    loop {
        let mut check_due = false;
        waitset
            .wait_and_process_once(|id| {
                if id.has_event_from(&tick_guard) {
                    let _ = ticks.try_wait(|_| {});
                } else if id.has_event_from(&check_guard) {
                    check_due = true;
                }
                CallbackProgression::Continue
            })
            .context("waiting for the world failed")?;
        let ended = stream.check_new_states(observer, recorder)?;
        progress.show(observer);
        let ended = ended.or(signals::received().map(|_| Outcome::Aborted));
        let ended =
            ended.or_else(|| (check_due && !world.alive(node)).then_some(Outcome::WorldLost));
        if let Some(outcome) = ended {
            progress.clear();
            if outcome == Outcome::WorldLost {
                warn!("the world process is gone");
                eprintln!(
                    "monitor: the world of fleet {fleet} is gone; writing the report of what was seen"
                );
            }
            return Ok(outcome);
        }
        if check_due {
            checkpoint.maybe_write(observer)?;
        }
    }
}

/// The world's stream as the monitor reads it, and `latency.csv`.
struct Stream {
    states: WorldStateSubscriber,
    latency: Option<TableWriter<LatencyRow>>,
    /// With joined hosts.
    latency_by_host: Option<TableWriter<HostLatencyRow>>,
    latency_by_robot: Option<TableWriter<RobotLatencyRow>>,
    /// World states not trusted (counts out of range, unknown phase).
    rejected: u64,
}

impl Stream {
    fn open(
        service: &WorldStateService,
        run_dir: Option<&RunDir>,
        by_host: bool,
    ) -> anyhow::Result<Self> {
        let states = service
            .subscriber_builder()
            // As deep as the world made it for this fleet's size.
            .buffer_size(service.static_config().subscriber_max_buffer_size())
            .create()
            .context("cannot subscribe to the monitor stream (is another monitor running?)")?;
        Ok(Self {
            states,
            latency: run_dir.map(RunDir::create_latency).transpose()?,
            latency_by_host: run_dir
                .filter(|_| by_host)
                .map(RunDir::create_latency_by_host)
                .transpose()?,
            latency_by_robot: run_dir.map(RunDir::create_latency_by_robot).transpose()?,
            rejected: 0,
        })
    }

    /// Checks every state that came since the last look, in order (safety
    /// is judged on every tick), and ends `latency.csv` on a row boundary.
    /// Returns how the run ended if a state said it did.
    fn check_new_states(
        &mut self,
        observer: &mut Observer,
        recorder: &mut Option<Recorder>,
    ) -> anyhow::Result<Option<Outcome>> {
        let mut ended = None;
        while let Some(sample) = self
            .states
            .receive()
            .context("cannot receive a world state")?
        {
            let view = match WorldView::new(sample.user_header(), sample.payload()) {
                Ok(view) => view,
                Err(e) => {
                    self.rejected += 1;
                    warn!(
                        rejected_states = self.rejected,
                        "ignored a world state: {e}"
                    );
                    continue;
                }
            };
            observer.observe(&view);
            if let Some(r) = recorder.as_mut() {
                // A recording that cannot be written is given up, loudly;
                // the checks and the report go on without it.
                if let Err(e) = r.record(&view, observer) {
                    warn!("recording stopped: {e:#}");
                    eprintln!("monitor: recording stopped: {e:#}");
                    *recorder = None;
                }
            }
            if let (Some(w), Some(row)) = (self.latency.as_mut(), observer.tick_latency) {
                w.push(&row);
            }
            if let Some(w) = self.latency_by_host.as_mut() {
                for row in &observer.tick_host_latency {
                    w.push(row);
                }
            }
            if let Some(w) = self.latency_by_robot.as_mut() {
                for row in &observer.tick_robot_latency {
                    w.push(row);
                }
            }
            ended = Outcome::after(view.phase);
            if ended.is_some() {
                break;
            }
        }
        if let Some(w) = self.latency.as_mut() {
            w.commit()?;
        }
        if let Some(w) = self.latency_by_host.as_mut() {
            w.commit()?;
        }
        if let Some(w) = self.latency_by_robot.as_mut() {
            w.commit()?;
        }
        Ok(ended)
    }
}

/// Brings `report.json` up to date (outcome `running`) at most every
/// [`CHECKPOINT`], when ticks have passed since the last time.
struct Checkpoint<'a> {
    run_dir: Option<&'a RunDir>,
    scenario: &'a str,
    fleet: &'a FleetName,
    written: Option<(Instant, Option<u64>)>,
}

impl<'a> Checkpoint<'a> {
    fn new(run_dir: Option<&'a RunDir>, scenario: &'a str, fleet: &'a FleetName) -> Self {
        Self {
            run_dir,
            scenario,
            fleet,
            written: None,
        }
    }

    fn maybe_write(&mut self, observer: &Observer) -> anyhow::Result<()> {
        let Some(dir) = self.run_dir else {
            return Ok(());
        };
        let tick = observer.last_tick();
        let due = match self.written {
            None => tick.is_some(),
            Some((at, last)) => last != tick && at.elapsed() >= CHECKPOINT,
        };
        if due {
            dir.write_report(&observer.report(
                self.scenario,
                self.fleet.as_str(),
                Outcome::Running,
            ))?;
            self.written = Some((Instant::now(), tick));
        }
        Ok(())
    }
}

/// The status line: one line updated in place on a terminal, a plain line
/// every [`PLAIN_EVERY`] ticks otherwise, nothing with `--quiet`.
struct Progress {
    quiet: bool,
    bar: Option<indicatif::ProgressBar>,
    shown: Option<u64>,
}

impl Progress {
    fn new(quiet: bool) -> Self {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let bar = indicatif::ProgressBar::new_spinner();
            bar.set_style(
                indicatif::ProgressStyle::with_template("{spinner} {msg}")
                    .expect("static template"),
            );
            bar
        });
        Self {
            quiet,
            bar,
            shown: None,
        }
    }

    fn show(&mut self, observer: &Observer) {
        if self.quiet || observer.last_tick() == self.shown {
            return;
        }
        self.shown = observer.last_tick();
        match &self.bar {
            Some(bar) => bar.set_message(observer.status_line()),
            None if self.shown.is_some_and(|t| t % PLAIN_EVERY == 0) => {
                eprintln!("{}", observer.status_line())
            }
            None => {}
        }
    }

    fn clear(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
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
        args: MonitorArgs,
    }

    /// `new` has the command line's defaults.
    #[test]
    fn new_has_the_command_line_defaults() {
        let parsed = Cli::try_parse_from(["monitor", "--fleet", "f"])
            .unwrap()
            .args;
        assert_eq!(parsed, MonitorArgs::new("f"));
    }

    /// What the launcher means is what the monitor parses.
    #[test]
    fn arguments_survive_the_command_line() {
        let plain = MonitorArgs::new("f");
        let full = MonitorArgs {
            out: Some(PathBuf::from("runs/x y")),
            scenario_name: "crowd-20".into(),
            quiet: true,
            connect_timeout_ms: 5,
            hosts: vec!["b=3,4".parse().unwrap(), "5".parse().unwrap()],
            record: Some(PathBuf::from("runs/x y/run.mcap")),
            ..plain.clone()
        };
        for args in [plain, full] {
            let argv = std::iter::once("monitor".to_string()).chain(args.to_args());
            assert_eq!(Cli::try_parse_from(argv).unwrap().args, args);
        }
    }
}
