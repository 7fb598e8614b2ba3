//! The network endpoint, one process per host: `fleet link --side fleet`
//! beside the world (started by `fleet run --remote`), `fleet link --side
//! join` on a joined host (started by `fleet join`).
//!
//! On the fleet's host it forwards every world state to the network and
//! publishes each remote robot's plans into that robot's plan service, as
//! the robot's one publisher, which it holds exactly while the robot's
//! planner is present on its host. On a joined host it is the local stand-in
//! for the world: it creates the fleet's services, sized from the fleet's
//! presence token, publishes the states that arrive, and forwards the plans
//! of its planners. Each side wakes its own processes after the sample is
//! in its shared memory.

use crate::wake::{Inbox, Mailbox};
use anyhow::Context;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use runtime::exit::BadInput;
use runtime::lifecycle;
use runtime::signals;
use shared::args::RobotList;
use shared::remote::{self, Keys};
use shared::services::{
    self, node_names, Access, Capacity, Ipc, PlanPublisher, PlanService, PlanSubscriber,
};
use shared::{FleetName, Phase};
use std::time::{Duration, Instant};
use tracing::{info, warn};
use zenoh::liveliness::LivelinessToken;
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};
use zenoh::Wait;

/// Which host this endpoint serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Side {
    /// Beside the world: listens for joined hosts.
    Fleet,
    /// On a joined host: connects to the fleet's host.
    Join,
}

/// `fleet link`: the network endpoint of one host.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct LinkArgs {
    /// Fleet name, as given to the world.
    #[arg(long)]
    pub fleet: String,
    #[arg(long, value_enum)]
    pub side: Side,
    /// Fleet side: where to listen (tcp/ADDR:PORT). Join side: where the
    /// fleet's host listens.
    #[arg(long)]
    pub endpoint: String,
    /// The robots planned on joined hosts (fleet side) or on this host
    /// (join side), e.g. 3,4.
    #[arg(long)]
    pub robots: RobotList,
    /// Join side: the name of this host's own iceoryx2 domain of the fleet
    /// (default: the fleet's name). Another name lets a joined "host" share
    /// a machine with the fleet.
    #[arg(long)]
    pub local_fleet: Option<String>,
    /// Join side: this host's name, in keys and reports.
    #[arg(long, default_value = "local")]
    pub host: String,
    /// Fleet side: a joined host's robots, [HOST=]ROBOTS (repeatable). A
    /// group with a name is held only by the host of that name.
    #[arg(long = "group", value_name = "[HOST=]ROBOTS")]
    pub groups: Vec<shared::args::HostGroup>,
    /// Fleet side: the fleet's robots and obstacles (ROBOTS,OBSTACLES).
    #[arg(long, value_parser = capacity, default_value = "0,0")]
    pub capacity: Capacity,
    /// How long to wait for the other side at start-up.
    #[arg(long, default_value_t = 30_000)]
    pub startup_timeout_ms: u64,
    /// Join side: how long the fleet's host may be unreachable before this
    /// host gives up on it.
    #[arg(long, default_value_t = 30_000)]
    pub world_timeout_ms: u64,
}

fn capacity(text: &str) -> Result<Capacity, String> {
    let (r, o) = text
        .split_once(',')
        .ok_or_else(|| format!("{text:?} is not ROBOTS,OBSTACLES"))?;
    let n = |s: &str| s.parse().map_err(|_| format!("{s:?} is not a count"));
    Ok(Capacity {
        robots: n(r)?,
        obstacles: n(o)?,
    })
}

