//! Starting child processes: the one way `fleet run`, `fleet suite` and
//! `fleet bench` start the processes they supervise.
//!
//! Every child gets its own process group (a terminal's Ctrl-C reaches the
//! parent only, which then stops the children in order), is sent SIGTERM
//! by the kernel if its parent dies, even by SIGKILL (PDEATHSIG), and
//! starts with SIGINT/SIGTERM/SIGHUP blocked until its own handler is in
//! place (`runtime::signals`). A [`ChildGuard`] kills its child on drop
//! unless it was reaped, so no error path leaves a process running.

use anyhow::Context;
use std::os::fd::{AsRawFd, BorrowedFd, OwnedFd};
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// What to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Program {
    /// A role of the fleet (`world`, `planner`, `monitor`): the small role
    /// binary next to `fleet` when it was built (`cargo build` builds it),
    /// else `fleet <role>`, which does the same job. The role binary
    /// touches fewer pages than the whole launcher, which is most of a
    /// planner's resident set. Either way argv[0] is the role, so `ps`
    /// shows one `planner` per robot.
    Role(&'static str),
    /// A subcommand of `fleet` itself (`run`, `floor-publisher`, ...).
    Fleet(&'static str),
}

/// Where a child's output goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Output {
    /// The parent's stdout and stderr.
    Inherit,
    /// No stdout; stderr for errors only (unless `RUST_LOG` asks for more).
    Quiet,
    /// stdout and stderr into this file.
    Log(PathBuf),
    /// stdout into a pipe the parent reads; stderr inherited.
    Capture,
}

/// Starts `program` with `args`.
pub fn start(program: Program, args: &[String], output: Output) -> anyhow::Result<ChildGuard> {
    let exe = std::env::current_exe().context("cannot find the fleet executable")?;
    let (mut command, name) = match program {
        Program::Role(role) => {
            let sibling = exe.with_file_name(role);
            let mut c = if sibling.is_file() {
                Command::new(sibling)
            } else {
                let mut c = Command::new(&exe);
                c.arg(role);
                c
            };
            c.arg0(role);
            (c, role)
        }
        Program::Fleet(subcommand) => {
            let mut c = Command::new(&exe);
            c.arg(subcommand);
            (c, subcommand)
        }
    };
    command.args(args);
    direct_output(&mut command, &output)?;
    spawn(command, name, Stdio::null())
}

/// Starts `fleet <subcommand> <args>` with `stdin` and `stdout` as given
/// and `shared` as its descriptor 3 (stderr inherited): the plain OS
/// channels of `fleet bench`'s OS floor.
pub fn start_with_descriptors(
    subcommand: &'static str,
    args: &[String],
    stdin: OwnedFd,
    stdout: OwnedFd,
    shared: BorrowedFd<'_>,
) -> anyhow::Result<ChildGuard> {
    let exe = std::env::current_exe().context("cannot find the fleet executable")?;
    let mut command = Command::new(exe);
    command.arg(subcommand).args(args).stdout(stdout);
    let raw = shared.as_raw_fd();
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        command.pre_exec(move || {
            // dup2 leaves the copy open across exec; a descriptor that
            // already is 3 needs its close-on-exec flag cleared instead.
            let ok = if raw == 3 {
                libc::fcntl(3, libc::F_SETFD, 0) == 0
            } else {
                libc::dup2(raw, 3) == 3
            };
            if ok {
                Ok(())
            } else {
                Err(std::io::Error::last_os_error())
            }
        });
    }
    spawn(command, subcommand, Stdio::from(stdin))
}

/// Starts `fleet <subcommand> <args>` under `wrapper`, a command that execs
/// its arguments in place (`ip netns exec NS`), so the pid is still the
/// child's; an empty wrapper is [`start`].
pub fn start_under(
    wrapper: &[String],
    subcommand: &'static str,
    args: &[String],
    output: Output,
) -> anyhow::Result<ChildGuard> {
    let Some((first, rest)) = wrapper.split_first() else {
        return start(Program::Fleet(subcommand), args, output);
    };
    let exe = std::env::current_exe().context("cannot find the fleet executable")?;
    let mut command = Command::new(first);
    command.args(rest).arg(exe).arg(subcommand).args(args);
    direct_output(&mut command, &output)?;
    spawn(command, subcommand, Stdio::null())
}

fn direct_output(command: &mut Command, output: &Output) -> anyhow::Result<()> {
    match output {
        Output::Inherit => {}
        Output::Quiet => {
            command.stdout(Stdio::null());
            if std::env::var_os("RUST_LOG").is_none() {
                command.env("RUST_LOG", "error");
            }
        }
        Output::Log(path) => {
            let log = std::fs::File::create(path)
                .with_context(|| format!("cannot create {}", path.display()))?;
            command.stdout(log.try_clone()?).stderr(log);
        }
        Output::Capture => {
            command.stdout(Stdio::piped());
        }
    }
    Ok(())
}

