//! End-to-end: the `eabc` binary as the README runs it.

use std::process::Command;

const EABC: &str = env!("CARGO_BIN_EXE_eabc");

/// `eabc run --function f8 --seed 3`: one run, its best value and count.
#[test]
fn a_single_run_prints_its_result() {
    let out = Command::new(EABC)
        .args([
            "run",
            "--function",
            "f8",
            "--seed",
            "3",
            "--generations",
            "200",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("f8"), "{stdout}");
    let again = Command::new(EABC)
        .args([
            "run",
            "--function",
            "f8",
            "--seed",
            "3",
            "--generations",
            "200",
        ])
        .output()
        .unwrap();
    // Everything but the wall time repeats.
    let result = |o: &[u8]| {
        let text = String::from_utf8_lossy(o).into_owned();
        text.rsplit_once(',')
            .map(|(r, _)| r.to_string())
            .unwrap_or(text)
    };
    assert!(stdout.contains("evaluations"), "{stdout}");
    assert_eq!(
        result(&out.stdout),
        result(&again.stdout),
        "seeded runs repeat"
    );
}

/// `eabc table2 --json`: a row per function and algorithm, the table on
/// stdout, the same rows in the JSON file.
#[test]
fn table2_writes_its_rows() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("t2.json");
    let out = Command::new(EABC)
        .args(["table2", "--runs", "2", "--generations", "50", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.starts_with("Table 2: 2 runs, 50 generations"),
        "{stdout}"
    );
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(rows.len(), 12 * 2, "12 functions, EABC and ABC");
    for f in 1..=12 {
        assert!(
            stdout.contains(&format!("f{f} ")),
            "f{f} missing:\n{stdout}"
        );
    }
    let bad = Command::new(EABC)
        .args(["table2", "--runs", "0"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}
