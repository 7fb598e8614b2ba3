//! One run's row of the suite: what its report says, as `--json`,
//! `--csv` and the printed table give it.

use crate::suite::catalogue::planner_name;
use serde::Serialize;
use shared::run_dir::{Outcome, Report};
use shared::scenario::Algorithm;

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
    /// The deadlock-breaking rule turned off for this run (`--ablation`);
    /// null: every rule on.
    pub rule_off: Option<&'static str>,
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
            rule_off: None,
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

/// A column of `--csv`: its name in the header, and how a row writes it.
type CsvColumn = (&'static str, fn(&Row) -> String);

/// The columns of `--csv`, each name beside how a row writes it, so that
/// the header and the rows cannot drift apart. An absent value is empty.
const CSV_COLUMNS: &[CsvColumn] = &[
    ("scenario", |r| r.scenario.clone()),
    ("planner", |r| r.planner.to_string()),
    ("seed", |r| or_empty(r.seed)),
    ("rule_off", |r| or_empty(r.rule_off)),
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
pub fn csv(rows: &[Row]) -> String {
    let names: Vec<&str> = CSV_COLUMNS.iter().map(|(name, _)| *name).collect();
    let mut out = names.join(",") + "\n";
    for r in rows {
        let fields: Vec<String> = CSV_COLUMNS.iter().map(|(_, value)| value(r)).collect();
        out += &fields.join(",");
        out.push('\n');
    }
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn report(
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
}
