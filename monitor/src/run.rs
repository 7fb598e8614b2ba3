//! The monitor's iceoryx2 loop.

use crate::check::Observer;
use anyhow::Context;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use shared::services::{self, node_names, Access, Ipc};
use shared::FleetName;
use shared::Phase;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::Duration;
use tracing::{info, warn};

/// `monitor`: watches a fleet and writes its report.
#[derive(Debug, Clone, clap::Args)]
pub struct MonitorArgs {
    /// Fleet name, as given to the world.
    #[arg(long)]
    pub fleet: String,
    /// Directory for report.json; without it the report goes to stdout.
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
}

const WORLD_CHECK: Duration = Duration::from_millis(400);
/// Without a terminal, a plain progress line every this many ticks.
const PLAIN_EVERY: u64 = 25;

pub fn run(args: MonitorArgs) -> anyhow::Result<i32> {
    services::quiet_iceoryx2_logs();
    let fleet = FleetName::new(&args.fleet)?;
    let node = services::node(
        &fleet,
        node_names::MONITOR,
        SignalHandlingMode::HandleTerminationRequests,
    )?;
    let timeout = Duration::from_millis(args.connect_timeout_ms);
    let Some(service) = services::await_world_service(&node, &fleet, timeout, || {
        services::monitor_state(&node, &fleet, Access::Open)
    })?
    else {
        return Ok(shared::exit::INTERRUPTED);
    };
    let subscriber = service
        .subscriber_builder()
        .buffer_size(services::MONITOR_BUFFER)
        .create()
        .map_err(|e| {
            anyhow::anyhow!(
                "cannot subscribe to the monitor stream: {e:?} (is another monitor running?)"
            )
        })?;
    let listener = services::world_tick(&node, &fleet, Access::Open)?
        .listener_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("cannot listen for ticks: {e:?}"))?;
    let waitset = WaitSetBuilder::new()
        .create::<Ipc>()
        .map_err(|e| anyhow::anyhow!("cannot create a WaitSet: {e:?}"))?;
    let tick_guard = waitset
        .attach_notification(&listener)
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let check_guard = waitset
        .attach_interval(WORLD_CHECK)
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;

    let mut world = services::WorldWatch::new(&node);
    let tty = std::io::stderr().is_terminal();
    // One line updated in place on a terminal; plain lines otherwise.
    let bar = (tty && !args.quiet).then(|| {
        let bar = indicatif::ProgressBar::new_spinner();
        bar.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {msg}").expect("static template"),
        );
        bar
    });
    let mut latency_csv = match &args.out {
        Some(dir) => {
            let path = dir.join("latency.csv");
            let mut w = std::io::BufWriter::new(
                std::fs::File::create(&path)
                    .with_context(|| format!("cannot write {}", path.display()))?,
            );
            writeln!(
                w,
                "tick,plans,round_trip_us,down_max_us,compute_max_us,up_max_us"
            )?;
            Some(w)
        }
        None => None,
    };
    let mut observer = Observer::new(0.0);
    let mut rejected_states = 0u64;
    let mut printed_tick = None;
    let outcome = 'run: loop {
        let mut check_due = false;
        let result = waitset
            .wait_and_process_once(|id| {
                if id.has_event_from(&tick_guard) {
                    let _ = listener.try_wait(|_| {});
                } else if id.has_event_from(&check_guard) {
                    check_due = true;
                }
                CallbackProgression::Continue
            })
            .map_err(|e| anyhow::anyhow!("waiting for the world failed: {e:?}"))?;
        // Every sample is checked in order: safety is judged on every tick.
        while let Some(sample) = subscriber
            .receive()
            .map_err(|e| anyhow::anyhow!("cannot receive: {e:?}"))?
        {
            let header = sample.user_header();
            match header.check() {
                Ok(phase) => {
                    observer.observe(header, sample.payload());
                    if let (Some(w), Some(l)) = (latency_csv.as_mut(), observer.tick_latency) {
                        writeln!(
                            w,
                            "{},{},{:.3},{:.3},{:.3},{:.3}",
                            l.tick,
                            l.plans,
                            l.round_trip_us,
                            l.down_max_us,
                            l.compute_max_us,
                            l.up_max_us
                        )?;
                    }
                    if phase != Phase::Running {
                        break 'run if phase == Phase::Finished {
                            "finished"
                        } else {
                            "aborted"
                        };
                    }
                }
                Err(e) => {
                    rejected_states += 1;
                    warn!(rejected_states, "ignored a world state: {e}");
                }
            }
        }
        if !args.quiet && observer.last_tick() != printed_tick {
            printed_tick = observer.last_tick();
            match &bar {
                Some(bar) => bar.set_message(observer.status_line()),
                None if printed_tick.is_some_and(|t| t % PLAIN_EVERY == 0) => {
                    eprintln!("{}", observer.status_line())
                }
                None => {}
            }
        }
        if result == WaitSetRunResult::TerminationRequest {
            break "aborted";
        }
        if check_due && !world.alive(&node) {
            warn!("the world process is gone");
            eprintln!("\nmonitor: the world of fleet {fleet} is gone; writing the report of what was seen");
            break "world-lost";
        }
    };
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    if let Some(w) = latency_csv.as_mut() {
        w.flush()?;
    }
    let report = observer.report(&args.scenario_name, fleet.as_str(), outcome);
    let json = serde_json::to_string_pretty(&report)?;
    match &args.out {
        Some(dir) => {
            let path = dir.join("report.json");
            std::fs::write(&path, json + "\n")
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        None => println!("{json}"),
    }
    info!(outcome, passed = observer.passed(), "monitor done");
    Ok(match outcome {
        "aborted" => shared::exit::INTERRUPTED,
        _ if observer.passed() => shared::exit::OK,
        _ => shared::exit::FAILED,
    })
}
