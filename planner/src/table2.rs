//! The `eabc` command: the paper's Table 2 experiment (SPEC §3) run with our
//! EABC and our standard ABC, side by side with the paper's means, and a
//! single-run mode. `bin/eabc.rs` only parses arguments and calls [`run`].

use crate::abc::{self, AbcParams};
use crate::functions::{FunctionProblem, TestFunction};
use crate::optimizer::{self, EabcParams, PlannerRng};
use clap::{Args, Parser, Subcommand, ValueEnum};
use rand::SeedableRng;
use serde::Serialize;
use std::fmt::Write as _;
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

/// An optimiser the experiment can run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// Liang & Lee's efficient ABC (SPEC §2), paper parameters.
    Eabc,
    /// Karaboga's standard ABC, colony 20, limit SN*D.
    Abc,
}

impl Algorithm {
    /// "eabc" or "abc".
    pub fn id(self) -> &'static str {
        match self {
            Self::Eabc => "eabc",
            Self::Abc => "abc",
        }
    }
}

/// The paper's Table 2 means (D = 10, 1000 generations) as `(EABC, ABC)`,
/// f1..f12 (SPEC §3).
pub const PAPER_TABLE2: [(f64, f64); 12] = [
    (6.94e-16, 5.62e-6),
    (1.49e-9, 2.26e-5),
    (3.01e-15, 7.65e-5),
    (5.73e-6, 1.14),
    (4.22e-3, 5.21),
    (1.17e-17, 3.28e-11),
    (0.33, 0.62),
    (1.84e-6, 0.59),
    (1.25e-8, 1.60e-3),
    (3.96e-2, 0.13),
    (4.18e-15, 5.34e-10),
    (0.998, 0.998),
];

/// The paper's mean for `function` under `algorithm`.
pub fn paper_mean(function: TestFunction, algorithm: Algorithm) -> f64 {
    let (e, a) = PAPER_TABLE2[function.index()];
    match algorithm {
        Algorithm::Eabc => e,
        Algorithm::Abc => a,
    }
}

/// SplitMix64's finaliser: decorrelates nearby seeds.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of run `run` of `function` under `algorithm` in an experiment
/// seeded with `seed`. It depends on nothing else (not on which functions
/// or algorithms are selected), so `eabc run --seed S` reproduces run 0 of
/// `eabc table2 --seed S`.
pub fn run_seed(seed: u64, function: TestFunction, algorithm: Algorithm, run: u64) -> u64 {
    let a = algorithm as u64;
    mix(mix(mix(seed) ^ function.index() as u64) ^ (a << 32 | run))
}

/// One run's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunRecord {
    /// Best objective value found.
    pub value: f64,
    /// Objective evaluations used.
    pub evaluations: u64,
    /// Wall time of the run in milliseconds.
    pub ms: f64,
    /// The population size PS, averaged over the run (after initialisation
    /// and after every generation); ABC's colony is fixed.
    pub population_mean: f64,
}

/// What one run optimises with: EABC with some parameters, or ABC.
#[derive(Clone, Debug, PartialEq)]
pub enum Optimiser {
    Eabc(EabcParams),
    Abc,
}

impl Optimiser {
    /// `algorithm` with the paper's parameters.
    pub fn paper(algorithm: Algorithm) -> Self {
        match algorithm {
            Algorithm::Eabc => Self::Eabc(EabcParams::default()),
            Algorithm::Abc => Self::Abc,
        }
    }
}

/// One run of `algorithm` on `function` (in `dim` dimensions, f12 in 2) for
/// `generations` generations. The optimiser and f7's noise get separate
/// streams derived from `seed`.
pub fn run_once(
    function: TestFunction,
    dim: usize,
    generations: usize,
    algorithm: Algorithm,
    seed: u64,
) -> RunRecord {
    // The paper's parameters (PS 10 in [2, 20], dm 0.1, rm 0.0292); it
    // gives no other values for the test functions.
    run_with(
        function,
        dim,
        generations,
        &Optimiser::paper(algorithm),
        seed,
    )
}

