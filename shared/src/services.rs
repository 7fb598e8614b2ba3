//! Service names, isolation and sizing: one fleet name maps to one iceoryx2
//! prefix, and every service is sized here, once, for the largest fleet.
//!
//! The world creates every service; the others open them. Attributes live in
//! these functions only, so a creator and an opener can never disagree.

use crate::plan::Plan;
use crate::world_state::{WorldBody, WorldHeader, MAX_ROBOTS};
use iceoryx2::config::Config;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use std::fmt;

pub type Ipc = ipc::Service;
pub type WorldStateService = publish_subscribe::PortFactory<Ipc, WorldBody, WorldHeader>;
pub type WorldStatePublisher = Publisher<Ipc, WorldBody, WorldHeader>;
pub type WorldStateSubscriber = Subscriber<Ipc, WorldBody, WorldHeader>;
pub type PlanService = publish_subscribe::PortFactory<Ipc, Plan, ()>;
pub type PlanPublisher = Publisher<Ipc, Plan, ()>;
pub type PlanSubscriber = Subscriber<Ipc, Plan, ()>;
pub type EventService = event::PortFactory<Ipc>;

/// Room above the fleet for tools that join (a launcher watching ticks, a
/// second monitor, a planner started by hand while the old one is cleaned).
const SLACK: usize = 8;
/// Nodes that may touch a fleet-wide service: the world, every planner, the
/// monitor, the launcher, plus slack.
const FLEET_NODES: usize = MAX_ROBOTS + 2 * SLACK;
/// Samples the monitor may fall behind by before it loses one. Its stream is
/// separate so this depth costs nothing on the planners' service.
pub const MONITOR_BUFFER: usize = 256;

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
    pub fn prefix(&self) -> String {
        format!("fleet_{}_", self.0)
    }

    /// An iceoryx2 config that sees only this fleet. Built from defaults, not
    /// from `config/iceoryx2.toml`, so a stray file cannot change the fleet.
    pub fn config(&self) -> Config {
        let mut config = Config::default();
        config.global.prefix = FileName::new(self.prefix().as_bytes())
            .expect("a validated fleet name is a valid file name");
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
    pub fn planner(robot: u32) -> String {
        format!("planner-{robot}")
    }
    /// The robot id of a planner node name.
    pub fn planner_robot(name: &str) -> Option<u32> {
        name.strip_prefix("planner-")?.parse().ok()
    }
}

/// Whether to create a service (the world) or open an existing one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    Create,
    Open,
}

/// An iceoryx2 failure, already worded for a user (which service, which
/// fleet, and iceoryx2's own reason).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct TransportError(pub String);

pub type TransportResult<T> = std::result::Result<T, TransportError>;

fn err(msg: String) -> TransportError {
    TransportError(msg)
}

fn service_name(name: &str) -> TransportResult<ServiceName> {
    ServiceName::new(name).map_err(|e| err(format!("bad service name {name:?}: {e:?}")))
}

macro_rules! finish {
    ($builder:expr, $access:expr, $name:expr) => {
        match $access {
            Access::Create => $builder
                .create()
                .map_err(|e| err(format!("cannot create service {}: {e:?}", $name))),
            Access::Open => $builder
                .open()
                .map_err(|e| err(format!("cannot open service {}: {e:?}", $name))),
        }
    };
}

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
        .publish_subscribe::<WorldBody>()
        .user_header::<WorldHeader>()
        .max_publishers(1)
        .max_subscribers(MAX_ROBOTS + SLACK)
        .max_nodes(FLEET_NODES)
        .history_size(1)
        .subscriber_max_buffer_size(2)
        .subscriber_max_borrowed_samples(2)
        .enable_safe_overflow(true);
    finish!(builder, access, name)
}

/// World state for the monitor: deep buffer so a descheduled monitor still
/// checks every tick.
pub fn monitor_state(
    node: &Node<Ipc>,
    fleet: &FleetName,
    access: Access,
) -> TransportResult<WorldStateService> {
    let name = fleet.monitor_state();
    let builder = node
        .service_builder(&service_name(&name)?)
        .publish_subscribe::<WorldBody>()
        .user_header::<WorldHeader>()
        .max_publishers(1)
        .max_subscribers(2)
        .max_nodes(4)
        .history_size(0)
        .subscriber_max_buffer_size(MONITOR_BUFFER)
        .subscriber_max_borrowed_samples(2)
        .enable_safe_overflow(true);
    finish!(builder, access, name)
}

/// One robot's plans. `max_publishers(1)` is the rule that refuses a second
/// live planner for the same robot: its publisher cannot be created.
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
    finish!(builder, access, name)
}

