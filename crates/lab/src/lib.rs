//! The experiment drivers: `fleet bench` (latency per fleet size beside
//! the transport's floor), `fleet suite` (the benchmark scenarios with
//! each planner), `fleet soak` (a long run watched for growth) and `fleet
//! gap` (how close each EABC step came to the best point). They reach a
//! fleet only through `fleet run`'s command line ([`launch::RunArgs`]) and
//! the run directory it leaves (`shared::run_dir`).

pub mod bench;
pub mod gap;
pub mod soak;
pub mod suite;
mod work_dir;
