//! `fleet gap`: how close each EABC step of a run came to the best point of
//! its search region.
//!
//! A run directory holds the scenario as the world ran it and every
//! robot's position at every tick, which is every snapshot the planners
//! saw: the obstacles follow from the scenario alone, a robot's velocity is
//! its last move over dt, and a robot is arrived exactly when the world's
//! own test says so. Each robot's decision maker is replayed over these
//! snapshots in order (so deadlock breaking keeps the same history), and
//! every EABC step it takes is kept and compared with the exact minimum of
//! its objective over its region ([`planner::gap`]). A replayed step that
//! gives the recorded objective terms to the bit is the recorded step; the
//! command says how many did.

use anyhow::{bail, Context, Result};
use planner::decide::{Decider, Method, Snapshot};
use planner::gap::{self, Comparison, Resolution};
use planner::step::OwnedStep;
use serde::Serialize;
use shared::run_dir::{self, RunDir};
use shared::scenario::Algorithm;
use shared::{Phase, RobotState, RobotStatus};
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;
use world::sim::Sim;

/// Arguments of `fleet gap`.
#[derive(clap::Args, Debug)]
pub struct GapArgs {
    /// Run directories of EABC runs (`fleet run SCENARIO --out DIR`, or the
    /// per-run directories `fleet suite --keep` leaves); their steps are
    /// pooled.
    #[arg(required = true, value_name = "RUN_DIR")]
    pub runs: Vec<PathBuf>,
    /// EABC generations to compare, comma-separated (default: the run's
    /// own, the paper's 20). The first also sets the evaluation budget of
    /// standard ABC and of random search.
    #[arg(long, value_delimiter = ',', value_parser = clap::value_parser!(u64).range(1..=100_000))]
    pub generations: Vec<u64>,
    /// Reference grid: points per side over the step disk's square.
    #[arg(long, default_value_t = Resolution::default().grid as u64, value_parser = clap::value_parser!(u64).range(11..=4001))]
    pub grid: u64,
    /// Reference samples along each curve (disk circle, cut chords,
    /// security circles) before golden-section refinement.
    #[arg(long, default_value_t = Resolution::default().curve as u64, value_parser = clap::value_parser!(u64).range(16..=1_000_000))]
    pub curve: u64,
    /// Also write the summary as JSON.
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,
    /// Also write one row per step as CSV.
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
}

/// One replayed step.
struct Step {
    run: usize,
    /// The scenario's name: steps are also summarised per scenario.
    scenario: std::sync::Arc<str>,
    tick: u64,
    robot: u32,
    step: OwnedStep,
}

/// What replaying one run gave.
struct Replay {
    steps: Vec<Step>,
    /// Plans in trajectory.csv.
    plans: usize,
    /// Of those, replayed to the same terms, bit for bit.
    reproduced: usize,
    generations: u64,
}

/// The summary of one method's gaps over every step.
#[derive(Debug, Serialize, PartialEq)]
pub struct MethodSummary {
    pub method: String,
    pub evaluations_median: f64,
    pub gap_median: f64,
    pub gap_p90: f64,
    pub gap_p99: f64,
    pub gap_max: f64,
    /// Steps whose relative gap is above 1e-3.
    pub above_1e3: usize,
}

/// One scenario's steps, summarised.
#[derive(Debug, Serialize)]
pub struct ScenarioSummary {
    pub scenario: String,
    pub steps: usize,
    pub methods: Vec<MethodSummary>,
}

/// `fleet gap --json`.
#[derive(Debug, Serialize)]
pub struct GapSummary {
    pub runs: Vec<String>,
    pub plans: usize,
    pub reproduced: usize,
    pub steps: usize,
    pub reference_grid: usize,
    pub reference_curve_samples: usize,
    /// Steps where an optimiser went below the reference (it missed).
    pub reference_missed: usize,
    /// Over every step.
    pub methods: Vec<MethodSummary>,
    /// Per scenario, in the order first met.
    pub scenarios: Vec<ScenarioSummary>,
    pub seconds: f64,
}

