//! `fleet suite`: run every benchmark scenario of `scenarios/bench/` with
//! each planner, one `fleet run` per (scenario, planner), and tabulate what
//! their reports say: success, collisions, clearance, makespan, path
//! length and compute time.

pub mod scenarios;
pub mod stats;

use crate::children::{self, Output, Program};
use crate::launch::RunArgs;
use crate::work_dir::WorkDir;
use anyhow::Context;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use serde::Serialize;
use runtime::exit::BadInput;
use shared::run_dir::{Outcome, Report, RunDir};
use shared::scenario::{Algorithm, Scenario};
use runtime::signals;
use shared::FleetName;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The benchmark scenarios, compiled in so the suite runs from anywhere.
/// `scenarios::all()` writes exactly these files (a unit test checks).
pub const SCENARIOS: &[(&str, &str)] = &[
    (
        "circle-8",
        include_str!("../../scenarios/bench/circle-8.toml"),
    ),
    (
        "circle-16",
        include_str!("../../scenarios/bench/circle-16.toml"),
    ),
    (
        "circle-32",
        include_str!("../../scenarios/bench/circle-32.toml"),
    ),
    (
        "circle-64",
        include_str!("../../scenarios/bench/circle-64.toml"),
    ),
    (
        "circle-128",
        include_str!("../../scenarios/bench/circle-128.toml"),
    ),
    (
        "crossing-16",
        include_str!("../../scenarios/bench/crossing-16.toml"),
    ),
    (
        "crossing-32",
        include_str!("../../scenarios/bench/crossing-32.toml"),
    ),
    (
        "doorway",
        include_str!("../../scenarios/bench/doorway.toml"),
    ),
    (
        "moving-crossing",
        include_str!("../../scenarios/bench/moving-crossing.toml"),
    ),
    (
        "formation-6",
        include_str!("../../scenarios/bench/formation-6.toml"),
    ),
    (
        "dense-16",
        include_str!("../../scenarios/bench/dense-16.toml"),
    ),
    (
        "dense-32",
        include_str!("../../scenarios/bench/dense-32.toml"),
    ),
    (
        "lanes-20",
        include_str!("../../scenarios/bench/lanes-20.toml"),
    ),
    (
        "circle-8-point",
        include_str!("../../scenarios/bench/circle-8-point.toml"),
    ),
    (
        "formation-6-point",
        include_str!("../../scenarios/bench/formation-6-point.toml"),
    ),
    (
        "dense-16-point",
        include_str!("../../scenarios/bench/dense-16-point.toml"),
    ),
    (
        "lanes-20-point",
        include_str!("../../scenarios/bench/lanes-20-point.toml"),
    ),
];

/// Every planner the suite can run, by its scenario name.
const PLANNERS: [Algorithm; 2] = [Algorithm::Eabc, Algorithm::Orca];

/// The name `[planner] algorithm` uses for `a`.
pub fn planner_name(a: Algorithm) -> &'static str {
    match a {
        Algorithm::Eabc => "eabc",
        Algorithm::Orca => "orca",
    }
}

fn planner_parser() -> impl TypedValueParser<Value = Algorithm> {
    PossibleValuesParser::new(PLANNERS.map(planner_name)).map(|name| {
        *PLANNERS
            .iter()
            .find(|a| planner_name(**a) == name)
            .expect("a possible value")
    })
}

fn scenario_parser() -> PossibleValuesParser {
    PossibleValuesParser::new(SCENARIOS.iter().map(|(n, _)| *n))
}

