//! The world process: owns the truth. It loads a scenario, publishes one
//! world state per tick, collects one plan per robot, and moves the robots.
//!
//! [`sim`] is the deterministic simulation with no I/O; [`run`] is the loop
//! around it, over [`ports`] (the fleet's services), [`collect`] (one
//! tick's plans), [`schedule`] (kills and restarts on a schedule) and
//! [`reaper`] (what dead planners left, removed off the tick path).

pub mod collect;
pub mod kinematics;
pub mod ports;
pub mod reaper;
pub mod run;
pub mod schedule;
pub mod sim;

pub use run::{run, WorldArgs};
