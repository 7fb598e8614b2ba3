//! The processes of one running fleet, and the launcher's watch over them:
//! restarts of dead planners, the end of the world, a signal.

use crate::args::RunArgs;
use crate::children::{self, ChildGuard, Output, Program};
use crate::plan::RunPlan;
use crate::restarts::Restarts;
use crate::timing::{GRACE, LOOK};
use crate::watch::TickWatch;
use monitor::MonitorArgs;
use planner::fault::Fault;
use planner::process::PlannerArgs;
use runtime::signals;
use shared::run_dir::Pids;
use shared::Phase;
use std::process::ExitStatus;
use world::WorldArgs;

/// One world, one monitor, one planner per robot. Each child is killed
/// when its guard drops, so a failed start (say, of the monitor) takes
/// down the ones already started.
pub struct Fleet {
    pub world: ChildGuard,
    pub monitor: ChildGuard,
    /// By robot; `None` for a robot planned on a joined host.
    pub planners: Vec<Option<ChildGuard>>,
    /// The network endpoint, with `--remote`.
    pub link: Option<ChildGuard>,
    /// The Foxglove view, with `--foxglove`: a viewer, whose end ends
    /// nothing else.
    pub viewer: Option<ChildGuard>,
    /// Whether the viewer's end has been noticed.
    viewer_ended: bool,
}

/// On any path out, error paths included, the fleet stops in order, so
/// the monitor still writes what it saw.
impl Drop for Fleet {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

/// Why supervision ended.
#[derive(Debug, Clone, Copy)]
pub enum Ended {
    /// The launcher got this signal.
    Signal(i32),
    /// The world exited.
    World(ExitStatus),
    /// The network endpoint for joined hosts exited before the world.
    Link(ExitStatus),
}

fn output(args: &RunArgs) -> Output {
    if args.quiet {
        Output::Quiet
    } else {
        Output::Inherit
    }
}

/// How long each process waits for the others at start-up, by fleet size.
fn startup_ms(plan: &RunPlan) -> u64 {
    runtime::lifecycle::startup_timeout(plan.scenario.robots.len()).as_millis() as u64
}

fn start_planner(
    plan: &RunPlan,
    args: &RunArgs,
    robot: usize,
    healthy: bool,
) -> anyhow::Result<ChildGuard> {
    // A slow planner stays slow when restarted: it is its machine that is
    // slow. A restarted planner is otherwise healthy: no fault fixture.
    let slow = plan.slow[robot].map(Fault::LateMs);
    let planner = PlannerArgs {
        fault: if healthy {
            slow
        } else {
            plan.faults[robot].or(slow)
        },
        connect_timeout_ms: startup_ms(plan),
        ..PlannerArgs::new(plan.fleet.as_str(), robot as u32)
    };
    children::start(Program::Role("planner"), &planner.to_args(), output(args))
}

/// The network endpoint for robots planned on joined hosts, if any.
#[cfg(feature = "remote")]
fn start_link(plan: &RunPlan, args: &RunArgs) -> anyhow::Result<Option<ChildGuard>> {
    use remote::link::{LinkArgs, Side};
    let Some(listen) = &plan.listen else {
        return Ok(None);
    };
    let link = LinkArgs {
        fleet: plan.fleet.to_string(),
        side: Side::Fleet,
        endpoint: listen.clone(),
        robots: shared::args::RobotList(plan.remote.clone()),
        host: "local".into(),
        groups: plan.hosts.clone(),
        local_fleet: None,
        capacity: shared::services::Capacity {
            robots: plan.scenario.robots.len(),
            obstacles: plan.scenario.obstacles.len(),
        },
        startup_timeout_ms: startup_ms(plan),
        world_timeout_ms: startup_ms(plan),
    };
    Ok(Some(children::start(
        Program::Fleet("link"),
        &link.to_args(),
        output(args),
    )?))
}

/// Without the feature, [`RunPlan`] has refused `--remote` already.
#[cfg(not(feature = "remote"))]
fn start_link(_: &RunPlan, _: &RunArgs) -> anyhow::Result<Option<ChildGuard>> {
    Ok(None)
}

/// `fleet foxglove`, with `--foxglove`, given the scenario's name for
/// `/fleet/run` (tests/foxglove.rs runs this command line).
fn start_viewer(plan: &RunPlan, args: &RunArgs) -> anyhow::Result<Option<ChildGuard>> {
    let Some(listen) = args.foxglove else {
        return Ok(None);
    };
    let viewer = [
        "--fleet".into(),
        plan.fleet.to_string(),
        "--listen".into(),
        listen.to_string(),
        "--scenario-name".into(),
        plan.scenario.name.clone(),
        "--connect-timeout-ms".into(),
        startup_ms(plan).to_string(),
    ];
    Ok(Some(children::start(
        Program::Fleet("foxglove"),
        &viewer,
        output(args),
    )?))
}

impl Fleet {
    /// Starts the world, the monitor, every planner and the viewer asked for.
    pub fn start(plan: &RunPlan, args: &RunArgs) -> anyhow::Result<Self> {
        let world = WorldArgs {
            out: Some(plan.run_dir.path().to_path_buf()),
            mode: args.mode,
            rate: args.rate,
            deadline_ms: args.deadline_ms,
            expect_monitor: true,
            kills: plan.kills.clone(),
            stops: plan.stops.clone(),
            restart_after: args.restart_after,
            sample_memory_at: args.sample_memory_at,
            startup_timeout_ms: startup_ms(plan),
            // The scenario file already carries --seed and --max-ticks.
            ..WorldArgs::new(
                plan.fleet.as_str(),
                &plan
                    .run_dir
                    .file(shared::run_dir::SCENARIO)
                    .display()
                    .to_string(),
            )
        };
        let world = children::start(Program::Role("world"), &world.to_args(), output(args))?;
        let monitor = MonitorArgs {
            out: Some(plan.run_dir.path().to_path_buf()),
            scenario_name: plan.scenario.name.clone(),
            quiet: args.quiet,
            connect_timeout_ms: startup_ms(plan),
            hosts: plan.hosts.clone(),
            record: args
                .record
                .then(|| plan.run_dir.file(shared::run_dir::RECORDING)),
            ..MonitorArgs::new(plan.fleet.as_str())
        };
        let monitor = children::start(Program::Role("monitor"), &monitor.to_args(), output(args))?;
        let link = start_link(plan, args)?;
        let viewer = start_viewer(plan, args)?;
        let mut planners = Vec::with_capacity(plan.faults.len());
        for robot in 0..plan.faults.len() {
            planners.push(if plan.is_remote(robot) {
                None
            } else {
                Some(start_planner(plan, args, robot, false)?)
            });
        }
        Ok(Self {
            world,
            monitor,
            planners,
            link,
            viewer,
            viewer_ended: false,
        })
    }

