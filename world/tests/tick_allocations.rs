//! The world's tick path allocates nothing once it runs: laying out the
//! state with its grids, checking every robot's plan, stepping and writing
//! trajectory.csv's rows, at 256 robots as at 1024. Counted by a global
//! allocator that counts. (Receiving the plans is iceoryx2's, zero-copy.)
//! The one exception is a buffer that keeps its capacity growing once
//! more: the rows' text buffer when a tick's numbers are longer than any
//! before.

use shared::run_dir::{RunDir, TableWriter, TrajectoryRow};
use shared::scenario::{builtin, Scenario};
use shared::world_state::{Phase, WorldWriter};
use shared::Plan;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use world::sim::{check_plan, AcceptedPlan, Sim};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards every call to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        System.realloc(ptr, layout, size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// One tick as the world runs it, but for the transport: the state laid
/// out, a plan for each robot (a step towards its goal) checked and
/// accepted, the world stepped.
fn tick(
    sim: &mut Sim,
    writer: &mut WorldWriter,
    plans: &mut [Option<AcceptedPlan>],
    trajectory: &mut TableWriter<TrajectoryRow>,
    step: f64,
) {
    let mut header = sim.header(Phase::Running, 0);
    // The world's cell: two steps and two bodies, plus the margin.
    let words = writer.write(
        &mut header,
        sim.robots(),
        sim.obstacles(),
        2.0 * step + 0.21,
    );
    assert!(!words.is_empty());

    for (slot, r) in plans.iter_mut().zip(sim.robots()) {
        let (dx, dy) = (r.goal[0] - r.position[0], r.goal[1] - r.position[1]);
        let scale = (step * 0.9 / dx.hypot(dy).max(1e-9)).min(1.0);
        let target = [r.position[0] + dx * scale, r.position[1] + dy * scale];
        let plan = Plan::to(r.id, sim.tick, target);
        *slot = check_plan(&plan, r, sim.tick, step)
            .is_ok()
            .then_some(AcceptedPlan {
                plan,
                arrival_ns: 0,
            });
    }
    world::run::record(trajectory, sim, Some(plans)).unwrap();
    sim.step(plans);
}

fn allocations_in_20_ticks(name: &str) -> u64 {
    let scenario = Scenario::parse(builtin(name).unwrap(), name).unwrap();
    let robots = scenario.robots.len();
    let step = scenario.planner.step_radius;
    let mut sim = Sim::new(scenario);
    let mut writer = WorldWriter::default();
    let mut plans = vec![None; robots];
    let dir = std::env::temp_dir().join(format!("tick-allocations-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut trajectory = RunDir::new(&dir).create_trajectory().unwrap();
    // The first tick sizes the writer's buffers, as the world's first does.
    tick(&mut sim, &mut writer, &mut plans, &mut trajectory, step);
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    for _ in 0..20 {
        tick(&mut sim, &mut writer, &mut plans, &mut trajectory, step);
    }
    COUNTING.store(false, Ordering::SeqCst);
    assert!(sim.tick >= 21, "the world stepped");
    drop(trajectory);
    std::fs::remove_dir_all(&dir).unwrap();
    ALLOCATIONS.load(Ordering::SeqCst)
}

#[test]
fn a_tick_allocates_nothing_at_any_fleet_size() {
    for name in ["circle-256", "warehouse-1024"] {
        let n = allocations_in_20_ticks(name);
        // Per robot or per tick would be thousands or at least 20.
        assert!(n <= 2, "{name}: {n} allocations in 20 ticks");
    }
}
