//! scenario.md: every key a scenario file may hold, with its type, its
//! default and what it means (units and allowed values included), read
//! from the schema's types and their doc comments (schemars).

use crate::reference::markdown::generated;
use crate::reference::schema::{keys, tables, Layout};
use shared::scenario::Scenario;

pub fn markdown() -> String {
    let mut out = String::from("# Scenario files\n\n");
    out += &generated("the scenario schema (`shared/src/scenario.rs`)");
    out += "\nA scenario is a TOML file (`fleet validate FILE` checks one). Keys left \
            out take their default; a key the schema does not have is an error naming \
            its line. `[[robots]]` and `[[obstacles]]` are arrays of tables, one table \
            per robot or obstacle. Every coordinate, length and speed must lie within \
            1e6 (m, m/s).\n";
    let mut keys = keys(&schemars::schema_for!(Scenario));
    // Tables in the order a file usually has them.
    let order = [
        "",
        "world",
        "planner",
        "planner.deadlock",
        "robots[]",
        "obstacles[]",
    ];
    keys.sort_by_key(|k| {
        let table = k.path.rsplit_once('.').map_or("", |(t, _)| t);
        order
            .iter()
            .position(|o| *o == table)
            .unwrap_or(order.len())
    });
    let layout = Layout {
        level: "##",
        heading,
        defaults: true,
    };
    out += &tables(&keys, &layout);
    out
}

/// The heading of a table's keys: `[world]`, `[[robots]]`, the top level.
fn heading(table: &str) -> String {
    if table.is_empty() {
        "Top level".into()
    } else if let Some(array) = table.strip_suffix("[]") {
        format!("`[[{array}]]`")
    } else {
        format!("`[{table}]`")
    }
}
