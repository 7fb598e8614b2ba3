//! The scenario schema (TOML). Keys are a contract: scripts write these
//! files. Every error names the file, the line when it can be found, and the
//! field, and says what to do.

use crate::world_state::{
    DeadlockSettings, PlannerAlgorithm, PlannerSettings, SafetyLayer, MAX_OBSTACLES, MAX_ROBOTS,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// The scenario's name: in reports, and the start of the default fleet
    /// name and run directory.
    pub name: String,
    /// The seed every random draw of the run derives from (the planners'
    /// streams, random kills): the same seed, the same lockstep run.
    #[serde(default)]
    pub seed: u64,
    /// How the world runs (`[world]`).
    #[serde(default)]
    pub world: WorldConfig,
    /// How every robot plans (`[planner]`).
    #[serde(default)]
    pub planner: PlannerConfig,
    /// The robots (`[[robots]]`, one table each), 1 to 4096; robot ids are
    /// their order, from 0.
    pub robots: Vec<RobotSpec>,
    /// The obstacles (`[[obstacles]]`, one table each), at most 1024.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
}

/// How robots follow their planned points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Kinematics {
    /// Differential drive: turn toward the point, then drive, with bounded
    /// speed (`step_radius / dt`) and turn rate (`max_turn_rate`).
    #[default]
    Unicycle,
    /// The robot is at its planned point at the next tick.
    Point,
}

/// How the world runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// Seconds of simulated time per tick (> 0): a robot moves at most
    /// `step_radius` per tick, an obstacle `velocity × dt`.
    pub dt: f64,
    /// Ticks after which the run ends, whether or not every robot arrived
    /// (at least 1).
    pub max_ticks: u64,
    /// Metres (> 0): a robot within this of its goal has arrived.
    pub goal_tolerance: f64,
    /// How robots follow their planned points: `unicycle` or `point`.
    pub kinematics: Kinematics,
    /// Radians per second (> 0) a `unicycle` robot turns at most.
    pub max_turn_rate: f64,
    /// Robots go back and forth: one that reaches its goal turns round for
    /// its start, and so on until `max_ticks`. Its first arrival is its
    /// arrival. For long runs (`fleet soak`).
    pub shuttle: bool,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            dt: 1.0,
            max_ticks: 300,
            goal_tolerance: 0.1,
            kinematics: Kinematics::Unicycle,
            max_turn_rate: std::f64::consts::PI,
            shuttle: false,
        }
    }
}

/// Which decision the planner process makes each tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// The paper's: minimise the hybrid objective with EABC.
    #[default]
    Eabc,
    /// Optimal reciprocal collision avoidance (van den Berg et al.), the
    /// usual baseline for multi-robot local avoidance.
    Orca,
}

/// The hard safety layer of the EABC planner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Safety {
    /// The paper's planner as written: only the objective's penalties keep
    /// robots apart.
    None,
    /// Search only the robot's buffered Voronoi cell, cut by one half-plane
    /// per obstacle, so robots planning from the same snapshot cannot
    /// collide; plus deadlock breaking.
    #[default]
    Bvc,
}

/// Planner settings; the EABC values default to the paper's (SPEC §2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    /// The decision each planner makes: `eabc` (the paper's) or `orca` (the
    /// baseline).
    pub algorithm: Algorithm,
    /// EABC's safety layer: `bvc` (on) or `none` (the paper's planner
    /// exactly).
    pub safety: Safety,
    /// Metres (>= 0) of clearance the safety layer keeps beyond the bodies.
    pub safety_margin: f64,
    /// Seconds (> 0) ORCA looks ahead, for robots and obstacles.
    pub orca_time_horizon: f64,
    /// The objective's weights c1 (goal), c2 (obstacles), c3 (robots):
    /// non-negative, summing to 1.
    pub weights: [f64; 3],
    /// drobot, metres (> 0): the centre-to-centre distance the robot term
    /// keeps.
    pub robot_safety: f64,
    /// r, metres per tick (> 0): the radius of the disk a robot's next point
    /// lies in.
    pub step_radius: f64,
    /// EABC's initial population PS (between `min_population` and
    /// `max_population`).
    pub population: u32,
    /// EABC's smallest population PS_min (at least 2).
    pub min_population: u32,
    /// EABC's largest population PS_max.
    pub max_population: u32,
    /// EABC's generations G per step (at least 1).
    pub generations: u32,
    /// dm (>= 0): two bees are similar when their objectives differ by less
    /// than this fraction.
    pub similarity_threshold: f64,
    /// rm, metres (> 0): and when they lie closer than this.
    pub similarity_distance: f64,
    /// Deadlock breaking's knobs (`[planner.deadlock]`), for `safety = "bvc"`.
    pub deadlock: DeadlockConfig,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            algorithm: Algorithm::Eabc,
            // Not the paper's: with it the paper examples arrive as
            // without, and the circle swaps neither collide nor deadlock
            // (docs/benchmarks.md, the safety layer on and off).
            safety: Safety::Bvc,
            safety_margin: 0.01,
            // RVO2's own circle example uses 10 s; with 5 s ORCA freezes in
            // the 8-robot swap.
            orca_time_horizon: 10.0,
            weights: [0.5, 0.25, 0.25],
            robot_safety: 0.25,
            step_radius: 0.146,
            population: 10,
            min_population: 2,
            max_population: 20,
            generations: 20,
            similarity_threshold: 0.1,
            similarity_distance: 0.0292,
            deadlock: DeadlockConfig::default(),
        }
    }
}

