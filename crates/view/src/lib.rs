//! The fleet's viewers: a finished run's figures ([`plot`]) and replay
//! page ([`replay`]), and live views of a running fleet: [`top`] in the
//! terminal, [`foxglove_live`] in Foxglove (with the `foxglove` feature). They
//! read only a run directory (through `shared::run_dir`) or the world's
//! state stream, never a fleet's processes.

pub mod attach;
pub mod foxglove_live;
pub mod plot;
pub mod replay;
pub mod top;
