//! The world's iceoryx2 loop: publish a tick, collect plans until every
//! expected one is in or the deadline passes, step the simulation.

use crate::sim::{check_plan, AcceptedPlan, PlanRejection, Sim};
use crate::trajectory::TrajectoryWriter;
use anyhow::{bail, Context};
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use shared::clock::monotonic_ns;
use shared::scenario::Scenario;
use shared::services::{self, node_names, Access, Ipc, PlanSubscriber, WorldStatePublisher};
use shared::{FleetName, Phase, RobotStatus};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// How ticks advance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// Wait for every live planner's plan (up to the deadline), then step:
    /// reproducible, as fast as the machine allows.
    Lockstep,
    /// Tick at a fixed rate; a plan that misses its tick is a miss.
    Realtime,
}

/// `world`: the process that owns the truth.
#[derive(Debug, Clone, clap::Args)]
pub struct WorldArgs {
    /// Fleet name; isolates this fleet's shared memory from every other.
    #[arg(long)]
    pub fleet: String,
    /// Scenario: a .toml path or a built-in name (see `fleet scenarios`).
    #[arg(long)]
    pub scenario: String,
    /// Directory for trajectory.csv; nothing is written without it.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
    /// Tick rate in Hz for real-time mode (implies `--mode realtime`).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Lockstep: how long to wait for a tick's plans before robots hold.
    #[arg(long, default_value_t = 1000)]
    pub deadline_ms: u64,
    /// How long to wait for every planner (and the monitor) before tick 0.
    #[arg(long, default_value_t = 10_000)]
    pub startup_timeout_ms: u64,
    /// Do not start before a monitor subscribes (the launcher sets this).
    #[arg(long)]
    pub expect_monitor: bool,
    /// Override the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override the scenario's `world.max_ticks`.
    #[arg(long)]
    pub max_ticks: Option<u64>,
    /// SIGKILL robot ROBOT's planner just before tick TICK (repeatable).
    #[arg(long = "kill", value_name = "ROBOT@TICK")]
    pub kills: Vec<shared::faults::Kill>,
    /// A killed planner is restarted (by the launcher) this many ticks
    /// later; the world holds that tick until it has joined, at most one
    /// deadline long, so seeded runs stay reproducible.
    #[arg(long, value_name = "TICKS")]
    pub restart_after: Option<u64>,
}

/// How the world's run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WorldExit {
    /// Every robot arrived or `max_ticks` was reached.
    Finished,
    /// SIGINT or SIGTERM; the last sample said `Aborted`.
    Interrupted,
}

impl WorldExit {
    /// The world's exit code: whether robots arrived is the monitor's verdict.
    pub fn code(self) -> i32 {
        match self {
            Self::Finished => shared::exit::OK,
            Self::Interrupted => shared::exit::INTERRUPTED,
        }
    }
}

struct Ports {
    state: WorldStatePublisher,
    monitor: WorldStatePublisher,
    tick: iceoryx2::port::notifier::Notifier<Ipc>,
    ready: iceoryx2::port::listener::Listener<Ipc>,
    plan_services: Vec<services::PlanService>,
    plans: Vec<PlanSubscriber>,
    monitor_service: services::WorldStateService,
}

