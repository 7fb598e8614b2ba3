//! What every process of the fleet shares besides the wire contract
//! (`shared`): taking the signals, logging and the panic hook, exit codes,
//! the open-file limit, and a fleet's life as seen from outside its
//! processes (claiming a name, clearing a crashed fleet, finding its live
//! processes).

pub mod exit;
pub mod lifecycle;
pub mod logging;
pub mod open_files;
pub mod process;
pub mod signals;
