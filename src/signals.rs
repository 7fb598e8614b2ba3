//! The launcher's signal handling: it records which signal arrived, because
//! the exit code says which (130 for SIGINT, 143 for SIGTERM); the `ctrlc`
//! crate cannot tell the two apart. The launcher is the only owner of
//! signals in its process.

use std::sync::atomic::{AtomicI32, Ordering};

static RECEIVED: AtomicI32 = AtomicI32::new(0);

extern "C" fn record(signal: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    RECEIVED.store(signal, Ordering::SeqCst);
}

/// Installs the handler for SIGINT, SIGTERM and SIGHUP.
pub fn install() {
    for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: a zeroed sigaction with a valid handler and empty mask is
        // a valid argument; `record` is async-signal-safe.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = record as *const () as usize;
            libc::sigemptyset(&mut action.sa_mask);
            action.sa_flags = libc::SA_RESTART;
            libc::sigaction(signal, &action, std::ptr::null_mut());
        }
    }
}

/// The signal received so far, if any.
pub fn received() -> Option<i32> {
    match RECEIVED.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The conventional exit code for a signal: 128 + its number.
pub fn exit_code(signal: i32) -> i32 {
    match signal {
        libc::SIGTERM => shared::exit::TERMINATED,
        libc::SIGINT => shared::exit::INTERRUPTED,
        s => 128 + s,
    }
}