/// [`run_once`] with any [`Optimiser`].
pub fn run_with(
    function: TestFunction,
    dim: usize,
    generations: usize,
    optimiser: &Optimiser,
    seed: u64,
) -> RunRecord {
    let mut problem = FunctionProblem::new(function, dim, mix(seed ^ 0x6E6F_6973_6521));
    let mut rng = PlannerRng::seed_from_u64(seed);
    let start = Instant::now();
    let (value, evaluations, population_mean) = match optimiser {
        Optimiser::Eabc(params) => {
            let params = EabcParams {
                generations,
                ..params.clone()
            };
            let (mut sum, mut looks) = (0usize, 0usize);
            let out = optimizer::run_with_observer(&mut problem, &params, &mut rng, |c| {
                sum += c.len();
                looks += 1;
            });
            (out.value, out.evaluations, sum as f64 / looks.max(1) as f64)
        }
        Optimiser::Abc => {
            let params = AbcParams {
                cycles: generations,
                ..AbcParams::default()
            };
            let out = abc::run(&mut problem, &params, &mut rng);
            (out.value, out.evaluations, params.colony_size as f64)
        }
    };
    RunRecord {
        value,
        evaluations,
        ms: start.elapsed().as_secs_f64() * 1e3,
        population_mean,
    }
}

/// One row of the table, serialised with exactly the keys scripts read.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    /// "f1".."f12".
    pub function: String,
    /// "eabc" or "abc".
    pub algorithm: Algorithm,
    /// Dimension used (2 for f12).
    pub dim: usize,
    /// Generations per run.
    pub generations: usize,
    /// Number of runs.
    pub runs: usize,
    /// Mean of the runs' best values.
    pub mean: f64,
    /// Sample standard deviation (n - 1) of the best values; 0 for one run.
    pub std: f64,
    /// Smallest best value.
    pub best: f64,
    /// Largest best value.
    pub worst: f64,
    /// Mean evaluations per run.
    pub evaluations_mean: f64,
    /// Mean wall time per run, milliseconds.
    pub ms_per_run_mean: f64,
    /// Mean population size over the runs ([`RunRecord::population_mean`]).
    pub population_mean: f64,
}

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct Table2Config {
    /// Runs per function and algorithm.
    pub runs: usize,
    /// Generations per run.
    pub generations: usize,
    /// Dimension of f1..f11.
    pub dim: usize,
    /// Functions, in output order.
    pub functions: Vec<TestFunction>,
    /// Algorithms, in output order within a function.
    pub algorithms: Vec<Algorithm>,
    /// Experiment seed.
    pub seed: u64,
}

impl Default for Table2Config {
    fn default() -> Self {
        Self {
            runs: 30,
            generations: 1000,
            dim: 10,
            functions: TestFunction::ALL.to_vec(),
            algorithms: vec![Algorithm::Eabc, Algorithm::Abc],
            seed: 1,
        }
    }
}

/// Aggregates `runs` runs of one function and algorithm.
pub fn row(cfg: &Table2Config, function: TestFunction, algorithm: Algorithm) -> Row {
    let runs = cfg.runs.max(1);
    let records: Vec<RunRecord> = (0..runs as u64)
        .map(|r| {
            run_once(
                function,
                cfg.dim,
                cfg.generations,
                algorithm,
                run_seed(cfg.seed, function, algorithm, r),
            )
        })
        .collect();
    let n = runs as f64;
    let mean = records.iter().map(|r| r.value).sum::<f64>() / n;
    let var = if runs > 1 {
        records
            .iter()
            .map(|r| (r.value - mean).powi(2))
            .sum::<f64>()
            / (n - 1.0)
    } else {
        0.0
    };
    Row {
        function: function.id().to_string(),
        algorithm,
        dim: function.dim_for(cfg.dim),
        generations: cfg.generations,
        runs,
        mean,
        std: var.sqrt(),
        best: records
            .iter()
            .map(|r| r.value)
            .fold(f64::INFINITY, f64::min),
        worst: records
            .iter()
            .map(|r| r.value)
            .fold(f64::NEG_INFINITY, f64::max),
        evaluations_mean: records.iter().map(|r| r.evaluations as f64).sum::<f64>() / n,
        ms_per_run_mean: records.iter().map(|r| r.ms).sum::<f64>() / n,
        population_mean: records.iter().map(|r| r.population_mean).sum::<f64>() / n,
    }
}

