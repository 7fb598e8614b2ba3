//! The planner process: one per robot. It blocks until a new world state
//! arrives, reads it in place in shared memory, decides its robot's next
//! point (an EABC step, inside the safety layer's region unless the
//! scenario says `safety = "none"`, or an ORCA step) and publishes the plan.

use crate::deadlock::{DeadlockBreaker, DeadlockInputs, MovingBody};
use crate::objective::{can_contribute, ObstacleTerm, PlanningObjective, Terms, Weights};
use crate::orca::{orca_step, OrcaNeighbour, OrcaRequest};
use crate::safety::{Body, SafeRegion, SafetyInputs};
use crate::{plan_step, EabcParams, StepRequest};
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use nalgebra::Vector2;
use shared::clock::monotonic_ns;
use shared::exit::BadInput;
use shared::seed::step_seed;
use shared::services::{self, node_names, Access, Ipc};
use shared::{
    FleetName, Phase, Plan, PlannerAlgorithm, RobotState, RobotStatus, SafetyLayer, WorldBody,
    WorldHeader,
};
use std::time::{Duration, Instant};
use tracing::{info, info_span, trace, warn};

/// `planner`: plans for one robot of a running fleet.
#[derive(Debug, Clone, clap::Args)]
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
    #[arg(long, value_parser = parse_fault, hide = true)]
    pub fault: Option<Fault>,
}

/// Test fixtures: ways a planner can go wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// Abort the process (no cleanup) when asked for a plan at this tick.
    CrashAt(u64),
    /// Never answer, but stay alive.
    Hang,
    /// Answer with NaN targets.
    Nan,
    /// Answer with a target beyond the step radius.
    Far,
    /// Answer on our service in another robot's name.
    WrongId,
    /// Answer this many milliseconds late.
    LateMs(u64),
}

fn parse_fault(s: &str) -> Result<Fault, String> {
    let (kind, value) = s.split_once('=').unwrap_or((s, ""));
    let number = || {
        value
            .parse::<u64>()
            .map_err(|_| format!("{kind} needs a number: {kind}=N"))
    };
    Ok(match kind {
        "crash-at" => Fault::CrashAt(number()?),
        "hang" => Fault::Hang,
        "nan" => Fault::Nan,
        "far" => Fault::Far,
        "wrong-id" => Fault::WrongId,
        "late-ms" => Fault::LateMs(number()?),
        _ => return Err(format!("unknown fault {s:?}")),
    })
}

/// How often a waiting planner checks that the world is still alive.
const WORLD_CHECK: Duration = Duration::from_millis(400);

