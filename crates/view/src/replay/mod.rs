//! `fleet replay`: a run directory as one self-contained HTML page
//! ([`page`]), or a recording checked again by the monitor
//! ([`recording`]).

pub mod page;
pub mod recording;