impl LinkArgs {
    /// The command line (after `fleet link`) that parses back into these.
    pub fn to_args(&self) -> Vec<String> {
        let side = match self.side {
            Side::Fleet => "fleet",
            Side::Join => "join",
        };
        vec![
            "--fleet".into(),
            self.fleet.clone(),
            "--side".into(),
            side.into(),
            "--endpoint".into(),
            self.endpoint.clone(),
            "--robots".into(),
            self.robots.to_string(),
            "--host".into(),
            self.host.clone(),
            "--capacity".into(),
            format!("{},{}", self.capacity.robots, self.capacity.obstacles),
            "--startup-timeout-ms".into(),
            self.startup_timeout_ms.to_string(),
            "--world-timeout-ms".into(),
            self.world_timeout_ms.to_string(),
        ]
        .into_iter()
        .chain(
            self.local_fleet
                .iter()
                .flat_map(|f| ["--local-fleet".to_string(), f.clone()]),
        )
        .chain(
            self.groups
                .iter()
                .flat_map(|g| ["--group".to_string(), g.to_string()]),
        )
        .collect()
    }
}

/// What Zenoh's callbacks hand to the endpoint.
enum Arrival {
    /// A world state, for a joined host.
    State(Vec<u8>),
    /// A plan for the fleet, from `host`.
    Plan {
        robot: u32,
        host: String,
        frame: Vec<u8>,
    },
    /// A planner came to or left `host`.
    Planner {
        robot: u32,
        host: String,
        present: bool,
    },
    /// The fleet's host came or went.
    World { key: String, present: bool },
    /// A key of this fleet that says nothing known.
    Unknown(String),
}

fn present(sample: &Sample) -> bool {
    sample.kind() == SampleKind::Put
}

fn bytes(sample: &Sample) -> Vec<u8> {
    sample.payload().to_bytes().into_owned()
}

pub fn run(args: LinkArgs) -> anyhow::Result<i32> {
    let fleet = FleetName::new(&args.fleet)?;
    remote::check_host(&args.host).map_err(BadInput)?;
    if signals::received().is_some() {
        return Ok(signals::stop_code());
    }
    match args.side {
        Side::Fleet => serve_fleet(&args, &fleet),
        Side::Join => {
            let local = match &args.local_fleet {
                Some(name) => FleetName::new(name)?,
                None => fleet.clone(),
            };
            serve_join(&args, &fleet, &local)
        }
    }
}

/// What the endpoint counted, printed when it leaves.
#[derive(Debug, Default)]
struct Counts {
    states: u64,
    plans: u64,
    /// Frames refused: malformed, for a robot not served here, or from a
    /// host that does not hold the robot.
    rejected: u64,
}

impl Counts {
    fn reject(&mut self, why: std::fmt::Arguments) {
        self.rejected += 1;
        warn!("rejected a frame from the network: {why}");
    }
}

/// One remote robot, on the fleet's side.
struct RemoteRobot {
    id: u32,
    /// The one host that may plan it, when its group is named.
    only_host: Option<String>,
    service: PlanService,
    /// The host whose planner holds the robot, and the robot's publisher.
    held: Option<(String, PlanPublisher)>,
}