pub fn run(args: GapArgs) -> Result<i32> {
    let started = Instant::now();
    let resolution = Resolution {
        grid: args.grid as usize,
        curve: args.curve as usize,
    };
    let mut steps: Vec<Step> = Vec::new();
    let (mut plans, mut reproduced) = (0, 0);
    let mut own_generations = None;
    for (k, dir) in args.runs.iter().enumerate() {
        let replay = replay(dir, k)?;
        if own_generations.is_some_and(|g| g != replay.generations) && args.generations.is_empty() {
            bail!(
                "{} ran {} generations, an earlier run {}: say which to compare with --generations",
                dir.display(),
                replay.generations,
                own_generations.unwrap_or_default()
            );
        }
        own_generations = Some(replay.generations);
        plans += replay.plans;
        reproduced += replay.reproduced;
        steps.extend(replay.steps);
    }
    let generations: Vec<usize> = if args.generations.is_empty() {
        vec![own_generations.unwrap_or(20) as usize]
    } else {
        args.generations.iter().map(|&g| g as usize).collect()
    };
    eprintln!(
        "fleet gap: {} steps from {} run(s); reference grid {g}x{g} + {} per curve...",
        steps.len(),
        args.runs.len(),
        resolution.curve,
        g = resolution.grid
    );
    let measured = compare_all(&steps, &generations, resolution);
    // A step whose region is one point has nothing to measure.
    let (steps, comparisons): (Vec<Step>, Vec<Comparison>) = steps
        .into_iter()
        .zip(measured)
        .filter_map(|(s, c)| Some((s, c?)))
        .unzip();
    if steps.is_empty() {
        bail!("no EABC step with a region to measure in the given runs");
    }
    let summary = GapSummary {
        runs: args.runs.iter().map(|p| p.display().to_string()).collect(),
        plans,
        reproduced,
        steps: steps.len(),
        reference_grid: resolution.grid,
        reference_curve_samples: resolution.curve,
        reference_missed: comparisons.iter().filter(|c| c.reference_missed()).count(),
        methods: summarise(comparisons.iter(), &generations),
        scenarios: by_scenario(&steps, &comparisons, &generations),
        seconds: started.elapsed().as_secs_f64(),
    };
    print!("{}", table(&summary));
    if let Some(path) = &args.csv {
        run_dir::write_atomically(
            path,
            csv(&args.runs, &steps, &comparisons, &generations).as_bytes(),
        )?;
    }
    if let Some(path) = &args.json {
        run_dir::write_json(path, &summary)?;
    }
    Ok(0)
}

