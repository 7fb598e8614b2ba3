//! `fleet replay` end to end: the page a run leaves, and a recording
//! (`--record`) checked again to the live monitor's report, byte for byte.
//! The page is opened in a real browser by tests/browser.rs.

use std::path::Path;
use std::process::{Command, Output};

fn fleet(args: &[&str]) -> Output {
    Command::new(crate::common::FLEET)
        .args(args)
        .output()
        .expect("fleet starts")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The JSON the page carries, between its script tags.
fn page_meta(page: &str) -> serde_json::Value {
    let start = page
        .find(r#"<script id="replay-meta" type="application/json">"#)
        .expect("meta");
    let rest = &page[start..];
    let open = rest.find('>').unwrap() + 1;
    let close = rest.find("</script>").unwrap();
    serde_json::from_str(&rest[open..close]).expect("the page's data is JSON")
}

/// `fleet run` leaves replay.html: self-contained, one frame per tick, and
/// marking exactly the contacts and intrusions the monitor counted.
/// `fleet replay` writes the same page again.
#[test]
fn a_run_leaves_its_replay_page() {
    let dir = tempfile::tempdir().unwrap();
    let run = crate::common::run_fleet("replay-page", "paper-4", &[], dir.path());
    assert!(run.status.success(), "{}", run.stderr);
    let page_path = run.out.join("replay.html");
    let page = std::fs::read_to_string(&page_path).expect("fleet run wrote replay.html");
    for external in ["http://", "https://", "<link", " src="] {
        assert!(
            !page.contains(external),
            "the page loads nothing: found {external}"
        );
    }
    let meta = page_meta(&page);
    let report = run.report();
    let rows = run.rows();
    let last_tick = rows.iter().map(|r| r.tick).max().unwrap();
    assert_eq!(meta["frames"], last_tick + 1);
    assert_eq!(meta["robots"].as_array().unwrap().len(), 5);
    let events = meta["events"].as_array().unwrap();
    let count = |kinds: &[&str]| {
        events
            .iter()
            .filter(|e| kinds.contains(&e["kind"].as_str().unwrap()))
            .count() as u64
    };
    assert!(
        report.safety_intrusions > 0,
        "paper-4 has intrusions to mark"
    );
    assert_eq!(count(&["intrusion"]), report.safety_intrusions);
    assert_eq!(
        count(&["collision", "obstacle-collision"]),
        report.collisions
    );
    // Every row has the world's status, and every plan (a row with terms,
    // but the last tick's, which nobody answers) its latency.
    assert!(rows.iter().all(|r| r.status.is_some()));
    let latency = shared::run_dir::RunDir::new(&run.out)
        .latency_by_robot()
        .unwrap();
    let planned = rows.iter().filter(|r| r.terms.is_some()).count();
    assert_eq!(latency.len(), planned);
    assert!(latency.iter().all(|l| l.round_trip_us >= l.compute_us));

    let again = dir.path().join("again.html");
    let out = fleet(&[
        "replay",
        run.out.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(std::fs::read_to_string(&again).unwrap(), page);

    let missing = fleet(&["replay", dir.path().join("nothing").to_str().unwrap()]);
    assert_eq!(missing.status.code(), Some(2), "{}", text(&missing.stderr));
    assert!(text(&missing.stderr).contains("nothing"));
}

/// Checks `run/run.mcap` again and expects exactly `run/report.json`.
fn assert_replays_to_the_live_report(out: &Path, dir: &Path) {
    let recording = out.join("run.mcap");
    assert!(recording.exists(), "--record wrote run.mcap");
    assert!(!out.join("run.mcap.part").exists(), "renamed when whole");
    let replayed = dir.join("replayed.json");
    let o = fleet(&[
        "replay",
        recording.to_str().unwrap(),
        "--out",
        replayed.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("same as the live report"));
    assert_eq!(
        std::fs::read_to_string(&replayed).unwrap(),
        std::fs::read_to_string(out.join("report.json")).unwrap(),
        "the replayed report is the live one"
    );
}

/// A lockstep run with a kill, a restart and a hung planner, recorded and
/// replayed: the same report.json, every key.
#[test]
fn a_recording_replays_to_the_live_report() {
    let dir = tempfile::tempdir().unwrap();
    let run = crate::common::run_fleet(
        "replay-mcap",
        "crowd-20",
        &[
            "--record",
            "--kill",
            "3@5",
            "--restart-after",
            "2",
            "--stop",
            "4@8:3",
        ],
        dir.path(),
    );
    assert!(run.status.success(), "{}", run.stderr);
    let report = run.report();
    assert_eq!(report.planner_outages.len(), 1);
    assert_eq!(report.planner_stops.len(), 1);
    assert_replays_to_the_live_report(&run.out, dir.path());

    // A recording cut short (a crash) still reads up to where it ends,
    // says so, and is not taken for the live report.
    let bytes = std::fs::read(run.out.join("run.mcap")).unwrap();
    let torn = dir.path().join("torn.mcap");
    std::fs::write(&torn, &bytes[..bytes.len() / 2]).unwrap();
    let o = fleet(&["replay", torn.to_str().unwrap()]);
    assert!(
        text(&o.stderr).contains("ends before the run did"),
        "{}",
        text(&o.stderr)
    );
    let partial: serde_json::Value = serde_json::from_slice(&o.stdout).expect("a report");
    assert!(partial["ticks"].as_u64().unwrap() < report.ticks);

    let junk = dir.path().join("junk.mcap");
    std::fs::write(&junk, b"not a recording").unwrap();
    let o = fleet(&["replay", junk.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(text(&o.stderr).contains("junk.mcap"), "{}", text(&o.stderr));

    // --out a directory: its report.json.
    let into = dir.path().join("into");
    std::fs::create_dir(&into).unwrap();
    let o = fleet(&[
        "replay",
        run.out.join("run.mcap").to_str().unwrap(),
        "--out",
        into.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(into.join("report.json")).unwrap(),
        std::fs::read_to_string(run.out.join("report.json")).unwrap()
    );

    // A bad scenario.toml beside the recording is bad input (exit 2) for
    // every reader of the run, naming the file and the line.
    let scenario = run.out.join("scenario.toml");
    let good = std::fs::read_to_string(&scenario).unwrap();
    std::fs::write(&scenario, good.replacen("dt = 1.0", "dt = -1.0", 1)).unwrap();
    for command in ["replay", "plot", "gap"] {
        let o = fleet(&[command, run.out.to_str().unwrap()]);
        let stderr = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "fleet {command}: {stderr}");
        assert!(
            stderr.contains("scenario.toml:") && stderr.contains("world.dt"),
            "fleet {command}: {stderr}"
        );
    }
}

/// In real time the latencies come from the clock, and still replay
/// exactly: the recording holds every stamp the monitor read.
#[test]
fn a_real_time_recording_replays_to_the_live_report() {
    let dir = tempfile::tempdir().unwrap();
    let run = crate::common::run_fleet(
        "replay-mcap-rt",
        "crowd-20",
        &["--record", "--rate", "20"],
        dir.path(),
    );
    assert!(run.status.success(), "{}", run.stderr);
    assert!(run.report().latency_us.round_trip.p50 > 0.0);
    assert_replays_to_the_live_report(&run.out, dir.path());
}
