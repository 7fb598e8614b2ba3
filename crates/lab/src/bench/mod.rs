//! `fleet bench`: latency and scale of a whole fleet, per fleet size, with
//! the iceoryx2 transport's floor and the OS's measured in the same run.

pub mod floor;
pub mod os_floor;
#[cfg(feature = "remote")]
pub mod remote;

use crate::work_dir::WorkDir;
use anyhow::Context;
use launch::children::{self, Output, Program};
use launch::RunArgs;
use serde::{Deserialize, Serialize};
use shared::clock::monotonic_ns;
use shared::run_dir::{MemorySample, Outcome, Percentiles, Report, RunDir};
use shared::scenario::{Kinematics, PlannerConfig, RobotSpec, Scenario, WorldConfig};
use shared::FleetName;
use std::path::{Path, PathBuf};
use world::run::Mode;

/// `fleet bench`: run a synthetic fleet at each size and report latency.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Fleet sizes, comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = [1u32, 5, 10, 50, 100])]
    pub robots: Vec<u32>,
    /// Ticks per size.
    #[arg(long, default_value_t = 300, value_parser = clap::value_parser!(u64).range(2..))]
    pub ticks: u64,
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
    /// Tick rate for real time (implies --mode realtime; default 10 Hz there).
    #[arg(long, value_parser = shared::args::tick_rate)]
    pub rate: Option<f64>,
    /// Write one JSON object per size here (measures the floor too).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Measure the bare iceoryx2 transport's floor and the OS floor (pipes)
    /// beside each size.
    #[arg(long)]
    pub floor: bool,
    /// Keep each size's run directory here (default: a temp dir, removed).
    #[arg(long)]
    pub keep: Option<PathBuf>,
    /// The floor's wake-up strategy (to compare them; the fleet uses shared).
    #[arg(long, value_enum, default_value_t = floor::Wake::Shared)]
    pub floor_wake: floor::Wake,
    /// Plan K robots of each size on a joined host: a `fleet join` on this
    /// machine, in an iceoryx2 domain of its own (and the network namespace
    /// --join-netns, if given), over the link; measures the link's floor
    /// too. Needs a build with `--features remote`.
    #[arg(long, value_name = "K", default_value_t = 0)]
    pub remote: u32,
    /// With --remote: where the fleet listens (default: loopback, a free
    /// port).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Option<String>,
    /// With --remote: run the join in this network namespace.
    #[arg(long, value_name = "NETNS")]
    pub join_netns: Option<String>,
}

/// One host's round trip in a `--remote` row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HostTail {
    pub host: String,
    pub robots: usize,
    pub round_trip_us: Tail,
    pub down_us: Median,
    pub up_us: Median,
}

/// The median and the 99th percentile, microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Median {
    pub p50: f64,
    pub p99: f64,
}

/// The tail of a distribution, microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tail {
    pub p50: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
}

impl From<Percentiles> for Median {
    fn from(p: Percentiles) -> Self {
        Self {
            p50: p.p50,
            p99: p.p99,
        }
    }
}

impl From<Percentiles> for Tail {
    fn from(p: Percentiles) -> Self {
        Self {
            p50: p.p50,
            p99: p.p99,
            p999: p.p999,
            max: p.max,
        }
    }
}

