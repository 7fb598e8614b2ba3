//! `run.mcap`: a run as robotics tools open it, and as the monitor can
//! check it again.
//!
//! The monitor records every world state it checks, in the order it
//! checked them, as JSON messages with JSON schemas (Foxglove displays
//! them without plugins). The topics, their messages and schemas are all
//! in this module:
//!
//! - `/fleet/run`: once, first: scenario, fleet name, joined hosts.
//! - `/world/state`: every field of a world state the monitor reads, exact
//!   (floats in their shortest round-trip form), so [`replay`] gives the
//!   same report as the live monitor.
//! - `/world/scene`: a `foxglove.SceneUpdate` for the 3D panel: robots
//!   (coloured by status) with their heading, goals, obstacles and their
//!   security circles.
//! - `/planner/plans`: per robot, the plan accepted for the previous tick:
//!   g, g1, g2, g3 and the latency of each hop (Plot panel).
//! - `/monitor/findings`: what the monitor has found so far, per tick.
//! - `/fleet/outcome`: once, last: how the run ended.
//!
//! Log and publish times are simulated time (tick × dt), so a recording
//! plays at the run's own pace and two recordings of one seed line up.
//! The file is written as `run.mcap.part` and renamed when it is complete:
//! a crash never leaves a torn `run.mcap` (the `.part` of a crashed
//! monitor still reads, up to its last whole chunk).

use crate::check::Observer;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use shared::args::HostGroup;
use shared::run_dir::{Outcome, Report};
use shared::world_state::WorldWriter;
use shared::{
    ObstacleState, Phase, PlannerSettings, RobotState, RobotStatus, WorldHeader, WorldView, NO_TICK,
};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

mod topic {
    pub const RUN: &str = "/fleet/run";
    pub const STATE: &str = "/world/state";
    pub const SCENE: &str = "/world/scene";
    pub const PLANS: &str = "/planner/plans";
    pub const FINDINGS: &str = "/monitor/findings";
    pub const OUTCOME: &str = "/fleet/outcome";
}

/// `/fleet/run`: what the monitor was told, so a replay checks alike.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    pub format: u32,
    pub scenario: String,
    pub fleet: String,
    /// `--host` groups of the monitor, as given.
    pub hosts: Vec<String>,
}