pub fn run(args: PlannerArgs) -> anyhow::Result<i32> {
    services::quiet_iceoryx2_logs();
    let span = info_span!("planner", robot = args.robot);
    let _enter = span.enter();
    let fleet = FleetName::new(&args.fleet)?;
    let robot = args.robot;
    let node = services::node_with(
        &fleet,
        &node_names::planner(robot),
        SignalHandlingMode::HandleTerminationRequests,
        services::DeadNodeCleanup::Explicit,
    )?;

    // The world creates the services; it may not be up yet.
    let timeout = Duration::from_millis(args.connect_timeout_ms);
    let Some(state_service) = services::await_world_service(&node, &fleet, timeout, || {
        services::world_state(&node, &fleet, Access::Open)
    })?
    else {
        return Ok(shared::exit::INTERRUPTED);
    };
    let plan_service = services::plan(&node, &fleet, robot, Access::Open)
        .map_err(|e| BadInput(format!("fleet {fleet} has no robot {robot} ({e})")))?;
    let subscriber = state_service
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("cannot subscribe to the world state: {e:?}"))?;
    let tick_listener = services::world_tick(&node, &fleet, Access::Open)?
        .listener_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("cannot listen for ticks: {e:?}"))?;
    let ready = services::plans_ready(&node, &fleet, Access::Open)?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("cannot create the plan notifier: {e:?}"))?;
    // The publisher comes last: the world takes it as "this planner is
    // ready", so by then the subscriber and listener must exist.
    // A dead predecessor the world has not cleaned up yet still holds the
    // one publisher slot: clean once, then try again.
    let publisher = match plan_service.publisher_builder().create() {
        Ok(p) => p,
        Err(_) => {
            node.try_cleanup_dead_nodes();
            plan_service.publisher_builder().create().map_err(|e| {
                BadInput(format!(
                    "robot {robot} of fleet {fleet} already has a live planner ({e:?}); \
                     one robot takes exactly one planner: stop the other one first"
                ))
            })?
        }
    };
    let ready_id = EventId::new(robot as usize);
    // Say hello, so a world waiting for its fleet looks again at once.
    let _ = ready.notify_with_custom_event_id(ready_id);

    let waitset = WaitSetBuilder::new()
        .create::<Ipc>()
        .map_err(|e| anyhow::anyhow!("cannot create a WaitSet: {e:?}"))?;
    let tick_guard = waitset
        .attach_notification(&tick_listener)
        .map_err(|e| anyhow::anyhow!("cannot attach the tick listener: {e:?}"))?;
    let check_guard = waitset
        .attach_interval(WORLD_CHECK)
        .map_err(|e| anyhow::anyhow!("cannot attach the world check: {e:?}"))?;
    info!(fleet = %fleet, "planner connected");

    let mut state = PlannerState::default();
    let mut world = services::WorldWatch::new(&node);
    let ctx = Ctx {
        robot,
        fleet: &fleet,
        fault: args.fault,
        subscriber: &subscriber,
        publisher: &publisher,
        ready: &ready,
        ready_id,
    };
    loop {
        // Look before waiting: a planner that (re)joins finds the current
        // tick in the service's history without any event.
        if let Some(code) = ctx.handle_newest(&mut state)? {
            return Ok(code);
        }
        let mut check_due = false;
        let result = waitset
            .wait_and_process_once(|id| {
                if id.has_event_from(&tick_guard) {
                    let _ = tick_listener.try_wait(|_| {});
                } else if id.has_event_from(&check_guard) {
                    check_due = true;
                }
                CallbackProgression::Continue
            })
            .map_err(|e| anyhow::anyhow!("waiting for the world failed: {e:?}"))?;
        if result == WaitSetRunResult::TerminationRequest {
            info!("termination requested");
            return Ok(shared::exit::INTERRUPTED);
        }
        // The final sample may have arrived with the timer: read it first.
        if check_due {
            if let Some(code) = ctx.handle_newest(&mut state)? {
                return Ok(code);
            }
        }
        if check_due && !world.alive(&node) {
            warn!("the world process is gone; exiting");
            eprintln!("planner {robot}: the world of fleet {fleet} is gone, exiting");
            return Ok(shared::exit::FAILED);
        }
    }
}

/// What a planner carries from one tick to the next: scratch buffers, so
/// the tick path does not allocate.
#[derive(Default)]
struct PlannerState {
    last_tick: Option<u64>,
    others: Vec<Vector2<f64>>,
    obstacles: Vec<ObstacleTerm>,
    robot_bodies: Vec<Body>,
    obstacle_bodies: Vec<Body>,
    /// Deadlock breaking's view: robots not arrived (a held one, velocity
    /// 0, is a standing conflict), and the bodies (obstacles, arrived
    /// robots) that decide a detour's side.
    moving_robots: Vec<MovingBody>,
    side_bodies: Vec<MovingBody>,
    neighbours: Vec<OrcaNeighbour>,
    deadlock: DeadlockBreaker,
    rejected_states: u64,
}

/// The decision this planner makes, from the settings on the wire.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Decision {
    /// The paper's EABC step, on the plain disk or the safe region.
    Eabc {
        safe: bool,
    },
    Orca,
}