/// One fleet size of `fleet bench --json`. Scripts read these keys.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchRow {
    pub robots: u32,
    /// "lockstep" or "realtime".
    pub mode: String,
    /// Ticks the run lasted.
    pub ticks: u64,
    pub ticks_per_s: f64,
    /// World publish → the tick's last plan received.
    pub round_trip_us: Tail,
    pub compute_us: Median,
    /// World publish → planner receive.
    pub down_us: Median,
    /// Plans not in by their tick's deadline.
    pub deadline_misses: u64,
    /// The largest planner's resident set at mid-run, KiB.
    pub planner_rss_kib: u64,
    /// The largest planner's proportional set (shared pages divided among
    /// the processes sharing them) at mid-run, KiB.
    pub planner_pss_kib: u64,
    /// The whole fleet's proportional set at mid-run (world, monitor,
    /// launcher and every planner), KiB: the memory it occupies.
    pub fleet_pss_kib: u64,
    /// Launch of `fleet run` → tick 0 published.
    pub startup_ms: f64,
    /// The bare transport's round trip, same size, same moment (null
    /// without `--floor` or `--json`).
    pub floor_round_trip_us: Option<Median>,
    /// Round trip p50 over the floor's p50.
    pub floor_ratio: Option<f64>,
    /// The OS floor's round trip, same size, same moment: as many
    /// processes woken through a pipe each, reading a shared state and
    /// answering on one pipe, no iceoryx2; each burning the planners'
    /// compute p50 (null without `--floor` or `--json`).
    pub os_floor_round_trip_us: Option<Median>,
    /// The same with no compute: the machine's own cost of the wake-ups.
    pub os_floor_no_compute_round_trip_us: Option<Median>,
    /// Robots planned on the joined host (`--remote`), 0 without.
    pub remote_robots: u32,
    /// With `--remote`: per host (`local`, `joined`).
    pub round_trip_by_host: Vec<HostTail>,
    /// With `--remote`: the link alone, a world-state frame there and back.
    pub link_floor_round_trip_us: Option<Median>,
}

/// The keys of every `--json` row; the README documents each.
pub const BENCH_KEYS: [&str; 19] = [
    "robots",
    "mode",
    "ticks",
    "ticks_per_s",
    "round_trip_us",
    "compute_us",
    "down_us",
    "deadline_misses",
    "planner_rss_kib",
    "planner_pss_kib",
    "fleet_pss_kib",
    "startup_ms",
    "floor_round_trip_us",
    "floor_ratio",
    "os_floor_round_trip_us",
    "os_floor_no_compute_round_trip_us",
    "remote_robots",
    "round_trip_by_host",
    "link_floor_round_trip_us",
];

/// A bench stopped by `signal`: says so, writes no JSON (a partial table
/// is not the table asked for), returns the signal's exit code.
fn stopped(signal: i32, rows: &[BenchRow]) -> i32 {
    eprintln!("interrupted after {} size(s); no JSON written", rows.len());
    runtime::signals::exit_code(signal)
}

/// A grid of robots 0.5 m apart driving toward goals 1 km away: every
/// planner plans every tick for the whole run, with a few neighbours.
fn synthetic_scenario(robots: u32, ticks: u64) -> Scenario {
    let side = (robots as f64).sqrt().ceil() as u32;
    Scenario {
        name: format!("bench-{robots}"),
        seed: 1,
        world: WorldConfig {
            max_ticks: ticks,
            kinematics: Kinematics::Point,
            ..WorldConfig::default()
        },
        planner: PlannerConfig {
            weights: [0.4, 0.3, 0.3],
            ..PlannerConfig::default()
        },
        robots: (0..robots)
            .map(|i| {
                let (x, y) = ((i % side) as f64 * 0.5, (i / side) as f64 * 0.5);
                RobotSpec::new([x, y], [x + 1000.0, y])
            })
            .collect(),
        obstacles: Vec::new(),
    }
}

/// What one size's fleet run gave.
struct FleetResult {
    report: Report,
    memory: MemorySample,
    startup_ms: f64,
}

/// A size's run, or the signal that stopped it.
enum SizeRun {
    Done(Box<FleetResult>),
    Stopped(i32),
}

