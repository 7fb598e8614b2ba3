//! Statistics over the seeds of `fleet suite --seeds`: per scenario and
//! planner, the mean and 95% confidence interval of makespan and flowtime,
//! and against ORCA, the median ratio and the worst seed.

use super::Row;
use serde::Serialize;

/// A mean with its 95% confidence half-width (Student's t over the runs
/// that have a value), and the median.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanCi {
    pub n: usize,
    pub mean: f64,
    /// Half-width of the 95% interval; 0 for a single value.
    pub ci95: f64,
    pub median: f64,
}

/// Two-sided 95% quantiles of Student's t, by degrees of freedom 1..=30;
/// beyond, the normal 1.96 is within 2%.
const T95: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

impl MeanCi {
    /// `None` without values.
    pub fn of(values: &[f64]) -> Option<Self> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let ci95 = if n < 2 {
            0.0
        } else {
            let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            let t = T95.get(n - 2).copied().unwrap_or(1.96);
            t * (var / n as f64).sqrt()
        };
        Some(Self {
            n,
            mean,
            ci95,
            median: median(values),
        })
    }
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let k = v.len() / 2;
    if v.len() % 2 == 1 {
        v[k]
    } else {
        (v[k - 1] + v[k]) / 2.0
    }
}

/// One (scenario, planner) over its seeds; `--summary-json` writes these.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub planner: &'static str,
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

/// Summaries of `rows`, per scenario and planner, in first-seen order.
pub fn summarise(rows: &[Row]) -> Vec<Summary> {
    let mut keys: Vec<(String, &'static str)> = Vec::new();
    for r in rows {
        let key = (r.scenario.clone(), r.planner);
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    keys.into_iter()
        .map(|(scenario, planner)| {
            let runs: Vec<&Row> = rows
                .iter()
                .filter(|r| r.scenario == scenario && r.planner == planner)
                .collect();
            let ok: Vec<&&Row> = runs.iter().filter(|r| r.success).collect();
            let values = |f: fn(&Row) -> Option<u64>| -> Vec<f64> {
                ok.iter().filter_map(|r| f(r)).map(|v| v as f64).collect()
            };
            let (median_ratio, worst_ratio) = versus_orca(rows, &scenario, planner);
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
            }
        })
        .collect()
}

/// `planner`'s makespan over ORCA's, seed by seed where both succeeded:
/// the median of the planner's makespans over ORCA's median, and the
/// largest per-seed ratio.
fn versus_orca(rows: &[Row], scenario: &str, planner: &str) -> (Option<f64>, Option<f64>) {
    if planner == "orca" {
        return (None, None);
    }
    let makespan = |p: &str, seed: Option<u64>| {
        rows.iter()
            .find(|r| r.scenario == scenario && r.planner == p && r.seed == seed && r.success)
            .and_then(|r| r.makespan_ticks)
    };
    let pairs: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.scenario == scenario && r.planner == planner)
        .filter_map(|r| {
            Some((
                makespan(planner, r.seed)? as f64,
                makespan("orca", r.seed)? as f64,
            ))
        })
        .collect();
    if pairs.is_empty() {
        return (None, None);
    }
    let ours: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    let theirs: Vec<f64> = pairs.iter().map(|p| p.1).collect();
    let worst = pairs.iter().map(|(a, b)| a / b).fold(f64::MIN, f64::max);
    (Some(median(&ours) / median(&theirs)), Some(worst))
}

/// `mean ± ci (median)`, or `-`.
pub fn show(m: Option<MeanCi>) -> String {
    m.map_or("-".into(), |m| {
        format!("{:.1} ± {:.1} ({})", m.mean, m.ci95, m.median)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn means_intervals_and_medians() {
        let m = MeanCi::of(&[10.0, 12.0, 14.0]).unwrap();
        assert_eq!((m.n, m.mean, m.median), (3, 12.0, 12.0));
        // s = 2, t(2) = 4.303: 4.303 * 2 / sqrt(3)
        assert!((m.ci95 - 4.303 * 2.0 / 3f64.sqrt()).abs() < 1e-9);
        assert_eq!(MeanCi::of(&[5.0]).unwrap().ci95, 0.0);
        assert_eq!(MeanCi::of(&[]), None);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
    }
}
