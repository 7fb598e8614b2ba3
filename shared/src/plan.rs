//! Planner → world: one sample per robot per tick, on the robot's own service.

use iceoryx2::prelude::ZeroCopySend;

/// A planner's answer to one world-state tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct Plan {
    pub robot_id: u32,
    /// 1 + the id of an arrived robot in this robot's way that it asks to
    /// make way, else 0.
    pub asks_way_of: u32,
    /// The world-state tick this plan answers.
    pub tick: u64,
    /// The next reference point, within `step_radius` of the robot.
    pub target: [f64; 2],
    /// g, g1, g2, g3 at the target.
    pub g: f64,
    pub g1: f64,
    pub g2: f64,
    pub g3: f64,
    /// Objective evaluations the optimiser used.
    pub evaluations: u64,
    /// CLOCK_MONOTONIC ns: world state received, planning finished, plan sent.
    pub receive_ns: u64,
    pub compute_end_ns: u64,
    pub send_ns: u64,
    pub compute_ns: u64,
}

impl Plan {
    /// A plan for `robot` at `tick` to `target`, every term and stamp 0:
    /// the caller fills in what it measures.
    pub fn to(robot_id: u32, tick: u64, target: [f64; 2]) -> Self {
        Self {
            robot_id,
            asks_way_of: 0,
            tick,
            target,
            g: 0.0,
            g1: 0.0,
            g2: 0.0,
            g3: 0.0,
            evaluations: 0,
            receive_ns: 0,
            compute_end_ns: 0,
            send_ns: 0,
            compute_ns: 0,
        }
    }
}
