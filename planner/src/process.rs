//! The planner process: one per robot. It blocks until a new world state
//! arrives, reads it in place in shared memory, lets [`crate::decide`]
//! choose its robot's next point, and publishes the plan.

use crate::decide::{Decider, Method, Snapshot};
use crate::fault::{self, Fault, OnTick};
use anyhow::Context;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use runtime::exit::BadInput;
use runtime::lifecycle::{self, WorldWatch};
use runtime::signals;
use shared::clock::monotonic_ns;
use shared::services::{
    self, node_names, Access, Ipc, PlanPublisher, PlanService, WorldStateService,
    WorldStateSubscriber,
};
use shared::{FleetName, Phase, Plan, RobotState, RobotStatus, WorldView};
use std::time::{Duration, Instant};
use tracing::{info, info_span, warn};

/// How long a starting planner waits for the world's reaper to remove what
/// a dead predecessor left, and then for its own removal of it.
const DEAD_PREDECESSOR_CLEANUP: Duration = Duration::from_secs(2);

/// `planner`: plans for one robot of a running fleet.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct PlannerArgs {
    /// Fleet name, as given to the world.
    #[arg(long)]
    pub fleet: String,
    /// The robot to plan for (0-based, in scenario order).
    #[arg(long)]
    pub robot: u32,
    /// How long to wait for the world to appear.
    #[arg(long, default_value_t = 10_000)]
    pub connect_timeout_ms: u64,
    /// Misbehave on purpose, for fault-injection tests.
    #[arg(long, hide = true)]
    pub fault: Option<Fault>,
}

impl PlannerArgs {
    /// Arguments for robot `robot` of `fleet` with defaults for the rest.
    pub fn new(fleet: &str, robot: u32) -> Self {
        Self {
            fleet: fleet.to_string(),
            robot,
            connect_timeout_ms: 10_000,
            fault: None,
        }
    }

    /// The command line that parses back into exactly these arguments.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = vec![
            "--fleet".into(),
            self.fleet.clone(),
            "--robot".into(),
            self.robot.to_string(),
            "--connect-timeout-ms".into(),
            self.connect_timeout_ms.to_string(),
        ];
        if let Some(fault) = self.fault {
            a.extend(["--fault".into(), fault.to_string()]);
        }
        a
    }
}

pub fn run(args: PlannerArgs) -> anyhow::Result<i32> {
    let span = info_span!("planner", robot = args.robot);
    let _enter = span.enter();
    let fleet = FleetName::new(&args.fleet)?;
    // Stopped before it got going (a launcher stopping a fleet that is
    // still starting): nothing made, nothing to undo.
    if signals::received().is_some() {
        return Ok(signals::stop_code());
    }
    let node = services::node_with(
        &fleet,
        &node_names::planner(args.robot),
        services::DeadNodeCleanup::Explicit,
    )?;
    let timeout = Duration::from_millis(args.connect_timeout_ms);
    let ports = match Ports::open(&node, &fleet, args.robot, timeout) {
        Ok(Some(ports)) => ports,
        Ok(None) => return Ok(signals::stop_code()),
        // A stopping world removes its services, which can fail an open
        // made at that moment: with a signal that is no error.
        Err(_) if signals::received().is_some() => return Ok(signals::stop_code()),
        Err(e) => return Err(e),
    };
    let waitset = services::waitset().context("cannot create a WaitSet")?;
    let _signal_guard = signals::attach(&waitset).context("cannot watch for signals")?;
    let tick_guard = waitset
        .attach_notification(&ports.ticks)
        .context("cannot attach the tick listener")?;
    let check_guard = waitset
        .attach_interval(lifecycle::WORLD_CHECK)
        .context("cannot attach the world check")?;
    info!(fleet = %fleet, "planner connected");

    let mut planner = Planner {
        fleet: fleet.clone(),
        robot: args.robot,
        fault: args.fault,
        leaks: fault::Leaks::default(),
        decider: Decider::default(),
        last_tick: None,
        rejected_states: 0,
    };
    let mut world = WorldWatch::of_world_state(&ports.state_service);
    loop {
        // Look before waiting: a planner that (re)joins finds the current
        // tick in the service's history without any event.
        if let Some(code) = planner.plan_newest(&ports)? {
            return Ok(code);
        }
        if signals::received().is_some() {
            info!("stopped by a signal");
            return Ok(signals::stop_code());
        }
        let mut check_due = false;
        waitset
            .wait_and_process_once(|id| {
                if id.has_event_from(&tick_guard) {
                    let _ = ports.ticks.try_wait(|_| {});
                } else if id.has_event_from(&check_guard) {
                    check_due = true;
                }
                CallbackProgression::Continue
            })
            .context("waiting for the world failed")?;
        if check_due && !world.alive(&node) {
            // The final sample may have come with the timer: it decides
            // the exit code if it is there.
            if let Some(code) = planner.plan_newest(&ports)? {
                return Ok(code);
            }
            warn!("the world process is gone; exiting");
            eprintln!(
                "planner {}: the world of fleet {fleet} is gone, exiting",
                args.robot
            );
            return Ok(runtime::exit::FAILED);
        }
    }
}