/// Runs the whole experiment, calling `on_row` as each row is finished.
pub fn table2(cfg: &Table2Config, mut on_row: impl FnMut(&Row)) -> Vec<Row> {
    let mut rows = Vec::new();
    for &f in &cfg.functions {
        for &a in &cfg.algorithms {
            let r = row(cfg, f, a);
            on_row(&r);
            rows.push(r);
        }
    }
    rows
}

/// The table's header line.
pub fn header() -> String {
    format!(
        "{:<4} {:<5} {:>3} {:>10} {:>10} {:>10} {:>9} {:>8} {:>5} {:>10} {:>9}",
        "fn", "alg", "D", "mean", "std", "best", "evals", "ms/run", "PS", "paper", "ours/ppr"
    )
}

/// One table line for `row`, with the paper's mean beside ours.
pub fn format_row(row: &Row) -> String {
    let paper = row
        .function
        .parse::<TestFunction>()
        .map(|f| paper_mean(f, row.algorithm))
        .unwrap_or(f64::NAN);
    format!(
        "{:<4} {:<5} {:>3} {:>10.3e} {:>10.3e} {:>10.3e} {:>9.0} {:>8.3} {:>5.1} {:>10.3e} {:>9.2e}",
        row.function,
        row.algorithm.id(),
        row.dim,
        row.mean,
        row.std,
        row.best,
        row.evaluations_mean,
        row.ms_per_run_mean,
        row.population_mean,
        paper,
        row.mean / paper
    )
}

/// The closing lines: how our EABC compares with our ABC and with the paper.
pub fn summary(rows: &[Row]) -> String {
    let mut out = String::new();
    let find = |f: &str, a: Algorithm| rows.iter().find(|r| r.function == f && r.algorithm == a);
    let (mut better, mut ties, mut compared, mut within, mut with_paper) = (0, 0, 0, 0, 0);
    for f in TestFunction::ALL {
        let e = find(f.id(), Algorithm::Eabc);
        if let (Some(e), Some(a)) = (e, find(f.id(), Algorithm::Abc)) {
            compared += 1;
            if e.mean < a.mean {
                better += 1;
            } else if e.mean == a.mean {
                ties += 1;
            }
        }
        if let Some(e) = e {
            with_paper += 1;
            if e.mean <= 10.0 * paper_mean(f, Algorithm::Eabc) {
                within += 1;
            }
        }
    }
    if compared > 0 {
        let _ = writeln!(
            out,
            "EABC mean < ABC mean on {better} of {compared} functions ({ties} ties)"
        );
    }
    if with_paper > 0 {
        let _ = writeln!(
            out,
            "EABC mean <= 10x the paper's EABC mean on {within} of {with_paper} functions"
        );
    }
    out
}

const EXAMPLES: &str = "\
Examples:
  eabc table2                                   # the paper's Table 2: 30 runs, 1000 generations, D = 10
  eabc table2 --runs 5 --algorithms eabc --json table2.json
  eabc run --function f8 --dim 10 --generations 1000 --algorithm eabc --seed 7

Exit status: 0 on success, 2 for bad arguments, 1 if output cannot be written.";

/// The `eabc` command line.
#[derive(Debug, Parser)]
#[command(
    name = "eabc",
    version,
    about = "EABC (Liang & Lee 2015) and standard ABC on the paper's twelve test functions",
    after_help = EXAMPLES
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Reproduce Table 2: every function under every chosen algorithm, with the paper's mean beside ours.
    Table2(Table2Args),
    /// Run one function once and print the best value and the evaluation count.
    Run(RunArgs),
}

fn positive() -> clap::builder::RangedU64ValueParser<usize> {
    clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1_000_000)
}

