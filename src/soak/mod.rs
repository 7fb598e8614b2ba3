//! `fleet soak`: one long real-time run with chaos on, watched from
//! outside. Every few seconds it samples the memory and open files of
//! every process of the fleet, the shared-memory files, the tick rate, the
//! round trip and the outages, writes `soak.csv` row by row, and at the end
//! says whether anything grew: `soak.json`, `soak.svg`, and a table.

mod sample;

use crate::children::{self, Program};
use crate::launch::RunArgs;
use anyhow::Context;
pub use sample::Sample;
use sample::Sampler;
use serde::Serialize;
use runtime::exit::BadInput;
use shared::run_dir::RunDir;
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// `fleet soak`.
#[derive(Debug, Clone, clap::Args)]
pub struct SoakArgs {
    /// Scenario (a .toml path or a built-in name); its robots shuttle
    /// between start and goal for the whole run. Default: two opposing
    /// flows of --robots robots through a row of obstacles.
    pub scenario: Option<String>,
    /// Robots of the default scenario.
    #[arg(long, default_value_t = 100, conflicts_with = "scenario")]
    pub robots: u32,
    /// How long the run lasts, in minutes of wall time.
    #[arg(long, default_value_t = 30.0)]
    pub minutes: f64,
    /// Tick rate in Hz.
    #[arg(long, default_value_t = 10.0, value_parser = shared::args::tick_rate)]
    pub rate: f64,
    /// Planner kills per 100 ticks (`fleet run --chaos`); 0 for none.
    #[arg(long, default_value_t = 2.0, value_parser = shared::args::chaos_rate)]
    pub chaos: f64,
    /// Ticks before a killed planner is restarted.
    #[arg(long, default_value_t = 2)]
    pub restart_after: u64,
    /// Seconds between samples.
    #[arg(long, default_value_t = 10.0)]
    pub every_s: f64,
    /// Directory for soak.csv, soak.json, soak.svg and the run (`run/`);
    /// default runs/soak-<time>.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Fleet name (default soak-<pid>).
    #[arg(long)]
    pub fleet: Option<String>,
}

/// Two flows of `robots` robots (half up, half down, on lanes 0.5 m apart)
/// through a row of obstacles 5 m long: every leg meets the other flow.
pub fn flows_scenario(robots: u32) -> String {
    let mut s = format!(
        "# Written by `fleet soak`: {robots} robots in two opposing flows, shuttling.\n\
         name = \"flows-{robots}\"\nseed = 1\n[world]\ndt = 1.0\nmax_ticks = 100\n\
         goal_tolerance = 0.1\nkinematics = \"unicycle\"\nshuttle = true\n\
         [planner]\nweights = [0.4, 0.3, 0.3]\nrobot_safety = 0.25\nstep_radius = 0.146\n"
    );
    for i in 0..robots {
        let x = f64::from(i / 2) + 0.5 * f64::from(i % 2);
        let (from, to, heading) = if i % 2 == 0 {
            (0.0, 5.0, std::f64::consts::FRAC_PI_2)
        } else {
            (5.0, 0.0, -std::f64::consts::FRAC_PI_2)
        };
        s += &format!(
            "[[robots]]\nstart = [{x}, {from}]\ngoal = [{x}, {to}]\nheading = {heading}\n"
        );
    }
    // An obstacle in every third upward lane, as in crowd-20.
    for lane in (2..robots.div_ceil(2)).step_by(3) {
        s += &format!("[[obstacles]]\ncenter = [{lane}.0, 2.5]\nradius = 0.15\nsafety = 0.3\n");
    }
    s
}

/// What a soak found, in `soak.json`.
#[derive(Debug, Serialize)]
pub struct SoakReport {
    pub scenario: String,
    pub robots: usize,
    pub minutes: f64,
    pub rate_hz: f64,
    pub chaos: f64,
    pub samples: usize,
    /// Each watched quantity: where it stood early and late in the run.
    pub trends: Vec<Trend>,
    /// The run's own verdict (report.json): how it ended, and `fleet
    /// run`'s exit code (0: every robot arrived at least once, nothing
    /// collided).
    pub outcome: shared::run_dir::Outcome,
    pub run_exit_code: Option<i32>,
    pub ticks: u64,
    pub collisions: u64,
    pub outages: usize,
    pub outages_not_back: usize,
    pub plans_missing: u64,
    /// The run finished and passed, and no quantity grew beyond noise.
    pub passed: bool,
}