/// `/world/state`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct StateRecord {
    tick: u64,
    sim_time: f64,
    publish_ns: u64,
    phase: String,
    plans_missing: u64,
    plans_rejected: u64,
    plans_late: u64,
    previous_round_trip_ns: u64,
    robot_safety: f64,
    step_radius: f64,
    robots: Vec<RobotRecord>,
    obstacles: Vec<ObstacleRecord>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct RobotRecord {
    id: u32,
    /// [`RobotStatus::name`], or `unknown` for a value the world never
    /// writes.
    status: String,
    x: f64,
    y: f64,
    heading: f64,
    vx: f64,
    vy: f64,
    goal_x: f64,
    goal_y: f64,
    radius: f64,
    /// The terms of the plan accepted for the previous tick; null without.
    g: Option<f64>,
    g1: Option<f64>,
    g2: Option<f64>,
    g3: Option<f64>,
    plan_receive_ns: u64,
    plan_compute_end_ns: u64,
    plan_send_ns: u64,
    plan_arrival_ns: u64,
    killed_tick: Option<u64>,
    lost_tick: Option<u64>,
    plans_missing: u32,
    plans_rejected: u32,
    plans_late: u32,
    stopped: bool,
    /// Of an arrived robot: the robot that asked it to make way (absent
    /// from older recordings, as `away`).
    #[serde(default)]
    way_asked_by: Option<u32>,
    /// Of an arrived robot: away from its goal after making way.
    #[serde(default)]
    away: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct ObstacleRecord {
    x: f64,
    y: f64,
    radius: f64,
    safety: f64,
    vx: f64,
    vy: f64,
    /// Null when infinite (a straight line or standing still) or unknown.
    course_time: Option<f64>,
}

/// A number JSON can hold: finite, else null.
fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn tick_of(t: u64) -> Option<u64> {
    (t != NO_TICK).then_some(t)
}

impl StateRecord {
    fn of(view: &WorldView) -> Self {
        let h = view.header;
        Self {
            tick: h.tick,
            sim_time: h.sim_time,
            publish_ns: h.publish_ns,
            phase: view.phase.name().into(),
            plans_missing: h.plans_missing,
            plans_rejected: h.plans_rejected,
            plans_late: h.plans_late,
            previous_round_trip_ns: h.previous_round_trip_ns,
            robot_safety: h.planner.robot_safety,
            step_radius: h.planner.step_radius,
            robots: view
                .robots()
                .iter()
                .map(|r| RobotRecord {
                    id: r.id,
                    status: RobotStatus::from_wire(r.status)
                        .map_or("unknown", RobotStatus::name)
                        .into(),
                    x: r.position[0],
                    y: r.position[1],
                    heading: r.heading,
                    vx: r.velocity[0],
                    vy: r.velocity[1],
                    goal_x: r.goal[0],
                    goal_y: r.goal[1],
                    radius: r.radius,
                    g: finite(r.plan_terms[0]),
                    g1: finite(r.plan_terms[1]),
                    g2: finite(r.plan_terms[2]),
                    g3: finite(r.plan_terms[3]),
                    plan_receive_ns: r.plan_receive_ns,
                    plan_compute_end_ns: r.plan_compute_end_ns,
                    plan_send_ns: r.plan_send_ns,
                    plan_arrival_ns: r.plan_arrival_ns,
                    killed_tick: tick_of(r.killed_tick),
                    lost_tick: tick_of(r.lost_tick),
                    plans_missing: r.plans_missing,
                    plans_rejected: r.plans_rejected,
                    plans_late: r.plans_late,
                    stopped: r.stopped != 0,
                    way_asked_by: r.way_asked_by.checked_sub(1),
                    away: r.away != 0,
                })
                .collect(),
            obstacles: view
                .obstacles()
                .iter()
                .map(|o| ObstacleRecord {
                    x: o.center[0],
                    y: o.center[1],
                    radius: o.radius,
                    safety: o.safety,
                    vx: o.velocity[0],
                    vy: o.velocity[1],
                    course_time: finite(o.course_time),
                })
                .collect(),
        }
    }

    /// The state as the world published it, in the world's own layout
    /// (grids rebuilt: the monitor's verdicts do not depend on them).
    fn restore(&self, writer: &mut WorldWriter) -> Result<(WorldHeader, Vec<u64>)> {
        let Some(phase) = Phase::from_name(&self.phase) else {
            bail!("tick {}: unknown phase {:?}", self.tick, self.phase);
        };
        let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
        let robots: Vec<RobotState> = self
            .robots
            .iter()
            .map(|r| RobotState {
                id: r.id,
                status: RobotStatus::from_name(&r.status).map_or(u32::MAX, |s| s as u32),
                position: [r.x, r.y],
                heading: r.heading,
                velocity: [r.vx, r.vy],
                goal: [r.goal_x, r.goal_y],
                radius: r.radius,
                plan_receive_ns: r.plan_receive_ns,
                plan_compute_end_ns: r.plan_compute_end_ns,
                plan_send_ns: r.plan_send_ns,
                plan_arrival_ns: r.plan_arrival_ns,
                plan_terms: [nan(r.g), nan(r.g1), nan(r.g2), nan(r.g3)],
                killed_tick: r.killed_tick.unwrap_or(NO_TICK),
                lost_tick: r.lost_tick.unwrap_or(NO_TICK),
                plans_missing: r.plans_missing,
                plans_rejected: r.plans_rejected,
                plans_late: r.plans_late,
                stopped: r.stopped as u32,
                way_asked_by: r.way_asked_by.map_or(0, |k| k.saturating_add(1)),
                away: u32::from(r.away),
            })
            .collect();
        let obstacles: Vec<ObstacleState> = self
            .obstacles
            .iter()
            .map(|o| ObstacleState {
                center: [o.x, o.y],
                radius: o.radius,
                safety: o.safety,
                velocity: [o.vx, o.vy],
                course_time: o.course_time.unwrap_or(f64::INFINITY),
            })
            .collect();
        let mut header = WorldHeader {
            tick: self.tick,
            sim_time: self.sim_time,
            publish_ns: self.publish_ns,
            phase: phase as u32,
            plans_missing: self.plans_missing,
            plans_rejected: self.plans_rejected,
            plans_late: self.plans_late,
            previous_round_trip_ns: self.previous_round_trip_ns,
            planner: PlannerSettings {
                robot_safety: self.robot_safety,
                step_radius: self.step_radius,
                ..PlannerSettings::default()
            },
            ..WorldHeader::default()
        };
        let cell = (2.0 * self.step_radius).max(self.robot_safety).max(1e-3);
        let words = writer
            .write(&mut header, &robots, &obstacles, cell)
            .to_vec();
        Ok((header, words))
    }
}

/// `/planner/plans`.
#[derive(Serialize)]
struct PlansRecord {
    tick: u64,
    plans: Vec<PlanRecord>,
}

#[derive(Serialize)]
struct PlanRecord {
    id: u32,
    /// Whether a plan was accepted for the previous tick.
    accepted: bool,
    g: Option<f64>,
    g1: Option<f64>,
    g2: Option<f64>,
    g3: Option<f64>,
    /// Hops in µs: world publish → planner receive, planning, planner send
    /// → world receive, and publish → world receive. Null without a plan
    /// (or when the monitor did not see the tick it answered).
    down_us: Option<f64>,
    compute_us: Option<f64>,
    up_us: Option<f64>,
    round_trip_us: Option<f64>,
}

/// `/monitor/findings`.
#[derive(Serialize)]
struct FindingsRecord {
    tick: u64,
    arrived: usize,
    robots: usize,
    collisions: u64,
    robot_collisions: u64,
    obstacle_collisions: u64,
    safety_intrusions: u64,
    min_robot_distance: Option<f64>,
    min_robot_clearance: Option<f64>,
    min_obstacle_clearance: Option<f64>,
    lost_planners: usize,
    stalls: u64,
    ticks_unobserved: u64,
}

/// `/fleet/outcome`.
#[derive(Serialize, Deserialize)]
struct OutcomeRecord {
    outcome: Outcome,
}

/// The JSON schema of each topic, as Foxglove reads them.
fn schema(topic: &str) -> (&'static str, serde_json::Value) {
    use serde_json::json;
    let number = json!({"type": "number"});
    let nullable = json!({"type": ["number", "null"]});
    let integer = json!({"type": "integer"});
    let nullable_integer = json!({"type": ["integer", "null"]});
    let string = json!({"type": "string"});
    let boolean = json!({"type": "boolean"});
    let object = |fields: &[(&str, &serde_json::Value)]| {
        let properties: serde_json::Map<String, serde_json::Value> = fields
            .iter()
            .map(|(k, v)| (k.to_string(), (*v).clone()))
            .collect();
        json!({"type": "object", "properties": properties})
    };
    let array = |items: serde_json::Value| json!({"type": "array", "items": items});
    match topic {
        topic::RUN => (
            "fleet.Run",
            object(&[
                ("format", &integer),
                ("scenario", &string),
                ("fleet", &string),
                ("hosts", &array(string.clone())),
            ]),
        ),
        topic::STATE => {
            let robot = object(&[
                ("id", &integer),
                ("status", &string),
                ("x", &number),
                ("y", &number),
                ("heading", &number),
                ("vx", &number),
                ("vy", &number),
                ("goal_x", &number),
                ("goal_y", &number),
                ("radius", &number),
                ("g", &nullable),
                ("g1", &nullable),
                ("g2", &nullable),
                ("g3", &nullable),
                ("plan_receive_ns", &integer),
                ("plan_compute_end_ns", &integer),
                ("plan_send_ns", &integer),
                ("plan_arrival_ns", &integer),
                ("killed_tick", &nullable_integer),
                ("lost_tick", &nullable_integer),
                ("plans_missing", &integer),
                ("plans_rejected", &integer),
                ("plans_late", &integer),
                ("stopped", &boolean),
                ("way_asked_by", &nullable_integer),
                ("away", &boolean),
            ]);
            let obstacle = object(&[
                ("x", &number),
                ("y", &number),
                ("radius", &number),
                ("safety", &number),
                ("vx", &number),
                ("vy", &number),
                ("course_time", &nullable),
            ]);
            (
                "fleet.WorldState",
                object(&[
                    ("tick", &integer),
                    ("sim_time", &number),
                    ("publish_ns", &integer),
                    ("phase", &string),
                    ("plans_missing", &integer),
                    ("plans_rejected", &integer),
                    ("plans_late", &integer),
                    ("previous_round_trip_ns", &integer),
                    ("robot_safety", &number),
                    ("step_radius", &number),
                    ("robots", &array(robot)),
                    ("obstacles", &array(obstacle)),
                ]),
            )
        }
        topic::PLANS => {
            let plan = object(&[
                ("id", &integer),
                ("accepted", &boolean),
                ("g", &nullable),
                ("g1", &nullable),
                ("g2", &nullable),
                ("g3", &nullable),
                ("down_us", &nullable),
                ("compute_us", &nullable),
                ("up_us", &nullable),
                ("round_trip_us", &nullable),
            ]);
            (
                "fleet.Plans",
                object(&[("tick", &integer), ("plans", &array(plan))]),
            )
        }
        topic::FINDINGS => (
            "fleet.Findings",
            object(&[
                ("tick", &integer),
                ("arrived", &integer),
                ("robots", &integer),
                ("collisions", &integer),
                ("robot_collisions", &integer),
                ("obstacle_collisions", &integer),
                ("safety_intrusions", &integer),
                ("min_robot_distance", &nullable),
                ("min_robot_clearance", &nullable),
                ("min_obstacle_clearance", &nullable),
                ("lost_planners", &integer),
                ("stalls", &integer),
                ("ticks_unobserved", &integer),
            ]),
        ),
        topic::OUTCOME => ("fleet.Outcome", object(&[("outcome", &string)])),
        topic::SCENE => ("foxglove.SceneUpdate", scene::schema()),
        _ => unreachable!("every topic has a schema"),
    }
}

/// Writes `run.mcap` as the monitor checks states.
pub struct Recorder {
    writer: mcap::Writer<BufWriter<File>>,
    /// Channel id by topic.
    channels: BTreeMap<&'static str, u16>,
    part: PathBuf,
    path: PathBuf,
    sequence: u32,
    /// Simulated ns of the last state: the outcome is logged at it.
    last_ns: u64,
    dt: f64,
    scratch: Vec<u8>,
}

impl Recorder {
    /// Starts `path` (as `path.part` until [`Recorder::finish`]).
    pub fn create(path: &Path, run: &RunInfo) -> Result<Self> {
        let part = part_path(path);
        let file = File::create(&part)
            .with_context(|| format!("cannot create the recording {}", part.display()))?;
        // lz4: JSON of a large fleet shrinks several times, and Foxglove
        // reads lz4 chunks.
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Lz4))
            .profile("")
            .create(BufWriter::new(file))
            .context("cannot start the recording")?;
        let mut channels = BTreeMap::new();
        for name in [
            topic::RUN,
            topic::STATE,
            topic::SCENE,
            topic::PLANS,
            topic::FINDINGS,
            topic::OUTCOME,
        ] {
            let (schema_name, schema) = schema(name);
            let schema_id = writer.add_schema(
                schema_name,
                "jsonschema",
                serde_json::to_string(&schema)?.as_bytes(),
            )?;
            let id = writer.add_channel(schema_id, name, "json", &BTreeMap::new())?;
            channels.insert(name, id);
        }
        let mut recorder = Self {
            writer,
            channels,
            part,
            path: path.to_path_buf(),
            sequence: 0,
            last_ns: 0,
            dt: 0.0,
            scratch: Vec::new(),
        };
        recorder.write(topic::RUN, 0, run)?;
        Ok(recorder)
    }

    fn write<T: Serialize>(&mut self, topic: &'static str, at_ns: u64, message: &T) -> Result<()> {
        self.scratch.clear();
        serde_json::to_writer(&mut self.scratch, message)?;
        self.sequence += 1;
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[topic],
            sequence: self.sequence,
            log_time: at_ns,
            publish_time: at_ns,
        };
        self.writer
            .write_to_known_channel(&header, &self.scratch)
            .with_context(|| format!("cannot write to the recording {}", self.part.display()))
    }

    /// Records a state the monitor has just checked, with its findings.
    pub fn record(&mut self, view: &WorldView, observer: &Observer) -> Result<()> {
        let h = view.header;
        let at_ns = sim_ns(h.sim_time);
        self.last_ns = at_ns;
        if h.tick > 0 && h.sim_time > 0.0 {
            self.dt = h.sim_time / h.tick as f64;
        }
        self.write(topic::STATE, at_ns, &StateRecord::of(view))?;
        self.write(topic::SCENE, at_ns, &scene::of(view, at_ns))?;
        self.write(topic::PLANS, at_ns, &plans(view, observer))?;
        self.write(
            topic::FINDINGS,
            at_ns,
            &FindingsRecord {
                tick: h.tick,
                arrived: observer.arrived(),
                robots: observer.robots(),
                collisions: observer.collisions(),
                robot_collisions: observer.robot_collisions,
                obstacle_collisions: observer.obstacle_collisions,
                safety_intrusions: observer.safety_intrusions,
                min_robot_distance: observer.min_robot_distance,
                min_robot_clearance: observer.min_robot_clearance,
                min_obstacle_clearance: observer.min_obstacle_clearance,
                lost_planners: observer.lost_planners,
                stalls: observer.stalls,
                ticks_unobserved: observer.ticks_unobserved,
            },
        )
    }

    /// Ends the recording with how the run ended and gives it its name.
    pub fn finish(mut self, outcome: Outcome) -> Result<PathBuf> {
        let at = self.last_ns + sim_ns(self.dt);
        self.write(topic::OUTCOME, at, &OutcomeRecord { outcome })?;
        self.writer
            .finish()
            .context("cannot finish the recording")?;
        let mut file = self.writer.into_inner();
        std::io::Write::flush(&mut file)?;
        let file = file.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&self.part, &self.path).with_context(|| {
            format!(
                "cannot rename {} to {}",
                self.part.display(),
                self.path.display()
            )
        })?;
        Ok(self.path)
    }
}