fn decision(algorithm: u32, safety: u32) -> Option<Decision> {
    Some(match PlannerAlgorithm::from_wire(algorithm)? {
        PlannerAlgorithm::Eabc => Decision::Eabc {
            safe: SafetyLayer::from_wire(safety)? == SafetyLayer::Bvc,
        },
        PlannerAlgorithm::Orca => Decision::Orca,
    })
}

struct Ctx<'a> {
    robot: u32,
    fleet: &'a FleetName,
    fault: Option<Fault>,
    subscriber: &'a services::WorldStateSubscriber,
    publisher: &'a services::PlanPublisher,
    ready: &'a iceoryx2::port::notifier::Notifier<Ipc>,
    ready_id: EventId,
}

impl Ctx<'_> {
    /// Plans for the newest world state, if it is new. Returns an exit code
    /// when the planner should stop.
    fn handle_newest(&self, state: &mut PlannerState) -> anyhow::Result<Option<i32>> {
        let robot = self.robot;
        let fleet = self.fleet;
        let mut newest = None;
        while let Some(sample) = self
            .subscriber
            .receive()
            .map_err(|e| anyhow::anyhow!("cannot receive the world state: {e:?}"))?
        {
            newest = Some(sample);
        }
        let Some(sample) = newest else {
            return Ok(None);
        };
        let receive_ns = monotonic_ns();
        let header: &WorldHeader = sample.user_header();
        let body: &WorldBody = sample.payload();
        let phase = match header.check() {
            Ok(p) => p,
            Err(e) => {
                state.rejected_states += 1;
                warn!(
                    rejected_states = state.rejected_states,
                    "ignored a world state: {e}"
                );
                return Ok(None);
            }
        };
        if phase != Phase::Running {
            info!(tick = header.tick, ?phase, "world finished; exiting");
            return Ok(Some(shared::exit::OK));
        }
        if state.last_tick.is_some_and(|t| header.tick <= t) {
            return Ok(None);
        }
        let Some(me) = body.robots(header).get(robot as usize) else {
            return Err(BadInput(format!(
                "fleet {fleet} has {} robots, there is no robot {robot}",
                header.robot_count
            ))
            .into());
        };
        state.last_tick = Some(header.tick);
        match RobotStatus::from_wire(me.status) {
            Some(RobotStatus::Arrived) | Some(RobotStatus::PlannerLost) => return Ok(None),
            None => {
                state.rejected_states += 1;
                warn!(
                    rejected_states = state.rejected_states,
                    status = me.status,
                    "ignored a world state with an unknown robot status"
                );
                return Ok(None);
            }
            _ => {}
        }
        match self.fault {
            Some(Fault::CrashAt(t)) if header.tick >= t => {
                eprintln!(
                    "planner {robot}: crashing on purpose at tick {}",
                    header.tick
                );
                std::process::abort();
            }
            Some(Fault::Hang) => return Ok(None),
            _ => {}
        }

        let settings = &header.planner;
        let Some(decision) = decision(settings.algorithm, settings.safety) else {
            state.rejected_states += 1;
            warn!(
                rejected_states = state.rejected_states,
                algorithm = settings.algorithm,
                safety = settings.safety,
                "ignored a world state with an unknown planner setting"
            );
            return Ok(None);
        };
        let started = Instant::now();
        let (target, terms, evaluations) = plan(
            state,
            decision,
            header,
            body.robots(header),
            body,
            me,
            robot,
        );
        let compute_ns = started.elapsed().as_nanos() as u64;
        let far = (me.position[0], me.position[1], settings.step_radius);
        let compute_end_ns = monotonic_ns();
        let mut plan = Plan {
            robot_id: robot,
            _reserved: 0,
            tick: header.tick,
            target: [target.x, target.y],
            g: terms.g,
            g1: terms.g1,
            g2: terms.g2,
            g3: terms.g3,
            evaluations,
            receive_ns,
            compute_end_ns,
            send_ns: 0,
            compute_ns,
        };
        drop(sample);
        match self.fault {
            Some(Fault::Nan) => plan.target = [f64::NAN, f64::NAN],
            Some(Fault::Far) => plan.target = [far.0 + 10.0 * far.2, far.1],
            Some(Fault::WrongId) => plan.robot_id = robot + 1,
            Some(Fault::LateMs(ms)) => std::thread::sleep(Duration::from_millis(ms)),
            _ => {}
        }
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| anyhow::anyhow!("cannot loan a plan sample: {e:?}"))?;
        plan.send_ns = monotonic_ns();
        sample
            .write_payload(plan)
            .send()
            .map_err(|e| anyhow::anyhow!("cannot send the plan: {e:?}"))?;
        let _ = self.ready.notify_with_custom_event_id(self.ready_id);
        Ok(None)
    }
}