/// Arguments of `eabc table2`.
#[derive(Debug, Args)]
pub struct Table2Args {
    /// Runs per function and algorithm.
    #[arg(long, default_value_t = 30, value_parser = positive())]
    pub runs: usize,
    /// Generations (cycles for ABC) per run.
    #[arg(long, default_value_t = 1000, value_parser = positive())]
    pub generations: usize,
    /// Dimension of f1..f11 (f12 is always 2-D).
    #[arg(long, default_value_t = 10, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=10_000))]
    pub dim: usize,
    /// Algorithms to run, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "eabc,abc")]
    pub algorithms: Vec<Algorithm>,
    /// Experiment seed; every run's seed is derived from it.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also write the rows as a JSON array to this file.
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,
    /// The population lever, side by side: the literal EABC, ABC, EABC
    /// with a fixed population of 10, 14 and 20, EABC with the similarity
    /// removal off, and EABC with PS_min 14; each function's mean and each
    /// variant's mean population size. Ignores --algorithms.
    #[arg(long)]
    pub ablation: bool,
}

/// One column of `eabc table2 --ablation`.
pub struct Variant {
    pub name: &'static str,
    pub optimiser: Optimiser,
}

/// The ablation's variants, the literal reading first.
pub fn ablation_variants() -> Vec<Variant> {
    let paper = EabcParams::default();
    let fixed = |ps: usize| EabcParams {
        population: ps,
        min_population: ps,
        max_population: ps,
        ..paper.clone()
    };
    vec![
        Variant {
            name: "literal",
            optimiser: Optimiser::Eabc(paper.clone()),
        },
        Variant {
            name: "abc",
            optimiser: Optimiser::Abc,
        },
        Variant {
            name: "ps10",
            optimiser: Optimiser::Eabc(fixed(10)),
        },
        Variant {
            name: "ps14",
            optimiser: Optimiser::Eabc(fixed(14)),
        },
        Variant {
            name: "ps20",
            optimiser: Optimiser::Eabc(fixed(20)),
        },
        Variant {
            name: "no-sim",
            optimiser: Optimiser::Eabc(EabcParams {
                similarity_threshold: 0.0,
                similarity_distance: 0.0,
                ..paper.clone()
            }),
        },
        Variant {
            name: "min14",
            optimiser: Optimiser::Eabc(EabcParams {
                population: 14,
                min_population: 14,
                ..paper
            }),
        },
    ]
}

/// One cell of the ablation: a function under a variant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AblationCell {
    pub function: String,
    pub variant: &'static str,
    pub mean: f64,
    pub population_mean: f64,
}

/// Runs the ablation: every function under every variant, `cfg.runs` runs
/// each, EABC variants on the same seeds as the literal EABC.
pub fn ablation(cfg: &Table2Config) -> Vec<AblationCell> {
    let mut cells = Vec::new();
    for &f in &cfg.functions {
        for v in ablation_variants() {
            let algorithm = match v.optimiser {
                Optimiser::Eabc(_) => Algorithm::Eabc,
                Optimiser::Abc => Algorithm::Abc,
            };
            let records: Vec<RunRecord> = (0..cfg.runs.max(1) as u64)
                .map(|r| {
                    run_with(
                        f,
                        cfg.dim,
                        cfg.generations,
                        &v.optimiser,
                        run_seed(cfg.seed, f, algorithm, r),
                    )
                })
                .collect();
            let n = records.len() as f64;
            cells.push(AblationCell {
                function: f.id().to_string(),
                variant: v.name,
                mean: records.iter().map(|r| r.value).sum::<f64>() / n,
                population_mean: records.iter().map(|r| r.population_mean).sum::<f64>() / n,
            });
        }
    }
    cells
}