/// The planner's ports in its fleet.
struct Ports {
    state_service: WorldStateService,
    states: WorldStateSubscriber,
    ticks: Listener<Ipc>,
    plans: PlanPublisher,
    ready: Notifier<Ipc>,
    ready_id: EventId,
}

impl Ports {
    /// Joins the fleet as robot `robot`'s planner, waiting up to `timeout`
    /// for the world; `None` if a signal came first.
    fn open(
        node: &Node<Ipc>,
        fleet: &FleetName,
        robot: u32,
        timeout: Duration,
    ) -> anyhow::Result<Option<Self>> {
        // The world creates the services; it may not be up yet.
        let Some(state_service) = lifecycle::await_world_service(fleet, timeout, || {
            services::world_state(node, fleet, Access::Open)
        })?
        else {
            return Ok(None);
        };
        let plan_service = match services::plan(node, fleet, robot, Access::Open) {
            Ok(service) => service,
            Err(_) if signals::received().is_some() => return Ok(None),
            // The world state went with the world: it ended as we joined.
            Err(e) if services::world_state(node, fleet, Access::Open).is_err() => {
                return Err(e).with_context(|| {
                    format!("the world of fleet {fleet} went away while planner {robot} joined")
                })
            }
            Err(e) => {
                return Err(e).context(BadInput(format!("fleet {fleet} has no robot {robot}")))
            }
        };
        let states = state_service
            .subscriber_builder()
            .create()
            .context("cannot subscribe to the world state")?;
        let ticks = services::world_tick(node, fleet, Access::Open)?
            .listener_builder()
            .create()
            .context("cannot listen for ticks")?;
        let ready = services::plans_ready(node, fleet, Access::Open)?
            .notifier_builder()
            .create()
            .context("cannot create the plan notifier")?;
        // The publisher comes last: the world takes it as "this planner is
        // ready", so by then the subscriber and listener must exist.
        let plans = plan_publisher(node, &plan_service).with_context(|| {
            BadInput(format!(
                "robot {robot} of fleet {fleet} already has a live planner; \
                 one robot takes exactly one planner: stop the other one first"
            ))
        })?;
        let ready_id = EventId::new(robot as usize);
        // Say hello, so a world waiting for its fleet looks again at once.
        let _ = ready.notify_with_custom_event_id(ready_id);
        Ok(Some(Self {
            state_service,
            states,
            ticks,
            plans,
            ready,
            ready_id,
        }))
    }
}

