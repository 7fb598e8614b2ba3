//! The tick collector: after a tick is published, gather one plan per
//! expected robot until every one is in (lockstep) or the tick closes,
//! check each, and find out whether a silent planner is dead.

use crate::ports::Ports;
use crate::sim::{check_ask, check_plan, AcceptedPlan, PlanRejection, Sim};
use anyhow::Context;
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::prelude::*;
use runtime::lifecycle;
use shared::clock::monotonic_ns;
use shared::services::{Ipc, PlanSubscriber};
use shared::RobotStatus;
use std::time::Instant;
use tracing::{debug, warn};

/// One tick's plans, in buffers reused from tick to tick so the tick loop
/// does not allocate.
pub struct Collector {
    /// Robot ids the last wake-up named.
    woken: Vec<usize>,
    accepted: Vec<Option<AcceptedPlan>>,
    expected: Vec<bool>,
    missing: Vec<usize>,
    /// Per robot, the publisher of its last plan: the planner process it
    /// had. A plan from another one, or a missing plan while that one has
    /// left the service, means the planner was replaced (see
    /// [`Collector::replaced_planners`]).
    publishers: Vec<Option<UniquePublisherId>>,
    /// Robots whose plan this tick came from a new publisher.
    replaced: Vec<usize>,
}

/// How a tick's collection ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Closed {
    /// Every expected plan is in, or the tick's time is up.
    Normally,
    /// A signal arrived: the run stops after this tick.
    BySignal,
}

impl Collector {
    pub fn new(robots: usize) -> Self {
        Self {
            woken: Vec::with_capacity(robots),
            accepted: vec![None; robots],
            expected: vec![false; robots],
            missing: Vec::with_capacity(robots),
            publishers: vec![None; robots],
            replaced: Vec::new(),
        }
    }

    /// Collects the plans for the open tick of `sim` until `close_at`; in
    /// lockstep (`!realtime`) the tick closes as soon as every expected
    /// plan is in, in real time always at `close_at`.
    pub fn collect(
        &mut self,
        waitset: &WaitSet<Ipc>,
        ready_guard: &WaitSetGuard<'_, '_, Ipc>,
        ports: &Ports,
        sim: &mut Sim,
        close_at: Instant,
        realtime: bool,
    ) -> anyhow::Result<Closed> {
        let n = sim.robot_count();
        self.accepted.iter_mut().for_each(|a| *a = None);
        self.replaced.clear();
        for (i, e) in self.expected.iter_mut().enumerate() {
            *e = sim.expects_plan(i);
        }
        let mut pending = self.expected.iter().filter(|e| **e).count();
        let mut closed = Closed::Normally;
        // With nothing to wait for the deadline still runs, so a fleet of
        // lost planners cannot spin.
        let nothing_expected = pending == 0;
        while realtime || pending > 0 || nothing_expected {
            if runtime::signals::received().is_some() {
                closed = Closed::BySignal;
                break;
            }
            let now = Instant::now();
            if now >= close_at {
                break;
            }
            self.woken.clear();
            let woken = &mut self.woken;
            waitset
                .wait_and_process_once_with_timeout(
                    |id| {
                        if id.has_event_from(ready_guard) {
                            let _ = ports.ready.try_wait(|a| woken.push(a.id.as_value()));
                        }
                        CallbackProgression::Continue
                    },
                    close_at - now,
                )
                .context("waiting for plans failed")?;
            for k in 0..self.woken.len() {
                let id = self.woken[k];
                if id < n {
                    pending -= self.drain(&ports.plans[id], id, sim)?;
                }
            }
        }
        // A notification can be coalesced away; one last look at everyone
        // still pending before the tick closes.
        for i in 0..n {
            if self.expected[i] && self.accepted[i].is_none() {
                self.drain(&ports.plans[i], i, sim)?;
            }
        }
        self.missing.clear();
        let (expected, accepted) = (&self.expected, &self.accepted);
        self.missing
            .extend((0..n).filter(|&i| expected[i] && accepted[i].is_none()));
        for &i in &self.missing {
            sim.count_missing(i);
        }
        Ok(closed)
    }