fn serve_fleet(args: &LinkArgs, fleet: &FleetName) -> anyhow::Result<i32> {
    let keys = Keys::new(fleet);
    let session = crate::session::open_session(std::slice::from_ref(&args.endpoint), &[])?;
    let node = services::node(fleet, node_names::LINK)?;
    let timeout = Duration::from_millis(args.startup_timeout_ms);
    let Some(state_service) = lifecycle::await_service(fleet, timeout, || {
        services::world_state(&node, fleet, Access::Open)
    })?
    else {
        return Ok(signals::stop_code());
    };
    let states = state_service
        .subscriber_builder()
        .create()
        .context("cannot subscribe to the world state")?;
    let ticks = services::world_tick(&node, fleet, Access::Open)?
        .listener_builder()
        .create()
        .context("cannot listen for ticks")?;
    let ready = services::plans_ready(&node, fleet, Access::Open)?
        .notifier_builder()
        .create()
        .context("cannot create the plan notifier")?;
    let mut robots = Vec::with_capacity(args.robots.0.len());
    for &id in &args.robots.0 {
        let service = services::plan(&node, fleet, id, Access::Open)
            .context(BadInput(format!("fleet {fleet} has no robot {id}")))?;
        let only_host = args
            .groups
            .iter()
            .find(|g| g.robots.0.contains(&id))
            .and_then(|g| g.name.clone());
        robots.push(RemoteRobot {
            id,
            only_host,
            service,
            held: None,
        });
    }

    let (inbox, mailbox) = Inbox::new()?;
    let state_out = session
        .declare_publisher(keys.state())
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(anyhow::Error::from_boxed)
        .context("cannot publish world states")?;
    let _plans_in = subscribe(&session, keys.all_plans(), &mailbox, {
        let keys = keys.clone();
        move |s| match keys.parse_plan(s.key_expr().as_str()) {
            Some((robot, host)) => Arrival::Plan {
                robot,
                host,
                frame: bytes(s),
            },
            None => Arrival::Unknown(s.key_expr().to_string()),
        }
    })?;
    let _planners = watch_presence(&session, keys.any_planner(), &mailbox, {
        let keys = keys.clone();
        move |s| match keys.parse_planner(s.key_expr().as_str()) {
            Some((robot, host)) => Arrival::Planner {
                robot,
                host,
                present: present(s),
            },
            None => Arrival::Unknown(s.key_expr().to_string()),
        }
    })?;
    let _presence = session
        .liveliness()
        .declare_token(keys.world(args.capacity))
        .wait()
        .map_err(anyhow::Error::from_boxed)
        .context("cannot declare the fleet's presence")?;
    info!(endpoint = %args.endpoint, robots = ?args.robots, "link listening for joined hosts");

    let waitset = services::waitset().context("cannot create a WaitSet")?;
    let _signal_guard = signals::attach(&waitset).context("cannot watch for signals")?;
    let tick_guard = waitset
        .attach_notification(&ticks)
        .context("cannot attach the tick listener")?;
    let _inbox_guard = waitset
        .attach_notification(inbox.waitable())
        .context("cannot attach the network inbox")?;
    let mut counts = Counts::default();
    let mut frame = Vec::new();
    while signals::received().is_none() {
        waitset
            .wait_and_process_once(|id| {
                if id.has_event_from(&tick_guard) {
                    let _ = ticks.try_wait(|_| {});
                }
                CallbackProgression::Continue
            })
            .context("waiting failed")?;
        while let Some(sample) = states.receive().context("cannot receive the world state")? {
            remote::encode_state(sample.user_header(), sample.payload(), &mut frame);
            drop(sample);
            state_out
                .put(frame.clone())
                .wait()
                .map_err(anyhow::Error::from_boxed)
                .context("cannot send a world state")?;
            counts.states += 1;
        }
        for arrival in inbox.take() {
            take_for_fleet(arrival, &mut robots, &ready, &mut counts)?;
        }
    }
    info!(?counts, "link stops");
    Ok(signals::stop_code())
}

