//! The cross-process contract of the fleet.
//!
//! Everything that crosses a process boundary is defined here and nowhere
//! else: the zero-copy payloads (one file per message flow), the iceoryx2
//! service names and their sizing, the scenario schema, and the seed
//! derivation that makes planners reproducible across restarts.

pub mod args;
pub mod clock;
pub mod exit;
pub mod faults;
pub mod grid;
pub mod lifecycle;
pub mod logging;
pub mod open_files;

pub mod plan;
pub mod process;
pub mod remote;
pub mod run_dir;
pub mod scenario;
pub mod seed;
pub mod services;
pub mod signals;
pub mod world_state;

pub use plan::Plan;
pub use services::{FleetName, FleetNameError};
pub use world_state::{
    ObstacleState, Phase, PlannerAlgorithm, PlannerSettings, RobotState, RobotStatus, SafetyLayer,
    WorldHeader, WorldView, MAX_OBSTACLES, MAX_ROBOTS, NO_TICK,
};
