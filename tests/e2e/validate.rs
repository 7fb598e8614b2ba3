//! End-to-end: every kind of bad scenario, tried as a new user would, ends
//! in a one- or two-line error naming the file, line or field, exit code 2.

use crate::common::FLEET;
use std::process::Command;

const ROBOT: &str = "[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\n";

/// Runs `fleet validate` and `fleet run` on `text`; both must refuse it the
/// same way. Returns the error text.
fn refused(text: &str, field: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    let validate = Command::new(FLEET)
        .args(["validate", path.to_str().unwrap()])
        .output()
        .unwrap();
    let run = Command::new(FLEET)
        .args([
            "run",
            path.to_str().unwrap(),
            "--out",
            dir.path().join("run").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&validate.stderr).into_owned();
    assert_eq!(validate.status.code(), Some(2), "{stderr}");
    assert_eq!(run.status.code(), Some(2), "fleet run must validate first");
    assert_eq!(String::from_utf8_lossy(&run.stderr), stderr);
    assert!(
        stderr.lines().count() <= 2,
        "more than two lines:\n{stderr}"
    );
    assert!(stderr.contains("scenario.toml"), "{stderr}");
    assert!(stderr.contains(field), "expected {field:?} in:\n{stderr}");
    assert!(
        !stderr.contains("panicked") && !stderr.contains("backtrace"),
        "{stderr}"
    );
    assert!(
        !dir.path().join("run").join("pids.json").exists(),
        "nothing may start"
    );
    stderr
}

fn with_planner(planner: &str) -> String {
    format!("name = \"t\"\n[planner]\n{planner}\n{ROBOT}")
}

fn with_world(world: &str) -> String {
    format!("name = \"t\"\n[world]\n{world}\n{ROBOT}")
}

#[test]
fn unknown_key() {
    let e = refused(
        &format!("name = \"t\"\n{ROBOT}colour = \"red\"\n"),
        "robots[0].colour",
    );
    assert!(e.contains(":5:"), "{e}");
}

#[test]
fn wrong_type() {
    refused(&with_world("max_ticks = \"many\""), "world.max_ticks");
}

#[test]
fn nan_and_infinite_numbers() {
    refused(
        &format!("name = \"t\"\n{ROBOT}radius = nan\n"),
        "robots[0].radius",
    );
    refused(&with_world("dt = inf"), "world.dt");
}

#[test]
fn zero_or_negative_sizes() {
    refused(
        &format!("name = \"t\"\n{ROBOT}radius = 0.0\n"),
        "robots[0].radius",
    );
    refused(&with_planner("step_radius = -0.1"), "planner.step_radius");
    refused(&with_world("goal_tolerance = 0.0"), "world.goal_tolerance");
    refused(&with_world("dt = -1.0"), "world.dt");
    refused(
        &format!("name = \"t\"\n{ROBOT}[[obstacles]]\ncenter = [5.0, 5.0]\nradius = -0.2\nsafety = 0.3\n"),
        "obstacles[0].radius",
    );
}

#[test]
fn bad_weights_say_which() {
    refused(
        &with_planner("weights = [0.7, -0.2, 0.5]"),
        "planner.weights[1]",
    );
    let e = refused(
        &with_planner("weights = [0.5, 0.5, 0.5]"),
        "planner.weights",
    );
    assert!(e.contains("1.5"), "{e}");
}

#[test]
fn no_robots_or_too_many() {
    refused("name = \"t\"\nrobots = []\n", "robots");
    let mut many = String::from("name = \"t\"\n");
    for i in 0..=shared::MAX_ROBOTS {
        many += &format!("[[robots]]\nstart = [{i}.0, 0.0]\ngoal = [{i}.0, 9.0]\n");
    }
    let e = refused(&many, "robots");
    assert!(e.contains("at most"), "{e}");
}

#[test]
fn overlapping_starts() {
    refused(
        &format!("name = \"t\"\n{ROBOT}[[robots]]\nstart = [0.15, 0.0]\ngoal = [3.0, 3.0]\n"),
        "robots[1].start",
    );
    refused(
        &format!(
            "name = \"t\"\n{ROBOT}[[obstacles]]\ncenter = [0.1, 0.1]\nradius = 0.1\nsafety = 0.3\n"
        ),
        "robots[0].start",
    );
}

#[test]
fn goal_inside_an_obstacle() {
    refused(
        &format!("name = \"t\"\n{ROBOT}[[obstacles]]\ncenter = [1.0, 1.1]\nradius = 0.2\nsafety = 0.35\n"),
        "robots[0].goal",
    );
}

#[test]
fn goals_too_close_for_both_robots() {
    refused(
        &format!("name = \"t\"\n{ROBOT}[[robots]]\nstart = [3.0, 0.0]\ngoal = [1.1, 1.0]\n"),
        "robots[1].goal",
    );
}

#[test]
fn a_good_scenario_validates() {
    let out = Command::new(FLEET)
        .args(["validate", "paper-4"])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("5 robots"));
}

/// A start beyond the planners' precision (1e308 m) is refused up front,
/// naming the field, instead of running with every plan rejected.
#[test]
fn a_start_too_far_away() {
    let e = refused(
        "name = \"t\"\n[[robots]]\nstart = [1e308, 0.0]\ngoal = [1.0, 1.0]\n",
        "robots[0].start",
    );
    assert!(e.contains(":3:") && e.contains("1e6"), "{e}");
}

/// A directory named like a built-in scenario (a run directory, say)
/// does not hide the built-in from a command run beside it.
#[test]
fn a_directory_does_not_hide_a_builtin() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("paper-4")).unwrap();
    let out = Command::new(FLEET)
        .args(["validate", "paper-4"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    assert!(stdout.contains("ok: paper-4 (5 robots"), "{stdout}");
}
