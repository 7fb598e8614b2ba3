//! Whether a soak passed: every watched quantity early in the run against
//! late, and the run's own verdict.

use crate::soak::args::SoakArgs;
use crate::soak::sample::Sample;
use serde::Serialize;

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

/// Early against late for every watched quantity, and the run's verdict.
pub fn judge(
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
        stats::median(&values[early]).unwrap_or(0.0),
        stats::median(&values[late]).unwrap_or(0.0),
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