/// Replays run `dir`'s decisions and keeps every EABC step.
fn replay(dir: &Path, run: usize) -> Result<Replay> {
    // `fleet suite --keep` leaves each run's directory in `run/`.
    let nested = dir.join("run");
    let dir =
        if !dir.join(run_dir::TRAJECTORY).exists() && nested.join(run_dir::TRAJECTORY).exists() {
            nested.as_path()
        } else {
            dir
        };
    let run_dir = RunDir::new(dir);
    let scenario = run_dir.scenario()?;
    if scenario.planner.algorithm != Algorithm::Eabc {
        bail!(
            "{}: the run planned with {:?}; fleet gap measures EABC's steps",
            dir.display(),
            scenario.planner.algorithm
        );
    }
    let trajectory = run_dir.file(run_dir::TRAJECTORY);
    let n = scenario.robots.len();
    let (mut rows, torn) = run_dir.whole_trajectory(n)?;
    run_dir::warn_torn(&trajectory, torn);
    rows.sort_by_key(|r| (r.tick, r.robot));
    let generations = u64::from(scenario.planner.generations);
    let name: std::sync::Arc<str> = scenario.name.as_str().into();
    let tolerance = scenario.world.goal_tolerance;
    let dt = scenario.world.dt;
    let mut sim = Sim::new(scenario.clone());
    let mut deciders: Vec<Decider> = (0..n).map(|_| Decider::default()).collect();
    deciders.iter_mut().for_each(Decider::keep_steps);
    // The world's own tick-0 states; each tick's rows then overwrite what
    // moves.
    let mut robots: Vec<RobotState> = sim.robots().to_vec();
    let mut planned_before = vec![true; n];
    let mut out = Replay {
        steps: Vec::new(),
        plans: 0,
        reproduced: 0,
        generations,
    };
    let no_plans = vec![None; n];
    let mut rows = rows.as_slice();
    let mut tick = 0;
    while !rows.is_empty() {
        let count = rows.iter().take_while(|r| r.tick == rows[0].tick).count();
        let (now, rest) = rows.split_at(count);
        rows = rest;
        let at = now[0].tick;
        if at != tick || now.len() != n {
            bail!(
                "{}: tick {at} has {} row(s) after tick {}; a replay needs one row per robot per tick",
                trajectory.display(),
                now.len(),
                tick.max(1) - 1
            );
        }
        for row in now {
            let robot = &mut robots[row.robot as usize];
            let before = robot.position;
            robot.position = [row.x, row.y];
            robot.heading = row.theta;
            let d = (row.x - robot.goal[0]).hypot(row.y - robot.goal[1]);
            // The world's own rules (world::sim): the last move over dt,
            // arrived within the tolerance, holding after a tick with no plan.
            robot.velocity = if d < tolerance || at == 0 {
                [0.0; 2]
            } else {
                [(row.x - before[0]) / dt, (row.y - before[1]) / dt]
            };
            robot.status = if d < tolerance {
                RobotStatus::Arrived
            } else if planned_before[row.robot as usize] {
                RobotStatus::Moving
            } else {
                RobotStatus::Holding
            } as u32;
        }
        let header = sim.header(Phase::Running, 0);
        let method = Method::of(&header.planner)
            .context("the run's planner settings are not known to this build")?;
        let snapshot = Snapshot {
            tick: at,
            settings: &header.planner,
            robots: &robots,
            obstacles: sim.obstacles(),
            index: None,
        };
        for row in now {
            let i = row.robot as usize;
            planned_before[i] = row.terms.is_some();
            let Some(recorded) = row.terms else {
                continue;
            };
            let decision = deciders[i]
                .decide(method, &snapshot, &robots[i])
                .context("replaying a decision")?;
            out.plans += 1;
            let t = decision.terms;
            if [t.g, t.g1, t.g2, t.g3] == recorded {
                out.reproduced += 1;
            }
            if let Some(step) = deciders[i].take_step() {
                out.steps.push(Step {
                    run,
                    scenario: name.clone(),
                    tick: at,
                    robot: row.robot,
                    step,
                });
            }
        }
        // Only the obstacles of the simulation are used: advance them.
        sim.step(&no_plans);
        tick += 1;
    }
    Ok(out)
}

