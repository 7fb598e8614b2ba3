//! World → planners and monitor: one sample per tick.
//!
//! A sample is a [`WorldHeader`] and a slice of 8-byte words, sized when the
//! fleet starts from its scenario ([`Layout::capacity`]). The words hold, in
//! this order: the robots ([`RobotState`]), the obstacles
//! ([`ObstacleState`]), and a grid of each ([`crate::grid`]) so that a
//! reader finds what is near a point without reading the rest. A planner
//! reads it in place in shared memory through a [`WorldView`], which checks
//! everything it relies on before it hands out a slice. Everything a
//! planner needs to plan is in the sample (including the planner settings),
//! so a planner started by hand needs nothing but the fleet name and its
//! robot id.

use crate::grid::{GridError, GridRef, GridShape};
use iceoryx2::prelude::ZeroCopySend;

/// Largest fleet one world can carry: a scenario with more is refused.
pub const MAX_ROBOTS: usize = 4096;
/// Largest number of obstacles in one scenario.
pub const MAX_OBSTACLES: usize = 1024;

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

    /// The phase [`Self::name`] names.
    pub fn from_name(name: &str) -> Option<Self> {
        [Self::Running, Self::Finished, Self::Aborted]
            .into_iter()
            .find(|p| p.name() == name)
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Running => "running",
            Self::Finished => "finished",
            Self::Aborted => "aborted",
        }
    }
}

/// What a robot is doing, as decided by the world.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotStatus {
    Moving = 0,
    /// Came within `goal_tolerance` of its goal; it stands there, unless
    /// asked to make way (then it steps aside and back, still arrived).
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

    /// The status [`Self::name`] names.
    pub fn from_name(name: &str) -> Option<Self> {
        [
            Self::Moving,
            Self::Arrived,
            Self::Holding,
            Self::PlannerLost,
        ]
        .into_iter()
        .find(|s| s.name() == name)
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
    /// Deadlock breaking's knobs.
    pub deadlock: DeadlockSettings,
}

/// Deadlock breaking's knobs on the wire: the scenario's
/// `[planner.deadlock]` (`scenario::DeadlockConfig` says what each is for), in its
/// units.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct DeadlockSettings {
    pub progress_fraction: f64,
    /// Degrees.
    pub detour_degrees: f64,
    /// Metres.
    pub body_range: f64,
    /// Ticks.
    pub conflict_horizon_ticks: f64,
    pub head_on_cos: f64,
    /// Degrees.
    pub keep_right_degrees: f64,
    /// Degrees.
    pub keep_right_step_degrees: f64,
    /// Step radii.
    pub priority_steps: f64,
    /// Ticks.
    pub window: u32,
    /// Ticks.
    pub detour_ticks: u32,
    /// Ticks.
    pub retreat_ticks: u32,
    pub keep_right_steps: u32,
    /// The rules turned off, one bit each (`scenario::DeadlockRule::bit`).
    pub off: u32,
    /// Zero: keeps the struct free of padding.
    pub _reserved: u32,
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
    /// 1 when ticks follow the wall clock at a fixed rate (real-time mode),
    /// 0 in lockstep (a tick as soon as its plans are in): which clock a
    /// viewer shows the run on.
    pub realtime: u32,
    /// The grid of the robots' centres and the one of the obstacles'.
    pub robot_grid: GridShape,
    pub obstacle_grid: GridShape,
    /// How far the bodies listed in a cell reach beyond their centres.
    pub extents: Extents,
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

/// The largest sizes and speeds of this tick's bodies: a query for what
/// can touch a point adds these to its own reach, so that every body whose
/// centre is further away is provably out of reach. A body with a field
/// that is not a finite, non-negative number (or a place that is not
/// finite) cannot be bounded, and makes its kind's extents infinite: a
/// reader's reach is then infinite too, and it reads every body, which is
/// the only exact choice (such a body may make a planner hold, wherever
/// it is).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct Extents {
    pub robot_radius: f64,
    /// m/s.
    pub robot_speed: f64,
    pub obstacle_radius: f64,
    /// The largest security radius (dobs).
    pub obstacle_safety: f64,
    /// m/s.
    pub obstacle_speed: f64,
}

