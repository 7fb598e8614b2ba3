//! Watching a running fleet's ticks from outside it, through a subscriber
//! of its world state: the launcher times restarts with it, the bench its
//! memory samples. Signals stay with the watching process.

use iceoryx2::node::Node;
use shared::services::{self, node_names, Access, Ipc, WorldStateSubscriber};
use shared::{FleetName, Phase};

/// The newest tick and phase a fleet has published.
pub struct TickWatch {
    fleet: FleetName,
    node_name: &'static str,
    node: Option<Node<Ipc>>,
    subscriber: Option<WorldStateSubscriber>,
    latest: Option<(u64, Phase)>,
}

impl TickWatch {
    /// Watches through a node of its own called `node_name`, made at the
    /// first look (after the fleet's launcher has claimed the name).
    pub fn new(fleet: &FleetName, node_name: &'static str) -> Self {
        Self {
            fleet: fleet.clone(),
            node_name,
            node: None,
            subscriber: None,
            latest: None,
        }
    }

    /// Watches through `node`, the launcher's claim on the fleet, instead
    /// of making a second node.
    pub fn with_node(fleet: &FleetName, node: Node<Ipc>) -> Self {
        Self {
            node: Some(node),
            ..Self::new(fleet, node_names::LAUNCHER)
        }
    }

    /// Stops watching (the subscriber goes) and gives the node back.
    pub fn into_node(self) -> Option<Node<Ipc>> {
        self.node
    }

    /// The newest tick published so far, if any.
    pub fn latest(&mut self) -> Option<u64> {
        self.look().map(|(tick, _)| tick)
    }

    /// Whether the world has published its last state (finished or aborted).
    pub fn world_done(&mut self) -> bool {
        self.look()
            .is_some_and(|(_, phase)| phase != Phase::Running)
    }

    fn look(&mut self) -> Option<(u64, Phase)> {
        if self.node.is_none() {
            self.node = services::node(&self.fleet, self.node_name).ok();
        }
        if let (Some(node), None) = (&self.node, &self.subscriber) {
            // The world creates the service; until then there is no tick.
            if let Ok(service) = services::world_state(node, &self.fleet, Access::Open) {
                self.subscriber = service.subscriber_builder().create().ok();
            }
        }
        if let Some(sub) = &self.subscriber {
            while let Ok(Some(sample)) = sub.receive() {
                let header = sample.user_header();
                if let Ok(phase) = header.check() {
                    self.latest = Some((header.tick, phase));
                }
            }
        }
        self.latest
    }
}
