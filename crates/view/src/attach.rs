//! Joining a running fleet as a viewer (`fleet top`, `fleet foxglove`):
//! one more subscriber of the world's state stream, which changes nothing
//! in the fleet. A viewer makes no node until the world is up, cleans no
//! dead node, and sends nothing.

use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use runtime::lifecycle::{self, NoWorld};
use shared::services::{self, Access, DeadNodeCleanup, Ipc, TransportError, WorldStateService};
use shared::FleetName;
use std::time::Duration;

/// A viewer's hold on a fleet: its node, once the world is up.
pub struct Attachment {
    fleet: FleetName,
    node_name: &'static str,
    node: Option<Node<Ipc>>,
}

impl Attachment {
    /// A viewer of `fleet` whose node, when made, is named `node_name` (a
    /// name that never parses as a planner's: see
    /// [`shared::services::node_names`]).
    pub fn new(fleet: &FleetName, node_name: &'static str) -> Self {
        Self {
            fleet: fleet.clone(),
            node_name,
            node: None,
        }
    }

    /// Waits up to `timeout` for the world's state stream and opens it;
    /// `Ok(None)` when a signal came first.
    pub fn world_state(&mut self, timeout: Duration) -> Result<Option<WorldStateService>, NoWorld> {
        let Self {
            fleet,
            node_name,
            node,
        } = self;
        lifecycle::await_service(fleet, timeout, || open_world_state(fleet, node_name, node))
    }

    /// The viewer's node: there once [`Self::world_state`] succeeded.
    pub fn node(&self) -> Option<&Node<Ipc>> {
        self.node.as_ref()
    }
}

/// The launcher clears a fleet's files once its run is over, but not
/// while a node of the fleet lives: if the viewer outlived the run, that
/// was refused, and the fleet's files (the management file of the
/// viewer's node among them) would stay. So the last one out clears, as
/// the launcher would have; while anything of the fleet runs, this is
/// refused.
impl Drop for Attachment {
    fn drop(&mut self) {
        if self.node.take().is_some() {
            let _ = lifecycle::reset_stale_fleet(&self.fleet);
        }
    }
}

/// Opens the world's state stream once the world has made it, making the
/// viewer's node only then: a live node of the fleet that came before the
/// launcher's claim on the name would make the claim fail, and the run
/// would not start. The node cleans no dead nodes: a viewer must not
/// change what the world finds when it looks for dead planners.
fn open_world_state(
    fleet: &FleetName,
    node_name: &str,
    node: &mut Option<Node<Ipc>>,
) -> Result<WorldStateService, TransportError> {
    if node.is_none() {
        if !world_state_exists(fleet) {
            return Err(TransportError::OpenStream {
                name: fleet.world_state(),
                source: PublishSubscribeOpenError::DoesNotExist,
            });
        }
        *node = Some(services::node_with(
            fleet,
            node_name,
            DeadNodeCleanup::Explicit,
        )?);
    }
    let node = node.as_ref().expect("made above");
    services::world_state(node, fleet, Access::Open)
}

/// Whether the world has made its state stream, asked without a node.
fn world_state_exists(fleet: &FleetName) -> bool {
    ServiceName::new(&fleet.world_state()).is_ok_and(|name| {
        Ipc::does_exist(&name, &fleet.config(), MessagingPattern::PublishSubscribe).unwrap_or(false)
    })
}
