//! `fleet run`: start a fleet as separate OS processes, supervise it
//! ([`crate::fleet`]), stop it in order, and leave a whole run directory.

use crate::args::RunArgs;
use crate::fleet::{Ended, Fleet};
use crate::plan::RunPlan;
use crate::timing::GRACE;
use crate::watch::TickWatch;
use anyhow::{bail, Context};
use runtime::{lifecycle, signals};
use shared::run_dir::{Outcome, Report, RunDir};
use std::time::{Duration, Instant};

/// How a run ended.
#[derive(Debug)]
pub enum RunEnd {
    /// The world finished and the monitor wrote its report; the summary is
    /// printed. `code`: 0 when every robot arrived without collision.
    Finished { code: i32, run_dir: RunDir },
    /// A signal or a lost monitor cut the run short: the exit code.
    Stopped(i32),
}

impl RunEnd {
    /// The exit code of `fleet run`.
    pub fn code(&self) -> i32 {
        match self {
            Self::Finished { code, .. } | Self::Stopped(code) => *code,
        }
    }
}

/// Launches a fleet and waits for its end (`fleet run`).
pub fn run(args: &RunArgs) -> anyhow::Result<RunEnd> {
    let plan = RunPlan::new(args)?;
    let dir = plan.run_dir.path();
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the run directory {}", dir.display()))?;
    // A reused directory must not pass off an earlier run's files as this
    // one's (say, a report if the monitor dies before writing its first).
    plan.run_dir.clear()?;

    let scenario_path = plan.run_dir.file(shared::run_dir::SCENARIO);
    std::fs::write(&scenario_path, plan.scenario.to_toml())
        .with_context(|| format!("cannot write {}", scenario_path.display()))?;

    // After any crash of a fleet of this name, start from nothing; refuse
    // if one is running. The claim keeps the name visibly in use until the
    // children have made their own nodes.
    let claim = lifecycle::claim_fleet(&plan.fleet)?;
    let started = Instant::now();
    // Whatever happens in there, every child has been reaped when it
    // returns, so the fleet's files are ours to remove (refused,
    // harmlessly, if a process of the fleet still lived) and the report
    // can be settled, on the error path too.
    let outcome = run_fleet(&plan, args, claim);
    let _ = lifecycle::reset_stale_fleet(&plan.fleet);
    let monitor_lost = settle_report(&plan)?;
    let (ended, monitor_status) = outcome?;
    let elapsed = started.elapsed();

    let signal = match ended {
        Ended::Signal(signal) => Some(signal),
        Ended::World(_) | Ended::Link(_) => signals::received(),
    };
    if let Some(signal) = signal {
        if !args.quiet {
            eprintln!(
                "interrupted; the report holds what happened up to now: {}",
                plan.run_dir.file(shared::run_dir::REPORT).display()
            );
        }
        return Ok(RunEnd::Stopped(signals::exit_code(signal)));
    }
    match ended {
        Ended::World(s) if !s.success() => {
            bail!("the world process failed ({s}); see its messages above")
        }
        Ended::Link(s) => bail!(
            "the network endpoint for joined hosts ended ({s}) before the world; \
             the run was stopped (see its messages above)"
        ),
        _ => {}
    }
    if let Some(seen) = monitor_lost {
        eprintln!(
            "error: the monitor died ({}) before the end; {} holds what it saw up to tick {seen}, marked monitor-lost",
            monitor_status.map_or("killed after the grace period".to_string(), |s| s.to_string()),
            plan.run_dir.file(shared::run_dir::REPORT).display()
        );
        return Ok(RunEnd::Stopped(runtime::exit::FAILED));
    }
    if !args.quiet {
        crate::summary::print(&plan.run_dir, elapsed)?;
    }
    Ok(RunEnd::Finished {
        code: match monitor_status {
            Some(s) if s.success() => runtime::exit::OK,
            _ => runtime::exit::FAILED,
        },
        run_dir: plan.run_dir,
    })
}

/// Starts the fleet under the claim, supervises it to its end and reaps
/// every child: how it ended and the monitor's exit status (None if it had
/// to be killed). On an error the fleet is stopped in order on the way out
/// ([`Fleet`]'s drop).
fn run_fleet(
    plan: &RunPlan,
    args: &RunArgs,
    claim: iceoryx2::node::Node<shared::services::Ipc>,
) -> anyhow::Result<(Ended, Option<std::process::ExitStatus>)> {
    let mut procs = Fleet::start(plan, args)?;
    plan.run_dir.write_pids(&procs.pids())?;
    if !args.quiet {
        procs.announce(plan);
    }
    let mut ticks = TickWatch::new(&plan.fleet, claim);
    let ended = procs.supervise(plan, args, &mut ticks)?;
    if let Ended::World(_) = ended {
        // The monitor writes the report once it sees the last state (or
        // notices the world is gone), then exits; planners leave on the
        // last state too. A signal meanwhile cuts the wait short.
        procs
            .monitor
            .wait_unless_signalled(GRACE + Duration::from_secs(1))?;
        // The Foxglove view sends the last state and the outcome, then
        // closes its clients' connections.
        if let Some(viewer) = procs.viewer.as_mut() {
            viewer.wait_unless_signalled(GRACE)?;
        }
        procs.notice_viewer_end(false)?;
    }
    // What is still running goes now, all at once: after a signal, the
    // world publishes its last state, the monitor writes what it saw and
    // planners leave, whatever stage of start-up each was in.
    procs.stop()?;
    Ok((ended, procs.monitor.try_wait()?))
}

/// Makes sure `report.json` says how the run ended. A monitor that died
/// left its last checkpoint (outcome `running`) or nothing: the report is
/// then marked `monitor-lost`, and this returns the last tick it saw.
fn settle_report(plan: &RunPlan) -> anyhow::Result<Option<u64>> {
    let report = match plan.run_dir.report() {
        Ok(r) if r.outcome != Outcome::Running => return Ok(None),
        Ok(r) => r,
        Err(_) => Report::nothing_seen(
            &plan.scenario.name,
            plan.fleet.as_str(),
            Outcome::MonitorLost,
        ),
    };
    let seen = report.ticks;
    plan.run_dir.write_report(&Report {
        outcome: Outcome::MonitorLost,
        ..report
    })?;
    Ok(Some(seen))
}
