//! `fleet suite --ablation`: EABC once more per deadlock-breaking rule,
//! with that rule turned off, and a table of what each removal costs
//! against ORCA on the same seeds.

use crate::suite::args::SuiteArgs;
use crate::suite::distinct;
use crate::suite::setting::Setting;
use crate::suite::summary::Summary;
use runtime::exit::BadInput;
use shared::scenario::{Algorithm, DeadlockRule};
use std::fmt::Write;

/// The `--set` that turns `rule` off in a run.
pub fn setting(rule: DeadlockRule) -> Setting {
    Setting {
        key: ["planner", "deadlock", "off"].map(String::from).to_vec(),
        value: toml::Value::Array(vec![toml::Value::String(rule.name().to_string())]),
    }
}

/// The rules `--ablation` turns off one at a time (none without it; every
/// rule when it names none), or why the arguments cannot make one.
pub fn rules(args: &SuiteArgs) -> anyhow::Result<Vec<DeadlockRule>> {
    let Some(asked) = &args.ablation else {
        return Ok(Vec::new());
    };
    for planner in [Algorithm::Eabc, Algorithm::Orca] {
        if !args.planners.contains(&planner) {
            return Err(BadInput(
                "--ablation measures EABC against ORCA: keep both in --planners".into(),
            )
            .into());
        }
    }
    if let Some(s) = args
        .settings
        .iter()
        .find(|s| s.key.last().is_some_and(|k| k == "off"))
    {
        return Err(BadInput(format!(
            "--set {s}: --ablation turns the rules off itself, one run at a time"
        ))
        .into());
    }
    Ok(if asked.is_empty() {
        DeadlockRule::ALL.to_vec()
    } else {
        distinct::in_order(asked)
    })
}

/// What EABC's runs with one set of rules come to over every scenario.
struct Totals {
    /// The mean over scenarios of the median makespan against ORCA's.
    mean_median: Option<f64>,
    /// The largest scenario median, and its scenario.
    worst_median: Option<(f64, String)>,
    /// The largest single run's ratio.
    worst_run: Option<f64>,
    runs: usize,
    succeeded: f64,
    collisions: u64,
}

fn totals(eabc: &[&Summary]) -> Totals {
    let medians: Vec<(f64, &str)> = eabc
        .iter()
        .filter_map(|s| Some((s.makespan_vs_orca_median?, s.scenario.as_str())))
        .collect();
    Totals {
        mean_median: (!medians.is_empty())
            .then(|| medians.iter().map(|m| m.0).sum::<f64>() / medians.len() as f64),
        worst_median: medians
            .iter()
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map(|&(m, s)| (m, s.to_string())),
        worst_run: eabc
            .iter()
            .filter_map(|s| s.makespan_vs_orca_worst)
            .max_by(f64::total_cmp),
        runs: eabc.iter().map(|s| s.runs).sum(),
        succeeded: eabc.iter().map(|s| s.success_rate * s.runs as f64).sum(),
        collisions: eabc.iter().map(|s| s.collisions).sum(),
    }
}

