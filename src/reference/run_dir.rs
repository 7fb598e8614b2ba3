//! run-dir.md: the files of a run directory, the columns of each CSV
//! file, and the keys of each JSON file, from the run-directory contract
//! (`shared::run_dir`).

use crate::reference::markdown::{code, generated, table};
use crate::reference::schema::{keys, tables, Layout};
use shared::run_dir::{
    self, Column, HostLatencyRow, LatencyRow, MemorySample, Pids, Report, RobotLatencyRow, Row,
    TrajectoryRow,
};

pub fn markdown() -> String {
    let mut out = String::from("# The run directory\n\n");
    out += &generated("the run-directory contract (`shared/src/run_dir/`)");
    out += "\n`fleet run` leaves these files in its run directory (`--out`, by default \
            `runs/<scenario>-<date>-<time>/`). Files a person or a script reads are \
            whole after any crash: a CSV file ends on a row boundary after every tick, \
            and a JSON file is written to a temporary file and renamed over the old \
            one.\n\n";
    let rows: Vec<Vec<String>> = run_dir::FILES
        .iter()
        .map(|f| {
            vec![
                code(f.name),
                f.writer.to_string(),
                f.holds.replace("[`", "`").replace("`]", "`"),
            ]
        })
        .collect();
    out += &table(&["file", "written by", "holds"], &rows);
    out += "\n## CSV files\n\nEach starts with a header line naming its columns; a \
            cell with no value is empty.\n";
    out += &csv::<TrajectoryRow>(run_dir::TRAJECTORY);
    out += &csv::<LatencyRow>(run_dir::LATENCY);
    out += &csv::<RobotLatencyRow>(run_dir::LATENCY_BY_ROBOT);
    out += &csv::<HostLatencyRow>(run_dir::LATENCY_BY_HOST);
    out += "\n## JSON files\n\nA key whose value is not known is null.\n";
    let layout = Layout {
        level: "####",
        heading: json_heading,
        defaults: false,
    };
    for (name, schema) in [
        (run_dir::REPORT, schemars::schema_for!(Report)),
        (run_dir::PIDS, schemars::schema_for!(Pids)),
        (run_dir::MEMORY, schemars::schema_for!(MemorySample)),
    ] {
        out += &format!("\n### {}\n", code(name));
        out += &tables(&keys(&schema), &layout);
    }
    out
}

fn csv<R: Row>(name: &str) -> String {
    let rows: Vec<Vec<String>> = R::COLUMNS
        .iter()
        .map(|Column { name, meaning }| vec![code(name), meaning.to_string()])
        .collect();
    format!(
        "\n### {}\n\n{}",
        code(name),
        table(&["column", "holds"], &rows)
    )
}

/// The heading of an object's keys: the top level, or where it is.
fn json_heading(path: &str) -> String {
    if path.is_empty() {
        "Top level".into()
    } else {
        format!("In {}", code(&path.replace("[]", "[i]")))
    }
}
