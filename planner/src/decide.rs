//! One robot's decision at one tick, from the world's snapshot alone: no
//! iceoryx2, no clock, no I/O. The planner process hands it the snapshot
//! read in place in shared memory; tests hand it one built by hand.
//!
//! The decision is the paper's EABC step (on the plain step disk, or inside
//! the safety layer's region with deadlock breaking, `safety = "bvc"`) or
//! one ORCA step. The only state kept between ticks is deadlock breaking's
//! history and scratch buffers (so the tick path does not allocate).

use crate::deadlock::{
    self, DeadlockBreaker, DeadlockInputs, DeadlockParams, MovingBody, MovingRobot,
};
use crate::lookahead::{self, Lookahead};
use crate::make_way::{self, MakeWay, Patience};
use crate::objective::{self, can_contribute, ObstacleTerm, PlanningObjective, Terms, Weights};
use crate::orca::{self, orca_step, OrcaNeighbour, OrcaRequest};
use crate::safety::{self, Body, SafeRegion, SafetyInputs};
use crate::sight::{Extents, Sight};
use crate::step::{plan_step_in, straight_step, OwnedStep, StepScratch};
use crate::{EabcParams, StepRequest};
use nalgebra::Vector2;
use shared::grid::GridError;
use shared::scenario::DeadlockRule;
use shared::seed::step_seed;
use shared::{
    ObstacleState, PlannerAlgorithm, PlannerSettings, RobotState, RobotStatus, SafetyLayer,
    WorldView,
};
use tracing::trace;

/// How the robot decides, from the settings on the wire.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// The paper's EABC step, on the plain disk or the safe region.
    Eabc {
        safe: bool,
    },
    Orca,
}

impl Method {
    /// Every method, each with an algorithm and a safety layer on the wire
    /// that name it ([`Method::of`]; ORCA with the layer, as the suite runs
    /// it): what tests run each method with.
    pub const ALL: [(PlannerAlgorithm, SafetyLayer, Method); 3] = [
        (
            PlannerAlgorithm::Eabc,
            SafetyLayer::None,
            Method::Eabc { safe: false },
        ),
        (
            PlannerAlgorithm::Eabc,
            SafetyLayer::Bvc,
            Method::Eabc { safe: true },
        ),
        (PlannerAlgorithm::Orca, SafetyLayer::Bvc, Method::Orca),
    ];

    /// The method the settings name; None for a value this build does not
    /// know (a sample not to be trusted).
    pub fn of(settings: &PlannerSettings) -> Option<Self> {
        Some(match PlannerAlgorithm::from_wire(settings.algorithm)? {
            PlannerAlgorithm::Eabc => Self::Eabc {
                safe: SafetyLayer::from_wire(settings.safety)? == SafetyLayer::Bvc,
            },
            PlannerAlgorithm::Orca => Self::Orca,
        })
    }
}

/// What the robot sees at one tick.
#[derive(Clone, Copy, Debug)]
pub struct Snapshot<'a> {
    pub tick: u64,
    pub settings: &'a PlannerSettings,
    /// Every robot, this one included (by id).
    pub robots: &'a [RobotState],
    pub obstacles: &'a [ObstacleState],
    /// The world's grids of these robots and obstacles: with them only the
    /// bodies near enough to matter are read; without, all of them.
    pub index: Option<&'a WorldView<'a>>,
}

/// The robots and obstacles, by index and in index order, that can matter
/// to this tick's decision: found through the grids, as far as the
/// modules that decide can see (each says how far, see [`crate::sight`]).
/// Every module still filters them exactly as it would filter all, and in
/// the same order, so the decision is the same to the bit as from a full
/// scan.
#[derive(Default)]
struct Near {
    robots: Vec<u32>,
    obstacles: Vec<u32>,
}

impl Near {
    fn gather(
        &mut self,
        method: Method,
        snapshot: &Snapshot,
        me: &RobotState,
    ) -> Result<(), GridError> {
        self.robots.clear();
        self.obstacles.clear();
        let Some(view) = snapshot.index else {
            self.robots.extend(0..snapshot.robots.len() as u32);
            self.obstacles.extend(0..snapshot.obstacles.len() as u32);
            return Ok(());
        };
        // A body that the world could not bound makes its extents, and so
        // the sight, infinite: then the grids give every body.
        let sight = Self::sight(method, snapshot.settings, me, &view.header.extents);
        // Rounding in the grid's own arithmetic is covered by a hair more.
        let slack = |reach: f64| reach * (1.0 + 1e-9) + 1e-9;
        view.robots_near(me.position, slack(sight.robots), &mut self.robots)?;
        view.obstacles_near(me.position, slack(sight.obstacles), &mut self.obstacles)
    }

