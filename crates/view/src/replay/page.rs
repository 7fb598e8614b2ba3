//! `replay.html`: a run directory as one self-contained page. The data is
//! laid out here, once, as the page reads it (the contract is the
//! `{{REPLAY_*}}` placeholders of page.html): a JSON header and two
//! base64 blocks of little-endian `f32`, so that a 1000-tick run of 128
//! robots stays a few megabytes and the page decodes it without parsing
//! millions of numbers.

use anyhow::{Context, Result};
use monitor::check::{Observer, Pair};
use serde::Serialize;
use shared::run_dir::{self, Report, RobotLatencyRow, RunDir, TrajectoryRow};
use shared::scenario::Scenario;
use shared::world_state::WorldWriter;
use shared::{PlannerSettings, WorldHeader, WorldView};
use std::path::{Path, PathBuf};

const TEMPLATE: &str = include_str!("page.html");

/// Values per robot per frame in the robots block: x, y, theta, status,
/// g, g1, g2, g3, round trip (µs). NaN where there is none.
const ROBOT_VALUES: usize = 9;
/// Events the page marks, at most: a run with more (a collision-prone
/// planner over thousands of ticks) keeps the first.
const EVENTS_KEPT: usize = 20_000;

#[derive(Serialize)]
struct Meta<'a> {
    format: u32,
    scenario: &'a str,
    fleet: &'a str,
    outcome: String,
    passed: bool,
    dt: f64,
    first_tick: u64,
    frames: usize,
    robots: Vec<RobotMeta>,
    robot_safety: f64,
    obstacles: Vec<ObstacleMeta>,
    obstacles_move: bool,
    bounds: [f64; 4],
    summary: Summary,
    events: Vec<Event>,
}

#[derive(Serialize)]
struct RobotMeta {
    id: u32,
    radius: f64,
    start: [f64; 2],
    goal: [f64; 2],
    arrived_tick: Option<u64>,
}

#[derive(Serialize)]
struct ObstacleMeta {
    radius: f64,
    safety: f64,
    moves: bool,
}

#[derive(Serialize, Default)]
struct Summary {
    robots: usize,
    arrived: usize,
    makespan_ticks: Option<u64>,
    collisions: u64,
    safety_intrusions: u64,
    planner_outages: usize,
}

#[derive(Serialize, Debug, Clone, PartialEq)]
struct Event {
    tick: u64,
    kind: &'static str,
    robots: Vec<u32>,
    obstacle: Option<u32>,
    at: [f64; 2],
}

/// The run's frames: robot values and obstacle centres per tick.
struct Frames {
    first_tick: u64,
    count: usize,
    robots: usize,
    /// `count * robots * ROBOT_VALUES`.
    values: Vec<f32>,
    /// Robot centres as the run had them (`count * robots`): contacts are
    /// judged on these, not on the page's `f32`.
    positions: Vec<[f64; 2]>,
    /// Obstacle centres per frame (`count * obstacles * 2`), or once if
    /// none moves.
    obstacles: Vec<[f64; 2]>,
}

impl Frames {
    fn position(&self, frame: usize, robot: usize) -> [f64; 2] {
        self.positions[frame * self.robots + robot]
    }
}

