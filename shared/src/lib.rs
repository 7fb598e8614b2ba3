//! The cross-process contract of the fleet.
//!
//! Everything that crosses a process boundary is defined here and nowhere
//! else: the zero-copy payloads (one file per message flow), the iceoryx2
//! service names and their sizing, the scenario schema, the files of a run
//! directory, the command-line values one process hands another, and the
//! seed derivation that makes planners reproducible across restarts. How a
//! process lives (signals, logging, exit codes) is the `runtime` crate's.

pub mod args;
pub mod clock;
pub mod faults;
pub mod grid;
pub mod plan;
pub mod remote;
pub mod run_dir;
pub mod scenario;
pub mod seed;
pub mod services;
pub mod world_state;

pub use plan::Plan;
pub use services::{FleetName, FleetNameError};
pub use world_state::{
    ObstacleState, Phase, PlannerAlgorithm, PlannerSettings, RobotState, RobotStatus, SafetyLayer,
    WorldHeader, WorldView, MAX_OBSTACLES, MAX_ROBOTS, NO_TICK,
};