    /// A viewer that ended (it could not listen, say) has said why; this
    /// says that it ended, once, and, while the run is on (`running`),
    /// that the run goes on without it.
    pub fn notice_viewer_end(&mut self, running: bool) -> anyhow::Result<()> {
        let Some(viewer) = self.viewer.as_mut() else {
            return Ok(());
        };
        if self.viewer_ended {
            return Ok(());
        }
        if let Some(status) = viewer.try_wait()? {
            self.viewer_ended = true;
            if !status.success() {
                let on = if running {
                    "; the run goes on without it"
                } else {
                    ""
                };
                eprintln!(
                    "the Foxglove view (pid {}) ended: {status}{on}",
                    viewer.id()
                );
            }
        }
        Ok(())
    }

    pub fn pids(&self) -> Pids {
        Pids {
            world: self.world.id(),
            monitor: self.monitor.id(),
            planners: self
                .planners
                .iter()
                .enumerate()
                .filter_map(|(i, c)| Some((i as u32, c.as_ref()?.id())))
                .collect(),
            link: self.link.as_ref().map(ChildGuard::id),
            foxglove: self.viewer.as_ref().map(ChildGuard::id),
        }
    }

    /// Every child: world, monitor, link, viewer, planners.
    pub fn all(&mut self) -> impl Iterator<Item = &mut ChildGuard> {
        std::iter::once(&mut self.world)
            .chain(std::iter::once(&mut self.monitor))
            .chain(self.link.iter_mut())
            .chain(self.viewer.iter_mut())
            .chain(self.planners.iter_mut().flatten())
    }

    /// Stops every child still running: SIGTERM to all at once, one grace
    /// period for them together, then SIGKILL to what is left.
    pub fn stop(&mut self) -> anyhow::Result<()> {
        for child in self.all() {
            child.signal(libc::SIGTERM)?;
            // A planner the world stopped (`--stop`) and could not continue
            // (it died) would keep its SIGTERM pending for the whole grace
            // period: wake it to take it.
            child.signal(libc::SIGCONT)?;
        }
        children::reap_together(self.all(), GRACE)?;
        Ok(())
    }