impl PlannerConfig {
    /// The settings the world publishes to its planners for this
    /// `[planner]` table, with the run's seed, tick length and the time a
    /// robot takes to turn around (0 for point robots).
    pub fn settings(&self, seed: u64, dt: f64, turn_around: f64) -> PlannerSettings {
        let p = self;
        PlannerSettings {
            weights: p.weights,
            robot_safety: p.robot_safety,
            step_radius: p.step_radius,
            similarity_threshold: p.similarity_threshold,
            similarity_distance: p.similarity_distance,
            population: p.population,
            min_population: p.min_population,
            max_population: p.max_population,
            generations: p.generations,
            seed,
            dt,
            safety_margin: p.safety_margin,
            orca_time_horizon: p.orca_time_horizon,
            turn_around,
            algorithm: match p.algorithm {
                Algorithm::Eabc => PlannerAlgorithm::Eabc,
                Algorithm::Orca => PlannerAlgorithm::Orca,
            } as u32,
            safety: match p.safety {
                Safety::None => SafetyLayer::None,
                Safety::Bvc => SafetyLayer::Bvc,
            } as u32,
            deadlock: p.deadlock.settings(),
        }
    }
}

/// The largest magnitude a coordinate, length or speed of a scenario may
/// have (metres, m/s). The planners' geometry keeps its precision up to
/// here (a step of a few centimetres is still resolved to well under a
/// micrometre at 1e6 m); beyond it a robot's every plan would be refused.
pub const MAX_MAGNITUDE: f64 = 1e6;

impl ObstacleSpec {
    /// An obstacle standing still, of body `radius` and security radius
    /// `safety` (from its centre).
    pub fn standing(center: [f64; 2], radius: f64, safety: f64) -> Self {
        Self {
            center,
            radius,
            safety,
            velocity: [0.0, 0.0],
            waypoints: Vec::new(),
            speed: 0.0,
        }
    }
}

/// A value the schema accepts but a run cannot use.
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidField {
    /// The key, as a scenario file writes it: `robots[0].start`.
    pub field: String,
    /// What is wrong with its value.
    pub message: String,
    /// What to do about it.
    pub hint: String,
}

/// Deadlock breaking's knobs, `[planner.deadlock]`: the numbers of the
/// rules in `planner/src/deadlock/`, whose module doc says what each rule
/// does. The defaults are the ones the benchmark suite runs with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DeadlockConfig {
    /// Ticks over which progress is judged: a robot, or its detour, stalls
    /// over this many.
    pub window: u32,
    /// Stalled: progress below this fraction (0 to 1) of what full steps
    /// would make over the window.
    pub progress_fraction: f64,
    /// Ticks a first detour lasts.
    pub detour_ticks: u32,
    /// Degrees off the goal direction a detour heads (more than 0, at most
    /// 180).
    pub detour_degrees: f64,
    /// Ticks a robot wedged against another backs away.
    pub retreat_ticks: u32,
    /// Metres from the robot within which a body's surface (an obstacle's,
    /// an arrived robot's) decides a detour's side.
    pub body_range: f64,
    /// Ticks ahead within which a predicted contact with a moving robot is
    /// a conflict to give way in.
    pub conflict_horizon_ticks: f64,
    /// Two robots meet head-on when the cosine of the angle between their
    /// velocities is at most this (-1 to 1; the default is cos 135°,
    /// -1/√2, written as the cosine so that it is exact).
    pub head_on_cos: f64,
    /// Degrees off the goal direction a robot giving way aims at least.
    pub keep_right_degrees: f64,
    /// Degrees of each further turn while a crossing robot it gives way to
    /// is still in its way.
    pub keep_right_step_degrees: f64,
    /// Further turns, at most: 180 or fewer, and the whole turn within 180
    /// degrees (each is checked against the robots in sight every tick).
    pub keep_right_steps: u32,
    /// Step radii farther from its goal by which a crossing robot stands
    /// on; within that, both robots give way.
    pub priority_steps: f64,
    /// Rules turned off, e.g. `off = ["give_way"]` (`fleet suite
    /// --ablation` measures each one's worth this way).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub off: Vec<DeadlockRule>,
}

/// One of deadlock breaking's rules, or a part of one, that
/// `[planner.deadlock] off` can turn off (`planner/src/deadlock/` says what
/// each does).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum DeadlockRule {
    /// Stalled robots detour at all (rules 1 and 2).
    Detour,
    /// A detour ends early when the straight way opens.
    WayOpen,
    /// A wedged robot backs away (rule 2).
    BackAway,
    /// A detour's side is the one with fewer bodies ahead (rule 2).
    DetourSide,
    /// A robot in conflict ahead gives way (rule 3).
    GiveWay,
    /// Of two crossing robots, the one with farther to go stands on.
    StandOn,
    /// A moving obstacle barring one of two robots decides who stands on.
    Barred,
    /// Giving way to one crossing from the left passes behind it.
    PassBehind,
    /// Giving way turns further while still in the other's way.
    TurnFurther,
    /// Conflicts are judged on where the other heads, not only its velocity.
    GoalCourse,
    /// A plain way home aims past the standing obstacles ahead.
    Lookahead,
}

