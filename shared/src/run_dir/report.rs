//! `report.json`: the monitor's account of a run. Scripts read these keys:
//! renaming a field here breaks the build of every reader, not a script.

use crate::world_state::Phase;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Why the report ends where it does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// The run is still going: the monitor writes the report now and then
    /// while it runs, so a crash of the monitor leaves what it had seen.
    Running,
    /// The world finished: every robot arrived or `max_ticks` was reached.
    Finished,
    /// A signal stopped the run (the world's or the monitor's own).
    Aborted,
    /// The world process disappeared without a last word.
    WorldLost,
    /// The monitor died before the end; the report is its last one, marked
    /// so by the launcher.
    MonitorLost,
}

impl Outcome {
    /// How a run ended, once the world's phase says it has (`None` while
    /// it runs).
    pub fn after(phase: Phase) -> Option<Self> {
        match phase {
            Phase::Running => None,
            Phase::Finished => Some(Self::Finished),
            Phase::Aborted => Some(Self::Aborted),
        }
    }

    /// The name in `report.json`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Running => "running",
            Self::Finished => "finished",
            Self::Aborted => "aborted",
            Self::WorldLost => "world-lost",
            Self::MonitorLost => "monitor-lost",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A latency distribution in microseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Percentiles {
    /// The median, µs.
    pub p50: f64,
    /// The 90th percentile, µs.
    pub p90: f64,
    /// The 99th percentile, µs.
    pub p99: f64,
    /// The 99.9th percentile, µs.
    pub p999: f64,
    /// The largest, µs.
    pub max: f64,
}

/// `latency_us`: one distribution per hop.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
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

/// One entry of `per_robot`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RobotReport {
    /// The robot's id.
    pub id: u32,
    /// The tick it first arrived at (null: it did not).
    pub arrived_tick: Option<u64>,
    /// Metres it travelled.
    pub path_length: f64,
    /// Metres from its start to its goal.
    pub straight_line: f64,
    /// This robot's share of the report's `plans_missing` (absent from
    /// older reports, as the two below: 0).
    #[serde(default)]
    pub plans_missing: u64,
    /// Its share of `plans_rejected`.
    #[serde(default)]
    pub plans_rejected: u64,
    /// Its share of `plans_late`.
    #[serde(default)]
    pub plans_late: u64,
    /// Ticks published while the world held its planner stopped (`--stop`).
    #[serde(default)]
    pub stopped_ticks: u64,
    /// World publish to this robot's accepted plan, µs, the mean over the
    /// ticks it had one (0 when it had none). A slow planner shows here.
    #[serde(default)]
    pub round_trip_mean_us: f64,
    /// The same, the largest.
    #[serde(default)]
    pub round_trip_max_us: f64,
    /// With `world.shuttle`: how many times it reached the end it was
    /// heading for (its first is `arrived_tick`); 0 otherwise.
    #[serde(default)]
    pub legs: u64,
    /// Steps it took after arriving, making way for other robots and
    /// coming back.
    #[serde(default)]
    pub make_way_moves: u64,
    /// Ticks it spent away from its goal (beyond the goal tolerance) after
    /// arriving.
    #[serde(default)]
    pub ticks_away: u64,
}

impl RobotReport {
    /// A robot's entry with no faults and no latency recorded.
    pub fn new(id: u32, arrived_tick: Option<u64>, path_length: f64, straight_line: f64) -> Self {
        Self {
            id,
            arrived_tick,
            path_length,
            straight_line,
            plans_missing: 0,
            plans_rejected: 0,
            plans_late: 0,
            stopped_ticks: 0,
            round_trip_mean_us: 0.0,
            round_trip_max_us: 0.0,
            legs: 0,
            make_way_moves: 0,
            ticks_away: 0,
        }
    }
}

/// What two bodies were when they touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum ContactKind {
    RobotRobot,
    RobotObstacle,
}

/// One entry of `collision_events`: the onset of a contact.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ContactEvent {
    /// The tick the contact began.
    pub tick: u64,
    /// `robot-robot` or `robot-obstacle`.
    pub kind: ContactKind,
    /// The robot.
    pub a: u32,
    /// The other robot, or the obstacle index.
    pub b: u32,
    /// Centre-to-centre distance at onset.
    pub distance: f64,
}

/// One planner outage: killed (or first silent) at `killed_tick`, declared
/// lost by the world at `detected_tick`, back at `restarted_tick`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Outage {
    /// The robot whose planner was lost.
    pub robot: u32,
    /// Where the robot's planner ran: `local`, or the joined host's name.
    #[serde(default = "local_host")]
    pub host: String,
    /// The tick before which it was killed (or first went silent).
    pub killed_tick: u64,
    /// The tick at which the world declared it lost.
    pub detected_tick: u64,
    /// The tick at which a new planner was back (null: never).
    pub restarted_tick: Option<u64>,
}

/// One hung planner (`--stop`): stopped by the world before
/// `stopped_tick`, continued before `continued_tick`, and taken back at
/// `answered_tick`, the first tick after that whose plan was accepted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PlannerStop {
    /// The robot whose planner was stopped.
    pub robot: u32,
    /// The tick before which the world stopped it (SIGSTOP).
    pub stopped_tick: u64,
    /// The tick before which it was continued (SIGCONT; null: never).
    pub continued_tick: Option<u64>,
    /// The first tick after that whose plan was accepted (null: none).
    pub answered_tick: Option<u64>,
}