/// The robot's plan publisher, in the service's one publisher slot. A dead
/// predecessor holds the slot until what it left is removed, which the
/// world's reaper does within a few hundred milliseconds in a fleet of a
/// thousand (in the idle class): wait for that, then do it here. Removing
/// it here first would take a scan of every node of the machine at normal
/// priority, CPU the other planners need mid-tick. A live holder is a
/// second planner for the robot: an error at once.
fn plan_publisher(node: &Node<Ipc>, service: &PlanService) -> anyhow::Result<PlanPublisher> {
    let until = Instant::now() + DEAD_PREDECESSOR_CLEANUP;
    loop {
        let err = match service.publisher_builder().create() {
            Ok(publisher) => return Ok(publisher),
            Err(e) => e,
        };
        if lifecycle::publisher_pid(service).is_some_and(lifecycle::pid_alive) {
            return Err(err.into());
        }
        if Instant::now() >= until || signals::received().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    node.blocking_cleanup_dead_nodes(DEAD_PREDECESSOR_CLEANUP);
    Ok(service.publisher_builder().create()?)
}

/// One robot's planner between ticks.
struct Planner {
    fleet: FleetName,
    robot: u32,
    fault: Option<Fault>,
    /// What a leaking planner (a test fixture) has kept.
    leaks: fault::Leaks,
    decider: Decider,
    last_tick: Option<u64>,
    /// World states not trusted (counts out of range, unknown values).
    rejected_states: u64,
}

/// What to do with a world state.
enum Verdict<'a> {
    /// Plan for this robot with this method.
    Plan(&'a RobotState, Method),
    /// Nothing to do this time (a repeat, an arrived or lost robot, a
    /// state not trusted).
    Skip,
    /// The world said its last word: exit with this code.
    Exit(i32),
}

impl Planner {
    /// Plans for the newest world state, if it is new. Returns an exit
    /// code when the planner should stop: 0 when the world finished, the
    /// interrupted code when it was aborted.
    fn plan_newest(&mut self, ports: &Ports) -> anyhow::Result<Option<i32>> {
        let mut newest = None;
        while let Some(sample) = ports
            .states
            .receive()
            .context("cannot receive the world state")?
        {
            newest = Some(sample);
        }
        let Some(sample) = newest else {
            return Ok(None);
        };
        let receive_ns = monotonic_ns();
        let view = match WorldView::new(sample.user_header(), sample.payload()) {
            Ok(view) => view,
            Err(e) => {
                self.reject(format_args!("{e}"));
                return Ok(None);
            }
        };
        let header = view.header;
        let (me, method) = match self.judge(&view)? {
            Verdict::Plan(me, method) => (me, method),
            Verdict::Skip => return Ok(None),
            Verdict::Exit(code) => return Ok(Some(code)),
        };
        match fault::on_tick(self.fault, header.tick) {
            OnTick::Plan => {}
            OnTick::Skip => return Ok(None),
            OnTick::Crash => {
                eprintln!(
                    "planner {}: crashing on purpose at tick {}",
                    self.robot, header.tick
                );
                std::process::abort();
            }
            OnTick::Exit => {
                eprintln!(
                    "planner {}: exiting on purpose at tick {}",
                    self.robot, header.tick
                );
                return Ok(Some(runtime::exit::FAILED));
            }
        }
        let snapshot = Snapshot {
            tick: header.tick,
            settings: &header.planner,
            robots: view.robots(),
            obstacles: view.obstacles(),
            index: Some(&view),
        };
        let started = Instant::now();
        let decision = match self.decider.decide(method, &snapshot, me) {
            Ok(decision) => decision,
            Err(e) => {
                self.reject(format_args!("{e}"));
                return Ok(None);
            }
        };
        let compute_ns = started.elapsed().as_nanos() as u64;
        let mut plan = Plan {
            robot_id: self.robot,
            asks_way_of: decision.asks_way_of.map_or(0, |k| k + 1),
            tick: header.tick,
            target: [decision.target.x, decision.target.y],
            g: decision.terms.g,
            g1: decision.terms.g1,
            g2: decision.terms.g2,
            g3: decision.terms.g3,
            evaluations: decision.evaluations,
            receive_ns,
            compute_end_ns: monotonic_ns(),
            send_ns: 0,
            compute_ns,
        };
        let (position, step_radius, tick) = (me.position, header.planner.step_radius, header.tick);
        // The world may write the next state into this sample's memory
        // once it is released: everything needed is copied out by now.
        drop(sample);
        fault::spoil(self.fault, &mut plan, position, step_radius);
        let loan = ports
            .plans
            .loan_uninit()
            .context("cannot loan a plan sample")?;
        plan.send_ns = monotonic_ns();
        loan.write_payload(plan)
            .send()
            .context("cannot send the plan")?;
        let _ = ports.ready.notify_with_custom_event_id(ports.ready_id);
        self.leaks
            .grow(self.fault, &self.fleet, self.robot, tick)
            .context("the leak fault cannot create its file")?;
        Ok(None)
    }

    /// Decides whether and how to plan for a world state from another
    /// process, trusting nothing in it that was not checked.
    fn judge<'a>(&mut self, view: &WorldView<'a>) -> anyhow::Result<Verdict<'a>> {
        let header = view.header;
        match view.phase {
            Phase::Finished => return Ok(Verdict::Exit(runtime::exit::OK)),
            Phase::Aborted => return Ok(Verdict::Exit(runtime::exit::INTERRUPTED)),
            Phase::Running => {}
        }
        if self.last_tick.is_some_and(|t| header.tick <= t) {
            return Ok(Verdict::Skip);
        }
        let robot = self.robot;
        let Some(me) = view.robots().get(robot as usize) else {
            return Err(BadInput(format!(
                "the fleet has {} robots, there is no robot {robot}",
                header.robot_count
            ))
            .into());
        };
        self.last_tick = Some(header.tick);
        // The id seeds the robot's random stream and tells it apart from
        // the others: a state with another robot in its slot is bad.
        if me.id != robot {
            return Ok(self.reject(format_args!("robot {robot}'s slot holds robot {}", me.id)));
        }
        match RobotStatus::from_wire(me.status) {
            // An arrived robot plans only to make way and to return.
            Some(RobotStatus::Arrived) if !me.making_way() => return Ok(Verdict::Skip),
            Some(RobotStatus::PlannerLost) => return Ok(Verdict::Skip),
            Some(_) => {}
            None => return Ok(self.reject(format_args!("unknown robot status {}", me.status))),
        }
        let settings = &header.planner;
        match Method::of(settings) {
            Some(method) => Ok(Verdict::Plan(me, method)),
            None => Ok(self.reject(format_args!(
                "unknown planner setting (algorithm {}, safety {})",
                settings.algorithm, settings.safety
            ))),
        }
    }

    /// Counts and logs a world state not to be trusted; planning goes on.
    fn reject<'a>(&mut self, why: std::fmt::Arguments) -> Verdict<'a> {
        self.rejected_states += 1;
        warn!(
            rejected_states = self.rejected_states,
            "ignored a world state: {why}"
        );
        Verdict::Skip
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: PlannerArgs,
    }

    /// `new` has the command line's defaults.
    #[test]
    fn new_has_the_command_line_defaults() {
        let parsed = Cli::try_parse_from(["planner", "--fleet", "f", "--robot", "3"])
            .unwrap()
            .args;
        assert_eq!(parsed, PlannerArgs::new("f", 3));
    }

    /// What the launcher means is what the planner parses.
    #[test]
    fn arguments_survive_the_command_line() {
        let plain = PlannerArgs::new("f", 3);
        let faulty = PlannerArgs {
            connect_timeout_ms: 1,
            fault: Some(Fault::LateMs(250)),
            ..plain.clone()
        };
        for args in [plain, faulty] {
            let argv = std::iter::once("planner".to_string()).chain(args.to_args());
            assert_eq!(Cli::try_parse_from(argv).unwrap().args, args);
        }
    }
}