/// `fleet suite`: the benchmark scenarios × planners (`fleet suite --help`).
#[derive(Debug, Clone, clap::Args)]
pub struct SuiteArgs {
    /// Planners to compare, comma separated.
    #[arg(long, value_delimiter = ',', value_parser = planner_parser(), default_value = "eabc,orca")]
    pub planners: Vec<Algorithm>,
    /// Write the rows here as a JSON array.
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,
    /// Run only these scenarios, comma separated (default: all).
    #[arg(long, value_delimiter = ',', value_parser = scenario_parser(), value_name = "NAME,...")]
    pub only: Vec<String>,
    /// Keep each run's directory here, as DIR/<scenario>-<planner>/ (with
    /// --seeds, DIR/<scenario>-<planner>-seed<N>/; default: a temp dir,
    /// removed at the end).
    #[arg(long, value_name = "DIR")]
    pub keep: Option<PathBuf>,
    /// Run every scenario with this seed instead of the one in its file:
    /// the same scenarios with other random draws (robustness).
    #[arg(long, conflicts_with = "seeds")]
    pub seed: Option<u64>,
    /// Run everything once per seed, e.g. 1-8 or 1,3,5, and summarise per
    /// scenario and planner: success rate, mean ± 95% CI of makespan and
    /// flowtime, collisions, clearance, stalls, compute, and the makespan
    /// against ORCA's on the same seeds.
    #[arg(long, value_name = "LIST")]
    pub seeds: Option<shared::args::RobotList>,
    /// Fleets run at once (default: one per core). Lockstep runs give the
    /// same results whatever runs beside them.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
    /// With --seeds: write the per-(scenario, planner) summary here (JSON).
    #[arg(long, value_name = "PATH")]
    pub summary_json: Option<PathBuf>,
    /// Write one CSV row per run here.
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
    /// Draw every run's makespan per scenario and planner here (SVG).
    #[arg(long, value_name = "PATH")]
    pub plot: Option<PathBuf>,
    /// Print nothing but errors (use with --json).
    #[arg(long)]
    pub quiet: bool,
    /// Write the generated scenario files to DIR and exit (maintainers:
    /// `fleet suite --write-scenarios scenarios/bench`).
    #[arg(long, value_name = "DIR", hide = true)]
    pub write_scenarios: Option<PathBuf>,
}

/// One (scenario, planner) result; `--json` writes these keys.
/// The keys every `--json` row has (issue 7); scripts read them.
pub const JSON_KEYS: [&str; 9] = [
    "scenario",
    "planner",
    "robots",
    "success",
    "collisions",
    "min_clearance",
    "makespan_ticks",
    "path_ratio",
    "compute_us_p50",
];

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    pub scenario: String,
    pub planner: &'static str,
    /// The seed the run was given (null: the scenario file's own).
    pub seed: Option<u64>,
    pub robots: u64,
    /// Every robot arrived and the run finished.
    pub success: bool,
    /// Contact episodes, robot–robot plus robot–obstacle.
    pub collisions: u64,
    /// Smallest surface-to-surface distance to a robot or an obstacle
    /// (negative: overlap; null: a lone robot in free space).
    pub min_clearance: Option<f64>,
    /// Tick the last robot arrived (null unless all arrived).
    pub makespan_ticks: Option<u64>,
    /// Mean over robots of path length / straight-line distance.
    pub path_ratio: Option<f64>,
    /// Median planner compute per plan, µs.
    pub compute_us_p50: f64,
    pub robot_collisions: u64,
    pub obstacle_collisions: u64,
    /// Ticks the run lasted.
    pub ticks: u64,
    /// Sum of the robots' arrival ticks (null unless all arrived).
    pub flowtime_ticks: Option<u64>,
    /// Stall episodes (a robot that did not move for 10 ticks, away from
    /// its goal).
    pub stalls: u64,
    /// Plans that missed their tick's deadline (the robot held). Lockstep
    /// runs repeat exactly only while this is 0: a plan lost to a starved
    /// machine changes the run.
    pub plans_missing: u64,
}

