//! Fault injection on a schedule: the world SIGKILLs planners just before
//! the ticks the user named (`--kill ROBOT@TICK`), and with
//! `--restart-after T` in lockstep holds tick `TICK + T` until the
//! restarted planner has joined (in real time the fleet never waits for
//! it). It stops planners (`--stop ROBOT@TICK:TICKS`, SIGSTOP) and
//! continues them (SIGCONT) the same way. The world does all of it itself,
//! so a seeded lockstep run with a fault schedule is reproducible whatever
//! the scheduling.

use crate::ports::Ports;
use crate::sim::Sim;
use iceoryx2::prelude::*;
use runtime::lifecycle;
use shared::faults::{Kill, Stop};
use shared::services::Ipc;
use std::time::{Duration, Instant};
use tracing::{debug_span, info, warn};

/// The kills, restarts and stops of a run.
#[derive(Debug, PartialEq)]
pub struct FaultSchedule {
    kills: Vec<Kill>,
    restart_after: Option<u64>,
    stops: Vec<Stop>,
    /// (robot, pid) of the planners stopped now: they are continued on
    /// schedule, and on the way out whatever happens ([`Drop`]), so no
    /// process of the fleet is left stopped.
    stopped: Vec<(usize, i32)>,
}

impl FaultSchedule {
    /// The schedule for a fleet of `robots`: faults of robots it does not
    /// have are dropped.
    pub fn new(kills: &[Kill], stops: &[Stop], restart_after: Option<u64>, robots: usize) -> Self {
        Self {
            kills: kills
                .iter()
                .copied()
                .filter(|k| (k.robot as usize) < robots)
                .collect(),
            restart_after,
            stops: stops
                .iter()
                .copied()
                .filter(|s| (s.robot as usize) < robots)
                .collect(),
            stopped: Vec::new(),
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

    /// Robots whose planner is stopped just before `tick` is published.
    pub fn stops_at(&self, tick: u64) -> impl Iterator<Item = usize> + '_ {
        self.stops
            .iter()
            .filter(move |s| s.tick == tick)
            .map(|s| s.robot as usize)
    }

    /// Robots whose stopped planner is continued just before `tick`.
    pub fn continues_at(&self, tick: u64) -> impl Iterator<Item = usize> + '_ {
        self.stops
            .iter()
            .filter(move |s| s.until() == tick)
            .map(|s| s.robot as usize)
    }

    /// Does what is due before the open tick of `sim` is published: kills,
    /// continues and stops. `lockstep` then waits (at most `deadline` each)
    /// for the planners due back, and for a continued planner's answer to
    /// the tick it woke up to (see [`await_stale_answer`]).
    pub fn before_publish(
        &mut self,
        waitset: &WaitSet<Ipc>,
        ports: &Ports,
        sim: &mut Sim,
        deadline: Duration,
        lockstep: bool,
    ) {
        let tick = sim.tick;
        for robot in self.kills_at(tick) {
            kill_planner(ports, sim, robot);
        }
        let continues: Vec<usize> = self.continues_at(tick).collect();
        for robot in continues {
            self.continue_planner(sim, robot);
            if lockstep {
                await_stale_answer(waitset, ports, robot, deadline);
            }
        }
        let stops: Vec<usize> = self.stops_at(tick).collect();
        for robot in stops {
            self.stop_planner(ports, sim, robot);
        }
        // A real-time fleet does not wait for a restarted planner's start
        // (a process to exec, services to open): its robot is taken back
        // at the first tick its planner is there.
        if lockstep {
            for robot in self.rejoins_at(tick) {
                await_rejoin(waitset, ports, robot, deadline);
            }
        }
    }