impl Extents {
    /// The extents of these bodies.
    pub fn of(robots: &[RobotState], obstacles: &[ObstacleState]) -> Self {
        // A place that is not finite is as if infinitely fast: anywhere.
        let speed = |v: [f64; 2], at: [f64; 2]| {
            let placed = at[0].is_finite() && at[1].is_finite();
            if placed {
                v[0].hypot(v[1])
            } else {
                f64::INFINITY
            }
        };
        let bound = |v: f64| {
            if v.is_finite() && v >= 0.0 {
                v
            } else {
                f64::INFINITY
            }
        };
        let max = |it: &mut dyn Iterator<Item = f64>| it.map(bound).fold(0.0, f64::max);
        Self {
            robot_radius: max(&mut robots.iter().map(|r| r.radius)),
            robot_speed: max(&mut robots.iter().map(|r| speed(r.velocity, r.position))),
            obstacle_radius: max(&mut obstacles.iter().map(|o| o.radius)),
            obstacle_safety: max(&mut obstacles.iter().map(|o| o.safety)),
            obstacle_speed: max(&mut obstacles.iter().map(|o| speed(o.velocity, o.center))),
        }
    }

    /// Non-negative numbers (infinity included).
    fn usable(&self) -> bool {
        [
            self.robot_radius,
            self.robot_speed,
            self.obstacle_radius,
            self.obstacle_safety,
            self.obstacle_speed,
        ]
        .iter()
        .all(|v| *v >= 0.0)
    }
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
    /// Cumulative counts for this robot since tick 0 (the header has the
    /// fleet's totals): plans missing at their deadline, plans refused,
    /// and of those the ones answering an already closed tick.
    pub plans_missing: u32,
    pub plans_rejected: u32,
    pub plans_late: u32,
    /// 1 while the world holds this robot's planner stopped (SIGSTOP,
    /// `--stop`), else 0.
    pub stopped: u32,
    /// Of an arrived robot: 1 + the id of the robot whose last plan asked
    /// it to make way (the lowest id, if several did), else 0.
    pub way_asked_by: u32,
    /// Of an arrived robot: 1 while it is away from its goal (farther than
    /// the goal tolerance) after making way, else 0. Its planner plans
    /// while it is asked or away.
    pub away: u32,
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
        plans_missing: 0,
        plans_rejected: 0,
        plans_late: 0,
        stopped: 0,
        way_asked_by: 0,
        away: 0,
    };
}

impl RobotState {
    /// Of an arrived robot: whether it may step this tick, being asked to
    /// make way or away from its goal. The world then expects its plan,
    /// its planner plans, and the others' cells keep half the gap to it.
    pub fn making_way(&self) -> bool {
        self.way_asked_by != 0 || self.away != 0
    }

    /// Says that no plan was accepted for the previous tick.
    pub fn clear_plan(&mut self) {
        self.plan_receive_ns = 0;
        self.plan_compute_end_ns = 0;
        self.plan_send_ns = 0;
        self.plan_arrival_ns = 0;
        self.plan_terms = [f64::NAN; 4];
    }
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

/// Why a world-state sample from another process was not trusted.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WorldStateCheckError {
    /// The counts exceed the ceilings.
    #[error("world state claims {robots} robots / {obstacles} obstacles, at most {MAX_ROBOTS} / {MAX_OBSTACLES} are possible")]
    CountsOutOfRange { robots: u32, obstacles: u32 },
    /// The phase field holds no known phase.
    #[error("world state has unknown phase {0}")]
    UnknownPhase(u32),
    /// The payload is shorter than the header's counts need.
    #[error("world state has {got} words, its counts need {need}")]
    TooShort { got: usize, need: usize },
    /// A grid or the extents cannot be used.
    #[error("world state's index is unusable: {0}")]
    Index(#[from] GridError),
    /// The extents are not finite or negative.
    #[error("world state's extents are unusable")]
    Extents,
}

/// Marks a type that may be read from and written to payload words: `repr(C)`,
/// no padding, alignment at most 8, and every bit pattern a valid value
/// (only integers and floats inside).
///
/// # Safety
/// Implement only for types that meet all of the above.
unsafe trait Plain: Copy {}
// SAFETY: repr(C), only u32/u64/f64 fields, laid out without padding (the
// size assertions below check the sizes the layout relies on).
unsafe impl Plain for RobotState {}
// SAFETY: as for RobotState: seven f64 fields.
unsafe impl Plain for ObstacleState {}
// SAFETY: a primitive integer.
unsafe impl Plain for u32 {}

const _: () = {
    assert!(std::mem::size_of::<RobotState>() == 8 * ROBOT_WORDS);
    assert!(std::mem::size_of::<ObstacleState>() == 8 * OBSTACLE_WORDS);
    assert!(std::mem::align_of::<RobotState>() <= 8);
    assert!(std::mem::align_of::<ObstacleState>() <= 8);
};

/// Words one robot takes.
const ROBOT_WORDS: usize = 22;
/// Words one obstacle takes.
const OBSTACLE_WORDS: usize = 7;

fn view<T: Plain>(words: &[u64]) -> &[T] {
    let len = std::mem::size_of_val(words) / std::mem::size_of::<T>();
    // SAFETY: T is Plain (every bit pattern valid, alignment <= 8 = the
    // words' alignment) and `len` Ts fit in the words' bytes.
    unsafe { std::slice::from_raw_parts(words.as_ptr().cast::<T>(), len) }
}

fn view_mut<T: Plain>(words: &mut [u64]) -> &mut [T] {
    let len = std::mem::size_of_val(words) / std::mem::size_of::<T>();
    // SAFETY: as in `view`, and the borrow is exclusive.
    unsafe { std::slice::from_raw_parts_mut(words.as_mut_ptr().cast::<T>(), len) }
}

/// Where each part of a sample lies in its words.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    robots: usize,
    obstacles: usize,
    robot_cells: usize,
    obstacle_cells: usize,
}