    /// How far a robot's and an obstacle's centre can lie from this robot
    /// and still matter to `method`: as far as any module it runs sees.
    fn sight(method: Method, s: &PlannerSettings, me: &RobotState, e: &Extents) -> Sight {
        let (r, radius, margin) = (s.step_radius, me.radius, s.safety_margin);
        let objective = objective::sight(r, s.robot_safety, e);
        match method {
            Method::Eabc { safe: false } => objective,
            Method::Eabc { safe: true } => objective
                .or(safety::sight(r, radius, margin, s.dt, s.turn_around, e))
                .or(deadlock::sight(
                    &DeadlockParams::from(s),
                    r,
                    s.dt,
                    radius,
                    margin,
                    safety::obstacle_horizon(s.dt, s.turn_around),
                    e,
                ))
                .or(lookahead::sight(e)),
            Method::Orca => {
                objective.or(orca::sight(r, s.dt, s.orca_time_horizon, radius, margin, e))
            }
        }
    }

    fn robots<'s>(&'s self, snapshot: &Snapshot<'s>) -> impl Iterator<Item = &'s RobotState> + 's {
        let all = snapshot.robots;
        self.robots.iter().map(move |&i| &all[i as usize])
    }

    fn obstacles<'s>(
        &'s self,
        snapshot: &Snapshot<'s>,
    ) -> impl Iterator<Item = &'s ObstacleState> + 's {
        let all = snapshot.obstacles;
        self.obstacles.iter().map(move |&i| &all[i as usize])
    }
}

/// The decision: the next reference point, the paper's objective terms at
/// it (towards the real goal, whatever sub-goal deadlock breaking chose),
/// and the objective evaluations it took.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    pub target: Vector2<f64>,
    pub terms: Terms,
    pub evaluations: u64,
    /// The arrived robot this robot asks to make way ([`make_way`]).
    pub asks_way_of: Option<u32>,
}

/// A robot's decision maker: deadlock breaking's history and the buffers
/// each tick fills.
#[derive(Default)]
pub struct Decider {
    /// The others' positions and the obstacles the paper's objective can
    /// feel from this step disk.
    others: Vec<Vector2<f64>>,
    obstacles: Vec<ObstacleTerm>,
    /// The safety layer's view: robots close enough to cut the cell, and
    /// every obstacle and arrived robot (standing bodies; the layer drops
    /// cuts that miss the disk itself).
    robot_bodies: Vec<Body>,
    obstacle_bodies: Vec<Body>,
    /// Deadlock breaking's view: robots not arrived, each on two courses
    /// (see [`deadlock::courses`]; a held one, velocity 0, is a standing
    /// conflict; one whose planner is lost only on its velocity),
    /// and the bodies (obstacles, arrived robots) that decide a detour's
    /// side.
    moving_robots: Vec<MovingRobot>,
    side_bodies: Vec<MovingBody>,
    /// The arrived robots near, by id: the ones this robot may ask to make
    /// way.
    parked: Vec<(u32, MovingBody)>,
    make_way: MakeWay,
    patience: Patience,
    neighbours: Vec<OrcaNeighbour>,
    deadlock: DeadlockBreaker,
    lookahead: Lookahead,
    near: Near,
    /// The safety layer's region of this tick, rebuilt in place.
    region: SafeRegion,
    /// EABC's buffers, and the objective a plan reports, kept between
    /// ticks.
    scratch: StepScratch,
    report: PlanningObjective,
    /// Whether the lists have been given room for the whole fleet.
    reserved: bool,
    /// `None`: steps are not recorded. `Some(step)`: they are (see
    /// [`Decider::keep_steps`]), with the last EABC step's problem if the
    /// last decision was one and it has not been taken.
    kept: Option<Option<OwnedStep>>,
}

fn vector(v: [f64; 2]) -> Vector2<f64> {
    Vector2::new(v[0], v[1])
}

