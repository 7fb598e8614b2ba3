//! Fault injection on a schedule: the world SIGKILLs planners just before
//! the ticks the user named (`--kill ROBOT@TICK`), and with
//! `--restart-after T` holds tick `TICK + T` until the restarted planner
//! has joined. The world does both itself, so a seeded run with a kill
//! schedule is reproducible whatever the scheduling.

use crate::ports::Ports;
use crate::sim::Sim;
use iceoryx2::prelude::*;
use shared::faults::Kill;
use shared::lifecycle;
use shared::services::{node_names, Ipc};
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// The kills and restarts of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultSchedule {
    kills: Vec<Kill>,
    restart_after: Option<u64>,
}

impl FaultSchedule {
    /// The schedule for a fleet of `robots`: kills of robots it does not
    /// have are dropped.
    pub fn new(kills: &[Kill], restart_after: Option<u64>, robots: usize) -> Self {
        Self {
            kills: kills
                .iter()
                .copied()
                .filter(|k| (k.robot as usize) < robots)
                .collect(),
            restart_after,
        }
    }

    /// Robots whose planner is killed just before `tick` is published.
    pub fn kills_at(&self, tick: u64) -> impl Iterator<Item = usize> + '_ {
        self.kills
            .iter()
            .filter(move |k| k.tick == tick)
            .map(|k| k.robot as usize)
    }

    /// Robots whose restarted planner is due back at `tick`.
    pub fn rejoins_at(&self, tick: u64) -> impl Iterator<Item = usize> + '_ {
        self.kills
            .iter()
            .filter(move |k| {
                self.restart_after
                    .is_some_and(|after| k.tick + after == tick)
            })
            .map(|k| k.robot as usize)
    }

    /// Does what is due before the open tick of `sim` is published: kills,
    /// then waits (at most `deadline` each) for the planners due back.
    pub fn before_publish(
        &self,
        node: &Node<Ipc>,
        waitset: &WaitSet<Ipc>,
        ports: &Ports,
        sim: &mut Sim,
        deadline: Duration,
    ) {
        let tick = sim.tick;
        for robot in self.kills_at(tick) {
            kill_planner(node, sim, robot);
        }
        for robot in self.rejoins_at(tick) {
            await_rejoin(waitset, ports, robot, deadline);
        }
    }
}

/// SIGKILLs robot `robot`'s planner before the tick is published, and makes
/// sure it is dead, so it cannot answer this tick: the outcome does not
/// depend on how fast the kill lands.
fn kill_planner(node: &Node<Ipc>, sim: &mut Sim, robot: usize) {
    let Some(pid) = lifecycle::live_node_pid(node, &node_names::planner(robot as u32)) else {
        warn!(
            robot,
            tick = sim.tick,
            "scheduled kill: robot has no live planner"
        );
        return;
    };
    info!(
        robot,
        pid,
        tick = sim.tick,
        "fault injection: SIGKILL to the planner"
    );
    // SAFETY: kill(2) with a pid iceoryx2 reported for this fleet's node.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    sim.mark_killed(robot);
    let until = Instant::now() + Duration::from_secs(2);
    while lifecycle::pid_alive(pid) && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Holds the tick until robot `robot`'s restarted planner has a publisher,
/// at most `deadline` (or until a signal).
fn await_rejoin(waitset: &WaitSet<Ipc>, ports: &Ports, robot: usize, deadline: Duration) {
    let until = Instant::now() + deadline;
    while !ports.has_planner(robot) && shared::signals::received().is_none() {
        let now = Instant::now();
        if now >= until {
            warn!(
                robot,
                "the restarted planner did not join within the deadline"
            );
            return;
        }
        // The new planner says hello on the plan event.
        let _ = waitset.wait_and_process_once_with_timeout(
            |_| {
                let _ = ports.ready.try_wait(|_| {});
                CallbackProgression::Continue
            },
            (until - now).min(Duration::from_millis(5)),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kills_and_rejoins_fall_on_their_ticks() {
        let kills = [
            Kill { robot: 2, tick: 3 },
            Kill { robot: 4, tick: 5 },
            Kill { robot: 9, tick: 3 },
        ];
        let s = FaultSchedule::new(&kills, Some(3), 5);
        assert_eq!(
            s.kills_at(3).collect::<Vec<_>>(),
            vec![2],
            "robot 9 is not in the fleet"
        );
        assert_eq!(s.kills_at(4).count(), 0);
        assert_eq!(s.rejoins_at(6).collect::<Vec<_>>(), vec![2]);
        assert_eq!(s.rejoins_at(8).collect::<Vec<_>>(), vec![4]);
        let no_restarts = FaultSchedule::new(&kills, None, 5);
        assert!((0..20).all(|t| no_restarts.rejoins_at(t).count() == 0));
    }
}