pub fn run(args: WorldArgs) -> anyhow::Result<WorldExit> {
    services::quiet_iceoryx2_logs();
    let fleet = FleetName::new(&args.fleet)?;
    let mut scenario = Scenario::load(&args.scenario)?;
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    if let Some(max_ticks) = args.max_ticks {
        scenario.world.max_ticks = max_ticks;
    }
    let realtime = args.rate.is_some() || args.mode == Mode::Realtime;
    let period = Duration::from_secs_f64(1.0 / args.rate.unwrap_or(10.0));
    if let Some(rate) = args.rate {
        if !(rate.is_finite() && rate > 0.0) {
            bail!("--rate must be a positive number of Hz, got {rate}");
        }
    }
    let deadline = if realtime {
        period
    } else {
        Duration::from_millis(args.deadline_ms)
    };

    let node = services::node(
        &fleet,
        node_names::WORLD,
        SignalHandlingMode::HandleTerminationRequests,
    )?;
    let ports = open_ports(&node, &fleet, scenario.robots.len())?;
    let waitset = WaitSetBuilder::new()
        .create::<Ipc>()
        .map_err(|e| anyhow::anyhow!("cannot create a WaitSet: {e:?}"))?;
    let ready_guard = waitset
        .attach_notification(&ports.ready)
        .map_err(|e| anyhow::anyhow!("cannot attach the plan listener: {e:?}"))?;

    let mut trajectory = match &args.out {
        Some(dir) => Some(
            TrajectoryWriter::create(&dir.join("trajectory.csv"))
                .with_context(|| format!("cannot write trajectory.csv in {}", dir.display()))?,
        ),
        None => None,
    };
    let mut sim = Sim::new(scenario);
    let n = sim.robot_count();
    let step_radius = sim.scenario.planner.step_radius;

    let mut stop = !wait_for_fleet(
        &waitset,
        &ports,
        n,
        args.expect_monitor,
        Duration::from_millis(args.startup_timeout_ms),
    );
    info!(fleet = %fleet, robots = n, realtime, "world starts ticking");

    let mut woken: Vec<usize> = Vec::with_capacity(n);
    let mut accepted: Vec<Option<AcceptedPlan>> = vec![None; n];
    let mut terms = vec![[f64::NAN; 4]; n];
    // Per-tick scratch, reused so the tick loop does not allocate.
    let mut expected = vec![false; n];
    let mut missing: Vec<usize> = Vec::with_capacity(n);
    let mut next_tick_at = Instant::now();
    loop {
        if !stop {
            let tick = sim.tick;
            for kill in args
                .kills
                .iter()
                .filter(|k| k.tick == tick && (k.robot as usize) < n)
            {
                kill_planner(&node, &mut sim, kill.robot as usize);
            }
            if let Some(after) = args.restart_after {
                for kill in args
                    .kills
                    .iter()
                    .filter(|k| k.tick + after == tick && (k.robot as usize) < n)
                {
                    await_rejoin(&waitset, &ports, kill.robot as usize, deadline);
                }
            }
        }
        rejoin_planners(&mut sim, &ports);
        let phase = if stop {
            Phase::Aborted
        } else if sim.finished() {
            Phase::Finished
        } else {
            Phase::Running
        };
        let publish_ns = publish(&ports, &sim, phase)?;
        let tick_started = Instant::now();
        if phase != Phase::Running {
            if let Some(t) = trajectory.as_mut() {
                t.write_tick(sim.tick, sim.robots(), &vec![[f64::NAN; 4]; n])?;
                t.flush()?;
            }
            info!(tick = sim.tick, ?phase, "world done");
            return Ok(if phase == Phase::Aborted {
                WorldExit::Interrupted
            } else {
                WorldExit::Finished
            });
        }

        accepted.iter_mut().for_each(|a| *a = None);
        for (i, e) in expected.iter_mut().enumerate() {
            *e = sim.expects_plan(i);
        }
        let mut pending = expected.iter().filter(|e| **e).count();
        let close_at = if realtime {
            next_tick_at += period;
            next_tick_at
        } else {
            tick_started + deadline
        };
        // Lockstep closes the tick as soon as every plan is in; real time
        // always waits for the tick boundary. With nothing to wait for the
        // deadline still runs, so a fleet of lost planners cannot spin.
        while (realtime || pending > 0 || expected.iter().all(|e| !e)) && !stop {
            let now = Instant::now();
            if now >= close_at {
                break;
            }
            woken.clear();
            let result = waitset
                .wait_and_process_once_with_timeout(
                    |id| {
                        if id.has_event_from(&ready_guard) {
                            let _ = ports.ready.try_wait(|a| woken.push(a.id.as_value()));
                        }
                        CallbackProgression::Continue
                    },
                    close_at - now,
                )
                .map_err(|e| anyhow::anyhow!("waiting for plans failed: {e:?}"))?;
            if result == WaitSetRunResult::TerminationRequest {
                stop = true;
            }
            for &id in &woken {
                if id < n {
                    pending -= drain(
                        &ports.plans[id],
                        id,
                        &mut sim,
                        &expected,
                        &mut accepted,
                        step_radius,
                    )?;
                }
            }
        }
        // A notification can be coalesced away; one last look at everyone
        // still pending before the tick closes.
        for i in 0..n {
            if expected[i] && accepted[i].is_none() {
                drain(
                    &ports.plans[i],
                    i,
                    &mut sim,
                    &expected,
                    &mut accepted,
                    step_radius,
                )?;
            }
        }

        missing.clear();
        missing.extend((0..n).filter(|&i| expected[i] && accepted[i].is_none()));
        sim.counters.plans_missing += missing.len() as u64;
        if !missing.is_empty() && !stop {
            detect_lost_planners(&node, &mut sim, &ports, &missing);
        }
        sim.previous_round_trip_ns = accepted
            .iter()
            .flatten()
            .map(|a| a.arrival_ns.saturating_sub(publish_ns))
            .max()
            .unwrap_or(0);
        for (t, a) in terms.iter_mut().zip(&accepted) {
            *t = a.map_or([f64::NAN; 4], |a| {
                [a.plan.g, a.plan.g1, a.plan.g2, a.plan.g3]
            });
        }
        if let Some(t) = trajectory.as_mut() {
            t.write_tick(sim.tick, sim.robots(), &terms)?;
        }
        if stop {
            continue; // publish the Aborted sample at the top
        }
        sim.step(&accepted);
    }
}