impl DeadlockRule {
    /// Every rule, in the order `fleet suite --ablation` reports them.
    pub const ALL: [Self; 11] = [
        Self::Detour,
        Self::WayOpen,
        Self::BackAway,
        Self::DetourSide,
        Self::GiveWay,
        Self::StandOn,
        Self::Barred,
        Self::PassBehind,
        Self::TurnFurther,
        Self::GoalCourse,
        Self::Lookahead,
    ];

    /// Its bit in [`DeadlockSettings::off`].
    pub fn bit(self) -> u32 {
        1 << self as u32
    }

    /// Its name in a scenario file.
    pub fn name(self) -> &'static str {
        match self {
            Self::Detour => "detour",
            Self::WayOpen => "way_open",
            Self::BackAway => "back_away",
            Self::DetourSide => "detour_side",
            Self::GiveWay => "give_way",
            Self::StandOn => "stand_on",
            Self::Barred => "barred",
            Self::PassBehind => "pass_behind",
            Self::TurnFurther => "turn_further",
            Self::GoalCourse => "goal_course",
            Self::Lookahead => "lookahead",
        }
    }
}

impl Default for DeadlockConfig {
    fn default() -> Self {
        Self {
            window: 3,
            progress_fraction: 0.4,
            detour_ticks: 4,
            detour_degrees: 60.0,
            retreat_ticks: 2,
            body_range: 1.0,
            conflict_horizon_ticks: 5.0,
            head_on_cos: -std::f64::consts::FRAC_1_SQRT_2,
            keep_right_degrees: 15.0,
            keep_right_step_degrees: 5.0,
            keep_right_steps: 6,
            priority_steps: 2.0,
            off: Vec::new(),
        }
    }
}

impl DeadlockConfig {
    /// These knobs as the world publishes them to its planners.
    pub fn settings(&self) -> DeadlockSettings {
        let d = self;
        DeadlockSettings {
            progress_fraction: d.progress_fraction,
            detour_degrees: d.detour_degrees,
            body_range: d.body_range,
            conflict_horizon_ticks: d.conflict_horizon_ticks,
            head_on_cos: d.head_on_cos,
            keep_right_degrees: d.keep_right_degrees,
            keep_right_step_degrees: d.keep_right_step_degrees,
            priority_steps: d.priority_steps,
            window: d.window,
            detour_ticks: d.detour_ticks,
            retreat_ticks: d.retreat_ticks,
            keep_right_steps: d.keep_right_steps,
            off: d.off.iter().fold(0, |bits, rule| bits | rule.bit()),
            _reserved: 0,
        }
    }
}

/// The most further turns giving way may take, [`DeadlockConfig::keep_right_steps`].
pub const MAX_KEEP_RIGHT_STEPS: u32 = 180;

impl DeadlockConfig {
    /// The checks of [`Scenario::validate`] for `[planner.deadlock]`; an
    /// error is (field, what is wrong, what to do).
    fn validate(&self) -> Result<(), InvalidField> {
        let bad = |key: &str, message: String, hint: &str| {
            Err(InvalidField {
                field: format!("planner.deadlock.{key}"),
                message,
                hint: hint.to_string(),
            })
        };
        let numbers = [
            ("progress_fraction", self.progress_fraction),
            ("detour_degrees", self.detour_degrees),
            ("body_range", self.body_range),
            ("conflict_horizon_ticks", self.conflict_horizon_ticks),
            ("head_on_cos", self.head_on_cos),
            ("keep_right_degrees", self.keep_right_degrees),
            ("keep_right_step_degrees", self.keep_right_step_degrees),
            ("priority_steps", self.priority_steps),
        ];
        if let Some((key, v)) = numbers.iter().find(|(_, v)| !v.is_finite()) {
            return bad(
                key,
                format!("{v} is not a finite number"),
                "write a finite number",
            );
        }
        let counts = [
            ("window", self.window),
            ("detour_ticks", self.detour_ticks),
            ("retreat_ticks", self.retreat_ticks),
        ];
        if let Some((key, _)) = counts.iter().find(|(_, n)| *n == 0) {
            return bad(
                key,
                "must be at least 1".into(),
                "use a tick count of 1 or more",
            );
        }
        let non_negative = [
            ("body_range", self.body_range),
            ("conflict_horizon_ticks", self.conflict_horizon_ticks),
            ("keep_right_degrees", self.keep_right_degrees),
            ("keep_right_step_degrees", self.keep_right_step_degrees),
            ("priority_steps", self.priority_steps),
        ];
        if let Some((key, v)) = non_negative.iter().find(|(_, v)| *v < 0.0) {
            return bad(
                key,
                format!("must not be negative, got {v}"),
                "use a value >= 0",
            );
        }
        if !(self.progress_fraction > 0.0 && self.progress_fraction <= 1.0) {
            return bad(
                "progress_fraction",
                format!("must lie in (0, 1], got {}", self.progress_fraction),
                "the default is 0.4",
            );
        }
        if !(self.detour_degrees > 0.0 && self.detour_degrees <= 180.0) {
            return bad(
                "detour_degrees",
                format!("must lie in (0, 180], got {}", self.detour_degrees),
                "the default is 60",
            );
        }
        if !(-1.0..=1.0).contains(&self.head_on_cos) {
            return bad(
                "head_on_cos",
                format!("a cosine lies in [-1, 1], got {}", self.head_on_cos),
                "the default is -0.7071067811865476 (cos 135°)",
            );
        }
        if self.keep_right_steps > MAX_KEEP_RIGHT_STEPS {
            return bad(
                "keep_right_steps",
                format!(
                    "{} further turns, more than {MAX_KEEP_RIGHT_STEPS}",
                    self.keep_right_steps
                ),
                "use fewer, larger steps (the default is 6 of 5 degrees)",
            );
        }
        let most = self.keep_right_degrees
            + f64::from(self.keep_right_steps) * self.keep_right_step_degrees;
        if most > 180.0 {
            return bad(
                "keep_right_steps",
                format!(
                    "{} degrees and {} steps of {} turn {most} degrees, more than 180",
                    self.keep_right_degrees, self.keep_right_steps, self.keep_right_step_degrees
                ),
                "use fewer or smaller steps (the default turns 15 to 45 degrees)",
            );
        }
        Ok(())
    }
}

