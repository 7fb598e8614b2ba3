//! A fleet's life as a whole, seen from outside its processes: claiming a
//! fleet name for a run, clearing what a crashed fleet left, finding a live
//! process of the fleet, and noticing that the world has gone.
//!
//! Everything here reads iceoryx2's node list or the files of the fleet's
//! prefix; none of it is on a tick path.

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use shared::run_dir::ProcessMemory;
use shared::services::{self, node_names, FleetName, Ipc, TransportError, WorldStateService};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// A fleet name that is in use by a live process.
#[derive(Debug, thiserror::Error)]
#[error(
    "fleet {fleet} is already running (live pids {pids:?}); stop it or use another --fleet name"
)]
pub struct FleetInUse {
    pub fleet: String,
    pub pids: Vec<i32>,
}

/// iceoryx2 could not list the nodes of a fleet, so whether a process of
/// it lives is unknown: nothing that needs to know goes ahead.
#[derive(Debug, thiserror::Error)]
#[error("cannot list the processes of fleet {fleet} (iceoryx2's node list failed)")]
pub struct NodeListError {
    pub fleet: String,
    #[source]
    pub source: iceoryx2::node::NodeListFailure,
}

/// Why a crashed fleet's files were not cleared.
#[derive(Debug, thiserror::Error)]
pub enum ResetError {
    /// A live process uses the name: its files are in use.
    #[error(transparent)]
    InUse(#[from] FleetInUse),
    /// Whether a process of the fleet lives is unknown.
    #[error(transparent)]
    List(#[from] NodeListError),
}

/// Why a fleet name could not be claimed for a run.
#[derive(Debug, thiserror::Error)]
pub enum ClaimError {
    /// A live process uses the name.
    #[error(transparent)]
    InUse(#[from] FleetInUse),
    /// Whether a process of the fleet lives is unknown.
    #[error(transparent)]
    List(#[from] NodeListError),
    /// The launcher's own node could not be made.
    #[error("cannot hold fleet name {fleet}")]
    Node {
        fleet: String,
        #[source]
        source: TransportError,
    },
}

impl From<ResetError> for ClaimError {
    fn from(e: ResetError) -> Self {
        match e {
            ResetError::InUse(e) => Self::InUse(e),
            ResetError::List(e) => Self::List(e),
        }
    }
}

/// The world did not publish in time.
#[derive(Debug, thiserror::Error)]
#[error("no world of fleet {fleet} appeared within {} ms", .waited.as_millis())]
pub struct NoWorld {
    pub fleet: String,
    pub waited: Duration,
    /// Why the last try to open the service failed; `None` if the service
    /// was there but its publisher never came.
    #[source]
    pub last: Option<TransportError>,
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
pub fn claim_fleet(fleet: &FleetName) -> Result<Node<Ipc>, ClaimError> {
    reset_stale_fleet(fleet)?;
    let claim = services::node(fleet, node_names::LAUNCHER).map_err(|source| ClaimError::Node {
        fleet: fleet.to_string(),
        source,
    })?;
    let others = live_pids(fleet, Some(claim.id()))?;
    if !others.is_empty() {
        return Err(FleetInUse {
            fleet: fleet.to_string(),
            pids: others,
        }
        .into());
    }
    Ok(claim)
}

/// The pids of the fleet's live nodes, but for the node `except`. An
/// error, not an empty list, when the nodes cannot be listed: a fleet in
/// use must never pass for a free one.
fn live_pids(
    fleet: &FleetName,
    except: Option<&iceoryx2::identifiers::UniqueNodeId>,
) -> Result<Vec<i32>, NodeListError> {
    let mut pids = Vec::new();
    Node::<Ipc>::list(&fleet.config(), |state| {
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
    })
    .map_err(|source| NodeListError {
        fleet: fleet.to_string(),
        source,
    })?;
    Ok(pids)
}

/// Every file of the fleet's prefix in `/dev/shm` (its shared memory and,
/// in [`services::ROOT`], its node and service files) and in
/// `/tmp/iceoryx2`, where versions before that kept them.
pub fn fleet_files(fleet: &FleetName) -> Vec<PathBuf> {
    let prefix = fleet.prefix();
    let mut found = Vec::new();
    let mut stack = vec![PathBuf::from("/dev/shm"), PathBuf::from("/tmp/iceoryx2")];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if entry.file_name().to_string_lossy().starts_with(&prefix) {
                found.push(path);
            }
        }
    }
    found
}

/// Makes a fleet name usable again after any crash. With no live node in
/// the fleet nobody uses its files, so every file of its prefix goes: this
/// also removes what iceoryx2's own dead-node cleanup cannot, a node killed
/// while it was being created or cleaned up (it is neither alive nor
/// recognisably dead, and the services it touched would stay forever).
/// Refuses when a node of the fleet is alive. Returns the files removed.
pub fn reset_stale_fleet(fleet: &FleetName) -> Result<usize, ResetError> {
    let pids = live_pids(fleet, None)?;
    if !pids.is_empty() {
        return Err(FleetInUse {
            fleet: fleet.to_string(),
            pids,
        }
        .into());
    }
    let mut removed = 0;
    for path in fleet_files(fleet) {
        if std::fs::remove_file(&path).is_ok() {
            removed += 1;
            // A node directory left empty by this goes too.
            if let Some(node_dir) = path
                .parent()
                .filter(|d| d.parent().and_then(|n| n.file_name()) == Some("nodes".as_ref()))
            {
                let _ = std::fs::remove_dir(node_dir);
            }
        }
    }
    Ok(removed)
}

/// Waits for a stream the world publishes (it may start after us): tries
/// `open`, every 20 ms at first and less often the longer it waits, then
/// waits for the world's publisher on it.
/// `Ok(None)` when a signal ([`crate::signals`]) came first.
///
/// The service alone is not the world being up: its publisher follows it,
/// and a thousand planners let through in between, each asking after a
/// world with no publisher yet, starved the world of the CPU it needed to
/// make it (start-up went from 2 s to over a minute at 1024 robots).
pub fn await_world_service(
    fleet: &FleetName,
    timeout: Duration,
    mut open: impl FnMut() -> Result<WorldStateService, TransportError>,
) -> Result<Option<WorldStateService>, NoWorld> {
    let mut service = None;
    // Backing off: a thousand planners opening every 20 ms took CPU from
    // the very world making the services (a 1024-robot start-up beside a
    // compile ran out of its 10 s).
    poll_for_world(fleet, timeout, Backoff::Grow, || {
        if service.is_none() {
            service = Some(open().map_err(Some)?);
        }
        let published = service
            .as_ref()
            .is_some_and(|s| s.dynamic_config().number_of_publishers() > 0);
        match service.take() {
            Some(s) if published => Ok(s),
            kept => {
                service = kept;
                Err(None)
            }
        }
    })
}

/// Waits for a service the world creates, trying `open` every 20 ms, but
/// not for a publisher on it: for the monitor, whose subscriber must be
/// there before the world's first sample (the world waits for it), and
/// which is one process, not a thousand. `Ok(None)` when a signal came
/// first.
pub fn await_service<T>(
    fleet: &FleetName,
    timeout: Duration,
    mut open: impl FnMut() -> Result<T, TransportError>,
) -> Result<Option<T>, NoWorld> {
    poll_for_world(fleet, timeout, Backoff::None, || open().map_err(Some))
}

/// How often a waiting process tries again.
enum Backoff {
    /// Every 20 ms.
    None,
    /// From 20 ms, half as long again each time, up to 200 ms.
    Grow,
}

/// Tries `attempt` until it succeeds, `timeout` passes (the last error it
/// gave, if any, says why) or a signal comes (`Ok(None)`); between tries
/// sleeps, waking at once for a signal.
fn poll_for_world<T>(
    fleet: &FleetName,
    timeout: Duration,
    backoff: Backoff,
    mut attempt: impl FnMut() -> Result<T, Option<TransportError>>,
) -> Result<Option<T>, NoWorld> {
    let until = Instant::now() + timeout;
    let mut pause = Duration::from_millis(20);
    loop {
        if crate::signals::received().is_some() {
            return Ok(None);
        }
        let last = match attempt() {
            Ok(found) => return Ok(Some(found)),
            Err(last) => last,
        };
        if Instant::now() >= until {
            return Err(NoWorld {
                fleet: fleet.to_string(),
                waited: timeout,
                last,
            });
        }
        crate::signals::sleep(pause);
        if let Backoff::Grow = backoff {
            pause = (pause * 3 / 2).min(Duration::from_millis(200));
        }
    }
}

/// How long the processes of a fleet of `robots` wait for one another at
/// start-up: the world makes a service per robot and a thousand processes
/// share the cores, so the wait grows with the fleet (10 s, plus 10 ms a
/// robot: 20 s at 1024).
pub fn startup_timeout(robots: usize) -> Duration {
    Duration::from_millis(10_000 + 10 * robots as u64)
}

/// The pid of the live node called `name` in this fleet, from iceoryx2's
/// node list. Listing reads every node's files: resolve a pid once and then
/// watch it with [`pid_alive`], which is O(1).
pub fn live_node_pid(node: &Node<Ipc>, name: &str) -> Option<i32> {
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

/// The pid of the process that publishes on `service` (its first
/// publisher), from the publisher's node id: O(1), where the node list
/// reads the files of every node of the machine. None without a publisher.
pub fn publisher_pid<Payload, Header>(
    service: &iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, Payload, Header>,
) -> Option<i32>
where
    Payload: IceoryxSend + std::fmt::Debug + ?Sized,
    Header: std::fmt::Debug + ZeroCopySend,
{
    let mut pid = None;
    service.dynamic_config().list_publishers(|d| {
        pid = d.node_id.pid::<Ipc>().ok().map(|p| p.value());
        CallbackProgression::Stop
    });
    pid
}

/// A `/proc/PID/<file>` field in kB (`VmRSS:` of `status`, `Pss:` of
/// `smaps_rollup`).
pub fn proc_kib(pid: u32, file: &str, field: &str) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/{file}")).ok()?;
    let line = text.lines().find(|l| l.starts_with(field))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The memory of every live process of the fleet `node` is in, by node
/// name. Reads every node's files and two /proc files per process: for a
/// sample now and then, not for a tick loop.
pub fn fleet_memory(node: &Node<Ipc>) -> Vec<ProcessMemory> {
    let mut live = Vec::new();
    let _ = Node::<Ipc>::list(node.config(), |state| {
        if let NodeState::Alive(view) = &state {
            if let Some(d) = view.details().as_ref() {
                live.push((d.name().as_str().to_string(), d.process_id().value() as u32));
            }
        }
        CallbackProgression::Continue
    });
    let mut processes: Vec<ProcessMemory> = live
        .into_iter()
        .filter_map(|(node, pid)| {
            Some(ProcessMemory {
                rss_kib: proc_kib(pid, "status", "VmRSS:")?,
                pss_kib: proc_kib(pid, "smaps_rollup", "Pss:")?,
                node,
                pid,
            })
        })
        .collect();
    processes.sort_by(|a, b| a.node.cmp(&b.node));
    processes
}

/// Whether a process runs. A zombie does not: it is dead, only not reaped.
pub fn pid_alive(pid: i32) -> bool {
    process_state(pid).is_some_and(|state| state != 'Z')
}

/// Whether process `pid` is stopped by a signal (SIGSTOP): state `T`.
pub fn pid_stopped(pid: i32) -> bool {
    process_state(pid) == Some('T')
}

/// The state letter of `/proc/PID/stat` (R, S, D, T, Z, ...); None when
/// there is no such process.
fn process_state(pid: i32) -> Option<char> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name is in parentheses and may hold anything: the state
    // follows the last ')'.
    stat.rsplit(')').next()?.trim_start().chars().next()
}

/// How often a process waiting on the world (a planner, the monitor)
/// checks that it is still alive ([`WorldWatch`]): a dead world is
/// noticed within this, and the checks cost next to nothing at this rate.
pub const WORLD_CHECK: Duration = Duration::from_millis(400);

/// Tells whether the world is still alive, cheaply enough for a timer.
pub struct WorldWatch<'a> {
    service: &'a WorldStateService,
    pid: Option<i32>,
}

impl<'a> WorldWatch<'a> {
    /// Watches the process that publishes `service`, the world state. Its
    /// pid comes from the publisher's node id, in O(1): the node list reads
    /// every node's details file, and a thousand planners doing that on a
    /// timer took all the CPU there was.
    pub fn of_world_state(service: &'a WorldStateService) -> Self {
        let mut watch = Self { service, pid: None };
        watch.find_pid();
        watch
    }

    fn find_pid(&mut self) {
        self.pid = publisher_pid(self.service);
    }

    /// False once the world process has gone. Without a publisher pid
    /// (a monitor can join before the world has made its publisher) the
    /// node list decides: one process asking now and then, never the
    /// planners, which join only once the publisher is there.
    pub fn alive(&mut self, node: &Node<Ipc>) -> bool {
        if self.pid.is_none() {
            self.find_pid();
        }
        match self.pid {
            Some(pid) => pid_alive(pid),
            None => live_node_pid(node, node_names::WORLD).is_some(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A claimed name is refused to the next claim, with the claimer's pid,
    /// and is free again once the claim is dropped. Real iceoryx2 nodes,
    /// under a fleet name of this test's own.
    #[test]
    fn a_claimed_fleet_name_is_refused_until_released() {
        let fleet = FleetName::new(&format!("claim-{}", std::process::id())).unwrap();
        let claim = claim_fleet(&fleet).expect("a fresh name");
        let refused = claim_fleet(&fleet).expect_err("claimed twice");
        let ClaimError::InUse(in_use) = refused else {
            panic!("{refused:?}")
        };
        assert_eq!(in_use.pids, vec![std::process::id() as i32]);
        assert!(reset_stale_fleet(&fleet).is_err(), "reset while claimed");
        drop(claim);
        let again = claim_fleet(&fleet).expect("free after the drop");
        drop(again);
        reset_stale_fleet(&fleet).expect("nothing alive");
        assert_eq!(fleet_files(&fleet), Vec::<PathBuf>::new());
    }

    /// Resetting fleet `X` leaves a live fleet `X_b` alone: its files are
    /// not under `X`'s prefix.
    #[test]
    fn a_reset_spares_a_fleet_whose_name_it_starts() {
        let short = FleetName::new(&format!("iso-{}", std::process::id())).unwrap();
        let long = FleetName::new(&format!("{short}_b")).unwrap();
        let held = claim_fleet(&long).expect("a fresh name");
        let before = fleet_files(&long);
        assert!(!before.is_empty());
        reset_stale_fleet(&short).expect("nothing of the short name runs");
        assert_eq!(fleet_files(&long), before);
        drop(held);
        reset_stale_fleet(&long).unwrap();
        reset_stale_fleet(&short).unwrap();
    }
}