    /// Prints the fleet's pids and what is scheduled.
    pub fn announce(&self, plan: &RunPlan) {
        // A thousand pids on one line help no one: the first few, and
        // where the rest are.
        const SHOWN: usize = 16;
        let mut planners: Vec<String> = self
            .planners
            .iter()
            .take(SHOWN)
            .enumerate()
            .map(|(i, c)| match c {
                Some(c) => format!("{i}:{}", c.id()),
                None => format!("{i}:remote"),
            })
            .collect();
        if self.planners.len() > SHOWN {
            planners.push(format!(
                "... ({} more in {})",
                self.planners.len() - SHOWN,
                plan.run_dir.file(shared::run_dir::PIDS).display()
            ));
        }
        println!(
            "fleet {} ({} robots): world pid {}, monitor pid {}, planner pids {}",
            plan.fleet,
            plan.scenario.robots.len(),
            self.world.id(),
            self.monitor.id(),
            planners.join(" ")
        );
        println!("run directory: {}", plan.run_dir.path().display());
        if let (Some(listen), Some(link)) = (&plan.listen, &self.link) {
            println!(
                "link pid {} listens at {listen} for joined hosts; run there:",
                link.id()
            );
            for group in &plan.hosts {
                let host = group
                    .name
                    .as_ref()
                    .map_or(String::new(), |n| format!(" --host {n}"));
                println!(
                    "  fleet join {listen} --fleet {} --robots {}{host}",
                    plan.fleet, group.robots
                );
            }
        }
        if let Some(viewer) = &self.viewer {
            println!("Foxglove view pid {}", viewer.id());
        }
        if !plan.kills.is_empty() {
            let list: Vec<String> = plan
                .kills
                .iter()
                .take(SHOWN)
                .map(|k| k.to_string())
                .collect();
            let more = match plan.kills.len().saturating_sub(SHOWN) {
                0 => String::new(),
                more => format!(" and {more} more"),
            };
            println!(
                "fault injection: SIGKILL planners at {}{more}",
                list.join(" ")
            );
        }
        if !plan.stops.is_empty() {
            let list: Vec<String> = plan.stops.iter().map(|s| s.to_string()).collect();
            println!(
                "fault injection: SIGSTOP planners at ROBOT@TICK:TICKS {}",
                list.join(" ")
            );
        }
        for (robot, ms) in plan.slow.iter().enumerate() {
            if let Some(ms) = ms {
                println!("fault injection: planner {robot} answers {ms} ms late every tick");
            }
        }
    }

    /// Watches the fleet until the world ends or a signal arrives,
    /// restarting dead planners when `--restart-after` asks for it.
    pub fn supervise(
        &mut self,
        plan: &RunPlan,
        args: &RunArgs,
        ticks: &mut TickWatch,
    ) -> anyhow::Result<Ended> {
        let mut restarts = Restarts::new(args.restart_after, &plan.kills);
        // A robot planned elsewhere is restarted there, not here.
        let mut done: Vec<bool> = self.planners.iter().map(Option::is_none).collect();
        loop {
            if let Some(signal) = signals::received() {
                return Ok(Ended::Signal(signal));
            }
            if let Some(status) = self.world.try_wait()? {
                return Ok(Ended::World(status));
            }
            // Without its link the joined hosts' robots cannot plan, and
            // the world could not tell: the run stops here, as a failure.
            if let Some(link) = self.link.as_mut() {
                if let Some(status) = link.try_wait()? {
                    return Ok(Ended::Link(status));
                }
            }
            self.notice_viewer_end(true)?;
            let seen = ticks.look();
            let latest = seen.map(|(tick, _)| tick);
            // Once the world has said its last word, planners leave: that
            // is no death to make up for.
            let world_done = seen.is_some_and(|(_, phase)| phase != Phase::Running);
            for (robot, done) in done.iter_mut().enumerate() {
                if *done {
                    continue;
                }
                let Some(child) = self.planners[robot].as_mut() else {
                    continue;
                };
                let Some(status) = child.try_wait()? else {
                    continue;
                };
                *done = true;
                // Exit 0 is a planner that saw the world finish.
                if world_done || status.success() {
                    continue;
                }
                if !args.quiet {
                    println!("planner {robot} (pid {}) ended: {status}", child.id());
                }
                restarts.planner_died(robot, latest);
            }
            let due = restarts.take_due(latest);
            for &robot in &due {
                let child = start_planner(plan, args, robot, true)?;
                if !args.quiet {
                    println!("planner {robot} restarted (pid {})", child.id());
                }
                self.planners[robot] = Some(child);
                done[robot] = false;
            }
            if !due.is_empty() {
                plan.run_dir.write_pids(&self.pids())?;
            }
            std::thread::sleep(LOOK);
        }
    }
}
