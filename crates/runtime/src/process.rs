//! What every binary of the fleet does first, in this order.

/// Takes the signals ([`crate::signals`]) before anything else can, then
/// sets up logging and the panic hook for `role` and quiets iceoryx2.
pub fn init(role: &'static str) {
    crate::signals::install();
    crate::logging::init(role);
    shared::services::quiet_iceoryx2_logs();
}

/// Puts the calling thread in SCHED_IDLE: a CPU runs it only when nothing
/// else wants that CPU, so work that must not delay the fleet (a live
/// view, clean-up after a dead process) waits for idle time instead of
/// taking it from planners mid-tick. Threads it makes later inherit the
/// class. Unprivileged.
pub fn enter_idle_class() -> std::io::Result<()> {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: sched_setscheduler reads the one sched_param given; pid 0 is
    // the calling thread.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}