/// Writes `replay.html` for the run in `dir` (to `out`, a file or a
/// directory, by default into the run directory) and returns its path.
pub fn write(dir: &Path, out: Option<&Path>) -> Result<PathBuf> {
    let run = RunDir::new(dir);
    let scenario = run.scenario()?;
    let (rows, torn) = run.whole_trajectory(scenario.robots.len())?;
    run_dir::warn_torn(&run.file(run_dir::TRAJECTORY), torn);
    // Timings live apart from the trajectory (which a seeded run repeats
    // byte for byte); a run without them still gets its page.
    let latency =
        match run_dir::read_whole_rows::<RobotLatencyRow>(&run.file(run_dir::LATENCY_BY_ROBOT)) {
            Ok((rows, torn)) => {
                run_dir::warn_torn(&run.file(run_dir::LATENCY_BY_ROBOT), torn);
                rows
            }
            Err(_) => Vec::new(),
        };
    // A crashed run has no report: the page still shows what moved.
    let report = run.report().ok();
    let html = render(&scenario, &rows, &latency, report.as_ref());
    let path = match out {
        Some(dir) if dir.is_dir() => dir.join(run_dir::REPLAY_PAGE),
        Some(file) => file.to_path_buf(),
        None => run.file(run_dir::REPLAY_PAGE),
    };
    run_dir::write_atomically(&path, html.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}

/// The page of a run.
fn render(
    scenario: &Scenario,
    rows: &[TrajectoryRow],
    latency: &[RobotLatencyRow],
    report: Option<&Report>,
) -> String {
    let frames = frames(scenario, rows, latency);
    let mut events = contacts(scenario, &frames);
    if let Some(report) = report {
        events.extend(planner_events(report, &frames));
    }
    events.sort_by_key(|e| e.tick);
    events.truncate(EVENTS_KEPT);
    let meta = Meta {
        format: 1,
        scenario: &scenario.name,
        fleet: report.map_or("", |r| r.fleet.as_str()),
        outcome: report.map_or("unknown".into(), |r| r.outcome.to_string()),
        passed: report.is_some_and(|r| r.all_arrived && r.collisions == 0),
        dt: scenario.world.dt,
        first_tick: frames.first_tick,
        frames: frames.count,
        robots: scenario
            .robots
            .iter()
            .enumerate()
            .map(|(i, r)| RobotMeta {
                id: i as u32,
                radius: r.radius,
                start: r.start,
                goal: r.goal,
                arrived_tick: report
                    .and_then(|rep| rep.per_robot.get(i))
                    .and_then(|p| p.arrived_tick),
            })
            .collect(),
        robot_safety: scenario.planner.robot_safety,
        obstacles: scenario
            .obstacles
            .iter()
            .map(|o| ObstacleMeta {
                radius: o.radius,
                safety: o.safety,
                moves: moves(o),
            })
            .collect(),
        obstacles_move: scenario.obstacles.iter().any(moves),
        bounds: bounds(scenario, &frames),
        summary: report.map_or_else(Summary::default, |r| Summary {
            robots: r.robots,
            arrived: r.arrived,
            makespan_ticks: r.makespan_ticks,
            collisions: r.collisions,
            safety_intrusions: r.safety_intrusions,
            planner_outages: r.planner_outages.len(),
        }),
        events,
    };
    // `<` only ever appears inside JSON strings, where its escape means the
    // same: no name in the data can close the script element.
    let meta = serde_json::to_string(&meta)
        .expect("the page's data serialises")
        .replace('<', "\\u003c");
    let obstacles: Vec<f32> = frames
        .obstacles
        .iter()
        .flat_map(|c| [c[0] as f32, c[1] as f32])
        .collect();
    TEMPLATE
        .replacen("{{REPLAY_META}}", &meta, 1)
        .replacen("{{REPLAY_ROBOTS}}", &base64_f32(&frames.values), 1)
        .replacen("{{REPLAY_OBSTACLES}}", &base64_f32(&obstacles), 1)
}

fn moves(o: &shared::scenario::ObstacleSpec) -> bool {
    !o.waypoints.is_empty() || o.velocity != [0.0, 0.0]
}

/// Lays trajectory.csv out by frame, with each plan's round trip from
/// latency-by-robot.csv. A tick missing from the file (none in a whole
/// run) keeps the robot where it was, status unknown.
fn frames(scenario: &Scenario, rows: &[TrajectoryRow], latency: &[RobotLatencyRow]) -> Frames {
    let robots = scenario.robots.len();
    let first_tick = rows.iter().map(|r| r.tick).min().unwrap_or(0);
    let last_tick = rows.iter().map(|r| r.tick).max().unwrap_or(0);
    let count = if rows.is_empty() {
        1
    } else {
        (last_tick - first_tick + 1) as usize
    };
    let mut values = vec![f32::NAN; count * robots * ROBOT_VALUES];
    let mut positions = vec![[f64::NAN; 2]; count * robots];
    let mut seen = vec![false; count * robots];
    for r in rows {
        let slot = (r.tick - first_tick) as usize * robots + r.robot as usize;
        positions[slot] = [r.x, r.y];
        let terms = r.terms.unwrap_or([f64::NAN; 4]);
        let status = r.status.map_or(f64::NAN, |s| s as u32 as f64);
        let row = [
            r.x,
            r.y,
            r.theta,
            status,
            terms[0],
            terms[1],
            terms[2],
            terms[3],
            f64::NAN,
        ];
        let k = slot * ROBOT_VALUES;
        for (v, x) in values[k..k + ROBOT_VALUES].iter_mut().zip(row) {
            *v = x as f32;
        }
        seen[slot] = true;
    }
    for l in latency {
        let in_run = l.tick >= first_tick && l.tick - first_tick < count as u64;
        if in_run && (l.robot as usize) < robots {
            let slot = (l.tick - first_tick) as usize * robots + l.robot as usize;
            values[slot * ROBOT_VALUES + 8] = l.round_trip_us as f32;
        }
    }
    for (i, spec) in scenario.robots.iter().enumerate() {
        let mut last = [
            spec.start[0] as f32,
            spec.start[1] as f32,
            spec.heading as f32,
        ];
        let mut last_position = spec.start;
        for f in 0..count {
            let slot = f * robots + i;
            let k = slot * ROBOT_VALUES;
            if seen[slot] {
                last.copy_from_slice(&values[k..k + 3]);
                last_position = positions[slot];
            } else {
                values[k..k + 3].copy_from_slice(&last);
                positions[slot] = last_position;
            }
        }
    }
    Frames {
        first_tick,
        count,
        robots,
        values,
        positions,
        obstacles: obstacle_centres(scenario, first_tick, count),
    }
}

/// Where the obstacles were at each frame, moved by the world's own
/// simulation (they do not depend on the robots), or once if none moves.
fn obstacle_centres(scenario: &Scenario, first_tick: u64, count: usize) -> Vec<[f64; 2]> {
    let still = !scenario.obstacles.iter().any(moves);
    let mut sim = world::sim::Sim::new(scenario.clone());
    let no_plans = vec![None; scenario.robots.len()];
    for _ in 0..first_tick {
        sim.step(&no_plans);
    }
    let mut centres = Vec::new();
    for _ in 0..if still { 1 } else { count } {
        centres.extend(sim.obstacles().iter().map(|o| o.center));
        sim.step(&no_plans);
    }
    centres
}

/// The arena to draw: everything that was ever anywhere, and a margin.
fn bounds(scenario: &Scenario, frames: &Frames) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut add = |p: [f64; 2], reach: f64| {
        if p[0].is_finite() && p[1].is_finite() {
            b = [
                b[0].min(p[0] - reach),
                b[1].min(p[1] - reach),
                b[2].max(p[0] + reach),
                b[3].max(p[1] + reach),
            ];
        }
    };
    let safety = scenario.planner.robot_safety / 2.0;
    for (i, r) in scenario.robots.iter().enumerate() {
        let reach = r.radius.max(safety);
        add(r.start, reach);
        add(r.goal, reach);
        for f in 0..frames.count {
            add(frames.position(f, i), reach);
        }
    }
    let m = scenario.obstacles.len().max(1);
    for (k, c) in frames.obstacles.iter().enumerate() {
        let o = &scenario.obstacles[k % m];
        add(*c, o.radius.max(o.safety));
    }
    if !b[0].is_finite() {
        return [-1.0, -1.0, 1.0, 1.0];
    }
    let margin = 0.05 * (b[2] - b[0]).max(b[3] - b[1]).max(1e-3);
    [b[0] - margin, b[1] - margin, b[2] + margin, b[3] + margin]
}