/// Makes this tick's decision from the snapshot, read in place in shared
/// memory. Returns the target, the paper's objective terms at it, and the
/// objective evaluations used.
fn plan(
    state: &mut PlannerState,
    decision: Decision,
    header: &WorldHeader,
    robots: &[RobotState],
    body: &WorldBody,
    me: &RobotState,
    robot: u32,
) -> (Vector2<f64>, Terms, u64) {
    let settings = &header.planner;
    let position = Vector2::new(me.position[0], me.position[1]);
    let goal = Vector2::new(me.goal[0], me.goal[1]);
    let r = settings.step_radius;
    let weights = Weights {
        goal: settings.weights[0],
        obstacle: settings.weights[1],
        robot: settings.weights[2],
    };
    let vector = |v: [f64; 2]| Vector2::new(v[0], v[1]);
    let obstacles = body.obstacles(header);
    // Keep only what can matter to the paper's objective.
    state.others.clear();
    state.others.extend(
        robots
            .iter()
            .filter(|o| o.id != robot)
            .map(|o| vector(o.position))
            .filter(|&p| can_contribute(position, r, p, settings.robot_safety)),
    );
    state.obstacles.clear();
    state.obstacles.extend(obstacles.iter().filter_map(|o| {
        let center = vector(o.center);
        can_contribute(position, r, center, o.safety).then_some(ObstacleTerm {
            center,
            safety: o.safety,
        })
    }));
    match decision {
        Decision::Eabc { safe } => {
            // The safety layer's and deadlock breaking's views of the
            // others, in one pass over each list.
            let (safe_region, plan_goal) = if safe {
                // A robot farther than this cannot cut the cell (the
                // layer's own exact culling): skip it before copying.
                let reach =
                    |other_radius: f64| 2.0 * r + me.radius + other_radius + settings.safety_margin;
                state.robot_bodies.clear();
                state.obstacle_bodies.clear();
                state.moving_robots.clear();
                state.side_bodies.clear();
                // At most 64 obstacles, all kept: the layer drops cuts that
                // miss the step disk, and a detour's side looks farther.
                for o in obstacles {
                    state.obstacle_bodies.push(Body {
                        center: vector(o.center),
                        radius: o.radius,
                        velocity: vector(o.velocity),
                        course_time: o.course_time,
                    });
                    state.side_bodies.push(MovingBody {
                        position: vector(o.center),
                        velocity: vector(o.velocity),
                        radius: o.radius,
                    });
                }
                for o in robots.iter().filter(|o| o.id != robot) {
                    let body = MovingBody {
                        position: vector(o.position),
                        velocity: vector(o.velocity),
                        radius: o.radius,
                    };
                    if (body.position - position).norm() < reach(o.radius) {
                        state
                            .robot_bodies
                            .push(Body::still(body.position, o.radius));
                    }
                    if o.status == RobotStatus::Arrived as u32 {
                        // Stopped for good: a body to go round.
                        state.side_bodies.push(MovingBody {
                            velocity: Vector2::zeros(),
                            ..body
                        });
                    } else {
                        state.moving_robots.push(body);
                    }
                }
                let region = SafeRegion::new(&SafetyInputs {
                    position,
                    radius: me.radius,
                    step_radius: r,
                    robots: &state.robot_bodies,
                    obstacles: &state.obstacle_bodies,
                    dt: settings.dt,
                    margin: settings.safety_margin,
                    turn_around: settings.turn_around,
                });
                // Deadlocks come from the cells; the paper's planner has none.
                let plan_goal = state.deadlock.goal(&DeadlockInputs {
                    tick: header.tick,
                    position,
                    radius: me.radius,
                    goal,
                    step_radius: r,
                    dt: settings.dt,
                    margin: settings.safety_margin,
                    robots: &state.moving_robots,
                    bodies: &state.side_bodies,
                    region: &region,
                });
                trace!(
                    tick = header.tick,
                    sub_goal = ?plan_goal,
                    detour = plan_goal != goal,
                    cuts = region.planes().len(),
                    "sub-goal"
                );
                (Some(region), plan_goal)
            } else {
                (None, goal)
            };
            let params = EabcParams::from(settings);
            let result = plan_step(&StepRequest {
                position,
                goal: plan_goal,
                others: &state.others,
                obstacles: &state.obstacles,
                weights,
                robot_safety: settings.robot_safety,
                step_radius: r,
                params: &params,
                seed: step_seed(settings.seed, robot, header.tick),
                safe_region: safe_region.as_ref(),
            });
            // Report the objective towards the real goal, so that plots
            // and the monitor do not see a detour as a jump in g.
            let terms = if plan_goal == goal {
                result.terms
            } else {
                objective_terms(state, goal, weights, settings.robot_safety, result.target)
            };
            (result.target, terms, result.evaluations)
        }
        Decision::Orca => {
            // orca_step itself drops what cannot matter within its horizon.
            state.neighbours.clear();
            state.neighbours.extend(
                robots
                    .iter()
                    .filter(|o| o.id != robot)
                    .map(|o| OrcaNeighbour {
                        position: vector(o.position),
                        velocity: vector(o.velocity),
                        radius: o.radius,
                        cooperative: true,
                    })
                    .chain(obstacles.iter().map(|o| OrcaNeighbour {
                        position: vector(o.center),
                        velocity: vector(o.velocity),
                        radius: o.radius,
                        cooperative: false,
                    })),
            );
            let out = orca_step(&OrcaRequest {
                position,
                velocity: vector(me.velocity),
                radius: me.radius,
                goal,
                step_radius: r,
                dt: settings.dt,
                time_horizon: settings.orca_time_horizon,
                neighbours: &state.neighbours,
                margin: settings.safety_margin,
                jitter: orca_jitter(
                    step_seed(settings.seed, robot, header.tick),
                    r / settings.dt,
                ),
            });
            let terms = objective_terms(state, goal, weights, settings.robot_safety, out.target);
            (out.target, terms, 0)
        }
    }
}

/// RVO2's symmetry breaking: a perturbation of 1e-4 of the preferred speed
/// in a random direction, drawn from this step's seed so runs reproduce.
fn orca_jitter(seed: u64, max_speed: f64) -> Vector2<f64> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let angle = rng.gen::<f64>() * std::f64::consts::TAU;
    let size = rng.gen::<f64>() * 1e-4 * max_speed;
    Vector2::new(angle.cos(), angle.sin()) * size
}

/// The paper's objective terms at `at`, for the plan's report.
fn objective_terms(
    state: &PlannerState,
    goal: Vector2<f64>,
    weights: Weights,
    robot_safety: f64,
    at: Vector2<f64>,
) -> Terms {
    PlanningObjective::new(goal, weights, robot_safety, &state.others, &state.obstacles).terms(at)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_parse() {
        assert_eq!(parse_fault("crash-at=3"), Ok(Fault::CrashAt(3)));
        assert_eq!(parse_fault("late-ms=250"), Ok(Fault::LateMs(250)));
        assert_eq!(parse_fault("hang"), Ok(Fault::Hang));
        assert!(parse_fault("crash-at").is_err());
        assert!(parse_fault("explode").is_err());
    }
}