/// The host of every planner of a fleet on one machine.
pub const LOCAL_HOST: &str = "local";

fn local_host() -> String {
    LOCAL_HOST.to_string()
}

/// One entry of `latency_by_host`: the latency of the robots planned on
/// one host (`round_trip` to the last of their plans each tick).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct HostLatency {
    /// `local`, or a joined host's name.
    pub host: String,
    /// The robots planned on it.
    pub robots: Vec<u32>,
    /// Their hops' distributions, as `latency_us`.
    pub latency_us: Latency,
}

/// The whole of `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Report {
    /// The scenario's name.
    pub scenario: String,
    /// The fleet's name.
    pub fleet: String,
    /// How the report ends: `running` (a checkpoint while the run goes on),
    /// `finished`, `aborted` (a signal), `world-lost` or `monitor-lost`.
    pub outcome: Outcome,
    /// Robots in the scenario.
    pub robots: usize,
    /// The last tick observed.
    pub ticks: u64,
    /// Whether every robot arrived.
    pub all_arrived: bool,
    /// Robots that arrived.
    pub arrived: usize,
    /// Contact episodes (bodies overlap), robot–robot plus robot–obstacle.
    pub collisions: u64,
    /// Robot–robot contact episodes.
    pub robot_collisions: u64,
    /// Robot–obstacle contact episodes.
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
    /// Each robot's account, by id.
    pub per_robot: Vec<RobotReport>,
    /// Plans that did not reach the world in time for their tick (the robot
    /// held).
    pub plans_missing: u64,
    /// Plans the world refused (not finite, a negative objective term, beyond
    /// the step, the wrong robot or tick); the robot held.
    pub plans_rejected: u64,
    /// Of the missing plans, those that came after their tick had closed.
    pub plans_late: u64,
    /// Episodes of a robot making no progress for a while far from its goal.
    pub stalls: u64,
    /// World states the monitor never saw (it fell behind); 0 in a sound run.
    pub ticks_unobserved: u64,
    /// Ticks per second of wall time, from the publish stamps of the first
    /// and last tick observed (0 with fewer than two). Absent from reports
    /// written before it was added, read as 0.
    #[serde(default)]
    pub ticks_per_s: f64,
    /// CLOCK_MONOTONIC ns at which tick 0 was published (null if unseen):
    /// a launcher that noted its own start gets the start-up time.
    #[serde(default)]
    pub tick0_publish_ns: Option<u64>,
    /// The hops of every plan accepted, µs: `down`, `compute`, `up`,
    /// `round_trip`.
    pub latency_us: Latency,
    /// With planners on joined hosts, `latency_us` per host (local first);
    /// empty for a fleet on one machine.
    #[serde(default)]
    pub latency_by_host: Vec<HostLatency>,
    /// Planners lost (killed, crashed), in order.
    pub planner_outages: Vec<Outage>,
    /// Planners the world held stopped (`--stop`), in order.
    #[serde(default)]
    pub planner_stops: Vec<PlannerStop>,
    /// The first contact events, for a person to look at.
    pub collision_events: Vec<ContactEvent>,
}

/// The top-level keys of `report.json`, in order. The README documents
/// each; a test checks this list against the struct and the README.
pub const REPORT_KEYS: [&str; 28] = [
    "scenario",
    "fleet",
    "outcome",
    "robots",
    "ticks",
    "all_arrived",
    "arrived",
    "collisions",
    "robot_collisions",
    "obstacle_collisions",
    "safety_intrusions",
    "min_robot_distance",
    "min_robot_clearance",
    "min_obstacle_clearance",
    "makespan_ticks",
    "per_robot",
    "plans_missing",
    "plans_rejected",
    "plans_late",
    "stalls",
    "ticks_unobserved",
    "ticks_per_s",
    "tick0_publish_ns",
    "latency_us",
    "latency_by_host",
    "planner_outages",
    "planner_stops",
    "collision_events",
];

impl Report {
    /// The report of a run of which nothing was seen.
    pub fn nothing_seen(scenario: &str, fleet: &str, outcome: Outcome) -> Self {
        Self {
            scenario: scenario.to_string(),
            fleet: fleet.to_string(),
            outcome,
            robots: 0,
            ticks: 0,
            all_arrived: false,
            arrived: 0,
            collisions: 0,
            robot_collisions: 0,
            obstacle_collisions: 0,
            safety_intrusions: 0,
            min_robot_distance: None,
            min_robot_clearance: None,
            min_obstacle_clearance: None,
            makespan_ticks: None,
            per_robot: Vec::new(),
            plans_missing: 0,
            plans_rejected: 0,
            plans_late: 0,
            stalls: 0,
            ticks_unobserved: 0,
            ticks_per_s: 0.0,
            tick0_publish_ns: None,
            latency_us: Latency::default(),
            latency_by_host: Vec::new(),
            planner_outages: Vec::new(),
            planner_stops: Vec::new(),
            collision_events: Vec::new(),
        }
    }

    /// Whether the run passed: every robot arrived and nothing collided.
    pub fn passed(&self) -> bool {
        self.all_arrived && self.collisions == 0
    }

    /// Smallest surface-to-surface distance to a robot or an obstacle.
    pub fn min_clearance(&self) -> Option<f64> {
        match (self.min_robot_clearance, self.min_obstacle_clearance) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
}
