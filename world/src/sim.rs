//! The deterministic simulation: robots, obstacles, plan checks, arrival.
//! No I/O and no clocks, so it is tested directly and a lockstep run is
//! reproducible whatever the scheduling.

use crate::kinematics::{follow, Limits, Pose};
use shared::scenario::{Kinematics, ObstacleSpec, Scenario};
use shared::{ObstacleState, Phase, Plan, RobotState, RobotStatus, WorldHeader, NO_TICK};

/// Why a plan from a planner process was not trusted.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PlanRejection {
    /// A coordinate or objective value is NaN or infinite.
    #[error("a coordinate of the target or a term of the objective is not finite")]
    NotFinite,
    /// An objective term is below 0: each is a distance or a penalty (and
    /// g their sum with weights that are not negative), never negative.
    #[error("a term of the objective is negative")]
    NegativeTerm,
    /// The target is outside the step disk.
    #[error("target is {distance:.4} m away, the step radius is {step_radius} m")]
    TooFar { distance: f64, step_radius: f64 },
    /// The plan names another robot.
    #[error("plan names robot {got} on robot {expected}'s service")]
    WrongRobot { expected: u32, got: u32 },
    /// The plan answers a tick other than the open one.
    #[error("plan answers tick {got}, the open tick is {open}")]
    WrongTick { open: u64, got: u64 },
    /// The plan asks a robot to make way that is not another arrived
    /// robot (every ask names one the planner saw parked, and an arrived
    /// robot stays arrived).
    #[error("plan asks {asked} to make way, which is not another arrived robot")]
    BadAsk { asked: u32 },
}

/// A plan that passed [`check_plan`], with the world's receive time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AcceptedPlan {
    pub plan: Plan,
    pub arrival_ns: u64,
}

/// Checks a plan for robot `robot` at the open tick `tick`.
pub fn check_plan(
    plan: &Plan,
    robot: &RobotState,
    tick: u64,
    step_radius: f64,
) -> Result<(), PlanRejection> {
    if plan.robot_id != robot.id {
        return Err(PlanRejection::WrongRobot {
            expected: robot.id,
            got: plan.robot_id,
        });
    }
    if plan.tick != tick {
        return Err(PlanRejection::WrongTick {
            open: tick,
            got: plan.tick,
        });
    }
    let finite = plan
        .target
        .iter()
        .chain([&plan.g, &plan.g1, &plan.g2, &plan.g3])
        .all(|v| v.is_finite());
    if !finite {
        return Err(PlanRejection::NotFinite);
    }
    // The terms go into the trajectory, the objective plot and the replay
    // as the robot's objective: a planner's word, checked like its target.
    if [plan.g, plan.g1, plan.g2, plan.g3].iter().any(|v| *v < 0.0) {
        return Err(PlanRejection::NegativeTerm);
    }
    let distance = (plan.target[0] - robot.position[0]).hypot(plan.target[1] - robot.position[1]);
    // A planner projects onto the disk in floating point; allow its rounding.
    if distance > step_radius * (1.0 + 1e-9) + 1e-12 {
        return Err(PlanRejection::TooFar {
            distance,
            step_radius,
        });
    }
    Ok(())
}

/// Checks the make-way ask of robot `i`'s plan against the fleet.
pub fn check_ask(plan: &Plan, robots: &[RobotState], i: usize) -> Result<(), PlanRejection> {
    let Some(asked) = plan.asks_way_of.checked_sub(1) else {
        return Ok(());
    };
    let parked = robots
        .get(asked as usize)
        .is_some_and(|r| r.status == RobotStatus::Arrived as u32);
    if parked && asked as usize != i {
        Ok(())
    } else {
        Err(PlanRejection::BadAsk { asked })
    }
}

/// Counters the world publishes cumulatively.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Counters {
    pub plans_missing: u64,
    pub plans_rejected: u64,
    pub plans_late: u64,
}

