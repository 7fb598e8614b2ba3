//! How long the launcher waits on the processes it started, in one place
//! for everything that starts them.

use std::time::Duration;

/// How long processes get to exit on their own, once asked, before they
/// are killed.
pub const GRACE: Duration = Duration::from_millis(1500);

/// How often a supervisor looks at its processes (deaths, restarts due,
/// the world's end).
pub const LOOK: Duration = Duration::from_millis(20);

/// How long a `fleet run` started by another command (`fleet suite`,
/// `fleet bench`) may take to stop after a signal passed on to it before
/// it is killed. It stops within a second or two at any stage; killed, it
/// would leave its fleet's files behind.
pub const RUN_STOP: Duration = Duration::from_secs(10);
