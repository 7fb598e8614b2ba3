//! The summary of `fleet suite --seeds`: per scenario and
//! planner, the mean and 95% confidence interval of makespan and flowtime,
//! and against ORCA, the median ratio and the worst seed.

use crate::suite::row::Row;
use serde::Serialize;
use stats::MeanCi;

/// One (scenario, planner) over its seeds; `--summary-json` writes these.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub planner: &'static str,
    /// The deadlock-breaking rule turned off in these runs (`--ablation`).
    pub rule_off: Option<&'static str>,
    pub runs: usize,
    /// Runs in which every robot arrived, over all runs.
    pub success_rate: f64,
    pub collisions: u64,
    /// The smallest over all runs.
    pub min_clearance: Option<f64>,
    /// Over the successful runs.
    pub makespan_ticks: Option<MeanCi>,
    /// Sum of the robots' arrival ticks, over the successful runs.
    pub flowtime_ticks: Option<MeanCi>,
    pub stalls: u64,
    pub compute_us_p50_mean: f64,
    /// This planner's median makespan over ORCA's on the same seeds, and
    /// its worst seed's ratio (null for ORCA, or without both).
    pub makespan_vs_orca_median: Option<f64>,
    pub makespan_vs_orca_worst: Option<f64>,
}

/// Summaries of `rows`, per scenario, planner and rule turned off, in
/// first-seen order.
pub fn summarise(rows: &[Row]) -> Vec<Summary> {
    let mut keys: Vec<(String, &'static str, Option<&'static str>)> = Vec::new();
    for r in rows {
        let key = (r.scenario.clone(), r.planner, r.rule_off);
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    keys.into_iter()
        .map(|(scenario, planner, rule_off)| {
            let runs: Vec<&Row> = rows
                .iter()
                .filter(|r| {
                    r.scenario == scenario && r.planner == planner && r.rule_off == rule_off
                })
                .collect();
            let ok: Vec<&&Row> = runs.iter().filter(|r| r.success).collect();
            let values = |f: fn(&Row) -> Option<u64>| -> Vec<f64> {
                ok.iter().filter_map(|r| f(r)).map(|v| v as f64).collect()
            };
            let (median_ratio, worst_ratio) = versus_orca(&runs, rows, planner);
            Summary {
                runs: runs.len(),
                success_rate: ok.len() as f64 / runs.len() as f64,
                collisions: runs.iter().map(|r| r.collisions).sum(),
                min_clearance: runs
                    .iter()
                    .filter_map(|r| r.min_clearance)
                    .min_by(f64::total_cmp),
                makespan_ticks: MeanCi::of(&values(|r| r.makespan_ticks)),
                flowtime_ticks: MeanCi::of(&values(|r| r.flowtime_ticks)),
                stalls: runs.iter().map(|r| r.stalls).sum(),
                compute_us_p50_mean: runs.iter().map(|r| r.compute_us_p50).sum::<f64>()
                    / runs.len() as f64,
                makespan_vs_orca_median: median_ratio,
                makespan_vs_orca_worst: worst_ratio,
                scenario,
                planner,
                rule_off,
            }
        })
        .collect()
}

/// The makespans of `runs` (one scenario, planner and rule off) over
/// ORCA's in `rows` (its runs of the scenario with every rule on), seed by
/// seed where both succeeded: the median of the runs' makespans over
/// ORCA's median, and the largest per-seed ratio.
fn versus_orca(runs: &[&Row], rows: &[Row], planner: &str) -> (Option<f64>, Option<f64>) {
    if planner == "orca" {
        return (None, None);
    }
    let orca = |of: &Row| {
        rows.iter()
            .find(|r| {
                r.scenario == of.scenario
                    && r.planner == "orca"
                    && r.rule_off.is_none()
                    && r.seed == of.seed
                    && r.success
            })
            .and_then(|r| r.makespan_ticks)
    };
    let pairs: Vec<(f64, f64)> = runs
        .iter()
        .filter(|r| r.success)
        .filter_map(|r| Some((r.makespan_ticks? as f64, orca(r)? as f64)))
        .collect();
    if pairs.is_empty() {
        return (None, None);
    }
    let ours: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    let theirs: Vec<f64> = pairs.iter().map(|p| p.1).collect();
    let worst = pairs.iter().map(|(a, b)| a / b).fold(f64::MIN, f64::max);
    match (stats::median(&ours), stats::median(&theirs)) {
        (Some(ours), Some(theirs)) => (Some(ours / theirs), Some(worst)),
        _ => (None, None),
    }
}

/// `mean ± ci (median)`, or `-`.
pub fn show(m: Option<MeanCi>) -> String {
    m.map_or("-".into(), |m| {
        format!("{:.1} ± {:.1} ({})", m.mean, m.ci95, m.median)
    })
}