/// Where a recording lives until it is whole.
pub fn part_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".part");
    PathBuf::from(name)
}

fn sim_ns(seconds: f64) -> u64 {
    (seconds.max(0.0) * 1e9).round() as u64
}

/// The plans accepted for the previous tick, from the state that carries
/// them; their hops are the monitor's own for the tick (the rows of
/// latency-by-robot.csv), in robot order like the robots.
fn plans(view: &WorldView, observer: &Observer) -> PlansRecord {
    let mut hops = observer.tick_robot_latency.iter().peekable();
    PlansRecord {
        tick: view.header.tick,
        plans: view
            .robots()
            .iter()
            .map(|r| {
                let hop = hops.next_if(|h| h.robot == r.id);
                PlanRecord {
                    id: r.id,
                    accepted: r.plan_arrival_ns != 0,
                    g: finite(r.plan_terms[0]),
                    g1: finite(r.plan_terms[1]),
                    g2: finite(r.plan_terms[2]),
                    g3: finite(r.plan_terms[3]),
                    down_us: hop.map(|h| h.down_us),
                    compute_us: hop.map(|h| h.compute_us),
                    up_us: hop.map(|h| h.up_us),
                    round_trip_us: hop.map(|h| h.round_trip_us),
                }
            })
            .collect(),
    }
}

