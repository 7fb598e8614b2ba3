//! End-to-end: the `eabc` binary as the README runs it.

use std::process::{Command, Output};

/// `eabc <args>` to the end.
fn eabc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_eabc"))
        .args(args)
        .output()
        .expect("start eabc")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// `eabc run --function f8 --seed 3`: one run, its best value and
/// evaluation count; a seeded run repeats.
#[test]
fn a_single_run_prints_its_result() {
    let args = [
        "run",
        "--function",
        "f8",
        "--seed",
        "3",
        "--generations",
        "200",
    ];
    let out = eabc(&args);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        stdout.contains("f8") && stdout.contains("evaluations"),
        "{stdout}"
    );
    // Everything but the wall time at the end repeats.
    let result = |o: &Output| {
        let t = text(&o.stdout);
        t.rsplit_once(',').map_or(t.clone(), |(r, _)| r.to_string())
    };
    assert_eq!(result(&out), result(&eabc(&args)), "seeded runs repeat");
}

/// `eabc table2 --json`: the table on stdout, a row per function and
/// algorithm in the JSON file; a bad count is refused with exit 2.
#[test]
fn table2_writes_its_rows() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("t2.json");
    let json_s = json.to_str().unwrap();
    let out = eabc(&[
        "table2",
        "--runs",
        "2",
        "--generations",
        "50",
        "--json",
        json_s,
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        stdout.starts_with("Table 2: 2 runs, 50 generations"),
        "{stdout}"
    );
    for f in 1..=12 {
        assert!(
            stdout.contains(&format!("f{f} ")),
            "f{f} missing:\n{stdout}"
        );
    }
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(rows.len(), 12 * 2, "12 functions, EABC and ABC");
    assert_eq!(eabc(&["table2", "--runs", "0"]).status.code(), Some(2));
}

/// `eabc table2 --ablation`, as the README quotes it (here with fewer runs
/// and generations): a row per function with a mean per variant and the
/// paper's, then each variant's mean population size; fixed populations
/// keep their size exactly, and the JSON has a cell per function and
/// variant.
#[test]
fn the_ablation_sets_the_population_levers_side_by_side() {
    let dir = std::env::temp_dir().join(format!("eabc-ablation-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("ablation.json");
    let out = eabc(&[
        "table2",
        "--ablation",
        "--runs",
        "2",
        "--generations",
        "50",
        "--json",
        json.to_str().unwrap(),
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let header = stdout.lines().nth(1).unwrap();
    for variant in [
        "literal", "abc", "ps10", "ps14", "ps20", "no-sim", "min14", "paper",
    ] {
        assert!(header.contains(variant), "{header}");
    }
    assert_eq!(
        stdout.lines().filter(|l| l.starts_with('f')).count(),
        13,
        "{stdout}"
    );
    let ps: Vec<f64> = stdout
        .lines()
        .find(|l| l.starts_with("PS"))
        .unwrap()
        .split_whitespace()
        .skip(1)
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(ps.len(), 7);
    assert_eq!(
        (ps[1], ps[2], ps[3], ps[4]),
        (20.0, 10.0, 14.0, 20.0),
        "{stdout}"
    );
    assert!(ps[6] >= 14.0, "PS_min 14 holds: {stdout}");
    let cells: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(cells.len(), 12 * 7);
    std::fs::remove_dir_all(&dir).unwrap();
}
