//! End-to-end: every user-facing command, run the way the README runs it.
//! A command that stops working fails here, not in a user's hands.

use crate::common::*;
use shared::run_dir::{self, Outcome, RunDir};
use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// `fleet <args>` in `cwd`, to the end.
fn fleet(args: &[&str], cwd: &Path) -> Output {
    Command::new(FLEET)
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("start fleet")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The README's first command, `fleet run paper-4`, with nothing else:
/// the default run directory under `runs/` holds every file the README
/// lists, whole, and the summary says PASS.
#[test]
fn the_demo_runs_with_no_arguments() {
    let dir = tmp();
    let out = fleet(&["run", "paper-4"], dir.path());
    let stdout = text(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}\n{}",
        text(&out.stderr)
    );
    assert!(stdout.contains("PASS  paper-4"), "{stdout}");
    let runs: Vec<_> = std::fs::read_dir(dir.path().join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(runs.len(), 1, "{runs:?}");
    let name = runs[0].file_name().unwrap().to_string_lossy().into_owned();
    assert!(name.starts_with("paper-4-20"), "{name}");
    let run = RunDir::new(&runs[0]);
    for file in [
        run_dir::REPORT,
        run_dir::TRAJECTORY,
        run_dir::LATENCY,
        run_dir::PIDS,
        run_dir::SCENARIO,
        "trajectories.svg",
        "objective.svg",
        "distance.svg",
        "latency.svg",
    ] {
        assert!(run.file(file).is_file(), "{name} lacks {file}");
    }
    let report = run.report().unwrap();
    assert!(report.passed() && report.outcome == Outcome::Finished);
    assert_whole_ticks(&run.trajectory().unwrap(), 5);
    assert!(!run.latency().unwrap().is_empty());
    // The default fleet name is <scenario>-<launcher pid>.
    assert!(report.fleet.starts_with("paper-4-"), "{}", report.fleet);
    assert_nothing_left(&report.fleet, &run.pids().unwrap().all());
}

/// `fleet run --sample-memory-at T` leaves memory.json: every process of
/// the fleet, by node name, with its resident and proportional set.
#[test]
fn a_run_samples_the_memory_of_every_process_when_asked() {
    let dir = tmp();
    let run = run_fleet(
        "memory",
        "paper-4",
        &["--sample-memory-at", "3"],
        dir.path(),
    );
    assert!(run.status.success(), "{}", run.stderr);
    let sample = RunDir::new(&run.out).memory().unwrap();
    assert_eq!(sample.tick, 3);
    let mut nodes: Vec<&str> = sample.processes.iter().map(|p| p.node.as_str()).collect();
    nodes.sort();
    let planners: Vec<String> = (0..5).map(|i| format!("planner-{i}")).collect();
    let mut expected = vec!["launcher", "monitor", "world"];
    expected.extend(planners.iter().map(String::as_str));
    expected.sort();
    assert_eq!(nodes, expected);
    let pids = RunDir::new(&run.out).pids().unwrap();
    for p in &sample.processes {
        assert!(p.pss_kib > 0 && p.pss_kib <= p.rss_kib, "{p:?}");
        if let Some(robot) = p.node.strip_prefix("planner-") {
            assert_eq!(pids.planners[&robot.parse::<u32>().unwrap()], p.pid);
        }
    }
}

/// `fleet scenarios` lists every built-in scenario with its first line.
#[test]
fn scenarios_lists_every_builtin() {
    let out = fleet(&["scenarios"], Path::new("."));
    assert_eq!(out.status.code(), Some(0));
    let stdout = text(&out.stdout);
    for (name, _) in shared::scenario::BUILTIN {
        assert!(
            stdout.lines().any(|l| l.starts_with(name)),
            "{name} missing:\n{stdout}"
        );
    }
    assert_eq!(stdout.lines().count(), shared::scenario::BUILTIN.len());
}

/// `fleet validate` takes a built-in name or a file, and says what it has.
#[test]
fn validate_takes_names_and_files() {
    let out = fleet(&["validate", "paper-2"], Path::new("."));
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("ok: paper-2 (1 robots, 3 obstacles)"));
    let file = format!("{}/scenarios/crowd-20.toml", env!("CARGO_MANIFEST_DIR"));
    let out = fleet(&["validate", &file], Path::new("."));
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("20 robots"));
    let out = fleet(&["validate", "paper-9"], Path::new("."));
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("paper-1"), "names the built-ins");
}