/// What a recording gives when checked again.
#[derive(Debug)]
pub struct Replayed {
    pub run: RunInfo,
    pub report: Report,
    /// World states read.
    pub states: u64,
    /// Whether the file ended before its outcome (a `.part` of a monitor
    /// that died): the report is then of what it holds, outcome as its
    /// last state said.
    pub torn: bool,
}

/// Checks a recording again: every state through a fresh monitor, in the
/// order the live monitor checked them.
pub fn replay(path: &Path) -> Result<Replayed> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let options = mcap::read::Options::IgnoreEndMagic.into();
    let stream = mcap::MessageStream::new_with_options(&bytes, options)
        .with_context(|| format!("{}: not an MCAP file", path.display()))?;
    let mut run: Option<RunInfo> = None;
    let mut observer: Option<Observer> = None;
    let mut writer = WorldWriter::default();
    let (mut states, mut outcome, mut last_phase, mut torn) = (0, None, None, false);
    for message in stream {
        let message = match message {
            Ok(m) => m,
            // A torn tail: what came before it stands.
            Err(_) => {
                torn = true;
                break;
            }
        };
        let at = || {
            format!(
                "{}: message {} on {}",
                path.display(),
                message.sequence,
                message.channel.topic
            )
        };
        match message.channel.topic.as_str() {
            topic::RUN => {
                let info: RunInfo = serde_json::from_slice(&message.data).with_context(at)?;
                let hosts = info
                    .hosts
                    .iter()
                    .map(|h| h.parse::<HostGroup>().map_err(anyhow::Error::msg))
                    .collect::<Result<Vec<_>>>()
                    .with_context(at)?;
                observer = Some(Observer::new(0.0).with_hosts(&hosts));
                run = Some(info);
            }
            topic::STATE => {
                let Some(observer) = observer.as_mut() else {
                    bail!("{}: a state before {}", at(), topic::RUN);
                };
                let record: StateRecord = serde_json::from_slice(&message.data).with_context(at)?;
                let (header, words) = record.restore(&mut writer).with_context(at)?;
                let view = WorldView::new(&header, &words).with_context(at)?;
                observer.observe(&view);
                last_phase = Some(view.phase);
                states += 1;
            }
            topic::OUTCOME => {
                let record: OutcomeRecord =
                    serde_json::from_slice(&message.data).with_context(at)?;
                outcome = Some(record.outcome);
            }
            _ => {}
        }
    }
    let (Some(run), Some(observer)) = (run, observer) else {
        bail!(
            "{}: no {} message: not a fleet recording",
            path.display(),
            topic::RUN
        );
    };
    torn |= outcome.is_none();
    let outcome = outcome.unwrap_or(match last_phase {
        Some(Phase::Finished) => Outcome::Finished,
        Some(Phase::Aborted) => Outcome::Aborted,
        _ => Outcome::Running,
    });
    Ok(Replayed {
        report: observer.report(&run.scenario, &run.fleet, outcome),
        run,
        states,
        torn,
    })
}

