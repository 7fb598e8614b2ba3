//! Everything a run needs, checked before any process starts: bad input
//! is refused (exit 2) with nothing started.

use crate::args::RunArgs;
use planner::fault::Fault;
use runtime::exit::BadInput;
use shared::faults::Kill;
use shared::run_dir::RunDir;
use shared::scenario::Scenario;
use shared::FleetName;
use std::path::PathBuf;
use std::time::SystemTime;

/// Everything a run needs, checked before anything starts: bad input is
/// refused (exit 2) with no process started.
pub struct RunPlan {
    pub scenario: Scenario,
    pub fleet: FleetName,
    pub run_dir: RunDir,
    pub kills: Vec<Kill>,
    pub stops: Vec<shared::faults::Stop>,
    /// Per robot, the fault its first planner is started with.
    pub faults: Vec<Option<Fault>>,
    /// Per robot, how many milliseconds late each of its planners answers.
    pub slow: Vec<Option<u64>>,
    /// Robots planned on joined hosts (all of them, and by host), and
    /// where those hosts reach us.
    pub remote: Vec<u32>,
    pub hosts: Vec<shared::args::HostGroup>,
    pub listen: Option<String>,
}

impl RunPlan {
    pub fn is_remote(&self, robot: usize) -> bool {
        self.remote.contains(&(robot as u32))
    }

    pub fn new(args: &RunArgs) -> anyhow::Result<Self> {
        let mut scenario = Scenario::load(&args.scenario)?;
        if let Some(seed) = args.seed {
            scenario.seed = seed;
        }
        if let Some(max_ticks) = args.max_ticks {
            scenario.world.max_ticks = max_ticks;
        }
        scenario.world.shuttle |= args.shuttle;
        let robots = scenario.robots.len();
        // Before any child starts: a world that runs out of descriptors
        // half-way through its services would leave planners waiting.
        runtime::open_files::ensure_for(robots)?;
        in_fleet("--kill", &args.kills, |k| k.robot, robots)?;
        in_fleet("--planner-fault", &args.planner_fault, |f| f.robot, robots)?;
        in_fleet("--stop", &args.stops, |s| s.robot, robots)?;
        in_fleet("--slow", &args.slow, |s| s.robot, robots)?;
        let mut kills = args.kills.clone();
        if let Some(k) = args.kill_random {
            kills.extend(shared::faults::random_kills(
                scenario.seed,
                robots as u32,
                k,
                longest_straight_run(&scenario),
            ));
        }
        if let (Some(rate), Some(after)) = (args.chaos, args.restart_after) {
            kills.extend(shared::faults::chaos_kills(
                scenario.seed,
                robots as u32,
                rate,
                scenario.world.max_ticks,
                after + 1,
            ));
            kills.sort_by_key(|k| (k.tick, k.robot));
        }
        let mut faults = vec![None; robots];
        for f in &args.planner_fault {
            faults[f.robot as usize] = Some(f.fault);
        }
        let mut slow = vec![None; robots];
        for s in &args.slow {
            let slot = &mut slow[s.robot as usize];
            if slot.is_some() || faults[s.robot as usize].is_some() {
                return Err(BadInput(format!(
                    "--slow {s}: robot {} has another --slow or fault already",
                    s.robot
                ))
                .into());
            }
            *slot = Some(s.ms);
        }
        let mut remote: Vec<u32> = Vec::new();
        for group in &args.remote {
            if let Some(r) = group.robots.0.iter().find(|r| remote.contains(r)) {
                return Err(BadInput(format!(
                    "--remote {group}: robot {r} is in another --remote group already"
                ))
                .into());
            }
            remote.extend(&group.robots.0);
        }
        if !remote.is_empty() && !cfg!(feature = "remote") {
            return Err(crate::features::no_remote().into());
        }
        if args.foxglove.is_some() && !cfg!(feature = "foxglove") {
            return Err(crate::features::no_foxglove().into());
        }
        in_fleet("--remote", &remote, |&r| r, robots)?;
        if (args.kill_random.is_some() || args.chaos.is_some()) && !remote.is_empty() {
            return Err(BadInput(
                "--kill-random and --chaos draw from every robot, some of which plan on \
                 joined hosts; with --remote, give --kill ROBOT@TICK for local robots"
                    .into(),
            )
            .into());
        }
        planned_here(
            "--kill",
            &kills,
            |k| k.robot,
            &remote,
            "; kill its planner there",
        )?;
        planned_here(
            "--stop",
            &args.stops,
            |s| s.robot,
            &remote,
            "; stop its planner there",
        )?;
        planned_here("--slow", &args.slow, |s| s.robot, &remote, "")?;
        let fleet = FleetName::new(
            &args
                .fleet
                .clone()
                .unwrap_or_else(|| fleet_name_for(&scenario.name)),
        )?;
        let run_dir = RunDir::new(
            args.out
                .clone()
                .unwrap_or_else(|| default_out_dir(&scenario.name)),
        );
        Ok(Self {
            scenario,
            fleet,
            run_dir,
            kills,
            stops: args.stops.clone(),
            faults,
            slow,
            remote,
            hosts: args.remote.clone(),
            listen: args.listen.clone(),
        })
    }
}

/// Refuses the first of `items` (given with `flag`) aimed at a robot a
/// fleet of `robots` does not have.
fn in_fleet<T: std::fmt::Display>(
    flag: &str,
    items: &[T],
    robot: impl Fn(&T) -> u32,
    robots: usize,
) -> Result<(), BadInput> {
    match items.iter().find(|item| robot(item) as usize >= robots) {
        Some(bad) => Err(BadInput(format!(
            "{flag} {bad}: the scenario has {robots} robots (ids 0..{})",
            robots - 1
        ))),
        None => Ok(()),
    }
}

/// Refuses the first of `items` aimed at a robot planned on a joined host
/// (`remote`), where this launcher has no planner to act on.
fn planned_here<T: std::fmt::Display>(
    flag: &str,
    items: &[T],
    robot: impl Fn(&T) -> u32,
    remote: &[u32],
    hint: &str,
) -> Result<(), BadInput> {
    match items.iter().find(|item| remote.contains(&robot(item))) {
        Some(bad) => Err(BadInput(format!(
            "{flag} {bad}: robot {} is planned on a joined host{hint}",
            robot(bad)
        ))),
        None => Ok(()),
    }
}

/// Ticks the longest straight path of the scenario takes (at most
/// `max_ticks`): random kills fall inside the run.
fn longest_straight_run(scenario: &Scenario) -> u64 {
    scenario
        .robots
        .iter()
        .map(|r| {
            ((r.goal[0] - r.start[0]).hypot(r.goal[1] - r.start[1]) / scenario.planner.step_radius)
                .ceil() as u64
        })
        .max()
        .unwrap_or(1)
        .min(scenario.world.max_ticks)
        .max(1)
}

/// `runs/<name>-<UTC date>-<time>`: where a run goes without `--out`.
pub fn default_out_dir(name: &str) -> PathBuf {
    let secs = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    PathBuf::from("runs").join(format!(
        "{name}-{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    ))
}

fn fleet_name_for(scenario: &str) -> String {
    let clean: String = scenario
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '-'
            }
        })
        .take(32)
        .collect();
    format!("{clean}-{}", std::process::id())
}
