//! What a dead process of the fleet left behind (its node, its ports in
//! every service it used) is removed on a thread of the world's own, in
//! the idle scheduling class, never on the tick path. iceoryx2 finds dead
//! nodes by listing every node of the machine, and removes one by going
//! through every service: at 512 robots the list took 67 ms and the
//! removal 65 ms, and done between two ticks they made the next tick's
//! plans late for the whole fleet.
//!
//! Until it is removed, a dead planner's publisher is still counted on its
//! robot's plan service: the world asks whether the publisher's process
//! runs ([`crate::ports::Ports::has_live_planner`]), not whether there is a
//! publisher. Its successor cannot take the service's one publisher slot
//! before the removal; if it starts first, it waits for the removal or does
//! it itself (the planner's start).

use iceoryx2::config::Config;
use iceoryx2::node::{NodeCleanupFailure, NodeView};
use iceoryx2::prelude::*;
use shared::services::Ipc;
use std::sync::mpsc;
use std::thread::JoinHandle;
use tracing::{debug, debug_span, warn};

/// The thread that removes dead nodes' resources when asked.
pub struct Reaper {
    requests: Option<mpsc::Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

impl Reaper {
    /// Starts the thread, for the nodes of `config` (the fleet's prefix).
    pub fn start(config: &Config) -> std::io::Result<Self> {
        let (requests, asked) = mpsc::channel();
        let config = config.clone();
        let thread = std::thread::Builder::new()
            .name("reaper".into())
            .spawn(move || reap_when_asked(&config, &asked))?;
        Ok(Self {
            requests: Some(requests),
            thread: Some(thread),
        })
    }

    /// Asks for one removal of every dead node's resources, soon; it does
    /// not wait. Requests made while one removal runs make one more.
    pub fn request(&self) {
        if let Some(requests) = &self.requests {
            let _ = requests.send(());
        }
    }
}

impl Drop for Reaper {
    /// Lets the thread finish what it was asked (so no dead planner's
    /// files outlive the world), then joins it.
    fn drop(&mut self) {
        drop(self.requests.take());
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn reap_when_asked(config: &Config, asked: &mpsc::Receiver<()>) {
    if let Err(e) = runtime::process::enter_idle_class() {
        debug!("the reaper runs at normal priority: {e}");
    }
    while asked.recv().is_ok() {
        // One removal answers every request made so far.
        while asked.try_recv().is_ok() {}
        remove_dead_nodes(config);
    }
}

/// Removes the resources of every dead node under `config`.
fn remove_dead_nodes(config: &Config) {
    let _span = debug_span!(target: "tick", "reap").entered();
    let mut dead = Vec::new();
    let listed = Node::<Ipc>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    });
    if let Err(e) = listed {
        warn!("cannot list the fleet's nodes: {e}");
    }
    for view in dead {
        let name = view
            .details()
            .as_ref()
            .map(|d| d.name().as_str().to_string());
        match view.try_remove_stale_resources() {
            Ok(())
            | Err(NodeCleanupFailure::AnotherInstanceIsCleaningUpTheNode)
            | Err(NodeCleanupFailure::ResourcesAlreadyCleanedUp) => {}
            Err(e) => warn!(node = ?name, "cannot remove a dead node's resources: {e}"),
        }
    }
}
