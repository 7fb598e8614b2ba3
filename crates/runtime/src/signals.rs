//! Signals, owned by this project in every process (launcher, world,
//! planner, monitor, bench helpers), never by iceoryx2 or `ctrlc`.
//!
//! Why our own `sigaction` handler: the exit code must say which signal
//! ended a process (130 for SIGINT, 143 for SIGTERM), which `ctrlc`
//! cannot tell apart, and iceoryx2's handler folds both into one
//! "termination request" that is cleared when read.
//!
//! Why a pipe: a signal that lands between a process checking
//! [`received`] and entering its WaitSet's wait would otherwise go unseen
//! until the next event or timer. The handler writes a byte to a pipe whose
//! read end is attached to every WaitSet ([`attach`]), so the wait returns
//! at once. The pipe stays readable once written: every later wait returns
//! at once too, which is what a process on its way out wants.
//!
//! Why children start with the signals blocked: the launcher blocks them
//! between fork and exec ([`block_in_child`]) and [`install`] unblocks
//! them once the handler is in place, so a SIGTERM sent the moment a child
//! starts waits for the handler instead of killing the process half-way
//! through making its iceoryx2 node.

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetAttachmentError;
use shared::services::Ipc;
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::OnceLock;

/// The signals that end a process of the fleet.
const HANDLED: [libc::c_int; 3] = [libc::SIGINT, libc::SIGTERM, libc::SIGHUP];

/// The other signals iceoryx2's handler catches (and then only records,
/// which in this project nothing reads): given back their default, so
/// Ctrl-Z, Ctrl-\ and SIGUSR1 do what they do in any program.
const GIVEN_BACK: [libc::c_int; 11] = [
    libc::SIGCONT,
    libc::SIGABRT,
    libc::SIGQUIT,
    libc::SIGTSTP,
    libc::SIGTTIN,
    libc::SIGTTOU,
    libc::SIGUSR1,
    libc::SIGUSR2,
    libc::SIGPROF,
    libc::SIGURG,
    libc::SIGVTALRM,
];

/// The first handled signal received, 0 while none.
static RECEIVED: AtomicI32 = AtomicI32::new(0);
/// The write end of the wake-up pipe, -1 before [`install`].
static WAKE_WRITE: AtomicI32 = AtomicI32::new(-1);
static WAKE: OnceLock<Wake> = OnceLock::new();

extern "C" fn record(signal: libc::c_int) {
    // Only atomics and write(2): all async-signal-safe. The first signal
    // decides the exit code; a second Ctrl-C does not turn 130 into 143.
    let _ = RECEIVED.compare_exchange(0, signal, Ordering::SeqCst, Ordering::SeqCst);
    let fd = WAKE_WRITE.load(Ordering::SeqCst);
    if fd >= 0 {
        // SAFETY: errno is this thread's; it is put back as it was, so
        // the code the signal interrupted never sees the write's errno.
        unsafe {
            let errno = libc::__errno_location();
            let saved = *errno;
            let byte = 1u8;
            // A full pipe (EAGAIN) is fine: it is readable already.
            libc::write(fd, (&byte as *const u8).cast(), 1);
            *errno = saved;
        }
    }
}

/// The read end of the wake-up pipe, as something a WaitSet can watch.
#[derive(Debug)]
pub struct Wake(FileDescriptor);

impl FileDescriptorBased for Wake {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.0
    }
}

impl SynchronousMultiplexing for Wake {}

fn sigset(signals: &[libc::c_int]) -> libc::sigset_t {
    // SAFETY: sigemptyset/sigaddset initialise and fill a local sigset_t.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for &s in signals {
            libc::sigaddset(&mut set, s);
        }
        set
    }
}

