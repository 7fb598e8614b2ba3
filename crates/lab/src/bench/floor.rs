//! The transport floor: the same iceoryx2 services, sizes and wake-ups as a
//! fleet, with none of the fleet's work. One publisher sends the same
//! world-state payload each tick; each of N subscriber processes burns the
//! CPU our planners needed (their compute p50), then replies with a plan.
//! The ratio of our round trip to this one is our protocol's overhead,
//! measured on the same machine at the same moment.

use anyhow::Context;
use iceoryx2::prelude::*;
use launch::children::{self, ChildGuard, Output, Program};
use runtime::signals;
use serde::{Deserialize, Serialize};
use shared::clock::monotonic_ns;
use shared::services::{self, Access, Capacity};
use shared::world_state::WorldWriter;
use shared::{FleetName, Phase, Plan, PlannerSettings, RobotState, WorldHeader};
use std::time::{Duration, Instant};

/// What the floor publisher prints: the round trip of the bare transport,
/// microseconds, over the ticks every subscriber answered.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FloorResult {
    pub p50: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
    /// Replies not in by a tick's deadline.
    pub misses: u64,
    /// Ticks measured.
    pub ticks: u64,
}

impl FloorResult {
    /// A histogram for round trips in ns, from 1 ns to 100 s.
    pub(crate) fn histogram() -> anyhow::Result<hdrhistogram::Histogram<u64>> {
        Ok(hdrhistogram::Histogram::new_with_bounds(
            1,
            100_000_000_000,
            3,
        )?)
    }

    /// The distribution of the round trips in `histogram` (ns), in µs.
    pub(crate) fn of(histogram: &hdrhistogram::Histogram<u64>, misses: u64) -> Self {
        let us = |q: f64| histogram.value_at_quantile(q) as f64 / 1e3;
        Self {
            p50: us(0.5),
            p99: us(0.99),
            p999: us(0.999),
            max: histogram.max() as f64 / 1e3,
            misses,
            ticks: histogram.len(),
        }
    }
}

impl Wake {
    fn name(self) -> &'static str {
        match self {
            Self::Shared => "shared",
            Self::PerRobot => "per-robot",
        }
    }
}

/// Measures the floor for `robots` subscribers over `ticks` ticks, each
/// subscriber burning `burn_ns` of CPU per reply: one publisher and
/// `robots` subscriber processes, started and reaped here. `Err(signal)`
/// when a signal to this process stopped it.
pub fn measure(
    robots: u32,
    ticks: u64,
    burn_ns: u64,
    wake: Wake,
) -> anyhow::Result<Result<FloorResult, i32>> {
    let fleet = FleetName::new(&format!("floor-{}-{robots}", std::process::id()))?;
    let wake_arg = wake.name().to_string();
    let publisher_args = [
        "--fleet".to_string(),
        fleet.to_string(),
        "--robots".into(),
        robots.to_string(),
        "--ticks".into(),
        ticks.to_string(),
        "--wake".into(),
        wake_arg.clone(),
    ];
    let mut publisher = children::start(
        Program::Fleet("floor-publisher"),
        &publisher_args,
        Output::Capture,
    )?;
    let mut stdout = publisher.stdout().context("the floor publisher's stdout")?;
    let mut subscribers: Vec<ChildGuard> = Vec::with_capacity(robots as usize);
    for robot in 0..robots {
        let args = [
            "--fleet".to_string(),
            fleet.to_string(),
            "--robot".into(),
            robot.to_string(),
            "--burn-ns".into(),
            burn_ns.to_string(),
            "--wake".into(),
            wake_arg.clone(),
        ];
        subscribers.push(children::start(
            Program::Fleet("floor-subscriber"),
            &args,
            Output::Inherit,
        )?);
    }
    // The result is one short line, printed at the end: it fits in the
    // pipe, so the publisher never blocks on it and is read once it ended.
    let (status, signal) = publisher.wait_passing_signals(Duration::from_secs(3))?;
    if signal.is_some() {
        for s in &mut subscribers {
            s.signal(libc::SIGTERM)?;
        }
    }
    children::reap_together(subscribers.iter_mut(), Duration::from_secs(3))?;
    let mut printed = String::new();
    std::io::Read::read_to_string(&mut stdout, &mut printed)
        .context("reading the floor publisher")?;
    drop(publisher);
    drop(subscribers);
    // Publisher and subscribers are reaped: their fleet's files are ours.
    let _ = runtime::lifecycle::reset_stale_fleet(&fleet);
    if let Some(signal) = signal {
        return Ok(Err(signal));
    }
    anyhow::ensure!(status.success(), "the floor publisher failed ({status})");
    let result = serde_json::from_str(&printed).context("the floor publisher printed no result")?;
    Ok(Ok(result))
}