impl Row {
    /// The row of one run's report.
    pub fn new(scenario: &str, planner: Algorithm, seed: Option<u64>, r: &Report) -> Row {
        let min_clearance = r.min_clearance();
        // A robot that starts on its goal has no ratio to contribute.
        let ratios: Vec<f64> = r
            .per_robot
            .iter()
            .filter(|p| p.straight_line > 1e-9)
            .map(|p| p.path_length / p.straight_line)
            .collect();
        let path_ratio =
            (!ratios.is_empty()).then(|| ratios.iter().sum::<f64>() / ratios.len() as f64);
        let success = r.outcome == Outcome::Finished && r.all_arrived;
        Row {
            scenario: scenario.to_string(),
            planner: planner_name(planner),
            seed,
            robots: r.robots as u64,
            success,
            collisions: r.collisions,
            min_clearance,
            makespan_ticks: r.makespan_ticks.filter(|_| r.all_arrived),
            path_ratio,
            compute_us_p50: r.latency_us.compute.p50,
            robot_collisions: r.robot_collisions,
            obstacle_collisions: r.obstacle_collisions,
            ticks: r.ticks,
            flowtime_ticks: success
                .then(|| r.per_robot.iter().filter_map(|p| p.arrived_tick).sum()),
            stalls: r.stalls,
            plans_missing: r.plans_missing,
        }
    }
}

const HEADER: [&str; 10] = [
    "scenario",
    "planner",
    "robots",
    "success",
    "coll r-r",
    "coll r-o",
    "min clr m",
    "makespan",
    "path ratio",
    "compute us",
];

fn table_line(cells: &[String]) -> String {
    format!(
        "{:<16} {:<7} {:>6} {:>7} {:>8} {:>8} {:>9} {:>8} {:>10} {:>10}",
        cells[0],
        cells[1],
        cells[2],
        cells[3],
        cells[4],
        cells[5],
        cells[6],
        cells[7],
        cells[8],
        cells[9]
    )
}

/// The table's header line.
pub fn table_header() -> String {
    table_line(&HEADER.map(String::from))
}

/// One row of the table.
pub fn table_row(row: &Row) -> String {
    let or_dash = |v: Option<String>| v.unwrap_or_else(|| "-".into());
    table_line(&[
        row.scenario.clone(),
        row.planner.to_string(),
        row.robots.to_string(),
        if row.success { "yes" } else { "no" }.to_string(),
        row.robot_collisions.to_string(),
        row.obstacle_collisions.to_string(),
        or_dash(row.min_clearance.map(|c| format!("{c:.3}"))),
        or_dash(row.makespan_ticks.map(|t| t.to_string())),
        or_dash(row.path_ratio.map(|p| format!("{p:.3}"))),
        format!("{:.1}", row.compute_us_p50),
    ])
}

/// The scenario with its planner set to `planner`, as TOML.
pub fn with_planner(name: &str, text: &str, planner: Algorithm) -> anyhow::Result<String> {
    let mut scenario = Scenario::parse(text, &format!("scenarios/bench/{name}.toml"))?;
    scenario.planner.algorithm = planner;
    Ok(scenario.to_toml())
}

/// How long a forwarded signal may take before the run is killed: `fleet
/// run` stops within a second or two of one at any stage.
const STOP_GRACE: Duration = Duration::from_secs(10);

/// What became of one run.
enum RunEnd {
    Done(Row),
    /// The run could not be completed: why.
    Failed(String),
    /// A signal arrived; the run was stopped.
    Interrupted(i32),
}

fn log_tail(log: &Path) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(5)..].join("\n  ")
}

