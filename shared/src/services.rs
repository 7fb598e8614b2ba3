//! Service names, isolation and sizing: one fleet name maps to one iceoryx2
//! prefix, and every service is sized here, once, for the largest fleet.
//!
//! The world creates every service; the others open them. Attributes live in
//! these functions only, so a creator and an opener can never disagree.
//! What happens to a fleet as a whole (claiming its name, clearing what a
//! crash left, finding and watching its processes) is in [`crate::lifecycle`].

use crate::plan::Plan;
use crate::world_state::{Layout, WorldHeader};
use iceoryx2::config::Config;
use iceoryx2::node::NodeCreationFailure;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::{EventCreateError, EventOpenError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError,
};
use iceoryx2::service::port_factory::{event, publish_subscribe};
use iceoryx2::service::service_name::ServiceNameError;
use iceoryx2::waitset::WaitSetCreateError;
use std::fmt;

pub type Ipc = ipc::Service;
pub type WorldStateService = publish_subscribe::PortFactory<Ipc, [u64], WorldHeader>;
pub type WorldStatePublisher = Publisher<Ipc, [u64], WorldHeader>;
pub type WorldStateSubscriber = Subscriber<Ipc, [u64], WorldHeader>;
pub type PlanService = publish_subscribe::PortFactory<Ipc, Plan, ()>;
pub type PlanPublisher = Publisher<Ipc, Plan, ()>;
pub type PlanSubscriber = Subscriber<Ipc, Plan, ()>;
pub type EventService = event::PortFactory<Ipc>;

/// Where iceoryx2 keeps the fleet's node and service files (its default is
/// /tmp/iceoryx2/). On tmpfs, like the shared memory itself: iceoryx2
/// writes each service's static config with an fsync, and on a disk the
/// world's 1024 plan services took 2 s to create instead of 0.4 s.
pub const ROOT: &str = "/dev/shm/iceoryx2/";

/// Room above the fleet for tools that join (a launcher watching ticks, a
/// second monitor, a planner started by hand while the old one is cleaned).
const SLACK: usize = 8;
/// What the monitor's stream may take in shared memory, at most: its deep
/// buffer holds this many bytes of samples.
const MONITOR_STREAM_BYTES: usize = 32 << 20;

/// How big a fleet's services are: set once, by the world, from its
/// scenario. Openers ask for nothing, so they open a fleet of any size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Capacity {
    pub robots: usize,
    pub obstacles: usize,
}

impl Capacity {
    /// Nodes that may touch a fleet-wide service: the world, every
    /// planner, the monitor, the launcher, plus slack.
    pub fn nodes(&self) -> usize {
        self.robots + 2 * SLACK
    }

    /// Words of the largest world-state sample.
    pub fn state_words(&self) -> usize {
        Layout::capacity(self.robots, self.obstacles).words()
    }

    /// Samples the monitor may fall behind by before it loses one: deep
    /// (256) for small fleets, fewer for large ones, so that its stream
    /// stays within [`MONITOR_STREAM_BYTES`]. Its stream is separate so
    /// this depth costs nothing on the planners' service.
    pub fn monitor_buffer(&self) -> usize {
        let sample = 8 * self.state_words() + std::mem::size_of::<WorldHeader>();
        (MONITOR_STREAM_BYTES / (2 * sample)).clamp(16, 256)
    }

    /// Samples of the planners' stream. iceoryx2 reserves one per buffer
    /// slot of every subscriber (4 per planner). A planner releases each
    /// state once it has planned, and a full buffer gives back its oldest,
    /// so what is held at once is the last two ticks, plus one per planner
    /// stopped while it held one: reserve for 32 of those, and more in a
    /// large fleet.
    pub fn state_samples(&self) -> usize {
        40 + self.robots / 16
    }
}

/// A validated fleet name: it becomes part of file names in `/dev/shm`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct FleetName(String);

/// Why a string is not a fleet name.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FleetNameError {
    /// The name is empty or longer than 48 bytes.
    #[error("fleet name must be 1 to 48 characters long, got {0}")]
    Length(usize),
    /// The name holds a character outside `[A-Za-z0-9_-]`.
    #[error("fleet name may only hold letters, digits, '-' and '_', found {0:?}")]
    Character(char),
}