fn run_size(args: &BenchArgs, robots: u32, dir: &Path) -> anyhow::Result<SizeRun> {
    let scenario = dir.join("scenario-in.toml");
    std::fs::write(&scenario, synthetic_scenario(robots, args.ticks).to_toml())?;
    let fleet = FleetName::new(&format!("bench-{}-{robots}", std::process::id()))?;
    let run = RunDir::new(dir.join("run"));
    let run_args = RunArgs {
        out: Some(run.path().to_path_buf()),
        fleet: Some(fleet.to_string()),
        quiet: true,
        no_plot: true,
        mode: args.mode,
        rate: args.rate,
        // The world samples at mid-run, between two ticks: an outside
        // poll could miss a run of a few milliseconds.
        sample_memory_at: Some(args.ticks / 2),
        ..RunArgs::new(&scenario.display().to_string())
    };
    let endpoint = remote_endpoint(args)?;
    let run_args = match &endpoint {
        Some(endpoint) => RunArgs {
            remote: vec![shared::args::HostGroup {
                name: Some("joined".into()),
                robots: shared::args::RobotList((0..args.remote).collect()),
            }],
            listen: Some(endpoint.clone()),
            ..run_args
        },
        None => run_args,
    };
    let launched_ns = monotonic_ns();
    let mut child = children::start(Program::Fleet("run"), &run_args.to_args(), Output::Quiet)?;
    let join = match &endpoint {
        Some(endpoint) => Some(start_join(args, &fleet, endpoint)?),
        None => None,
    };
    let (status, signal) = child.wait_passing_signals(launch::timing::RUN_STOP)?;
    if let Some(mut join) = join {
        // It leaves once it has seen the fleet's last state.
        if join.wait_for(launch::timing::RUN_STOP)?.is_none() {
            join.kill()?;
        }
    }
    if let Some(signal) = signal {
        return Ok(SizeRun::Stopped(signal));
    }
    // Robots never arrive in the synthetic scenario: exit 1 is expected.
    let report = run.report().with_context(|| {
        format!(
            "the bench fleet of {robots} robots wrote no report (`fleet run` exited with {status})"
        )
    })?;
    // A row of zeros from a run that did not end normally would pass for
    // a measurement: say what happened instead.
    if report.outcome != Outcome::Finished || report.ticks == 0 {
        anyhow::bail!(
            "the bench fleet of {robots} robots ended {:?} after {} ticks (`fleet run` exited with {status}; its errors are above)",
            report.outcome,
            report.ticks
        );
    }
    let memory = run.memory().with_context(|| {
        format!("the bench fleet of {robots} robots took no memory sample (`fleet run` exited with {status})")
    })?;
    let startup_ms = report
        .tick0_publish_ns
        .map_or(f64::NAN, |ns| ns.saturating_sub(launched_ns) as f64 / 1e6);
    Ok(SizeRun::Done(Box::new(FleetResult {
        report,
        memory,
        startup_ms,
    })))
}

/// With `--remote`: the endpoint the fleet listens at.
fn remote_endpoint(args: &BenchArgs) -> anyhow::Result<Option<String>> {
    if args.remote == 0 {
        return Ok(None);
    }
    #[cfg(feature = "remote")]
    return Ok(Some(match &args.listen {
        Some(listen) => listen.clone(),
        None => crate::bench::remote::free_endpoint()?,
    }));
    #[cfg(not(feature = "remote"))]
    Err(launch::features::no_remote().into())
}

#[cfg(feature = "remote")]
fn start_join(
    args: &BenchArgs,
    fleet: &FleetName,
    endpoint: &str,
) -> anyhow::Result<children::ChildGuard> {
    crate::bench::remote::start_join(fleet, args.remote, endpoint, args.join_netns.as_deref())
}

#[cfg(not(feature = "remote"))]
fn start_join(_: &BenchArgs, _: &FleetName, _: &str) -> anyhow::Result<children::ChildGuard> {
    Err(launch::features::no_remote().into())
}

/// With `--remote`: the link's floor for a world-state frame of `robots`.
/// `Err(signal)` when a signal stopped it.
#[cfg(feature = "remote")]
fn link_floor(args: &BenchArgs, robots: u32) -> anyhow::Result<Result<Option<Median>, i32>> {
    if args.remote == 0 {
        return Ok(Ok(None));
    }
    let capacity = shared::services::Capacity {
        robots: robots as usize,
        obstacles: 0,
    };
    let bytes = std::mem::size_of::<shared::WorldHeader>() + 8 * capacity.state_words();
    let endpoint = match &args.listen {
        Some(listen) => listen.clone(),
        None => crate::bench::remote::free_endpoint()?,
    };
    let floor =
        crate::bench::remote::link_floor(&endpoint, args.join_netns.as_deref(), bytes, args.ticks)?;
    Ok(floor.map(|f| {
        Some(Median {
            p50: f.p50,
            p99: f.p99,
        })
    }))
}

#[cfg(not(feature = "remote"))]
fn link_floor(_: &BenchArgs, _: u32) -> anyhow::Result<Result<Option<Median>, i32>> {
    Ok(Ok(None))
}