/// Wakes planners and the monitor when a new world state is out.
pub fn world_tick(
    node: &Node<Ipc>,
    fleet: &FleetName,
    access: Access,
) -> TransportResult<EventService> {
    let name = fleet.world_tick();
    let builder = node
        .service_builder(&service_name(&name)?)
        .event()
        .max_notifiers(2)
        .max_listeners(MAX_ROBOTS + SLACK)
        .max_nodes(FLEET_NODES);
    finish!(builder, access, name)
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
    finish!(builder, access, name)
}

/// Wakes the world when a plan is out.
pub fn plans_ready(
    node: &Node<Ipc>,
    fleet: &FleetName,
    access: Access,
) -> TransportResult<EventService> {
    let name = fleet.plans_ready();
    let builder = node
        .service_builder(&service_name(&name)?)
        .event()
        .max_notifiers(MAX_ROBOTS + SLACK)
        .max_listeners(4)
        // Planners notify with their robot id, so the world drains only the
        // subscriber that has something.
        .event_id_max_value(MAX_ROBOTS)
        .max_nodes(FLEET_NODES);
    finish!(builder, access, name)
}

/// Waits for a service the world creates (it may start after us), trying
/// `open` every 20 ms. `Ok(None)` when a termination request came first.
pub fn await_world_service<T>(
    node: &Node<Ipc>,
    fleet: &FleetName,
    timeout: std::time::Duration,
    mut open: impl FnMut() -> TransportResult<T>,
) -> TransportResult<Option<T>> {
    let until = std::time::Instant::now() + timeout;
    loop {
        match open() {
            Ok(service) => return Ok(Some(service)),
            Err(e) if std::time::Instant::now() >= until => {
                return Err(err(format!(
                    "no world of fleet {fleet} appeared within {} ms ({e})",
                    timeout.as_millis()
                )))
            }
            Err(_) => {
                if node.wait(std::time::Duration::from_millis(20)).is_err() {
                    return Ok(None);
                }
            }
        }
    }
}

/// A fleet name that is in use by a live process.
#[derive(Debug, thiserror::Error)]
#[error(
    "fleet {fleet} is already running (live pids {pids:?}); stop it or use another --fleet name"
)]
pub struct FleetInUse {
    pub fleet: String,
    pub pids: Vec<i32>,
}

/// Makes the fleet name ours for a run: clears what a crashed fleet of that
/// name left ([`reset_stale_fleet`]), then creates the launcher's node, so
/// that from here on the name is visibly in use, even while the world and
/// the planners are still making their nodes: a second `fleet run` with the
/// same name in that window would otherwise find no live node and clear
/// the files they are creating. A second check after making the node
/// catches most of two launchers starting at once (one or both refuse);
/// what remains is a window of a few milliseconds, between one launcher's
/// check and its removal of files, that only a lock could close.
/// Hold the node for the whole run; drop it before the final reset.
pub fn claim_fleet(fleet: &FleetName) -> anyhow::Result<Node<Ipc>> {
    reset_stale_fleet(fleet)?;
    let claim = node(fleet, node_names::LAUNCHER, SignalHandlingMode::Disabled)?;
    let others = live_pids(fleet, Some(claim.id()));
    if !others.is_empty() {
        return Err(FleetInUse {
            fleet: fleet.to_string(),
            pids: others,
        }
        .into());
    }
    Ok(claim)
}

/// The pids of the fleet's live nodes, but for the node `except`.
fn live_pids(fleet: &FleetName, except: Option<&iceoryx2::identifiers::UniqueNodeId>) -> Vec<i32> {
    use iceoryx2::node::NodeView;
    let mut pids = Vec::new();
    let _ = Node::<Ipc>::list(&fleet.config(), |state| {
        if let NodeState::Alive(view) = &state {
            if except != Some(view.id()) {
                pids.push(
                    view.details()
                        .as_ref()
                        .map_or(0, |d| d.process_id().value()),
                );
            }
        }
        CallbackProgression::Continue
    });
    pids
}

/// Makes a fleet name usable again after any crash. With no live node in
/// the fleet nobody uses its files, so every file of its prefix goes: this
/// also removes what iceoryx2's own dead-node cleanup cannot, a node killed
/// while it was being created or cleaned up (it is neither alive nor
/// recognisably dead, and the services it touched would stay forever).
/// Refuses when a node of the fleet is alive. Returns the files removed.
pub fn reset_stale_fleet(fleet: &FleetName) -> Result<usize, FleetInUse> {
    let pids = live_pids(fleet, None);
    if !pids.is_empty() {
        return Err(FleetInUse {
            fleet: fleet.to_string(),
            pids,
        });
    }
    let prefix = fleet.prefix();
    let mut removed = 0;
    let mut stack = vec![
        std::path::PathBuf::from("/dev/shm"),
        std::path::PathBuf::from("/tmp/iceoryx2"),
    ];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if entry.file_name().to_string_lossy().starts_with(&prefix)
                && std::fs::remove_file(&path).is_ok()
            {
                removed += 1;
                // A node directory left empty by this goes too.
                if let Some(parent) = path
                    .parent()
                    .filter(|p| p.starts_with("/tmp/iceoryx2/nodes/"))
                {
                    let _ = std::fs::remove_dir(parent);
                }
            }
        }
    }
    Ok(removed)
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