/// The ablation as a table: a row per function, a column per variant, the
/// paper's EABC mean last; then each variant's population size.
pub fn format_ablation(cells: &[AblationCell]) -> String {
    let variants = ablation_variants();
    let mut out = format!("{:<4}", "fn");
    for v in &variants {
        let _ = write!(out, " {:>10}", v.name);
    }
    let _ = writeln!(out, " {:>10}", "paper");
    for f in TestFunction::ALL {
        let mine: Vec<&AblationCell> = cells.iter().filter(|c| c.function == f.id()).collect();
        if mine.is_empty() {
            continue;
        }
        let _ = write!(out, "{:<4}", f.id());
        for c in &mine {
            let _ = write!(out, " {:>10.3e}", c.mean);
        }
        let _ = writeln!(out, " {:>10.3e}", paper_mean(f, Algorithm::Eabc));
    }
    let _ = write!(out, "{:<4}", "PS");
    for v in &variants {
        let of_v: Vec<f64> = cells
            .iter()
            .filter(|c| c.variant == v.name)
            .map(|c| c.population_mean)
            .collect();
        let _ = write!(
            out,
            " {:>10.1}",
            of_v.iter().sum::<f64>() / of_v.len().max(1) as f64
        );
    }
    let _ = writeln!(out);
    out
}

/// Arguments of `eabc run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Test function, f1..f12.
    #[arg(long)]
    pub function: TestFunction,
    /// Dimension (ignored by f12, which is 2-D).
    #[arg(long, default_value_t = 10, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=10_000))]
    pub dim: usize,
    /// Generations (cycles for ABC).
    #[arg(long, default_value_t = 1000, value_parser = positive())]
    pub generations: usize,
    /// Algorithm.
    #[arg(long, value_enum, default_value = "eabc")]
    pub algorithm: Algorithm,
    /// Seed; the same seed as run 0 of `eabc table2 --seed S`.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Why the command failed.
#[derive(Debug, thiserror::Error)]
pub enum CliRunError {
    /// An argument clap could not check is unusable.
    #[error("{0}")]
    BadInput(String),
    /// The JSON file could not be created or written.
    #[error("cannot write {path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Standard output could not be written.
    #[error("cannot write to standard output: {0}")]
    Stdout(#[source] std::io::Error),
}

impl CliRunError {
    /// The process exit code: 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::BadInput(_) => 2,
            Self::Json { .. } | Self::Stdout(_) => 1,
        }
    }
}

/// Executes a parsed command line, writing the report to `out`.
pub fn run(cli: Cli, out: &mut impl Write) -> Result<(), CliRunError> {
    match cli.command {
        Command::Table2(args) => run_table2(args, out),
        Command::Run(args) => run_single(args, out),
    }
}

fn run_ablation(args: &Table2Args, out: &mut impl Write) -> Result<(), CliRunError> {
    let cfg = Table2Config {
        runs: args.runs,
        generations: args.generations,
        dim: args.dim,
        seed: args.seed,
        ..Table2Config::default()
    };
    writeln!(
        out,
        "Table 2 ablation: {} runs, {} generations, D = {} (f12: 2), seed {}; means of the best values",
        cfg.runs, cfg.generations, cfg.dim, cfg.seed
    )
    .map_err(CliRunError::Stdout)?;
    let cells = ablation(&cfg);
    write!(out, "{}", format_ablation(&cells)).map_err(CliRunError::Stdout)?;
    writeln!(
        out,
        "literal: PS 10 in [2, 20] as the paper reads; psN: PS fixed at N; no-sim: no similarity \
         removal; min14: PS 14 in [14, 20]; PS: mean population size over runs and generations"
    )
    .map_err(CliRunError::Stdout)?;
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&cells).map_err(std::io::Error::from);
        text.and_then(|t| std::fs::write(path, t + "\n"))
            .map_err(|source| CliRunError::Json {
                path: path.clone(),
                source,
            })?;
        writeln!(out, "wrote {}", path.display()).map_err(CliRunError::Stdout)?;
    }
    Ok(())
}