    /// SIGSTOPs robot `robot`'s planner and makes sure it has stopped, so
    /// it cannot answer the tick about to be published.
    fn stop_planner(&mut self, ports: &Ports, sim: &mut Sim, robot: usize) {
        let Some(pid) = signal_planner(ports, sim, robot, libc::SIGSTOP, "stop") else {
            return;
        };
        self.stopped.push((robot, pid));
        sim.set_stopped(robot, true);
        let until = Instant::now() + Duration::from_secs(2);
        while !lifecycle::pid_stopped(pid) && lifecycle::pid_alive(pid) && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// SIGCONTs robot `robot`'s stopped planner.
    fn continue_planner(&mut self, sim: &mut Sim, robot: usize) {
        let Some(k) = self.stopped.iter().position(|&(r, _)| r == robot) else {
            return;
        };
        let (_, pid) = self.stopped.swap_remove(k);
        info!(
            robot,
            pid,
            tick = sim.tick,
            "fault injection: SIGCONT to the planner"
        );
        // SAFETY: kill(2) with the pid this schedule stopped.
        unsafe { libc::kill(pid, libc::SIGCONT) };
        sim.set_stopped(robot, false);
    }
}

impl Drop for FaultSchedule {
    fn drop(&mut self) {
        for &(_, pid) in &self.stopped {
            // SAFETY: kill(2) with a pid this schedule stopped.
            unsafe { libc::kill(pid, libc::SIGCONT) };
        }
    }
}

/// A planner continued before tick T was stopped since T - TICKS: its
/// newest state is tick T - 1, and it answers that (late) before it sees
/// T. Lockstep waits for that answer before publishing T, at most
/// `deadline`, so the planner's own history (its deadlock breaker) is the
/// same in every run of the seed.
fn await_stale_answer(waitset: &WaitSet<Ipc>, ports: &Ports, robot: usize, deadline: Duration) {
    let answered = || ports.plans[robot].has_samples().unwrap_or(true);
    if !await_planner(waitset, ports, deadline, answered) {
        warn!(
            robot,
            "the continued planner did not answer within the deadline"
        );
    }
}

/// SIGKILLs robot `robot`'s planner before the tick is published, and makes
/// sure it is dead, so it cannot answer this tick: the outcome does not
/// depend on how fast the kill lands.
fn kill_planner(ports: &Ports, sim: &mut Sim, robot: usize) {
    let _span = debug_span!(target: "tick", "kill_planner", robot).entered();
    let Some(pid) = signal_planner(ports, sim, robot, libc::SIGKILL, "kill") else {
        return;
    };
    sim.mark_killed(robot);
    let until = Instant::now() + Duration::from_secs(2);
    while lifecycle::pid_alive(pid) && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Sends `signal` to robot `robot`'s live planner for a scheduled `fault`
/// (`kill`, `stop`); its pid, or None (said in a warning) if the robot
/// has no live planner.
fn signal_planner(ports: &Ports, sim: &Sim, robot: usize, signal: i32, fault: &str) -> Option<i32> {
    let pid = ports
        .planner_pid(robot)
        .filter(|&pid| plans_for(pid, robot));
    let Some(pid) = pid else {
        warn!(
            robot,
            tick = sim.tick,
            "scheduled {fault}: robot has no live planner"
        );
        return None;
    };
    info!(
        robot,
        pid,
        tick = sim.tick,
        signal,
        "fault injection: {fault} the planner"
    );
    // SAFETY: kill(2) with the pid of the process iceoryx2 names as the
    // publisher of this fleet's robot's plans.
    unsafe { libc::kill(pid, signal) };
    Some(pid)
}

/// Whether process `pid` runs, started as robot `robot`'s planner: its
/// arguments hold `--robot ROBOT` (a planner's, whether the launcher or a
/// user started it). A dead process has none: a zombie's cmdline is empty,
/// a reaped one's is not there. The process that publishes a robot's plans may be
/// another: a remote robot's come through the link to its host, which a
/// fault meant for a planner must not hit.
fn plans_for(pid: i32, robot: usize) -> bool {
    let Ok(cmdline) = std::fs::read(format!("/proc/{pid}/cmdline")) else {
        return false;
    };
    let args: Vec<&[u8]> = cmdline.split(|&b| b == 0).collect();
    let (robot, joined) = (robot.to_string(), format!("--robot={robot}"));
    args.contains(&joined.as_bytes())
        || args
            .windows(2)
            .any(|w| w[0] == b"--robot" && w[1] == robot.as_bytes())
}

/// Holds the tick until robot `robot`'s restarted planner has a publisher,
/// at most `deadline` (or until a signal).
fn await_rejoin(waitset: &WaitSet<Ipc>, ports: &Ports, robot: usize, deadline: Duration) {
    let _span = debug_span!(target: "tick", "await_rejoin", robot).entered();
    if !await_planner(waitset, ports, deadline, || ports.has_live_planner(robot)) {
        warn!(
            robot,
            "the restarted planner did not join within the deadline"
        );
    }
}

/// Waits until `done`, at most `deadline`; false if it was not. A planner
/// that joins or answers rings the plan event, which wakes the wait; a
/// signal ends it at once (as done: the run is stopping).
fn await_planner(
    waitset: &WaitSet<Ipc>,
    ports: &Ports,
    deadline: Duration,
    done: impl Fn() -> bool,
) -> bool {
    let until = Instant::now() + deadline;
    while !done() && runtime::signals::received().is_none() {
        let now = Instant::now();
        if now >= until {
            return false;
        }
        let _ = waitset.wait_and_process_once_with_timeout(
            |_| {
                let _ = ports.ready.try_wait(|_| {});
                CallbackProgression::Continue
            },
            (until - now).min(Duration::from_millis(5)),
        );
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A process is robot 3's planner by its `--robot 3` (either form),
    /// not robot 4's; a process without one (this test) is nobody's.
    #[test]
    fn a_planner_is_told_by_its_robot_argument() {
        for args in [["--robot", "3"].as_slice(), ["--robot=3"].as_slice()] {
            let mut child = std::process::Command::new("sh")
                .args(["-c", "sleep 5", "planner"])
                .args(args)
                .spawn()
                .unwrap();
            let pid = child.id() as i32;
            // The cmdline is there once sh has been exec'ed.
            let until = Instant::now() + Duration::from_secs(5);
            while !plans_for(pid, 3) && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(5));
            }
            assert!(plans_for(pid, 3), "{args:?}");
            assert!(!plans_for(pid, 4), "{args:?}");
            let _ = child.kill();
            let _ = child.wait();
        }
        assert!(!plans_for(std::process::id() as i32, 3));
    }

    #[test]
    fn kills_and_rejoins_fall_on_their_ticks() {
        let kills = [
            Kill { robot: 2, tick: 3 },
            Kill { robot: 4, tick: 5 },
            Kill { robot: 9, tick: 3 },
        ];
        let s = FaultSchedule::new(&kills, &[], Some(3), 5);
        assert_eq!(
            s.kills_at(3).collect::<Vec<_>>(),
            vec![2],
            "robot 9 is not in the fleet"
        );
        assert_eq!(s.kills_at(4).count(), 0);
        assert_eq!(s.rejoins_at(6).collect::<Vec<_>>(), vec![2]);
        assert_eq!(s.rejoins_at(8).collect::<Vec<_>>(), vec![4]);
        let no_restarts = FaultSchedule::new(&kills, &[], None, 5);
        assert!((0..20).all(|t| no_restarts.rejoins_at(t).count() == 0));
    }

    #[test]
    fn stops_and_continues_fall_on_their_ticks() {
        let stops: Vec<Stop> = ["3@10:5", "1@2:1", "7@1:1"]
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        let s = FaultSchedule::new(&[], &stops, None, 5);
        assert_eq!(s.stops_at(10).collect::<Vec<_>>(), vec![3]);
        assert_eq!(s.continues_at(15).collect::<Vec<_>>(), vec![3]);
        assert_eq!(s.stops_at(2).collect::<Vec<_>>(), vec![1]);
        assert_eq!(s.continues_at(3).collect::<Vec<_>>(), vec![1]);
        assert_eq!(s.stops_at(1).count(), 0, "robot 7 is not in the fleet");
    }
}