/// Runs one scenario file to the end (or to a signal) and reads its report.
fn run_one(
    name: &str,
    planner: Algorithm,
    seed: Option<u64>,
    dir: &Path,
    fleet: &str,
) -> anyhow::Result<RunEnd> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let input = dir.join("scenario.toml");
    let text = SCENARIOS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .expect("a known scenario");
    std::fs::write(&input, with_planner(name, text, planner)?)
        .with_context(|| format!("cannot write {}", input.display()))?;
    let run = RunDir::new(dir.join("run"));
    let log = dir.join("fleet-run.log");
    let args = RunArgs {
        out: Some(run.path().to_path_buf()),
        no_plot: true,
        quiet: true,
        fleet: Some(fleet.to_string()),
        seed,
        ..RunArgs::new(&input.display().to_string())
    };
    let mut child = children::start(
        Program::Fleet("run"),
        &args.to_args(),
        Output::Log(log.clone()),
    )?;
    let (status, forwarded) = child.wait_passing_signals(STOP_GRACE)?;
    drop(child);
    if let Some(signal) = forwarded {
        // `fleet run` cleans up after itself, unless it had to be killed
        // (its fleet's files stay); this fleet name is never used again,
        // so nothing else would remove them. Refused (and harmless) while
        // a process of the fleet still runs.
        let _ = runtime::lifecycle::reset_stale_fleet(&FleetName::new(fleet)?);
        return Ok(RunEnd::Interrupted(signal));
    }
    let report = match run.report() {
        Ok(r) => r,
        Err(e) => {
            return Ok(RunEnd::Failed(format!(
                "`fleet run` exited with {status}: {:#}\n  {}",
                anyhow::Error::from(e),
                log_tail(&log)
            )))
        }
    };
    let outcome = report.outcome;
    // 0: passed; 1: a collision or a robot that did not arrive (or a
    // failure, which the outcome then shows).
    if outcome != Outcome::Finished || !matches!(status.code(), Some(0 | 1)) {
        return Ok(RunEnd::Failed(format!(
            "`fleet run` exited with {status}, the run ended {outcome}\n  {}",
            log_tail(&log)
        )));
    }
    Ok(RunEnd::Done(Row::new(name, planner, seed, &report)))
}

fn write_scenarios(dir: &Path) -> anyhow::Result<i32> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let all: Vec<_> = scenarios::all()
        .into_iter()
        .chain(scenarios::built_in())
        .collect();
    for (name, text) in &all {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }
    println!("wrote {} scenarios to {}", all.len(), dir.display());
    Ok(runtime::exit::OK)
}

/// `xs` without repeats, in first-seen order.
fn dedup<T: PartialEq + Clone>(xs: &[T]) -> Vec<T> {
    let mut out: Vec<T> = Vec::new();
    for x in xs {
        if !out.contains(x) {
            out.push(x.clone());
        }
    }
    out
}

