//! Helpers for end-to-end tests: they start the real `fleet` binary, each
//! test in its own fleet name and temp directory, kill every child they
//! started on drop, and check that nothing of the fleet is left behind.
#![allow(dead_code)]

use shared::run_dir::{Pids, Report, RunDir, TrajectoryRow};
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

    /// Waits up to `timeout`; panics (after stopping it) if it does not end.
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        let until = Instant::now() + timeout;
        self.wait_until(|| Instant::now() > until)
            .unwrap_or_else(|| panic!("process did not finish within {timeout:?}"))
    }

    /// Waits as long as `progress` keeps changing; once it has not changed
    /// for `silence`, stops the process and returns `Err` with the last
    /// value. Slow is not hung: a busy machine slows every tick alike, and
    /// only a process that stops making progress is a failure.
    pub fn wait_while_progressing(
        &mut self,
        silence: Duration,
        mut progress: impl FnMut() -> u64,
    ) -> Result<ExitStatus, u64> {
        let mut last = progress();
        let mut since = Instant::now();
        self.wait_until(|| {
            let now = progress();
            if now != last {
                (last, since) = (now, Instant::now());
            }
            since.elapsed() > silence
        })
        .ok_or(last)
    }

    /// Polls until the process ends (`Some`) or `give_up` says so (`None`,
    /// after stopping it).
    fn wait_until(&mut self, mut give_up: impl FnMut() -> bool) -> Option<ExitStatus> {
        let child = self.0.as_mut().expect("running");
        loop {
            if let Some(status) = child.try_wait().expect("try_wait") {
                self.0 = None;
                return Some(status);
            }
            if give_up() {
                self.stop();
                return None;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// SIGTERM, then SIGKILL if it has not ended within 10 s: a launcher
    /// given the chance stops its fleet and removes the fleet's files.
    fn stop(&mut self) {
        let Some(mut child) = self.0.take() else {
            return;
        };
        kill(child.id(), libc::SIGTERM);
        let until = Instant::now() + Duration::from_secs(10);
        while child.try_wait().expect("try_wait").is_none() {
            if Instant::now() > until {
                let _ = child.kill();
                let _ = child.wait();
                return;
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

/// Starts one of the role binaries by hand (`world`, `planner`,
/// `monitor`: pass its `env!("CARGO_BIN_EXE_...")`), output discarded.
pub fn start_role(program: &str, args: &[&str]) -> Guard {
    Guard(Some(
        Command::new(program)
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start a role binary"),
    ))
}

/// Starts `fleet <args>` with output captured to files in `dir`.
pub fn start(args: &[&str], dir: &Path) -> Guard {
    start_with_limits("", args, dir)
}

/// [`start`] after the shell's `ulimit` flags `limits` (e.g. `-Sn 64`),
/// when not empty: the way a user's shell would start it.
pub fn start_with_limits(limits: &str, args: &[&str], dir: &Path) -> Guard {
    let stdout = std::fs::File::create(dir.join("fleet.stdout")).unwrap();
    let stderr = std::fs::File::create(dir.join("fleet.stderr")).unwrap();
    let mut command = if limits.is_empty() {
        Command::new(FLEET)
    } else {
        let mut sh = Command::new("sh");
        sh.arg("-c")
            .arg(format!("ulimit {limits} && exec \"$0\" \"$@\""))
            .arg(FLEET);
        sh
    };
    let child = command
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
    pub fn report(&self) -> Report {
        report_of(&self.out, &self.stderr)
    }

    /// trajectory.csv as text, to compare runs byte for byte.
    pub fn trajectory(&self) -> String {
        std::fs::read_to_string(RunDir::new(&self.out).file(shared::run_dir::TRAJECTORY)).unwrap()
    }

    /// trajectory.csv's rows, read through the contract (a torn or
    /// unreadable row fails the test).
    pub fn rows(&self) -> Vec<TrajectoryRow> {
        rows_of(&self.out)
    }

    pub fn pids(&self) -> Vec<u32> {
        pids_of(&self.out)
    }
}

/// A run directory's report; `context` goes into the panic message.
pub fn report_of(out: &Path, context: &str) -> Report {
    RunDir::new(out)
        .report()
        .unwrap_or_else(|e| panic!("{:#}\n{context}", anyhow::Error::from(e)))
}

/// A run directory's trajectory rows.
pub fn rows_of(out: &Path) -> Vec<TrajectoryRow> {
    RunDir::new(out)
        .trajectory()
        .unwrap_or_else(|e| panic!("{:#}", anyhow::Error::from(e)))
}

/// Every pid in a run directory's pids.json.
pub fn pids_of(out: &Path) -> Vec<u32> {
    RunDir::new(out).pids().expect("pids.json").all()
}

/// How long a run may go without writing a tick before it counts as hung.
/// A healthy fleet is never silent that long: start-up ends within the
/// fleet's own start-up timeout (20 s at 1024 robots), a lockstep tick
/// within its deadline (1 s), the shutdown within its grace periods (a few
/// seconds). Measured on warehouse-1024, the largest silence was 2.6 s
/// (start-up) in a 58 s run.
const SILENCE: Duration = Duration::from_secs(60);

/// The last line of a file, for a failure message.
fn last_line(path: &Path) -> String {
    let text = std::fs::read(path).unwrap_or_default();
    let text = String::from_utf8_lossy(&text);
    match text.trim_end().lines().next_back() {
        Some(line) => format!("last row {line:?}"),
        None => "no rows".into(),
    }
}

/// Runs `fleet run <scenario> --out <tmp>/run --fleet <name> --quiet <extra>`
/// to the end, however long that takes while it makes progress, and checks
/// that it left nothing behind.
pub fn run_fleet(test: &str, scenario: &str, extra: &[&str], tmp: &Path) -> Run {
    run_fleet_with_limits(test, "", scenario, extra, tmp)
}

/// [`run_fleet`] under the shell's `ulimit` flags `limits`.
pub fn run_fleet_with_limits(
    test: &str,
    limits: &str,
    scenario: &str,
    extra: &[&str],
    tmp: &Path,
) -> Run {
    let fleet = fleet_name(test);
    let out = tmp.join("run");
    let out_s = out.display().to_string();
    let mut args = vec![
        "run", scenario, "--out", &out_s, "--fleet", &fleet, "--quiet",
    ];
    args.extend_from_slice(extra);
    let mut guard = start_with_limits(limits, &args, tmp);
    let trajectory = RunDir::new(&out).file(shared::run_dir::TRAJECTORY);
    let waited = guard.wait_while_progressing(SILENCE, || {
        std::fs::metadata(&trajectory).map_or(0, |m| m.len())
    });
    let stderr = std::fs::read_to_string(tmp.join("fleet.stderr")).unwrap_or_default();
    let status = waited.unwrap_or_else(|bytes| {
        panic!(
            "fleet {fleet} wrote no tick for {SILENCE:?} (trajectory.csv: {bytes} bytes, {}); \
             stopped it. Its stderr:\n{stderr}",
            last_line(&trajectory)
        )
    });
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
    runtime::lifecycle::pid_alive(pid as i32)
}

/// Starts `fleet planner --fleet FLEET --robot ROBOT` by hand, its stdout
/// and stderr into `log`.
pub fn start_planner_by_hand(fleet: &str, robot: u32, log: &Path) -> Guard {
    let log = std::fs::File::create(log).unwrap();
    let robot = robot.to_string();
    Guard(Some(
        Command::new(FLEET)
            .args(["planner", "--fleet", fleet, "--robot", &robot])
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .unwrap(),
    ))
}

/// Files of this fleet's iceoryx2 prefix under /dev/shm and /tmp/iceoryx2.
pub fn leftovers(fleet: &str) -> Vec<PathBuf> {
    runtime::lifecycle::fleet_files(&shared::FleetName::new(fleet).expect("a fleet name"))
}

/// Whether `path` is iceoryx2's global management file of a fleet, the
/// one file that processes started by hand leave when they end cleanly.
fn is_management_file(path: &Path) -> bool {
    path.file_name()
        .is_some_and(|n| n.to_string_lossy().ends_with(".global_mgmt"))
}

/// Waits (up to 30 s) until [`leftovers`] finds files of the running
/// `fleet` besides its management file (its nodes', its services'), and
/// returns every file found. A test that checks nothing is left first shows
/// with this that the lookup finds a live fleet's files: a lookup that
/// found nothing would pass it otherwise.
pub fn wait_for_fleet_files(fleet: &str) -> Vec<PathBuf> {
    let until = Instant::now() + Duration::from_secs(30);
    loop {
        let files = leftovers(fleet);
        if files.iter().any(|f| !is_management_file(f)) {
            return files;
        }
        assert!(
            Instant::now() < until,
            "the lookup found no file of the running fleet {fleet} but {files:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Processes of `fleet` started by hand that all ended cleanly leave
/// exactly one file, iceoryx2's management file (a `fleet run` of the name,
/// or `reset_stale_fleet`, removes it): waits up to 3 s for the rest to go.
pub fn assert_only_management_file_left(fleet: &str) {
    let until = Instant::now() + Duration::from_secs(3);
    loop {
        let files = leftovers(fleet);
        if files.len() == 1 && is_management_file(&files[0]) {
            return;
        }
        assert!(
            Instant::now() < until,
            "fleet {fleet} left {files:?}, not its management file alone"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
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
    start_named_fleet(&fleet_name(test), scenario, extra, tmp)
}

/// [`start_fleet`] with a fleet name of the caller's own.
pub fn start_named_fleet(fleet: &str, scenario: &str, extra: &[&str], tmp: &Path) -> Background {
    let fleet = fleet.to_string();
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
    /// pids.json once it is there (it is written whole, by a rename).
    pub fn wait_for_pids(&self) -> Pids {
        wait_for_pids(&self.out, Duration::from_secs(30))
    }

    /// Waits until trajectory.csv has rows of tick `ticks`.
    pub fn wait_for_ticks(&self, ticks: u64) {
        wait_for_ticks(&self.out, ticks);
    }

    pub fn report(&self) -> Report {
        report_of(&self.out, "")
    }
}

/// pids.json of the run in `out`, once the launcher has written it
/// (waiting up to `timeout`).
pub fn wait_for_pids(out: &Path, timeout: Duration) -> Pids {
    let until = Instant::now() + timeout;
    loop {
        if let Ok(pids) = RunDir::new(out).pids() {
            return pids;
        }
        assert!(Instant::now() < until, "no pids.json in {}", out.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until the trajectory.csv in `out` has rows of tick `ticks`: the
/// world has got that far.
pub fn wait_for_ticks(out: &Path, ticks: u64) {
    let until = Instant::now() + Duration::from_secs(60);
    while newest_tick(out).is_none_or(|tick| tick < ticks) {
        assert!(
            Instant::now() < until,
            "the fleet did not reach tick {ticks}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The last tick trajectory.csv in `out` has rows of, if it has any. It
/// reads the file's last few kilobytes only: tests poll this every 20 ms,
/// and parsing the whole file of a 256-robot run each time took CPU from
/// the fleet whose late plans the test counts.
fn newest_tick(out: &Path) -> Option<u64> {
    use std::io::{Read, Seek, SeekFrom};
    let mut file = std::fs::File::open(RunDir::new(out).file(shared::run_dir::TRAJECTORY)).ok()?;
    let len = file.metadata().ok()?.len();
    file.seek(SeekFrom::Start(len.saturating_sub(4096))).ok()?;
    let mut tail = Vec::new();
    file.read_to_end(&mut tail).ok()?;
    // Rows are written whole, a tick at a time; the text after the last
    // newline may be a row still being written.
    let text = String::from_utf8_lossy(&tail);
    let whole = &text[..text.rfind('\n')?];
    let last_row = whole.rsplit('\n').next()?;
    last_row.split(',').next()?.parse().ok()
}

/// The last tick trajectory.csv in `out` has rows of (0 before the first).
pub fn last_tick(out: &Path) -> u64 {
    newest_tick(out).unwrap_or(0)
}

/// Waits until process `pid` has its handler for SIGINT and SIGTERM in
/// place (`SigCgt` in /proc): a signal sent before would kill it by the
/// default action, which is not what a test of its shutdown means.
pub fn wait_for_signal_handler(pid: u32) {
    let until = Instant::now() + Duration::from_secs(30);
    loop {
        let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
        let caught = status
            .lines()
            .find_map(|l| l.strip_prefix("SigCgt:"))
            .and_then(|m| u64::from_str_radix(m.trim(), 16).ok())
            .unwrap_or(0);
        let wanted = (1 << (libc::SIGINT - 1)) | (1 << (libc::SIGTERM - 1));
        if caught & wanted == wanted {
            return;
        }
        assert!(
            Instant::now() < until,
            "process {pid} never took its signals"
        );
        std::thread::sleep(Duration::from_millis(5));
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

/// The rows are whole ticks, 0 to the last, each with every one of
/// `robots` robots once and in order: no tick cut short, none repeated.
/// Returns the last tick.
pub fn assert_whole_ticks(rows: &[TrajectoryRow], robots: u32) -> u64 {
    assert!(!rows.is_empty(), "no rows");
    assert_eq!(rows.len() % robots as usize, 0, "a tick is cut short");
    for (k, tick) in rows.chunks(robots as usize).enumerate() {
        for (i, row) in tick.iter().enumerate() {
            assert_eq!(
                (row.tick, row.robot),
                (k as u64, i as u32),
                "row {} is not tick {k}, robot {i}",
                k * robots as usize + i
            );
        }
    }
    rows.last().unwrap().tick
}

/// Fails the test, saying why and what to do, when this machine's hard
/// limit on open files is too low for a fleet of `robots`: a test that
/// cannot run what it is for must not pass. (The fleet raises its soft
/// limit itself, up to the hard one, which only the machine's owner can.)
pub fn require_open_files_for(robots: usize) {
    let limits = std::fs::read_to_string("/proc/self/limits").unwrap();
    let hard = soft_and_hard(&limits).1;
    let need = runtime::open_files::needed(robots);
    assert!(
        hard >= need,
        "a fleet of {robots} robots needs {need} open files, but the hard limit here is \
         {hard}: raise it (`ulimit -Hn {need}` as root, or `nofile` in \
         /etc/security/limits.conf) and run the tests again"
    );
}

/// The soft and hard "Max open files" of a /proc/PID/limits text.
pub fn soft_and_hard(limits: &str) -> (u64, u64) {
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max open files"))
        .expect("a Max open files line");
    let mut values = line["Max open files".len()..]
        .split_whitespace()
        .map(|v| v.parse().unwrap_or(u64::MAX));
    (values.next().unwrap(), values.next().unwrap())
}

/// The README.
pub fn readme() -> String {
    std::fs::read_to_string(format!("{}/README.md", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// The commands of the ```sh blocks of the README section `heading`, one
/// per line, in their order.
pub fn commands_of(heading: &str) -> Vec<String> {
    let text = readme();
    let start = text
        .find(&format!("\n## {heading}\n"))
        .unwrap_or_else(|| panic!("the README has no section {heading}"));
    let rest = &text[start + heading.len() + 4..];
    let section = &rest[..rest.find("\n## ").unwrap_or(rest.len())];
    let mut out = Vec::new();
    for (k, block) in section.split("```").enumerate() {
        if k % 2 == 1 && block.starts_with("sh\n") {
            out.extend(
                block["sh\n".len()..]
                    .lines()
                    .map(str::trim)
                    .filter(|l| !l.is_empty() && !l.starts_with('#'))
                    .map(str::to_string),
            );
        }
    }
    out
}

/// A README command as this test runs it: the binary under test, and a
/// fleet name of its own.
pub fn as_run(command: &str, fleet: &str) -> String {
    command
        .replace("target/release/fleet", FLEET)
        .replace("--fleet demo", &format!("--fleet {fleet}"))
}
