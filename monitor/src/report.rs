//! `report.json`. Scripts read these keys: keep the names.

use serde::Serialize;

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Percentiles {
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Latency {
    /// World publish → planner receive.
    pub down: Percentiles,
    /// Planner compute.
    pub compute: Percentiles,
    /// Planner send → world receive.
    pub up: Percentiles,
    /// World publish → the tick's last plan received.
    pub round_trip: Percentiles,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RobotReport {
    pub id: u32,
    pub arrived_tick: Option<u64>,
    pub path_length: f64,
    pub straight_line: f64,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ContactEvent {
    pub tick: u64,
    /// "robot-robot" or "robot-obstacle".
    pub kind: &'static str,
    pub a: u32,
    pub b: u32,
    /// Centre-to-centre distance at onset.
    pub distance: f64,
}

/// One planner outage: killed (or first silent) at `killed_tick`, declared
/// lost by the world at `detected_tick`, back at `restarted_tick`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Outage {
    pub robot: u32,
    pub killed_tick: u64,
    pub detected_tick: u64,
    pub restarted_tick: Option<u64>,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Report {
    pub scenario: String,
    pub fleet: String,
    /// "finished", "aborted" or "world-lost".
    pub outcome: String,
    pub robots: usize,
    /// The last tick observed.
    pub ticks: u64,
    pub all_arrived: bool,
    pub arrived: usize,
    /// Contact episodes (bodies overlap), robot–robot plus robot–obstacle.
    pub collisions: u64,
    pub robot_collisions: u64,
    pub obstacle_collisions: u64,
    /// Episodes of a robot inside `robot_safety` of another or inside an
    /// obstacle's security radius.
    pub safety_intrusions: u64,
    /// Smallest centre-to-centre distance between two robots (null: one robot).
    pub min_robot_distance: Option<f64>,
    /// Smallest robot–robot surface-to-surface distance (negative: overlap).
    pub min_robot_clearance: Option<f64>,
    /// Smallest robot–obstacle surface-to-surface distance (null: no obstacle).
    pub min_obstacle_clearance: Option<f64>,
    /// Tick at which the last robot arrived (null unless all arrived).
    pub makespan_ticks: Option<u64>,
    pub per_robot: Vec<RobotReport>,
    pub plans_missing: u64,
    pub plans_rejected: u64,
    pub plans_late: u64,
    /// Episodes of a robot making no progress for a while far from its goal.
    pub stalls: u64,
    /// World states the monitor never saw (it fell behind); 0 in a sound run.
    pub ticks_unobserved: u64,
    pub latency_us: Latency,
    pub planner_outages: Vec<Outage>,
    /// The first contact events, for a person to look at.
    pub collision_events: Vec<ContactEvent>,
}
