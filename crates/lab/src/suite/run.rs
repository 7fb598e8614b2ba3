//! `fleet suite`: one `fleet run` per (scenario, planner, seed), several
//! at a time, each under a fleet name of its own; the rows printed in the
//! order asked for, and written as JSON, CSV, a summary and a figure.

use crate::suite::args::SuiteArgs;
use crate::suite::catalogue::{for_run, planner_name, PLANNERS, SCENARIOS};
use crate::suite::families::Family;
use crate::suite::row::{csv, table_header, table_row, Row};
use crate::suite::setting::Setting;
use crate::suite::{ablation, distinct, figure, scenarios, summary};
use crate::work_dir::WorkDir;
use anyhow::Context;
use launch::children::{self, Output, Program};
use launch::RunArgs;
use runtime::exit::BadInput;
use runtime::signals;
use shared::run_dir::{Outcome, RunDir};
use shared::scenario::{Algorithm, DeadlockRule};
use shared::FleetName;
use std::io::{IsTerminal, Write};
use std::path::Path;
use std::time::Instant;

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
fn run_one(job: &Job, settings: &[Setting], dir: &Path, fleet: &str) -> anyhow::Result<RunEnd> {
    let Job {
        name,
        planner,
        seed,
        ..
    } = *job;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let input = dir.join("scenario.toml");
    let text = job.scenario_text();
    let mut settings = settings.to_vec();
    settings.extend(job.rule_off.map(ablation::setting));
    std::fs::write(&input, for_run(name, &text, planner, &settings)?)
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
    let (status, forwarded) = child.wait_passing_signals(launch::timing::RUN_STOP)?;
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
    Ok(RunEnd::Done(Row {
        rule_off: job.rule_off.map(DeadlockRule::name),
        ..Row::new(name, planner, seed, &report)
    }))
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

pub fn run(args: SuiteArgs) -> anyhow::Result<i32> {
    if let Some(dir) = &args.write_scenarios {
        return write_scenarios(dir);
    }
    let planners = distinct::in_order(&args.planners);
    if planners.is_empty() {
        return Err(BadInput(format!(
            "--planners: name at least one of {}",
            PLANNERS.map(planner_name).join(", ")
        ))
        .into());
    }
    // Bad settings are refused before any run starts, as a bad file would
    // be by `fleet run`.
    for (name, text) in SCENARIOS.iter().filter(|_| !args.settings.is_empty()) {
        for &planner in &planners {
            for_run(name, text, planner, &args.settings)?;
        }
    }
    for &family in args.family.iter().filter(|_| !args.settings.is_empty()) {
        let name = family.run_name(false);
        for_run(&name, &family.text(1, false), planners[0], &args.settings)?;
    }
    let ablated = ablation::rules(&args)?;
    if !args.quiet && !args.settings.is_empty() {
        let shown: Vec<String> = args.settings.iter().map(Setting::to_string).collect();
        println!("every run with {}", shown.join(", "));
    }
    let only = distinct::in_order(&args.only);
    // A family runs in both kinematics, as `NAME` and `NAME-point`.
    let selected: Vec<(String, Option<(Family, bool)>)> = if args.family.is_empty() {
        SCENARIOS
            .iter()
            .map(|(n, _)| (n.to_string(), None))
            .filter(|(n, _)| only.is_empty() || only.iter().any(|o| o == n))
            .collect()
    } else {
        distinct::in_order(&args.family)
            .into_iter()
            .flat_map(|f| [false, true].map(|point| (f.run_name(point), Some((f, point)))))
            .collect()
    };
    let seeds: Vec<Option<u64>> = match &args.seeds {
        Some(list) => list.0.iter().map(|&s| Some(u64::from(s))).collect(),
        None => vec![args.seed],
    };
    // With --ablation, EABC runs once more per rule, with it off.
    let variants: Vec<(Algorithm, Option<DeadlockRule>)> = planners
        .iter()
        .flat_map(|&planner| {
            let off = ablated.iter().filter(move |_| planner == Algorithm::Eabc);
            std::iter::once((planner, None)).chain(off.map(move |&rule| (planner, Some(rule))))
        })
        .collect();
    let mut jobs_list = Vec::new();
    for &seed in &seeds {
        for (name, family) in &selected {
            for &(planner, rule_off) in &variants {
                jobs_list.push(Job {
                    seed,
                    name,
                    planner,
                    family: *family,
                    rule_off,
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
    // An ablation's runs are too many to list; its table says what counts.
    let listing = !args.quiet && args.ablation.is_none();
    if listing {
        println!("{}", table_header());
    }
    let started = Instant::now();
    let outcome = run_jobs(
        &jobs_list,
        jobs.min(total.max(1)),
        &work.path,
        &args,
        (progress, listing),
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
        shared::run_dir::write_json(path, &rows)?;
    }
    if let Some(path) = &args.csv {
        shared::run_dir::write_atomically(path, csv(&rows).as_bytes())?;
    }
    if let Some(path) = &args.plot {
        figure::draw(&rows, path).with_context(|| format!("cannot draw {}", path.display()))?;
    }
    let summaries = summary::summarise(&rows);
    if let Some(path) = &args.summary_json {
        shared::run_dir::write_json(path, &summaries)?;
    }
    if !args.quiet {
        if args.ablation.is_some() {
            print!("{}", ablation::table(&summaries, &ablated));
        } else if args.seeds.is_some() {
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
    /// A family's scene (point kinematics when true), drawn from `seed`,
    /// instead of the benchmark file `name`.
    family: Option<(Family, bool)>,
    /// A deadlock-breaking rule turned off (`--ablation`).
    rule_off: Option<DeadlockRule>,
}

impl Job<'_> {
    /// The scenario file the run starts from.
    fn scenario_text(&self) -> String {
        match (self.family, self.seed) {
            (Some((family, point)), Some(seed)) => family.text(seed, point),
            (Some(_), None) => unreachable!("--family requires --seeds"),
            (None, _) => SCENARIOS
                .iter()
                .find(|(n, _)| *n == self.name)
                .map(|(_, t)| t.to_string())
                .expect("a known scenario"),
        }
    }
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
    (progress, listing): (bool, bool),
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
            let off_s = job
                .rule_off
                .map_or_else(String::new, |r| format!("-no-{}", r.name()));
            let dir = work.join(format!("{}-{planner_s}{off_s}{seed_s}", job.name));
            let fleet = format!("suite-{}-{k}", std::process::id());
            let end = run_one(job, &args.settings, &dir, &fleet)?;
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
                        "error: {} with {planner_s}{off_s}{seed_s} did not complete: {why}",
                        job.name
                    );
                }
                RunEnd::Interrupted(signal) => {
                    r.interrupted.get_or_insert(signal);
                    return Ok(());
                }
            }
            r.ended[k] = true;
            if listing {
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

fn print_summaries(summaries: &[summary::Summary]) {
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
            summary::show(s.makespan_ticks),
            summary::show(s.flowtime_ticks),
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
    use crate::suite::row::tests::report;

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
}
