//! What deadlock breaking reads at one tick, and what a rule decides.

use crate::deadlock::params::DeadlockParams;
use crate::safety::SafeRegion;
use nalgebra::Vector2;

/// A robot or obstacle as the world last saw it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MovingBody {
    pub position: Vector2<f64>,
    /// m/s; zero for a static obstacle or an arrived robot.
    pub velocity: Vector2<f64>,
    pub radius: f64,
}

/// A robot still moving, along one course it may keep ([`courses`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MovingRobot {
    pub course: MovingBody,
    /// Metres from the robot to its goal, as the snapshot has it; infinite
    /// for a robot that cannot give way ([`lost`]). Of two
    /// robots crossing, the one with farther to go stands on.
    pub to_go: f64,
}

/// What one robot's deadlock breaking reads at one tick.
#[derive(Clone, Copy, Debug)]
pub struct DeadlockInputs<'a> {
    pub tick: u64,
    pub position: Vector2<f64>,
    /// This robot's body radius.
    pub radius: f64,
    pub goal: Vector2<f64>,
    /// r, the step radius: the farthest the robot gets in one tick.
    pub step_radius: f64,
    /// Seconds per tick.
    pub dt: f64,
    /// Clearance kept beyond the bodies, metres (the safety layer's).
    pub margin: f64,
    /// Seconds ahead that the safety layer keeps a robot out of a moving
    /// obstacle's way (its horizon, [`crate::safety::obstacle_horizon`]).
    pub keep_out: f64,
    /// The other robots still moving: conflicts to keep right of, each
    /// once for each course it may keep ([`courses`]).
    pub robots: &'a [MovingRobot],
    /// Obstacles and robots that have arrived: they decide the side of a
    /// detour (far ones are ignored), and moving obstacles the right of
    /// way of two robots about as far from home (`give_way.rs`).
    pub bodies: &'a [MovingBody],
    /// This tick's safe region: a detour ends once the way is open.
    pub region: &'a SafeRegion,
    /// The rules' knobs.
    pub params: DeadlockParams,
}

/// Where a rule has the robot plan towards.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Aim {
    /// Straight at the goal.
    Goal,
    /// The goal direction turned by this many radians, positive to the left.
    Turn(f64),
}