/// The onsets of contacts and safety intrusions, frame by frame, found by
/// the monitor itself ([`Observer`]) over the states the run published:
/// the report keeps only the first contacts; the page marks all of them.
fn contacts(scenario: &Scenario, frames: &Frames) -> Vec<Event> {
    let mut observer = Observer::new(0.0);
    let mut writer = WorldWriter::default();
    // The bodies as the world starts them; each frame moves them.
    let start = world::sim::Sim::new(scenario.clone());
    let mut robots = start.robots().to_vec();
    let mut obstacles = start.obstacles().to_vec();
    let m = obstacles.len();
    let robot_safety = scenario.planner.robot_safety;
    // Any cell size finds the same pairs; this one keeps the grid small.
    let cell = robot_safety
        .max(2.0 * scenario.planner.step_radius)
        .max(1e-3);
    let mut events = Vec::new();
    for f in 0..frames.count {
        let tick = frames.first_tick + f as u64;
        for (i, r) in robots.iter_mut().enumerate() {
            r.position = frames.position(f, i);
        }
        let base = if frames.obstacles.len() > m { f * m } else { 0 };
        for (k, o) in obstacles.iter_mut().enumerate() {
            o.center = frames.obstacles[base + k];
        }
        let mut header = WorldHeader {
            tick,
            planner: PlannerSettings {
                robot_safety,
                ..PlannerSettings::default()
            },
            ..WorldHeader::default()
        };
        let words = writer.write(&mut header, &robots, &obstacles, cell);
        let view = WorldView::new(&header, words).expect("a state laid out by the world's writer");
        observer.observe(&view);
        let event = |pair: &Pair, robot_kind, obstacle_kind| match *pair {
            Pair::Robots(a, b) => Event {
                tick,
                kind: robot_kind,
                robots: vec![a, b],
                obstacle: None,
                at: mid(
                    frames.position(f, a as usize),
                    frames.position(f, b as usize),
                ),
            },
            Pair::Obstacle(i, k) => Event {
                tick,
                kind: obstacle_kind,
                robots: vec![i],
                obstacle: Some(k),
                at: frames.position(f, i as usize),
            },
        };
        events.extend(
            observer
                .tick_new_contacts
                .iter()
                .map(|p| event(p, "collision", "obstacle-collision")),
        );
        events.extend(
            observer
                .tick_new_intrusions
                .iter()
                .map(|p| event(p, "intrusion", "intrusion")),
        );
    }
    events
}