/// Spawns `command` as a child of the fleet: `stdin`, its own process
/// group, PDEATHSIG, the fleet's signals blocked until its handler runs.
fn spawn(mut command: Command, name: &str, stdin: Stdio) -> anyhow::Result<ChildGuard> {
    command.stdin(stdin);
    let parent = std::process::id() as libc::pid_t;
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        command.pre_exec(move || {
            // First, so that a signal from here on waits for the child's
            // own handler.
            runtime::signals::block_in_child();
            libc::setpgid(0, 0);
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            // The parent may have died before the line above took effect.
            if libc::getppid() != parent {
                libc::_exit(runtime::exit::FAILED);
            }
            Ok(())
        });
    }
    let child = command
        .spawn()
        .with_context(|| format!("cannot start the {name} process"))?;
    Ok(ChildGuard {
        child,
        status: None,
    })
}

/// A child process, killed (by its pid, which cannot have been reused
/// while it is unreaped) on drop unless it has been reaped.
#[derive(Debug)]
pub struct ChildGuard {
    child: Child,
    status: Option<ExitStatus>,
}

impl ChildGuard {
    pub fn id(&self) -> u32 {
        self.child.id()
    }

    /// The child's stdout, for [`Output::Capture`].
    pub fn stdout(&mut self) -> Option<std::process::ChildStdout> {
        self.child.stdout.take()
    }

    /// Its exit status if it has ended (it is reaped then).
    pub fn try_wait(&mut self) -> anyhow::Result<Option<ExitStatus>> {
        if self.status.is_none() {
            self.status = self.child.try_wait().context("cannot wait for a child")?;
        }
        Ok(self.status)
    }

    /// Sends `signal` unless the child was reaped.
    pub fn signal(&mut self, signal: i32) -> anyhow::Result<()> {
        if self.try_wait()?.is_none() {
            // SAFETY: kill(2) on our unreaped child: its pid is still its own.
            unsafe { libc::kill(self.child.id() as libc::pid_t, signal) };
        }
        Ok(())
    }

    /// Waits up to `timeout`; None if it still runs.
    pub fn wait_for(&mut self, timeout: Duration) -> anyhow::Result<Option<ExitStatus>> {
        let until = Instant::now() + timeout;
        loop {
            if let Some(status) = self.try_wait()? {
                return Ok(Some(status));
            }
            if Instant::now() >= until {
                return Ok(None);
            }
            std::thread::sleep(POLL);
        }
    }

    /// Waits for it to end, however long that takes.
    pub fn wait(&mut self) -> anyhow::Result<ExitStatus> {
        if let Some(status) = self.status {
            return Ok(status);
        }
        let status = self.child.wait().context("cannot wait for a child")?;
        self.status = Some(status);
        Ok(status)
    }

    /// Waits up to `timeout`, or less if this process gets a signal
    /// ([`runtime::signals`]); None if it still runs.
    pub fn wait_unless_signalled(
        &mut self,
        timeout: Duration,
    ) -> anyhow::Result<Option<ExitStatus>> {
        let until = Instant::now() + timeout;
        loop {
            if let Some(status) = self.try_wait()? {
                return Ok(Some(status));
            }
            if Instant::now() >= until || runtime::signals::received().is_some() {
                return Ok(None);
            }
            std::thread::sleep(POLL);
        }
    }

    /// Waits for it to end. A signal to this process is passed on to it,
    /// once; if it has not ended `grace` after that, it is killed. Returns
    /// its status and the signal passed on, if any.
    pub fn wait_passing_signals(
        &mut self,
        grace: Duration,
    ) -> anyhow::Result<(ExitStatus, Option<i32>)> {
        loop {
            if let Some(status) = self.wait_unless_signalled(Duration::from_secs(3600))? {
                return Ok((status, runtime::signals::received()));
            }
            if let Some(signal) = runtime::signals::received() {
                self.signal(signal)?;
                let status = match self.wait_for(grace)? {
                    Some(status) => status,
                    None => self.kill()?,
                };
                return Ok((status, Some(signal)));
            }
        }
    }

    /// SIGKILL unless reaped, then reap.
    pub fn kill(&mut self) -> anyhow::Result<ExitStatus> {
        if let Some(status) = self.try_wait()? {
            return Ok(status);
        }
        let _ = self.child.kill();
        let status = self.child.wait().context("cannot reap a killed child")?;
        self.status = Some(status);
        Ok(status)
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        let _ = self.kill();
    }
}