/// The world's truth between ticks.
pub struct Sim {
    pub scenario: Scenario,
    pub tick: u64,
    pub counters: Counters,
    pub previous_round_trip_ns: u64,
    robots: Vec<RobotState>,
    obstacles: Vec<ObstacleState>,
    limits: Limits,
    /// Per obstacle, the index of the waypoint it is heading for.
    next_waypoint: Vec<usize>,
}

impl Sim {
    pub fn new(scenario: Scenario) -> Self {
        let robots = scenario
            .robots
            .iter()
            .enumerate()
            .map(|(i, spec)| RobotState {
                id: i as u32,
                status: RobotStatus::Moving as u32,
                position: spec.start,
                heading: spec.heading,
                velocity: [0.0; 2],
                goal: spec.goal,
                radius: spec.radius,
                ..RobotState::EMPTY
            })
            .collect();
        let obstacles = scenario
            .obstacles
            .iter()
            .map(|spec| ObstacleState {
                center: spec.center,
                radius: spec.radius,
                safety: spec.safety,
                velocity: initial_velocity(spec),
                course_time: course_time(spec, spec.center, 0),
            })
            .collect();
        let next_waypoint = vec![0; scenario.obstacles.len()];
        let limits = Limits {
            max_speed: scenario.planner.step_radius / scenario.world.dt,
            max_turn_rate: scenario.world.max_turn_rate,
        };
        let mut sim = Self {
            scenario,
            tick: 0,
            counters: Counters::default(),
            previous_round_trip_ns: 0,
            robots,
            obstacles,
            limits,
            next_waypoint,
        };
        sim.update_arrivals();
        sim
    }

    pub fn robot_count(&self) -> usize {
        self.scenario.robots.len()
    }

    pub fn robots(&self) -> &[RobotState] {
        &self.robots
    }

    pub fn robot(&self, i: usize) -> &RobotState {
        &self.robots[i]
    }

    pub fn status(&self, i: usize) -> RobotStatus {
        RobotStatus::from_wire(self.robots[i].status).expect("the world writes only known statuses")
    }

    pub fn set_status(&mut self, i: usize, status: RobotStatus) {
        self.robots[i].status = status as u32;
    }

    /// Records that robot `i`'s planner was killed just before this tick.
    pub fn mark_killed(&mut self, i: usize) {
        self.robots[i].killed_tick = self.tick;
    }

    /// Declares robot `i`'s planner lost at this tick. An outage the world
    /// did not cause (a crash, a `kill -9` by hand) is dated by this tick.
    pub fn mark_lost(&mut self, i: usize) {
        let r = &mut self.robots[i];
        // `killed_tick` belongs to this outage only if it is newer than the
        // previous outage's detection.
        let killed_now =
            r.killed_tick != NO_TICK && (r.lost_tick == NO_TICK || r.killed_tick > r.lost_tick);
        if !killed_now {
            r.killed_tick = self.tick;
        }
        r.lost_tick = self.tick;
        r.status = RobotStatus::PlannerLost as u32;
    }

    /// Counts robot `i`'s plan for this tick as missing.
    pub fn count_missing(&mut self, i: usize) {
        self.counters.plans_missing += 1;
        let r = &mut self.robots[i];
        r.plans_missing = r.plans_missing.saturating_add(1);
    }

    /// Counts a plan refused on robot `i`'s service; `late` when it
    /// answered an already closed tick.
    pub fn count_rejected(&mut self, i: usize, late: bool) {
        self.counters.plans_rejected += 1;
        let r = &mut self.robots[i];
        r.plans_rejected = r.plans_rejected.saturating_add(1);
        if late {
            self.counters.plans_late += 1;
            r.plans_late = r.plans_late.saturating_add(1);
        }
    }

    /// Records whether the world holds robot `i`'s planner stopped.
    pub fn set_stopped(&mut self, i: usize, stopped: bool) {
        self.robots[i].stopped = u32::from(stopped);
    }

    pub fn obstacles(&self) -> &[ObstacleState] {
        &self.obstacles
    }