fn open_ports(node: &Node<Ipc>, fleet: &FleetName, n: usize) -> anyhow::Result<Ports> {
    let e = |what: &str, err: &dyn std::fmt::Debug| {
        anyhow::anyhow!("cannot create the world's {what}: {err:?}")
    };
    // Every other service first: planners and the monitor take the world
    // state service as the sign that the whole fleet's services exist.
    let mut plan_services = Vec::with_capacity(n);
    let mut plans = Vec::with_capacity(n);
    for robot in 0..n as u32 {
        let service = services::plan(node, fleet, robot, Access::Create).with_context(|| {
            format!("is a world of fleet {fleet} already running? Use another --fleet name (after a crash, `fleet run` clears a fleet name nothing uses)")
        })?;
        plans.push(
            service
                .subscriber_builder()
                .create()
                .map_err(|x| e("plan subscriber", &x))?,
        );
        plan_services.push(service);
    }
    let ready = services::plans_ready(node, fleet, Access::Create)?
        .listener_builder()
        .create()
        .map_err(|x| e("plan listener", &x))?;
    let tick = services::world_tick(node, fleet, Access::Create)?
        .notifier_builder()
        .create()
        .map_err(|x| e("tick notifier", &x))?;
    let monitor_service = services::monitor_state(node, fleet, Access::Create)?;
    let monitor = monitor_service
        .publisher_builder()
        .create()
        .map_err(|x| e("monitor publisher", &x))?;
    let state = services::world_state(node, fleet, Access::Create)?
        .publisher_builder()
        .create()
        .map_err(|x| e("state publisher", &x))?;
    Ok(Ports {
        state,
        monitor,
        tick,
        ready,
        plan_services,
        plans,
        monitor_service,
    })
}

/// Waits until every planner has a publisher (and the monitor subscribed,
/// when expected). Returns false if a termination request came first.
fn wait_for_fleet(
    waitset: &WaitSet<Ipc>,
    ports: &Ports,
    n: usize,
    expect_monitor: bool,
    timeout: Duration,
) -> bool {
    let until = Instant::now() + timeout;
    loop {
        let planners = ports
            .plan_services
            .iter()
            .filter(|s| s.dynamic_config().number_of_publishers() > 0)
            .count();
        let monitor = !expect_monitor
            || ports
                .monitor_service
                .dynamic_config()
                .number_of_subscribers()
                > 0;
        if planners == n && monitor {
            return true;
        }
        let now = Instant::now();
        if now >= until {
            warn!(
                planners,
                robots = n,
                monitor,
                "start-up timeout: starting without the missing processes"
            );
            return true;
        }
        // Planners announce themselves on the plan listener; the short
        // timeout covers the monitor, which does not.
        match waitset.wait_and_process_once_with_timeout(
            |_| {
                let _ = ports.ready.try_wait(|_| {});
                CallbackProgression::Continue
            },
            (until - now).min(Duration::from_millis(10)),
        ) {
            Ok(WaitSetRunResult::TerminationRequest) | Err(_) => return false,
            _ => {}
        }
    }
}

fn publish(ports: &Ports, sim: &Sim, phase: Phase) -> anyhow::Result<u64> {
    let mut publish_ns = 0;
    for publisher in [&ports.state, &ports.monitor] {
        let mut sample = publisher
            .loan_uninit()
            .map_err(|e| anyhow::anyhow!("cannot loan a world-state sample: {e:?}"))?;
        publish_ns = monotonic_ns();
        *sample.user_header_mut() = sim.header(phase, publish_ns);
        let sample = sample.write_payload(*sim.body());
        sample
            .send()
            .map_err(|e| anyhow::anyhow!("cannot send the world state: {e:?}"))?;
    }
    ports
        .tick
        .notify()
        .map_err(|e| anyhow::anyhow!("cannot notify planners: {e:?}"))?;
    Ok(publish_ns)
}