/// `fleet floor-publisher`: the world's stand-in.
#[derive(Debug, Clone, clap::Args)]
pub struct FloorPublisherArgs {
    #[arg(long)]
    pub fleet: String,
    #[arg(long)]
    pub robots: u32,
    #[arg(long)]
    pub ticks: u64,
    /// Give up on a tick after this long.
    #[arg(long, default_value_t = 1000)]
    pub deadline_ms: u64,
    #[arg(long, value_enum, default_value_t = Wake::Shared)]
    pub wake: Wake,
}

/// How the publisher wakes its subscribers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Wake {
    /// One event all subscribers listen to (what the fleet uses).
    Shared,
    /// One event per subscriber, notified one after another.
    PerRobot,
}

/// `fleet floor-subscriber`: a planner's stand-in.
#[derive(Debug, Clone, clap::Args)]
pub struct FloorSubscriberArgs {
    #[arg(long)]
    pub fleet: String,
    #[arg(long)]
    pub robot: u32,
    /// Busy CPU time per reply, in nanoseconds.
    #[arg(long, default_value_t = 0)]
    pub burn_ns: u64,
    #[arg(long, value_enum, default_value_t = Wake::Shared)]
    pub wake: Wake,
}

/// Busy CPU for `ns` nanoseconds: the planners' compute, without its
/// work.
pub(crate) fn burn(ns: u64) {
    let until = monotonic_ns() + ns;
    while monotonic_ns() < until {
        std::hint::spin_loop();
    }
}

fn header(tick: u64, robots: u32, phase: Phase) -> WorldHeader {
    WorldHeader {
        tick,
        robot_count: robots,
        phase: phase as u32,
        planner: PlannerSettings::default(),
        publish_ns: monotonic_ns(),
        ..WorldHeader::default()
    }
}

/// Runs the floor publisher; prints one JSON object with the round-trip
/// distribution (µs) on stdout.
pub fn publisher(args: FloorPublisherArgs) -> anyhow::Result<i32> {
    let fleet = FleetName::new(&args.fleet)?;
    let node = services::node_with(
        &fleet,
        shared::services::node_names::WORLD,
        services::DeadNodeCleanup::Explicit,
    )?;
    let n = args.robots as usize;
    // The fleet's sizes and payload, with none of its content: the same
    // bytes cross the same services.
    let capacity = Capacity {
        robots: n,
        obstacles: 0,
    };
    let create = Access::Create(capacity);
    let robots: Vec<RobotState> = (0..args.robots)
        .map(|id| RobotState {
            id,
            ..RobotState::EMPTY
        })
        .collect();
    let mut writer = WorldWriter::default();
    let mut plans = Vec::with_capacity(n);
    let mut plan_services = Vec::with_capacity(n);
    for robot in 0..args.robots {
        let s = services::plan(&node, &fleet, robot, create)?;
        plans.push(
            s.subscriber_builder()
                .create()
                .context("floor: a plan subscriber")?,
        );
        plan_services.push(s);
    }
    let ready = services::plans_ready(&node, &fleet, create)?
        .listener_builder()
        .create()
        .context("floor: the listener")?;
    let tick = services::world_tick(&node, &fleet, create)?
        .notifier_builder()
        .create()
        .context("floor: the notifier")?;
    let mut per_robot = Vec::new();
    if args.wake == Wake::PerRobot {
        for robot in 0..args.robots {
            per_robot.push(
                services::robot_tick(&node, &fleet, robot, create)?
                    .notifier_builder()
                    .create()
                    .context("floor: a robot notifier")?,
            );
        }
    }
    let state_service = services::world_state(&node, &fleet, create)?;
    let state = services::state_publisher(&state_service, capacity, true)
        .context("floor: the publisher")?;
    let waitset = services::waitset().context("floor: a WaitSet")?;
    let _signal_guard = signals::attach(&waitset).context("floor: the signal wake-up")?;
    let guard = waitset
        .attach_notification(&ready)
        .context("floor: the attachment")?;

    let until = Instant::now() + Duration::from_secs(20);
    while plan_services
        .iter()
        .any(|s| s.dynamic_config().number_of_publishers() == 0)
    {
        anyhow::ensure!(Instant::now() < until, "floor: subscribers did not start");
        if let Some(signal) = signals::received() {
            return Ok(signals::exit_code(signal));
        }
        let _ = waitset.wait_and_process_once_with_timeout(
            |_| {
                let _ = ready.try_wait(|_| {});
                CallbackProgression::Continue
            },
            Duration::from_millis(10),
        );
    }
    let mut histogram = FloorResult::histogram()?;
    let mut answered = vec![false; n];
    let mut woken = Vec::with_capacity(n);
    let deadline = Duration::from_millis(args.deadline_ms);
    let mut misses = 0u64;
    for t in 0..=args.ticks {
        let phase = if t == args.ticks {
            Phase::Finished
        } else {
            Phase::Running
        };
        let mut publish = header(t, args.robots, phase);
        let words = writer.write(&mut publish, &robots, &[], 1.0);
        let mut sample = state
            .loan_slice_uninit(words.len())
            .context("floor: a sample")?
            .write_from_slice(words);
        publish.publish_ns = monotonic_ns();
        *sample.user_header_mut() = publish;
        sample.send().context("floor: a send")?;
        if per_robot.is_empty() || phase == Phase::Finished {
            tick.notify().context("floor: a notify")?;
        }
        for notifier in &per_robot {
            notifier.notify().context("floor: a notify")?;
        }
        if phase == Phase::Finished {
            break;
        }
        answered.iter_mut().for_each(|a| *a = false);
        let mut pending = n;
        let close = Instant::now() + deadline;
        let mut last_ns = 0;
        while pending > 0 {
            let now = Instant::now();
            if now >= close {
                misses += pending as u64;
                break;
            }
            woken.clear();
            waitset
                .wait_and_process_once_with_timeout(
                    |id| {
                        if id.has_event_from(&guard) {
                            let _ = ready.try_wait(|a| woken.push(a.id.as_value()));
                        }
                        CallbackProgression::Continue
                    },
                    close - now,
                )
                .context("floor: a wait")?;
            if let Some(signal) = signals::received() {
                return Ok(signals::exit_code(signal));
            }
            for &i in woken.iter().filter(|i| **i < n) {
                while let Some(p) = plans[i].receive().context("floor: a receive")? {
                    if p.payload().tick == t && !answered[i] {
                        answered[i] = true;
                        pending -= 1;
                        last_ns = monotonic_ns();
                    }
                }
            }
        }
        if pending == 0 {
            histogram.record(last_ns.saturating_sub(publish.publish_ns).max(1))?;
        }
    }
    let result = FloorResult::of(&histogram, misses);
    println!("{}", serde_json::to_string(&result)?);
    Ok(runtime::exit::OK)
}