/// `fleet plot RUN_DIR` redraws the four figures of a finished run.
#[test]
fn plot_redraws_a_run() {
    let dir = tmp();
    let run = run_fleet("plot", "paper-2", &["--no-plot"], dir.path());
    assert!(run.status.success(), "{}", run.stderr);
    let out = fleet(&["plot", run.out.to_str().unwrap()], dir.path());
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let printed = text(&out.stdout);
    for name in [
        "trajectories.svg",
        "objective.svg",
        "distance.svg",
        "latency.svg",
    ] {
        let svg = std::fs::read_to_string(run.out.join(name)).unwrap();
        assert!(svg.trim_end().ends_with("</svg>"), "{name}");
        assert!(printed.contains(name), "{printed}");
    }
    let out = fleet(
        &["plot", dir.path().join("nothing").to_str().unwrap()],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("scenario.toml"),
        "names the missing file"
    );
}

/// `fleet gap`, as the README runs it: a safety-layer run replays to the
/// recorded plans bit for bit, and EABC's steps are measured against the
/// exact minimum beside ABC and random search. An ORCA run and a directory
/// that is not a run are refused with the reason.
#[test]
fn gap_measures_each_step_of_a_run_against_the_exact_minimum() {
    let dir = tmp();
    let scenario = format!(
        "{}/scenarios/bench/circle-8.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let run = run_fleet("gap", &scenario, &["--no-plot"], dir.path());
    assert!(run.status.success(), "{}", run.stderr);
    let planned = run.rows().iter().filter(|r| r.terms.is_some()).count();
    let json = dir.path().join("gap.json");
    let csv = dir.path().join("gap.csv");
    let out = fleet(
        &[
            "gap",
            run.out.to_str().unwrap(),
            "--generations",
            "20,80",
            "--json",
            json.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let printed = text(&out.stdout);
    assert!(
        printed.contains("eabc-g20") && printed.contains("random"),
        "{printed}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let count = |key: &str| summary[key].as_u64().unwrap() as usize;
    assert_eq!(
        count("plans"),
        planned,
        "every plan of trajectory.csv is replayed"
    );
    assert_eq!(
        count("reproduced"),
        planned,
        "and gives the recorded terms: {printed}"
    );
    assert_eq!(count("steps"), planned, "every step has a disk to search");
    assert_eq!(count("reference_missed"), 0, "{printed}");
    let method = |name: &str| {
        summary["methods"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["method"] == name)
            .unwrap_or_else(|| panic!("{name} in {summary}"))
            .clone()
    };
    let median = |name: &str| method(name)["gap_median"].as_f64().unwrap();
    assert!(median("eabc-g20") <= 1e-3, "{printed}");
    assert!(median("eabc-g80") <= median("eabc-g20"), "{printed}");
    assert!(median("random") > median("eabc-g20"), "{printed}");
    assert_eq!(
        method("abc")["evaluations_median"],
        method("eabc-g20")["evaluations_median"],
        "ABC gets EABC's budget"
    );
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count();
    assert_eq!(rows, planned + 1, "a header and a row per step");

    // An ORCA run has no EABC steps.
    let orca = dir.path().join("orca");
    std::fs::create_dir(&orca).unwrap();
    for name in [run_dir::TRAJECTORY, run_dir::SCENARIO] {
        let text = std::fs::read_to_string(run.out.join(name)).unwrap();
        let text = text.replace("algorithm = \"eabc\"", "algorithm = \"orca\"");
        std::fs::write(orca.join(name), text).unwrap();
    }
    let out = fleet(&["gap", orca.to_str().unwrap()], dir.path());
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("EABC"), "{}", text(&out.stderr));
    let out = fleet(
        &["gap", dir.path().join("nothing").to_str().unwrap()],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("scenario.toml"),
        "names the missing file"
    );
}

/// `fleet soak`, briefly: robots shuttling in real time with planners
/// killed throughout. Every sample is a whole row of soak.csv, soak.json
/// judges each quantity, nothing of the fleet's own grew, the run kept
/// moving (every robot turned round) and every kill was an outage that
/// ended; nothing is left behind.
#[test]
fn soak_watches_a_fleet_with_chaos_for_growth() {
    let _alone = soak_alone();
    let dir = tmp();
    let fleet_name = crate::common::fleet_name("soak");
    let out = dir.path().join("soak");
    let args = [
        "soak",
        "crowd-20",
        "--minutes",
        "0.3",
        "--every-s",
        "2",
        "--chaos",
        "20",
        "--fleet",
        &fleet_name,
        "--out",
        out.to_str().unwrap(),
    ];
    let run = fleet(&args, dir.path());
    let printed = text(&run.stdout);
    let context = format!("{printed}\n{}", text(&run.stderr));
    let soak: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("soak.json"))
            .unwrap_or_else(|e| panic!("soak.json: {e}\n{context}")),
    )
    .unwrap();
    assert_eq!(soak["run_exit_code"], 0, "{soak:#}\n{context}");
    assert_eq!(soak["collisions"], 0);
    // What the fleet's own processes hold, their memory and descriptors,
    // must not grow. Four quantities are the machine's as much as the
    // fleet's: PSS divides shared pages (the binaries, libc) among every
    // process that maps them, the other tests' too; /dev/shm and
    // /tmp/iceoryx2 hold every fleet's files; and after a planner's death
    // the world's reaper lists the nodes of every fleet on the machine,
    // so a large fleet started beside it raises the world's memory once
    // (docs/guide.md: "Run a soak alone on its machine"). The tests beside
    // this one start and end fleets all the time: the verdict is PASS
    // unless one of those four moved, and then FAIL with exit 1 (the soak
    // is right to say so: it cannot tell).
    const MACHINE_WIDE: [&str; 4] = [
        "total_pss_kib",
        "dev_shm_files",
        "iceoryx2_files",
        "world_rss_kib",
    ];
    let grew: Vec<&str> = soak["trends"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t["grew"] == true)
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    let own: Vec<&str> = grew
        .iter()
        .copied()
        .filter(|n| !MACHINE_WIDE.contains(n))
        .collect();
    assert!(own.is_empty(), "the fleet's own {own:?} grew\n{context}");
    if !grew.is_empty() {
        eprintln!("soak: {grew:?} grew with what ran beside it");
    }
    let (verdict, code) = if grew.is_empty() {
        ("PASS", 0)
    } else {
        ("FAIL", 1)
    };
    assert_eq!(run.status.code(), Some(code), "{context}");
    assert!(
        printed.contains(&format!("{verdict}  soak of crowd-20")),
        "{context}"
    );
    assert_eq!(soak["passed"], grew.is_empty(), "{soak:#}");
    assert!(soak["outages"].as_u64().unwrap() >= 3, "{soak:#}");
    assert_eq!(soak["outages_not_back"], 0, "{soak:#}");
    let trends = soak["trends"].as_array().unwrap();
    assert!(trends
        .iter()
        .any(|t| t["name"] == "world_rss_kib" && t["early"].as_f64().unwrap() > 0.0));
    let csv = std::fs::read_to_string(out.join("soak.csv")).unwrap();
    let mut lines = csv.lines();
    let columns = lines.next().unwrap().split(',').count();
    let rows: Vec<&str> = lines.collect();
    assert!(rows.len() >= 6, "{csv}");
    assert_eq!(soak["samples"], rows.len());
    assert!(
        rows.iter().all(|r| r.split(',').count() == columns),
        "{csv}"
    );
    assert!(out.join("soak.svg").is_file());
    let report = crate::common::report_of(&out.join("run"), &printed);
    assert!(report.ticks >= 170, "{report:#?}");
    // Every robot turned round at least once: the run kept moving. (How
    // many legs depends on how many plans make their 100 ms tick.)
    assert!(
        report.per_robot.iter().all(|r| r.legs >= 1),
        "{:#?}",
        report.per_robot
    );
    crate::common::assert_nothing_left(&fleet_name, &crate::common::pids_of(&out.join("run")));

    let bad = fleet(&["soak", "--minutes", "0"], dir.path());
    assert_eq!(bad.status.code(), Some(2), "{}", text(&bad.stderr));
}

/// A soak counts every file in /dev/shm, not only its fleet's, and the
/// leaking soak below makes some: two soaks of this binary never overlap.
fn soak_alone() -> std::sync::MutexGuard<'static, ()> {
    static SOAKS: std::sync::Mutex<()> = std::sync::Mutex::new(());
    SOAKS.lock().unwrap_or_else(|e| e.into_inner())
}