/// The ablation's report: one line per set of rules (every rule on, then
/// each of `rules` off), then each scenario's median against ORCA under
/// each set, columns numbered as the first table's lines.
pub fn table(summaries: &[Summary], rules: &[DeadlockRule]) -> String {
    let variants: Vec<Option<DeadlockRule>> = std::iter::once(None)
        .chain(rules.iter().copied().map(Some))
        .collect();
    let of = |variant: Option<DeadlockRule>| -> Vec<&Summary> {
        summaries
            .iter()
            .filter(|s| s.planner == "eabc" && s.rule_off == variant.map(DeadlockRule::name))
            .collect()
    };
    let ratio = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.3}"));
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\nEABC against ORCA, makespan: the mean and the largest of the scenarios' median ratios, the worst run"
    );
    let _ = writeln!(
        out,
        "{:>3} {:<18} {:>12} {:>30} {:>9} {:>9} {:>10}",
        "#", "rules", "mean median", "largest median", "worst run", "success", "collisions"
    );
    for (k, &variant) in variants.iter().enumerate() {
        let t = totals(&of(variant));
        let name = variant.map_or_else(|| "all on".to_string(), |r| format!("no {}", r.name()));
        let largest = t
            .worst_median
            .map_or_else(|| "-".to_string(), |(m, s)| format!("{m:.3} ({s})"));
        let success = if t.runs == 0 {
            "-".to_string()
        } else {
            format!("{:.1}%", 100.0 * t.succeeded / t.runs as f64)
        };
        let _ = writeln!(
            out,
            "{k:>3} {name:<18} {:>12} {largest:>30} {:>9} {success:>9} {:>10}",
            ratio(t.mean_median),
            ratio(t.worst_run),
            t.collisions
        );
    }
    let eabc: Vec<&str> = summaries
        .iter()
        .filter(|s| s.planner == "eabc")
        .map(|s| s.scenario.as_str())
        .collect();
    let scenarios = distinct::in_order(&eabc);
    let _ = writeln!(
        out,
        "\nmedian against ORCA, per scenario, under each line above"
    );
    let _ = write!(out, "{:<18}", "scenario");
    for k in 0..variants.len() {
        let _ = write!(out, " {k:>6}");
    }
    out.push('\n');
    for scenario in scenarios {
        let _ = write!(out, "{scenario:<18}");
        for &variant in &variants {
            let median = of(variant)
                .iter()
                .find(|s| s.scenario == scenario)
                .and_then(|s| s.makespan_vs_orca_median);
            let _ = write!(out, " {:>6}", ratio(median));
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::suite::row::tests::report;
    use crate::suite::row::Row;
    use crate::suite::summary::summarise;

    fn row(planner: Algorithm, seed: u64, makespan: u64, off: Option<DeadlockRule>) -> Row {
        Row {
            rule_off: off.map(DeadlockRule::name),
            ..Row::new(
                "s",
                planner,
                Some(seed),
                &report((None, None), true, Some(makespan)),
            )
        }
    }

    /// Each line compares its own runs with ORCA's runs of the same seeds.
    #[test]
    fn each_rule_off_is_measured_against_the_same_orca_runs() {
        let off = Some(DeadlockRule::GiveWay);
        let rows = [
            row(Algorithm::Orca, 1, 20, None),
            row(Algorithm::Orca, 2, 40, None),
            row(Algorithm::Eabc, 1, 20, None),
            row(Algorithm::Eabc, 2, 40, None),
            row(Algorithm::Eabc, 1, 30, off),
            row(Algorithm::Eabc, 2, 40, off),
        ];
        let summaries = summarise(&rows);
        let text = table(&summaries, &[DeadlockRule::GiveWay]);
        let line = |start: &str| {
            text.lines()
                .find(|l| l.trim_start().starts_with(start))
                .unwrap_or_else(|| panic!("{start}: {text}"))
                .split_whitespace()
                .map(str::to_string)
                .collect::<Vec<_>>()
        };
        // All on: medians 30 / 30, worst 1.0.
        assert_eq!(line("0 all on")[3..5], ["1.000", "1.000"], "{text}");
        // Give way off: medians 35 / 30, worst 30 / 20.
        assert_eq!(line("1 no give_way")[3..5], ["1.167", "1.167"], "{text}");
        assert_eq!(line("1 no give_way")[6], "1.500", "{text}");
        assert_eq!(line("s ")[1..], ["1.000", "1.167"], "{text}");
    }

    #[test]
    fn a_rule_off_is_a_setting_the_scenario_accepts() {
        let scenario = shared::scenario::Scenario::load("paper-4").unwrap();
        for rule in DeadlockRule::ALL {
            let s = crate::suite::setting::apply(&scenario, &[setting(rule)], "t").unwrap();
            assert_eq!(s.planner.deadlock.off, [rule]);
            assert_eq!(s.planner.deadlock.settings().off, rule.bit());
        }
    }
}