/// Handles what came from a joined host, on the fleet's side.
fn take_for_fleet(
    arrival: Arrival,
    robots: &mut [RemoteRobot],
    ready: &Notifier<Ipc>,
    counts: &mut Counts,
) -> anyhow::Result<()> {
    let find =
        |robots: &mut [RemoteRobot], robot: u32| robots.iter_mut().position(|r| r.id == robot);
    match arrival {
        Arrival::Planner {
            robot,
            host,
            present,
        } => {
            let Some(k) = find(robots, robot) else {
                warn!(
                    robot,
                    host, "a host offers a planner for a robot that is not remote here"
                );
                return Ok(());
            };
            let r = &mut robots[k];
            if present && r.only_host.as_ref().is_some_and(|only| *only != host) {
                warn!(
                    robot,
                    host,
                    only = r.only_host,
                    "robot is for another host; ignoring this one"
                );
                return Ok(());
            }
            match (&r.held, present) {
                (None, true) => {
                    let publisher = r
                        .service
                        .publisher_builder()
                        .create()
                        .with_context(|| format!("cannot publish robot {robot}'s plans"))?;
                    info!(robot, host, "a remote planner joined");
                    r.held = Some((host, publisher));
                    // As a planner's hello: a world waiting for its fleet
                    // looks again at once.
                    let _ = ready.notify_with_custom_event_id(EventId::new(robot as usize));
                }
                (Some((holder, _)), true) if *holder != host => {
                    warn!(
                        robot,
                        host, holder, "robot is planned on another host already; ignoring this one"
                    );
                }
                (Some((holder, _)), false) if *holder == host => {
                    warn!(robot, host, "a remote planner left");
                    r.held = None;
                }
                _ => {}
            }
        }
        Arrival::Plan { robot, host, frame } => {
            let Some(k) = find(robots, robot) else {
                counts.reject(format_args!(
                    "a plan for robot {robot}, which is not remote"
                ));
                return Ok(());
            };
            let Some((holder, publisher)) = &robots[k].held else {
                counts.reject(format_args!(
                    "a plan for robot {robot} from {host}, which holds no planner"
                ));
                return Ok(());
            };
            if *holder != host {
                counts.reject(format_args!(
                    "a plan for robot {robot} from {host}; {holder} holds it"
                ));
                return Ok(());
            }
            match remote::decode_plan(&frame, robot) {
                Ok(plan) => {
                    publisher
                        .send_copy(plan)
                        .with_context(|| format!("cannot publish robot {robot}'s plan"))?;
                    let _ = ready.notify_with_custom_event_id(EventId::new(robot as usize));
                    counts.plans += 1;
                }
                Err(e) => counts.reject(format_args!("{e}")),
            }
        }
        Arrival::Unknown(key) => counts.reject(format_args!("unknown key {key}")),
        Arrival::State(_) | Arrival::World { .. } => {}
    }
    Ok(())
}

/// A Zenoh subscriber that posts what `to_arrival` makes of each sample.
fn subscribe(
    session: &zenoh::Session,
    key: String,
    mailbox: &Mailbox<Arrival>,
    to_arrival: impl Fn(&Sample) -> Arrival + Send + Sync + 'static,
) -> anyhow::Result<zenoh::pubsub::Subscriber<()>> {
    let mailbox = mailbox.clone();
    session
        .declare_subscriber(key.clone())
        .callback(move |s| mailbox.post(to_arrival(&s)))
        .wait()
        .map_err(anyhow::Error::from_boxed)
        .with_context(|| format!("cannot subscribe to {key}"))
}

/// Like [`subscribe`], for presence tokens: the ones present already come
/// first.
fn watch_presence(
    session: &zenoh::Session,
    key: String,
    mailbox: &Mailbox<Arrival>,
    to_arrival: impl Fn(&Sample) -> Arrival + Send + Sync + 'static,
) -> anyhow::Result<zenoh::pubsub::Subscriber<()>> {
    let mailbox = mailbox.clone();
    session
        .liveliness()
        .declare_subscriber(key.clone())
        .history(true)
        .callback(move |s| mailbox.post(to_arrival(&s)))
        .wait()
        .map_err(anyhow::Error::from_boxed)
        .with_context(|| format!("cannot watch {key}"))
}

/// One robot planned on this joined host.
struct LocalRobot {
    id: u32,
    service: PlanService,
    plans: PlanSubscriber,
    plans_out: zenoh::pubsub::Publisher<'static>,
    /// Held while the robot's planner is alive here.
    token: Option<LivelinessToken>,
}

/// How often a joined host looks at its planners' presence between events.
const PRESENCE_CHECK: Duration = Duration::from_millis(50);