impl Layout {
    pub fn new(robots: usize, obstacles: usize, robot_cells: usize, obstacle_cells: usize) -> Self {
        Self {
            robots,
            obstacles,
            robot_cells,
            obstacle_cells,
        }
    }

    /// At most this many cells in a grid of `bodies`: enough for cells about
    /// as small as a body's neighbourhood, few enough to stay O(bodies).
    pub fn max_cells(bodies: usize) -> usize {
        2 * bodies + 16
    }

    /// The layout with the largest grids a fleet of this size may publish:
    /// what a sample of it can take at most.
    pub fn capacity(robots: usize, obstacles: usize) -> Self {
        Self::new(
            robots,
            obstacles,
            Self::max_cells(robots),
            Self::max_cells(obstacles),
        )
    }

    fn robot_words(&self) -> usize {
        self.robots * ROBOT_WORDS
    }

    fn obstacle_words(&self) -> usize {
        self.obstacles * OBSTACLE_WORDS
    }

    /// The grids, in u32: robot starts, robot entries, obstacle starts,
    /// obstacle entries.
    fn index_u32s(&self) -> usize {
        (self.robot_cells + 1) + self.robots + (self.obstacle_cells + 1) + self.obstacles
    }

    pub fn words(&self) -> usize {
        self.robot_words() + self.obstacle_words() + self.index_u32s().div_ceil(2)
    }

    /// The four grid lists within the index part's u32s.
    fn grid_ranges(&self) -> [std::ops::Range<usize>; 4] {
        let a = self.robot_cells + 1;
        let b = a + self.robots;
        let c = b + self.obstacle_cells + 1;
        let d = c + self.obstacles;
        [0..a, a..b, b..c, c..d]
    }

    fn split<'w>(&self, words: &'w [u64]) -> (&'w [u64], &'w [u64], &'w [u64]) {
        let (robots, rest) = words.split_at(self.robot_words());
        let (obstacles, index) = rest.split_at(self.obstacle_words());
        (robots, obstacles, &index[..self.index_u32s().div_ceil(2)])
    }
}

/// A world-state sample read in place, every part checked.
#[derive(Debug, Clone, Copy)]
pub struct WorldView<'a> {
    pub header: &'a WorldHeader,
    pub phase: Phase,
    robots: &'a [RobotState],
    obstacles: &'a [ObstacleState],
    robot_grid: GridRef<'a>,
    obstacle_grid: GridRef<'a>,
}

impl<'a> WorldView<'a> {
    /// Checks a sample from another process: counts within the ceilings, a
    /// known phase, words enough for what the header says, usable grids
    /// and extents. The grids' cells are checked as they are read.
    pub fn new(header: &'a WorldHeader, words: &'a [u64]) -> Result<Self, WorldStateCheckError> {
        let (robots, obstacles) = (header.robot_count as usize, header.obstacle_count as usize);
        if robots > MAX_ROBOTS || obstacles > MAX_OBSTACLES {
            return Err(WorldStateCheckError::CountsOutOfRange {
                robots: header.robot_count,
                obstacles: header.obstacle_count,
            });
        }
        let phase = Phase::from_wire(header.phase)
            .ok_or(WorldStateCheckError::UnknownPhase(header.phase))?;
        header.robot_grid.check(Layout::max_cells(robots))?;
        header.obstacle_grid.check(Layout::max_cells(obstacles))?;
        if !header.extents.usable() {
            return Err(WorldStateCheckError::Extents);
        }
        let layout = Layout::new(
            robots,
            obstacles,
            header.robot_grid.cells(),
            header.obstacle_grid.cells(),
        );
        if words.len() < layout.words() {
            return Err(WorldStateCheckError::TooShort {
                got: words.len(),
                need: layout.words(),
            });
        }
        let (robot_words, obstacle_words, index) = layout.split(words);
        let index: &[u32] = view(index);
        let [rs, re, os, oe] = layout.grid_ranges();
        Ok(Self {
            header,
            phase,
            robots: &view(robot_words)[..robots],
            obstacles: &view(obstacle_words)[..obstacles],
            robot_grid: GridRef {
                shape: header.robot_grid,
                starts: &index[rs],
                entries: &index[re],
                bodies: robots,
            },
            obstacle_grid: GridRef {
                shape: header.obstacle_grid,
                starts: &index[os],
                entries: &index[oe],
                bodies: obstacles,
            },
        })
    }