impl Decider {
    /// From now on, keep a copy of each EABC step's problem, to be taken
    /// with [`Decider::take_step`] (for `fleet gap`; a planner process
    /// keeps none, so its tick path does not allocate).
    pub fn keep_steps(&mut self) {
        self.kept.get_or_insert(None);
    }

    /// The last decision's EABC step, when steps are kept and the decision
    /// was an EABC step not taken yet.
    pub fn take_step(&mut self) -> Option<OwnedStep> {
        self.kept.as_mut().and_then(Option::take)
    }

    /// Decides robot `me`'s next point (`me` is one of `snapshot.robots`).
    /// Fails only on a snapshot whose grid cannot be read.
    pub fn decide(
        &mut self,
        method: Method,
        snapshot: &Snapshot,
        me: &RobotState,
    ) -> Result<Decision, GridError> {
        if let Some(kept) = &mut self.kept {
            *kept = None;
        }
        if !self.reserved {
            self.reserve(snapshot);
        }
        let mut near = std::mem::take(&mut self.near);
        let decision = near.gather(method, snapshot, me).map(|()| {
            self.cull_for_objective(snapshot, &near, me);
            let arrived = me.status == RobotStatus::Arrived as u32;
            match method {
                Method::Eabc { safe: true } if arrived => self.make_way(snapshot, &near, me),
                // Only EABC's safety layer asks parked robots to make way.
                _ if arrived => self.hold(snapshot.settings, me),
                Method::Eabc { safe } => self.eabc(snapshot, &near, me, safe),
                Method::Orca => self.orca(snapshot, &near, me),
            }
        });
        self.near = near;
        decision
    }

    /// Gives every list room for the snapshot's whole fleet, so
    /// that no tick allocates: the fleet's size is fixed for a run, and
    /// the pages of room never used are never touched, so they cost no
    /// memory.
    fn reserve(&mut self, snapshot: &Snapshot) {
        let (robots, obstacles) = (snapshot.robots.len(), snapshot.obstacles.len());
        let bodies = robots + obstacles;
        self.deadlock
            .reserve(&DeadlockParams::from(snapshot.settings));
        self.near.robots.reserve(robots);
        self.near.obstacles.reserve(obstacles);
        self.others.reserve(robots);
        self.obstacles.reserve(obstacles);
        self.robot_bodies.reserve(robots);
        self.obstacle_bodies.reserve(bodies);
        self.moving_robots.reserve(2 * robots);
        self.side_bodies.reserve(bodies);
        self.parked.reserve(robots);
        self.neighbours.reserve(bodies);
        self.region.reserve(bodies);
        self.scratch.reserve(robots, obstacles);
        self.report.reserve(robots, obstacles);
        self.lookahead.reserve(obstacles);
        self.reserved = true;
    }

    /// Keeps only what can matter to the paper's objective from this disk.
    fn cull_for_objective(&mut self, snapshot: &Snapshot, near: &Near, me: &RobotState) {
        let s = snapshot.settings;
        let position = vector(me.position);
        let r = s.step_radius;
        self.others.clear();
        self.others.extend(
            near.robots(snapshot)
                .filter(|o| o.id != me.id)
                .map(|o| vector(o.position))
                .filter(|&p| can_contribute(position, r, p, s.robot_safety)),
        );
        self.obstacles.clear();
        self.obstacles
            .extend(near.obstacles(snapshot).filter_map(|o| {
                let center = vector(o.center);
                can_contribute(position, r, center, o.safety).then_some(ObstacleTerm {
                    center,
                    safety: o.safety,
                })
            }));
    }

    fn weights(settings: &PlannerSettings) -> Weights {
        Weights {
            goal: settings.weights[0],
            obstacle: settings.weights[1],
            robot: settings.weights[2],
        }
    }

    fn eabc(&mut self, snapshot: &Snapshot, near: &Near, me: &RobotState, safe: bool) -> Decision {
        let goal = vector(me.goal);
        if !safe {
            // The paper's planner has no cells, so no deadlocks to break.
            return self.eabc_step(snapshot, me, None, goal);
        }
        let region = self.safe_region(snapshot, near, me);
        let s = snapshot.settings;
        let asking = make_way::Asking {
            position: vector(me.position),
            radius: me.radius,
            goal,
            step_radius: s.step_radius,
            margin: s.safety_margin,
        };
        let blocked = straight_step(asking.position, goal, s.step_radius)
            .is_some_and(|step| !region.contains_point(step));
        let asks_way_of = make_way::asked_of(&asking, blocked, &self.parked);
        if self.patience.waits(asks_way_of) {
            self.deadlock.hold_off_stall();
        }
        let plan_goal = self.sub_goal(snapshot, near, me, &region);
        Decision {
            asks_way_of,
            ..self.eabc_step(snapshot, me, Some(region), plan_goal)
        }
    }

