//! `fleet bench`: latency and scale of a whole fleet, per fleet size, with
//! the bare transport's floor measured in the same run.

pub mod floor;

use crate::launch::{spawn, TickWatch};
use anyhow::Context;
use serde_json::{json, Value};
use shared::FleetName;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};
use world::run::Mode;

/// `fleet bench`: run a synthetic fleet at each size and report latency.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Fleet sizes, comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = [1u32, 5, 10, 50, 100])]
    pub robots: Vec<u32>,
    /// Ticks per size.
    #[arg(long, default_value_t = 300)]
    pub ticks: u64,
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
    /// Tick rate for real time (implies --mode realtime; default 10 Hz there).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Write one JSON object per size here (measures the floor too).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Measure the bare transport's floor beside each size.
    #[arg(long)]
    pub floor: bool,
    /// Keep each size's run directory here (default: a temp dir, removed).
    #[arg(long)]
    pub keep: Option<PathBuf>,
    /// The floor's wake-up strategy (to compare them; the fleet uses shared).
    #[arg(long, value_enum, default_value_t = floor::Wake::Shared)]
    pub floor_wake: floor::Wake,
}

/// A grid of robots 1 m apart driving toward goals 1 km away: every
/// planner plans every tick for the whole run, with a few neighbours.
fn synthetic_scenario(robots: u32, ticks: u64) -> String {
    let side = (robots as f64).sqrt().ceil() as u32;
    let mut s = format!(
        "name = \"bench-{robots}\"\nseed = 1\n[world]\nmax_ticks = {ticks}\nkinematics = \"point\"\n[planner]\nweights = [0.4, 0.3, 0.3]\n"
    );
    for i in 0..robots {
        let (x, y) = ((i % side) as f64 * 0.5, (i / side) as f64 * 0.5);
        s += &format!(
            "[[robots]]\nstart = [{x}, {y}]\ngoal = [{}, {y}]\n",
            x + 1000.0
        );
    }
    s
}

fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn planner_pids(out: &Path) -> Vec<u32> {
    let Ok(text) = std::fs::read_to_string(out.join("pids.json")) else {
        return Vec::new();
    };
    let Ok(v) = serde_json::from_str::<Value>(&text) else {
        return Vec::new();
    };
    v["planners"]
        .as_object()
        .map(|m| {
            m.values()
                .filter_map(|p| p.as_u64())
                .map(|p| p as u32)
                .collect()
        })
        .unwrap_or_default()
}

struct FleetResult {
    report: Value,
    startup_ms: f64,
    ticks_per_s: f64,
    planner_rss_kib: u64,
}