    pub fn robots(&self) -> &'a [RobotState] {
        self.robots
    }

    pub fn obstacles(&self) -> &'a [ObstacleState] {
        self.obstacles
    }

    /// The robots whose centres may lie within `radius` of `center`, by
    /// index, in index order (see [`crate::grid`]).
    pub fn robots_near(
        &self,
        center: [f64; 2],
        radius: f64,
        out: &mut Vec<u32>,
    ) -> Result<(), GridError> {
        self.robot_grid.near(center, radius, out)
    }

    /// The obstacles whose centres may lie within `radius` of `center`.
    pub fn obstacles_near(
        &self,
        center: [f64; 2],
        radius: f64,
        out: &mut Vec<u32>,
    ) -> Result<(), GridError> {
        self.obstacle_grid.near(center, radius, out)
    }
}

/// The world's side: lays one tick's state out in words, grids included,
/// in buffers kept from tick to tick (no allocation in a steady run).
#[derive(Debug, Default)]
pub struct WorldWriter {
    words: Vec<u64>,
    centres: Vec<[f64; 2]>,
}

impl WorldWriter {
    /// Lays out `robots` and `obstacles` and fills in the header's counts,
    /// grids and extents. `min_cell` is the smallest useful cell (about a
    /// planner's own reach). Returns the sample's words.
    pub fn write(
        &mut self,
        header: &mut WorldHeader,
        robots: &[RobotState],
        obstacles: &[ObstacleState],
        min_cell: f64,
    ) -> &[u64] {
        header.robot_count = robots.len() as u32;
        header.obstacle_count = obstacles.len() as u32;
        header.extents = Extents::of(robots, obstacles);
        header.robot_grid = GridShape::fit(
            robots.iter().map(|r| r.position),
            min_cell,
            Layout::max_cells(robots.len()),
        );
        header.obstacle_grid = GridShape::fit(
            obstacles.iter().map(|o| o.center),
            min_cell,
            Layout::max_cells(obstacles.len()),
        );
        let layout = Layout::new(
            robots.len(),
            obstacles.len(),
            header.robot_grid.cells(),
            header.obstacle_grid.cells(),
        );
        self.words.clear();
        // Room for the largest grids there can be, at once: a fleet that
        // spreads out (more cells) never grows the buffer mid-run.
        self.words
            .reserve(Layout::capacity(robots.len(), obstacles.len()).words());
        self.words.resize(layout.words(), 0);
        let (robot_words, rest) = self.words.split_at_mut(layout.robot_words());
        let (obstacle_words, index) = rest.split_at_mut(layout.obstacle_words());
        view_mut::<RobotState>(robot_words)[..robots.len()].copy_from_slice(robots);
        view_mut::<ObstacleState>(obstacle_words)[..obstacles.len()].copy_from_slice(obstacles);
        let index: &mut [u32] = view_mut(index);
        let [rs, re, os, oe] = layout.grid_ranges();
        let (starts, rest) = index.split_at_mut(re.start);
        let (entries, rest) = rest.split_at_mut(re.len());
        let (o_starts, rest) = rest.split_at_mut(os.len());
        let o_entries = &mut rest[..oe.len()];
        self.centres.clear();
        self.centres.extend(robots.iter().map(|r| r.position));
        crate::grid::build(&header.robot_grid, &self.centres, &mut starts[rs], entries);
        self.centres.clear();
        self.centres.extend(obstacles.iter().map(|o| o.center));
        crate::grid::build(&header.obstacle_grid, &self.centres, o_starts, o_entries);
        &self.words
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(id: u32, position: [f64; 2]) -> RobotState {
        RobotState {
            id,
            position,
            radius: 0.1,
            velocity: [0.1 * id as f64, 0.0],
            // Finite, so that states compare equal (NaN never does).
            plan_terms: [1.0, 2.0, 3.0, id as f64],
            ..RobotState::EMPTY
        }
    }

    /// What the world writes is what a reader sees: the same robots and
    /// obstacles, grids that find them, within the capacity.
    #[test]
    fn a_written_state_reads_back() {
        let robots: Vec<RobotState> = (0..50)
            .map(|i| robot(i, [i as f64 * 0.3, (i % 7) as f64]))
            .collect();
        let obstacles = [ObstacleState {
            center: [2.0, 2.0],
            radius: 0.3,
            safety: 0.5,
            ..ObstacleState::EMPTY
        }];
        let mut header = WorldHeader::default();
        let mut writer = WorldWriter::default();
        let words = writer.write(&mut header, &robots, &obstacles, 0.5).to_vec();
        assert!(words.len() <= Layout::capacity(robots.len(), obstacles.len()).words());
        let view = WorldView::new(&header, &words).unwrap();
        assert!(view.robots() == &robots[..], "the robots read back");
        assert!(
            view.obstacles() == &obstacles[..],
            "the obstacles read back"
        );
        assert_eq!(header.extents.robot_speed, 4.9);
        assert_eq!(header.extents.obstacle_safety, 0.5);
        let mut near = Vec::new();
        view.robots_near([0.0, 0.0], 0.35, &mut near).unwrap();
        assert!(near.contains(&0) && near.contains(&1), "{near:?}");
        near.clear();
        view.obstacles_near([2.1, 2.0], 0.2, &mut near).unwrap();
        assert_eq!(near, vec![0]);
    }

    /// A header that promises more than the words hold, or an index that
    /// cannot be used, is refused before anything is read.
    #[test]
    fn a_lying_header_is_refused() {
        let robots: Vec<RobotState> = (0..5).map(|i| robot(i, [i as f64, 0.0])).collect();
        let mut header = WorldHeader::default();
        let words = WorldWriter::default()
            .write(&mut header, &robots, &[], 0.5)
            .to_vec();
        let mut more = header;
        more.robot_count = 6;
        assert!(matches!(
            WorldView::new(&more, &words),
            Err(WorldStateCheckError::TooShort { .. })
        ));
        let mut huge = header;
        huge.robot_count = MAX_ROBOTS as u32 + 1;
        assert!(matches!(
            WorldView::new(&huge, &words),
            Err(WorldStateCheckError::CountsOutOfRange { .. })
        ));
        let mut cells = header;
        cells.robot_grid.columns = 1000;
        assert!(matches!(
            WorldView::new(&cells, &words),
            Err(WorldStateCheckError::Index(_))
        ));
        let mut negative = header;
        negative.extents.robot_speed = -1.0;
        assert_eq!(
            WorldView::new(&negative, &words).unwrap_err(),
            WorldStateCheckError::Extents
        );
        let mut phase = header;
        phase.phase = 9;
        assert_eq!(
            WorldView::new(&phase, &words).unwrap_err(),
            WorldStateCheckError::UnknownPhase(9)
        );
    }

    /// A body that cannot be bounded is published, not hidden: its kind's
    /// extents say "anywhere", and a reader knows to read every body.
    #[test]
    fn a_body_without_bounds_makes_its_extents_infinite() {
        let obstacle = |center: [f64; 2], radius: f64| ObstacleState {
            center,
            radius,
            safety: 1.0,
            velocity: [0.0; 2],
            course_time: f64::NAN,
        };
        let fine = [robot(0, [0.0, 0.0]), robot(1, [3.0, 4.0])];
        let e = Extents::of(&fine, &[obstacle([1.0, 1.0], 0.5)]);
        assert_eq!(
            (e.robot_radius, e.robot_speed, e.obstacle_radius),
            (0.1, 0.1, 0.5)
        );
        let mut lost = fine;
        lost[1].position[0] = f64::NAN;
        assert_eq!(Extents::of(&lost, &[]).robot_speed, f64::INFINITY);
        let mut sizeless = fine;
        sizeless[0].radius = -0.1;
        assert_eq!(Extents::of(&sizeless, &[]).robot_radius, f64::INFINITY);
        let e = Extents::of(&[], &[obstacle([1.0, f64::INFINITY], f64::NAN)]);
        assert_eq!(
            (e.obstacle_radius, e.obstacle_speed),
            (f64::INFINITY, f64::INFINITY)
        );
        let mut header = WorldHeader::default();
        let words = WorldWriter::default()
            .write(&mut header, &lost, &[], 0.5)
            .to_vec();
        let view = WorldView::new(&header, &words).unwrap();
        assert_eq!(view.header.extents.robot_speed, f64::INFINITY);
    }
}
