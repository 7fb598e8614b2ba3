//! End-to-end: `fleet suite` runs real fleets through `fleet run` and
//! tabulates their reports; bad names are refused before anything starts.

use crate::common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// The suite's own temp dir, which it must remove at the end.
fn work_dir(pid: u32) -> PathBuf {
    std::env::temp_dir().join(format!("fleet-suite-{pid}"))
}

/// One scenario with both planners gives two complete, plausible JSON rows,
/// and leaves no process, shared-memory file or temp dir behind.
#[test]
fn circle_8_with_both_planners_gives_two_rows() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("s.json");
    let json_s = json.display().to_string();
    let mut suite = start(
        &[
            "suite",
            "--only",
            "circle-8",
            "--planners",
            "eabc,orca",
            "--json",
            &json_s,
        ],
        dir.path(),
    );
    let pid = suite.id();
    let status = suite.wait(Duration::from_secs(300));
    let stdout = std::fs::read_to_string(dir.path().join("fleet.stdout")).unwrap();
    let stderr = std::fs::read_to_string(dir.path().join("fleet.stderr")).unwrap();
    assert_eq!(status.code(), Some(0), "{stdout}\n{stderr}");
    let rows: Vec<Value> = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(rows.len(), 2, "{rows:#?}");
    let planners: Vec<&str> = rows
        .iter()
        .map(|r| r["planner"].as_str().unwrap())
        .collect();
    assert_eq!(planners, ["eabc", "orca"]);
    for r in &rows {
        for key in lab::suite::JSON_KEYS {
            assert!(r.get(key).is_some(), "no {key} in {r}");
        }
        assert_eq!(r["scenario"], "circle-8");
        assert_eq!(r["robots"], 8);
        let success = r["success"].as_bool().unwrap();
        let collisions = r["collisions"].as_u64().unwrap();
        assert_eq!(
            collisions,
            r["robot_collisions"].as_u64().unwrap() + r["obstacle_collisions"].as_u64().unwrap(),
            "{r}"
        );
        if r["planner"] == "eabc" {
            // The suite's promise: with the safety layer, no collision.
            assert_eq!(collisions, 0, "{r}");
        } else {
            // ORCA's plans are not kept inside the cells: this swap's
            // lockstep run is the same each time, with 10 contacts
            // (docs/benchmarks.md).
            assert!(collisions > 0, "{r}");
        }
        // Surface to surface: below the circle's spacing, above a deep overlap.
        let clearance = r["min_clearance"].as_f64().unwrap();
        assert!((-0.2..1.0).contains(&clearance), "{r}");
        match r["makespan_ticks"].as_u64() {
            Some(t) => assert!(success && t > 0 && t <= 158, "{r}"),
            None => assert!(!success, "{r}"),
        }
        // Robots stop within the goal tolerance, so a ratio a little under 1
        // is possible; one stuck short of its goal gives less.
        let ratio = r["path_ratio"].as_f64().unwrap();
        assert!(ratio > 0.0 && ratio < 20.0, "{r}");
        let compute = r["compute_us_p50"].as_f64().unwrap();
        assert!(compute > 0.0 && compute < 100_000.0, "{r}");
    }
    assert!(stdout.contains("circle-8"), "the table: {stdout}");
    for k in 0..2 {
        assert_nothing_left(&format!("suite-{pid}-{k}"), &[]);
    }
    assert!(!work_dir(pid).exists(), "temp dir left behind");
}