    /// Whether the world waits for a plan from robot `i` this tick: from
    /// every robot still on its way, and from an arrived one while it is
    /// asked to make way or away from its goal.
    pub fn expects_plan(&self, i: usize) -> bool {
        match self.status(i) {
            RobotStatus::Arrived => self.robots[i].making_way(),
            RobotStatus::PlannerLost => false,
            RobotStatus::Moving | RobotStatus::Holding => true,
        }
    }

    pub fn all_arrived(&self) -> bool {
        (0..self.robot_count()).all(|i| self.status(i) == RobotStatus::Arrived)
    }

    /// The run ends when every robot arrived and none is away from its
    /// goal after making way, or the tick budget is spent.
    pub fn finished(&self) -> bool {
        let home = self.robots.iter().all(|r| r.away == 0);
        (self.all_arrived() && home) || self.tick >= self.scenario.world.max_ticks
    }

    pub fn header(&self, phase: Phase, publish_ns: u64) -> WorldHeader {
        let p = &self.scenario.planner;
        WorldHeader {
            tick: self.tick,
            sim_time: self.tick as f64 * self.scenario.world.dt,
            publish_ns,
            phase: phase as u32,
            robot_count: self.robot_count() as u32,
            obstacle_count: self.scenario.obstacles.len() as u32,
            realtime: 0,
            planner: p.settings(
                self.scenario.seed,
                self.scenario.world.dt,
                match self.scenario.world.kinematics {
                    Kinematics::Unicycle => {
                        std::f64::consts::PI / self.scenario.world.max_turn_rate
                    }
                    Kinematics::Point => 0.0,
                },
            ),
            plans_missing: self.counters.plans_missing,
            plans_rejected: self.counters.plans_rejected,
            plans_late: self.counters.plans_late,
            previous_round_trip_ns: self.previous_round_trip_ns,
            // The layout fills in the grids and extents.
            ..WorldHeader::default()
        }
    }

    /// Applies the plans of the open tick and advances to the next one.
    /// `plans[i]` is robot i's accepted plan; a robot without one holds
    /// still (zero velocity), which is always a safe choice.
    pub fn step(&mut self, plans: &[Option<AcceptedPlan>]) {
        let dt = self.scenario.world.dt;
        let kinematics = self.scenario.world.kinematics;
        for i in 0..self.robot_count() {
            let status = self.status(i);
            let robot = &mut self.robots[i];
            let before = robot.position;
            match (status, plans.get(i).copied().flatten()) {
                // Parked: no plan, so none of its stamps may be read as the
                // next tick's (the monitor would count them).
                (RobotStatus::Arrived, None) => robot.clear_plan(),
                (_, Some(accepted)) => {
                    let pose = follow(
                        Pose {
                            position: robot.position,
                            heading: robot.heading,
                        },
                        accepted.plan.target,
                        dt,
                        kinematics,
                        self.limits,
                    );
                    robot.position = pose.position;
                    robot.heading = pose.heading;
                    let p = accepted.plan;
                    robot.plan_receive_ns = p.receive_ns;
                    robot.plan_compute_end_ns = p.compute_end_ns;
                    robot.plan_send_ns = p.send_ns;
                    robot.plan_arrival_ns = accepted.arrival_ns;
                    robot.plan_terms = [p.g, p.g1, p.g2, p.g3];
                    if status == RobotStatus::Holding {
                        robot.status = RobotStatus::Moving as u32;
                    }
                }
                (lost_or_moving, None) => {
                    robot.clear_plan();
                    if lost_or_moving == RobotStatus::Moving {
                        robot.status = RobotStatus::Holding as u32;
                    }
                }
            }
            robot.velocity = [
                (robot.position[0] - before[0]) / dt,
                (robot.position[1] - before[1]) / dt,
            ];
        }
        for (k, spec) in self.scenario.obstacles.iter().enumerate() {
            let o = &mut self.obstacles[k];
            if spec.waypoints.is_empty() {
                o.center[0] += o.velocity[0] * dt;
                o.center[1] += o.velocity[1] * dt;
            } else {
                let next = &mut self.next_waypoint[k];
                o.center = patrol(o.center, &spec.waypoints, next, spec.speed * dt);
                o.velocity = heading_for(o.center, spec.waypoints[*next], spec.speed);
            }
            o.course_time = course_time(spec, o.center, self.next_waypoint[k]);
        }
        self.pass_asks(plans);
        self.tick += 1;
        self.update_arrivals();
    }

