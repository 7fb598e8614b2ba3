//! World → planners and monitor: one sample per tick.
//!
//! The body is a fixed-capacity array so a planner reads it in place in
//! shared memory; only the first `robot_count` / `obstacle_count` entries are
//! meaningful. Everything a planner needs to plan is in the sample (including
//! the planner settings), so a planner started by hand needs nothing but the
//! fleet name and its robot id.

use iceoryx2::prelude::ZeroCopySend;

/// Largest fleet one world can carry. Bounds the payload (about 16 KiB).
pub const MAX_ROBOTS: usize = 128;
/// Largest number of obstacles in one scenario.
pub const MAX_OBSTACLES: usize = 64;

/// What the world is doing. Readers exit when it is not `Running`.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Running = 0,
    /// Every robot arrived or `max_ticks` was reached; this is the last sample.
    Finished = 1,
    /// The world was interrupted (Ctrl-C, SIGTERM); this is the last sample.
    Aborted = 2,
}

impl Phase {
    pub fn from_wire(raw: u32) -> Option<Self> {
        match raw {
            0 => Some(Self::Running),
            1 => Some(Self::Finished),
            2 => Some(Self::Aborted),
            _ => None,
        }
    }
}

/// What a robot is doing, as decided by the world.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotStatus {
    Moving = 0,
    /// Within `goal_tolerance` of its goal; stopped for good.
    Arrived = 1,
    /// Its plan for the last tick was missing or rejected; it stayed put.
    Holding = 2,
    /// Its planner process is dead; it brakes and holds until one rejoins.
    PlannerLost = 3,
}

impl RobotStatus {
    pub fn from_wire(raw: u32) -> Option<Self> {
        match raw {
            0 => Some(Self::Moving),
            1 => Some(Self::Arrived),
            2 => Some(Self::Holding),
            3 => Some(Self::PlannerLost),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Moving => "moving",
            Self::Arrived => "arrived",
            Self::Holding => "holding",
            Self::PlannerLost => "planner-lost",
        }
    }
}

/// The planning parameters of the scenario, carried in every sample so all
/// planners of a fleet plan with the same settings as the world validates.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct PlannerSettings {
    /// c1, c2, c3.
    pub weights: [f64; 3],
    /// drobot, centre to centre.
    pub robot_safety: f64,
    /// r, metres per tick.
    pub step_radius: f64,
    pub similarity_threshold: f64,
    pub similarity_distance: f64,
    pub population: u32,
    pub min_population: u32,
    pub max_population: u32,
    pub generations: u32,
    pub seed: u64,
    /// Seconds per tick (a moving obstacle travels `|velocity| * dt`).
    pub dt: f64,
    /// Clearance the safety layer keeps beyond the bodies, metres.
    pub safety_margin: f64,
    /// ORCA's time horizon, seconds.
    pub orca_time_horizon: f64,
    /// Seconds a robot may need to turn around before it can drive away
    /// (pi / max_turn_rate for the unicycle, 0 for point kinematics).
    pub turn_around: f64,
    /// A [`PlannerAlgorithm`].
    pub algorithm: u32,
    /// A [`SafetyLayer`].
    pub safety: u32,
}

/// The decision a planner makes, on the wire.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlannerAlgorithm {
    Eabc = 0,
    Orca = 1,
}

impl PlannerAlgorithm {
    pub fn from_wire(raw: u32) -> Option<Self> {
        match raw {
            0 => Some(Self::Eabc),
            1 => Some(Self::Orca),
            _ => None,
        }
    }
}

/// The EABC planner's safety layer, on the wire.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SafetyLayer {
    None = 0,
    Bvc = 1,
}

impl SafetyLayer {
    pub fn from_wire(raw: u32) -> Option<Self> {
        match raw {
            0 => Some(Self::None),
            1 => Some(Self::Bvc),
            _ => None,
        }
    }
}

/// Per-sample metadata, in the iceoryx2 user header.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct WorldHeader {
    pub tick: u64,
    /// Simulated seconds since tick 0.
    pub sim_time: f64,
    /// CLOCK_MONOTONIC ns just before the sample was sent.
    pub publish_ns: u64,
    /// A [`Phase`].
    pub phase: u32,
    pub robot_count: u32,
    pub obstacle_count: u32,
    pub _reserved: u32,
    pub planner: PlannerSettings,
    /// Cumulative counts since tick 0, so a late reader still gets totals.
    /// Plans not in by the tick's deadline (the robot held).
    pub plans_missing: u64,
    /// Plans refused: not finite, beyond the step radius, wrong robot id,
    /// or answering a tick other than the open one.
    pub plans_rejected: u64,
    /// Of the rejected, those that answered an already closed tick.
    pub plans_late: u64,
    /// CLOCK_MONOTONIC ns from publishing the previous tick to receiving its
    /// last plan; 0 when no plan was expected.
    pub previous_round_trip_ns: u64,
}