pub fn run(args: BenchArgs) -> anyhow::Result<i32> {
    if args.robots.iter().any(|&n| n < args.remote) {
        return Err(runtime::exit::BadInput(format!(
            "--remote {}: every size must have that many robots",
            args.remote
        ))
        .into());
    }
    if args.join_netns.is_some() && args.listen.is_none() {
        return Err(runtime::exit::BadInput(
            "--join-netns: give --listen with an address the namespace reaches \
             (loopback is the namespace's own)"
                .into(),
        )
        .into());
    }
    remote_endpoint(&args)?;
    for &n in &args.robots {
        if n == 0 || n as usize > shared::MAX_ROBOTS {
            return Err(runtime::exit::BadInput(format!(
                "--robots {n}: sizes are 1..={}",
                shared::MAX_ROBOTS
            ))
            .into());
        }
    }
    // The floor's publisher, started by the bench itself, holds as many
    // descriptors per robot as a world: the largest size decides.
    let largest = args.robots.iter().copied().max().unwrap_or(0);
    runtime::open_files::ensure_for(largest as usize)?;
    let temp = WorkDir::new(args.keep.as_deref(), "fleet-bench")?;
    let mode = if args.rate.is_some() || args.mode == Mode::Realtime {
        Mode::Realtime
    } else {
        Mode::Lockstep
    };
    let with_floor = args.floor || args.json.is_some();
    println!(
        "{:>6} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>6} {:>8} {:>8} {:>8} {}",
        "robots",
        "ticks/s",
        "rt p50",
        "rt p99",
        "rt p999",
        "rt max",
        "cmp p50",
        "dn p50",
        "dn p99",
        "miss",
        "rss KiB",
        "pss KiB",
        "start ms",
        if with_floor {
            "floor p50 / p99 (ratio)"
        } else {
            ""
        }
    );
    let mut rows = Vec::new();
    for &n in &args.robots {
        if let Some(signal) = runtime::signals::received() {
            return Ok(runtime::signals::exit_code(signal));
        }
        let dir = temp.path.join(format!("n{n}"));
        std::fs::create_dir_all(&dir)?;
        let r = match run_size(&args, n, &dir)? {
            SizeRun::Done(r) => r,
            SizeRun::Stopped(signal) => return Ok(stopped(signal, &rows)),
        };
        let lat = r.report.latency_us;
        let planners: Vec<_> = r.memory.of("planner-").collect();
        let burn_ns = (lat.compute.p50 * 1e3) as u64;
        let floor = if with_floor {
            match floor::measure(n, args.ticks, burn_ns, args.floor_wake)? {
                Ok(floor) => Some(floor),
                Err(signal) => return Ok(stopped(signal, &rows)),
            }
        } else {
            None
        };
        let mut os_floor = [None, None];
        if with_floor {
            for (slot, burn_ns) in os_floor.iter_mut().zip([burn_ns, 0]) {
                match os_floor::measure(n, args.ticks, burn_ns)? {
                    Ok(floor) => *slot = Some(floor),
                    Err(signal) => return Ok(stopped(signal, &rows)),
                }
            }
        }
        let median = |f: floor::FloorResult| Median {
            p50: f.p50,
            p99: f.p99,
        };
        let link_floor = match link_floor(&args, n)? {
            Ok(floor) => floor,
            Err(signal) => return Ok(stopped(signal, &rows)),
        };
        let row = BenchRow {
            remote_robots: args.remote,
            round_trip_by_host: r
                .report
                .latency_by_host
                .iter()
                .map(|h| HostTail {
                    host: h.host.clone(),
                    robots: h.robots.len(),
                    round_trip_us: h.latency_us.round_trip.into(),
                    down_us: h.latency_us.down.into(),
                    up_us: h.latency_us.up.into(),
                })
                .collect(),
            link_floor_round_trip_us: link_floor,
            robots: n,
            mode: mode.name().to_string(),
            ticks: r.report.ticks,
            ticks_per_s: r.report.ticks_per_s,
            round_trip_us: lat.round_trip.into(),
            compute_us: lat.compute.into(),
            down_us: lat.down.into(),
            deadline_misses: r.report.plans_missing,
            planner_rss_kib: planners.iter().map(|p| p.rss_kib).max().unwrap_or(0),
            planner_pss_kib: planners.iter().map(|p| p.pss_kib).max().unwrap_or(0),
            fleet_pss_kib: r.memory.processes.iter().map(|p| p.pss_kib).sum(),
            startup_ms: r.startup_ms,
            floor_round_trip_us: floor.map(median),
            floor_ratio: floor.map(|f| lat.round_trip.p50 / f.p50.max(1e-9)),
            os_floor_round_trip_us: os_floor[0].map(median),
            os_floor_no_compute_round_trip_us: os_floor[1].map(median),
        };
        let floor_text = match (row.floor_round_trip_us, row.floor_ratio) {
            (Some(f), Some(ratio)) => format!("{:.0} / {:.0} us ({ratio:.2}x)", f.p50, f.p99),
            _ => String::new(),
        };
        println!(
            "{:>6} {:>9.0} {:>9.0} {:>9.0} {:>9.0} {:>9.0} {:>8.1} {:>8.0} {:>8.0} {:>6} {:>8} {:>8} {:>8.0} {}",
            n,
            row.ticks_per_s,
            row.round_trip_us.p50,
            row.round_trip_us.p99,
            row.round_trip_us.p999,
            row.round_trip_us.max,
            row.compute_us.p50,
            row.down_us.p50,
            row.down_us.p99,
            row.deadline_misses,
            row.planner_rss_kib,
            row.planner_pss_kib,
            row.startup_ms,
            floor_text
        );
        if let (Some(with), Some(without)) = (
            row.os_floor_round_trip_us,
            row.os_floor_no_compute_round_trip_us,
        ) {
            println!(
                "{:>6} {:>9} {:>9.0} {:>9.0}   (the OS floor: pipes, no iceoryx2; {:.0} / {:.0} us with no compute)",
                "", "os floor", with.p50, with.p99, without.p50, without.p99
            );
        }
        for host in &row.round_trip_by_host {
            println!(
                "{:>6} {:>9} {:>9.0} {:>9.0} {:>9.0} {:>9.0} {:>8} {:>8.0} {:>8.0}   ({} robots; up p50 {:.0} us)",
                "",
                host.host,
                host.round_trip_us.p50,
                host.round_trip_us.p99,
                host.round_trip_us.p999,
                host.round_trip_us.max,
                "",
                host.down_us.p50,
                host.down_us.p99,
                host.robots,
                host.up_us.p50
            );
        }
        if let Some(f) = row.link_floor_round_trip_us {
            println!(
                "{:>6} {:>9} {:>9.0} {:>9.0}   (the link alone: one world-state frame there and back)",
                "", "link", f.p50, f.p99
            );
        }
        rows.push(row);
    }
    if let Some(path) = &args.json {
        shared::run_dir::write_json(path, &rows)?;
    }
    Ok(runtime::exit::OK)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_has_exactly_the_documented_keys() {
        let tail = Tail {
            p50: 1.0,
            p99: 2.0,
            p999: 3.0,
            max: 4.0,
        };
        let median = Median { p50: 1.0, p99: 2.0 };
        let row = BenchRow {
            robots: 3,
            mode: "lockstep".into(),
            ticks: 30,
            ticks_per_s: 100.0,
            round_trip_us: tail,
            compute_us: median,
            down_us: median,
            deadline_misses: 0,
            planner_rss_kib: 6000,
            planner_pss_kib: 1500,
            fleet_pss_kib: 9000,
            startup_ms: 80.0,
            floor_round_trip_us: Some(median),
            floor_ratio: Some(1.1),
            os_floor_round_trip_us: Some(median),
            os_floor_no_compute_round_trip_us: Some(median),
            remote_robots: 1,
            round_trip_by_host: vec![HostTail {
                host: "joined".into(),
                robots: 1,
                round_trip_us: tail,
                down_us: median,
                up_us: median,
            }],
            link_floor_round_trip_us: Some(median),
        };
        let value = serde_json::to_value(&row).unwrap();
        let mut keys: Vec<&str> = value
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        let mut documented = BENCH_KEYS.to_vec();
        keys.sort();
        documented.sort();
        assert_eq!(keys, documented);
        assert_eq!(serde_json::from_value::<BenchRow>(value).unwrap(), row);
    }
}