pub fn run(args: SuiteArgs) -> anyhow::Result<i32> {
    if let Some(dir) = &args.write_scenarios {
        return write_scenarios(dir);
    }
    let planners = dedup(&args.planners);
    if planners.is_empty() {
        return Err(BadInput(format!(
            "--planners: name at least one of {}",
            PLANNERS.map(planner_name).join(", ")
        ))
        .into());
    }
    let only = dedup(&args.only);
    let selected: Vec<&str> = SCENARIOS
        .iter()
        .map(|(n, _)| *n)
        .filter(|n| only.is_empty() || only.iter().any(|o| o == n))
        .collect();
    let seeds: Vec<Option<u64>> = match &args.seeds {
        Some(list) => list.0.iter().map(|&s| Some(u64::from(s))).collect(),
        None => vec![args.seed],
    };
    let mut jobs_list = Vec::new();
    for &seed in &seeds {
        for &name in &selected {
            for &planner in &planners {
                jobs_list.push(Job {
                    seed,
                    name,
                    planner,
                });
            }
        }
    }
    let work = WorkDir::new(args.keep.as_deref(), "fleet-suite")?;
    let total = jobs_list.len();
    let jobs = args.jobs.map_or_else(
        || std::thread::available_parallelism().map_or(1, |n| n.get()),
        |j| j as usize,
    );
    let progress = !args.quiet && std::io::stderr().is_terminal();
    if !args.quiet {
        println!("{}", table_header());
    }
    let started = Instant::now();
    let outcome = run_jobs(
        &jobs_list,
        jobs.min(total.max(1)),
        &work.path,
        &args,
        progress,
    )?;
    let (mut rows, failed) = match outcome {
        JobsEnd::Done { rows, failed } => (rows, failed),
        JobsEnd::Interrupted(signal) => {
            eprintln!("interrupted; no JSON written");
            return Ok(signals::exit_code(signal));
        }
    };
    // In the order asked for, whatever order the fleets finished in.
    rows.sort_by_key(|(k, _)| *k);
    let rows: Vec<Row> = rows.into_iter().map(|(_, r)| r).collect();
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&rows)? + "\n";
        shared::run_dir::write_atomically(path, text.as_bytes())?;
    }
    if let Some(path) = &args.csv {
        shared::run_dir::write_atomically(path, csv(&rows).as_bytes())?;
    }
    if let Some(path) = &args.plot {
        crate::plot::plot_suite(&rows, path)
            .with_context(|| format!("cannot draw {}", path.display()))?;
    }
    let summaries = stats::summarise(&rows);
    if let Some(path) = &args.summary_json {
        let text = serde_json::to_string_pretty(&summaries)? + "\n";
        shared::run_dir::write_atomically(path, text.as_bytes())?;
    }
    if !args.quiet {
        if args.seeds.is_some() {
            println!();
            print_summaries(&summaries);
        }
        if let Some(warning) = load_warning(&rows) {
            eprintln!("{warning}");
        }
        let succeeded = rows.iter().filter(|r| r.success).count();
        println!(
            "{total} runs in {:.0} s ({jobs} at a time): {succeeded} succeeded, {} did not, {failed} could not be completed{}",
            started.elapsed().as_secs_f64(),
            rows.len() - succeeded,
            if args.keep.is_some() {
                format!("; run directories in {}", work.path.display())
            } else {
                String::new()
            }
        );
    }
    Ok(if failed == 0 {
        runtime::exit::OK
    } else {
        runtime::exit::FAILED
    })
}

/// What to tell the user when some runs lost plans to their deadline:
/// those rows are not what the seed alone gives, and a rerun of the same
/// seeds may differ (None when every plan made it).
fn load_warning(rows: &[Row]) -> Option<String> {
    let hit: Vec<&Row> = rows.iter().filter(|r| r.plans_missing > 0).collect();
    let first = hit.first()?;
    Some(format!(
        "warning: {} of {} runs lost plans to their tick deadline (first: {} {} seed {}, {} plans); \
         their rows depend on this machine's load, not only on the seed. \
         Rerun them with fewer --jobs (column plans_missing in --csv and --json)",
        hit.len(),
        rows.len(),
        first.scenario,
        first.planner,
        first.seed.map_or_else(|| "of the file".to_string(), |s| s.to_string()),
        first.plans_missing
    ))
}

/// One run of the suite.
#[derive(Debug, Clone, Copy)]
struct Job<'a> {
    seed: Option<u64>,
    name: &'a str,
    planner: Algorithm,
}

enum JobsEnd {
    /// Rows by job index, and how many runs could not be completed.
    Done {
        rows: Vec<(usize, Row)>,
        failed: usize,
    },
    Interrupted(i32),
}

/// What the workers have gathered so far.
#[derive(Default)]
struct Collected {
    rows: Vec<(usize, Row)>,
    failed: usize,
    interrupted: Option<i32>,
    /// Runs ended, by job index (true), so rows print in the order asked
    /// for: each once every run before it has ended.
    ended: Vec<bool>,
    printed: usize,
}

impl Collected {
    /// Prints the rows whose turn has come.
    fn print_in_order(&mut self) {
        while self.ended.get(self.printed) == Some(&true) {
            if let Some((_, row)) = self.rows.iter().find(|(k, _)| *k == self.printed) {
                println!("{}", table_row(row));
            }
            self.printed += 1;
        }
        let _ = std::io::stdout().flush();
    }
}

