//! Watching a running fleet's ticks from its launcher, through a
//! subscriber of its world state, to time planner restarts. Signals stay
//! with the launcher.

use iceoryx2::node::Node;
use shared::services::{self, Access, Ipc, WorldStateSubscriber};
use shared::{FleetName, Phase};

/// The newest tick and phase a fleet has published.
pub struct TickWatch {
    fleet: FleetName,
    /// The launcher's claim on the fleet: no second node is needed.
    node: Node<Ipc>,
    subscriber: Option<WorldStateSubscriber>,
    latest: Option<(u64, Phase)>,
}

impl TickWatch {
    /// Watches `fleet` through `node`, the launcher's claim on it.
    pub fn new(fleet: &FleetName, node: Node<Ipc>) -> Self {
        Self {
            fleet: fleet.clone(),
            node,
            subscriber: None,
            latest: None,
        }
    }

    /// The newest tick published so far and its phase, if any.
    pub fn look(&mut self) -> Option<(u64, Phase)> {
        if self.subscriber.is_none() {
            // The world creates the service; until then there is no tick.
            if let Ok(service) = services::world_state(&self.node, &self.fleet, Access::Open) {
                self.subscriber = service.subscriber_builder().create().ok();
            }
        }
        if let Some(sub) = &self.subscriber {
            while let Ok(Some(sample)) = sub.receive() {
                let header = sample.user_header();
                // Only the header's tick and phase are read.
                if let Some(phase) = Phase::from_wire(header.phase) {
                    self.latest = Some((header.tick, phase));
                }
            }
        }
        self.latest
    }
}