/// `--seed N` reaches the run: the kept run directory's scenario (what
/// the world read) carries seed N instead of the file's, and `--keep`
/// keeps the directory.
#[test]
fn a_seed_replaces_the_files_seed() {
    let dir = tempfile::tempdir().unwrap();
    let keep = dir.path().join("kept");
    let keep_s = keep.display().to_string();
    let mut suite = start(
        &[
            "suite",
            "--only",
            "circle-8",
            "--planners",
            "eabc",
            "--seed",
            "7",
            "--keep",
            &keep_s,
            "--quiet",
        ],
        dir.path(),
    );
    let pid = suite.id();
    let status = suite.wait(Duration::from_secs(300));
    let stderr = std::fs::read_to_string(dir.path().join("fleet.stderr")).unwrap();
    assert_eq!(status.code(), Some(0), "{stderr}");
    let file = std::fs::read_to_string(format!(
        "{}/scenarios/bench/circle-8.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    assert!(file.contains("\nseed = 1\n"), "the file's own seed changed");
    let ran = std::fs::read_to_string(keep.join("circle-8-eabc/run/scenario.toml")).unwrap();
    assert!(ran.contains("\nseed = 7\n"), "{ran}");
    assert_nothing_left(&format!("suite-{pid}-0"), &[]);
}

/// `--seeds 1-2 --jobs 2`: every (seed, scenario, planner) runs, two fleets
/// at a time under names of their own, each with its seed; the summary
/// has one entry per (scenario, planner) over both seeds, the CSV a line
/// per run, and the same seed gives the same makespan whatever ran beside.
#[test]
fn seeds_run_in_parallel_and_are_summarised() {
    let dir = tempfile::tempdir().unwrap();
    let (json, summary, csv, plot) = (
        dir.path().join("runs.json"),
        dir.path().join("summary.json"),
        dir.path().join("runs.csv"),
        dir.path().join("makespan.svg"),
    );
    let mut suite = start(
        &[
            "suite",
            "--only",
            "circle-8",
            "--seeds",
            "1-2",
            "--jobs",
            "2",
            "--json",
            json.to_str().unwrap(),
            "--summary-json",
            summary.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
            "--plot",
            plot.to_str().unwrap(),
        ],
        dir.path(),
    );
    let pid = suite.id();
    let status = suite.wait(Duration::from_secs(300));
    let stderr = std::fs::read_to_string(dir.path().join("fleet.stderr")).unwrap();
    assert_eq!(status.code(), Some(0), "{stderr}");
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let runs: Vec<(u64, &str)> = rows
        .iter()
        .map(|r| (r["seed"].as_u64().unwrap(), r["planner"].as_str().unwrap()))
        .collect();
    assert_eq!(runs, [(1, "eabc"), (1, "orca"), (2, "eabc"), (2, "orca")]);
    let summary: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(summary.len(), 2);
    let eabc = &summary[0];
    assert_eq!(
        (eabc["planner"].as_str(), eabc["runs"].as_u64()),
        (Some("eabc"), Some(2))
    );
    assert_eq!(eabc["collisions"], 0);
    assert_eq!(eabc["success_rate"], 1.0);
    assert_eq!(eabc["makespan_ticks"]["n"], 2);
    assert!(eabc["makespan_vs_orca_worst"].as_f64().is_some(), "{eabc}");
    assert!(summary[1]["makespan_vs_orca_median"].is_null());
    let lines: Vec<String> = std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(lines.len(), 5, "{lines:?}");
    assert!(lines[0].starts_with("scenario,planner,seed,"));
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(
        svg.contains("circle-8") && svg.contains("orca"),
        "the plot names them"
    );
    assert_eq!(
        svg.matches("<circle").count(),
        4 + 2,
        "a point per run, a legend dot per planner"
    );
    for k in 0..4 {
        assert_nothing_left(&format!("suite-{pid}-{k}"), &[]);
    }
    // The file's own seed is 1: the same run as `--seeds 1` gave.
    let alone = dir.path().join("alone.json");
    let mut again = start(
        &[
            "suite",
            "--only",
            "circle-8",
            "--planners",
            "eabc",
            "--seed",
            "1",
            "--json",
            alone.to_str().unwrap(),
            "--quiet",
        ],
        dir.path(),
    );
    assert_eq!(again.wait(Duration::from_secs(300)).code(), Some(0));
    let alone: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&alone).unwrap()).unwrap();
    assert_eq!(alone[0]["makespan_ticks"], rows[0]["makespan_ticks"]);
    assert_eq!(alone[0]["flowtime_ticks"], rows[0]["flowtime_ticks"]);
}

/// `--family corridor --seeds 3,4`: one scene per seed in each kinematics,
/// drawn from the seed (the same rows twice: lockstep runs of the same
/// seed), and each row's scene is the one the family draws for its seed.
#[test]
fn a_family_draws_one_scene_per_seed_in_both_kinematics() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str| {
        let json = dir.path().join(name);
        let json_s = json.display().to_string();
        let args = [
            "suite", "--family", "corridor", "--seeds", "3,4", "--json", &json_s,
        ];
        let out = Command::new(FLEET).args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{stderr}");
        let rows: Vec<Value> =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        rows
    };
    let rows = run("a.json");
    let keys: Vec<(String, String, u64)> = rows
        .iter()
        .map(|r| {
            (
                r["scenario"].as_str().unwrap().to_string(),
                r["planner"].as_str().unwrap().to_string(),
                r["seed"].as_u64().unwrap(),
            )
        })
        .collect();
    let mut expected = Vec::new();
    for seed in [3, 4] {
        for scenario in ["corridor", "corridor-point"] {
            for planner in ["eabc", "orca"] {
                expected.push((scenario.to_string(), planner.to_string(), seed));
            }
        }
    }
    assert_eq!(keys, expected);
    for r in &rows {
        let family = lab::suite::families::Family::Corridor;
        let point = r["scenario"] == "corridor-point";
        let seed = r["seed"].as_u64().unwrap();
        let scene = shared::scenario::Scenario::parse(&family.text(seed, point), "family").unwrap();
        assert_eq!(
            r["robots"].as_u64().unwrap(),
            scene.robots.len() as u64,
            "{r}"
        );
        if r["planner"] == "eabc" {
            assert_eq!(r["collisions"], 0, "{r}");
        }
    }
    let strip = |rows: &[Value]| -> Vec<Value> {
        rows.iter()
            .map(|r| {
                let mut r = r.clone();
                r.as_object_mut()
                    .unwrap()
                    .retain(|k, _| !k.contains("compute"));
                r
            })
            .collect()
    };
    assert_eq!(
        strip(&rows),
        strip(&run("b.json")),
        "a seed draws the same runs"
    );
}