    /// Tells each arrived robot whether a plan asked it to make way (the
    /// lowest asking id when several did); plans were checked
    /// ([`check_ask`]).
    fn pass_asks(&mut self, plans: &[Option<AcceptedPlan>]) {
        for r in &mut self.robots {
            r.way_asked_by = 0;
        }
        for (i, accepted) in plans.iter().enumerate() {
            let Some(asked) = accepted.and_then(|a| a.plan.asks_way_of.checked_sub(1)) else {
                continue;
            };
            if let Some(r) = self.robots.get_mut(asked as usize) {
                if r.way_asked_by == 0 {
                    r.way_asked_by = i as u32 + 1;
                }
            }
        }
    }

    fn update_arrivals(&mut self) {
        let tolerance = self.scenario.world.goal_tolerance;
        let shuttle = self.scenario.world.shuttle;
        for (robot, spec) in self.robots.iter_mut().zip(&self.scenario.robots) {
            let d = (robot.position[0] - robot.goal[0]).hypot(robot.position[1] - robot.goal[1]);
            if robot.status == RobotStatus::Arrived as u32 {
                robot.away = u32::from(d >= tolerance);
            }
            if d >= tolerance {
                continue;
            }
            if shuttle {
                // Turn round: the state's new goal is how readers (the
                // monitor, the planner) learn of the arrival.
                robot.goal = if robot.goal == spec.goal {
                    spec.start
                } else {
                    spec.goal
                };
            } else {
                robot.status = RobotStatus::Arrived as u32;
                robot.velocity = [0.0; 2];
            }
        }
    }
}

/// The velocity an obstacle starts with: its own, or towards its first waypoint.
fn initial_velocity(spec: &ObstacleSpec) -> [f64; 2] {
    match spec.waypoints.first() {
        Some(&w) => heading_for(spec.center, w, spec.speed),
        None => spec.velocity,
    }
}

/// How long an obstacle at `at`, heading for waypoint `next`, keeps its
/// velocity: until it gets there; for ever without waypoints.
fn course_time(spec: &ObstacleSpec, at: [f64; 2], next: usize) -> f64 {
    match spec.waypoints.get(next) {
        Some(w) => (w[0] - at[0]).hypot(w[1] - at[1]) / spec.speed,
        None => f64::INFINITY,
    }
}

/// Velocity of magnitude `speed` from `from` towards `to` (zero when there).
fn heading_for(from: [f64; 2], to: [f64; 2], speed: f64) -> [f64; 2] {
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    let d = dx.hypot(dy);
    if d < 1e-12 {
        [0.0; 2]
    } else {
        [speed * dx / d, speed * dy / d]
    }
}