/// Takes every plan waiting on robot `i`'s service; returns 1 if it
/// accepted the plan this tick was waiting for.
fn drain(
    subscriber: &PlanSubscriber,
    i: usize,
    sim: &mut Sim,
    expected: &[bool],
    accepted: &mut [Option<AcceptedPlan>],
    step_radius: f64,
) -> anyhow::Result<usize> {
    let mut newly = 0;
    while let Some(sample) = subscriber
        .receive()
        .map_err(|e| anyhow::anyhow!("cannot receive robot {i}'s plan: {e:?}"))?
    {
        let arrival_ns = monotonic_ns();
        let plan = *sample.payload();
        match check_plan(&plan, sim.robot(i), sim.tick, step_radius) {
            Ok(()) if expected[i] && accepted[i].is_none() => {
                accepted[i] = Some(AcceptedPlan { plan, arrival_ns });
                newly = 1;
            }
            Ok(()) => {
                sim.counters.plans_rejected += 1;
                warn!(
                    robot = i,
                    tick = sim.tick,
                    "rejected a second plan for the same tick"
                );
            }
            Err(reason) => {
                sim.counters.plans_rejected += 1;
                if matches!(reason, PlanRejection::WrongTick { got, open } if got < open) {
                    sim.counters.plans_late += 1;
                }
                warn!(robot = i, tick = sim.tick, "rejected plan: {reason}");
            }
        }
    }
    Ok(newly)
}

/// A planner that missed its deadline may be dead: ask iceoryx2. A dead
/// planner's robot is marked lost and its stale resources are removed so a
/// new planner can take the robot's plan service.
fn detect_lost_planners(node: &Node<Ipc>, sim: &mut Sim, ports: &Ports, missing: &[usize]) {
    let mut dead = Vec::new();
    let listed = Node::<Ipc>::list(node.config(), |state| {
        if let NodeState::Dead(view) = state {
            let robot = view
                .details()
                .as_ref()
                .and_then(|d| node_names::planner_robot(d.name().as_str()));
            if let Some(robot) = robot {
                dead.push((robot as usize, view));
            }
        }
        CallbackProgression::Continue
    });
    if let Err(e) = listed {
        warn!("cannot list the fleet's nodes: {e:?}");
    }
    for (robot, view) in dead {
        if robot < sim.robot_count() && missing.contains(&robot) {
            warn!(
                robot,
                tick = sim.tick,
                "planner process is dead; robot holds until a planner rejoins"
            );
            sim.mark_lost(robot);
        }
        if let Err(e) = view.try_remove_stale_resources() {
            warn!(robot, "cannot remove a dead planner's resources yet: {e:?}");
        }
    }
    // A planner that exited on its own left no dead node but no publisher.
    for &i in missing {
        if ports.plan_services[i]
            .dynamic_config()
            .number_of_publishers()
            == 0
            && sim.status(i) != RobotStatus::PlannerLost
        {
            warn!(
                robot = i,
                tick = sim.tick,
                "planner is gone; robot holds until a planner rejoins"
            );
            sim.mark_lost(i);
        }
    }
}

/// A lost robot whose plan service has a publisher again has a planner.
fn rejoin_planners(sim: &mut Sim, ports: &Ports) {
    for i in 0..sim.robot_count() {
        if sim.status(i) == RobotStatus::PlannerLost
            && ports.plan_services[i]
                .dynamic_config()
                .number_of_publishers()
                > 0
        {
            info!(robot = i, tick = sim.tick, "a planner rejoined");
            sim.set_status(i, RobotStatus::Holding);
        }
    }
}

/// Fault injection: SIGKILL a planner before the tick is published, and make
/// sure it is dead, so it cannot answer this tick: the outcome does not
/// depend on how fast the kill lands.
fn kill_planner(node: &Node<Ipc>, sim: &mut Sim, robot: usize) {
    let Some(pid) = services::live_node_pid(node, &node_names::planner(robot as u32)) else {
        warn!(
            robot,
            tick = sim.tick,
            "scheduled kill: robot has no live planner"
        );
        return;
    };
    info!(
        robot,
        pid,
        tick = sim.tick,
        "fault injection: SIGKILL to the planner"
    );
    // SAFETY: kill(2) with a pid iceoryx2 reported for this fleet's node.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    sim.mark_killed(robot);
    let until = Instant::now() + Duration::from_secs(2);
    while services::pid_alive(pid) && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Holds the tick until robot `robot`'s restarted planner has a publisher,
/// at most `deadline`.
fn await_rejoin(waitset: &WaitSet<Ipc>, ports: &Ports, robot: usize, deadline: Duration) {
    let until = Instant::now() + deadline;
    while ports.plan_services[robot]
        .dynamic_config()
        .number_of_publishers()
        == 0
    {
        let now = Instant::now();
        if now >= until {
            warn!(
                robot,
                "the restarted planner did not join within the deadline"
            );
            return;
        }
        // The new planner says hello on the plan event.
        let _ = waitset.wait_and_process_once_with_timeout(
            |_| {
                let _ = ports.ready.try_wait(|_| {});
                CallbackProgression::Continue
            },
            (until - now).min(Duration::from_millis(5)),
        );
    }
}
