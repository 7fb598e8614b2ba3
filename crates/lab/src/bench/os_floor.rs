//! The OS floor: what the machine itself charges for one tick of N
//! processes, with no iceoryx2. The bench process writes the tick's state
//! (as many bytes as a fleet's world state) into a shared memory file and
//! wakes each of N child processes through a pipe of its own; each child
//! reads the tick and its robot's slot from the shared state, burns the CPU
//! our planners needed (or none), and answers with 8 bytes on one pipe
//! shared by all. The round trip is the bench's write of the first wake-up
//! to its read of the last answer. Beside the iceoryx2 floor it says what
//! the iceoryx2 hops cost on top of the plainest wake-up there is, and
//! beside the fleet how far the fleet is from the machine.

use crate::bench::floor::{burn, FloorResult};
use anyhow::Context;
use launch::children::{self, ChildGuard};
use runtime::signals;
use shared::clock::monotonic_ns;
use shared::{RobotState, WorldHeader};
use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::{AsFd, AsRawFd, FromRawFd, OwnedFd};
use std::time::{Duration, Instant};

/// How long the first tick may take: every child starts in it.
const START: Duration = Duration::from_secs(20);

/// What one tick gets after the first.
const DEADLINE: Duration = Duration::from_secs(1);

/// The shared state: a header's worth of bytes, whose first word is the
/// tick, then one robot slot per child.
struct SharedState {
    file: File,
    map: *mut u8,
    len: usize,
}

impl SharedState {
    fn new(robots: usize) -> anyhow::Result<Self> {
        let len = std::mem::size_of::<WorldHeader>() + robots * std::mem::size_of::<RobotState>();
        // SAFETY: a plain syscall; the name is a NUL-terminated literal.
        let fd = unsafe { libc::memfd_create(c"fleet-os-floor".as_ptr(), libc::MFD_CLOEXEC) };
        anyhow::ensure!(
            fd >= 0,
            "os floor: memfd_create: {}",
            std::io::Error::last_os_error()
        );
        // SAFETY: `fd` was just opened and is owned by nothing else.
        let file = unsafe { File::from_raw_fd(fd) };
        file.set_len(len as u64)
            .context("os floor: sizing the state")?;
        let map = map(&file, len, libc::PROT_READ | libc::PROT_WRITE)?;
        Ok(Self { file, map, len })
    }

    /// Writes tick `tick`: the robots' slots (the bytes a world writes),
    /// then the tick word.
    fn publish(&mut self, tick: u64, robots: &[RobotState]) {
        let header = std::mem::size_of::<WorldHeader>();
        let bytes = std::mem::size_of_val(robots);
        assert!(header + bytes <= self.len);
        // SAFETY: both ranges lie inside the mapping (checked above), and
        // RobotState is plain old data.
        unsafe {
            std::ptr::copy_nonoverlapping(
                robots.as_ptr().cast::<u8>(),
                self.map.add(header),
                bytes,
            );
            std::ptr::write_volatile(self.map.cast::<u64>(), tick);
        }
    }
}

impl Drop for SharedState {
    fn drop(&mut self) {
        // SAFETY: the mapping made in `new`, unmapped once.
        unsafe { libc::munmap(self.map.cast(), self.len) };
    }
}

fn map(file: &File, len: usize, protection: i32) -> anyhow::Result<*mut u8> {
    // SAFETY: a fresh shared mapping of `len` bytes of `file`.
    let map = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            len,
            protection,
            libc::MAP_SHARED,
            file.as_raw_fd(),
            0,
        )
    };
    anyhow::ensure!(
        map != libc::MAP_FAILED,
        "os floor: mmap: {}",
        std::io::Error::last_os_error()
    );
    Ok(map.cast())
}

fn pipe() -> anyhow::Result<(File, File)> {
    let mut fds = [0; 2];
    // SAFETY: pipe2 writes two new descriptors into `fds`.
    let rc = unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) };
    anyhow::ensure!(
        rc == 0,
        "os floor: pipe: {}",
        std::io::Error::last_os_error()
    );
    // SAFETY: both were just opened and are owned by nothing else.
    Ok(unsafe { (File::from_raw_fd(fds[0]), File::from_raw_fd(fds[1])) })
}