/// Runs one floor subscriber until the publisher says it is finished.
pub fn subscriber(args: FloorSubscriberArgs) -> anyhow::Result<i32> {
    let fleet = FleetName::new(&args.fleet)?;
    let node = services::node_with(
        &fleet,
        &services::node_names::planner(args.robot),
        services::DeadNodeCleanup::Explicit,
    )?;
    let Some(state) =
        runtime::lifecycle::await_world_service(&fleet, Duration::from_secs(20), || {
            services::world_state(&node, &fleet, Access::Open)
        })?
    else {
        return Ok(signals::stop_code());
    };
    let subscriber = state
        .subscriber_builder()
        .create()
        .context("floor: the subscriber")?;
    let listener = services::world_tick(&node, &fleet, Access::Open)?
        .listener_builder()
        .create()
        .context("floor: the listener")?;
    let robot_listener = match args.wake {
        Wake::PerRobot => {
            // The publisher creates these before the world-state service.
            let service = services::robot_tick(&node, &fleet, args.robot, Access::Open)?;
            Some(
                service
                    .listener_builder()
                    .create()
                    .context("floor: the robot listener")?,
            )
        }
        Wake::Shared => None,
    };
    let ready = services::plans_ready(&node, &fleet, Access::Open)?
        .notifier_builder()
        .create()
        .context("floor: the notifier")?;
    let publisher = services::plan(&node, &fleet, args.robot, Access::Open)?
        .publisher_builder()
        .create()
        .context("floor: the publisher")?;
    let id = EventId::new(args.robot as usize);
    let _ = ready.notify_with_custom_event_id(id);
    let waitset = services::waitset().context("floor: a WaitSet")?;
    let _signal_guard = signals::attach(&waitset).context("floor: the signal wake-up")?;
    let _guard = waitset
        .attach_notification(&listener)
        .context("floor: the attachment")?;
    let _robot_guard = match &robot_listener {
        Some(l) => Some(
            waitset
                .attach_notification(l)
                .context("floor: the attachment")?,
        ),
        None => None,
    };
    let mut last = None;
    loop {
        let mut newest = None;
        while let Some(s) = subscriber.receive().context("floor: a receive")? {
            newest = Some(s);
        }
        if let Some(sample) = newest {
            let h = *sample.user_header();
            drop(sample);
            if h.phase != Phase::Running as u32 {
                return Ok(runtime::exit::OK);
            }
            if last != Some(h.tick) {
                last = Some(h.tick);
                burn(args.burn_ns);
                let plan = Plan {
                    send_ns: monotonic_ns(),
                    compute_ns: args.burn_ns,
                    ..Plan::to(args.robot, h.tick, [0.0; 2])
                };
                publisher
                    .loan_uninit()
                    .context("floor: a loan")?
                    .write_payload(plan)
                    .send()
                    .context("floor: a send")?;
                let _ = ready.notify_with_custom_event_id(id);
            }
        }
        waitset
            .wait_and_process_once(|_| {
                let _ = listener.try_wait(|_| {});
                if let Some(l) = &robot_listener {
                    let _ = l.try_wait(|_| {});
                }
                CallbackProgression::Continue
            })
            .context("floor: a wait")?;
        if let Some(signal) = signals::received() {
            return Ok(signals::exit_code(signal));
        }
    }
}
