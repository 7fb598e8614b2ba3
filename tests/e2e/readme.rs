//! The README's commands, run as it shows them: the walkthrough's shell
//! blocks in their order (the binary is the one under test, the fleet name
//! this test's own), the demo, and every subcommand its table names.

use crate::common::{as_run, commands_of, readme, FLEET};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Starts `command` under `sh -c` in `dir`, its output in `log`.
fn start(command: &str, dir: &Path, log: &str) -> crate::common::Guard {
    let file = std::fs::File::create(dir.join(log)).unwrap();
    let child = Command::new("sh")
        .args(["-c", &format!("exec {command}")])
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(file.try_clone().unwrap())
        .stderr(file)
        .spawn()
        .unwrap();
    crate::common::Guard(Some(child))
}

fn run(command: &str, dir: &Path) -> std::process::Output {
    Command::new("sh")
        .args(["-c", command])
        .current_dir(dir)
        .output()
        .unwrap()
}

/// The walkthrough, step by step: a real-time run, `fleet top` on it, a
/// planner killed with `kill -9` and brought back by hand, then the
/// scheduled kill and the latency bench. Each command is the README's.
/// The last step, Foxglove, needs the feature's build: tests/foxglove.rs
/// runs it.
#[test]
fn the_walkthrough_works_as_written() {
    let commands = commands_of("Walkthrough");
    let shapes = [
        "target/release/fleet run crowd-20",
        "target/release/fleet top",
        "kill -9",
        "target/release/fleet planner",
        "target/release/fleet run crowd-20 --kill",
        "target/release/fleet bench",
        // 5. runs in tests/foxglove.rs, in the build with the feature.
        "cargo build --release --features foxglove",
        "target/release/fleet run crowd-20",
    ];
    assert_eq!(commands.len(), shapes.len(), "{commands:#?}");
    for (command, shape) in commands.iter().zip(shapes) {
        assert!(command.starts_with(shape), "{command} is not `{shape} ...`");
    }
    assert!(commands[7].ends_with("--foxglove"), "{}", commands[7]);
    let dir = tempfile::tempdir().unwrap();
    let fleet = crate::common::fleet_name("readme");
    let out = dir.path().join("runs/demo");

    // 1. The run, and 2. the live view of it, side by side.
    let mut fleet_run = start(&as_run(&commands[0], &fleet), dir.path(), "run.log");
    let pids = crate::common::wait_for_pids(&out, Duration::from_secs(60));
    crate::common::wait_for_ticks(&out, 3);
    let mut top = start(&as_run(&commands[1], &fleet), dir.path(), "top.log");

    // 3. Robot 3's planner killed by hand, and brought back by hand once
    // the world has noticed.
    let killed = pids.planners[&3];
    let o = run(&as_run(&commands[2], &fleet), dir.path());
    assert!(o.status.success(), "{o:?}");
    let until = Instant::now() + Duration::from_secs(60);
    while !crate::common::report_of(&out, "the run")
        .planner_outages
        .iter()
        .any(|o| o.robot == 3)
    {
        assert!(
            crate::common::is_alive(fleet_run.id()),
            "the run ended first"
        );
        assert!(Instant::now() < until, "the world never noticed the kill");
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(!crate::common::is_alive(killed));
    let mut by_hand = start(&as_run(&commands[3], &fleet), dir.path(), "planner.log");

    let status = fleet_run
        .wait_while_progressing(Duration::from_secs(60), || {
            std::fs::metadata(out.join("trajectory.csv")).map_or(0, |m| m.len())
        })
        .expect("the run goes on to its end");
    let log = std::fs::read_to_string(dir.path().join("run.log")).unwrap();
    assert_eq!(status.code(), Some(0), "{log}");
    let report = crate::common::report_of(&out, "the walkthrough's run");
    let outage = report
        .planner_outages
        .iter()
        .find(|o| o.robot == 3)
        .expect("the kill is an outage");
    assert!(
        outage.restarted_tick.is_some(),
        "the planner by hand took over: {outage:?}"
    );
    assert!(
        by_hand.wait(Duration::from_secs(30)).success(),
        "it left with the world"
    );
    assert!(
        top.wait(Duration::from_secs(30)).success(),
        "top ends with the run"
    );
    let top_log = std::fs::read_to_string(dir.path().join("top.log")).unwrap();
    assert!(
        top_log.contains("planner-lost") || top_log.contains("lost"),
        "top showed the lost planner: {top_log}"
    );
    crate::common::assert_nothing_left(&fleet, &[]);

    // The scheduled kill: reproducible, restarted three ticks later.
    let o = run(
        &format!(
            "{} --out runs/scheduled --fleet {fleet}-k",
            as_run(&commands[4], &fleet)
        ),
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{o:?}");
    let report = crate::common::report_of(&dir.path().join("runs/scheduled"), "the scheduled kill");
    assert_eq!(report.planner_outages.len(), 1);
    assert_eq!(report.planner_outages[0].restarted_tick, Some(13));

    // 4. The latency bench, beside the transport's floor.
    let o = run(&as_run(&commands[5], &fleet), dir.path());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{o:?}");
    for size in ["10", "100"] {
        assert!(
            stdout
                .lines()
                .any(|l| l.split_whitespace().next() == Some(size)),
            "a row for {size} robots:\n{stdout}"
        );
    }
    assert!(stdout.contains("floor"), "{stdout}");
}

/// The demo command of the README's top (`cargo run --release -- run
/// paper-4`) is `fleet run paper-4`: the README shows what it prints.
#[test]
fn the_demo_prints_what_the_readme_shows() {
    let text = readme();
    assert!(text.contains("cargo run --release -- run paper-4"));
    assert!(text.contains("cargo test --workspace"));
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(FLEET)
        .args(["run", "paper-4"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{o:?}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let shown = text
        .split("```\nfleet paper-4-")
        .nth(1)
        .expect("the README shows the demo's output")
        .split("```")
        .next()
        .unwrap();
    // The lines' labels, in order; the numbers are the machine's.
    let label = |l: &str| {
        let l = l.trim_start();
        l.split("  ")
            .next()
            .unwrap_or(l)
            .split(':')
            .next()
            .unwrap()
            .to_string()
    };
    let shown: Vec<String> = shown.lines().skip(1).map(label).collect();
    let printed: Vec<String> = stdout.lines().skip(1).map(label).collect();
    assert_eq!(shown, printed, "{stdout}");
}

/// The README's two commands are its first two lines of shell, and
/// `.ci/run` runs the second, the test command, as it is written.
#[test]
fn ci_runs_the_readme_test_command() {
    let commands = commands_of("Two commands");
    assert_eq!(
        commands,
        [
            "cargo run --release -- run paper-4",
            "cargo test --workspace"
        ],
        "{commands:#?}"
    );
    let ci = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/.ci/run")).unwrap();
    assert!(
        ci.lines().any(|line| line.trim() == commands[1]),
        ".ci/run does not run `{}`",
        commands[1]
    );
}

/// Every command the README's table names answers `--help`.
#[test]
fn every_command_the_readme_names_exists() {
    let text = readme();
    let table = text.split("\n## Commands\n").nth(1).unwrap();
    let table = &table[..table.find("\n## ").unwrap()];
    let mut named = 0;
    for row in table.lines().filter(|l| l.starts_with("| `fleet ")) {
        for cell in row.split("`fleet ").skip(1) {
            let command = cell.split(['`', ' ']).next().unwrap();
            let o = Command::new(FLEET)
                .args([command, "--help"])
                .output()
                .unwrap();
            assert_eq!(o.status.code(), Some(0), "`fleet {command}`: {o:?}");
            named += 1;
        }
    }
    assert!(named >= 16, "{named}");
}
