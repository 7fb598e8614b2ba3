//! The topics of a run as robotics tools read it: the messages, their
//! encodings and schemas, in one place. The recording (`run.mcap`,
//! [`crate::recording`]) and the live Foxglove view (`fleet foxglove`)
//! write exactly these.
//!
//! - `/fleet/run`: once, first: scenario, fleet name, joined hosts.
//! - `/world/state`: every field of a world state the monitor reads, exact
//!   (floats in their shortest round-trip form), so a recording replays to
//!   the same report as the live monitor.
//! - `/world/scene`: a `foxglove.SceneUpdate` for the 3D panel: robots
//!   (coloured by status) with their heading, goals, obstacles and their
//!   security circles.
//! - `/planner/plans`: per robot, the plan accepted for the previous tick:
//!   g, g1, g2, g3 and the latency of each hop (Plot panel).
//! - `/monitor/findings`: what the monitor has found so far, per tick.
//! - `/fleet/outcome`: once, last: how the run ended.
//! - `/fleet/log`: a `foxglove.Log` line per event worth reading in a Log
//!   panel: a planner lost or back, stopped or continued, a robot's first
//!   arrival.
//!
//! `/world/scene` and `/fleet/log` are the Foxglove SDK's own messages, in
//! protobuf with the SDK's schemas, so Foxglove's panels read them as they
//! read any robot's.
//! The project's own messages are JSON, with JSON schemas derived from the
//! structs below (draft 7, every definition inline: Foxglove follows no
//! `$ref`), so a schema cannot drift from what is written.

use crate::check::Observer;
use anyhow::{bail, Result};
use foxglove::{Encode, Schema};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use shared::run_dir::Outcome;
use shared::world_state::WorldWriter;
use shared::{
    ObstacleState, Phase, PlannerSettings, RobotState, RobotStatus, WorldHeader, WorldView, NO_TICK,
};

pub mod topic {
    pub const RUN: &str = "/fleet/run";
    pub const STATE: &str = "/world/state";
    pub const SCENE: &str = "/world/scene";
    pub const PLANS: &str = "/planner/plans";
    pub const FINDINGS: &str = "/monitor/findings";
    pub const OUTCOME: &str = "/fleet/outcome";
    pub const LOG: &str = "/fleet/log";
}

/// [`RunInfo::format`] of what this module writes: 2 since `/world/scene`
/// is the SDK's protobuf message (1: hand-written JSON).
pub const FORMAT: u32 = 2;

/// `/fleet/run`: what the monitor was told, so a replay checks alike.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RunInfo {
    pub format: u32,
    pub scenario: String,
    pub fleet: String,
    /// `--host` groups of the monitor, as given (empty in the live view:
    /// it does not split latency by host).
    pub hosts: Vec<String>,
    /// The clock of the messages' times (absent from format 1, whose
    /// times are all simulated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clock: Option<Clock>,
}

/// The clock of a run's message times.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Clock {
    /// Tick × dt, from 0: a recording, or a live lockstep run.
    Simulated,
    /// Unix-epoch time of the world's publish: a live real-time run.
    Wall,
}

impl Clock {
    pub fn describe(self) -> &'static str {
        match self {
            Self::Simulated => "simulated time (tick x dt, from 0): a lockstep run",
            Self::Wall => "the wall clock: a real-time run",
        }
    }
}