fn run_table2(args: Table2Args, out: &mut impl Write) -> Result<(), CliRunError> {
    if args.ablation {
        return run_ablation(&args, out);
    }
    let mut algorithms = Vec::new();
    for a in args.algorithms {
        if !algorithms.contains(&a) {
            algorithms.push(a);
        }
    }
    if algorithms.is_empty() {
        return Err(CliRunError::BadInput(
            "--algorithms needs at least one of eabc, abc".into(),
        ));
    }
    let cfg = Table2Config {
        runs: args.runs,
        generations: args.generations,
        dim: args.dim,
        functions: TestFunction::ALL.to_vec(),
        algorithms,
        seed: args.seed,
    };
    // Create the JSON file first so that a bad path fails before the run.
    let mut json = match &args.json {
        Some(path) => Some((
            path.clone(),
            std::fs::File::create(path).map_err(|source| CliRunError::Json {
                path: path.clone(),
                source,
            })?,
        )),
        None => None,
    };
    writeln!(
        out,
        "Table 2: {} runs, {} generations, D = {} (f12: 2), seed {}",
        cfg.runs, cfg.generations, cfg.dim, cfg.seed
    )
    .map_err(CliRunError::Stdout)?;
    writeln!(out, "{}", header()).map_err(CliRunError::Stdout)?;
    let mut io_err = None;
    let rows = table2(&cfg, |r| {
        if io_err.is_none() {
            if let Err(e) = writeln!(out, "{}", format_row(r)).and_then(|_| out.flush()) {
                io_err = Some(e);
            }
        }
    });
    if let Some(e) = io_err {
        return Err(CliRunError::Stdout(e));
    }
    write!(out, "{}", summary(&rows)).map_err(CliRunError::Stdout)?;
    if let Some((path, file)) = json.as_mut() {
        let mut w = std::io::BufWriter::new(file);
        serde_json::to_writer_pretty(&mut w, &rows)
            .map_err(std::io::Error::from)
            .and_then(|_| writeln!(w))
            .and_then(|_| w.flush())
            .map_err(|source| CliRunError::Json {
                path: path.clone(),
                source,
            })?;
        writeln!(out, "wrote {}", path.display()).map_err(CliRunError::Stdout)?;
    }
    Ok(())
}

