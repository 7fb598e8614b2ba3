//! The end-to-end tests: real `fleet` processes, real iceoryx2 shared
//! memory, real signals, each test in a fleet name and a temporary
//! directory of its own, leaving nothing behind. One test binary for them,
//! so that they pay one link and run side by side (four at a time:
//! .cargo/config.toml). The 1024-robot test and the optional features'
//! tests (`remote`, `browser`) are binaries of their own.

#[path = "../common/mod.rs"]
mod common;

mod architecture;
mod commands;
mod docs;
mod faults;
mod fleet;
mod outages;
mod readme;
mod replay;
mod safety;
mod scale;
mod suite;
mod top;
mod validate;
