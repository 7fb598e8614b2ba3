//! Starting and supervising a fleet: `fleet run` (a world, one planner
//! process per robot and a monitor on this machine) and `fleet join`
//! (planners on this host for a fleet whose world runs on another). Every
//! child process is started the one way [`children`] does it.

pub mod args;
pub mod children;
pub mod features;
mod fleet;
#[cfg(feature = "remote")]
pub mod join;
mod plan;
pub mod restarts;
pub mod run;
mod summary;
pub mod timing;
mod watch;

pub use args::{PlannerFault, RunArgs};
pub use plan::default_out_dir;
pub use run::{run, RunEnd};