impl FleetName {
    pub fn new(name: &str) -> Result<Self, FleetNameError> {
        if name.is_empty() || name.len() > 48 {
            return Err(FleetNameError::Length(name.len()));
        }
        if let Some(c) = name
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_'))
        {
            return Err(FleetNameError::Character(c));
        }
        Ok(Self(name.to_string()))
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The iceoryx2 file prefix that isolates this fleet from every other.
    /// It ends in '.', which no fleet name holds, so one fleet's prefix is
    /// never the start of another's (`fleet_a.` against `fleet_a_b.`): a
    /// reset of fleet `a` cannot touch the files of fleet `a_b`.
    pub fn prefix(&self) -> String {
        format!("fleet_{}.", self.0)
    }

    /// An iceoryx2 config that sees only this fleet. Built from defaults, not
    /// from `config/iceoryx2.toml`, so a stray file cannot change the fleet.
    /// Its node and service files live in [`ROOT`], on tmpfs.
    pub fn config(&self) -> Config {
        let mut config = Config::default();
        config.global.prefix = FileName::new(self.prefix().as_bytes())
            .expect("a validated fleet name is a valid file name");
        config
            .global
            .set_root_path(&Path::new(ROOT.as_bytes()).expect("a valid absolute path"));
        config
    }

    pub fn world_state(&self) -> String {
        format!("{}/world/state", self.0)
    }
    pub fn monitor_state(&self) -> String {
        format!("{}/monitor/state", self.0)
    }
    pub fn world_tick(&self) -> String {
        format!("{}/world/tick", self.0)
    }
    pub fn plan(&self, robot: u32) -> String {
        format!("{}/robot/{}/plan", self.0, robot)
    }
    pub fn plans_ready(&self) -> String {
        format!("{}/plans/ready", self.0)
    }
}

impl fmt::Display for FleetName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// Node names, so `Node::list` tells which process a dead node was.
pub mod node_names {
    pub const WORLD: &str = "world";
    pub const MONITOR: &str = "monitor";
    pub const LAUNCHER: &str = "launcher";
    /// The network endpoint of `fleet run --remote` and `fleet join`.
    pub const LINK: &str = "link";
    /// `fleet top`, a viewer: it plans nothing, so its name must never
    /// parse as a planner's ([`planner_robot`]), or the world would take
    /// a killed `top` for a lost robot.
    pub const TOP: &str = "top";
    /// `fleet foxglove`, a viewer like `top`.
    pub const FOXGLOVE: &str = "foxglove";
    pub fn planner(robot: u32) -> String {
        format!("planner-{robot}")
    }
    /// The robot id of a planner node name.
    pub fn planner_robot(name: &str) -> Option<u32> {
        name.strip_prefix("planner-")?.parse().ok()
    }
}

/// Whether to create a service (the world, for a fleet of this capacity)
/// or open an existing one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    Create(Capacity),
    Open,
}

/// An iceoryx2 failure: which node or service, and iceoryx2's own error as
/// the source, so `{:#}` prints the whole chain.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// iceoryx2 does not take this string as a node name.
    #[error("{name:?} is not a valid iceoryx2 node name")]
    NodeName {
        name: String,
        #[source]
        source: SemanticStringError,
    },
    /// iceoryx2 does not take this string as a service name.
    #[error("{name:?} is not a valid iceoryx2 service name")]
    ServiceName {
        name: String,
        #[source]
        source: ServiceNameError,
    },
    /// The process's node in the fleet could not be made.
    #[error("cannot create iceoryx2 node {name:?} in fleet {fleet}")]
    Node {
        name: String,
        fleet: String,
        #[source]
        source: NodeCreationFailure,
    },
    /// The world could not create a publish-subscribe service.
    #[error("cannot create service {name}")]
    CreateStream {
        name: String,
        #[source]
        source: PublishSubscribeCreateError,
    },
    /// A publish-subscribe service is not there (yet) or does not match.
    #[error("cannot open service {name}")]
    OpenStream {
        name: String,
        #[source]
        source: PublishSubscribeOpenError,
    },
    /// The world could not create an event service.
    #[error("cannot create service {name}")]
    CreateEvent {
        name: String,
        #[source]
        source: EventCreateError,
    },
    /// An event service is not there (yet) or does not match.
    #[error("cannot open service {name}")]
    OpenEvent {
        name: String,
        #[source]
        source: EventOpenError,
    },
}

pub type TransportResult<T> = std::result::Result<T, TransportError>;

fn service_name(name: &str) -> TransportResult<ServiceName> {
    ServiceName::new(name).map_err(|source| TransportError::ServiceName {
        name: name.to_string(),
        source,
    })
}

/// Opens `$builder`, or creates it after `$size` (a closure that applies
/// the creator's sizing to the builder and the capacity), naming the
/// service in the error.
macro_rules! finish {
    ($builder:expr, $access:expr, $name:expr, $create:ident, $open:ident, $size:expr) => {
        match $access {
            Access::Create(capacity) => {
                $size($builder, capacity)
                    .create()
                    .map_err(|source| TransportError::$create {
                        name: $name,
                        source,
                    })
            }
            Access::Open => $builder.open().map_err(|source| TransportError::$open {
                name: $name,
                source,
            }),
        }
    };
}

