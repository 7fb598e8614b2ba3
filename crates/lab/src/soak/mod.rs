//! `fleet soak`: one long real-time run with chaos on, watched from
//! outside. Every few seconds it samples the memory and open files of
//! every process of the fleet, the shared-memory files, the tick rate, the
//! round trip and the outages, writes `soak.csv` row by row, and at the end
//! says whether anything grew: `soak.json`, `soak.svg`, and a table.

pub mod args;
pub mod figure;
pub mod flows;
pub mod run;
pub mod sample;
pub mod verdict;

pub use args::SoakArgs;
pub use run::run;
