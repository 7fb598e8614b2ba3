//! The suite's scenarios and planners: the benchmark scenario files,
//! compiled in so the suite runs from anywhere, and a copy of each with
//! the planner a run compares.

use crate::suite::setting::{self, Setting};
use shared::scenario::{Algorithm, Scenario};

/// The benchmark scenarios, compiled in so the suite runs from anywhere.
/// `scenarios::all()` writes exactly these files (a unit test checks).
pub const SCENARIOS: &[(&str, &str)] = &[
    (
        "circle-8",
        include_str!("../../../../scenarios/bench/circle-8.toml"),
    ),
    (
        "circle-16",
        include_str!("../../../../scenarios/bench/circle-16.toml"),
    ),
    (
        "circle-32",
        include_str!("../../../../scenarios/bench/circle-32.toml"),
    ),
    (
        "circle-64",
        include_str!("../../../../scenarios/bench/circle-64.toml"),
    ),
    (
        "circle-128",
        include_str!("../../../../scenarios/bench/circle-128.toml"),
    ),
    (
        "crossing-16",
        include_str!("../../../../scenarios/bench/crossing-16.toml"),
    ),
    (
        "crossing-32",
        include_str!("../../../../scenarios/bench/crossing-32.toml"),
    ),
    (
        "doorway",
        include_str!("../../../../scenarios/bench/doorway.toml"),
    ),
    (
        "moving-crossing",
        include_str!("../../../../scenarios/bench/moving-crossing.toml"),
    ),
    (
        "formation-6",
        include_str!("../../../../scenarios/bench/formation-6.toml"),
    ),
    (
        "dense-16",
        include_str!("../../../../scenarios/bench/dense-16.toml"),
    ),
    (
        "dense-32",
        include_str!("../../../../scenarios/bench/dense-32.toml"),
    ),
    (
        "lanes-20",
        include_str!("../../../../scenarios/bench/lanes-20.toml"),
    ),
    (
        "circle-8-point",
        include_str!("../../../../scenarios/bench/circle-8-point.toml"),
    ),
    (
        "formation-6-point",
        include_str!("../../../../scenarios/bench/formation-6-point.toml"),
    ),
    (
        "dense-16-point",
        include_str!("../../../../scenarios/bench/dense-16-point.toml"),
    ),
    (
        "lanes-20-point",
        include_str!("../../../../scenarios/bench/lanes-20-point.toml"),
    ),
];

/// Every planner the suite can run, by its scenario name.
pub const PLANNERS: [Algorithm; 2] = [Algorithm::Eabc, Algorithm::Orca];

/// The name `[planner] algorithm` uses for `a`.
pub fn planner_name(a: Algorithm) -> &'static str {
    match a {
        Algorithm::Eabc => "eabc",
        Algorithm::Orca => "orca",
    }
}

/// The scenario `name` (its file's `text`) as one run of the suite has
/// it: with `planner`, and with every `--set` setting applied, as TOML.
pub fn for_run(
    name: &str,
    text: &str,
    planner: Algorithm,
    settings: &[Setting],
) -> anyhow::Result<String> {
    let origin = format!("scenarios/bench/{name}.toml");
    let mut scenario = Scenario::parse(text, &origin)?;
    scenario.planner.algorithm = planner;
    Ok(setting::apply(&scenario, settings, &origin)?.to_toml())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_copy_carries_the_planner() {
        let (name, text) = SCENARIOS[0];
        let toml = for_run(name, text, Algorithm::Orca, &[]).unwrap();
        let s = Scenario::parse(&toml, "copy").unwrap();
        assert_eq!(s.planner.algorithm, Algorithm::Orca);
        let mut original = Scenario::parse(text, name).unwrap();
        original.planner.algorithm = Algorithm::Orca;
        assert_eq!(s, original, "nothing else changes");
    }
}