    /// An arrived robot's step: aside of a robot it makes way for, or back
    /// to its goal ([`make_way`]), inside its safe region.
    fn make_way(&mut self, snapshot: &Snapshot, near: &Near, me: &RobotState) -> Decision {
        let s = snapshot.settings;
        let region = self.safe_region(snapshot, near, me);
        let aim = self.make_way.aim(snapshot.robots, me, s);
        self.eabc_step(snapshot, me, Some(region), aim)
    }

    /// An arrived robot that stays where it is.
    fn hold(&mut self, s: &PlannerSettings, me: &RobotState) -> Decision {
        let at = vector(me.position);
        Decision {
            target: at,
            terms: self.objective_terms(s, vector(me.goal), at),
            evaluations: 0,
            asks_way_of: None,
        }
    }

    /// EABC's step towards `plan_goal`, within `region` if there is one.
    fn eabc_step(
        &mut self,
        snapshot: &Snapshot,
        me: &RobotState,
        region: Option<SafeRegion>,
        plan_goal: Vector2<f64>,
    ) -> Decision {
        let s = snapshot.settings;
        let goal = vector(me.goal);
        let params = EabcParams::from(s);
        let request = StepRequest {
            position: vector(me.position),
            goal: plan_goal,
            others: &self.others,
            obstacles: &self.obstacles,
            weights: Self::weights(s),
            robot_safety: s.robot_safety,
            step_radius: s.step_radius,
            params: &params,
            seed: step_seed(s.seed, me.id, snapshot.tick),
            safe_region: region.as_ref(),
        };
        let result = plan_step_in(&request, &mut self.scratch);
        if let Some(kept) = &mut self.kept {
            *kept = Some(OwnedStep::of(&request));
        }
        if let Some(region) = region {
            self.region = region; // its buffers, for the next tick
        }
        // Report the objective towards the real goal, so that plots and the
        // monitor do not see a detour as a jump in g.
        let terms = if plan_goal == goal {
            result.terms
        } else {
            self.objective_terms(s, goal, result.target)
        };
        Decision {
            target: result.target,
            terms,
            evaluations: result.evaluations,
            asks_way_of: None,
        }
    }

