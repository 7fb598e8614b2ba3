//! The world process: owns the truth. It loads a scenario, publishes one
//! world state per tick, collects one plan per robot, and moves the robots.
//!
//! [`sim`] is the deterministic simulation with no I/O; [`run`] is the
//! iceoryx2 loop around it.

pub mod kinematics;
pub mod run;
pub mod sim;
pub mod trajectory;

pub use run::{run, WorldArgs};