/// One robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Where it starts, [x, y] in metres.
    pub start: [f64; 2],
    /// Where it drives to, [x, y] in metres.
    pub goal: [f64; 2],
    /// Radians: the way it faces at the start (0 is +x).
    #[serde(default)]
    pub heading: f64,
    /// Metres (> 0): its body's radius.
    #[serde(default = "default_robot_radius")]
    pub radius: f64,
}

fn default_robot_radius() -> f64 {
    0.1
}

impl RobotSpec {
    /// A robot of the default body radius, facing east.
    pub fn new(start: [f64; 2], goal: [f64; 2]) -> Self {
        Self {
            start,
            goal,
            heading: 0.0,
            radius: default_robot_radius(),
        }
    }
}

/// One obstacle, standing or moving.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Where it is at tick 0, [x, y] in metres.
    pub center: [f64; 2],
    /// Metres (> 0): its body's radius.
    pub radius: f64,
    /// dobs, metres (>= `radius`): from its centre to the security circle
    /// the objective keeps robots out of.
    pub safety: f64,
    /// [vx, vy] in m/s, for an obstacle moving in a straight line.
    #[serde(default)]
    pub velocity: [f64; 2],
    /// [[x, y], ...] in metres: points it visits in turn at `speed`, from
    /// `center` to the first and after the last back to the first; instead
    /// of `velocity`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub waypoints: Vec<[f64; 2]>,
    /// m/s (> 0 with `waypoints`) along the waypoints.
    #[serde(default)]
    pub speed: f64,
}

/// A scenario that could not be used, located as precisely as possible.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The file path, or `builtin:<name>`.
    pub origin: String,
    pub line: Option<usize>,
    /// Dotted path of the offending field, e.g. `robots[2].radius`.
    pub field: Option<String>,
    pub message: String,
    /// What to do about it.
    pub hint: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.origin)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        write!(f, ": ")?;
        if let Some(field) = &self.field {
            write!(f, "`{field}`: ")?;
        }
        write!(f, "{}", self.message)?;
        if !self.hint.is_empty() {
            write!(f, "\n  hint: {}", self.hint)?;
        }
        Ok(())
    }
}

impl std::error::Error for ScenarioError {}

/// The scenarios compiled into every binary, so they run with no file.
pub const BUILTIN: &[(&str, &str)] = &[
    ("paper-1", include_str!("../../scenarios/paper-1.toml")),
    ("paper-2", include_str!("../../scenarios/paper-2.toml")),
    ("paper-3", include_str!("../../scenarios/paper-3.toml")),
    ("paper-4", include_str!("../../scenarios/paper-4.toml")),
    ("crowd-20", include_str!("../../scenarios/crowd-20.toml")),
    (
        "converging-5",
        include_str!("../../scenarios/converging-5.toml"),
    ),
    // Large fleets, generated with the benchmark scenarios.
    (
        "circle-256",
        include_str!("../../scenarios/bench/circle-256.toml"),
    ),
    (
        "circle-512",
        include_str!("../../scenarios/bench/circle-512.toml"),
    ),
    (
        "warehouse-1024",
        include_str!("../../scenarios/bench/warehouse-1024.toml"),
    ),
];