/// Moves `travel` metres along the closed waypoint loop, passing through
/// waypoints within the tick if need be; `next` is updated. Speed along the
/// path is constant, so the obstacle never moves more than `travel` per tick,
/// which is the bound the planners' safety layer relies on.
fn patrol(mut at: [f64; 2], waypoints: &[[f64; 2]], next: &mut usize, mut travel: f64) -> [f64; 2] {
    // Bounded: a loop of zero length (all waypoints equal) cannot spin.
    for _ in 0..=waypoints.len() * 4 {
        let w = waypoints[*next];
        let d = (w[0] - at[0]).hypot(w[1] - at[1]);
        if d > travel {
            at[0] += travel * (w[0] - at[0]) / d;
            at[1] += travel * (w[1] - at[1]) / d;
            return at;
        }
        at = w;
        travel -= d;
        *next = (*next + 1) % waypoints.len();
    }
    at
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sim(text: &str) -> Sim {
        Sim::new(Scenario::parse(text, "t").unwrap())
    }

    const ONE: &str = "name = \"t\"\n[world]\nkinematics = \"point\"\nmax_ticks = 5\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 0.0]\n";

    fn plan(robot: u32, tick: u64, target: [f64; 2]) -> Plan {
        Plan {
            robot_id: robot,
            asks_way_of: 0,
            tick,
            target,
            g: 1.0,
            g1: 1.0,
            g2: 0.0,
            g3: 0.0,
            evaluations: 1,
            receive_ns: 1,
            compute_end_ns: 2,
            send_ns: 3,
            compute_ns: 1,
        }
    }

    #[test]
    fn invalid_plans_are_rejected_with_the_reason() {
        let s = sim(ONE);
        let r = s.robot(0);
        assert_eq!(check_plan(&plan(0, 0, [0.1, 0.0]), r, 0, 0.146), Ok(()));
        assert_eq!(
            check_plan(&plan(0, 0, [f64::NAN, 0.0]), r, 0, 0.146),
            Err(PlanRejection::NotFinite)
        );
        assert!(matches!(
            check_plan(&plan(0, 0, [0.2, 0.0]), r, 0, 0.146),
            Err(PlanRejection::TooFar { .. })
        ));
        assert_eq!(
            check_plan(&plan(3, 0, [0.1, 0.0]), r, 0, 0.146),
            Err(PlanRejection::WrongRobot {
                expected: 0,
                got: 3
            })
        );
        assert_eq!(
            check_plan(&plan(0, 7, [0.1, 0.0]), r, 0, 0.146),
            Err(PlanRejection::WrongTick { open: 0, got: 7 })
        );
        let mut inf_g = plan(0, 0, [0.1, 0.0]);
        inf_g.g = f64::INFINITY;
        assert_eq!(
            check_plan(&inf_g, r, 0, 0.146),
            Err(PlanRejection::NotFinite)
        );
        for term in 0..4 {
            let mut bad = plan(0, 0, [0.1, 0.0]);
            *[&mut bad.g, &mut bad.g1, &mut bad.g2, &mut bad.g3][term] = -0.5;
            assert_eq!(
                check_plan(&bad, r, 0, 0.146),
                Err(PlanRejection::NegativeTerm),
                "term {term}"
            );
        }
        // Zero is in range (no penalty, or a robot on its goal).
        let mut zero = plan(0, 0, [0.1, 0.0]);
        (zero.g, zero.g1) = (0.0, -0.0);
        assert_eq!(check_plan(&zero, r, 0, 0.146), Ok(()));
    }

    #[test]
    fn a_robot_without_a_plan_holds() {
        let mut s = sim(ONE);
        s.step(&[None]);
        assert_eq!(s.robot(0).position, [0.0, 0.0]);
        assert_eq!(s.status(0), RobotStatus::Holding);
        assert_eq!(s.tick, 1);
        // The next accepted plan makes it move again.
        s.step(&[Some(AcceptedPlan {
            plan: plan(0, 1, [0.1, 0.0]),
            arrival_ns: 4,
        })]);
        assert_eq!(s.status(0), RobotStatus::Moving);
        assert_eq!(s.robot(0).plan_arrival_ns, 4);
    }

    #[test]
    fn arrival_stops_the_robot_for_good_and_finishes_the_run() {
        let mut s = sim(ONE);
        for t in 0..7 {
            let x = (0.146 * (t + 1) as f64).min(1.0);
            s.step(&[Some(AcceptedPlan {
                plan: plan(0, t, [x, 0.0]),
                arrival_ns: 7,
            })]);
            if s.all_arrived() {
                break;
            }
        }
        assert!(s.all_arrived());
        assert_eq!(s.robot(0).plan_arrival_ns, 7, "the plan it arrived by");
        assert!(s.finished());
        assert!(!s.expects_plan(0), "parked, unasked: no plans");
        let at = s.robot(0).position;
        s.step(&[None]);
        assert_eq!(s.robot(0).position, at, "an arrived robot stays");
        assert_eq!(s.status(0), RobotStatus::Arrived);
        assert_eq!(
            (s.robot(0).plan_arrival_ns, s.robot(0).plan_send_ns),
            (0, 0),
            "and has no plan its state could be read as"
        );
    }

    const TWO: &str = "name = \"t\"\n[world]\nkinematics = \"point\"\nmax_ticks = 50\n\
                       [[robots]]\nstart = [0.0, 0.0]\ngoal = [2.0, 0.0]\n\
                       [[robots]]\nstart = [1.0, 0.0]\ngoal = [1.0, 0.0]\n";

    fn accepted(plan: Plan) -> Option<AcceptedPlan> {
        Some(AcceptedPlan {
            plan,
            arrival_ns: 0,
        })
    }

    /// An arrived robot asked to make way is asked for plans, moves, and is
    /// asked for plans while away; back home, it is parked again, and the
    /// run does not end while it is away.
    #[test]
    fn a_parked_robot_asked_to_make_way_plans_until_home_again() {
        let mut s = sim(TWO);
        s.step(&[accepted(plan(0, 0, [0.1, 0.0])), None]);
        assert_eq!(s.status(1), RobotStatus::Arrived, "it starts on its goal");
        assert!(!s.expects_plan(1));
        let ask = Plan {
            asks_way_of: 2,
            ..plan(0, 1, [0.2, 0.0])
        };
        assert_eq!(check_ask(&ask, s.robots(), 0), Ok(()));
        s.step(&[accepted(ask), None]);
        assert_eq!(s.robot(1).way_asked_by, 1);
        assert!(s.expects_plan(1));
        s.step(&[
            accepted(plan(0, 2, [0.3, 0.0])),
            accepted(plan(1, 2, [1.0, 0.14])),
        ]);
        assert_eq!(s.robot(1).position, [1.0, 0.14], "it stepped aside");
        assert_eq!(s.status(1), RobotStatus::Arrived, "still counted arrived");
        assert_eq!((s.robot(1).way_asked_by, s.robot(1).away), (0, 1));
        assert!(s.expects_plan(1), "away: its planner brings it back");
        s.robots[0].position = [1.9, 0.0];
        s.step(&[accepted(plan(0, 3, [2.0, 0.0])), None]);
        assert!(s.all_arrived() && !s.finished(), "one robot is away");
        s.step(&[None, accepted(plan(1, 4, [1.0, 0.0]))]);
        assert_eq!(s.robot(1).away, 0);
        assert!(!s.expects_plan(1) && s.finished());
    }

    /// An ask must name another robot that has arrived.
    #[test]
    fn an_ask_of_a_robot_not_parked_is_refused() {
        let mut s = sim(TWO);
        s.step(&[None, None]);
        let asking = |asks_way_of| Plan {
            asks_way_of,
            ..plan(0, 1, [0.1, 0.0])
        };
        for (asks, ok) in [
            (0, true),
            (2, true),
            (1, false),
            (3, false),
            (u32::MAX, false),
        ] {
            let got = check_ask(&asking(asks), s.robots(), 0);
            assert_eq!(got.is_ok(), ok, "{asks}: {got:?}");
        }
        // A robot still moving is not parked.
        let of_mover = Plan {
            asks_way_of: 1,
            ..plan(1, 1, [1.0, 0.0])
        };
        assert_eq!(
            check_ask(&of_mover, s.robots(), 1),
            Err(PlanRejection::BadAsk { asked: 0 })
        );
    }

    #[test]
    fn a_shuttle_turns_round_at_each_end_until_max_ticks() {
        let mut s = sim(&ONE.replace("max_ticks = 5", "max_ticks = 40\nshuttle = true"));
        let mut turns = Vec::new();
        for t in 0..40 {
            let r = *s.robot(0);
            let (dx, dy) = (r.goal[0] - r.position[0], r.goal[1] - r.position[1]);
            let step = 0.146_f64.min(dx.hypot(dy));
            let k = step / dx.hypot(dy).max(1e-12);
            s.step(&[Some(AcceptedPlan {
                plan: plan(0, t, [r.position[0] + k * dx, r.position[1] + k * dy]),
                arrival_ns: 0,
            })]);
            if s.robot(0).goal != r.goal {
                turns.push((s.tick, s.robot(0).goal));
            }
            assert!(s.expects_plan(0) && !s.all_arrived());
        }
        assert!(s.finished(), "only max_ticks ends a shuttle run");
        // 1 m at 0.146 m a tick, within 0.1 m: 7 ticks a leg.
        assert_eq!(
            turns,
            vec![
                (7, [0.0, 0.0]),
                (14, [1.0, 0.0]),
                (21, [0.0, 0.0]),
                (28, [1.0, 0.0]),
                (35, [0.0, 0.0])
            ]
        );
    }

    #[test]
    fn the_run_ends_at_max_ticks() {
        let mut s = sim(ONE);
        for _ in 0..5 {
            assert!(!s.finished());
            s.step(&[None]);
        }
        assert!(s.finished());
    }

    #[test]
    fn outages_are_dated_by_the_kill_or_else_by_the_detection() {
        let mut s = sim(ONE);
        s.step(&[None]);
        s.mark_killed(0); // tick 1
        s.step(&[None]);
        s.step(&[None]);
        s.mark_lost(0); // tick 3
        assert_eq!((s.robot(0).killed_tick, s.robot(0).lost_tick), (1, 3));
        assert_eq!(s.status(0), RobotStatus::PlannerLost);
        // A second outage nobody scheduled: dated by its detection.
        s.set_status(0, RobotStatus::Holding);
        s.step(&[None]);
        s.mark_lost(0); // tick 4
        assert_eq!((s.robot(0).killed_tick, s.robot(0).lost_tick), (4, 4));
    }

    #[test]
    fn obstacles_move_in_straight_lines() {
        let mut s = sim(&format!("{ONE}[[obstacles]]\ncenter = [0.0, 2.0]\nradius = 0.1\nsafety = 0.2\nvelocity = [0.1, 0.0]\n"));
        assert_eq!(s.obstacles()[0].course_time, f64::INFINITY);
        s.step(&[None]);
        s.step(&[None]);
        assert!((s.obstacles()[0].center[0] - 0.2).abs() < 1e-12);
        assert_eq!(s.obstacles()[0].course_time, f64::INFINITY);
    }

    #[test]
    fn obstacles_patrol_their_waypoints_at_constant_speed() {
        let patrol = format!("{ONE}[[obstacles]]\ncenter = [0.0, 2.0]\nradius = 0.1\nsafety = 0.2\nwaypoints = [[1.0, 2.0], [1.0, 3.0]]\nspeed = 0.4\n");
        let mut s = sim(&patrol);
        assert!((s.obstacles()[0].velocity[0] - 0.4).abs() < 1e-12);
        // The course lasts until the next waypoint: 1 m at 0.4 m/s, then,
        // 3 ticks on, 0.8 m short of (1, 3) on the next leg.
        let course = |s: &Sim| s.obstacles()[0].course_time;
        assert!((course(&s) - 2.5).abs() < 1e-9, "{}", course(&s));
        let mut probe = sim(&patrol);
        for _ in 0..3 {
            probe.step(&[None]);
        }
        assert!((course(&probe) - 2.0).abs() < 1e-9, "{}", course(&probe));
        assert!(probe.obstacles()[0].velocity[1] > 0.39);
        let mut previous = s.obstacles()[0].center;
        let mut path = 0.0;
        for _ in 0..10 {
            s.step(&[None]);
            let c = s.obstacles()[0].center;
            let moved = (c[0] - previous[0]).hypot(c[1] - previous[1]);
            assert!(moved <= 0.4 + 1e-12, "moved {moved}");
            path += 0.4;
            previous = c;
        }
        // 4 m along (0,2) -> (1,2) -> (1,3) -> (1,2) -> (1,3): the loop
        // closes from the last waypoint back to the first, not to the start.
        assert!(path > 3.99);
        let c = s.obstacles()[0].center;
        assert!(
            (c[0] - 1.0).abs() < 1e-9 && (c[1] - 3.0).abs() < 1e-9,
            "{c:?}"
        );
    }
}