/// `fleet` names the fleet on the network, `local` its services here.
fn serve_join(args: &LinkArgs, fleet: &FleetName, local: &FleetName) -> anyhow::Result<i32> {
    let keys = Keys::new(fleet);
    let session = crate::session::open_session(&[], std::slice::from_ref(&args.endpoint))?;
    let (inbox, mailbox) = Inbox::new()?;
    let _world = watch_presence(&session, keys.any_world(), &mailbox, |s| Arrival::World {
        key: s.key_expr().to_string(),
        present: present(s),
    })?;
    let _states = subscribe(&session, keys.state(), &mailbox, |s| {
        Arrival::State(bytes(s))
    })?;

    let waitset = services::waitset().context("cannot create a WaitSet")?;
    let _signal_guard = signals::attach(&waitset).context("cannot watch for signals")?;
    let _inbox_guard = waitset
        .attach_notification(inbox.waitable())
        .context("cannot attach the network inbox")?;
    info!(endpoint = %args.endpoint, "link looking for the fleet's host");
    let Some(capacity) = await_fleet(args, &keys, &waitset, &inbox)? else {
        return Ok(signals::stop_code());
    };
    if let Some(&bad) = args
        .robots
        .0
        .iter()
        .find(|&&r| r as usize >= capacity.robots)
    {
        return Err(BadInput(format!(
            "fleet {fleet} has {} robots; it has no robot {bad}",
            capacity.robots
        ))
        .into());
    }

    // The local stand-in for the world: the fleet's services, as the world
    // makes them.
    let node = services::node(local, node_names::LINK)?;
    let create = Access::Create(capacity);
    let ticks = services::world_tick(&node, local, create)?
        .notifier_builder()
        .create()
        .context("cannot create the tick notifier")?;
    let ready = services::plans_ready(&node, local, create)?
        .listener_builder()
        .create()
        .context("cannot listen for plans")?;
    let mut robots = Vec::with_capacity(args.robots.0.len());
    for &id in &args.robots.0 {
        let service = services::plan(&node, local, id, create)?;
        let plans = service
            .subscriber_builder()
            .create()
            .with_context(|| format!("cannot subscribe to robot {id}'s plans"))?;
        let plans_out = session
            .declare_publisher(keys.plan(id, &args.host))
            .congestion_control(CongestionControl::Block)
            .express(true)
            .wait()
            .map_err(anyhow::Error::from_boxed)
            .with_context(|| format!("cannot publish robot {id}'s plans"))?;
        robots.push(LocalRobot {
            id,
            service,
            plans,
            plans_out,
            token: None,
        });
    }
    // The world state's publisher comes last, as the world's does: planners
    // take it as "every service is there".
    let state_service = services::world_state(&node, local, create)?;
    let states = services::state_publisher(&state_service, capacity, true)
        .context("cannot publish world states")?;
    let ready_guard = waitset
        .attach_notification(&ready)
        .context("cannot attach the plan listener")?;
    let _presence_guard = waitset
        .attach_interval(PRESENCE_CHECK)
        .context("cannot attach the presence check")?;
    info!(host = args.host, robots = ?args.robots, "joined the fleet's host");

    let world_timeout = Duration::from_millis(args.world_timeout_ms);
    let mut world_gone_since: Option<Instant> = None;
    let mut counts = Counts::default();
    while signals::received().is_none() {
        waitset
            .wait_and_process_once(|id| {
                if id.has_event_from(&ready_guard) {
                    let _ = ready.try_wait(|_| {});
                }
                CallbackProgression::Continue
            })
            .context("waiting failed")?;
        for arrival in inbox.take() {
            match arrival {
                Arrival::State(frame) => {
                    publish_state(&frame, capacity, &states, &ticks, &mut counts)?;
                }
                Arrival::World { key, present } => {
                    if !present {
                        warn!("the fleet's host is unreachable");
                        world_gone_since.get_or_insert_with(Instant::now);
                    } else if keys.parse_world(&key) == Ok(capacity) {
                        info!("the fleet's host is back");
                        world_gone_since = None;
                    } else {
                        warn!(key, "another fleet of this name appeared; ignoring it");
                    }
                }
                Arrival::Unknown(key) => counts.reject(format_args!("unknown key {key}")),
                Arrival::Plan { .. } | Arrival::Planner { .. } => {}
            }
        }
        forward_plans(&mut robots, &mut counts)?;
        for robot in &mut robots {
            update_presence(robot, &session, &keys, &args.host)?;
        }
        if world_gone_since.is_some_and(|since| since.elapsed() >= world_timeout) {
            anyhow::bail!(
                "the fleet's host at {} was unreachable for {} ms; giving up",
                args.endpoint,
                world_timeout.as_millis()
            );
        }
    }
    info!(?counts, "link stops");
    Ok(signals::stop_code())
}