/// `/world/scene`: foxglove.SceneUpdate, the subset this module writes.
mod scene {
    use serde::Serialize;
    use shared::{RobotStatus, WorldView};

    #[derive(Serialize)]
    pub struct SceneUpdate {
        deletions: Vec<()>,
        entities: Vec<Entity>,
    }

    #[derive(Serialize)]
    struct Entity {
        timestamp: Time,
        frame_id: &'static str,
        id: &'static str,
        lifetime: Time,
        frame_locked: bool,
        metadata: Vec<()>,
        arrows: Vec<Arrow>,
        cubes: Vec<Cube>,
        spheres: Vec<()>,
        cylinders: Vec<Cylinder>,
        lines: Vec<()>,
        triangles: Vec<()>,
        texts: Vec<()>,
        models: Vec<()>,
    }

    #[derive(Serialize, Clone, Copy)]
    struct Time {
        sec: u64,
        nsec: u32,
    }

    #[derive(Serialize, Clone, Copy)]
    struct Vector3 {
        x: f64,
        y: f64,
        z: f64,
    }

    #[derive(Serialize, Clone, Copy)]
    struct Quaternion {
        x: f64,
        y: f64,
        z: f64,
        w: f64,
    }

    #[derive(Serialize, Clone, Copy)]
    struct Pose {
        position: Vector3,
        orientation: Quaternion,
    }

