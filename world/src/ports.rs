//! The world's iceoryx2 ports: it creates every service of the fleet,
//! publishes the state of each tick, and tells from the plan services'
//! publisher counts which planners are there.

use crate::sim::Sim;
use anyhow::Context;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use runtime::lifecycle;
use shared::clock::monotonic_ns;
use shared::scenario::Scenario;
use shared::services::{
    self, Access, Capacity, Ipc, PlanService, PlanSubscriber, WorldStatePublisher,
};
use shared::world_state::WorldWriter;
use shared::{FleetName, Phase, RobotStatus, WorldHeader};
use std::time::{Duration, Instant};
use tracing::{debug_span, info, warn};

/// Everything the world publishes on and listens to.
pub struct Ports {
    /// The smallest cell of the published grids: about what a planner's
    /// step and the bodies around it cover.
    min_cell: f64,
    state: WorldStatePublisher,
    monitor: WorldStatePublisher,
    tick: Notifier<Ipc>,
    /// Planners notify it with their robot id when a plan is out.
    pub ready: Listener<Ipc>,
    plan_services: Vec<PlanService>,
    /// Robot i's plans.
    pub plans: Vec<PlanSubscriber>,
    monitor_service: services::WorldStateService,
}

impl Ports {
    /// Creates the fleet's services, sized for `scenario`; None if a signal
    /// came first. Creating a service takes milliseconds, so at a hundred
    /// robots the signal is looked for between services, not after all.
    pub fn create(
        node: &Node<Ipc>,
        fleet: &FleetName,
        scenario: &Scenario,
    ) -> anyhow::Result<Option<Self>> {
        let robots = scenario.robots.len();
        let capacity = Capacity {
            robots,
            obstacles: scenario.obstacles.len(),
        };
        let create = Access::Create(capacity);
        // Every other service first: planners and the monitor take the world
        // state service as the sign that the whole fleet's services exist.
        let mut plan_services = Vec::with_capacity(robots);
        let mut plans = Vec::with_capacity(robots);
        for robot in 0..robots as u32 {
            if runtime::signals::received().is_some() {
                return Ok(None);
            }
            let service = services::plan(node, fleet, robot, create).with_context(|| {
                format!("is a world of fleet {fleet} already running? Use another --fleet name (after a crash, `fleet run` clears a fleet name nothing uses)")
            })?;
            plans.push(
                service
                    .subscriber_builder()
                    .create()
                    .context("cannot create the world's plan subscriber")?,
            );
            plan_services.push(service);
        }
        let ready = services::plans_ready(node, fleet, create)?
            .listener_builder()
            .create()
            .context("cannot create the world's plan listener")?;
        let tick = services::world_tick(node, fleet, create)?
            .notifier_builder()
            .create()
            .context("cannot create the world's tick notifier")?;
        let monitor_service = services::monitor_state(node, fleet, create)?;
        let monitor = services::state_publisher(&monitor_service, capacity, false)
            .context("cannot create the world's monitor publisher")?;
        let state_service = services::world_state(node, fleet, create)?;
        let state = services::state_publisher(&state_service, capacity, true)
            .context("cannot create the world's state publisher")?;
        let largest = scenario.robots.iter().map(|r| r.radius).fold(0.0, f64::max);
        let p = &scenario.planner;
        let min_cell = 2.0 * p.step_radius + 2.0 * largest + p.safety_margin;
        Ok(Some(Self {
            min_cell,
            state,
            monitor,
            tick,
            ready,
            plan_services,
            plans,
            monitor_service,
        }))
    }

    /// Keeps the world's publishers (and so their shared memory) until the
    /// monitor has left, at most `timeout`, or a signal comes. A monitor
    /// that had not yet mapped the world's samples when a run of a few
    /// milliseconds ended could map nothing any more, and saw no tick.
    pub fn await_monitor_leaving(&self, timeout: Duration) {
        let until = Instant::now() + timeout;
        while self
            .monitor_service
            .dynamic_config()
            .number_of_subscribers()
            > 0
            && Instant::now() < until
            && runtime::signals::received().is_none()
        {
            runtime::signals::sleep(Duration::from_millis(5));
        }
    }

    /// Robot `robot`'s plan service.
    pub fn plan_service(&self, robot: usize) -> &PlanService {
        &self.plan_services[robot]
    }