/// How often waits look at their children.
pub const POLL: Duration = Duration::from_millis(5);

/// Waits for all `children` together, up to `timeout` in all (not each:
/// a hundred planners must not take minutes to stop), then kills those
/// still running. Returns how many had to be killed.
pub fn reap_together<'a>(
    children: impl IntoIterator<Item = &'a mut ChildGuard>,
    timeout: Duration,
) -> anyhow::Result<usize> {
    let mut children: Vec<&mut ChildGuard> = children.into_iter().collect();
    let until = Instant::now() + timeout;
    loop {
        let mut running = 0;
        for child in children.iter_mut() {
            if child.try_wait()?.is_none() {
                running += 1;
            }
        }
        if running == 0 {
            return Ok(0);
        }
        if Instant::now() >= until {
            break;
        }
        std::thread::sleep(POLL);
    }
    let mut killed = 0;
    for child in children.iter_mut() {
        if child.try_wait()?.is_none() {
            child.kill()?;
            killed += 1;
        }
    }
    Ok(killed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn alive(pid: u32) -> bool {
        runtime::lifecycle::pid_alive(pid as i32)
    }

    fn sh(script: &str, out: &std::path::Path) -> anyhow::Result<ChildGuard> {
        let mut command = Command::new("sh");
        command
            .args(["-c", script])
            .stdout(std::fs::File::create(out).unwrap());
        spawn(command, "sh", Stdio::null())
    }

    /// A child starts in its own process group with the fleet's signals
    /// blocked (its own handler unblocks them), and dies with its guard.
    /// `grep` reads its own status: a shell would reset the mask.
    #[test]
    fn children_start_apart_with_signals_blocked() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("status");
        let mut command = Command::new("grep");
        command
            .args(["-E", "^(SigBlk|NSpgid)", "/proc/self/status"])
            .stdout(std::fs::File::create(&out).unwrap());
        let mut guard = spawn(command, "grep", Stdio::null()).unwrap();
        let pid = guard.id();
        assert!(guard
            .wait_for(Duration::from_secs(10))
            .unwrap()
            .unwrap()
            .success());
        let text = std::fs::read_to_string(&out).unwrap();
        let field = |name: &str| {
            let line = text.lines().find(|l| l.starts_with(name)).unwrap();
            line.split_whitespace().last().unwrap().to_string()
        };
        let mask = u64::from_str_radix(&field("SigBlk"), 16).unwrap();
        for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            assert!(
                mask & (1 << (signal - 1)) != 0,
                "signal {signal} not blocked: {mask:x}"
            );
        }
        assert_eq!(field("NSpgid"), pid.to_string(), "its own process group");
        let mut sleeper = sh("exec sleep 30", &dir.path().join("s")).unwrap();
        let sleeping = sleeper.id();
        assert!(sleeper.try_wait().unwrap().is_none());
        drop(sleeper);
        assert!(!alive(sleeping), "the guard killed and reaped it");
    }

    /// When the second of two starts fails, the first child does not
    /// outlive the error: this is how `fleet run` never leaves a world
    /// running after its monitor failed to start.
    #[test]
    fn a_failed_start_takes_the_started_ones_down() {
        let dir = tempfile::tempdir().unwrap();
        let mut first = None;
        let mut both = || -> anyhow::Result<(ChildGuard, ChildGuard)> {
            let a = sh("exec sleep 30", &dir.path().join("a"))?;
            first = Some(a.id());
            let b = spawn(
                Command::new("/nonexistent/monitor"),
                "monitor",
                Stdio::null(),
            )?;
            Ok((a, b))
        };
        let e = both().unwrap_err();
        assert!(
            format!("{e:#}").contains("cannot start the monitor process"),
            "{e:#}"
        );
        assert!(!alive(first.unwrap()));
    }

    #[test]
    fn reaping_together_kills_the_stragglers() {
        let dir = tempfile::tempdir().unwrap();
        let mut quick = sh("exit 0", &dir.path().join("q")).unwrap();
        let mut slow = sh("exec sleep 30", &dir.path().join("s")).unwrap();
        // The quick one has ended before the reaping starts, however long
        // a loaded machine took to run it: only the straggler is killed.
        let until = Instant::now() + Duration::from_secs(30);
        while quick.try_wait().unwrap().is_none() {
            assert!(Instant::now() < until, "sh -c 'exit 0' did not end");
            std::thread::sleep(POLL);
        }
        let killed = reap_together([&mut quick, &mut slow], Duration::from_millis(300)).unwrap();
        assert_eq!(killed, 1);
        assert!(quick.try_wait().unwrap().unwrap().success());
        assert!(slow.try_wait().unwrap().is_some());
    }
}
