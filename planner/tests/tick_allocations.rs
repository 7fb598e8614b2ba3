//! A planner's tick path allocates nothing once it runs: reading the world
//! state in place, culling the neighbours through the grids, the safety
//! layer, deadlock breaking, making way and EABC's step, for every robot of
//! a fleet that the world's own simulation moves, tick after tick. Counted by a global allocator that counts, as
//! the world's tick test does. (Receiving the state and sending the plan
//! are iceoryx2's, zero-copy.)
//!
//! `TICK_ALLOCATIONS_BACKTRACE=1` prints where the first allocation came
//! from, to find one that crept in.

use planner::decide::{Decider, Method, Snapshot};
use shared::scenario::{builtin, Scenario};
use shared::world_state::{Phase, WorldWriter};
use shared::{Plan, RobotStatus, WorldView};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use world::sim::{check_plan, AcceptedPlan, Sim};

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

/// A fleet as its planners see it: the world's own simulation, the state
/// laid out as the world publishes it, and one decider per robot (each is
/// a process of its own).
struct Fleet {
    sim: Sim,
    deciders: Vec<Decider>,
    writer: WorldWriter,
    plans: Vec<Option<AcceptedPlan>>,
}

impl Fleet {
    fn new(name: &str) -> Self {
        let scenario = Scenario::parse(builtin(name).unwrap(), name).unwrap();
        let n = scenario.robots.len();
        Self {
            sim: Sim::new(scenario),
            deciders: (0..n).map(|_| Decider::default()).collect(),
            writer: WorldWriter::default(),
            plans: vec![None; n],
        }
    }

    /// One tick: every robot that plans decides on the same state (the
    /// only part counted when `count`), the world checks and applies the
    /// plans. Returns how many robots planned.
    fn tick(&mut self, count: bool) -> usize {
        let sim = &self.sim;
        let mut header = sim.header(Phase::Running, 0);
        let step = sim.scenario.planner.step_radius;
        // The world's cell: two steps and two bodies, plus the margin.
        let min_cell = 2.0 * step + 0.21;
        let words = self
            .writer
            .write(&mut header, sim.robots(), sim.obstacles(), min_cell);
        let view = WorldView::new(&header, words).expect("a valid state");
        let snapshot = Snapshot {
            tick: sim.tick,
            settings: &header.planner,
            robots: view.robots(),
            obstacles: view.obstacles(),
            index: Some(&view),
        };
        let mut planned = 0;
        COUNTING.store(count, Ordering::SeqCst);
        for ((me, decider), slot) in view
            .robots()
            .iter()
            .zip(&mut self.deciders)
            .zip(&mut self.plans)
        {
            *slot = None;
            if me.status == RobotStatus::Arrived as u32 && !me.making_way() {
                continue;
            }
            let decision = decider
                .decide(Method::Eabc { safe: true }, &snapshot, me)
                .expect("a whole state");
            let plan = Plan {
                asks_way_of: decision.asks_way_of.map_or(0, |k| k + 1),
                ..Plan::to(me.id, sim.tick, [decision.target.x, decision.target.y])
            };
            *slot = check_plan(&plan, me, sim.tick, step)
                .is_ok()
                .then_some(AcceptedPlan {
                    plan,
                    arrival_ns: 0,
                });
            planned += 1;
        }
        COUNTING.store(false, Ordering::SeqCst);
        self.sim.step(&self.plans);
        planned
    }
}

/// Allocations in the decisions of `ticks` ticks of `name`'s fleet after
/// `warm` ticks, and how many plans were made in them.
fn allocations(name: &str, warm: u64, ticks: u64) -> (u64, usize) {
    let mut fleet = Fleet::new(name);
    for _ in 0..warm {
        fleet.tick(false);
    }
    let backtrace = std::env::var_os("TICK_ALLOCATIONS_BACKTRACE").is_some();
    BACKTRACE.store(backtrace, Ordering::SeqCst);
    ALLOCATIONS.store(0, Ordering::SeqCst);
    let plans = (0..ticks).map(|_| fleet.tick(true)).sum();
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