/// The text of a built-in scenario.
pub fn builtin(name: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

impl Scenario {
    /// Loads `spec`: an existing file path, else a built-in name.
    pub fn load(spec: &str) -> Result<Self, ScenarioError> {
        let path = Path::new(spec);
        // A file is read; a built-in name is the built-in even where a
        // directory of that name (a run directory `paper-4/`, say) exists.
        let builtin_text = builtin(spec);
        if path.is_file() || (path.exists() && builtin_text.is_none()) {
            let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
                origin: spec.to_string(),
                line: None,
                field: None,
                message: format!("cannot read the file: {e}"),
                hint: String::new(),
            })?;
            return Self::parse(&text, spec);
        }
        match builtin_text {
            Some(text) => Self::parse(text, &format!("builtin:{spec}")),
            None => Err(ScenarioError {
                origin: spec.to_string(),
                line: None,
                field: None,
                message: "no such file and no built-in scenario of that name".into(),
                hint: format!(
                    "give a path to a .toml file, or one of: {}",
                    BUILTIN
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            }),
        }
    }

    /// Parses and validates scenario text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        // serde_path_to_error names the field (`robots[0].start[1]`) that
        // toml's own message leaves out for type errors.
        let toml_error = |e: toml::de::Error, path: String| ScenarioError {
            origin: origin.to_string(),
            line: e.span().map(|s| line_of_offset(text, s.start)),
            field: (!path.is_empty() && path != ".").then_some(path),
            message: e.message().trim().to_string(),
            hint: "docs/reference/scenario.md has every key, its type and default".into(),
        };
        let deserializer =
            toml::Deserializer::parse(text).map_err(|e| toml_error(e, String::new()))?;
        let scenario: Scenario = serde_path_to_error::deserialize(deserializer).map_err(|e| {
            let path = e.path().to_string();
            toml_error(e.into_inner(), path)
        })?;
        scenario.validate().map_err(|bad| ScenarioError {
            origin: origin.to_string(),
            line: locate_field(text, &bad.field),
            field: Some(bad.field),
            message: bad.message,
            hint: bad.hint,
        })?;
        Ok(scenario)
    }

    /// The scenario as TOML, for the run directory.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// Semantic checks: the first field the scenario cannot use.
    fn validate(&self) -> Result<(), InvalidField> {
        let bad = |field: String, message: String, hint: &str| {
            Err(InvalidField {
                field,
                message,
                hint: hint.to_string(),
            })
        };
        let mut numbers: Vec<(String, f64)> = vec![
            ("world.dt".into(), self.world.dt),
            ("world.max_turn_rate".into(), self.world.max_turn_rate),
            (
                "planner.orca_time_horizon".into(),
                self.planner.orca_time_horizon,
            ),
            (
                "planner.similarity_threshold".into(),
                self.planner.similarity_threshold,
            ),
            (
                "planner.similarity_distance".into(),
                self.planner.similarity_distance,
            ),
        ];
        for (i, w) in self.planner.weights.iter().enumerate() {
            numbers.push((format!("planner.weights[{i}]"), *w));
        }
        // Lengths, coordinates and speeds: besides finite, within
        // MAX_MAGNITUDE.
        let mut lengths: Vec<(String, f64)> = vec![
            ("world.goal_tolerance".into(), self.world.goal_tolerance),
            ("planner.robot_safety".into(), self.planner.robot_safety),
            ("planner.step_radius".into(), self.planner.step_radius),
            ("planner.safety_margin".into(), self.planner.safety_margin),
        ];
        let pair = |field: String, p: [f64; 2]| [(field.clone(), p[0]), (field, p[1])];
        for (i, r) in self.robots.iter().enumerate() {
            numbers.push((format!("robots[{i}].heading"), r.heading));
            lengths.extend(pair(format!("robots[{i}].start"), r.start));
            lengths.extend(pair(format!("robots[{i}].goal"), r.goal));
            lengths.push((format!("robots[{i}].radius"), r.radius));
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            lengths.extend(pair(format!("obstacles[{i}].center"), o.center));
            lengths.push((format!("obstacles[{i}].radius"), o.radius));
            lengths.push((format!("obstacles[{i}].safety"), o.safety));
            lengths.extend(pair(format!("obstacles[{i}].velocity"), o.velocity));
            lengths.push((format!("obstacles[{i}].speed"), o.speed));
            for w in &o.waypoints {
                lengths.extend(pair(format!("obstacles[{i}].waypoints"), *w));
            }
        }
        if let Some((field, v)) = numbers.iter().chain(&lengths).find(|(_, v)| !v.is_finite()) {
            return bad(
                field.clone(),
                format!("{v} is not a finite number"),
                "write a finite number",
            );
        }
        if let Some((field, v)) = lengths.iter().find(|(_, v)| v.abs() > MAX_MAGNITUDE) {
            return bad(
                field.clone(),
                format!("{v} is beyond the {MAX_MAGNITUDE:e} (m or m/s) a scenario may hold"),
                "the planners keep their precision within 1e6 m of the origin and 1e6 m/s; \
                 move the scenario nearer the origin",
            );
        }
        let positive = [
            ("world.dt", self.world.dt),
            ("world.goal_tolerance", self.world.goal_tolerance),
            ("world.max_turn_rate", self.world.max_turn_rate),
            ("planner.robot_safety", self.planner.robot_safety),
            ("planner.step_radius", self.planner.step_radius),
            (
                "planner.similarity_distance",
                self.planner.similarity_distance,
            ),
            ("planner.orca_time_horizon", self.planner.orca_time_horizon),
        ];
        for (field, v) in positive {
            if v <= 0.0 {
                return bad(
                    field.into(),
                    format!("must be greater than 0, got {v}"),
                    "use a positive value",
                );
            }
        }
        if self.world.max_ticks == 0 {
            return bad(
                "world.max_ticks".into(),
                "must be at least 1".into(),
                "use a positive tick count",
            );
        }
        let p = &self.planner;
        if p.safety_margin < 0.0 {
            return bad(
                "planner.safety_margin".into(),
                format!("must not be negative, got {}", p.safety_margin),
                "use a clearance in metres, e.g. 0.01",
            );
        }
        if p.similarity_threshold < 0.0 {
            return bad(
                "planner.similarity_threshold".into(),
                "must not be negative".into(),
                "use a value >= 0 (paper: 0.1)",
            );
        }
        if p.min_population < 2 || p.min_population > p.max_population {
            return bad(
                "planner.min_population".into(),
                format!(
                    "needs 2 <= min_population <= max_population, got {} and {}",
                    p.min_population, p.max_population
                ),
                "the paper uses 2 and 20",
            );
        }
        if p.population < p.min_population || p.population > p.max_population {
            return bad(
                "planner.population".into(),
                format!(
                    "must lie in [min_population, max_population] = [{}, {}], got {}",
                    p.min_population, p.max_population, p.population
                ),
                "the paper uses 10",
            );
        }
        if p.generations == 0 {
            return bad(
                "planner.generations".into(),
                "must be at least 1".into(),
                "the paper uses 20",
            );
        }
        for (i, w) in p.weights.iter().enumerate() {
            if *w < 0.0 {
                return bad(
                    format!("planner.weights[{i}]"),
                    format!("c{} = {w} is negative", i + 1),
                    "weights are non-negative and sum to 1",
                );
            }
        }
        let sum: f64 = p.weights.iter().sum();
        if (sum - 1.0).abs() > 1e-6 {
            return bad(
                "planner.weights".into(),
                format!(
                    "c1 + c2 + c3 = {} + {} + {} = {sum}, not 1",
                    p.weights[0], p.weights[1], p.weights[2]
                ),
                "scale the weights so they sum to 1",
            );
        }
        p.deadlock.validate()?;
        if self.robots.is_empty() {
            return bad(
                "robots".into(),
                "the scenario has no robots".into(),
                "add at least one [[robots]] table",
            );
        }
        if self.robots.len() > MAX_ROBOTS {
            return bad(
                "robots".into(),
                format!(
                    "{} robots, the fleet supports at most {MAX_ROBOTS}",
                    self.robots.len()
                ),
                "split the scenario",
            );
        }
        if self.obstacles.len() > MAX_OBSTACLES {
            return bad(
                "obstacles".into(),
                format!(
                    "{} obstacles, at most {MAX_OBSTACLES} are supported",
                    self.obstacles.len()
                ),
                "merge or drop obstacles",
            );
        }
        for (i, r) in self.robots.iter().enumerate() {
            if r.radius <= 0.0 {
                return bad(
                    format!("robots[{i}].radius"),
                    format!("must be greater than 0, got {}", r.radius),
                    "use a positive body radius",
                );
            }
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            if o.radius <= 0.0 {
                return bad(
                    format!("obstacles[{i}].radius"),
                    format!("must be greater than 0, got {}", o.radius),
                    "use a positive body radius",
                );
            }
            if !o.waypoints.is_empty() && o.velocity != [0.0, 0.0] {
                return bad(
                    format!("obstacles[{i}].waypoints"),
                    "an obstacle has either `velocity` or `waypoints`, not both".into(),
                    "drop `velocity` and give `speed` for the waypoints",
                );
            }
            if !o.waypoints.is_empty() && o.speed <= 0.0 {
                return bad(
                    format!("obstacles[{i}].speed"),
                    format!("waypoints need a speed greater than 0, got {}", o.speed),
                    "give `speed` in m/s",
                );
            }
            if o.safety < o.radius {
                return bad(
                    format!("obstacles[{i}].safety"),
                    format!(
                        "security radius {} is smaller than the body radius {}",
                        o.safety, o.radius
                    ),
                    "safety is measured from the centre and must enclose the body",
                );
            }
        }
        let dist =
            |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        for (i, a) in self.robots.iter().enumerate() {
            for (j, b) in self.robots.iter().enumerate().skip(i + 1) {
                let d = dist(a.start, b.start);
                if d < a.radius + b.radius {
                    return bad(format!("robots[{j}].start"),
                        format!("robot {j} starts {d:.3} m from robot {i}, closer than their radii allow ({:.3} m)", a.radius + b.radius),
                        "move the start apart");
                }
                let g = dist(a.goal, b.goal);
                if g < a.radius + b.radius {
                    return bad(format!("robots[{j}].goal"),
                        format!("robot {j}'s goal is {g:.3} m from robot {i}'s, closer than their radii allow ({:.3} m): both cannot arrive", a.radius + b.radius),
                        "move the goals apart");
                }
            }
            for (k, o) in self.obstacles.iter().enumerate() {
                let d = dist(a.start, o.center);
                if d < a.radius + o.radius {
                    return bad(format!("robots[{i}].start"),
                        format!("robot {i} starts overlapping obstacle {k} ({d:.3} m apart, bodies need {:.3} m)", a.radius + o.radius),
                        "move the start or the obstacle");
                }
                if dist(a.goal, o.center) < o.radius {
                    return bad(
                        format!("robots[{i}].goal"),
                        format!("robot {i}'s goal lies inside obstacle {k}'s body"),
                        "move the goal out of the obstacle",
                    );
                }
            }
        }
        Ok(())
    }
}

