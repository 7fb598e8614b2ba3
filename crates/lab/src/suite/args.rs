//! `fleet suite`'s arguments.

use crate::suite::catalogue::{planner_name, PLANNERS, SCENARIOS};
use crate::suite::families::{Family, FAMILIES};
use crate::suite::setting::Setting;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use shared::scenario::{Algorithm, DeadlockRule};
use std::path::PathBuf;

fn planner_parser() -> impl TypedValueParser<Value = Algorithm> {
    PossibleValuesParser::new(PLANNERS.map(planner_name)).map(|name| {
        *PLANNERS
            .iter()
            .find(|a| planner_name(**a) == name)
            .expect("a possible value")
    })
}

fn family_parser() -> impl TypedValueParser<Value = Family> {
    PossibleValuesParser::new(FAMILIES.map(Family::name))
        .map(|name| Family::named(&name).expect("a possible value"))
}

fn rule_parser() -> impl TypedValueParser<Value = DeadlockRule> {
    PossibleValuesParser::new(DeadlockRule::ALL.map(DeadlockRule::name)).map(|name| {
        *DeadlockRule::ALL
            .iter()
            .find(|r| r.name() == name)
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
    /// Instead of the benchmark scenarios, scenes drawn from these families
    /// (comma separated), one per seed of --seeds, each in unicycle and
    /// point kinematics (rows NAME and NAME-point). The seed draws the scene
    /// and is the run's seed. Seeds 1-20 are for looking at while tuning;
    /// 1001-1100 are held out, for reporting.
    #[arg(long, value_delimiter = ',', value_parser = family_parser(), value_name = "NAME,...", requires = "seeds", conflicts_with = "only")]
    pub family: Vec<Family>,
    /// Run EABC once more for each of these deadlock-breaking rules (comma
    /// separated; default: every rule) with that rule turned off
    /// (`[planner.deadlock] off`), and report, rule by rule, EABC's median
    /// and worst makespan against ORCA's on the same seeds, instead of the
    /// per-run table. A rule whose removal worsens neither earns no place.
    #[arg(long, value_delimiter = ',', value_parser = rule_parser(), value_name = "RULE,...", num_args = 0.., requires = "seeds")]
    pub ablation: Option<Vec<DeadlockRule>>,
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
    /// Set a scenario key in every run (repeatable), e.g. --set
    /// planner.deadlock.window=4 or --set planner.weights=[0.4,0.3,0.3]:
    /// a value as in a scenario file (a bare word is a string). Refused
    /// before any run starts if a scenario would not accept it.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub settings: Vec<Setting>,
    /// Write the generated scenario files to DIR and exit (maintainers:
    /// `fleet suite --write-scenarios scenarios/bench`).
    #[arg(long, value_name = "DIR", hide = true)]
    pub write_scenarios: Option<PathBuf>,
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
}
