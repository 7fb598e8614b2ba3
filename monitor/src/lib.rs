//! The monitor process: a passive observer of a fleet. Every tick it checks
//! the separation of every robot pair and robot–obstacle pair, arrival,
//! stalls and latency, and at the end it writes `report.json`. The run
//! directory's files and types are in [`shared::run_dir`].
//!
//! [`check`] holds the per-tick logic with no I/O; [`run`] the iceoryx2 loop.

pub mod check;
pub mod recording;
pub mod run;
pub mod topics;

pub use run::{run, MonitorArgs};