/// Installs the handler for SIGINT, SIGTERM and SIGHUP, then unblocks
/// them. Call it first thing in `main`, before any iceoryx2 call.
/// Idempotent.
pub fn install() {
    if WAKE.get().is_some() {
        return;
    }
    // iceoryx2 installs its own handlers the first time anything asks for
    // its signal handler (zeroing a new shared-memory segment does), and
    // never again. Make that happen now, so that ours, installed next, and
    // the defaults given back are what stays.
    let _ = iceoryx2_bb_posix::signal::SignalHandler::last_signal();
    for signal in GIVEN_BACK {
        // SAFETY: restoring a signal's default disposition.
        unsafe { libc::signal(signal, libc::SIG_DFL) };
    }
    let mut fds = [-1; 2];
    // SAFETY: pipe2 writes two descriptors into `fds`.
    let piped = unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_NONBLOCK | libc::O_CLOEXEC) };
    assert_eq!(piped, 0, "cannot create the signal pipe");
    WAKE_WRITE.store(fds[1], Ordering::SeqCst);
    let read_end = FileDescriptor::non_owning_new(fds[0]).expect("pipe2 gave a valid descriptor");
    let _ = WAKE.set(Wake(read_end));
    for signal in HANDLED {
        // SAFETY: a zeroed sigaction with a valid handler and an empty mask
        // is a valid argument; `record` is async-signal-safe.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = record as *const () as usize;
            libc::sigemptyset(&mut action.sa_mask);
            action.sa_flags = libc::SA_RESTART;
            libc::sigaction(signal, &action, std::ptr::null_mut());
        }
    }
    let set = sigset(&HANDLED);
    // SAFETY: a valid, initialised sigset_t.
    unsafe { libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut()) };
}

/// For `pre_exec` (between fork and exec: async-signal-safe calls only):
/// blocks the handled signals, so they stay pending in the child until its
/// [`install`] is ready for them.
pub fn block_in_child() {
    let set = sigset(&HANDLED);
    // SAFETY: sigprocmask with a valid set; async-signal-safe.
    unsafe { libc::sigprocmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) };
}

/// The signal received so far, if any.
pub fn received() -> Option<i32> {
    match RECEIVED.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The conventional exit code for a signal: 128 + its number
/// (130 for SIGINT, 143 for SIGTERM).
pub fn exit_code(signal: i32) -> i32 {
    128 + signal
}

/// The exit code of a process stopping because of the signal it received
/// (the interrupted code if, oddly, none did).
pub fn stop_code() -> i32 {
    received().map_or(exit_code(libc::SIGINT), exit_code)
}

/// Sleeps for `pause`, or less if a signal comes (its wake-up ends the
/// wait): for loops that poll, so that they still stop at once.
pub fn sleep(pause: std::time::Duration) {
    let Some(wake) = WAKE.get() else {
        std::thread::sleep(pause);
        return;
    };
    // SAFETY: only read here, never closed: the descriptor lives as long
    // as the process (WAKE is never dropped).
    let mut fd = libc::pollfd {
        fd: unsafe { wake.0.native_handle() },
        events: libc::POLLIN,
        revents: 0,
    };
    let ms = pause.as_millis().min(i32::MAX as u128) as i32;
    // SAFETY: poll reads and writes the one pollfd it is given. The pipe
    // is never drained here: once readable it stays so, and every later
    // sleep returns at once, as it should with a signal pending.
    unsafe {
        libc::poll(&mut fd, 1, ms);
    }
}

/// Attaches the signal wake-up to `waitset`; keep the guard as long as the
/// WaitSet waits. Panics if [`install`] was not called: that is a bug.
pub fn attach(
    waitset: &WaitSet<Ipc>,
) -> Result<WaitSetGuard<'_, 'static, Ipc>, WaitSetAttachmentError> {
    let wake = WAKE
        .get()
        .expect("signals::install() runs first thing in main");
    waitset.attach_notification(wake)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes_are_128_plus_the_signal() {
        assert_eq!(exit_code(libc::SIGINT), crate::exit::INTERRUPTED);
        assert_eq!(exit_code(libc::SIGTERM), crate::exit::TERMINATED);
    }
}