fn line_of_offset(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Finds the line of a dotted field path such as `robots[2].radius` or
/// `planner.weights[1]` in the scenario text. Handles the layout scenario
/// files use (table headers and `key = value` lines); returns `None` when
/// the field is not written out (a default), which the message then says.
fn locate_field(text: &str, field: &str) -> Option<usize> {
    // The last part is the key, the rest the table: `planner.deadlock.window`.
    let (first, key) = match field.rsplit_once('.') {
        Some((table, key)) => (table, Some(key)),
        None => (field, None),
    };
    let (table, index) = match first.split_once('[') {
        Some((t, rest)) => (t, rest.trim_end_matches(']').parse::<usize>().ok()),
        None => (first, None),
    };
    let strip_index = |k: &str| k.split('[').next().unwrap_or(k).to_string();
    let (table, key) = match key {
        Some(k) => (table.to_string(), Some(strip_index(k))),
        // A top-level key or an array of tables named alone.
        None => (String::new(), Some(table.to_string())),
    };
    let mut current = String::new();
    let mut seen = 0usize;
    let mut in_target = table.is_empty();
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if let Some(name) = line.strip_prefix("[[").and_then(|l| l.split("]]").next()) {
            current = name.trim().to_string();
            if current == table {
                in_target = index.is_none_or(|i| i == seen);
                seen += 1;
            } else {
                in_target = false;
            }
            if key.as_deref() == Some(current.as_str()) && table.is_empty() {
                return Some(n + 1);
            }
            continue;
        }
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.split(']').next()) {
            current = name.trim().to_string();
            in_target = current == table;
            continue;
        }
        if in_target && (!table.is_empty() || current.is_empty()) {
            if let Some(k) = &key {
                let lhs = line.split('=').next().unwrap_or("").trim();
                if line.contains('=') && lhs == k {
                    return Some(n + 1);
                }
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "name = \"t\"\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\n";

    fn err(text: &str) -> ScenarioError {
        Scenario::parse(text, "t.toml").unwrap_err()
    }

    #[test]
    fn every_builtin_parses() {
        for (name, text) in BUILTIN {
            let s = Scenario::parse(text, name).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(&s.name, name);
        }
    }

    #[test]
    fn defaults_are_the_papers() {
        let s = Scenario::parse(MINIMAL, "t.toml").unwrap();
        assert_eq!(s.planner.population, 10);
        assert_eq!(s.planner.generations, 20);
        assert_eq!(s.planner.step_radius, 0.146);
        assert_eq!(s.robots[0].radius, 0.1);
        assert_eq!(s.seed, 0);
        // Not the paper's: chosen by measurement (see PlannerConfig::default).
        assert_eq!(s.planner.safety, Safety::Bvc);
        assert_eq!(s.planner.algorithm, Algorithm::Eabc);
    }

    #[test]
    fn unknown_key_names_the_line() {
        let e = err(&format!("{MINIMAL}speed = 3\n"));
        assert_eq!(e.line, Some(5), "{e}");
        assert!(e.message.contains("unknown field"), "{e}");
    }

    #[test]
    fn wrong_type_names_the_line_and_field() {
        let e = err("name = \"t\"\n[world]\ndt = \"fast\"\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\n");
        assert_eq!(e.line, Some(3), "{e}");
        assert_eq!(e.field.as_deref(), Some("world.dt"), "{e}");
        let e = err("name = \"t\"\n[[robots]]\nstart = [0.0, \"a\"]\ngoal = [1.0, 1.0]\n");
        assert_eq!(e.field.as_deref(), Some("robots[0].start[1]"), "{e}");
    }

    #[test]
    fn non_finite_numbers_are_refused() {
        let e = err(&format!("{MINIMAL}radius = nan\n"));
        assert_eq!(e.field.as_deref(), Some("robots[0].radius"));
        assert_eq!(e.line, Some(5));
        let e = err(
            "name = \"t\"\n[world]\ndt = inf\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\n",
        );
        assert_eq!(e.field.as_deref(), Some("world.dt"));
    }

    /// Coordinates, lengths and speeds beyond the planners' precision are
    /// refused up front, each component on its own (1e308 + 0 is finite).
    #[test]
    fn far_coordinates_lengths_and_speeds_are_refused() {
        let e = err("name = \"t\"\n[[robots]]\nstart = [1e308, 0.0]\ngoal = [1.0, 1.0]\n");
        assert_eq!(e.field.as_deref(), Some("robots[0].start"), "{e}");
        assert_eq!(e.line, Some(3), "{e}");
        assert!(e.message.contains("1e6"), "{e}");
        let e = err(&format!(
            "{MINIMAL}[[obstacles]]\ncenter = [3.0, 3.0]\nradius = 0.1\nsafety = 0.2\nvelocity = [0.0, -2e6]\n"
        ));
        assert_eq!(e.field.as_deref(), Some("obstacles[0].velocity"), "{e}");
        let e = err("name = \"t\"\n[planner]\nstep_radius = 1e7\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\n");
        assert_eq!(e.field.as_deref(), Some("planner.step_radius"), "{e}");
        let edge = "name = \"t\"\n[[robots]]\nstart = [1e6, -1e6]\ngoal = [999999.0, -1e6]\n";
        assert!(
            Scenario::parse(edge, "t.toml").is_ok(),
            "1e6 itself is allowed"
        );
    }

    /// A directory given as a scenario is an error that says why (a
    /// directory named like a built-in does not hide it: tests/e2e/validate.rs).
    #[test]
    fn a_directory_is_no_scenario() {
        let dir = tempfile::tempdir().unwrap();
        let e = Scenario::load(&dir.path().display().to_string()).unwrap_err();
        assert!(e.message.contains("cannot read"), "{e}");
    }

    #[test]
    fn non_positive_sizes_are_refused() {
        let e = err("name = \"t\"\n[planner]\nstep_radius = 0.0\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\n");
        assert_eq!(e.field.as_deref(), Some("planner.step_radius"));
        assert_eq!(e.line, Some(3));
        let e = err(&format!("{MINIMAL}radius = -0.1\n"));
        assert_eq!(e.field.as_deref(), Some("robots[0].radius"));
    }

    #[test]
    fn weights_must_be_non_negative_and_sum_to_one() {
        let e = err("name = \"t\"\n[planner]\nweights = [0.5, 0.6, 0.0]\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\n");
        assert_eq!(e.field.as_deref(), Some("planner.weights"));
        assert!(e.message.contains("1.1"), "{e}");
        assert_eq!(e.line, Some(3));
        let e = err("name = \"t\"\n[planner]\nweights = [1.5, -0.5, 0.0]\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\n");
        assert_eq!(e.field.as_deref(), Some("planner.weights[1]"));
    }

    #[test]
    fn robot_count_is_bounded() {
        assert_eq!(
            err("name = \"t\"\nrobots = []\n").field.as_deref(),
            Some("robots")
        );
        let mut many = String::from("name = \"t\"\n");
        for i in 0..=MAX_ROBOTS {
            many += &format!("[[robots]]\nstart = [{i}.0, 0.0]\ngoal = [{i}.0, 5.0]\n");
        }
        assert!(err(&many).message.contains("at most"));
    }

    #[test]
    fn overlaps_are_refused_with_the_robot_named() {
        let two = "name = \"t\"\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\n[[robots]]\nstart = [0.1, 0.0]\ngoal = [2.0, 2.0]\n";
        let e = err(two);
        assert_eq!(e.field.as_deref(), Some("robots[1].start"));
        assert_eq!(e.line, Some(6));
        let obstacle =
            format!("{MINIMAL}[[obstacles]]\ncenter = [0.05, 0.0]\nradius = 0.1\nsafety = 0.2\n");
        assert_eq!(err(&obstacle).field.as_deref(), Some("robots[0].start"));
        let goal_inside =
            format!("{MINIMAL}[[obstacles]]\ncenter = [1.0, 1.0]\nradius = 0.2\nsafety = 0.3\n");
        assert_eq!(err(&goal_inside).field.as_deref(), Some("robots[0].goal"));
        let same_goal = "name = \"t\"\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\n[[robots]]\nstart = [3.0, 0.0]\ngoal = [1.05, 1.0]\n";
        assert_eq!(err(same_goal).field.as_deref(), Some("robots[1].goal"));
    }

    #[test]
    fn deadlock_knobs_default_and_parse() {
        let s = Scenario::parse(MINIMAL, "t.toml").unwrap();
        assert_eq!(s.planner.deadlock, DeadlockConfig::default());
        // paper-2.toml writes every key out, with the default values.
        let s = Scenario::parse(builtin("paper-2").unwrap(), "paper-2").unwrap();
        assert_eq!(s.planner.deadlock, DeadlockConfig::default());
        let text = format!("{MINIMAL}[planner.deadlock]\nwindow = 4\nhead_on_cos = -0.5\n");
        let s = Scenario::parse(&text, "t.toml").unwrap();
        assert_eq!(s.planner.deadlock.window, 4);
        assert_eq!(s.planner.deadlock.head_on_cos, -0.5);
        assert_eq!(s.planner.deadlock.detour_ticks, 4);
        assert_eq!(Scenario::parse(&s.to_toml(), "again").unwrap(), s);
        let e = err(&format!("{MINIMAL}[planner.deadlock]\nwindows = 4\n"));
        assert!(e.message.contains("unknown field"), "{e}");
        assert_eq!(e.line, Some(6), "{e}");
    }

    #[test]
    fn bad_deadlock_knobs_name_the_field_and_line() {
        for (line, key) in [
            ("window = 0", "window"),
            ("progress_fraction = 0.0", "progress_fraction"),
            ("progress_fraction = 1.5", "progress_fraction"),
            ("detour_ticks = 0", "detour_ticks"),
            ("detour_degrees = 0.0", "detour_degrees"),
            ("detour_degrees = 181.0", "detour_degrees"),
            ("retreat_ticks = 0", "retreat_ticks"),
            ("body_range = nan", "body_range"),
            ("conflict_horizon_ticks = -5.0", "conflict_horizon_ticks"),
            ("head_on_cos = -1.5", "head_on_cos"),
            ("keep_right_degrees = -15.0", "keep_right_degrees"),
            ("keep_right_step_degrees = inf", "keep_right_step_degrees"),
            ("keep_right_steps = 34", "keep_right_steps"),
            (
                "keep_right_steps = 181\nkeep_right_step_degrees = 0.0",
                "keep_right_steps",
            ),
            ("priority_steps = -2.0", "priority_steps"),
        ] {
            let e = err(&format!("{MINIMAL}[planner.deadlock]\n{line}\n"));
            let field = format!("planner.deadlock.{key}");
            assert_eq!(e.field.as_deref(), Some(field.as_str()), "{line}: {e}");
            assert_eq!(e.line, Some(6), "{line}: {e}");
        }
    }

    #[test]
    fn round_trips_through_toml() {
        let s = Scenario::parse(builtin("paper-4").unwrap(), "p4").unwrap();
        assert_eq!(Scenario::parse(&s.to_toml(), "again").unwrap(), s);
    }
}