/// One robot as the world sees it at this tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct RobotState {
    pub id: u32,
    /// A [`RobotStatus`].
    pub status: u32,
    pub position: [f64; 2],
    pub heading: f64,
    pub velocity: [f64; 2],
    pub goal: [f64; 2],
    pub radius: f64,
    /// Hop timestamps of the plan accepted for the previous tick (0 if none):
    /// planner receive, planner compute end, planner send, world receive.
    pub plan_receive_ns: u64,
    pub plan_compute_end_ns: u64,
    pub plan_send_ns: u64,
    pub plan_arrival_ns: u64,
    /// The objective at the target of the previous tick's plan (NaN if none).
    pub plan_terms: [f64; 4],
    /// The current or last planner outage: the tick its planner was killed
    /// (by schedule; for a death the world did not cause, the first tick
    /// without a plan) and the tick the world declared it lost. [`NO_TICK`]
    /// when there was none.
    pub killed_tick: u64,
    pub lost_tick: u64,
}

/// "No tick" in tick fields.
pub const NO_TICK: u64 = u64::MAX;

/// One obstacle at this tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct ObstacleState {
    pub center: [f64; 2],
    /// Body radius.
    pub radius: f64,
    /// dobs: centre to security boundary.
    pub safety: f64,
    pub velocity: [f64; 2],
    /// Seconds for which it keeps `velocity`: the time to its next waypoint,
    /// infinite for one in a straight line or standing still. Planners
    /// read a NaN or negative time as no course known.
    pub course_time: f64,
}

/// The payload of a world-state sample.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
pub struct WorldBody {
    pub robots: [RobotState; MAX_ROBOTS],
    pub obstacles: [ObstacleState; MAX_OBSTACLES],
}

impl RobotState {
    pub const EMPTY: Self = Self {
        id: 0,
        status: RobotStatus::Moving as u32,
        position: [0.0; 2],
        heading: 0.0,
        velocity: [0.0; 2],
        goal: [0.0; 2],
        radius: 0.0,
        plan_receive_ns: 0,
        plan_compute_end_ns: 0,
        plan_send_ns: 0,
        plan_arrival_ns: 0,
        plan_terms: [f64::NAN; 4],
        killed_tick: NO_TICK,
        lost_tick: NO_TICK,
    };
}

impl ObstacleState {
    pub const EMPTY: Self = Self {
        center: [0.0; 2],
        radius: 0.0,
        safety: 0.0,
        velocity: [0.0; 2],
        course_time: 0.0,
    };
}

impl WorldBody {
    pub const EMPTY: Self = Self {
        robots: [RobotState::EMPTY; MAX_ROBOTS],
        obstacles: [ObstacleState::EMPTY; MAX_OBSTACLES],
    };
}

/// Why a world-state sample from another process was not trusted.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WorldStateCheckError {
    /// The counts exceed the payload's capacity.
    #[error("world state claims {robots} robots / {obstacles} obstacles, capacity is {MAX_ROBOTS} / {MAX_OBSTACLES}")]
    CountsOutOfRange { robots: u32, obstacles: u32 },
    /// The phase field holds no known phase.
    #[error("world state has unknown phase {0}")]
    UnknownPhase(u32),
}

impl WorldHeader {
    /// Checks what a reader must rely on before indexing the body.
    pub fn check(&self) -> Result<Phase, WorldStateCheckError> {
        if self.robot_count as usize > MAX_ROBOTS || self.obstacle_count as usize > MAX_OBSTACLES {
            return Err(WorldStateCheckError::CountsOutOfRange {
                robots: self.robot_count,
                obstacles: self.obstacle_count,
            });
        }
        Phase::from_wire(self.phase).ok_or(WorldStateCheckError::UnknownPhase(self.phase))
    }
}

impl WorldBody {
    pub fn robots(&self, header: &WorldHeader) -> &[RobotState] {
        &self.robots[..(header.robot_count as usize).min(MAX_ROBOTS)]
    }

    pub fn obstacles(&self, header: &WorldHeader) -> &[ObstacleState] {
        &self.obstacles[..(header.obstacle_count as usize).min(MAX_OBSTACLES)]
    }
}