/// One quantity over the run. Early is the median of the second quarter
/// of the samples (the first is warm-up: pages touched once, buffers
/// filled), late the median of the last quarter.
#[derive(Debug, Clone, Serialize)]
pub struct Trend {
    pub name: &'static str,
    pub early: f64,
    pub late: f64,
    pub max: f64,
    /// How much more `late` may be than `early` and still be noise.
    pub allowed: f64,
    pub grew: bool,
}

/// The quantities judged for growth, with the noise each is allowed: 5%
/// or an absolute floor (a page of memory, two files), whichever is more.
/// Descriptors are judged per role: the fleet's total dips whenever a
/// killed planner is not yet back.
const WATCHED: [(&str, f64); 11] = [
    ("world_rss_kib", 1024.0),
    ("monitor_rss_kib", 1024.0),
    ("launcher_rss_kib", 1024.0),
    ("planner_rss_max_kib", 1024.0),
    ("total_pss_kib", 4096.0),
    ("world_files", 2.0),
    ("monitor_files", 2.0),
    ("launcher_files", 2.0),
    ("planner_files_max", 2.0),
    ("dev_shm_files", 2.0),
    ("iceoryx2_files", 2.0),
];

pub fn run(args: SoakArgs) -> anyhow::Result<i32> {
    if !(args.minutes > 0.0 && args.minutes.is_finite()) {
        return Err(BadInput(format!(
            "--minutes {}: give a positive number",
            args.minutes
        ))
        .into());
    }
    if !(args.every_s >= 0.2 && args.every_s.is_finite()) {
        return Err(BadInput(format!("--every-s {}: at least 0.2 s", args.every_s)).into());
    }
    if args.robots == 0 || args.robots as usize > shared::MAX_ROBOTS {
        return Err(BadInput(format!(
            "--robots {}: 1..={}",
            args.robots,
            shared::MAX_ROBOTS
        ))
        .into());
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| crate::launch::default_out_dir("soak"));
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let scenario = match &args.scenario {
        Some(s) => s.clone(),
        None => {
            let path = out.join("flows.toml");
            std::fs::write(&path, flows_scenario(args.robots))
                .with_context(|| format!("cannot write {}", path.display()))?;
            path.display().to_string()
        }
    };
    // Bad input is refused before anything starts, as `fleet run` would.
    let loaded = shared::scenario::Scenario::load(&scenario)?;
    let fleet = shared::FleetName::new(
        &args
            .fleet
            .clone()
            .unwrap_or_else(|| format!("soak-{}", std::process::id())),
    )?;
    let max_ticks = (args.minutes * 60.0 * args.rate).ceil() as u64;
    let run_dir = RunDir::new(out.join("run"));
    let run_args = RunArgs {
        out: Some(run_dir.path().to_path_buf()),
        rate: Some(args.rate),
        max_ticks: Some(max_ticks.max(1)),
        shuttle: true,
        chaos: (args.chaos > 0.0).then_some(args.chaos),
        restart_after: Some(args.restart_after),
        fleet: Some(fleet.to_string()),
        quiet: true,
        no_plot: true,
        ..RunArgs::new(&scenario)
    };
    println!(
        "soak: fleet {fleet}, {} ({} robots) at {} Hz for {} min ({max_ticks} ticks), chaos {} kills \
         per 100 ticks, a sample every {} s into {}",
        loaded.name,
        loaded.robots.len(),
        args.rate,
        args.minutes,
        args.chaos,
        args.every_s,
        out.display()
    );
    let log = out.join("run.log");
    let mut child = children::start(
        Program::Fleet("run"),
        &run_args.to_args(),
        children::Output::Log(log.clone()),
    )?;
    let mut sampler = Sampler::new(child.id(), run_dir.clone());
    let csv_path = out.join("soak.csv");
    let mut csv = std::fs::File::create(&csv_path)
        .with_context(|| format!("cannot create {}", csv_path.display()))?;
    csv.write_all(Sample::csv_header().as_bytes())?;
    let started = Instant::now();
    let every = Duration::from_secs_f64(args.every_s);
    let mut samples = Vec::new();
    let mut next = started + every;
    let (status, signal) = loop {
        let wait = next.saturating_duration_since(Instant::now());
        if let Some(status) = child.wait_unless_signalled(wait)? {
            break (status, runtime::signals::received());
        }
        if runtime::signals::received().is_some() {
            break child.wait_passing_signals(Duration::from_secs(10))?;
        }
        if Instant::now() >= next {
            let sample = sampler.take(started.elapsed().as_secs_f64());
            // One whole row per write: a crash leaves whole rows.
            csv.write_all(sample.csv_row().as_bytes())?;
            print_progress(&sample, max_ticks);
            samples.push(sample);
            next += every;
        }
    };
    let report = run_dir.report().with_context(|| {
        format!(
            "the soak's run wrote no report (`fleet run` exited with {status}; see {})",
            log.display()
        )
    })?;
    let soak = judge(&args, &loaded, &samples, &report, status.code());
    let json = out.join("soak.json");
    shared::run_dir::write_atomically(&json, &serde_json::to_vec_pretty(&soak)?)?;
    let svg = out.join("soak.svg");
    if let Err(e) = crate::plot::plot_soak(&samples, &soak, &svg) {
        eprintln!("warning: no soak plot: {e:#}");
    }
    print_table(&soak);
    println!(
        "  files             {} {} {}",
        csv_path.display(),
        json.display(),
        svg.display()
    );
    if let Some(signal) = signal {
        return Ok(runtime::signals::exit_code(signal));
    }
    Ok(if soak.passed {
        runtime::exit::OK
    } else {
        runtime::exit::FAILED
    })
}

