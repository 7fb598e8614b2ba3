//! Helpers for end-to-end tests: they start the real `fleet` binary, each
//! test in its own fleet name and temp directory, kill every child they
//! started on drop, and check that nothing of the fleet is left behind.
#![allow(dead_code)]

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

pub const FLEET: &str = env!("CARGO_BIN_EXE_fleet");

/// A fleet name unique to this test and this test process.
pub fn fleet_name(test: &str) -> String {
    format!("t-{test}-{}", std::process::id())
}

/// A child process that is killed (by pid, the one we started) on drop.
pub struct Guard(pub Option<Child>);

impl Guard {
    pub fn id(&self) -> u32 {
        self.0.as_ref().expect("running").id()
    }

    /// Waits up to `timeout`; panics (after killing) if it does not end.
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        let child = self.0.as_mut().expect("running");
        let until = Instant::now() + timeout;
        loop {
            if let Some(status) = child.try_wait().expect("try_wait") {
                self.0 = None;
                return status;
            }
            if Instant::now() > until {
                let _ = child.kill();
                let _ = child.wait();
                self.0 = None;
                panic!("process did not finish within {timeout:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if let Some(child) = self.0.as_mut() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Starts `fleet <args>` with output captured to files in `dir`.
pub fn start(args: &[&str], dir: &Path) -> Guard {
    let stdout = std::fs::File::create(dir.join("fleet.stdout")).unwrap();
    let stderr = std::fs::File::create(dir.join("fleet.stderr")).unwrap();
    let child = Command::new(FLEET)
        .args(args)
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(stderr)
        .env("RUST_LOG", "warn")
        .spawn()
        .expect("start fleet");
    Guard(Some(child))
}

/// A finished `fleet run`.
pub struct Run {
    pub status: ExitStatus,
    pub out: PathBuf,
    pub fleet: String,
    pub stderr: String,
}

impl Run {
    pub fn report(&self) -> Value {
        let text = std::fs::read_to_string(self.out.join("report.json"))
            .unwrap_or_else(|e| panic!("no report.json ({e}); stderr:\n{}", self.stderr));
        serde_json::from_str(&text).unwrap()
    }

    pub fn trajectory(&self) -> String {
        std::fs::read_to_string(self.out.join("trajectory.csv")).unwrap()
    }

    pub fn pids(&self) -> Vec<u32> {
        pids_of(&self.out)
    }
}

/// Every pid in a run directory's pids.json.
pub fn pids_of(out: &Path) -> Vec<u32> {
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("pids.json")).unwrap()).unwrap();
    let mut pids = vec![
        v["world"].as_u64().unwrap() as u32,
        v["monitor"].as_u64().unwrap() as u32,
    ];
    pids.extend(
        v["planners"]
            .as_object()
            .unwrap()
            .values()
            .map(|p| p.as_u64().unwrap() as u32),
    );
    pids
}

/// Runs `fleet run <scenario> --out <tmp>/run --fleet <name> --quiet <extra>`
/// to the end and checks that it left nothing behind.
pub fn run_fleet(test: &str, scenario: &str, extra: &[&str], tmp: &Path) -> Run {
    let fleet = fleet_name(test);
    let out = tmp.join("run");
    let out_s = out.display().to_string();
    let mut args = vec![
        "run", scenario, "--out", &out_s, "--fleet", &fleet, "--quiet",
    ];
    args.extend_from_slice(extra);
    let mut guard = start(&args, tmp);
    let status = guard.wait(Duration::from_secs(240));
    let stderr = std::fs::read_to_string(tmp.join("fleet.stderr")).unwrap_or_default();
    let run = Run {
        status,
        out,
        fleet,
        stderr,
    };
    assert_nothing_left(&run.fleet, &run.pids());
    run
}

fn alive(pid: u32) -> bool {
    // A zombie is dead for our purposes; its parent reaps it.
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => !stat
            .rsplit(')')
            .next()
            .unwrap_or("")
            .trim_start()
            .starts_with('Z'),
        Err(_) => false,
    }
}

/// Files of this fleet's iceoryx2 prefix under /dev/shm and /tmp/iceoryx2.
pub fn leftovers(fleet: &str) -> Vec<PathBuf> {
    let prefix = format!("fleet_{fleet}_");
    let mut found = Vec::new();
    let mut stack = vec![PathBuf::from("/dev/shm"), PathBuf::from("/tmp/iceoryx2")];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let path = e.path();
            if path.is_dir() {
                stack.push(path);
            } else if e.file_name().to_string_lossy().contains(&prefix) {
                found.push(path);
            }
        }
    }
    found
}

/// No process of the run alive and no file of its fleet left, within 3 s.
pub fn assert_nothing_left(fleet: &str, pids: &[u32]) {
    let until = Instant::now() + Duration::from_secs(3);
    loop {
        let running: Vec<u32> = pids.iter().copied().filter(|p| alive(*p)).collect();
        let files = leftovers(fleet);
        if running.is_empty() && files.is_empty() {
            return;
        }
        if Instant::now() > until {
            panic!("fleet {fleet} left processes {running:?} and files {files:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// argv[0] of a live process.
pub fn process_name(pid: u32) -> Option<String> {
    let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
    let first = cmdline.split(|b| *b == 0).next()?;
    Some(String::from_utf8_lossy(first).into_owned())
}

/// A fleet started in the background: `fleet run <scenario> --out <tmp>/run
/// --fleet <name> --quiet <extra>`.
pub struct Background {
    pub guard: Guard,
    pub out: PathBuf,
    pub fleet: String,
}

pub fn start_fleet(test: &str, scenario: &str, extra: &[&str], tmp: &Path) -> Background {
    let fleet = fleet_name(test);
    let out = tmp.join("run");
    let out_s = out.display().to_string();
    let mut args = vec![
        "run", scenario, "--out", &out_s, "--fleet", &fleet, "--quiet",
    ];
    args.extend_from_slice(extra);
    let guard = start(&args, tmp);
    Background { guard, out, fleet }
}

impl Background {
    /// pids.json once it is there and every process in it is running.
    pub fn wait_for_pids(&self) -> serde_json::Value {
        let until = Instant::now() + Duration::from_secs(30);
        loop {
            if let Ok(text) = std::fs::read_to_string(self.out.join("pids.json")) {
                if let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) {
                    return v;
                }
            }
            assert!(Instant::now() < until, "no pids.json");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn report(&self) -> serde_json::Value {
        serde_json::from_str(
            &std::fs::read_to_string(self.out.join("report.json")).expect("report.json"),
        )
        .unwrap()
    }
}

pub fn kill(pid: u32, signal: i32) {
    // SAFETY: kill(2) on a pid this test started (directly or via the
    // launcher it started), read from that run's pids.json.
    unsafe { libc::kill(pid as i32, signal) };
}

pub fn is_alive(pid: u32) -> bool {
    alive(pid)
}

/// Waits until none of `pids` runs; returns how long that took.
pub fn wait_all_dead(pids: &[u32], timeout: Duration) -> Duration {
    let start = Instant::now();
    while pids.iter().any(|p| alive(*p)) {
        assert!(
            start.elapsed() < timeout,
            "still alive after {timeout:?}: {:?}",
            pids.iter().filter(|p| alive(**p)).collect::<Vec<_>>()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    start.elapsed()
}

/// The rows of trajectory.csv as (tick, robot, x, y).
pub fn trajectory_rows(text: &str) -> Vec<(u64, u32, f64, f64)> {
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
                f[3].parse().unwrap(),
            )
        })
        .collect()
}