/// A soak whose planner leaks fails: robot 0's planner keeps 256 KiB, a
/// descriptor and a file in /dev/shm every tick (`--planner-fault
/// 0:leak`), so the real samples of a few seconds' run grow, the verdict
/// says GREW for its memory and its descriptors, and `fleet soak` exits 1
/// although the run itself passed. The leaked files go with the fleet's.
/// (That flat quantities are not called grown is the flat soak's test and
/// the verdict's unit tests: a soak this short has its start-up, which
/// may take seconds on a loaded machine, in its early samples.)
#[test]
fn soak_finds_a_planner_that_leaks() {
    let _alone = soak_alone();
    let dir = tmp();
    let fleet_name = crate::common::fleet_name("soak-leak");
    let out = dir.path().join("soak");
    let args = [
        "soak",
        "paper-4",
        "--minutes",
        "0.1",
        "--every-s",
        "0.5",
        "--chaos",
        "0",
        "--planner-fault",
        "0:leak",
        "--fleet",
        &fleet_name,
        "--out",
        out.to_str().unwrap(),
    ];
    let run = fleet(&args, dir.path());
    let printed = text(&run.stdout);
    let context = format!("{printed}\n{}", text(&run.stderr));
    assert_eq!(run.status.code(), Some(1), "{context}");
    assert!(printed.contains("FAIL  soak of paper-4"), "{context}");
    let soak: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("soak.json")).unwrap()).unwrap();
    assert_eq!(soak["passed"], false, "{soak:#}");
    // The run itself passed: growth alone failed the soak.
    assert_eq!(soak["run_exit_code"], 0, "{soak:#}");
    assert_eq!(soak["collisions"], 0, "{soak:#}");
    let trend = |name: &str| {
        soak["trends"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["name"] == name)
            .unwrap_or_else(|| panic!("no trend {name}: {soak:#}"))
            .clone()
    };
    // Its memory and its descriptors are its own; /dev/shm is shared with
    // every other test running, whose fleets come and go, so its count is
    // not asserted.
    for name in ["planner_rss_max_kib", "planner_files_max"] {
        assert_eq!(trend(name)["grew"], true, "{name}: {soak:#}");
        let line = printed
            .lines()
            .find(|l| l.trim_start().starts_with(name))
            .unwrap_or_else(|| panic!("no row {name}: {printed}"));
        assert!(line.ends_with("GREW"), "{line}");
    }
    crate::common::assert_nothing_left(&fleet_name, &crate::common::pids_of(&out.join("run")));
}