fn mid(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0]
}

/// Kills, losses, rejoins, stops and continues, from the report, marked
/// where the robot was at the time.
fn planner_events(report: &Report, frames: &Frames) -> Vec<Event> {
    let place = |robot: u32, tick: u64| {
        let last = frames.count.saturating_sub(1);
        let f = (tick.saturating_sub(frames.first_tick) as usize).min(last);
        if (robot as usize) < frames.robots {
            frames.position(f, robot as usize)
        } else {
            [f64::NAN; 2]
        }
    };
    let event = |kind: &'static str, robot: u32, tick: u64| Event {
        tick,
        kind,
        robots: vec![robot],
        obstacle: None,
        at: place(robot, tick),
    };
    let mut events = Vec::new();
    for o in &report.planner_outages {
        events.push(event("killed", o.robot, o.killed_tick));
        events.push(event("lost", o.robot, o.detected_tick));
        if let Some(t) = o.restarted_tick {
            events.push(event("rejoined", o.robot, t));
        }
    }
    for s in &report.planner_stops {
        events.push(event("stopped", s.robot, s.stopped_tick));
        if let Some(t) = s.continued_tick {
            events.push(event("continued", s.robot, t));
        }
    }
    // A robot the scenario does not have has no place to be marked.
    events.retain(|e| e.at[0].is_finite());
    events
}

/// Standard base64, padded, of `values` as little-endian `f32`.
fn base64_f32(values: &[f32]) -> String {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    base64(&bytes)
}

fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_standard_alphabet_and_padding() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
        assert_eq!(base64(&[0xff, 0xfe, 0x00]), "//4A");
    }
}
