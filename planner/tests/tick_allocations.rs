//! A planner's tick path allocates nothing once it runs: reading the world
//! state in place, culling the neighbours through the grids, the safety
//! layer, deadlock breaking, making way and EABC's step, for every robot of
//! a fleet, tick after tick. Counted by a global allocator that counts, as
//! the world's tick test does. (Receiving the state and sending the plan
//! are iceoryx2's, zero-copy.)
//!
//! `TICK_ALLOCATIONS_BACKTRACE=1` prints where the first allocation came
//! from, to find one that crept in.

use planner::decide::{Decider, Method, Snapshot};
use shared::scenario::{builtin, Kinematics, Scenario};
use shared::world_state::WorldWriter;
use shared::{ObstacleState, RobotState, RobotStatus, WorldHeader, WorldView};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
/// `TICK_ALLOCATIONS_BACKTRACE` is set (read before counting starts).
static BACKTRACE: AtomicBool = AtomicBool::new(false);

thread_local! {
    /// Set while a backtrace is taken: its own allocations are not counted.
    static TRACING: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if !COUNTING.load(Ordering::Relaxed) || TRACING.with(Cell::get) {
        return;
    }
    let first = ALLOCATIONS.fetch_add(1, Ordering::Relaxed) == 0;
    if first && BACKTRACE.load(Ordering::Relaxed) {
        TRACING.with(|t| t.set(true));
        eprintln!(
            "first allocation:\n{}",
            std::backtrace::Backtrace::force_capture()
        );
        TRACING.with(|t| t.set(false));
    }
}

// SAFETY: forwards every call to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        count();
        System.realloc(ptr, layout, size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// A fleet as its planners see it: the state the world lays out each
/// tick, and one decider per robot (each is a process of its own).
struct Fleet {
    scenario: Scenario,
    robots: Vec<RobotState>,
    obstacles: Vec<ObstacleState>,
    deciders: Vec<Decider>,
    writer: WorldWriter,
    tick: u64,
}

impl Fleet {
    fn new(name: &str) -> Self {
        let scenario = Scenario::parse(builtin(name).unwrap(), name).unwrap();
        let robots = scenario
            .robots
            .iter()
            .enumerate()
            .map(|(id, r)| RobotState {
                id: id as u32,
                position: r.start,
                heading: r.heading,
                goal: r.goal,
                radius: r.radius,
                ..RobotState::EMPTY
            })
            .collect::<Vec<_>>();
        let obstacles = scenario
            .obstacles
            .iter()
            .map(|o| ObstacleState {
                center: o.center,
                radius: o.radius,
                safety: o.safety,
                velocity: o.velocity,
                course_time: f64::INFINITY,
            })
            .collect();
        let deciders = robots.iter().map(|_| Decider::default()).collect();
        Self {
            scenario,
            robots,
            obstacles,
            deciders,
            writer: WorldWriter::default(),
            tick: 0,
        }
    }

    /// One tick: every robot that plans decides on the same state, then
    /// every robot jumps to its target (point kinematics: the planner's
    /// work, not the world's, is what is counted) and arrives within the
    /// goal tolerance. Returns how many robots planned.
    fn tick(&mut self) -> usize {
        let world = &self.scenario.world;
        let turn_around = match world.kinematics {
            Kinematics::Unicycle => std::f64::consts::PI / world.max_turn_rate,
            Kinematics::Point => 0.0,
        };
        let settings = self
            .scenario
            .planner
            .settings(self.scenario.seed, world.dt, turn_around);
        let mut header = WorldHeader {
            tick: self.tick,
            planner: settings,
            ..WorldHeader::default()
        };
        // The world's cell: two steps and two bodies, plus the margin.
        let min_cell = 2.0 * settings.step_radius + 0.21;
        let words = self
            .writer
            .write(&mut header, &self.robots, &self.obstacles, min_cell);
        let view = WorldView::new(&header, words).expect("a valid state");
        let snapshot = Snapshot {
            tick: self.tick,
            settings: &header.planner,
            robots: view.robots(),
            obstacles: view.obstacles(),
            index: Some(&view),
        };
        let mut targets = [[f64::NAN; 2]; 1024];
        let mut planned = 0;
        for (me, decider) in view.robots().iter().zip(&mut self.deciders) {
            if me.status == RobotStatus::Arrived as u32 && !me.making_way() {
                continue;
            }
            let decision = decider
                .decide(Method::Eabc { safe: true }, &snapshot, me)
                .expect("a whole state");
            targets[me.id as usize] = [decision.target.x, decision.target.y];
            planned += 1;
        }
        for r in &mut self.robots {
            let target = targets[r.id as usize];
            if target[0].is_nan() {
                r.velocity = [0.0; 2];
                continue;
            }
            r.velocity = [
                (target[0] - r.position[0]) / world.dt,
                (target[1] - r.position[1]) / world.dt,
            ];
            r.position = target;
            let to_goal = (r.goal[0] - r.position[0]).hypot(r.goal[1] - r.position[1]);
            if to_goal <= world.goal_tolerance {
                r.status = RobotStatus::Arrived as u32;
            }
        }
        self.tick += 1;
        planned
    }
}

/// Allocations in `ticks` ticks of `name`'s fleet after `warm` ticks, and
/// how many plans were made in them.
fn allocations(name: &str, warm: u64, ticks: u64) -> (u64, usize) {
    let mut fleet = Fleet::new(name);
    assert!(fleet.robots.len() <= 1024);
    for _ in 0..warm {
        fleet.tick();
    }
    let backtrace = std::env::var_os("TICK_ALLOCATIONS_BACKTRACE").is_some();
    BACKTRACE.store(backtrace, Ordering::SeqCst);
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    let plans = (0..ticks).map(|_| fleet.tick()).sum();
    COUNTING.store(false, Ordering::SeqCst);
    (ALLOCATIONS.load(Ordering::SeqCst), plans)
}

#[test]
fn a_planners_tick_allocates_nothing() {
    // Obstacles and crossing crowds; robots arriving, parking and making
    // way for the last one; a thousand robots among shelves.
    for (name, warm, ticks) in [
        ("crowd-20", 1, 60),
        ("converging-5", 1, 40),
        ("warehouse-1024", 1, 3),
    ] {
        let (n, plans) = allocations(name, warm, ticks);
        assert!(plans > 0, "{name}: no robot planned");
        assert_eq!(n, 0, "{name}: {n} allocations in {plans} plans");
    }
}