/// Runs `jobs_list`, `jobs` fleets at a time (each under a fleet name of
/// its own), printing each row as its run ends.
fn run_jobs(
    jobs_list: &[Job],
    jobs: usize,
    work: &Path,
    args: &SuiteArgs,
    progress: bool,
) -> anyhow::Result<JobsEnd> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results = Mutex::new(Collected {
        ended: vec![false; jobs_list.len()],
        ..Collected::default()
    });
    let total = jobs_list.len();
    let worker = || -> anyhow::Result<()> {
        loop {
            let k = next.fetch_add(1, Ordering::SeqCst);
            let Some(job) = jobs_list.get(k) else {
                return Ok(());
            };
            if results.lock().expect("no panics").interrupted.is_some() {
                return Ok(());
            }
            let planner_s = planner_name(job.planner);
            // Per seed only with --seeds: `--keep DIR` keeps
            // DIR/<scenario>-<planner>/ otherwise.
            let seed_s = match (job.seed, &args.seeds) {
                (Some(s), Some(_)) => format!("-seed{s}"),
                _ => String::new(),
            };
            let dir = work.join(format!("{}-{planner_s}{seed_s}", job.name));
            let fleet = format!("suite-{}-{k}", std::process::id());
            let end = run_one(job.name, job.planner, job.seed, &dir, &fleet)?;
            let mut r = results.lock().expect("no panics");
            let finished = done.fetch_add(1, Ordering::SeqCst) + 1;
            if progress {
                eprint!("\r\x1b[K");
            }
            match end {
                RunEnd::Done(row) => r.rows.push((k, row)),
                RunEnd::Failed(why) => {
                    r.failed += 1;
                    eprintln!(
                        "error: {} with {planner_s}{seed_s} did not complete: {why}",
                        job.name
                    );
                }
                RunEnd::Interrupted(signal) => {
                    r.interrupted.get_or_insert(signal);
                    return Ok(());
                }
            }
            r.ended[k] = true;
            if !args.quiet {
                r.print_in_order();
            }
            if progress && finished < total {
                eprint!("\r\x1b[K[{finished}/{total}] done ...");
            }
        }
    };
    std::thread::scope(|scope| -> anyhow::Result<()> {
        let handles: Vec<_> = (0..jobs).map(|_| scope.spawn(worker)).collect();
        for h in handles {
            h.join().expect("a suite worker panicked")?;
        }
        Ok(())
    })?;
    if progress {
        eprint!("\r\x1b[K");
    }
    let c = results.into_inner().expect("no panics");
    Ok(match c.interrupted {
        Some(signal) => JobsEnd::Interrupted(signal),
        None => JobsEnd::Done {
            rows: c.rows,
            failed: c.failed,
        },
    })
}