    /// Takes every plan waiting on robot `i`'s service; returns 1 if it
    /// accepted the plan this tick was waiting for.
    fn drain(
        &mut self,
        subscriber: &PlanSubscriber,
        i: usize,
        sim: &mut Sim,
    ) -> anyhow::Result<usize> {
        let step_radius = sim.scenario.planner.step_radius;
        let mut newly = 0;
        while let Some(sample) = subscriber
            .receive()
            .with_context(|| format!("cannot receive robot {i}'s plan"))?
        {
            let arrival_ns = monotonic_ns();
            let publisher = sample.header().publisher_id();
            match self.publishers[i] {
                Some(p) if p == publisher => {}
                Some(_) => {
                    self.replaced.push(i);
                    self.publishers[i] = Some(publisher);
                }
                None => self.publishers[i] = Some(publisher),
            }
            let plan = *sample.payload();
            let checked = check_plan(&plan, sim.robot(i), sim.tick, step_radius)
                .and_then(|()| check_ask(&plan, sim.robots(), i));
            match checked {
                Ok(()) if self.expected[i] && self.accepted[i].is_none() => {
                    self.accepted[i] = Some(AcceptedPlan { plan, arrival_ns });
                    newly = 1;
                }
                Ok(()) => {
                    sim.count_rejected(i, false);
                    warn!(
                        robot = i,
                        tick = sim.tick,
                        "rejected a second plan for the same tick"
                    );
                }
                Err(reason) => {
                    let late =
                        matches!(reason, PlanRejection::WrongTick { got, open } if got < open);
                    sim.count_rejected(i, late);
                    // A slow planner is late every tick: say so once, the
                    // report counts the rest.
                    if !late || sim.robot(i).plans_late == 1 {
                        warn!(robot = i, tick = sim.tick, "rejected plan: {reason}");
                    } else {
                        debug!(robot = i, tick = sim.tick, "rejected plan: {reason}");
                    }
                }
            }
        }
        Ok(newly)
    }

    /// Robots whose planner process was replaced since its last plan and
    /// that the world has not declared lost: a plan came from a new
    /// publisher, or the plan is missing and the publisher of the last one
    /// has left the service. A planner restarted quickly (`--restart-after`
    /// after a kill by hand) removes its predecessor's stale node when it
    /// starts, so the dead-node check cannot see that death; this can.
    pub fn replaced_planners(&self, ports: &Ports, sim: &Sim) -> Vec<usize> {
        let mut replaced: Vec<usize> = self.replaced.clone();
        for &i in &self.missing {
            let Some(last) = self.publishers[i] else {
                continue;
            };
            let mut present = false;
            ports.plan_service(i).dynamic_config().list_publishers(|p| {
                present |= p.publisher_id == last;
                CallbackProgression::Continue
            });
            if !present {
                replaced.push(i);
            }
        }
        replaced.retain(|&i| sim.status(i) != RobotStatus::PlannerLost);
        replaced.sort_unstable();
        replaced.dedup();
        replaced
    }

    /// Forgets the planner of every robot declared lost after this tick's
    /// collection: the next plan is its successor's, and that is a rejoin,
    /// not a replacement. Only a robot whose plan was missing or came from
    /// a new publisher can just have been declared lost, so only those are
    /// looked at (none, on a tick with every plan in).
    pub fn forget_lost(&mut self, sim: &Sim) {
        for &i in self.missing.iter().chain(&self.replaced) {
            if sim.status(i) == RobotStatus::PlannerLost {
                self.publishers[i] = None;
            }
        }
    }

    /// The accepted plans of the tick, by robot.
    pub fn accepted(&self) -> &[Option<AcceptedPlan>] {
        &self.accepted
    }

    /// Robots whose expected plan did not come.
    pub fn missing(&self) -> &[usize] {
        &self.missing
    }

    /// Publish to the last accepted plan's arrival; 0 when none came.
    pub fn round_trip_ns(&self, publish_ns: u64) -> u64 {
        self.accepted
            .iter()
            .flatten()
            .map(|a| a.arrival_ns.saturating_sub(publish_ns))
            .max()
            .unwrap_or(0)
    }
}

/// A planner that missed its tick may be dead. Its plan publisher's node
/// names its process, so telling costs a read of `/proc` per missing plan,
/// not the scan of every node of the machine that took 80-120 ms at 512
/// robots.
/// A dead planner's robot is marked lost; what the planner left behind is
/// the [`crate::reaper::Reaper`]'s to remove. True if a planner was found
/// dead or gone.
pub fn detect_lost_planners(sim: &mut Sim, ports: &Ports, missing: &[usize]) -> bool {
    let mut found = false;
    for &i in missing {
        if sim.status(i) == RobotStatus::PlannerLost {
            continue;
        }
        match ports.planner_pid(i) {
            // Late, or stopped: not lost.
            Some(pid) if lifecycle::pid_alive(pid) => continue,
            Some(_) => warn!(
                robot = i,
                tick = sim.tick,
                "planner process is dead; robot holds until a planner rejoins"
            ),
            // A planner that exited on its own left no publisher.
            None => warn!(
                robot = i,
                tick = sim.tick,
                "planner is gone; robot holds until a planner rejoins"
            ),
        }
        sim.mark_lost(i);
        found = true;
    }
    found
}