/// A node of this fleet. Signal handling is the caller's choice: each
/// process has exactly one owner of SIGINT/SIGTERM.
pub fn node(
    fleet: &FleetName,
    name: &str,
    signals: SignalHandlingMode,
) -> TransportResult<Node<Ipc>> {
    node_with(fleet, name, signals, DeadNodeCleanup::Eager)
}

/// [`node`] with a choice of dead-node cleanup.
pub fn node_with(
    fleet: &FleetName,
    name: &str,
    signals: SignalHandlingMode,
    cleanup: DeadNodeCleanup,
) -> TransportResult<Node<Ipc>> {
    let node_name =
        NodeName::new(name).map_err(|e| err(format!("bad node name {name:?}: {e:?}")))?;
    let mut config = fleet.config();
    if cleanup == DeadNodeCleanup::Explicit {
        config.global.node.cleanup_dead_nodes_on_creation = false;
        config.global.node.cleanup_dead_nodes_on_destruction = false;
        config.global.service.cleanup_dead_nodes_on_open = false;
    }
    NodeBuilder::new()
        .config(&config)
        .name(&node_name)
        .signal_handling_mode(signals)
        .create::<Ipc>()
        .map_err(|e| {
            err(format!(
                "cannot create iceoryx2 node {name:?} in fleet {fleet}: {e:?}"
            ))
        })
}

/// The pid of the live node called `name` in this fleet, from iceoryx2's
/// node list. Listing reads every node's files: resolve a pid once and then
/// watch it with [`pid_alive`], which is O(1).
pub fn live_node_pid(node: &Node<Ipc>, name: &str) -> Option<i32> {
    use iceoryx2::node::NodeView;
    let mut pid = None;
    let _ = Node::<Ipc>::list(node.config(), |state| {
        if let NodeState::Alive(view) = &state {
            if let Some(d) = view
                .details()
                .as_ref()
                .filter(|d| d.name().as_str() == name)
            {
                pid = Some(d.process_id().value());
                return CallbackProgression::Stop;
            }
        }
        CallbackProgression::Continue
    });
    pid
}

/// The pid of the fleet's live world.
pub fn world_pid(node: &Node<Ipc>) -> Option<i32> {
    live_node_pid(node, node_names::WORLD)
}

/// Whether a process runs. A zombie does not: it is dead, only not reaped.
pub fn pid_alive(pid: i32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => !stat
            .rsplit(')')
            .next()
            .is_some_and(|rest| rest.trim_start().starts_with('Z')),
        Err(_) => false,
    }
}

/// Tells whether the world is still alive, cheaply enough for a timer.
pub struct WorldWatch {
    pid: Option<i32>,
}

impl WorldWatch {
    pub fn new(node: &Node<Ipc>) -> Self {
        Self {
            pid: world_pid(node),
        }
    }

    /// False once the world process has gone.
    pub fn alive(&mut self, node: &Node<Ipc>) -> bool {
        if self.pid.is_none() {
            self.pid = world_pid(node);
        }
        self.pid.is_some_and(pid_alive)
    }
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
        assert_eq!(f.prefix(), "fleet_f1_");
    }

    #[test]
    fn planner_node_names_round_trip() {
        assert_eq!(
            node_names::planner_robot(&node_names::planner(12)),
            Some(12)
        );
        assert_eq!(node_names::planner_robot("world"), None);
    }

    /// A claimed name is refused to the next claim, with the claimer's pid,
    /// and is free again once the claim is dropped. Real iceoryx2 nodes,
    /// under a fleet name of this test's own.
    #[test]
    fn a_claimed_fleet_name_is_refused_until_released() {
        let fleet = FleetName::new(&format!("claim-{}", std::process::id())).unwrap();
        let claim = claim_fleet(&fleet).expect("a fresh name");
        let refused = claim_fleet(&fleet).expect_err("claimed twice");
        let in_use = refused.downcast_ref::<FleetInUse>().expect("FleetInUse");
        assert_eq!(in_use.pids, vec![std::process::id() as i32]);
        assert!(reset_stale_fleet(&fleet).is_err(), "reset while claimed");
        drop(claim);
        let again = claim_fleet(&fleet).expect("free after the drop");
        drop(again);
        reset_stale_fleet(&fleet).expect("nothing alive");
        let leftovers = |dir: &str| {
            std::fs::read_dir(dir).map_or(0, |entries| {
                entries
                    .flatten()
                    .filter(|e| e.file_name().to_string_lossy().starts_with(&fleet.prefix()))
                    .count()
            })
        };
        assert_eq!(leftovers("/dev/shm") + leftovers("/tmp/iceoryx2/nodes"), 0);
    }
}
