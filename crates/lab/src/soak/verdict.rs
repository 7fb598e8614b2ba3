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

#[cfg(test)]
mod tests {
    use super::*;
    use shared::run_dir::{Outcome, Report};

    /// `n` samples a second apart, each made by `at(k)` from a flat one: a
    /// fleet of a few hundred MiB and files, as a short soak sees it.
    fn samples(n: usize, at: impl Fn(usize, &mut Sample)) -> Vec<Sample> {
        (0..n)
            .map(|k| {
                let mut s = Sample {
                    t_s: k as f64,
                    tick: 10 * k as u64,
                    world_rss_kib: 12_000,
                    monitor_rss_kib: 9_000,
                    launcher_rss_kib: 8_000,
                    planner_rss_max_kib: 6_000,
                    total_pss_kib: 60_000,
                    world_files: 80,
                    monitor_files: 30,
                    launcher_files: 12,
                    planner_files_max: 25,
                    dev_shm_files: 300,
                    iceoryx2_files: 0,
                    ..Sample::default()
                };
                at(k, &mut s);
                s
            })
            .collect()
    }

    /// A small noise in -1..=1, the same for the same `k`.
    fn noise(k: usize) -> i64 {
        [0, 1, -1, 1, 0, -1, 0, 1][k % 8]
    }

    fn grown(samples: &[Sample]) -> Vec<&'static str> {
        WATCHED
            .iter()
            .map(|&(name, floor)| trend(name, floor, samples))
            .filter(|t| t.grew)
            .map(|t| t.name)
            .collect()
    }

    /// A run that passed, for `judge`.
    fn good_run() -> Report {
        let mut r = Report::nothing_seen("flows-4", "soak-t", Outcome::Finished);
        r.robots = 4;
        r.ticks = 200;
        r.all_arrived = true;
        r
    }

    fn args() -> SoakArgs {
        SoakArgs {
            scenario: None,
            robots: 4,
            minutes: 0.5,
            rate: 10.0,
            chaos: 0.0,
            restart_after: 2,
            every_s: 1.0,
            out: None,
            fleet: None,
            planner_fault: Vec::new(),
        }
    }

    /// A planner that keeps 256 KiB a tick, 2.5 MiB a sample.
    #[test]
    fn growing_memory_is_grown() {
        let s = samples(20, |k, s| s.planner_rss_max_kib += 2_560 * k as u64);
        assert_eq!(grown(&s), ["planner_rss_max_kib"]);
        let s = samples(20, |k, s| s.world_rss_kib += 400 * k as u64);
        assert_eq!(grown(&s), ["world_rss_kib"]);
    }

    /// One descriptor a sample is more than the two allowed over half a run.
    #[test]
    fn growing_descriptors_are_grown() {
        let s = samples(20, |k, s| s.planner_files_max += k as u64);
        assert_eq!(grown(&s), ["planner_files_max"]);
        let s = samples(20, |k, s| s.monitor_files += k as u64 / 2);
        assert_eq!(grown(&s), ["monitor_files"]);
    }

    /// Files in /dev/shm beyond 5% of what was there early.
    #[test]
    fn growing_files_are_grown() {
        let s = samples(20, |k, s| s.dev_shm_files += 3 * k as u64);
        assert_eq!(grown(&s), ["dev_shm_files"]);
        let s = samples(20, |k, s| s.iceoryx2_files += k as u64);
        assert_eq!(grown(&s), ["iceoryx2_files"]);
    }

    /// Noise within the allowance is flat, and so is growth in the first
    /// quarter (warm-up: pages touched once, buffers filled), however big.
    #[test]
    fn flat_with_noise_and_warm_up_is_not_grown() {
        let s = samples(20, |k, s| {
            let n = noise(k);
            s.world_rss_kib = (12_000 + 300 * n) as u64;
            s.planner_rss_max_kib = (6_000 + 500 * n) as u64;
            s.total_pss_kib = (60_000 + 2_000 * n) as u64;
            s.world_files = (80 + n) as u64;
            s.planner_files_max = (25 + n) as u64;
            s.dev_shm_files = (300 + 4 * n) as u64;
            if k < 5 {
                // Warm-up: less of everything at first.
                s.world_rss_kib -= 4_000;
                s.world_files -= 20;
            }
        });
        assert_eq!(grown(&s), Vec::<&str>::new());
        let report = judge(
            &args(),
            &crate::soak::flows::scenario(4),
            &s,
            &good_run(),
            Some(0),
        );
        assert!(report.passed, "{report:#?}");
        assert!(report.trends.iter().all(|t| !t.grew));
    }

    /// Growth fails a soak whose run itself passed; so does a run that
    /// failed with nothing grown.
    #[test]
    fn growth_fails_the_soak() {
        let scenario = crate::soak::flows::scenario(4);
        let leaking = samples(20, |k, s| {
            s.planner_rss_max_kib += 2_560 * k as u64;
            s.planner_files_max += k as u64;
            s.dev_shm_files += 3 * k as u64;
        });
        let report = judge(&args(), &scenario, &leaking, &good_run(), Some(0));
        assert!(!report.passed, "{report:#?}");
        let grew: Vec<&str> = report
            .trends
            .iter()
            .filter(|t| t.grew)
            .map(|t| t.name)
            .collect();
        assert_eq!(
            grew,
            ["planner_rss_max_kib", "planner_files_max", "dev_shm_files"]
        );
        let flat = samples(20, |_, _| {});
        assert!(judge(&args(), &scenario, &flat, &good_run(), Some(0)).passed);
        assert!(!judge(&args(), &scenario, &flat, &good_run(), Some(1)).passed);
    }
}