    /// The safety layer's region for this tick, filling the layer's and
    /// deadlock breaking's views of the others in one pass over each list.
    fn safe_region(&mut self, snapshot: &Snapshot, near: &Near, me: &RobotState) -> SafeRegion {
        let s = snapshot.settings;
        let position = vector(me.position);
        let r = s.step_radius;
        // A robot farther than this cannot cut the cell (the layer's own
        // exact culling): skip it before copying.
        let my_speed = vector(me.velocity).norm();
        let reach = |other: &MovingBody| {
            let bodies = me.radius + other.radius + s.safety_margin;
            safety::robot_reach(r, bodies, my_speed, other.velocity.norm(), s.dt)
        };
        let goal_course = DeadlockParams::from(s).on(DeadlockRule::GoalCourse);
        self.robot_bodies.clear();
        self.obstacle_bodies.clear();
        self.moving_robots.clear();
        self.side_bodies.clear();
        self.parked.clear();
        for o in near.obstacles(snapshot) {
            self.obstacle_bodies.push(Body {
                center: vector(o.center),
                radius: o.radius,
                velocity: vector(o.velocity),
                course_time: o.course_time,
            });
            self.side_bodies.push(MovingBody {
                position: vector(o.center),
                velocity: vector(o.velocity),
                radius: o.radius,
            });
        }
        for o in near.robots(snapshot).filter(|o| o.id != me.id) {
            let body = MovingBody {
                position: vector(o.position),
                velocity: vector(o.velocity),
                radius: o.radius,
            };
            if o.status == RobotStatus::Arrived as u32 {
                // Parked: a body to go round, and one to ask to make way.
                let standing = MovingBody {
                    velocity: Vector2::zeros(),
                    ..body
                };
                self.side_bodies.push(standing);
                self.parked.push((o.id, standing));
                if !o.making_way() {
                    // It does not move this tick: cut like a static
                    // obstacle (it will not take its half of a cell).
                    self.obstacle_bodies
                        .push(Body::still(body.position, o.radius));
                } else if (body.position - position).norm() < reach(&body) {
                    // Making way, it may step this tick: it keeps its half
                    // of the cell as any robot does.
                    self.robot_bodies.push(Body {
                        velocity: body.velocity,
                        ..Body::still(body.position, o.radius)
                    });
                }
                continue;
            }
            if (body.position - position).norm() < reach(&body) {
                self.robot_bodies.push(Body {
                    velocity: body.velocity,
                    ..Body::still(body.position, o.radius)
                });
            }
            if o.status == RobotStatus::PlannerLost as u32 {
                self.moving_robots.push(deadlock::lost(body));
            } else {
                let courses = deadlock::courses(body, vector(o.goal), r, s.dt);
                let kept = if goal_course { 2 } else { 1 };
                self.moving_robots.extend_from_slice(&courses[..kept]);
            }
        }
        let mut region = std::mem::take(&mut self.region);
        region.rebuild(&SafetyInputs {
            position,
            radius: me.radius,
            step_radius: r,
            velocity: vector(me.velocity),
            robots: &self.robot_bodies,
            obstacles: &self.obstacle_bodies,
            dt: s.dt,
            margin: s.safety_margin,
            turn_around: s.turn_around,
        });
        region
    }

    /// The point to plan towards this tick: deadlock breaking's detour
    /// (deadlocks come from the cells), or on the plain way home the goal,
    /// looked past the standing obstacles ahead ([`lookahead`]).
    fn sub_goal(
        &mut self,
        snapshot: &Snapshot,
        near: &Near,
        me: &RobotState,
        region: &SafeRegion,
    ) -> Vector2<f64> {
        let s = snapshot.settings;
        let goal = vector(me.goal);
        let position = vector(me.position);
        let params = DeadlockParams::from(s);
        let sub_goal = self.deadlock.goal(&DeadlockInputs {
            tick: snapshot.tick,
            position,
            radius: me.radius,
            goal,
            step_radius: s.step_radius,
            dt: s.dt,
            margin: s.safety_margin,
            keep_out: safety::obstacle_horizon(s.dt, s.turn_around),
            robots: &self.moving_robots,
            bodies: &self.side_bodies,
            region,
            params,
        });
        let detour = sub_goal != goal;
        let sub_goal = if detour || !params.on(DeadlockRule::Lookahead) {
            sub_goal
        } else {
            let standing = near
                .obstacles(snapshot)
                .filter(|o| o.velocity == [0.0, 0.0])
                .map(|o| lookahead::Circle {
                    center: vector(o.center),
                    radius: o.safety,
                });
            self.lookahead.aim(position, goal, standing)
        };
        trace!(
            tick = snapshot.tick,
            sub_goal = ?sub_goal,
            detour,
            cuts = region.planes().len(),
            "sub-goal"
        );
        sub_goal
    }

    fn orca(&mut self, snapshot: &Snapshot, near: &Near, me: &RobotState) -> Decision {
        let s = snapshot.settings;
        // orca_step itself drops what cannot matter within its horizon.
        self.neighbours.clear();
        self.neighbours.extend(
            near.robots(snapshot)
                .filter(|o| o.id != me.id)
                .map(|o| OrcaNeighbour {
                    position: vector(o.position),
                    velocity: vector(o.velocity),
                    radius: o.radius,
                    cooperative: true,
                })
                .chain(near.obstacles(snapshot).map(|o| OrcaNeighbour {
                    position: vector(o.center),
                    velocity: vector(o.velocity),
                    radius: o.radius,
                    cooperative: false,
                })),
        );
        let goal = vector(me.goal);
        let out = orca_step(&OrcaRequest {
            position: vector(me.position),
            velocity: vector(me.velocity),
            radius: me.radius,
            goal,
            step_radius: s.step_radius,
            dt: s.dt,
            time_horizon: s.orca_time_horizon,
            neighbours: &self.neighbours,
            margin: s.safety_margin,
            jitter: orca_jitter(
                step_seed(s.seed, me.id, snapshot.tick),
                s.step_radius / s.dt,
            ),
        });
        Decision {
            target: out.target,
            terms: self.objective_terms(s, goal, out.target),
            evaluations: 0,
            asks_way_of: None,
        }
    }

