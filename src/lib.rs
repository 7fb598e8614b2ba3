//! The `fleet` launcher: starts a whole fleet on one machine (one world, one
//! planner process per robot, one monitor), supervises it and reports.
//! Each role can also run on its own: `fleet world`, `fleet planner`, ...

pub mod bench;
pub mod children;
pub mod cli;
pub mod gap;
pub mod launch;
pub mod plot;
pub mod recorded;
#[cfg(feature = "remote")]
pub mod remote;
pub mod replay;
pub mod soak;
pub mod suite;
pub mod summary;
pub mod top;
pub mod watch;
pub mod work_dir;
