//! The processes of one running fleet, and the launcher's watch over them:
//! restarts of dead planners, the end of the world, a signal.

use super::restarts::Restarts;
use super::{Plan, RunArgs, GRACE};
use crate::children::{self, ChildGuard, Output, Program};
use crate::watch::TickWatch;
use monitor::MonitorArgs;
use planner::process::PlannerArgs;
use shared::run_dir::Pids;
use shared::{signals, Phase};
use std::process::ExitStatus;
use std::time::Duration;
use world::WorldArgs;

/// How often the launcher looks at its fleet.
const POLL: Duration = Duration::from_millis(20);

/// One world, one monitor, one planner per robot. Each child is killed
/// when its guard drops, so a failed start (say, of the monitor) takes
/// down the ones already started.
pub struct Fleet {
    pub world: ChildGuard,
    pub monitor: ChildGuard,
    pub planners: Vec<ChildGuard>,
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
}

fn output(args: &RunArgs) -> Output {
    if args.quiet {
        Output::Quiet
    } else {
        Output::Inherit
    }
}

/// How long each process waits for the others at start-up, by fleet size.
fn startup_ms(plan: &Plan) -> u64 {
    shared::lifecycle::startup_timeout(plan.scenario.robots.len()).as_millis() as u64
}

fn start_planner(
    plan: &Plan,
    args: &RunArgs,
    robot: usize,
    healthy: bool,
) -> anyhow::Result<ChildGuard> {
    let planner = PlannerArgs {
        // A restarted planner is a healthy one: no fault fixture.
        fault: if healthy { None } else { plan.faults[robot] },
        connect_timeout_ms: startup_ms(plan),
        ..PlannerArgs::new(plan.fleet.as_str(), robot as u32)
    };
    children::start(Program::Role("planner"), &planner.to_args(), output(args))
}

impl Fleet {
    /// Starts the world, the monitor and every planner.
    pub fn start(plan: &Plan, args: &RunArgs) -> anyhow::Result<Self> {
        let world = WorldArgs {
            out: Some(plan.run_dir.path().to_path_buf()),
            mode: args.mode,
            rate: args.rate,
            deadline_ms: args.deadline_ms,
            expect_monitor: true,
            kills: plan.kills.clone(),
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
            ..MonitorArgs::new(plan.fleet.as_str())
        };
        let monitor = children::start(Program::Role("monitor"), &monitor.to_args(), output(args))?;
        let mut planners = Vec::with_capacity(plan.faults.len());
        for robot in 0..plan.faults.len() {
            planners.push(start_planner(plan, args, robot, false)?);
        }
        Ok(Self {
            world,
            monitor,
            planners,
        })
    }

    pub fn pids(&self) -> Pids {
        Pids {
            world: self.world.id(),
            monitor: self.monitor.id(),
            planners: self
                .planners
                .iter()
                .enumerate()
                .map(|(i, c)| (i as u32, c.id()))
                .collect(),
        }
    }

    /// Every child: world, monitor, planners.
    pub fn all(&mut self) -> impl Iterator<Item = &mut ChildGuard> {
        std::iter::once(&mut self.world)
            .chain(std::iter::once(&mut self.monitor))
            .chain(self.planners.iter_mut())
    }

    /// Stops every child still running: SIGTERM to all at once, one grace
    /// period for them together, then SIGKILL to what is left.
    pub fn stop(&mut self) -> anyhow::Result<()> {
        for child in self.all() {
            child.signal(libc::SIGTERM)?;
        }
        children::reap_together(self.all(), GRACE)?;
        Ok(())
    }

    /// Prints the fleet's pids and what is scheduled.
    pub fn announce(&self, plan: &Plan) {
        // A thousand pids on one line help no one: the first few, and
        // where the rest are.
        const SHOWN: usize = 16;
        let mut planners: Vec<String> = self
            .planners
            .iter()
            .take(SHOWN)
            .enumerate()
            .map(|(i, c)| format!("{i}:{}", c.id()))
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
        if !plan.kills.is_empty() {
            let list: Vec<String> = plan.kills.iter().map(|k| k.to_string()).collect();
            println!("fault injection: SIGKILL planners at {}", list.join(" "));
        }
    }

    /// Watches the fleet until the world ends or a signal arrives,
    /// restarting dead planners when `--restart-after` asks for it.
    pub fn supervise(
        &mut self,
        plan: &Plan,
        args: &RunArgs,
        ticks: &mut TickWatch,
    ) -> anyhow::Result<Ended> {
        let mut restarts = Restarts::new(args.restart_after, &plan.kills);
        let mut done = vec![false; self.planners.len()];
        loop {
            if let Some(signal) = signals::received() {
                return Ok(Ended::Signal(signal));
            }
            if let Some(status) = self.world.try_wait()? {
                return Ok(Ended::World(status));
            }
            let seen = ticks.look();
            let latest = seen.map(|(tick, _)| tick);
            // Once the world has said its last word, planners leave: that
            // is no death to make up for.
            let world_done = seen.is_some_and(|(_, phase)| phase != Phase::Running);
            for (robot, done) in done.iter_mut().enumerate() {
                if *done {
                    continue;
                }
                let Some(status) = self.planners[robot].try_wait()? else {
                    continue;
                };
                *done = true;
                // Exit 0 is a planner that saw the world finish.
                if world_done || status.success() {
                    continue;
                }
                if !args.quiet {
                    println!(
                        "planner {robot} (pid {}) ended: {status}",
                        self.planners[robot].id()
                    );
                }
                restarts.planner_died(robot, latest);
            }
            let due = restarts.take_due(latest);
            for &robot in &due {
                self.planners[robot] = start_planner(plan, args, robot, true)?;
                done[robot] = false;
                if !args.quiet {
                    println!(
                        "planner {robot} restarted (pid {})",
                        self.planners[robot].id()
                    );
                }
            }
            if !due.is_empty() {
                plan.run_dir.write_pids(&self.pids())?;
            }
            std::thread::sleep(POLL);
        }
    }
}