/// `fleet bench --json`: a row per size with every documented key, a
/// floor measured beside it, and nothing left behind.
#[test]
fn bench_measures_each_size_beside_its_floor() {
    let dir = tmp();
    let json = dir.path().join("b.json");
    let mut bench = start(
        &[
            "bench",
            "--robots",
            // 12: the OS floor's child 10, whose id is a newline byte,
            // once had its answers split in two.
            "1,12",
            "--ticks",
            "30",
            "--json",
            json.to_str().unwrap(),
        ],
        dir.path(),
    );
    let pid = bench.id();
    let status = bench.wait(Duration::from_secs(120));
    let stderr = std::fs::read_to_string(dir.path().join("fleet.stderr")).unwrap();
    assert!(status.success(), "{stderr}");
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(rows.len(), 2);
    for (row, robots) in rows.iter().zip([1, 12]) {
        let keys: Vec<&String> = row.as_object().unwrap().keys().collect();
        assert_eq!(keys.len(), lab::bench::BENCH_KEYS.len(), "{row}");
        // Without --remote the link's floor is not measured.
        for key in lab::bench::BENCH_KEYS {
            let null_here = key == "link_floor_round_trip_us";
            assert_eq!(row[key].is_null(), null_here, "{key}: {row}");
        }
        let row: lab::bench::BenchRow = serde_json::from_value(row.clone()).unwrap();
        assert_eq!(
            (row.robots, row.ticks, row.deadline_misses),
            (robots, 30, 0)
        );
        assert!(row.ticks_per_s > 0.0 && row.startup_ms > 0.0, "{row:?}");
        assert!(
            row.planner_rss_kib > 0 && row.planner_pss_kib > 0,
            "{row:?}"
        );
        assert!(row.planner_pss_kib <= row.planner_rss_kib, "{row:?}");
        // World, monitor, launcher and every planner.
        assert!(
            row.fleet_pss_kib >= (robots as u64 + 3) * row.planner_pss_kib / 3,
            "{row:?}"
        );
        let floor = row.floor_round_trip_us.unwrap();
        let ratio = row.floor_ratio.unwrap();
        assert!(floor.p50 > 0.0 && row.round_trip_us.p50 > 0.0, "{row:?}");
        // How close the two are is for the benchmark to say (30 ticks on
        // a machine busy with the suite can put either anywhere); the
        // test checks that the ratio is there and is the two medians'.
        assert!(ratio.is_finite() && ratio > 0.0, "ratio {ratio}: {row:?}");
        assert!((ratio - row.round_trip_us.p50 / floor.p50).abs() < 1e-9);
        // The OS floor, with the planners' compute and without: each
        // child burns the compute p50, so with it takes at least that.
        let with = row.os_floor_round_trip_us.unwrap();
        let without = row.os_floor_no_compute_round_trip_us.unwrap();
        assert!(
            without.p50 > 0.0 && with.p50 >= row.compute_us.p50,
            "{row:?}"
        );
    }
    for name in [
        format!("bench-{pid}-1"),
        format!("bench-{pid}-12"),
        format!("floor-{pid}-1"),
        format!("floor-{pid}-12"),
    ] {
        assert_nothing_left(&name, &[]);
    }
    assert!(!std::env::temp_dir()
        .join(format!("fleet-bench-{pid}"))
        .exists());
    // The other wake-up strategy the README compares, printed as a table.
    let out = fleet(
        &[
            "bench",
            "--robots",
            "2",
            "--ticks",
            "20",
            "--floor",
            "--floor-wake",
            "per-robot",
        ],
        dir.path(),
    );
    let table = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{table}\n{}", text(&out.stderr));
    assert!(
        table
            .lines()
            .nth(1)
            .is_some_and(|l| l.trim_start().starts_with("2 ") && l.contains("x)")),
        "{table}"
    );
}

