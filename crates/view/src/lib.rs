//! The fleet's viewers: a finished run's figures ([`plot`]) and replay
//! page ([`replay`]), and a live view of a running fleet ([`top`]). They
//! read only a run directory (through `shared::run_dir`) or the world's
//! state stream, never a fleet's processes.

pub mod attach;
pub mod plot;
pub mod replay;
pub mod top;
