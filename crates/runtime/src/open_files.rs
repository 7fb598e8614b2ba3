//! The open-file limit a fleet needs, checked before anything starts.
//!
//! The world holds about eight descriptors per robot (the shared-memory
//! files of each robot's plan service and of its subscriber), measured:
//! 837 at 100 robots, 4038 at 500. With the common default soft limit of
//! 1024 it could not get past ~120 robots, and it would fail half-way
//! through making its services, with the planners already started.

use crate::exit::BadInput;

/// Descriptors per robot the world holds, rounded up from measurement.
const PER_ROBOT: u64 = 8;
/// What every process holds besides: its binary, logs, pipes, a WaitSet.
const BASE: u64 = 128;

/// Descriptors the world of a fleet of `robots` needs.
pub fn needed(robots: usize) -> u64 {
    PER_ROBOT * robots as u64 + BASE
}

/// Makes this process's soft limit on open files at least [`needed`] for
/// `robots` (children inherit it), raising it as far as the hard limit
/// allows. If even the hard limit is too low, says which limit to raise.
pub fn ensure_for(robots: usize) -> Result<(), BadInput> {
    let need = needed(robots);
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes the struct it is given, nothing else.
    if unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit) } != 0 {
        // Unknowable here: let the fleet try, as it would without a check.
        return Ok(());
    }
    if limit.rlim_cur >= need {
        return Ok(());
    }
    if limit.rlim_max < need {
        return Err(BadInput(format!(
            "a fleet of {robots} robots needs about {need} open files in its world process \
             ({PER_ROBOT} per robot), but this shell's hard limit is {}: raise it \
             (`ulimit -n {need}` as root, `LimitNOFILE={need}` for a systemd service, or \
             `nofile` in /etc/security/limits.conf), or run fewer robots",
            limit.rlim_max
        )));
    }
    // To what is needed, not to the hard limit: that may be unlimited,
    // which a soft limit may not be on every system.
    let raised = libc::rlimit {
        rlim_cur: need,
        rlim_max: limit.rlim_max,
    };
    // SAFETY: setrlimit reads the struct it is given, nothing else.
    if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &raised) } != 0 {
        return Err(BadInput(format!(
            "a fleet of {robots} robots needs about {need} open files, the soft limit is {} \
             and raising it failed ({}): run `ulimit -n {need}` first",
            limit.rlim_cur,
            std::io::Error::last_os_error()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_need_grows_with_the_fleet() {
        assert_eq!(needed(0), BASE);
        assert_eq!(needed(1024), 8 * 1024 + BASE);
    }
}