/// `--ablation give_way`: EABC runs once more per seed with giving way
/// turned off, that rule reaches the planners (the runs move otherwise),
/// and the table's line for it is the median over ORCA of those runs.
#[test]
fn an_ablation_runs_eabc_again_with_the_rule_off() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("rows.json");
    let keep = dir.path().join("runs");
    let out = Command::new(FLEET)
        .args([
            "suite",
            "--family",
            "crossing",
            "--seeds",
            "1,2",
            "--ablation",
            "give_way",
        ])
        .arg("--json")
        .arg(&json)
        .arg("--keep")
        .arg(&keep)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<Value> = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(rows.len(), 2 * 2 * 3, "{rows:#?}");
    let off: Vec<&Value> = rows
        .iter()
        .filter(|r| r["rule_off"] == "give_way")
        .collect();
    assert_eq!(off.len(), 4);
    assert!(off
        .iter()
        .all(|r| r["planner"] == "eabc" && r["collisions"] == 0));
    // The rule is off in the runs' scenarios, and it changes them.
    let mut moved = false;
    for seed in [1, 2] {
        for scene in ["crossing", "crossing-point"] {
            let ablated = keep.join(format!("{scene}-eabc-no-give_way-seed{seed}"));
            let text = std::fs::read_to_string(ablated.join("scenario.toml")).unwrap();
            assert!(text.contains("off = [\"give_way\"]"), "{text}");
            let on = keep.join(format!("{scene}-eabc-seed{seed}"));
            let trajectory = |d: &Path| std::fs::read(d.join("run/trajectory.csv")).unwrap();
            moved |= trajectory(&ablated) != trajectory(&on);
        }
    }
    assert!(moved, "turning giving way off changed no run");
    // The line for it: its median makespan over ORCA's, per scene.
    let makespan = |scene: &str, planner: &str, off: Option<&str>| -> Vec<f64> {
        rows.iter()
            .filter(|r| r["scenario"] == scene && r["planner"] == planner)
            .filter(|r| r["rule_off"].as_str() == off)
            .map(|r| r["makespan_ticks"].as_f64().unwrap())
            .collect()
    };
    let median = |v: Vec<f64>| (v[0] + v[1]) / 2.0;
    let line = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("crossing-point "))
        .unwrap_or_else(|| panic!("{stdout}"));
    let cells: Vec<f64> = line
        .split_whitespace()
        .skip(1)
        .map(|c| c.parse().unwrap())
        .collect();
    let orca = median(makespan("crossing-point", "orca", None));
    for (cell, off) in cells.iter().zip([None, Some("give_way")]) {
        let expected = median(makespan("crossing-point", "eabc", off)) / orca;
        assert!(
            (cell - expected).abs() < 5e-4,
            "{off:?}: {cell} vs {expected}\n{stdout}"
        );
    }
    assert!(stdout.contains("no give_way"), "{stdout}");
}

/// An ablation compares with ORCA and turns the rules off itself.
#[test]
fn an_ablation_without_orca_or_with_rules_set_off_exits_2() {
    let ablation = ["--family", "crossing", "--seeds", "1", "--ablation"];
    let stderr = refused(&[&ablation[..], &["--planners", "eabc"]].concat());
    assert!(stderr.contains("ORCA"), "{stderr}");
    let off = "planner.deadlock.off=[\"barred\"]";
    let stderr = refused(&[&ablation[..], &["--set", off]].concat());
    assert!(stderr.contains("--ablation"), "{stderr}");
    let stderr = refused(&["--ablation", "no_such_rule", "--seeds", "1"]);
    assert!(stderr.contains("give_way"), "{stderr}");
}