type StateBuilder = iceoryx2::service::builder::publish_subscribe::Builder<[u64], WorldHeader, Ipc>;

/// World state for planners: shallow buffer, one sample of history so a
/// planner that (re)joins mid-run gets the current tick at once.
pub fn world_state(
    node: &Node<Ipc>,
    fleet: &FleetName,
    access: Access,
) -> TransportResult<WorldStateService> {
    let name = fleet.world_state();
    let builder = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<[u64]>()
        .user_header::<WorldHeader>();
    finish!(
        builder,
        access,
        name,
        CreateStream,
        OpenStream,
        |b: StateBuilder, c: Capacity| b
            .max_publishers(1)
            .max_subscribers(c.robots + SLACK)
            .max_nodes(c.nodes())
            .history_size(1)
            .subscriber_max_buffer_size(2)
            .subscriber_max_borrowed_samples(2)
            .enable_safe_overflow(true)
    )
}

/// World state for the monitor: deep buffer so a descheduled monitor still
/// checks every tick ([`Capacity::monitor_buffer`]).
pub fn monitor_state(
    node: &Node<Ipc>,
    fleet: &FleetName,
    access: Access,
) -> TransportResult<WorldStateService> {
    let name = fleet.monitor_state();
    let builder = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<[u64]>()
        .user_header::<WorldHeader>();
    finish!(
        builder,
        access,
        name,
        CreateStream,
        OpenStream,
        |b: StateBuilder, c: Capacity| b
            .max_publishers(1)
            .max_subscribers(2)
            .max_nodes(4)
            .history_size(0)
            .subscriber_max_buffer_size(c.monitor_buffer())
            .subscriber_max_borrowed_samples(2)
            .enable_safe_overflow(true)
    )
}

/// The world's publisher of `service` (planners' or monitor's) for a fleet
/// of `capacity`: samples as large as the largest state, and, for the
/// planners' stream, [`Capacity::state_samples`] of them.
pub fn state_publisher(
    service: &WorldStateService,
    capacity: Capacity,
    for_planners: bool,
) -> Result<WorldStatePublisher, iceoryx2::port::publisher::PublisherCreateError> {
    let builder = service
        .publisher_builder()
        .initial_max_slice_len(capacity.state_words());
    if for_planners {
        let samples = capacity.state_samples();
        builder
            .override_sample_preallocation(move |_| samples)
            .create()
    } else {
        builder.create()
    }
}

/// One robot's plans. `max_publishers(1)` is the rule that refuses a second
/// live planner for the same robot: its publisher cannot be created. The
/// same sizing is asked for on open, so a plan service is known for one.
pub fn plan(
    node: &Node<Ipc>,
    fleet: &FleetName,
    robot: u32,
    access: Access,
) -> TransportResult<PlanService> {
    let name = fleet.plan(robot);
    let builder = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<Plan>()
        .max_publishers(1)
        .max_subscribers(4)
        .max_nodes(8)
        .history_size(0)
        .subscriber_max_buffer_size(4)
        .subscriber_max_borrowed_samples(2)
        .enable_safe_overflow(true);
    finish!(builder, access, name, CreateStream, OpenStream, |b, _| b)
}

type EventBuilder = iceoryx2::service::builder::event::Builder<Ipc>;

/// Wakes planners and the monitor when a new world state is out.
pub fn world_tick(
    node: &Node<Ipc>,
    fleet: &FleetName,
    access: Access,
) -> TransportResult<EventService> {
    let name = fleet.world_tick();
    let builder = node.service_builder(&service_name(&name)?).event();
    finish!(
        builder,
        access,
        name,
        CreateEvent,
        OpenEvent,
        |b: EventBuilder, c: Capacity| b
            .max_notifiers(2)
            .max_listeners(c.robots + SLACK)
            .max_nodes(c.nodes())
    )
}

/// A per-robot wake-up event: the alternative to [`world_tick`] that
/// `fleet bench --floor --wake per-robot` measures (one notify per planner
/// instead of one for all).
pub fn robot_tick(
    node: &Node<Ipc>,
    fleet: &FleetName,
    robot: u32,
    access: Access,
) -> TransportResult<EventService> {
    let name = format!("{}/robot/{robot}/tick", fleet.as_str());
    let builder = node
        .service_builder(&service_name(&name)?)
        .event()
        .max_notifiers(2)
        .max_listeners(2)
        .max_nodes(4);
    finish!(builder, access, name, CreateEvent, OpenEvent, |b, _| b)
}