/// The README's "Starting each process by hand": the three role
/// binaries in three terminals, world first.
#[test]
fn the_three_roles_started_by_hand_run_a_fleet() {
    let dir = tmp();
    let fleet_name = fleet_name("by-hand");
    let out = dir.path().join("demo");
    let out_s = out.to_str().unwrap();
    std::fs::create_dir_all(&out).unwrap();
    let mut world = start_role(
        env!("CARGO_BIN_EXE_world"),
        &[
            "--fleet",
            &fleet_name,
            "--scenario",
            "paper-4",
            "--out",
            out_s,
            "--expect-monitor",
        ],
    );
    // The world waits for the rest with its services made: the lookup of
    // what is left finds them (it would pass below if it found nothing).
    wait_for_fleet_files(&fleet_name);
    let mut monitor = start_role(
        env!("CARGO_BIN_EXE_monitor"),
        &["--fleet", &fleet_name, "--out", out_s],
    );
    let mut planners: Vec<Guard> = (0..5)
        .map(|i| {
            start_role(
                env!("CARGO_BIN_EXE_planner"),
                &["--fleet", &fleet_name, "--robot", &i.to_string()],
            )
        })
        .collect();
    let pids: Vec<u32> = [&world, &monitor]
        .into_iter()
        .chain(&planners)
        .map(Guard::id)
        .collect();
    assert!(world.wait(Duration::from_secs(60)).success());
    assert!(
        monitor.wait(Duration::from_secs(10)).success(),
        "the monitor's verdict"
    );
    for p in &mut planners {
        assert!(p.wait(Duration::from_secs(10)).success());
    }
    let report = report_of(&out, "");
    assert!(report.passed(), "{report:#?}");
    assert_eq!(report.scenario, "unknown", "no --scenario-name was given");
    assert_whole_ticks(&rows_of(&out), 5);
    // Processes started by hand leave only iceoryx2's management file,
    // which the next `fleet run` of this name clears.
    assert_only_management_file_left(&fleet_name);
    runtime::lifecycle::reset_stale_fleet(&shared::FleetName::new(&fleet_name).unwrap()).unwrap();
    assert_nothing_left(&fleet_name, &pids);
}