/// Runs `fleet suite ARGS`, which must be refused with exit code 2 before
/// anything starts; its stderr.
fn refused(args: &[&str]) -> String {
    let out = Command::new(FLEET)
        .arg("suite")
        .args(args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    stderr
}

/// A family needs seeds: without --seeds it is refused.
#[test]
fn a_family_without_seeds_exits_2() {
    let stderr = refused(&["--family", "corridor"]);
    assert!(stderr.contains("--seeds"), "{stderr}");
}

/// An unknown planner is refused with exit code 2, naming the valid ones.
#[test]
fn an_unknown_planner_exits_2_naming_the_valid_ones() {
    let stderr = refused(&["--planners", "eabc,rrt"]);
    assert!(stderr.contains("rrt"), "{stderr}");
    assert!(
        stderr.contains("eabc") && stderr.contains("orca"),
        "{stderr}"
    );
}

/// An unknown scenario is refused the same way, listing the suite's.
#[test]
fn an_unknown_scenario_exits_2_naming_the_valid_ones() {
    let stderr = refused(&["--only", "circle-9"]);
    assert!(
        stderr.contains("circle-8") && stderr.contains("doorway"),
        "{stderr}"
    );
}

/// Starts `fleet suite` on circle-128 with EABC alone, writing `output`
/// (`--json` or `--csv`) to `path`, and returns once its fleet ticks
/// (trajectory.csv has its first rows), with the suite's pid and the run
/// directory of that fleet.
fn start_circle_128_ticking(output: &str, path: &Path, dir: &Path) -> (Guard, u32, PathBuf) {
    let path = path.display().to_string();
    let suite = start(
        &[
            "suite",
            "--only",
            "circle-128",
            "--planners",
            "eabc",
            output,
            &path,
        ],
        dir,
    );
    let pid = suite.id();
    let run = work_dir(pid).join("circle-128-eabc/run");
    let until = Instant::now() + Duration::from_secs(60);
    while shared::run_dir::RunDir::new(&run)
        .trajectory()
        .map_or(true, |rows| rows.is_empty())
    {
        assert!(Instant::now() < until, "the fleet never ticked");
        std::thread::sleep(Duration::from_millis(5));
    }
    (suite, pid, run)
}

/// Ctrl-C while a fleet ticks stops it in order: exit 130, no process,
/// shared-memory file or temp dir left, no JSON written.
#[test]
fn ctrl_c_stops_the_running_fleet_and_exits_130() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("s.json");
    let (mut suite, pid, run) = start_circle_128_ticking("--json", &json, dir.path());
    let pids = pids_of(&run);
    kill(pid, libc::SIGINT);
    let status = suite.wait(Duration::from_secs(20));
    let stderr = std::fs::read_to_string(dir.path().join("fleet.stderr")).unwrap();
    assert_eq!(status.code(), Some(130), "{stderr}");
    assert_nothing_left(&format!("suite-{pid}-0"), &pids);
    assert!(!work_dir(pid).exists(), "temp dir left behind");
    assert!(!json.exists(), "an interrupted suite writes no JSON");
}

/// A run in which a planner misses its deadline is flagged: the row counts
/// the lost plans and the suite warns that the row depends on the machine's
/// load. The planner is frozen with SIGSTOP for three ticks (1 s deadline
/// each), the way a starved machine would hold it.
#[test]
fn a_run_that_lost_plans_is_flagged() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("runs.csv");
    let (mut suite, pid, run) = start_circle_128_ticking("--csv", &csv, dir.path());
    let pids = shared::run_dir::RunDir::new(&run)
        .pids()
        .expect("pids.json");
    let planner = pids.planners[&0];
    kill(planner, libc::SIGSTOP);
    // Frozen until the world has closed three more ticks: at least two of
    // them wholly without robot 0's plan, however slow the machine is.
    let frozen_at = last_tick(&run);
    wait_for_ticks(&run, frozen_at + 3);
    kill(planner, libc::SIGCONT);
    let status = suite.wait(Duration::from_secs(300));
    let stderr = std::fs::read_to_string(dir.path().join("fleet.stderr")).unwrap();
    assert_eq!(status.code(), Some(0), "{stderr}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].ends_with(",plans_missing"), "{text}");
    let missing: u64 = lines[1].rsplit(',').next().unwrap().parse().unwrap();
    assert!(missing >= 2, "{text}");
    assert!(
        stderr.contains("1 of 1 runs lost plans") && stderr.contains("circle-128 eabc"),
        "{stderr}"
    );
    assert_nothing_left(&format!("suite-{pid}-0"), &pids.all());
    assert!(!work_dir(pid).exists(), "temp dir left behind");
}