fn print_progress(s: &Sample, max_ticks: u64) {
    println!(
        "  {:>6.0} s  tick {:>6}/{max_ticks}  {:>5.1} ticks/s  rt p50 {:>6.0} us p99 {:>6.0} us  \
         pss {:>7} KiB  files {:>4} (shm {}, iceoryx2 {})  outages {}",
        s.t_s,
        s.tick,
        s.ticks_per_s,
        s.round_trip_p50_us,
        s.round_trip_p99_us,
        s.total_pss_kib,
        s.open_files,
        s.dev_shm_files,
        s.iceoryx2_files,
        s.outages
    );
}

/// Early against late for every watched quantity, and the run's verdict.
fn judge(
    args: &SoakArgs,
    scenario: &shared::scenario::Scenario,
    samples: &[Sample],
    report: &shared::run_dir::Report,
    run_exit_code: Option<i32>,
) -> SoakReport {
    let trends: Vec<Trend> = WATCHED
        .iter()
        .map(|&(name, floor)| trend(name, floor, samples))
        .collect();
    let collisions = report.collisions;
    SoakReport {
        scenario: scenario.name.clone(),
        robots: scenario.robots.len(),
        minutes: args.minutes,
        rate_hz: args.rate,
        chaos: args.chaos,
        samples: samples.len(),
        passed: collisions == 0
            && run_exit_code == Some(runtime::exit::OK)
            && report.outcome == shared::run_dir::Outcome::Finished
            && !trends.iter().any(|t| t.grew),
        trends,
        outcome: report.outcome,
        run_exit_code,
        ticks: report.ticks,
        collisions,
        outages: report.planner_outages.len(),
        outages_not_back: report
            .planner_outages
            .iter()
            .filter(|o| o.restarted_tick.is_none())
            .count(),
        plans_missing: report.plans_missing,
    }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn trend(name: &'static str, floor: f64, samples: &[Sample]) -> Trend {
    let values: Vec<f64> = samples.iter().map(|s| s.get(name)).collect();
    let (n, quarter) = (values.len(), values.len() / 4);
    // Fewer than four samples: all of them are both early and late.
    let (early, late) = if quarter == 0 {
        (0..n, 0..n)
    } else {
        (quarter..2 * quarter, n - quarter..n)
    };
    let (early, late) = (
        median(&mut values[early].to_vec()),
        median(&mut values[late].to_vec()),
    );
    let allowed = (early * 0.05).max(floor);
    Trend {
        name,
        early,
        late,
        max: values.iter().copied().fold(0.0, f64::max),
        allowed,
        grew: late > early + allowed,
    }
}

fn print_table(soak: &SoakReport) {
    println!(
        "{}  soak of {} ({} robots), {} samples, {} ticks, run {}: {} collisions, {} outages ({} not back), {} plans missing",
        if soak.passed { "PASS" } else { "FAIL" },
        soak.scenario,
        soak.robots,
        soak.samples,
        soak.ticks,
        soak.outcome,
        soak.collisions,
        soak.outages,
        soak.outages_not_back,
        soak.plans_missing
    );
    println!(
        "  {:<22} {:>12} {:>12} {:>12} {:>10}  verdict",
        "quantity", "early", "late", "max", "allowed"
    );
    for t in &soak.trends {
        println!(
            "  {:<22} {:>12.0} {:>12.0} {:>12.0} {:>10.0}  {}",
            t.name,
            t.early,
            t.late,
            t.max,
            t.allowed,
            if t.grew { "GREW" } else { "flat" }
        );
    }
}