/// Wakes the world when a plan is out.
pub fn plans_ready(
    node: &Node<Ipc>,
    fleet: &FleetName,
    access: Access,
) -> TransportResult<EventService> {
    let name = fleet.plans_ready();
    let builder = node.service_builder(&service_name(&name)?).event();
    finish!(
        builder,
        access,
        name,
        CreateEvent,
        OpenEvent,
        |b: EventBuilder, c: Capacity| b
            .max_notifiers(c.robots + SLACK)
            .max_listeners(4)
            // Planners notify with their robot id, so the world drains only the
            // subscriber that has something.
            .event_id_max_value(c.robots)
            .max_nodes(c.nodes())
    )
}

/// Who removes what dead processes of the fleet left behind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeadNodeCleanup {
    /// iceoryx2's default: scan for dead nodes whenever this node is
    /// created or dropped, or opens a service.
    Eager,
    /// Never scan implicitly. For planners: a hundred of them each scanning
    /// a hundred nodes at start-up is quadratic. The world cleans up when it
    /// finds a dead planner, and a planner cleans explicitly when a dead
    /// predecessor still holds its robot's plan service.
    Explicit,
}

/// A node of this fleet. iceoryx2 never handles signals in this project:
/// every process owns them itself ([`crate::signals`]), so the node and
/// every WaitSet are made with [`SignalHandlingMode::Disabled`].
pub fn node(fleet: &FleetName, name: &str) -> TransportResult<Node<Ipc>> {
    node_with(fleet, name, DeadNodeCleanup::Eager)
}

/// [`node`] with a choice of dead-node cleanup.
pub fn node_with(
    fleet: &FleetName,
    name: &str,
    cleanup: DeadNodeCleanup,
) -> TransportResult<Node<Ipc>> {
    let node_name = NodeName::new(name).map_err(|source| TransportError::NodeName {
        name: name.to_string(),
        source,
    })?;
    let mut config = fleet.config();
    if cleanup == DeadNodeCleanup::Explicit {
        config.global.node.cleanup_dead_nodes_on_creation = false;
        config.global.node.cleanup_dead_nodes_on_destruction = false;
        config.global.service.cleanup_dead_nodes_on_open = false;
    }
    NodeBuilder::new()
        .config(&config)
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|source| TransportError::Node {
            name: name.to_string(),
            fleet: fleet.to_string(),
            source,
        })
}

/// A WaitSet that leaves signals to [`crate::signals`]; attach
/// [`crate::signals::attach`] to it so that a signal wakes it.
pub fn waitset() -> Result<WaitSet<Ipc>, WaitSetCreateError> {
    WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
}

/// Keeps iceoryx2's own logging quiet unless asked for with `IOX2_LOG_LEVEL`:
/// expected failures (a service not there yet) would otherwise print.
pub fn quiet_iceoryx2_logs() {
    set_log_level_from_env_or(LogLevel::Fatal);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fleet_names_are_checked() {
        assert!(FleetName::new("demo-1_a").is_ok());
        assert_eq!(FleetName::new(""), Err(FleetNameError::Length(0)));
        assert_eq!(FleetName::new("a/b"), Err(FleetNameError::Character('/')));
        assert!(FleetName::new(&"x".repeat(49)).is_err());
    }

    #[test]
    fn service_names_derive_from_the_fleet() {
        let f = FleetName::new("f1").unwrap();
        assert_eq!(f.world_state(), "f1/world/state");
        assert_eq!(f.plan(7), "f1/robot/7/plan");
        assert_eq!(f.prefix(), "fleet_f1.");
    }

    #[test]
    fn planner_node_names_round_trip() {
        assert_eq!(
            node_names::planner_robot(&node_names::planner(12)),
            Some(12)
        );
        assert_eq!(node_names::planner_robot("world"), None);
        assert_eq!(node_names::planner_robot(node_names::TOP), None);
        assert_eq!(node_names::planner_robot(node_names::FOXGLOVE), None);
    }

    /// No fleet's prefix starts another's, whatever the two names.
    #[test]
    fn no_prefix_is_the_start_of_another() {
        let names = ["a", "a_b", "a-b", "ab", "a_", "a__b"];
        for x in names {
            for y in names.iter().filter(|y| **y != x) {
                let (px, py) = (
                    FleetName::new(x).unwrap().prefix(),
                    FleetName::new(y).unwrap().prefix(),
                );
                assert!(!py.starts_with(&px), "{px} starts {py}");
            }
        }
    }
}