fn run_size(args: &BenchArgs, robots: u32, dir: &Path) -> anyhow::Result<FleetResult> {
    let scenario = dir.join("scenario-in.toml");
    std::fs::write(&scenario, synthetic_scenario(robots, args.ticks))?;
    let fleet = format!("bench-{}-{robots}", std::process::id());
    let out = dir.join("run");
    let mut run_args = vec![
        scenario.display().to_string(),
        "--out".into(),
        out.display().to_string(),
        "--fleet".into(),
        fleet.clone(),
        "--quiet".into(),
    ];
    if let Some(rate) = args.rate {
        run_args.extend(["--rate".into(), rate.to_string()]);
    } else if args.mode == Mode::Realtime {
        run_args.extend(["--mode".into(), "realtime".into()]);
    }
    let launched = Instant::now();
    let mut child = spawn("run", &run_args, true)?;
    let mut watch = TickWatch::new(&FleetName::new(&fleet)?);
    let (mut first, mut last_seen, mut rss) = (None, None, 0u64);
    let mut rss_sampled = false;
    let status = loop {
        if let Some(status) = child.try_wait()? {
            break status;
        }
        if let Some(tick) = watch.latest() {
            if tick >= 1 && first.is_none() {
                first = Some((Instant::now(), tick));
            }
            if last_seen.is_none_or(|(_, t)| t < tick) {
                last_seen = Some((Instant::now(), tick));
            }
            if !rss_sampled && tick >= args.ticks / 2 {
                rss = planner_pids(&out)
                    .iter()
                    .filter_map(|p| rss_kib(*p))
                    .max()
                    .unwrap_or(0);
                rss_sampled = true;
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    drop(watch);
    let _ = status; // robots never arrive in the synthetic scenario: exit 1 is expected
    let report: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("report.json"))
            .context("the bench fleet wrote no report")?,
    )?;
    let (t1, tick1) = first.context("the bench fleet never ticked")?;
    let (tn, tickn) = last_seen.expect("set with first");
    let ticks_per_s = if tickn > tick1 {
        (tickn - tick1) as f64 / (tn - t1).as_secs_f64()
    } else {
        0.0
    };
    Ok(FleetResult {
        report,
        startup_ms: (t1 - launched).as_secs_f64() * 1e3,
        ticks_per_s,
        planner_rss_kib: rss,
    })
}

fn run_floor(robots: u32, ticks: u64, burn_ns: u64, wake: floor::Wake) -> anyhow::Result<Value> {
    let wake_arg = match wake {
        floor::Wake::Shared => "shared",
        floor::Wake::PerRobot => "per-robot",
    };
    let fleet = format!("floor-{}-{robots}", std::process::id());
    let name = FleetName::new(&fleet)?;
    let exe = std::env::current_exe()?;
    let publisher = std::process::Command::new(&exe)
        .args([
            "floor-publisher",
            "--fleet",
            &fleet,
            "--robots",
            &robots.to_string(),
            "--ticks",
            &ticks.to_string(),
            "--wake",
            wake_arg,
        ])
        .stdout(Stdio::piped())
        .stdin(Stdio::null())
        .spawn()?;
    let mut subscribers = Vec::new();
    for robot in 0..robots {
        subscribers.push(
            std::process::Command::new(&exe)
                .args([
                    "floor-subscriber",
                    "--fleet",
                    &fleet,
                    "--robot",
                    &robot.to_string(),
                    "--burn-ns",
                    &burn_ns.to_string(),
                    "--wake",
                    wake_arg,
                ])
                .stdin(Stdio::null())
                .spawn()?,
        );
    }
    let output = publisher.wait_with_output()?;
    for mut s in subscribers {
        let until = Instant::now() + Duration::from_secs(3);
        while s.try_wait()?.is_none() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = s.kill();
        let _ = s.wait();
    }
    // Publisher and subscribers are reaped: their fleet's files are ours.
    let _ = shared::services::reset_stale_fleet(&name);
    anyhow::ensure!(output.status.success(), "the floor publisher failed");
    Ok(serde_json::from_slice(&output.stdout)?)
}

pub fn run(args: BenchArgs) -> anyhow::Result<i32> {
    let temp = tempdir_under(args.keep.as_deref())?;
    let mode = if args.rate.is_some() || args.mode == Mode::Realtime {
        "realtime"
    } else {
        "lockstep"
    };
    let with_floor = args.floor || args.json.is_some();
    println!(
        "{:>6} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>6} {:>8} {:>8} {}",
        "robots",
        "ticks/s",
        "rt p50",
        "rt p99",
        "rt p999",
        "rt max",
        "cmp p50",
        "dn p50",
        "dn p99",
        "miss",
        "rss KiB",
        "start ms",
        if with_floor {
            "floor p50 / p99 (ratio)"
        } else {
            ""
        }
    );
    let mut rows = Vec::new();
    for &n in &args.robots {
        anyhow::ensure!(
            n >= 1 && n as usize <= shared::MAX_ROBOTS,
            "--robots {n}: sizes are 1..={}",
            shared::MAX_ROBOTS
        );
        let dir = temp.path.join(format!("n{n}"));
        std::fs::create_dir_all(&dir)?;
        let r = run_size(&args, n, &dir)?;
        let lat = &r.report["latency_us"];
        let f = |v: &Value| v.as_f64().unwrap_or(0.0);
        let compute_p50_ns = (f(&lat["compute"]["p50"]) * 1e3) as u64;
        let floor = if with_floor {
            Some(run_floor(n, args.ticks, compute_p50_ns, args.floor_wake)?)
        } else {
            None
        };
        let floor_text = floor.as_ref().map_or(String::new(), |fl| {
            format!(
                "{:.0} / {:.0} us ({:.2}x)",
                f(&fl["p50"]),
                f(&fl["p99"]),
                f(&lat["round_trip"]["p50"]) / f(&fl["p50"]).max(1e-9)
            )
        });
        println!(
            "{:>6} {:>9.0} {:>9.0} {:>9.0} {:>9.0} {:>9.0} {:>8.1} {:>8.0} {:>8.0} {:>6} {:>8} {:>8.0} {}",
            n, r.ticks_per_s, f(&lat["round_trip"]["p50"]), f(&lat["round_trip"]["p99"]), f(&lat["round_trip"]["p999"]), f(&lat["round_trip"]["max"]),
            f(&lat["compute"]["p50"]), f(&lat["down"]["p50"]), f(&lat["down"]["p99"]), r.report["plans_missing"], r.planner_rss_kib, r.startup_ms, floor_text
        );
        rows.push(json!({
            "robots": n,
            "mode": mode,
            "ticks": r.report["ticks"],
            "ticks_per_s": r.ticks_per_s,
            "round_trip_us": { "p50": lat["round_trip"]["p50"], "p99": lat["round_trip"]["p99"], "p999": lat["round_trip"]["p999"], "max": lat["round_trip"]["max"] },
            "compute_us": { "p50": lat["compute"]["p50"], "p99": lat["compute"]["p99"] },
            "down_us": { "p50": lat["down"]["p50"], "p99": lat["down"]["p99"] },
            "deadline_misses": r.report["plans_missing"],
            "planner_rss_kib": r.planner_rss_kib,
            "startup_ms": r.startup_ms,
            "floor_round_trip_us": floor.as_ref().map(|fl| json!({ "p50": fl["p50"], "p99": fl["p99"] })),
        }));
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&rows)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(shared::exit::OK)
}

/// A directory for the run directories, removed on drop unless the user
/// asked to keep it.
struct WorkDir {
    path: PathBuf,
    remove: bool,
}

impl Drop for WorkDir {
    fn drop(&mut self) {
        if self.remove {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

fn tempdir_under(keep: Option<&Path>) -> anyhow::Result<WorkDir> {
    match keep {
        Some(p) => {
            std::fs::create_dir_all(p)?;
            Ok(WorkDir {
                path: p.to_path_buf(),
                remove: false,
            })
        }
        None => {
            let path = std::env::temp_dir().join(format!("fleet-bench-{}", std::process::id()));
            std::fs::create_dir_all(&path)?;
            Ok(WorkDir { path, remove: true })
        }
    }
}