/// Every step compared, on every core; on a terminal, progress every few
/// seconds (a pooled suite is minutes of work).
fn compare_all(
    steps: &[Step],
    generations: &[usize],
    resolution: Resolution,
) -> Vec<Option<Comparison>> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    let chunk = steps.len().div_ceil(workers).max(1);
    let done = AtomicUsize::new(0);
    let show = std::io::stderr().is_terminal();
    std::thread::scope(|scope| {
        let handles: Vec<_> = steps
            .chunks(chunk)
            .map(|part| {
                let done = &done;
                scope.spawn(move || {
                    part.iter()
                        .map(|s| {
                            let c = gap::compare(&s.step, generations, resolution);
                            done.fetch_add(1, Ordering::Relaxed);
                            c
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        let started = Instant::now();
        while show && !handles.iter().all(|h| h.is_finished()) {
            std::thread::sleep(std::time::Duration::from_millis(200));
            if started.elapsed().as_millis() % 5000 < 200 {
                eprintln!(
                    "  {} of {} steps",
                    done.load(Ordering::Relaxed),
                    steps.len()
                );
            }
        }
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a gap worker panicked"))
            .collect()
    })
}

fn method_names(generations: &[usize]) -> Vec<String> {
    let mut names: Vec<String> = generations.iter().map(|g| format!("eabc-g{g}")).collect();
    names.push("abc".into());
    names.push("random".into());
    names
}

/// Per method: (value, evaluations) of each comparison, in the order of
/// [`method_names`].
fn attempts(c: &Comparison) -> impl Iterator<Item = &gap::Attempt> {
    c.eabc.iter().chain([&c.abc, &c.random])
}

fn by_scenario(
    steps: &[Step],
    comparisons: &[Comparison],
    generations: &[usize],
) -> Vec<ScenarioSummary> {
    let mut names: Vec<&str> = Vec::new();
    for s in steps {
        if !names.contains(&&*s.scenario) {
            names.push(&s.scenario);
        }
    }
    names
        .into_iter()
        .map(|name| {
            let of = || {
                steps
                    .iter()
                    .zip(comparisons)
                    .filter(move |(s, _)| &*s.scenario == name)
                    .map(|(_, c)| c)
            };
            ScenarioSummary {
                scenario: name.to_string(),
                steps: of().count(),
                methods: summarise(of(), generations),
            }
        })
        .collect()
}

fn summarise<'a>(
    comparisons: impl Iterator<Item = &'a Comparison> + Clone,
    generations: &[usize],
) -> Vec<MethodSummary> {
    method_names(generations)
        .into_iter()
        .enumerate()
        .map(|(m, method)| {
            let mut gaps: Vec<f64> = comparisons
                .clone()
                .map(|c| c.relative_gap(attempts(c).nth(m).expect("every method").value))
                .collect();
            gaps.sort_by(f64::total_cmp);
            let mut evaluations: Vec<f64> = comparisons
                .clone()
                .map(|c| attempts(c).nth(m).expect("every method").evaluations as f64)
                .collect();
            evaluations.sort_by(f64::total_cmp);
            // Every summary is of at least one step (`run` refuses none), so
            // a quantile is always a number.
            let q = |p| stats::quantile(&gaps, p).unwrap_or(f64::NAN);
            MethodSummary {
                method,
                evaluations_median: stats::quantile(&evaluations, 0.5).unwrap_or(f64::NAN),
                gap_median: q(0.5),
                gap_p90: q(0.9),
                gap_p99: q(0.99),
                gap_max: q(1.0),
                above_1e3: gaps.iter().filter(|&&g| g > 1e-3).count(),
            }
        })
        .collect()
}

fn table(s: &GapSummary) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} plans replayed from {} run(s), {} to the recorded terms bit for bit; {} steps measured",
        s.plans,
        s.runs.len(),
        s.reproduced,
        s.steps
    );
    let _ = writeln!(
        out,
        "relative gap (g - g*) / max(|g*|, c1 r); reference: {g}x{g} grid over the step disk + {} samples per curve, refined; {:.1} s",
        s.reference_curve_samples,
        s.seconds,
        g = s.reference_grid
    );
    let _ = writeln!(
        out,
        "{:<12} {:>11} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "method", "evals(p50)", "median", "p90", "p99", "max", ">1e-3"
    );
    for m in &s.methods {
        let _ = writeln!(
            out,
            "{:<12} {:>11.0} {:>10.2e} {:>10.2e} {:>10.2e} {:>10.2e} {:>10}",
            m.method,
            m.evaluations_median,
            m.gap_median,
            m.gap_p90,
            m.gap_p99,
            m.gap_max,
            m.above_1e3
        );
    }
    if s.scenarios.len() > 1 {
        let _ = writeln!(out, "\nby scenario:");
        let _ = writeln!(
            out,
            "{:<18} {:<12} {:>7} {:>10} {:>10} {:>10}",
            "scenario", "method", "steps", "median", "p99", "max"
        );
        for sc in &s.scenarios {
            for m in &sc.methods {
                let _ = writeln!(
                    out,
                    "{:<18} {:<12} {:>7} {:>10.2e} {:>10.2e} {:>10.2e}",
                    sc.scenario, m.method, sc.steps, m.gap_median, m.gap_p99, m.gap_max
                );
            }
        }
    }
    if s.reference_missed > 0 {
        let _ = writeln!(
            out,
            "warning: in {} step(s) an optimiser went below the reference; gaps there are measured from the lowest value found (try a finer --grid)",
            s.reference_missed
        );
    }
    out
}

fn csv(
    runs: &[PathBuf],
    steps: &[Step],
    comparisons: &[Comparison],
    generations: &[usize],
) -> String {
    let names = method_names(generations);
    let mut out = String::from("run,scenario,tick,robot,reference");
    for name in &names {
        let _ = write!(out, ",{name},{name}_evaluations,{name}_gap");
    }
    out.push('\n');
    for (s, c) in steps.iter().zip(comparisons) {
        let _ = write!(
            out,
            "{},{},{},{},{}",
            runs[s.run].display(),
            s.scenario,
            s.tick,
            s.robot,
            c.reference
        );
        for a in attempts(c) {
            let _ = write!(
                out,
                ",{},{},{}",
                a.value,
                a.evaluations,
                c.relative_gap(a.value)
            );
        }
        out.push('\n');
    }
    out
}