/// Ctrl-C during `fleet bench` stops the fleet it is measuring in order:
/// exit 130, no JSON (a partial table is not the one asked for), no
/// process, file or temporary directory left.
#[test]
fn ctrl_c_stops_a_bench() {
    let dir = tmp();
    let json = dir.path().join("b.json");
    let mut bench = start(
        &[
            "bench",
            "--robots",
            "3",
            "--ticks",
            "100000",
            "--rate",
            "50",
            "--json",
            json.to_str().unwrap(),
        ],
        dir.path(),
    );
    let pid = bench.id();
    let run = std::env::temp_dir().join(format!("fleet-bench-{pid}/n3/run"));
    wait_for_ticks(&run, 2);
    let pids = pids_of(&run);
    let started = Instant::now();
    kill(pid, libc::SIGINT);
    let status = bench.wait(Duration::from_secs(10));
    wait_all_dead(&pids, Duration::from_secs(5));
    eprintln!(
        "a bench stopped by SIGINT in {} ms",
        started.elapsed().as_millis()
    );
    assert_eq!(status.code(), Some(130));
    assert!(!json.exists(), "an interrupted bench writes no JSON");
    assert_nothing_left(&format!("bench-{pid}-3"), &pids);
    assert!(!std::env::temp_dir()
        .join(format!("fleet-bench-{pid}"))
        .exists());
}

/// A build without `--features remote` (the README's) says how to get the
/// remote commands, with the bad-input code, and has no Zenoh in it.
#[cfg(not(feature = "remote"))]
#[test]
fn remote_commands_need_the_feature_and_the_default_build_has_no_zenoh() {
    for argv in [
        &["join", "tcp/127.0.0.1:9", "--fleet", "x", "--robots", "1"][..],
        &[
            "run",
            "paper-4",
            "--remote",
            "3",
            "--listen",
            "tcp/127.0.0.1:9",
        ],
        &["bench", "--robots", "2", "--remote", "1"],
    ] {
        assert_needs_feature(argv, "remote");
    }
    let names = names_in_the_binary();
    // The lookup finds the crates that are linked: were the binary
    // stripped, it would find no zenoh either, and prove nothing.
    for linked in ["iceoryx2", "serde_json", "clap_builder"] {
        assert!(
            names(linked) > 0,
            "{FLEET} has no trace of {linked}, which it links: cannot tell what it holds"
        );
    }
    assert_eq!(names("zenoh"), 0, "the default build links zenoh");
}

/// A build without `--features foxglove` (the README's) says how to get
/// the live Foxglove view, with the bad-input code, and has neither tokio
/// nor a WebSocket server in it.
#[cfg(not(feature = "foxglove"))]
#[test]
fn the_foxglove_view_needs_the_feature_and_the_default_build_has_no_tokio() {
    for argv in [
        &["foxglove", "--fleet", "x"][..],
        &["run", "paper-4", "--foxglove"],
        &["run", "paper-4", "--foxglove", "127.0.0.1:9"],
    ] {
        assert_needs_feature(argv, "foxglove");
    }
    // The SDK's message types are linked (the recording's scene is one),
    // its server is not.
    let names = names_in_the_binary();
    assert!(names("foxglove") > 0, "no trace of the SDK's messages");
    for absent in ["tokio", "tungstenite"] {
        assert_eq!(names(absent), 0, "the default build links {absent}");
    }
}

/// `fleet ARGV` in a build without `feature`: a usage error (exit 2)
/// saying how to build it.
#[cfg(not(all(feature = "remote", feature = "foxglove")))]
fn assert_needs_feature(argv: &[&str], feature: &str) {
    let out = Command::new(FLEET).args(argv).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{argv:?}: {stderr}");
    assert!(
        stderr.contains(&format!("--features {feature}")),
        "{argv:?}: {stderr}"
    );
}

/// How often a crate's name stands in the binary under test. What is in
/// the build is read from the binary itself rather than from `cargo tree`
/// (which needs the registry index): every crate linked into it leaves its
/// name there, in its symbols and in the line tables' source paths
/// (`.../iceoryx2-0.10.0/src/...`).
#[cfg(not(all(feature = "remote", feature = "foxglove")))]
fn names_in_the_binary() -> impl Fn(&str) -> usize {
    let binary = std::fs::read(FLEET).unwrap();
    move |crate_name: &str| {
        binary
            .windows(crate_name.len())
            .filter(|w| *w == crate_name.as_bytes())
            .count()
    }
}