fn run_single(args: RunArgs, out: &mut impl Write) -> Result<(), CliRunError> {
    let seed = run_seed(args.seed, args.function, args.algorithm, 0);
    let rec = run_once(
        args.function,
        args.dim,
        args.generations,
        args.algorithm,
        seed,
    );
    writeln!(
        out,
        "{} {} D={} generations={} seed={}: best {:.6e}, evaluations {}, {:.3} ms",
        args.function,
        args.algorithm.id(),
        args.function.dim_for(args.dim),
        args.generations,
        args.seed,
        rec.value,
        rec.evaluations,
        rec.ms
    )
    .map_err(CliRunError::Stdout)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_is_well_formed() {
        Cli::command().debug_assert();
    }

    #[test]
    fn bad_arguments_are_usage_errors() {
        for args in [
            &["eabc", "table2", "--runs", "0"][..],
            &["eabc", "table2", "--algorithms", "pso"],
            &["eabc", "table2", "--dim", "-3"],
            &["eabc", "run", "--function", "f13"],
            &["eabc", "run"],
        ] {
            let err = Cli::try_parse_from(args).unwrap_err();
            assert_eq!(err.exit_code(), 2, "{args:?}");
        }
        let ok = Cli::try_parse_from(["eabc", "table2", "--algorithms", "abc,eabc"]).unwrap();
        match ok.command {
            Command::Table2(a) => {
                assert_eq!(a.algorithms, vec![Algorithm::Abc, Algorithm::Eabc]);
                assert_eq!((a.runs, a.generations, a.dim), (30, 1000, 10));
            }
            Command::Run(_) => panic!("parsed the wrong subcommand"),
        }
    }

    #[test]
    fn json_rows_have_exactly_the_agreed_keys() {
        let cfg = Table2Config {
            runs: 2,
            generations: 5,
            dim: 3,
            functions: vec![TestFunction::F1, TestFunction::F12],
            algorithms: vec![Algorithm::Eabc, Algorithm::Abc],
            seed: 9,
        };
        let rows = table2(&cfg, |_| {});
        let v = serde_json::to_value(&rows).unwrap();
        let arr = v.as_array().unwrap();
        assert_eq!(arr.len(), 4);
        let mut keys: Vec<&str> = arr[0]
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "algorithm",
                "best",
                "dim",
                "evaluations_mean",
                "function",
                "generations",
                "mean",
                "ms_per_run_mean",
                "population_mean",
                "runs",
                "std",
                "worst"
            ]
        );
        assert_eq!(arr[0]["function"], "f1");
        assert_eq!(arr[1]["algorithm"], "abc");
        assert_eq!(arr[2]["dim"], 2); // f12
        assert!(rows.iter().all(|r| r.best <= r.mean && r.mean <= r.worst));
    }

    /// The ablation's literal and ABC columns are Table 2's own rows (the
    /// same seeds), and a fixed population stays at its size.
    #[test]
    fn the_ablation_reads_the_literal_columns_from_table2() {
        let cfg = Table2Config {
            runs: 2,
            generations: 20,
            dim: 3,
            functions: vec![TestFunction::F1, TestFunction::F5],
            algorithms: vec![Algorithm::Eabc, Algorithm::Abc],
            seed: 4,
        };
        let rows = table2(&cfg, |_| {});
        let cells = ablation(&cfg);
        assert_eq!(cells.len(), 2 * ablation_variants().len());
        let cell = |f: &str, v: &str| {
            cells
                .iter()
                .find(|c| c.function == f && c.variant == v)
                .unwrap()
                .clone()
        };
        for row in &rows {
            let v = match row.algorithm {
                Algorithm::Eabc => "literal",
                Algorithm::Abc => "abc",
            };
            let c = cell(&row.function, v);
            assert_eq!(c.mean.to_bits(), row.mean.to_bits(), "{v} {}", row.function);
            assert_eq!(c.population_mean, row.population_mean);
        }
        assert_eq!(cell("f1", "ps14").population_mean, 14.0);
        assert!(
            format_ablation(&cells).lines().count() == 4,
            "header, 2 functions, PS"
        );
    }

    #[test]
    fn a_run_is_reproducible_and_run_matches_table2_run_zero() {
        let a = run_once(TestFunction::F7, 4, 30, Algorithm::Eabc, 11);
        let b = run_once(TestFunction::F7, 4, 30, Algorithm::Eabc, 11);
        assert_eq!(
            (a.value.to_bits(), a.evaluations),
            (b.value.to_bits(), b.evaluations)
        );
        let cfg = Table2Config {
            runs: 1,
            generations: 30,
            dim: 4,
            functions: vec![TestFunction::F7],
            algorithms: vec![Algorithm::Eabc],
            seed: 5,
        };
        let row = row(&cfg, TestFunction::F7, Algorithm::Eabc);
        let single = run_once(
            TestFunction::F7,
            4,
            30,
            Algorithm::Eabc,
            run_seed(5, TestFunction::F7, Algorithm::Eabc, 0),
        );
        assert_eq!(row.mean, single.value);
    }

    #[test]
    fn commands_write_their_reports() {
        let mut out = Vec::new();
        let cli = Cli::try_parse_from([
            "eabc",
            "run",
            "--function",
            "f12",
            "--generations",
            "10",
            "--seed",
            "3",
        ])
        .unwrap();
        run(cli, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(
            text.starts_with("f12 eabc D=2 generations=10 seed=3: best "),
            "{text}"
        );
        assert!(text.contains("evaluations "));

        let dir = std::env::temp_dir().join(format!("eabc-table2-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.json");
        let cli = Cli::try_parse_from([
            "eabc",
            "table2",
            "--runs",
            "1",
            "--generations",
            "2",
            "--dim",
            "2",
            "--json",
            path.to_str().unwrap(),
        ])
        .unwrap();
        let mut out = Vec::new();
        run(cli, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert_eq!(
            text.lines()
                .filter(|l| l.starts_with('f') && l[1..2].parse::<u8>().is_ok())
                .count(),
            24,
            "{text}"
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(v.as_array().unwrap().len(), 24);
        std::fs::remove_dir_all(&dir).unwrap();

        let cli = Cli::try_parse_from([
            "eabc",
            "table2",
            "--runs",
            "1",
            "--json",
            "/nonexistent-dir/x.json",
        ])
        .unwrap();
        let err = run(cli, &mut Vec::new()).unwrap_err();
        assert_eq!(err.exit_code(), 1);
        assert!(err.to_string().contains("/nonexistent-dir/x.json"));
    }
}