    #[derive(Serialize, Clone, Copy)]
    struct Color {
        r: f64,
        g: f64,
        b: f64,
        a: f64,
    }

    #[derive(Serialize)]
    struct Cylinder {
        pose: Pose,
        size: Vector3,
        bottom_scale: f64,
        top_scale: f64,
        color: Color,
    }

    #[derive(Serialize)]
    struct Cube {
        pose: Pose,
        size: Vector3,
        color: Color,
    }

    #[derive(Serialize)]
    struct Arrow {
        pose: Pose,
        shaft_length: f64,
        shaft_diameter: f64,
        head_length: f64,
        head_diameter: f64,
        color: Color,
    }

    fn at(x: f64, y: f64, z: f64, yaw: f64) -> Pose {
        let half = yaw / 2.0;
        Pose {
            position: Vector3 { x, y, z },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: half.sin(),
                w: half.cos(),
            },
        }
    }

    fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
        Color { r, g, b, a }
    }

    fn status_color(status: u32) -> Color {
        match RobotStatus::from_wire(status) {
            Some(RobotStatus::Moving) => rgba(0.12, 0.47, 0.71, 1.0),
            Some(RobotStatus::Arrived) => rgba(0.17, 0.63, 0.17, 1.0),
            Some(RobotStatus::Holding) => rgba(1.0, 0.5, 0.05, 1.0),
            Some(RobotStatus::PlannerLost) => rgba(0.84, 0.15, 0.16, 1.0),
            None => rgba(0.5, 0.5, 0.5, 1.0),
        }
    }

    fn disc(x: f64, y: f64, radius: f64, height: f64, color: Color) -> Cylinder {
        Cylinder {
            pose: at(x, y, height / 2.0, 0.0),
            size: Vector3 {
                x: 2.0 * radius,
                y: 2.0 * radius,
                z: height,
            },
            bottom_scale: 1.0,
            top_scale: 1.0,
            color,
        }
    }

    pub fn of(view: &WorldView, at_ns: u64) -> SceneUpdate {
        let timestamp = Time {
            sec: at_ns / 1_000_000_000,
            nsec: (at_ns % 1_000_000_000) as u32,
        };
        let entity = |id| Entity {
            timestamp,
            frame_id: "world",
            id,
            // Zero: until the next update of the same id replaces it.
            lifetime: Time { sec: 0, nsec: 0 },
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        };
        let safety = view.header.planner.robot_safety / 2.0;
        let mut robots = entity("robots");
        let mut goals = entity("goals");
        for r in view.robots() {
            let color = status_color(r.status);
            let [x, y] = r.position;
            robots.cylinders.push(disc(x, y, r.radius, 0.1, color));
            robots
                .cylinders
                .push(disc(x, y, safety, 0.01, Color { a: 0.15, ..color }));
            robots.arrows.push(Arrow {
                pose: at(x, y, 0.12, r.heading),
                shaft_length: 1.2 * r.radius,
                shaft_diameter: 0.2 * r.radius,
                head_length: 0.5 * r.radius,
                head_diameter: 0.5 * r.radius,
                color: rgba(0.1, 0.1, 0.1, 1.0),
            });
            let side = 0.6 * r.radius;
            goals.cubes.push(Cube {
                pose: at(r.goal[0], r.goal[1], side / 2.0, 0.0),
                size: Vector3 {
                    x: side,
                    y: side,
                    z: side,
                },
                color: Color { a: 0.6, ..color },
            });
        }
        let mut obstacles = entity("obstacles");
        for o in view.obstacles() {
            let [x, y] = o.center;
            obstacles
                .cylinders
                .push(disc(x, y, o.radius, 0.3, rgba(0.35, 0.35, 0.35, 1.0)));
            obstacles
                .cylinders
                .push(disc(x, y, o.safety, 0.01, rgba(0.35, 0.35, 0.35, 0.15)));
        }
        SceneUpdate {
            deletions: Vec::new(),
            entities: vec![robots, goals, obstacles],
        }
    }

    /// The JSON schema of the fields written above, under Foxglove's
    /// schema name for a scene update.
    pub fn schema() -> serde_json::Value {
        use serde_json::json;
        let number = json!({"type": "number"});
        let vector =
            json!({"type": "object", "properties": {"x": number, "y": number, "z": number}});
        let quaternion = json!({"type": "object", "properties": {"x": number, "y": number, "z": number, "w": number}});
        let pose = json!({"type": "object", "properties": {"position": vector, "orientation": quaternion}});
        let color = json!({"type": "object", "properties": {"r": number, "g": number, "b": number, "a": number}});
        let time = json!({"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}});
        let cylinder = json!({"type": "object", "properties": {"pose": pose, "size": vector, "bottom_scale": number, "top_scale": number, "color": color}});
        let cube =
            json!({"type": "object", "properties": {"pose": pose, "size": vector, "color": color}});
        let arrow = json!({"type": "object", "properties": {"pose": pose, "shaft_length": number, "shaft_diameter": number, "head_length": number, "head_diameter": number, "color": color}});
        let empty = json!({"type": "array", "items": {"type": "object"}});
        let entity = json!({"type": "object", "properties": {
            "timestamp": time, "frame_id": {"type": "string"}, "id": {"type": "string"},
            "lifetime": time, "frame_locked": {"type": "boolean"}, "metadata": empty,
            "arrows": {"type": "array", "items": arrow}, "cubes": {"type": "array", "items": cube},
            "spheres": empty, "cylinders": {"type": "array", "items": cylinder}, "lines": empty,
            "triangles": empty, "texts": empty, "models": empty}});
        json!({"type": "object", "properties": {"deletions": empty, "entities": {"type": "array", "items": entity}}})
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A state written to `/world/state` and read back is the state: every
    /// field the monitor reads, to the bit, none-values included.
    #[test]
    fn a_recorded_state_restores_exactly() {
        let robots = [
            RobotState {
                id: 0,
                status: RobotStatus::Holding as u32,
                position: [0.1 + 0.2, -1e-300],
                heading: std::f64::consts::PI / 3.0,
                velocity: [1.0 / 3.0, 0.0],
                goal: [5.0, 2.0 / 7.0],
                radius: 0.1,
                plan_receive_ns: 1,
                plan_compute_end_ns: 2,
                plan_send_ns: u64::MAX - 1,
                plan_arrival_ns: 4,
                plan_terms: [0.5, 1.0 / 3.0, 0.0, 1e-17],
                killed_tick: 7,
                lost_tick: 8,
                plans_missing: 3,
                plans_rejected: 2,
                plans_late: 1,
                stopped: 1,
                way_asked_by: 3,
                away: 1,
            },
            RobotState {
                id: 1,
                status: 77, // not a status the world writes
                ..RobotState::EMPTY
            },
        ];
        let obstacles = [ObstacleState {
            center: [2.0, 2.5],
            radius: 0.3,
            safety: 0.55,
            velocity: [0.0, 0.1],
            course_time: f64::INFINITY,
        }];
        let mut header = WorldHeader {
            tick: 9,
            sim_time: 0.9,
            publish_ns: 123_456_789_012,
            phase: Phase::Finished as u32,
            plans_missing: 5,
            plans_rejected: 6,
            plans_late: 7,
            previous_round_trip_ns: 8,
            planner: PlannerSettings {
                robot_safety: 0.25,
                step_radius: 0.146,
                ..PlannerSettings::default()
            },
            ..WorldHeader::default()
        };
        let words = WorldWriter::default()
            .write(&mut header, &robots, &obstacles, 0.5)
            .to_vec();
        let view = WorldView::new(&header, &words).unwrap();
        let json = serde_json::to_string(&StateRecord::of(&view)).unwrap();
        let record: StateRecord = serde_json::from_str(&json).unwrap();
        let (back_header, back_words) = record.restore(&mut WorldWriter::default()).unwrap();
        let back = WorldView::new(&back_header, &back_words).unwrap();
        assert_eq!(back.header.extents, header.extents);
        assert_eq!(
            (back.header.tick, back.header.publish_ns, back.phase),
            (9, 123_456_789_012, Phase::Finished)
        );
        assert_eq!(back.header.planner.robot_safety, 0.25);
        assert_eq!(back.robots()[0], robots[0]);
        let unknown = back.robots()[1];
        assert_eq!(RobotStatus::from_wire(unknown.status), None);
        assert!(unknown.plan_terms.iter().all(|t| t.is_nan()));
        assert_eq!((unknown.killed_tick, unknown.lost_tick), (NO_TICK, NO_TICK));
        assert_eq!(back.obstacles(), &obstacles[..]);
    }
}