/// Measures the OS floor for `robots` children over `ticks` ticks, each
/// burning `burn_ns` of CPU per answer. `Err(signal)` when a signal to
/// this process stopped it.
pub fn measure(robots: u32, ticks: u64, burn_ns: u64) -> anyhow::Result<Result<FloorResult, i32>> {
    let n = robots as usize;
    let mut state = SharedState::new(n)?;
    let slots: Vec<RobotState> = (0..robots)
        .map(|id| RobotState {
            id,
            ..RobotState::EMPTY
        })
        .collect();
    // Tick 0 is in the state before any child maps it.
    state.publish(0, &slots);
    let (mut answers, answer_end) = pipe()?;
    let mut wakes = Vec::with_capacity(n);
    let mut guards: Vec<ChildGuard> = Vec::with_capacity(n);
    for robot in 0..robots {
        let (wake_end, wake) = pipe()?;
        let args = [
            "--robot".to_string(),
            robot.to_string(),
            "--burn-ns".into(),
            burn_ns.to_string(),
        ];
        guards.push(children::start_with_descriptors(
            "os-floor-child",
            &args,
            OwnedFd::from(wake_end),
            answer_end.as_fd().try_clone_to_owned()?,
            state.file.as_fd(),
        )?);
        wakes.push(wake);
    }
    // Only the children hold the answer pipe's write end now: if they all
    // die, the bench reads end of file instead of waiting.
    drop(answer_end);
    let mut histogram = FloorResult::histogram()?;
    let mut answered = vec![false; n];
    let mut buffer = vec![0u8; 8 * n];
    let mut misses = 0u64;
    for tick in 0..=ticks {
        if let Some(signal) = signals::received() {
            return Ok(Err(signal));
        }
        let started = monotonic_ns();
        if tick > 0 {
            state.publish(tick, &slots);
        }
        for wake in &mut wakes {
            wake.write_all(&tick.to_le_bytes())
                .context("os floor: waking a child")?;
        }
        answered.iter_mut().for_each(|a| *a = false);
        let mut pending = n;
        let close = Instant::now() + if tick == 0 { START } else { DEADLINE };
        let mut partial = 0;
        while pending > 0 {
            let now = Instant::now();
            if now >= close {
                break;
            }
            if !readable(&answers, close - now)? {
                continue;
            }
            let got = answers
                .read(&mut buffer[partial..])
                .context("os floor: reading answers")?;
            anyhow::ensure!(got > 0, "os floor: every child is gone");
            let whole = (partial + got) / 8 * 8;
            for answer in buffer[..whole].chunks_exact(8) {
                let robot = u32::from_le_bytes(answer[..4].try_into().expect("4 bytes")) as usize;
                let of = u32::from_le_bytes(answer[4..].try_into().expect("4 bytes"));
                if robot < n && u64::from(of) == tick & 0xffff_ffff && !answered[robot] {
                    answered[robot] = true;
                    pending -= 1;
                }
            }
            buffer.copy_within(whole..partial + got, 0);
            partial = partial + got - whole;
        }
        if tick == 0 {
            if pending > 0 {
                let mut missing = Vec::new();
                for (i, g) in guards.iter_mut().enumerate().filter(|(i, _)| !answered[*i]) {
                    let state = match g.try_wait()? {
                        None => "running".to_string(),
                        Some(status) => status.to_string(),
                    };
                    missing.push(format!("{i} ({state})"));
                }
                anyhow::bail!(
                    "os floor: {pending} children did not answer the first tick: {}",
                    missing.join(", ")
                );
            }
            continue;
        }
        if pending == 0 {
            histogram.record(monotonic_ns().saturating_sub(started).max(1))?;
        } else {
            misses += pending as u64;
        }
    }
    // End of file on its wake pipe ends each child.
    drop(wakes);
    children::reap_together(guards.iter_mut(), Duration::from_secs(3))?;
    Ok(Ok(FloorResult::of(&histogram, misses)))
}

/// Whether `file` has bytes to read within `timeout` (false on a signal,
/// which the caller checks for).
fn readable(file: &File, timeout: Duration) -> anyhow::Result<bool> {
    let mut poll = libc::pollfd {
        fd: file.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    let ms = timeout.as_millis().clamp(1, i32::MAX as u128) as i32;
    // SAFETY: one valid pollfd.
    let rc = unsafe { libc::poll(&mut poll, 1, ms) };
    if rc < 0 {
        let e = std::io::Error::last_os_error();
        if e.kind() == std::io::ErrorKind::Interrupted {
            return Ok(false);
        }
        return Err(e).context("os floor: poll");
    }
    Ok(rc > 0)
}

/// `fleet os-floor-child`: one process of the OS floor.
#[derive(Debug, Clone, clap::Args)]
pub struct OsFloorChildArgs {
    #[arg(long)]
    pub robot: u32,
    /// Busy CPU time per answer, in nanoseconds.
    #[arg(long, default_value_t = 0)]
    pub burn_ns: u64,
}

/// Runs one child of the OS floor: wake-ups on stdin, the shared state on
/// descriptor 3, answers on stdout; ends at end of file on stdin.
pub fn child(args: OsFloorChildArgs) -> anyhow::Result<i32> {
    // SAFETY: the bench passes the shared state as descriptor 3, ours alone.
    let file = unsafe { File::from_raw_fd(3) };
    let len = file.metadata().context("os floor: the shared state")?.len() as usize;
    let slot = std::mem::size_of::<WorldHeader>()
        + args.robot as usize * std::mem::size_of::<RobotState>();
    anyhow::ensure!(
        slot + std::mem::size_of::<RobotState>() <= len,
        "os floor: no slot for robot {}",
        args.robot
    );
    let state = map(&file, len, libc::PROT_READ)?;
    let mut wake = std::io::stdin().lock();
    // Stdout itself is line-buffered: an answer with a newline byte in it
    // (robot 10's id, tick 10) would go out in two writes, which other
    // children's answers could come between. One write of 8 bytes to a
    // pipe is atomic.
    // SAFETY: descriptor 1 is ours, and nothing else in this process
    // writes to it.
    let mut answer = std::mem::ManuallyDrop::new(unsafe { File::from_raw_fd(1) });
    let mut tick = [0u8; 8];
    loop {
        match wake.read_exact(&mut tick) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                return Ok(runtime::exit::OK)
            }
            Err(e) => return Err(e).context("os floor: reading a wake-up"),
        }
        let woken = u64::from_le_bytes(tick);
        // SAFETY: both reads lie inside the mapping (checked above); the
        // bench wrote them before the wake-up that the pipe ordered.
        let (seen, me) = unsafe {
            (
                std::ptr::read_volatile(state.cast::<u64>()),
                std::ptr::read_volatile(state.add(slot).cast::<RobotState>()),
            )
        };
        anyhow::ensure!(
            seen == woken && me.id == args.robot,
            "os floor: the shared state is not the tick's"
        );
        burn(args.burn_ns);
        let mut out = [0u8; 8];
        out[..4].copy_from_slice(&args.robot.to_le_bytes());
        out[4..].copy_from_slice(&((woken & 0xffff_ffff) as u32).to_le_bytes());
        answer.write_all(&out).context("os floor: answering")?;
    }
}