/// A column of `--csv`: its name in the header, and how a row writes it.
type CsvColumn = (&'static str, fn(&Row) -> String);

/// The columns of `--csv`, each name beside how a row writes it, so that
/// the header and the rows cannot drift apart. An absent value is empty.
const CSV_COLUMNS: &[CsvColumn] = &[
    ("scenario", |r| r.scenario.clone()),
    ("planner", |r| r.planner.to_string()),
    ("seed", |r| or_empty(r.seed)),
    ("robots", |r| r.robots.to_string()),
    ("success", |r| r.success.to_string()),
    ("collisions", |r| r.collisions.to_string()),
    ("min_clearance", |r| {
        or_empty(r.min_clearance.map(|c| format!("{c:.4}")))
    }),
    ("makespan_ticks", |r| or_empty(r.makespan_ticks)),
    ("flowtime_ticks", |r| or_empty(r.flowtime_ticks)),
    ("path_ratio", |r| {
        or_empty(r.path_ratio.map(|p| format!("{p:.4}")))
    }),
    ("stalls", |r| r.stalls.to_string()),
    ("compute_us_p50", |r| format!("{:.3}", r.compute_us_p50)),
    ("ticks", |r| r.ticks.to_string()),
    ("plans_missing", |r| r.plans_missing.to_string()),
];

/// A CSV field for a value a run may not have: empty when absent.
fn or_empty(value: Option<impl std::fmt::Display>) -> String {
    value.map(|v| v.to_string()).unwrap_or_default()
}

/// The CSV of `--csv`: a header, then one line per run.
fn csv(rows: &[Row]) -> String {
    let names: Vec<&str> = CSV_COLUMNS.iter().map(|(name, _)| *name).collect();
    let mut out = names.join(",") + "\n";
    for r in rows {
        let fields: Vec<String> = CSV_COLUMNS.iter().map(|(_, value)| value(r)).collect();
        out += &fields.join(",");
        out.push('\n');
    }
    out
}

fn print_summaries(summaries: &[stats::Summary]) {
    println!(
        "{:<16} {:<7} {:>4} {:>7} {:>22} {:>24} {:>5} {:>8} {:>6} {:>9}",
        "scenario",
        "planner",
        "runs",
        "success",
        "makespan mean±CI (med)",
        "flowtime mean±CI (med)",
        "coll",
        "min clr",
        "stalls",
        "vs orca"
    );
    for s in summaries {
        let versus = match (s.makespan_vs_orca_median, s.makespan_vs_orca_worst) {
            (Some(m), Some(w)) => format!("{m:.2} / {w:.2}"),
            _ => "-".into(),
        };
        println!(
            "{:<16} {:<7} {:>4} {:>6.0}% {:>22} {:>24} {:>5} {:>8} {:>6} {:>9}",
            s.scenario,
            s.planner,
            s.runs,
            100.0 * s.success_rate,
            stats::show(s.makespan_ticks),
            stats::show(s.flowtime_ticks),
            s.collisions,
            s.min_clearance.map_or("-".into(), |c| format!("{c:.3}")),
            s.stalls,
            versus
        );
    }
    println!(
        "(vs orca: median makespan over ORCA's median on the same seeds / the worst seed's ratio)"
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser, Debug)]
    struct Cli {
        #[command(flatten)]
        args: SuiteArgs,
    }

    fn report(
        clearances: (Option<f64>, Option<f64>),
        all_arrived: bool,
        makespan: Option<u64>,
    ) -> Report {
        let robot = shared::run_dir::RobotReport::new;
        let mut r = Report::nothing_seen("s", "f", Outcome::Finished);
        r.robots = 2;
        r.ticks = 40;
        r.all_arrived = all_arrived;
        (r.collisions, r.robot_collisions, r.obstacle_collisions) = (3, 1, 2);
        (r.min_robot_clearance, r.min_obstacle_clearance) = clearances;
        r.makespan_ticks = makespan;
        r.per_robot = vec![
            robot(0, Some(30), 3.0, 2.0),
            robot(1, None, 1.0, 1.0),
            robot(2, Some(0), 0.0, 0.0),
        ];
        r.latency_us.compute.p50 = 12.5;
        r
    }

    #[test]
    fn a_row_reads_the_report() {
        let row = Row::new(
            "s",
            Algorithm::Orca,
            None,
            &report((Some(0.2), Some(-0.05)), true, Some(38)),
        );
        assert_eq!(row.planner, "orca");
        assert_eq!(row.min_clearance, Some(-0.05));
        assert_eq!(row.makespan_ticks, Some(38));
        assert!(row.success);
        assert_eq!(
            (
                row.collisions,
                row.robot_collisions,
                row.obstacle_collisions
            ),
            (3, 1, 2)
        );
        // Robot 2 starts on its goal and is left out of the mean.
        assert_eq!(row.path_ratio, Some(1.25));
        assert_eq!(row.compute_us_p50, 12.5);
        let line = table_row(&row);
        assert_eq!(line.len(), table_header().len(), "{line}");
    }

    #[test]
    fn runs_that_lost_plans_say_so() {
        let healthy = Row::new(
            "s",
            Algorithm::Eabc,
            Some(4),
            &report((None, None), true, Some(38)),
        );
        assert_eq!(load_warning(std::slice::from_ref(&healthy)), None);
        let mut starved = report((None, None), true, Some(39));
        starved.plans_missing = 3;
        let starved = Row::new("t", Algorithm::Orca, Some(5), &starved);
        let text = csv(&[healthy.clone(), starved.clone()]);
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines[0].ends_with(",plans_missing"), "{}", lines[0]);
        assert!(
            lines[1].ends_with(",0") && lines[2].ends_with(",3"),
            "{text}"
        );
        assert_eq!(
            lines[0].split(',').count(),
            lines[2].split(',').count(),
            "{text}"
        );
        let warning = load_warning(&[healthy, starved]).expect("a warning");
        assert!(
            warning.contains("1 of 2 runs") && warning.contains("t orca seed 5, 3 plans"),
            "{warning}"
        );
    }

    #[test]
    fn missing_clearances_and_makespan_are_dashes() {
        let row = Row::new(
            "s",
            Algorithm::Eabc,
            None,
            &report((None, Some(0.3)), false, None),
        );
        assert_eq!(row.min_clearance, Some(0.3));
        assert!(!row.success);
        let row = Row::new(
            "s",
            Algorithm::Eabc,
            None,
            &report((None, None), false, None),
        );
        assert_eq!(row.min_clearance, None);
        let line = table_row(&row);
        assert!(line.contains(" no "), "{line}");
        assert_eq!(line.matches(" -").count(), 2, "{line}");
    }

    #[test]
    fn the_json_row_has_the_issue_keys() {
        let row = Row::new(
            "s",
            Algorithm::Eabc,
            None,
            &report((Some(0.1), Some(0.2)), true, Some(38)),
        );
        let v = serde_json::to_value(&row).unwrap();
        for key in JSON_KEYS {
            assert!(v.get(key).is_some(), "{key}");
        }
    }

    #[test]
    fn a_run_that_did_not_finish_is_no_success() {
        let mut r = report((Some(0.1), Some(0.2)), true, Some(38));
        r.outcome = Outcome::Aborted;
        assert!(!Row::new("s", Algorithm::Eabc, None, &r).success);
    }

    #[test]
    fn planners_and_scenarios_are_checked_by_name() {
        let cli = Cli::try_parse_from(["suite"]).unwrap();
        assert_eq!(cli.args.planners, PLANNERS.to_vec());
        assert!(cli.args.only.is_empty());
        let cli =
            Cli::try_parse_from(["suite", "--planners", "orca", "--only", "doorway,circle-8"])
                .unwrap();
        assert_eq!(cli.args.planners, vec![Algorithm::Orca]);
        assert_eq!(cli.args.only, vec!["doorway", "circle-8"]);
        let e = Cli::try_parse_from(["suite", "--planners", "eabc,rrt"]).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        let text = e.to_string();
        assert!(text.contains("eabc") && text.contains("orca"), "{text}");
        let e = Cli::try_parse_from(["suite", "--only", "circle-9"]).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("moving-crossing"), "{e}");
    }

    #[test]
    fn a_copy_carries_the_planner() {
        let (name, text) = SCENARIOS[0];
        let toml = with_planner(name, text, Algorithm::Orca).unwrap();
        let s = Scenario::parse(&toml, "copy").unwrap();
        assert_eq!(s.planner.algorithm, Algorithm::Orca);
        let mut original = Scenario::parse(text, name).unwrap();
        original.planner.algorithm = Algorithm::Orca;
        assert_eq!(s, original, "nothing else changes");
    }
}