    /// The paper's objective terms at `at`, for the plan's report.
    fn objective_terms(
        &mut self,
        s: &PlannerSettings,
        goal: Vector2<f64>,
        at: Vector2<f64>,
    ) -> Terms {
        self.report.renew(
            goal,
            Self::weights(s),
            s.robot_safety,
            &self.others,
            &self.obstacles,
        );
        self.report.terms(at)
    }
}

/// RVO2's symmetry breaking: a perturbation of 1e-4 of the preferred speed
/// in a random direction, drawn from this step's seed so runs reproduce.
fn orca_jitter(seed: u64, max_speed: f64) -> Vector2<f64> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let angle = rng.gen::<f64>() * std::f64::consts::TAU;
    let size = rng.gen::<f64>() * 1e-4 * max_speed;
    Vector2::new(angle.cos(), angle.sin()) * size
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use shared::scenario::PlannerConfig;

    /// The paper's planning parameters with the given method.
    fn settings(algorithm: PlannerAlgorithm, safety: SafetyLayer) -> PlannerSettings {
        PlannerSettings {
            algorithm: algorithm as u32,
            safety: safety as u32,
            ..PlannerConfig::default().settings(7, 1.0, 0.0)
        }
    }

    pub(crate) fn robot(id: u32, position: [f64; 2], goal: [f64; 2]) -> RobotState {
        RobotState {
            id,
            position,
            goal,
            radius: 0.1,
            ..RobotState::EMPTY
        }
    }

    fn decide(
        method: Method,
        s: &PlannerSettings,
        robots: &[RobotState],
        obstacles: &[ObstacleState],
        tick: u64,
    ) -> Decision {
        let snapshot = Snapshot {
            tick,
            settings: s,
            robots,
            obstacles,
            index: None,
        };
        Decider::default()
            .decide(method, &snapshot, &robots[0])
            .unwrap()
    }

    #[test]
    fn the_method_comes_from_the_wire() {
        for (algorithm, safety, method) in Method::ALL {
            assert_eq!(Method::of(&settings(algorithm, safety)), Some(method));
        }
        let mut bad = settings(PlannerAlgorithm::Eabc, SafetyLayer::Bvc);
        bad.algorithm = 9;
        assert_eq!(Method::of(&bad), None);
        bad.algorithm = 0;
        bad.safety = 9;
        assert_eq!(Method::of(&bad), None);
    }

    /// Alone in free space every method steps a full step straight at
    /// the goal, and reports g1 as the distance left.
    #[test]
    fn a_lone_robot_steps_towards_its_goal() {
        let robots = [robot(0, [0.0, 0.0], [2.0, 2.0])];
        for (algorithm, safety, method) in Method::ALL {
            let s = settings(algorithm, safety);
            let d = decide(method, &s, &robots, &[], 0);
            let step = d.target.norm();
            assert!(step <= s.step_radius * (1.0 + 1e-9), "{method:?}: {step}");
            assert!(step > 0.9 * s.step_radius, "{method:?}: {step}");
            let left = (Vector2::new(2.0, 2.0) - d.target).norm();
            assert!((d.terms.g1 - left).abs() < 1e-12, "{method:?}");
            assert!(left < 8f64.sqrt() - 0.13, "{method:?}: {left}");
        }
    }

    /// With the layer a robot turns early for a standing obstacle ahead,
    /// along the tangent to its security circle; the paper's planner
    /// drives straight on until the circle's penalty turns it.
    #[test]
    fn with_the_layer_a_robot_heads_for_the_edge_of_an_obstacle_ahead() {
        let robots = [robot(0, [0.0, 0.0], [5.0, 0.0])];
        let ahead = |velocity: [f64; 2]| {
            [ObstacleState {
                center: [0.8, 0.05],
                radius: 0.15,
                safety: 0.3,
                velocity,
                ..ObstacleState::EMPTY
            }]
        };
        let heading = |method, safety, velocity| {
            let s = settings(PlannerAlgorithm::Eabc, safety);
            let d = decide(method, &s, &robots, &ahead(velocity), 0);
            d.target.y.atan2(d.target.x)
        };
        let tangent = 0.05f64.atan2(0.8) - (0.3 / 0.8f64.hypot(0.05)).asin();
        let layered = heading(Method::Eabc { safe: true }, SafetyLayer::Bvc, [0.0, 0.0]);
        assert!((layered - tangent).abs() < 0.05, "{layered} {tangent}");
        let paper = heading(Method::Eabc { safe: false }, SafetyLayer::None, [0.0, 0.0]);
        assert!(paper.abs() < 0.05, "{paper}");
        // A moving obstacle is the safety layer's to keep out, not looked past.
        let moving = heading(Method::Eabc { safe: true }, SafetyLayer::Bvc, [0.0, 0.01]);
        assert!(moving.abs() < 0.05, "{moving}");
    }

    /// The same snapshot gives the same decision to the bit, whatever the
    /// decider did before (on the first tick deadlock breaking has no
    /// history); another tick draws another random stream, and EABC a
    /// different point.
    #[test]
    fn a_decision_depends_only_on_the_snapshot() {
        let robots = [
            robot(0, [0.0, 0.0], [2.0, 0.0]),
            robot(1, [0.35, 0.05], [-2.0, 0.0]),
        ];
        let obstacles = [ObstacleState {
            center: [0.3, -0.3],
            radius: 0.1,
            safety: 0.25,
            ..ObstacleState::EMPTY
        }];
        for (algorithm, safety, method) in Method::ALL {
            let s = settings(algorithm, safety);
            let a = decide(method, &s, &robots, &obstacles, 3);
            // A decider that has planned a different scene before.
            let mut used = Decider::default();
            let elsewhere = [robot(0, [5.0, 5.0], [9.0, 9.0])];
            let other = Snapshot {
                tick: 3,
                settings: &s,
                robots: &elsewhere,
                obstacles: &[],
                index: None,
            };
            used.decide(method, &other, &elsewhere[0]).unwrap();
            let snapshot = Snapshot {
                tick: 3,
                settings: &s,
                robots: &robots,
                obstacles: &obstacles,
                index: None,
            };
            let b = used.decide(method, &snapshot, &robots[0]).unwrap();
            assert_eq!(a.target.x.to_bits(), b.target.x.to_bits(), "{method:?}");
            assert_eq!(a.target.y.to_bits(), b.target.y.to_bits(), "{method:?}");
            assert_eq!(a, b);
            if let Method::Eabc { .. } = method {
                let later = decide(method, &s, &robots, &obstacles, 4);
                assert_ne!(a.target, later.target, "{method:?}: the seed is the tick's");
            }
        }
    }

    /// With the safety layer, two robots heading at each other both stay
    /// in their cells: their targets keep the bodies and the margin apart.
    #[test]
    fn with_the_layer_two_robots_head_on_keep_apart() {
        let s = settings(PlannerAlgorithm::Eabc, SafetyLayer::Bvc);
        let a = robot(0, [0.0, 0.0], [1.0, 0.0]);
        let b = robot(1, [0.3, 0.0], [-0.7, 0.0]);
        let snapshot = Snapshot {
            tick: 1,
            settings: &s,
            robots: &[a, b],
            obstacles: &[],
            index: None,
        };
        let method = Method::Eabc { safe: true };
        let ta = Decider::default()
            .decide(method, &snapshot, &a)
            .unwrap()
            .target;
        let tb = Decider::default()
            .decide(method, &snapshot, &b)
            .unwrap()
            .target;
        assert!((ta - tb).norm() >= a.radius + b.radius + s.safety_margin - 1e-9);
    }

    /// Robot 0 of [`beside_the_way`]: at the origin, its goal 2 m ahead.
    fn me() -> RobotState {
        robot(0, [0.0, 0.0], [2.0, 0.0])
    }

    /// Where [`me`] steps at tick 1, with EABC and the safety layer,
    /// beside the one robot `other`.
    fn beside_the_way(other: RobotState) -> Vector2<f64> {
        let s = settings(PlannerAlgorithm::Eabc, SafetyLayer::Bvc);
        decide(Method::Eabc { safe: true }, &s, &[me(), other], &[], 1).target
    }

    /// An arrived robot does not move unless asked to make way, so the
    /// whole gap to it is this robot's: a robot passing it gets farther
    /// than past one that stands still but may move, which keeps half, and
    /// still keeps the bodies and the margin apart. Asked to make way, or
    /// away from its goal, it may step this tick: it keeps half again.
    #[test]
    fn an_arrived_robot_leaves_its_whole_gap() {
        let s = settings(PlannerAlgorithm::Eabc, SafetyLayer::Bvc);
        // Beside the way, clear of the straight run (no conflict either way).
        let other = robot(1, [0.3, 0.22], [0.3, 0.22]);
        let normal = Vector2::new(0.3, 0.22).normalize();
        let gap = Vector2::new(0.3, 0.22).norm() - (me().radius + other.radius + s.safety_margin);
        let step = |status: RobotStatus| {
            beside_the_way(RobotState {
                status: status as u32,
                ..other
            })
        };
        let arrived = step(RobotStatus::Arrived);
        let standing = step(RobotStatus::Moving);
        assert!(normal.dot(&standing) <= gap / 2.0 + 1e-9, "{standing:?}");
        assert!(normal.dot(&arrived) <= gap + 1e-9, "{arrived:?}");
        assert!(arrived.x > standing.x + 0.01, "{arrived:?} {standing:?}");
        for (way_asked_by, away) in [(5, 0), (0, 1)] {
            let making_way = beside_the_way(RobotState {
                status: RobotStatus::Arrived as u32,
                way_asked_by,
                away,
                ..other
            });
            assert!(
                normal.dot(&making_way) <= gap / 2.0 + 1e-9,
                "{making_way:?}"
            );
        }
    }

    /// A robot whose velocity misses this one's way but whose goal lies
    /// across it is a conflict: where it heads is where it returns to once
    /// its own manoeuvre is over. This robot keeps right (its target turns
    /// right of the goal); with the other's goal ahead of it, it does not.
    #[test]
    fn a_robot_heading_across_the_way_is_a_conflict() {
        let s = settings(PlannerAlgorithm::Eabc, SafetyLayer::Bvc);
        // From the right, driving alongside at this robot's speed.
        let beside = |goal: [f64; 2]| RobotState {
            velocity: [s.step_radius / s.dt, 0.0],
            ..robot(1, [0.6, -0.45], goal)
        };
        let across = beside_the_way(beside([0.6, 2.0]));
        let along = beside_the_way(beside([2.6, -0.45]));
        assert!(along.y.abs() < 0.01, "{along:?}");
        assert!(across.y < along.y - 0.02, "{across:?} {along:?}");
    }

    /// A robot whose planner is lost goes nowhere until one rejoins: its
    /// way home is no conflict. The same robot with a planner, heading
    /// across the way, is one (see the test above).
    #[test]
    fn a_robot_without_a_planner_is_not_predicted_home() {
        let beside = |status: RobotStatus| RobotState {
            status: status as u32,
            ..robot(1, [0.6, -0.45], [0.6, 2.0])
        };
        let lost = beside_the_way(beside(RobotStatus::PlannerLost));
        let planned = beside_the_way(beside(RobotStatus::Moving));
        assert!(lost.y.abs() < 0.01, "{lost:?}");
        assert!(planned.y < lost.y - 0.02, "{planned:?} {lost:?}");
    }

    /// Robots and obstacles far beyond the step disk and the layer's reach
    /// change nothing: culling is exact.
    #[test]
    fn far_away_robots_change_no_bit() {
        let near = [
            robot(0, [0.0, 0.0], [2.0, 1.0]),
            robot(1, [0.4, 0.1], [-2.0, 0.0]),
        ];
        let mut far = near.to_vec();
        far.extend((0..50).map(|k| robot(2 + k, [20.0 + k as f64, -30.0], [0.0, 0.0])));
        let far_obstacle = [ObstacleState {
            center: [-40.0, 9.0],
            radius: 0.5,
            safety: 0.8,
            ..ObstacleState::EMPTY
        }];
        for (algorithm, safety, method) in Method::ALL {
            let s = settings(algorithm, safety);
            let alone = decide(method, &s, &near, &[], 4);
            let crowded = decide(method, &s, &far, &far_obstacle, 4);
            assert_eq!(alone, crowded, "{method:?}");
        }
    }
}