/// `/world/state`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub(crate) struct StateRecord {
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

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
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

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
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
    pub(crate) fn restore(&self, writer: &mut WorldWriter) -> Result<(WorldHeader, Vec<u64>)> {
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
#[derive(Serialize, JsonSchema)]
struct PlansRecord {
    tick: u64,
    plans: Vec<PlanRecord>,
}

#[derive(Serialize, JsonSchema)]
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
#[derive(Serialize, JsonSchema)]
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
#[derive(Serialize, Deserialize, JsonSchema)]
pub(crate) struct OutcomeRecord {
    pub outcome: Outcome,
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

fn findings(tick: u64, observer: &Observer) -> FindingsRecord {
    FindingsRecord {
        tick,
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
    }
}

/// A topic: its name, its schema and how its messages are encoded.
#[derive(Debug, Clone)]
pub struct Channel {
    pub topic: &'static str,
    pub schema: Schema,
    /// `json` or `protobuf`.
    pub message_encoding: &'static str,
}

/// Every topic, in the order a recording declares them.
pub fn channels() -> Vec<Channel> {
    let json = |topic, schema| Channel {
        topic,
        schema,
        message_encoding: "json",
    };
    vec![
        json(topic::RUN, json_schema::<RunInfo>("fleet.Run")),
        json(topic::STATE, json_schema::<StateRecord>("fleet.WorldState")),
        Channel {
            topic: topic::SCENE,
            schema: foxglove::messages::SceneUpdate::get_schema()
                .expect("the SDK's messages have schemas"),
            message_encoding: "protobuf",
        },
        json(topic::PLANS, json_schema::<PlansRecord>("fleet.Plans")),
        json(
            topic::FINDINGS,
            json_schema::<FindingsRecord>("fleet.Findings"),
        ),
        json(
            topic::OUTCOME,
            json_schema::<OutcomeRecord>("fleet.Outcome"),
        ),
        Channel {
            topic: topic::LOG,
            schema: foxglove::messages::Log::get_schema().expect("the SDK's messages have schemas"),
            message_encoding: "protobuf",
        },
    ]
}

/// `T`'s JSON schema as Foxglove reads one: draft 7, nothing referenced.
fn json_schema<T: JsonSchema>(name: &str) -> Schema {
    let generator = schemars::generate::SchemaSettings::draft07()
        .with(|s| s.inline_subschemas = true)
        .into_generator();
    let schema = generator.into_root_schema_for::<T>();
    Schema::new(
        name,
        "jsonschema",
        serde_json::to_vec(&schema).expect("a schema serialises"),
    )
}

/// Encodes a run's messages, one buffer reused for all.
#[derive(Default)]
pub struct Encoder {
    buffer: Vec<u8>,
    /// Per robot, what the last state encoded said of it, for
    /// `/fleet/log`'s events (the robots of a run do not change).
    last: Vec<RobotMark>,
}

/// What `/fleet/log` compares from state to state.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct RobotMark {
    lost: bool,
    stopped: bool,
    arrived: bool,
}

impl Encoder {
    /// `/fleet/run`.
    pub fn run(&mut self, run: &RunInfo) -> Result<&[u8]> {
        self.json(run)
    }

    /// `/fleet/outcome`.
    pub fn outcome(&mut self, outcome: Outcome) -> Result<&[u8]> {
        self.json(&OutcomeRecord { outcome })
    }

    /// The messages of one world state the observer has just seen, in
    /// topic order, each handed to `emit` with its topic. `at_ns` stamps
    /// the scene's entities.
    pub fn state(
        &mut self,
        view: &WorldView,
        observer: &Observer,
        at_ns: u64,
        mut emit: impl FnMut(&'static str, &[u8]) -> Result<()>,
    ) -> Result<()> {
        emit(topic::STATE, self.json(&StateRecord::of(view))?)?;
        self.buffer.clear();
        scene::of(view, at_ns).encode(&mut self.buffer)?;
        emit(topic::SCENE, &self.buffer)?;
        emit(topic::PLANS, self.json(&plans(view, observer))?)?;
        emit(
            topic::FINDINGS,
            self.json(&findings(view.header.tick, observer))?,
        )?;
        self.log_events(view, observer, at_ns, &mut emit)
    }

    /// `/fleet/log`: what changed for each robot since the last state
    /// encoded (across any states skipped in between), a line each.
    fn log_events(
        &mut self,
        view: &WorldView,
        observer: &Observer,
        at_ns: u64,
        emit: &mut impl FnMut(&'static str, &[u8]) -> Result<()>,
    ) -> Result<()> {
        use foxglove::messages::log::Level;
        let robots = view.robots();
        // The first state seen is where the log starts, not a change: a
        // view that joins mid-run does not report what happened before.
        let first = self.last.is_empty();
        self.last.resize(robots.len(), RobotMark::default());
        let tick = view.header.tick;
        for (i, (r, last)) in robots.iter().zip(self.last.iter_mut()).enumerate() {
            let now = RobotMark {
                lost: RobotStatus::from_wire(r.status) == Some(RobotStatus::PlannerLost),
                stopped: r.stopped != 0,
                // The monitor's verdict (a shuttling robot arrives when it
                // turns for home, without ever standing as arrived).
                arrived: observer.arrived_tick(i).is_some(),
            };
            let mut events: [Option<(Level, &str)>; 3] = [None; 3];
            if now.lost != last.lost {
                events[0] = Some(if now.lost {
                    (Level::Warning, "planner lost")
                } else {
                    (Level::Info, "planner back")
                });
            }
            if now.stopped != last.stopped {
                events[1] = Some(if now.stopped {
                    (Level::Warning, "planner stopped")
                } else {
                    (Level::Info, "planner continued")
                });
            }
            if now.arrived && !last.arrived {
                events[2] = Some((Level::Info, "arrived"));
            }
            *last = now;
            if first {
                continue;
            }
            for (level, what) in events.into_iter().flatten() {
                let line = foxglove::messages::Log {
                    timestamp: Some(scene::timestamp(at_ns)),
                    level: level as i32,
                    message: format!("tick {tick}: robot {}: {what}", r.id),
                    name: "fleet".into(),
                    file: String::new(),
                    line: 0,
                };
                self.buffer.clear();
                line.encode(&mut self.buffer)?;
                emit(topic::LOG, &self.buffer)?;
            }
        }
        Ok(())
    }

    fn json<T: Serialize>(&mut self, message: &T) -> Result<&[u8]> {
        self.buffer.clear();
        serde_json::to_writer(&mut self.buffer, message)?;
        Ok(&self.buffer)
    }
}

/// `/world/scene`, in the Foxglove SDK's types.
mod scene {
    use foxglove::messages::{
        ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, Duration, KeyValuePair, Pose,
        Quaternion, SceneEntity, SceneUpdate, Timestamp, Vector3,
    };
    use shared::{RobotStatus, WorldView};

    fn at(x: f64, y: f64, z: f64, yaw: f64) -> Option<Pose> {
        let half = yaw / 2.0;
        Some(Pose {
            position: Some(Vector3 { x, y, z }),
            orientation: Some(Quaternion {
                x: 0.0,
                y: 0.0,
                z: half.sin(),
                w: half.cos(),
            }),
        })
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

    fn disc(x: f64, y: f64, radius: f64, height: f64, color: Color) -> CylinderPrimitive {
        CylinderPrimitive {
            pose: at(x, y, height / 2.0, 0.0),
            size: Some(Vector3 {
                x: 2.0 * radius,
                y: 2.0 * radius,
                z: height,
            }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(color),
        }
    }

    /// Three entities: `robots` (per robot, in robot order: its body, then
    /// its security circle, and an arrow for its heading; its metadata
    /// holds the tick), `goals` (a cube per robot) and `obstacles` (body,
    /// then security circle).
    /// A Timestamp's seconds are 32 bits: good until 2106.
    pub fn timestamp(at_ns: u64) -> Timestamp {
        Timestamp::new(
            (at_ns / 1_000_000_000) as u32,
            (at_ns % 1_000_000_000) as u32,
        )
    }

    pub fn of(view: &WorldView, at_ns: u64) -> SceneUpdate {
        let timestamp = Some(timestamp(at_ns));
        let entity = |id: &str| SceneEntity {
            timestamp,
            frame_id: "world".into(),
            id: id.into(),
            // Zero: until the next update of the same id replaces it.
            lifetime: Some(Duration::new(0, 0)),
            ..SceneEntity::default()
        };
        let safety = view.header.planner.robot_safety / 2.0;
        let mut robots = entity("robots");
        robots.metadata.push(KeyValuePair {
            key: "tick".into(),
            value: view.header.tick.to_string(),
        });
        let mut goals = entity("goals");
        for r in view.robots() {
            let color = status_color(r.status);
            let [x, y] = r.position;
            robots.cylinders.push(disc(x, y, r.radius, 0.1, color));
            robots
                .cylinders
                .push(disc(x, y, safety, 0.01, Color { a: 0.15, ..color }));
            robots.arrows.push(ArrowPrimitive {
                pose: at(x, y, 0.12, r.heading),
                shaft_length: 1.2 * r.radius,
                shaft_diameter: 0.2 * r.radius,
                head_length: 0.5 * r.radius,
                head_diameter: 0.5 * r.radius,
                color: Some(rgba(0.1, 0.1, 0.1, 1.0)),
            });
            let side = 0.6 * r.radius;
            goals.cubes.push(CubePrimitive {
                pose: at(r.goal[0], r.goal[1], side / 2.0, 0.0),
                size: Some(Vector3 {
                    x: side,
                    y: side,
                    z: side,
                }),
                color: Some(Color { a: 0.6, ..color }),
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