    /// Whether robot `robot`'s plan service has a publisher: a planner, or
    /// a dead one whose resources are not removed yet.
    pub fn has_planner(&self, robot: usize) -> bool {
        self.plan_services[robot]
            .dynamic_config()
            .number_of_publishers()
            > 0
    }

    /// The pid of the process that publishes robot `robot`'s plans.
    pub fn planner_pid(&self, robot: usize) -> Option<i32> {
        lifecycle::publisher_pid(&self.plan_services[robot])
    }

    /// Whether robot `robot` has a planner whose process runs. A dead
    /// planner's publisher stays until the [`crate::reaper::Reaper`] has
    /// removed it, so a publisher alone does not say.
    pub fn has_live_planner(&self, robot: usize) -> bool {
        self.planner_pid(robot).is_some_and(lifecycle::pid_alive)
    }

    /// Waits until every planner has a publisher (and the monitor
    /// subscribed, when expected), at most `timeout`; after that the run
    /// starts without the missing ones. False if a signal came first.
    pub fn wait_for_fleet(
        &self,
        waitset: &WaitSet<Ipc>,
        expect_monitor: bool,
        timeout: Duration,
    ) -> anyhow::Result<bool> {
        let until = Instant::now() + timeout;
        let n = self.plan_services.len();
        loop {
            if runtime::signals::received().is_some() {
                return Ok(false);
            }
            let planners = (0..n).filter(|&i| self.has_planner(i)).count();
            let monitor = !expect_monitor
                || self
                    .monitor_service
                    .dynamic_config()
                    .number_of_subscribers()
                    > 0;
            if planners == n && monitor {
                return Ok(true);
            }
            let now = Instant::now();
            if now >= until {
                warn!(
                    planners,
                    robots = n,
                    monitor,
                    "start-up timeout: starting without the missing processes"
                );
                return Ok(true);
            }
            // Planners announce themselves on the plan listener; the short
            // timeout covers the monitor, which does not. A signal wakes it.
            waitset
                .wait_and_process_once_with_timeout(
                    |_| {
                        let _ = self.ready.try_wait(|_| {});
                        CallbackProgression::Continue
                    },
                    (until - now).min(Duration::from_millis(10)),
                )
                .context("waiting for the fleet to start failed")?;
        }
    }

    /// Publishes the state of `sim` in `phase` to the planners, then the
    /// monitor, and wakes them, laid out by `writer` (its buffers are kept
    /// from tick to tick). Both samples carry one publish stamp, taken
    /// just before the planners' is sent, so the round trip and the down
    /// hop the monitor computes start where the planners' wait ends.
    /// `realtime`: whether ticks follow the wall clock. Returns that stamp.
    pub fn publish(
        &self,
        writer: &mut WorldWriter,
        sim: &Sim,
        phase: Phase,
        realtime: bool,
    ) -> anyhow::Result<u64> {
        let mut header = WorldHeader {
            realtime: u32::from(realtime),
            ..sim.header(phase, 0)
        };
        let words = writer.write(&mut header, sim.robots(), sim.obstacles(), self.min_cell);
        let loan = |publisher: &WorldStatePublisher| {
            publisher
                .loan_slice_uninit(words.len())
                .context("cannot loan a world-state sample")
        };
        let mut planners = loan(&self.state)?.write_from_slice(words);
        let mut monitor = loan(&self.monitor)?.write_from_slice(words);
        header.publish_ns = monotonic_ns();
        *planners.user_header_mut() = header;
        *monitor.user_header_mut() = header;
        planners.send().context("cannot send the world state")?;
        monitor
            .send()
            .context("cannot send the world state to the monitor")?;
        // One datagram per planner: timed apart from the layout and the
        // sends, since the planners it wakes share the cores with it.
        let _span = debug_span!(target: "tick", "notify", tick = sim.tick).entered();
        self.tick.notify().context("cannot notify planners")?;
        Ok(header.publish_ns)
    }

    /// A lost robot whose plan service has a publisher again has a planner.
    pub fn rejoin_planners(&self, sim: &mut Sim) {
        for i in 0..sim.robot_count() {
            if sim.status(i) == RobotStatus::PlannerLost && self.has_live_planner(i) {
                info!(robot = i, tick = sim.tick, "a planner rejoined");
                sim.set_status(i, RobotStatus::Holding);
            }
        }
    }
}