/// Waits for the fleet's presence token: the fleet's size. `None` if a
/// signal came first.
fn await_fleet(
    args: &LinkArgs,
    keys: &Keys,
    waitset: &WaitSet<Ipc>,
    inbox: &Inbox<Arrival>,
) -> anyhow::Result<Option<Capacity>> {
    let until = Instant::now() + Duration::from_millis(args.startup_timeout_ms);
    loop {
        for arrival in inbox.take() {
            if let Arrival::World { key, present: true } = arrival {
                return keys
                    .parse_world(&key)
                    .map(Some)
                    .map_err(|e| BadInput(e).into());
            }
        }
        if signals::received().is_some() {
            return Ok(None);
        }
        let now = Instant::now();
        if now >= until {
            return Err(BadInput(format!(
                "no fleet {} answered at {} within {} ms: is `fleet run --listen {}` running there?",
                args.fleet, args.endpoint, args.startup_timeout_ms, args.endpoint
            ))
            .into());
        }
        waitset
            .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, until - now)
            .context("waiting for the fleet's host failed")?;
    }
}

/// Publishes a world state from the network to this host's planners, then
/// wakes them.
fn publish_state(
    frame: &[u8],
    capacity: Capacity,
    states: &services::WorldStatePublisher,
    ticks: &Notifier<Ipc>,
    counts: &mut Counts,
) -> anyhow::Result<()> {
    let (header, words) = match remote::decode_state(frame, capacity) {
        Ok(decoded) => decoded,
        Err(e) => {
            counts.reject(format_args!("{e}"));
            return Ok(());
        }
    };
    let mut sample = states
        .loan_slice_uninit(words)
        .context("cannot loan a world-state sample")?
        .write_from_fn(|i| remote::state_word(frame, i));
    *sample.user_header_mut() = header;
    sample.send().context("cannot publish the world state")?;
    ticks.notify().context("cannot wake the planners")?;
    counts.states += 1;
    if header.phase != Phase::Running as u32 {
        info!(tick = header.tick, "the fleet's last state is out");
    }
    Ok(())
}

/// Sends every plan this host's planners have published.
fn forward_plans(robots: &mut [LocalRobot], counts: &mut Counts) -> anyhow::Result<()> {
    for robot in robots {
        while let Some(sample) = robot
            .plans
            .receive()
            .with_context(|| format!("cannot receive robot {}'s plan", robot.id))?
        {
            let frame = remote::encode_plan(sample.payload());
            drop(sample);
            robot
                .plans_out
                .put(frame)
                .wait()
                .map_err(anyhow::Error::from_boxed)
                .with_context(|| format!("cannot send robot {}'s plan", robot.id))?;
            counts.plans += 1;
        }
    }
    Ok(())
}

/// Holds robot's presence token exactly while a live process publishes its
/// plans here.
fn update_presence(
    robot: &mut LocalRobot,
    session: &zenoh::Session,
    keys: &Keys,
    host: &str,
) -> anyhow::Result<()> {
    let mut alive = false;
    robot.service.dynamic_config().list_publishers(|d| {
        alive |= d
            .node_id
            .pid::<Ipc>()
            .is_ok_and(|p| lifecycle::pid_alive(p.value()));
        CallbackProgression::Continue
    });
    match (alive, robot.token.is_some()) {
        (true, false) => {
            info!(robot = robot.id, "planner present");
            robot.token = Some(
                session
                    .liveliness()
                    .declare_token(keys.planner(robot.id, host))
                    .wait()
                    .map_err(anyhow::Error::from_boxed)
                    .with_context(|| format!("cannot declare robot {}'s planner", robot.id))?,
            );
        }
        (false, true) => {
            warn!(robot = robot.id, "planner gone");
            robot.token = None;
        }
        _ => {}
    }
    Ok(())
}
