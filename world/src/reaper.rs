//! What a dead process of the fleet left behind (its node, its ports in
//! every service it used) is removed on a thread of the world's own, in
//! the idle scheduling class, never on the tick path. iceoryx2 finds dead
//! nodes by listing every node of the machine (reading each one's
//! details), and then removes the dead one from each service it used: at
//! 512 robots 80-120 ms and 65-90 ms, which between two ticks put the
//! world behind its schedule.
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
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use tracing::{debug, debug_span, warn};

/// Removes dead nodes' resources when asked, on a thread that lives only
/// while there is work. An idle-class thread that sat waiting for the
/// whole run was the last of the world to go when the world was SIGKILLed
/// on a busy machine (a killed process ends once each of its threads has
/// run), and until then its node counted as alive: the next run of the
/// fleet name was refused as still running.
pub struct Reaper {
    config: Config,
    work: Arc<Mutex<Work>>,
    thread: Option<JoinHandle<()>>,
}

/// What the thread has been asked.
#[derive(Default)]
struct Work {
    /// A removal is asked for that has not started.
    asked: bool,
    /// The thread runs (and will look at `asked` again before it ends).
    running: bool,
}

impl Reaper {
    /// A reaper for the nodes of `config` (the fleet's prefix).
    pub fn new(config: &Config) -> Self {
        Self {
            config: config.clone(),
            work: Arc::default(),
            thread: None,
        }
    }

    /// Asks for one removal of every dead node's resources, soon; it does
    /// not wait. Requests made while one removal runs make one more.
    pub fn request(&mut self) {
        let mut work = self.work.lock().unwrap_or_else(|e| e.into_inner());
        work.asked = true;
        if work.running {
            return;
        }
        work.running = true;
        drop(work);
        if let Some(done) = self.thread.take() {
            let _ = done.join();
        }
        let (config, work) = (self.config.clone(), Arc::clone(&self.work));
        let spawned = std::thread::Builder::new()
            .name("reaper".into())
            .spawn(move || reap_while_asked(&config, &work));
        match spawned {
            Ok(thread) => self.thread = Some(thread),
            Err(e) => {
                warn!("cannot start the reaper thread ({e}): removing on the tick path");
                self.work.lock().unwrap_or_else(|e| e.into_inner()).running = false;
                remove_dead_nodes(&self.config);
            }
        }
    }
}

impl Drop for Reaper {
    /// Lets the thread finish what it was asked (so no dead planner's
    /// files outlive the world).
    fn drop(&mut self) {
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn reap_while_asked(config: &Config, work: &Mutex<Work>) {
    // The idle class: at nice 10 or 19 the removal's 200-450 ms at 512
    // robots took enough from the world's own thread to add 8-20 ms to a
    // tick's round trip; in the idle class, 0-5 ms. On a machine with no
    // idle time it waits; a successor planner waits for it, at most
    // `planner`'s 2 s, then removes the dead node itself.
    if let Err(e) = runtime::process::enter_idle_class() {
        debug!("the reaper runs at normal priority: {e}");
    }
    loop {
        {
            let mut w = work.lock().unwrap_or_else(|e| e.into_inner());
            if !w.asked {
                w.running = false;
                return;
            }
            // One removal answers every request made so far.
            w.asked = false;
        }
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
