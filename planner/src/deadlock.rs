//! Deadlock breaking for the safety layer.
//!
//! Buffered Voronoi cells make symmetric crossings freeze: two robots facing
//! each other each find the best point of their cell straight ahead, on the
//! shared boundary, and neither may cross it. Four rules keep robots
//! moving; each only bends the point the robot plans towards (its sub-goal),
//! so EABC still chooses the step inside the safe region.
//!
//! 1. **Keep right ahead of a conflict.** A robot whose straight run at its
//!    goal would bring it into contact with a moving robot within a few
//!    ticks (that robot keeping its velocity, or heading straight at its
//!    own goal: a robot keeping right for a tick turns its velocity away
//!    and back, where it heads does not; one whose planner is lost
//!    holds, so only its velocity counts) aims a little to the right of
//!    its goal, if it meets that robot head-on or gives way to it
//!    crossing (below; one whose planner is lost cannot give way). Two
//!    robots meeting head-on both keep right and pass, and a ring
//!    converging on one point turns into a roundabout before it jams: the
//!    rule of the road, applied before the cells force it. Of two robots
//!    crossing, the one with farther to go to its goal stands on and the
//!    other gives way by keeping right, behind it: the one furthest from
//!    home is the one that sets the makespan. Both read the two distances
//!    from the same snapshot, so they agree. When they are about as far
//!    from home, both give way and keep right, sharing the avoidance (as
//!    ORCA shares it): one passes behind the other and the other in front.
//!    But where a moving obstacle's
//!    keep-out (the safety layer's) bars one of them from its next step
//!    home and the other is free on its course, the barred one gives way
//!    alone: it cannot go straight anyway, and sharing put a second turn
//!    on the free one. A robot giving way to one that
//!    stands on and crosses from its left passes behind it by turning
//!    left instead: keeping right in front of it runs alongside it. The
//!    one giving way turns as far as it takes to clear the other (up to a
//!    limit), but not onto an obstacle or a parked robot. Robots that have
//!    arrived are not conflicts; they are parked bodies to go round (rule
//!    2).
//! 2. **Detour when stalled.** A robot that has made almost no progress
//!    over a few ticks, while still far from its goal, plans towards its
//!    goal direction turned well to one side for a few ticks. Among robots
//!    the side is the right. A robot pinned against obstacles or parked
//!    robots (a wall between it and its goal, say) turns to the side with
//!    less of them ahead nearby, the way round the shorter end: the
//!    right-hand rule would send half the robots along a wall away from its
//!    door. A moving obstacle counts where it will be once the robot could
//!    have reached it and moved aside, so the detour passes behind it
//!    rather than racing it across the way. The detour ends early once
//!    a full step straight at the goal is inside the safe region again.
//!    It also ends early when it stalls in turn: the robot moves less than
//!    the stall fraction of what it could over a window (the detour leads
//!    into bodies: pinned), or comes no closer to its goal over a window
//!    (it is being carried along beside the robots or moving obstacles it
//!    meant to pass). A detour that
//!    bodies standing still (obstacles, arrived robots) sent to its side
//!    is not cut for coming no closer: along a wall to its door a robot
//!    comes no closer for a while.
//! 3. **Back off when detours fail.** A detour that starts less than one
//!    step closer to the goal than the previous one means the last one did
//!    not help (three robots wedged in a gap between obstacles, each
//!    detouring into the others): the next detour lasts twice as long, up
//!    to eight times, so that one of them gets through and frees the rest.
//!    A long detour still ends early when the way opens (rule 2); the
//!    count of failures stays, so the next one is as long again. A detour
//!    that obstacles sent to one side and that ended pinned makes the next
//!    one take the other side: that end is blocked. Among robots alone the
//!    side stays the right, so that all keep the same rule of the road.
//! 4. **Back away from a wedge.** A stalled robot within a step of contact
//!    with a moving robot that has farther to go, while a standing body is
//!    within a step of its own body, backs straight away from that robot
//!    for two ticks instead of detouring. Two robots crossing in a gap
//!    between obstacles hold each other there otherwise: each on the edge
//!    of an obstacle's security circle (the paper's penalty), each one's
//!    way home leading into the other, and each detour into a penalty.
//!    The one nearer home makes room; the other, with farther to go, is
//!    the one that sets the makespan.
//!
//! The rules only read the snapshot and the robot's own history, so they
//! are deterministic: the same snapshots give the same sub-goals. A
//! restarted planner starts with an empty history and needs a full window
//! before it detects a stall.

use crate::safety::{nearest_on_sweep, SafeRegion};
use crate::sight::{Extents, Sight};
use crate::step::straight_step;
use nalgebra::{Rotation2, Vector2};
use std::collections::VecDeque;

/// Ticks a robot wedged against another backs away (rule 4).
const RETREAT_TICKS: u32 = 2;
/// Ticks over which progress is judged.
const WINDOW: usize = 3;
/// Stalled: less than this fraction of the possible progress over the window.
const PROGRESS_FRACTION: f64 = 0.4;
/// Only robots farther than this many step radii from their goal stall or
/// keep right; closer ones are finishing, and a detour would only delay them.
const FAR_STEPS: f64 = 2.0;
/// Ticks a first detour lasts.
const DETOUR_TICKS: u32 = 4;
/// How far off the goal direction a detour heads.
const DETOUR_ANGLE: f64 = std::f64::consts::FRAC_PI_3;
/// At most this many doublings of a detour that keeps failing.
const MAX_BACKOFF: u32 = 3;
/// Obstacles whose surface is within this many metres of the robot decide
/// the side of a detour.
const OBSTACLE_RANGE: f64 = 1.0;
/// Ticks ahead in which a predicted contact with a moving robot counts as
/// a conflict.
const CONFLICT_HORIZON_TICKS: f64 = 5.0;
/// Head-on: the other robot's velocity is at least 135 degrees off this
/// robot's (the cosine of that angle).
const HEAD_ON_COS: f64 = -std::f64::consts::FRAC_1_SQRT_2;
/// How far off the goal direction a robot in conflict aims at least: to
/// the right, or to the left behind a robot crossing from there that
/// stands on.
const KEEP_RIGHT_ANGLE: f64 = 15.0 * std::f64::consts::PI / 180.0;
/// The steps by which it turns further, while a robot crossing that it
/// gives way to is still in its way.
const KEEP_RIGHT_STEP: f64 = 5.0 * std::f64::consts::PI / 180.0;
/// At most this many of them (so at most 45 degrees).
const KEEP_RIGHT_STEPS: u32 = 6;
/// Of two robots crossing, the one with more than this many step radii
/// farther to go to its goal stands on; closer than that, the rule of the
/// road decides.
const PRIORITY_STEPS: f64 = 2.0;

/// A robot or obstacle as the world last saw it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MovingBody {
    pub position: Vector2<f64>,
    /// m/s; zero for a static obstacle or an arrived robot.
    pub velocity: Vector2<f64>,
    pub radius: f64,
}

/// A robot still moving, along one course it may keep ([`courses`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MovingRobot {
    pub course: MovingBody,
    /// Metres from the robot to its goal, as the snapshot has it; infinite
    /// for a robot that cannot give way ([`lost`]). Of two
    /// robots crossing, the one with farther to go stands on.
    pub to_go: f64,
}

/// What one robot's deadlock breaking reads at one tick.
#[derive(Clone, Copy, Debug)]
pub struct DeadlockInputs<'a> {
    pub tick: u64,
    pub position: Vector2<f64>,
    /// This robot's body radius.
    pub radius: f64,
    pub goal: Vector2<f64>,
    /// r, the step radius: the farthest the robot gets in one tick.
    pub step_radius: f64,
    /// Seconds per tick.
    pub dt: f64,
    /// Clearance kept beyond the bodies, metres (the safety layer's).
    pub margin: f64,
    /// Seconds ahead that the safety layer keeps a robot out of a moving
    /// obstacle's way (its horizon, [`crate::safety::obstacle_horizon`]).
    pub keep_out: f64,
    /// The other robots still moving: conflicts to keep right of, each
    /// once for each course it may keep ([`courses`]).
    pub robots: &'a [MovingRobot],
    /// Obstacles and robots that have arrived: they decide the side of a
    /// detour (far ones are ignored), and moving obstacles the right of
    /// way of two robots about as far from home ([`barred`]).
    pub bodies: &'a [MovingBody],
    /// This tick's safe region: a detour ends once the way is open.
    pub region: &'a SafeRegion,
}

/// How far from the robot a centre can lie and still matter to deadlock
/// breaking. A robot matters as a conflict (contact within the horizon,
/// on its velocity or on its way home at full speed, [`courses`]) or,
/// arrived, as a body beside a detour; an obstacle where it will be
/// within the horizon and the time to move aside by the clearance (see
/// [`side_weights`]), and only within [`OBSTACLE_RANGE`] of its surface.
/// Either also matters as a body under the end of a step turned to give
/// way ([`give_way_angle`]). A moving obstacle matters as well where it
/// bars a robot in sight, or this one, from its course (the right of way
/// of two robots about as far from home, [`barring_reach`]). The
/// arguments are as in [`DeadlockInputs`].
pub fn sight(
    step_radius: f64,
    dt: f64,
    radius: f64,
    margin: f64,
    keep_out: f64,
    e: &Extents,
) -> Sight {
    let near = conflict_sight(step_radius, dt, radius, margin, e);
    let tick = step_radius.max(e.robot_speed * dt);
    Sight {
        obstacles: near
            .obstacles
            .max(barring_reach(near.robots, tick, margin, keep_out, e)),
        ..near
    }
}

/// [`sight`] for conflicts, detours and turns: everything but the bodies
/// that bar a robot in sight from its course.
fn conflict_sight(step_radius: f64, dt: f64, radius: f64, margin: f64, e: &Extents) -> Sight {
    let horizon = CONFLICT_HORIZON_TICKS * dt;
    let speed = step_radius / dt;
    // The others' courses: their velocity, and home at full speed however
    // slowly they move now ([`courses`]; at the start, every robot stands).
    let closing = speed + e.robot_speed.max(speed);
    let conflict = radius + e.robot_radius + margin + closing * horizon;
    let clear_time = clear_time(radius, e.obstacle_radius, margin, speed);
    // Where a turned step could end on a body (give_way_angle).
    let step_end = step_radius + radius + margin;
    let robots = conflict
        .max(OBSTACLE_RANGE + e.robot_radius)
        .max(step_end + e.robot_radius);
    let obstacles =
        (OBSTACLE_RANGE + e.obstacle_radius + e.obstacle_speed * (horizon + clear_time))
            .max(step_end + e.obstacle_radius);
    Sight { robots, obstacles }
}

/// How far from the robot a moving obstacle's centre can lie and still
/// bar a robot in sight (its centre within `robots`) from a tick along
/// its course (at most `tick` long; [`barred_course`]), or this robot
/// from its step home: the obstacle's body, its travel over the keep-out
/// horizon, the margin and the robot's body beyond the tick's end. Zero
/// where no obstacle moves.
fn barring_reach(robots: f64, tick: f64, margin: f64, keep_out: f64, e: &Extents) -> f64 {
    if e.obstacle_speed > 0.0 {
        robots + tick + e.robot_radius + margin + e.obstacle_radius + e.obstacle_speed * keep_out
    } else {
        0.0
    }
}

/// One robot's progress history and current detour.
#[derive(Clone, Debug, Default)]
pub struct DeadlockBreaker {
    /// Distances to the goal and positions, newest last, over at most a
    /// window: of the straight run while not on a detour (whether it
    /// stalls), of the detour while on one (whether it stalls in turn).
    history: VecDeque<(f64, Vector2<f64>)>,
    last_tick: Option<u64>,
    detour_left: u32,
    /// Radians, negative for right: the turn of the current detour.
    detour_turn: f64,
    detours: u64,
    /// Distance to the goal when the last detour started.
    last_detour_distance: f64,
    /// Detours in a row that each started less than a step closer.
    failed_detours: u32,
    /// Whether the rule of the road (no obstacle) chose the current or
    /// last detour's side.
    detour_by_road: bool,
    /// Whether bodies standing still weighed on the current detour's side
    /// (or it took the other side after a pinned one).
    detour_along_still: bool,
    /// Whether the last detour ended because it was pinned.
    detour_pinned: bool,
}

/// Why a detour ends before its time, besides the way opening.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum DetourStall {
    /// The robot barely moves: the detour leads into bodies.
    Pinned,
    /// A detour that no standing body chose and that brings the robot
    /// no closer.
    Carried,
}

impl DeadlockBreaker {
    pub fn new() -> Self {
        Self::default()
    }

    /// Detours taken so far.
    pub fn detours(&self) -> u64 {
        self.detours
    }

    /// Whether the detour goes on next tick (after [`Self::goal`]).
    pub fn on_detour(&self) -> bool {
        self.detour_left > 0
    }

    /// The point to plan towards: the goal, or a sub-goal beside it. Call
    /// once per planned tick, in tick order.
    pub fn goal(&mut self, inputs: &DeadlockInputs) -> Vector2<f64> {
        let DeadlockInputs {
            tick,
            position,
            goal,
            step_radius,
            ..
        } = *inputs;
        // A gap in the ticks (the robot held, or the planner restarted)
        // makes the history meaningless.
        if self.last_tick.is_some_and(|t| tick != t + 1) {
            self.history.clear();
        }
        self.last_tick = Some(tick);
        let to_goal = goal - position;
        let distance = to_goal.norm();
        if !(distance.is_finite() && step_radius.is_finite() && step_radius > 0.0) {
            return goal;
        }
        let turned = |angle: f64| position + Rotation2::new(angle) * to_goal;
        if self.detour_left > 0 && way_open(inputs) {
            self.detour_left = 0;
            self.history.clear();
        }
        if self.detour_left > 0 {
            self.remember(distance, position);
            if let Some(stall) = self.detour_stall(distance, position, step_radius) {
                // Back to the goal; a new stall, a window on, starts the
                // next detour.
                self.detour_left = 0;
                self.detour_pinned = stall == DetourStall::Pinned;
                self.history.clear();
                self.remember(distance, position);
                return goal;
            }
            self.detour_left -= 1;
            if self.detour_left == 0 {
                // The straight run's window starts after the detour.
                self.history.clear();
            }
            return turned(self.detour_turn);
        }
        self.remember(distance, position);
        if distance <= FAR_STEPS * step_radius {
            return goal;
        }
        let stalled = self.history.len() > WINDOW
            && self.history[0].0 - distance < PROGRESS_FRACTION * WINDOW as f64 * step_radius;
        if stalled {
            if self.detours > 0 && distance > self.last_detour_distance - step_radius {
                self.failed_detours += 1;
            } else {
                self.failed_detours = 0;
            }
            self.detours += 1;
            self.last_detour_distance = distance;
            self.history.clear();
            self.detour_left = (DETOUR_TICKS << self.failed_detours.min(MAX_BACKOFF)) - 1;
            let blocked_end = self.detour_pinned && !self.detour_by_road;
            self.detour_pinned = false;
            if let Some(away) = wedged_against(inputs, distance) {
                // Rule 4: back away from the robot for the rest of this
                // tick and the next. Like a detour that standing bodies
                // chose, it is not cut for bringing the robot no closer,
                // and one that ends pinned sends the next to the mirror
                // side.
                self.detour_turn = to_goal.perp(&away).atan2(to_goal.dot(&away));
                self.detour_by_road = false;
                self.detour_along_still = true;
                self.detour_left = self.detour_left.min(RETREAT_TICKS - 1);
            } else if blocked_end {
                // Obstacles chose the last side and it led nowhere.
                self.detour_turn = -self.detour_turn;
                self.detour_by_road = false;
                self.detour_along_still = true;
            } else {
                let weight = side_weights(inputs, to_goal);
                self.detour_by_road = weight.all == 0.0;
                self.detour_along_still = weight.still != 0.0;
                self.detour_turn = if weight.all < 0.0 {
                    DETOUR_ANGLE // more obstacle on the right: go left
                } else {
                    -DETOUR_ANGLE // more on the left, or the rule of the road
                };
            }
            return turned(self.detour_turn);
        }
        if let Some(side) = conflict_side(inputs, to_goal, distance) {
            return turned(give_way_angle(inputs, to_goal, distance, side));
        }
        goal
    }

    /// Adds this tick to the history, keeping a window of it.
    fn remember(&mut self, distance: f64, position: Vector2<f64>) {
        self.history.push_back((distance, position));
        if self.history.len() > WINDOW + 1 {
            self.history.pop_front();
        }
    }

    /// Whether, over the last window of the current detour (its history),
    /// the detour stalled.
    fn detour_stall(
        &self,
        distance: f64,
        position: Vector2<f64>,
        step_radius: f64,
    ) -> Option<DetourStall> {
        if self.history.len() <= WINDOW {
            return None;
        }
        let (then_distance, then_position) = self.history[0];
        let possible = WINDOW as f64 * step_radius;
        if (position - then_position).norm() < PROGRESS_FRACTION * possible {
            Some(DetourStall::Pinned)
        } else if !self.detour_along_still && then_distance - distance <= 0.0 {
            Some(DetourStall::Carried)
        } else {
            None
        }
    }
}

/// Whether a full step (or the rest of the way) straight at the goal lies
/// in the safe region: the step the planner offers beside EABC's point
/// ([`straight_step`], a hair inside the step disk).
fn way_open(inputs: &DeadlockInputs) -> bool {
    straight_step(inputs.position, inputs.goal, inputs.step_radius)
        .is_some_and(|step| inputs.region.contains_point(step))
}

/// The courses along which deadlock breaking looks for a conflict with a
/// robot still moving: the velocity it has, and straight at its goal at
/// full speed (less when the goal is nearer than a step). The velocity
/// alone is fooled by the robot's own manoeuvres: a ring of robots that all
/// keep right for a tick sees no conflict on the next, all turn back in,
/// and conflict again on the one after, a zig-zag that costs a unicycle a
/// turn every tick. Where it heads is what it returns to.
pub fn courses(
    body: MovingBody,
    goal: Vector2<f64>,
    step_radius: f64,
    dt: f64,
) -> [MovingRobot; 2] {
    let to = goal - body.position;
    let distance = to.norm();
    let speed = step_radius / dt;
    let home = if distance > 1e-12 {
        to * (speed.min(distance / dt) / distance)
    } else {
        Vector2::zeros()
    };
    let robot = |course| MovingRobot {
        course,
        to_go: distance,
    };
    [
        robot(body),
        robot(MovingBody {
            velocity: home,
            ..body
        }),
    ]
}

/// A robot whose planner is lost, as deadlock breaking sees it: no planner
/// steers it home, so it brakes and holds until one rejoins. Only where it
/// is and its velocity count, and it cannot give way.
pub fn lost(body: MovingBody) -> MovingRobot {
    MovingRobot {
        course: body,
        to_go: f64::INFINITY,
    }
}

/// Whether this robot should give way, and to which side: driving at
/// full speed straight at its goal (`to_goal`, of length `distance`) would
/// bring it into contact with a moving robot within the conflict horizon,
/// if that robot kept its course, and that robot is met head-on or is one
/// this robot gives way to when crossing. Of two robots crossing, the one
/// with farther to go to its goal (by more than [`PRIORITY_STEPS`] step
/// radii) stands on: both read the same two distances from the same
/// snapshot, so they agree, and the robot that sets the makespan is the
/// one furthest from home. About as far as each other, both give way,
/// sharing the avoidance. The robot stops at its goal, so the horizon ends
/// there too: robots crossing beyond the goal are no conflict.
///
/// The side is the left when the first contact among the robots crossing
/// is with one that stands on and comes from the left: the robot passes
/// behind it. Keeping right in front of a robot crossing from the left
/// runs alongside it, and each tick's turn right to clear it only keeps
/// the two abreast. A pair about as far
/// from home both keep right: one turning left and the other right would
/// head them straight at each other. Otherwise, and for a robot met
/// head-on, the right. `None`: no conflict.
fn conflict_side(inputs: &DeadlockInputs, to_goal: Vector2<f64>, distance: f64) -> Option<Side> {
    let run = Run::new(inputs, to_goal, distance)?;
    let left_of = |v: Vector2<f64>| to_goal.perp(&v) > 0.0;
    let mut conflict = false;
    // The first contact with a robot crossing: when, and whether to pass
    // behind it on the left.
    let mut first_crossing: Option<(f64, bool)> = None;
    for robot in inputs.robots {
        let head_on = run.head_on(robot);
        let way = run.right_of_way(inputs, robot);
        if way == RightOfWay::Mine && !head_on {
            continue;
        }
        let Some(t) = run.contact_time(inputs, robot, run.preferred) else {
            continue;
        };
        conflict = true;
        if !head_on && first_crossing.is_none_or(|(first, _)| t < first) {
            let o = &robot.course;
            let from_left = left_of(o.position - inputs.position) && left_of(-o.velocity);
            first_crossing = Some((t, way == RightOfWay::Theirs && from_left));
        }
    }
    conflict.then_some(if first_crossing.is_some_and(|(_, left)| left) {
        Side::Left
    } else {
        Side::Right
    })
}

/// Whether a tick at `velocity` from `position` ends where the safety
/// layer keeps a robot of body `radius` out: within the bodies and the
/// margin of the way a moving obstacle sweeps over the layer's horizon
/// if it keeps its velocity (the layer also knows where the obstacle's
/// course turns; this decides a right of way, not the guarantee).
fn barred(
    inputs: &DeadlockInputs,
    position: Vector2<f64>,
    velocity: Vector2<f64>,
    radius: f64,
) -> bool {
    let end = position + velocity * inputs.dt;
    inputs.bodies.iter().any(|b| {
        let sweep = b.velocity * inputs.keep_out;
        let sweep2 = sweep.norm_squared();
        if sweep2 <= 0.0 || sweep2.is_nan() {
            return false; // standing bodies bar no way here
        }
        (nearest_on_sweep(b.position, sweep, end) - end).norm() < b.radius + radius + inputs.margin
    })
}

/// [`barred`] for a tick of another robot along its course.
fn barred_course(inputs: &DeadlockInputs, robot: &MovingRobot) -> bool {
    let o = &robot.course;
    barred(inputs, o.position, o.velocity, o.radius)
}

/// Of two robots crossing, which stands on ([`Run::right_of_way`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum RightOfWay {
    /// This robot stands on; the other gives way.
    Mine,
    /// The other stands on; this robot gives way alone.
    Theirs,
    /// Both give way.
    Shared,
}

/// A robot's straight run at its goal, as [`conflict_side`] and
/// [`Run::meets_crossing`] judge the others against it.
struct Run {
    /// m/s, full speed.
    speed: f64,
    /// Full speed straight at the goal.
    preferred: Vector2<f64>,
    /// Seconds: the conflict horizon, or the time to the goal if sooner.
    horizon: f64,
    /// Metres from the goal.
    distance: f64,
    /// Metres: how much farther from home than this robot another robot
    /// must be to stand on.
    priority: f64,
    /// Whether a moving obstacle's keep-out bars this robot's next step
    /// home ([`barred`]).
    barred: bool,
}

impl Run {
    /// `None` for a tick length that is not a positive number: no run to
    /// judge, so no conflict.
    fn new(inputs: &DeadlockInputs, to_goal: Vector2<f64>, distance: f64) -> Option<Self> {
        if !(inputs.dt.is_finite() && inputs.dt > 0.0) {
            return None;
        }
        let speed = inputs.step_radius / inputs.dt;
        // As the others see this robot's way home ([`courses`]).
        let home = to_goal * (speed.min(distance / inputs.dt) / distance);
        Some(Self {
            speed,
            preferred: to_goal * (speed / distance),
            horizon: (CONFLICT_HORIZON_TICKS * inputs.dt).min(distance / speed),
            distance,
            priority: PRIORITY_STEPS * inputs.step_radius,
            barred: barred(inputs, inputs.position, home, inputs.radius),
        })
    }

    fn head_on(&self, robot: &MovingRobot) -> bool {
        let v = robot.course.velocity;
        v.dot(&self.preferred) <= HEAD_ON_COS * v.norm() * self.speed
    }

    /// Which of this robot and `robot`, crossing, stands on. The one
    /// farther from home by more than the lead; about as far from home,
    /// the one free to go on while a moving obstacle bars the other (this
    /// one on its next step home, the other on its course,
    /// [`barred_course`]); otherwise neither, and both give way.
    fn right_of_way(&self, inputs: &DeadlockInputs, robot: &MovingRobot) -> RightOfWay {
        if self.distance > robot.to_go + self.priority {
            RightOfWay::Mine
        } else if robot.to_go > self.distance + self.priority {
            RightOfWay::Theirs
        } else if robot.to_go.is_nan() {
            RightOfWay::Shared // no distance to compare
        } else {
            match (self.barred, barred_course(inputs, robot)) {
                (false, true) => RightOfWay::Mine,
                (true, false) => RightOfWay::Theirs,
                _ => RightOfWay::Shared,
            }
        }
    }

    /// Whether driving at full speed along `aim` (the goal direction
    /// turned, of the run's length) still meets, within the conflict
    /// horizon, a robot crossing that this robot gives way to
    /// ([`conflict_side`]): what a turn to give way must clear. Robots met
    /// head-on are left out; both keep right, so the least turn does for
    /// them.
    fn meets_crossing(&self, inputs: &DeadlockInputs, aim: Vector2<f64>) -> bool {
        let aimed = aim * (self.speed / self.distance);
        inputs.robots.iter().any(|robot| {
            !self.head_on(robot)
                && self.right_of_way(inputs, robot) != RightOfWay::Mine
                && self.contact_time(inputs, robot, aimed).is_some()
        })
    }

    /// Seconds to the predicted contact with `robot` on its course while
    /// this robot drives at `aimed`: the time of closest approach within
    /// the horizon, if the bodies touch there (within the margin).
    fn contact_time(
        &self,
        inputs: &DeadlockInputs,
        robot: &MovingRobot,
        aimed: Vector2<f64>,
    ) -> Option<f64> {
        let o = &robot.course;
        let rel = o.position - inputs.position;
        let closing = o.velocity - aimed;
        let speed2 = closing.norm_squared();
        if speed2 == 0.0 {
            return None; // the same velocity: the gap never changes
        }
        let t = (-rel.dot(&closing) / speed2).clamp(0.0, self.horizon);
        (t > 0.0 && (rel + closing * t).norm() < inputs.radius + o.radius + inputs.margin)
            .then_some(t)
    }
}

/// Whether this stalled robot is wedged against a moving robot and should
/// back away from it (deadlock rule 4): the other is within a step of
/// contact and farther from home (it gets the way), and a standing body
/// (an obstacle or an arrived robot) is within a step of this robot's
/// body, so that the two hold each other against it. The direction away
/// from the nearest such robot, if any.
fn wedged_against(inputs: &DeadlockInputs, distance: f64) -> Option<Vector2<f64>> {
    let position = inputs.position;
    let step_end = inputs.step_radius + inputs.radius + inputs.margin;
    let beside_body = inputs.bodies.iter().any(|b| {
        b.velocity == Vector2::zeros() && (b.position - position).norm() - b.radius < step_end
    });
    if !beside_body {
        return None;
    }
    inputs
        .robots
        .iter()
        .filter(|o| {
            let reach = step_end + o.course.radius;
            (o.course.position - position).norm() < reach
                && distance < o.to_go
                && o.to_go.is_finite()
        })
        .map(|o| position - o.course.position)
        .min_by(|a, b| a.norm().total_cmp(&b.norm()))
}

/// Which way a robot giving way turns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    /// Keep right: the rule of the road, and behind a robot crossing from
    /// the right.
    Right,
    /// Behind a robot that stands on, crossing from the left
    /// ([`conflict_side`]).
    Left,
}

/// How far off its goal direction a robot in conflict aims, in radians,
/// positive to the left: [`KEEP_RIGHT_ANGLE`] to `side`, or further in
/// steps while its straight run along the turned direction still meets a
/// crossing robot it gives way to, so that it clears that robot rather
/// than running into it. A robot met head-on keeps right too, so the
/// least angle does for that pair. The turn stops before its step would
/// end on a standing body (an obstacle or an arrived robot, within the
/// clearance): turning into bodies wedges robots among them.
fn give_way_angle(
    inputs: &DeadlockInputs,
    to_goal: Vector2<f64>,
    distance: f64,
    side: Side,
) -> f64 {
    let sign = match side {
        Side::Right => -1.0,
        Side::Left => 1.0,
    };
    let step = inputs.step_radius.min(distance) / distance;
    let turned = |angle: f64| Rotation2::new(sign * angle) * to_goal;
    let on_body = |aim: Vector2<f64>| {
        let end = inputs.position + aim * step;
        inputs
            .bodies
            .iter()
            .any(|b| (b.position - end).norm() < b.radius + inputs.radius + inputs.margin)
    };
    // One run for every turn tried: its right of way reads the bodies.
    let run = Run::new(inputs, to_goal, distance);
    let meets = |aim: Vector2<f64>| run.as_ref().is_some_and(|r| r.meets_crossing(inputs, aim));
    let (mut angle, mut aim) = (KEEP_RIGHT_ANGLE, turned(KEEP_RIGHT_ANGLE));
    for _ in 0..KEEP_RIGHT_STEPS {
        if !meets(aim) {
            break;
        }
        let next = angle + KEEP_RIGHT_STEP;
        let next_aim = turned(next);
        if on_body(next_aim) {
            break;
        }
        (angle, aim) = (next, next_aim);
    }
    sign * angle
}

/// The time a robot (body `radius`, keeping `margin`) at `speed` needs to
/// move aside by its clearance from a body of radius `other`: how much
/// longer [`side_weights`] carries a moving obstacle on, and so how much
/// farther [`sight`] reaches.
fn clear_time(radius: f64, other: f64, margin: f64, speed: f64) -> f64 {
    (other + radius + margin) / speed
}

/// How much nearby obstacle lies ahead on the left minus on the right of
/// the goal direction, each obstacle weighted by its closeness. A moving
/// obstacle counts where it will be once the robot could have reached it
/// (at most the conflict horizon ahead) and then moved aside by the
/// clearance, so the detour passes behind it instead of racing it across
/// the robot's path. That second time decides the race: to pass a body at
/// lateral offset y (> 0 left) that moves sideways at v, with clearance c
/// and speed s, going left takes (c + y) / (s - v) and going right
/// (c - y) / (s + v); left is quicker exactly when y + v c / s < 0, when
/// the body carried on for c / s is on the right. `still` is the part of
/// that weight that bodies standing still make.
fn side_weights(inputs: &DeadlockInputs, to_goal: Vector2<f64>) -> SideWeights {
    let speed = inputs.step_radius / inputs.dt;
    let horizon = CONFLICT_HORIZON_TICKS * inputs.dt;
    let weighed = inputs.bodies.iter().filter_map(|o| {
        let now = o.position - inputs.position;
        let reach_time = ((now.norm() - o.radius).max(0.0) / speed).min(horizon);
        let t = reach_time + clear_time(inputs.radius, o.radius, inputs.margin, speed);
        let d = if t.is_finite() {
            now + o.velocity * t
        } else {
            now
        };
        let surface = d.norm() - o.radius;
        let ahead = d.dot(&to_goal) > 0.0;
        (ahead && surface < OBSTACLE_RANGE).then(|| {
            // > 0: left. Dead ahead (side 0, of either sign) favours
            // neither side.
            let side = to_goal.perp(&d);
            let sign = if side > 0.0 {
                1.0
            } else if side < 0.0 {
                -1.0
            } else {
                0.0
            };
            (
                sign * (OBSTACLE_RANGE - surface.max(0.0)),
                o.velocity == Vector2::zeros(),
            )
        })
    });
    let mut weights = SideWeights::default();
    for (weight, standing) in weighed {
        weights.all += weight;
        if standing {
            weights.still += weight;
        }
    }
    weights
}

/// How much nearby body lies on the left minus on the right of the way
/// ahead ([`side_weights`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct SideWeights {
    /// Of every body: > 0 means more on the left.
    all: f64,
    /// Of the bodies standing still alone.
    still: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::safety::{Body, SafetyInputs};

    const R: f64 = 0.146;

    /// The region of a robot at `position` with these robots around it.
    fn region(position: Vector2<f64>, robots: &[Body]) -> SafeRegion {
        SafeRegion::new(&SafetyInputs {
            position,
            radius: 0.1,
            step_radius: R,
            robots,
            obstacles: &[],
            dt: 1.0,
            margin: 0.01,
            turn_around: 0.0,
            velocity: Vector2::zeros(),
        })
    }

    /// A robot right in front (towards +x) that blocks a straight step.
    fn blocker_ahead(position: Vector2<f64>) -> Body {
        Body::still(position + Vector2::new(0.25, 0.0), 0.1)
    }

    fn inputs<'a>(
        tick: u64,
        position: Vector2<f64>,
        goal: Vector2<f64>,
        robots: &'a [MovingRobot],
        bodies: &'a [MovingBody],
        region: &'a SafeRegion,
    ) -> DeadlockInputs<'a> {
        DeadlockInputs {
            tick,
            position,
            radius: 0.1,
            goal,
            step_radius: R,
            dt: 1.0,
            margin: 0.01,
            keep_out: 4.0,
            robots,
            bodies,
            region,
        }
    }

    /// Moving robots as far from their goals as `to_go`, each on the one
    /// course given.
    fn moving(bodies: &[MovingBody], to_go: f64) -> Vec<MovingRobot> {
        bodies
            .iter()
            .map(|&course| MovingRobot { course, to_go })
            .collect()
    }

    /// Where [`stuck`] robots head.
    const STUCK_GOAL: Vector2<f64> = Vector2::new(10.0, 0.0);

    /// The sub-goals, tick by tick, of a robot heading for [`STUCK_GOAL`]
    /// at `path(tick)`, with a robot always just ahead of it on its way.
    fn blocked_on(
        b: &mut DeadlockBreaker,
        ticks: u64,
        path: impl Fn(u64) -> Vector2<f64>,
        bodies: &[MovingBody],
    ) -> Vec<Vector2<f64>> {
        let goal = STUCK_GOAL;
        (0..ticks)
            .map(|t| {
                let p = path(t);
                let ahead = Body::still(p + (goal - p).normalize() * 0.25, 0.1);
                b.goal(&inputs(t, p, goal, &[], bodies, &region(p, &[ahead])))
            })
            .collect()
    }

    /// The sub-goals, tick by tick, of a blocked robot at the origin that
    /// never moves, heading for [`STUCK_GOAL`].
    fn stuck(b: &mut DeadlockBreaker, ticks: u64, bodies: &[MovingBody]) -> Vec<Vector2<f64>> {
        blocked_on(b, ticks, |_| Vector2::zeros(), bodies)
    }

    /// A blocked robot that moves a full step a tick round its goal, 10 m
    /// off, coming 2 mm closer each tick: not pinned, never carried away,
    /// but no detour brings it a step closer.
    fn sliding(t: u64) -> Vector2<f64> {
        let angle = std::f64::consts::PI - R / 10.0 * t as f64;
        STUCK_GOAL + (10.0 - 0.002 * t as f64) * Vector2::new(angle.cos(), angle.sin())
    }

    /// The lengths of the runs of detour ticks, in order.
    fn detour_runs(goals: &[Vector2<f64>]) -> Vec<u32> {
        let mut runs = Vec::new();
        let mut run = 0;
        for g in goals {
            if *g != STUCK_GOAL {
                run += 1;
            } else if run > 0 {
                runs.push(run);
                run = 0;
            }
        }
        runs
    }

    /// Whether the sub-goal turns right of the goal direction from `p`.
    fn turns_right(p: Vector2<f64>, sub_goal: Vector2<f64>) -> bool {
        let (to_goal, to_sub) = (STUCK_GOAL - p, sub_goal - p);
        to_goal.perp(&to_sub) < 0.0
    }

    #[test]
    fn a_robot_making_progress_keeps_its_goal() {
        let mut b = DeadlockBreaker::new();
        let goal = Vector2::new(10.0, 0.0);
        for t in 0..20 {
            let p = Vector2::new(t as f64 * R, 0.0);
            let open = region(p, &[]);
            assert_eq!(b.goal(&inputs(t, p, goal, &[], &[], &open)), goal);
        }
        assert_eq!(b.detours(), 0);
    }

    #[test]
    fn a_stalled_robot_detours_right_for_a_few_ticks_then_resumes() {
        let mut b = DeadlockBreaker::new();
        let goals = stuck(&mut b, WINDOW as u64 + DETOUR_TICKS as u64 + 1, &[]);
        let goal = Vector2::new(10.0, 0.0);
        let detour: Vec<usize> = (0..goals.len()).filter(|&t| goals[t] != goal).collect();
        assert_eq!(
            detour,
            (WINDOW..WINDOW + DETOUR_TICKS as usize).collect::<Vec<_>>()
        );
        for &t in &detour {
            // To the right of the goal direction: negative y here.
            let g = goals[t];
            assert!(g.y < 0.0 && g.x > 0.0, "{g:?}");
            assert!((g.norm() - 10.0).abs() < 1e-9);
        }
        assert_eq!(b.detours(), 1);
    }

    #[test]
    fn a_stalled_robot_wedged_beside_an_obstacle_backs_away_from_the_one_with_farther_to_go() {
        // Stuck at the origin, heading +x; another robot 0.25 m ahead and
        // to the left (within a step of contact), an obstacle 0.1 m beyond
        // this robot's body on its right.
        let other = MovingBody {
            position: Vector2::new(0.2, 0.15),
            velocity: Vector2::zeros(),
            radius: 0.1,
        };
        let obstacle = MovingBody {
            position: Vector2::new(0.0, -0.45),
            velocity: Vector2::zeros(),
            radius: 0.25,
        };
        let first_detour = |to_go: f64, bodies: &[MovingBody]| {
            let robots = moving(&[other], to_go);
            let mut b = DeadlockBreaker::new();
            let p = Vector2::zeros();
            let held = region(p, &[blocker_ahead(p)]);
            let goals: Vec<_> = (0..=WINDOW as u64 + RETREAT_TICKS as u64)
                .map(|t| b.goal(&inputs(t, p, STUCK_GOAL, &robots, bodies, &held)))
                .collect();
            goals[WINDOW..].to_vec()
        };
        let mine = STUCK_GOAL.norm();
        // The other is farther from home: back straight away from it for
        // RETREAT_TICKS ticks, then homewards again (keeping right of the
        // robot, which stands still in its way).
        let away = -other.position.normalize();
        let g = first_detour(mine + 0.01, &[obstacle]);
        for sub_goal in &g[..RETREAT_TICKS as usize] {
            assert!((sub_goal.normalize() - away).norm() < 1e-9, "{g:?}");
        }
        let home = g[RETREAT_TICKS as usize];
        assert!(home.y.atan2(home.x).abs() < DETOUR_ANGLE, "{g:?}");
        // Nearer home, or with no standing body beside: the usual detour,
        // a fixed angle off the goal direction.
        for g in [
            first_detour(mine - 0.01, &[obstacle]),
            first_detour(mine + 0.01, &[]),
        ] {
            let angle = g[0].y.atan2(g[0].x).abs();
            assert!((angle - DETOUR_ANGLE).abs() < 1e-9, "{g:?}");
        }
    }

    #[test]
    fn a_detour_ends_once_the_way_is_open() {
        let mut b = DeadlockBreaker::new();
        let goal = Vector2::new(10.0, 0.0);
        let p = Vector2::zeros();
        let blocked = region(p, &[blocker_ahead(p)]);
        for t in 0..=WINDOW as u64 {
            b.goal(&inputs(t, p, goal, &[], &[], &blocked));
        }
        assert!(b.on_detour());
        // The blocker has gone: the next tick heads for the goal again.
        let open = region(p, &[]);
        let t = WINDOW as u64 + 1;
        assert_eq!(b.goal(&inputs(t, p, goal, &[], &[], &open)), goal);
        assert!(!b.on_detour());
    }

    #[test]
    fn detours_that_do_not_help_grow_longer() {
        let mut b = DeadlockBreaker::new();
        let goals = blocked_on(&mut b, 200, sliding, &[]);
        let runs = detour_runs(&goals);
        let d = DETOUR_TICKS;
        assert_eq!(runs[..5], [d, 2 * d, 4 * d, 8 * d, 8 * d], "{runs:?}");
    }

    /// A robot that cannot move at all: every detour longer than a window
    /// ends once a window of it has passed without the robot moving, and
    /// among robots alone every detour keeps right.
    #[test]
    fn a_pinned_detour_ends_after_a_window() {
        let mut b = DeadlockBreaker::new();
        let goals = stuck(&mut b, 60, &[]);
        let runs = detour_runs(&goals);
        // The first detour is over before a window of it has passed.
        let cut = WINDOW as u32 + 1;
        assert_eq!(runs[..4], [DETOUR_TICKS, cut, cut, cut], "{runs:?}");
        let p = Vector2::zeros();
        assert!(goals
            .iter()
            .filter(|&&g| g != STUCK_GOAL)
            .all(|&g| turns_right(p, g)));
    }

    /// Pinned on a wall, a robot turns towards the wall's short end; when
    /// that detour ends pinned, the next one takes the other side, and the
    /// sides go on alternating while every detour ends pinned.
    #[test]
    fn a_detour_pinned_by_obstacles_takes_the_other_side_next() {
        let wall = wall_right_of_the_way();
        let mut b = DeadlockBreaker::new();
        let goals = stuck(&mut b, 60, &wall);
        let p = Vector2::zeros();
        let mut sides = Vec::new();
        for (t, g) in goals.iter().enumerate() {
            if *g != STUCK_GOAL && (t == 0 || goals[t - 1] == STUCK_GOAL) {
                sides.push(turns_right(p, *g));
            }
        }
        // The first detour lasts less than a window, so it ends on time:
        // the second keeps its side.
        assert_eq!(sides[..5], [true, true, false, true, false], "{sides:?}");
    }

    /// A robot whose detour moves it at full speed square to its goal, so
    /// that it comes no closer: among robots alone, or sent by obstacles
    /// that move, the detour ends after a window; sent along a wall by the
    /// wall, it lasts its time.
    #[test]
    fn a_detour_that_brings_the_robot_no_closer_ends_unless_standing_bodies_chose_it() {
        // Along y, away from the wall's long side; the goal stays ahead.
        let across = |t: u64| Vector2::new(0.0, -R * t.saturating_sub(WINDOW as u64) as f64);
        let first_run = |bodies: &[MovingBody]| {
            let mut b = DeadlockBreaker::new();
            detour_runs(&blocked_on(&mut b, 40, across, bodies))[..2].to_vec()
        };
        // Before the first stall the robot stands still.
        let cut = WINDOW as u32 + 1;
        assert_eq!(first_run(&[]), [DETOUR_TICKS, cut]);
        assert_eq!(
            first_run(&wall_right_of_the_way()),
            [DETOUR_TICKS, 2 * DETOUR_TICKS]
        );
        // The same posts drifting at 1 cm/s still send it right, but carry.
        let drifting: Vec<MovingBody> = wall_right_of_the_way()
            .into_iter()
            .map(|o| MovingBody {
                velocity: Vector2::new(0.0, 0.01),
                ..o
            })
            .collect();
        let mut b = DeadlockBreaker::new();
        let goals = blocked_on(&mut b, 40, across, &drifting);
        assert!(turns_right(across(WINDOW as u64), goals[WINDOW]));
        assert_eq!(detour_runs(&goals)[..2], [DETOUR_TICKS, cut]);
    }

    #[test]
    fn a_robot_near_its_goal_never_detours() {
        let mut b = DeadlockBreaker::new();
        let goal = Vector2::new(0.2, 0.0);
        let p = Vector2::zeros();
        let blocked = region(p, &[blocker_ahead(p)]);
        let oncoming = moving(
            &[MovingBody {
                position: Vector2::new(0.6, 0.0),
                velocity: Vector2::new(-R, 0.0),
                radius: 0.1,
            }],
            goal.norm(),
        );
        for t in 0..20 {
            let g = b.goal(&inputs(t, p, goal, &oncoming, &[], &blocked));
            assert_eq!(g, goal);
        }
    }

    #[test]
    fn a_gap_in_ticks_restarts_the_window() {
        let mut b = DeadlockBreaker::new();
        let goal = Vector2::new(10.0, 0.0);
        let p = Vector2::zeros();
        let blocked = region(p, &[blocker_ahead(p)]);
        let w = WINDOW as u64;
        // Without the gap tick w would detour; with it the window refills
        // from tick w + 1 and is full at tick 2w + 1.
        for t in (0..w).chain(w + 1..=2 * w) {
            let g = b.goal(&inputs(t, p, goal, &[], &[], &blocked));
            assert_eq!(g, goal, "tick {t}");
        }
        assert_ne!(
            b.goal(&inputs(2 * w + 1, p, goal, &[], &[], &blocked)),
            goal
        );
    }

    /// A wall of posts at x = 0.3 from y = -0.5 up to y = 2, across the
    /// way of a robot at the origin heading for +x: its short end is on
    /// the robot's right.
    fn wall_right_of_the_way() -> Vec<MovingBody> {
        (0..11)
            .map(|k| MovingBody {
                position: Vector2::new(0.3, -0.5 + 0.25 * k as f64),
                velocity: Vector2::zeros(),
                radius: 0.15,
            })
            .collect()
    }

    #[test]
    fn a_robot_pinned_on_a_wall_turns_towards_its_shorter_end() {
        let wall = wall_right_of_the_way();
        let goal = STUCK_GOAL;
        let detour = |bodies: &[MovingBody]| {
            let mut b = DeadlockBreaker::new();
            stuck(&mut b, WINDOW as u64 + 1, bodies)[WINDOW]
        };
        let g = detour(&wall);
        assert!(g != goal && g.y < 0.0, "{g:?}");
        // Mirrored, it turns left.
        let mirrored: Vec<MovingBody> = wall
            .iter()
            .map(|o| MovingBody {
                position: Vector2::new(o.position.x, -o.position.y),
                ..*o
            })
            .collect();
        let g = detour(&mirrored);
        assert!(g != goal && g.y > 0.0, "{g:?}");
    }

    #[test]
    fn a_detour_passes_behind_a_crossing_obstacle() {
        // An obstacle just left of the robot's way ahead, crossing it to the
        // right: by the time the robot gets there it is on the right, so
        // the robot turns left, behind it. Standing still, it would send
        // the robot right, across its path.
        let crossing = |vy: f64| {
            [MovingBody {
                position: Vector2::new(0.6, 0.1),
                velocity: Vector2::new(0.0, vy),
                radius: 0.2,
            }]
        };
        let detour = |bodies: &[MovingBody]| {
            let mut b = DeadlockBreaker::new();
            stuck(&mut b, WINDOW as u64 + 1, bodies)[WINDOW]
        };
        assert!(detour(&crossing(-0.1)).y > 0.0, "behind: left");
        assert!(detour(&crossing(0.0)).y < 0.0, "standing: right");
    }

    #[test]
    fn a_detour_does_not_race_a_slow_obstacle_across_the_way() {
        // A slow obstacle just right of the way, moving left into it. When
        // the robot could reach it, it is still on the right, but the robot
        // would have to outrun it sideways at 0.146 - 0.07 m/s to pass in
        // front (left); behind it (right) the two close at 0.146 + 0.07.
        let closing = |vy: f64| {
            [MovingBody {
                position: Vector2::new(0.45, -0.2),
                velocity: Vector2::new(0.0, vy),
                radius: 0.2,
            }]
        };
        let detour = |bodies: &[MovingBody]| {
            let mut b = DeadlockBreaker::new();
            stuck(&mut b, WINDOW as u64 + 1, bodies)[WINDOW]
        };
        assert!(detour(&closing(0.07)).y < 0.0, "behind: right");
        assert!(detour(&closing(0.0)).y > 0.0, "standing: left");
        // Where the robot reaches it, it has not crossed yet.
        let reach_time = ((0.45f64.hypot(0.2) - 0.2) / R).min(CONFLICT_HORIZON_TICKS);
        assert!(-0.2 + 0.07 * reach_time < 0.0);
    }

    /// The sights are sharp. Just inside them, a robot whose way home
    /// heads straight at this one is a conflict, and an obstacle (heading
    /// at the robot at its speed) on the right turns a detour left; just
    /// beyond, each counts for nothing. An arrived robot turns a detour
    /// within its own range, which the robots' sight covers.
    #[test]
    fn the_sights_are_where_bodies_start_to_count() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let p = Vector2::zeros();
        // Far, so that the conflict horizon is never cut short.
        let goal = Vector2::new(100.0, 0.0);
        let (open, blocked) = (region(p, &[]), region(p, &[blocker_ahead(p)]));
        let right = Vector2::new(0.7, -0.7).normalize();
        for _ in 0..400 {
            let dt = rng.gen_range(0.05..3.0);
            // The largest of each, and so the probes'; slow robots too,
            // whose way home is the faster of their courses.
            let e = Extents {
                robot_radius: rng.gen_range(0.0..0.5),
                robot_speed: [rng.gen_range(0.0..0.02), rng.gen_range(0.0..0.5)]
                    [rng.gen_range(0..2)],
                obstacle_radius: rng.gen_range(0.0..0.5),
                obstacle_safety: rng.gen_range(0.0..2.0),
                obstacle_speed: rng.gen_range(0.0..0.5),
            };

            let keeps_right = |robots: &[MovingRobot]| {
                let sub_goal = DeadlockBreaker::new().goal(&DeadlockInputs {
                    dt,
                    ..inputs(0, p, goal, robots, &[], &open)
                });
                sub_goal != goal
            };
            let detours_left = |body: MovingBody| {
                let mut b = DeadlockBreaker::new();
                let mut sub_goal = goal;
                for t in 0..=WINDOW as u64 {
                    sub_goal = b.goal(&DeadlockInputs {
                        dt,
                        ..inputs(t, p, goal, &[], &[body], &blocked)
                    });
                }
                assert_ne!(sub_goal, goal, "stalled, so detouring");
                sub_goal.y > 0.0
            };
            let range = OBSTACLE_RANGE + e.robot_radius;
            let reach = conflict_sight(R, dt, 0.1, 0.01, &e);
            // A robot's way home, at full speed, reaches farther than an
            // arrived robot matters to a detour's side.
            assert!(reach.robots > range, "{reach:?}, dt {dt}");
            for (scale, inside) in [(1.0 - 1e-7, true), (1.0 + 1e-7, false)] {
                let head_on = MovingBody {
                    position: Vector2::new(reach.robots * scale, 0.0),
                    velocity: Vector2::new(-e.robot_speed, 0.0),
                    radius: e.robot_radius,
                };
                // Its goal far behind this robot: its way home heads
                // straight at it at full speed, however slowly it moves
                // now, and the faster of its courses decides.
                let robots = courses(head_on, -goal, R, dt);
                assert_eq!(keeps_right(&robots), inside, "{head_on:?}, dt {dt}");
                let arrived = MovingBody {
                    position: right * range * scale,
                    velocity: Vector2::zeros(),
                    radius: e.robot_radius,
                };
                assert_eq!(detours_left(arrived), inside, "{arrived:?}, dt {dt}");
                let oncoming = MovingBody {
                    position: right * reach.obstacles * scale,
                    velocity: -right * e.obstacle_speed,
                    radius: e.obstacle_radius,
                };
                assert_eq!(detours_left(oncoming), inside, "{oncoming:?}, dt {dt}");
            }
        }
    }

    #[test]
    fn a_robot_keeps_right_of_an_oncoming_robot() {
        let p = Vector2::zeros();
        let goal = Vector2::new(10.0, 0.0);
        let open = region(p, &[]);
        let ahead = |velocity: Vector2<f64>, y: f64| MovingBody {
            position: Vector2::new(1.0, y),
            velocity,
            radius: 0.1,
        };
        // As far from home as this one.
        let sub_goal = |robots: &[MovingBody]| {
            let robots = moving(robots, goal.norm());
            DeadlockBreaker::new().goal(&inputs(0, p, goal, &robots, &[], &open))
        };
        // Head-on, closing at 2r per tick: contact in about 3 ticks.
        let g = sub_goal(&[ahead(Vector2::new(-R, 0.0), 0.0)]);
        let angle = g.y.atan2(g.x);
        assert!((angle + KEEP_RIGHT_ANGLE).abs() < 1e-9, "{g:?}");
        // Driving the same way at the same speed: no conflict.
        assert_eq!(sub_goal(&[ahead(Vector2::new(R, 0.0), 0.0)]), goal);
        // Oncoming in a lane beside it, wider than the two bodies: none.
        assert_eq!(sub_goal(&[ahead(Vector2::new(-R, 0.0), 0.3)]), goal);
        // Too far to meet within the horizon: none.
        let far = MovingBody {
            position: Vector2::new(5.0, 0.0),
            ..ahead(Vector2::new(-R, 0.0), 0.0)
        };
        assert_eq!(sub_goal(&[far]), goal);
        // The same oncoming robot 1.2 m away meets it after about 4 ticks:
        // a conflict, unless the goal comes first (3 ticks away here).
        let oncoming = [MovingBody {
            position: Vector2::new(1.2, 0.0),
            ..ahead(Vector2::new(-R, 0.0), 0.0)
        }];
        assert_ne!(sub_goal(&oncoming), goal);
        let near_goal = Vector2::new(0.45, 0.0);
        let oncoming = moving(&oncoming, near_goal.norm());
        let g = DeadlockBreaker::new().goal(&inputs(0, p, near_goal, &oncoming, &[], &open));
        assert_eq!(g, near_goal);
    }

    #[test]
    fn crossing_robots_as_far_from_home_both_give_way() {
        let p = Vector2::zeros();
        let goal = Vector2::new(10.0, 0.0);
        let open = region(p, &[]);
        // As far from home as this one: both give way.
        let sub_goal = |robots: &[MovingBody]| {
            let robots = moving(robots, goal.norm());
            DeadlockBreaker::new().goal(&inputs(0, p, goal, &robots, &[], &open))
        };
        // Square across this robot's way, both arriving at (0.6, 0) about
        // 4 ticks on: a conflict either way.
        let crossing = |y: f64| MovingBody {
            position: Vector2::new(0.6, y),
            velocity: Vector2::new(0.0, -y.signum() * R),
            radius: 0.1,
        };
        // From the right: this robot gives way, keeping right (behind it),
        // by the least angle in steps at which its run clears that robot.
        let from_right = [crossing(-0.6)];
        let from_right_even = moving(&from_right, goal.norm());
        let g = sub_goal(&from_right);
        let angle = -g.y.atan2(g.x);
        let most = KEEP_RIGHT_ANGLE + f64::from(KEEP_RIGHT_STEPS) * KEEP_RIGHT_STEP;
        assert!(angle > KEEP_RIGHT_ANGLE && angle < most, "{angle}");
        let meets = |angle: f64| {
            let aim = Rotation2::new(-angle) * goal;
            let i = inputs(0, p, goal, &from_right_even, &[], &open);
            let run = Run::new(&i, goal, goal.norm()).unwrap();
            run.meets_crossing(&i, aim)
        };
        assert!(!meets(angle) && meets(angle - KEEP_RIGHT_STEP), "{angle}");
        // A body where the next step of the turn would end holds it at the
        // least angle: turning into bodies wedges robots among them.
        let next = Rotation2::new(-(KEEP_RIGHT_ANGLE + KEEP_RIGHT_STEP)) * Vector2::new(R, 0.0);
        let body = [MovingBody {
            position: next + Vector2::new(0.0, -0.15),
            velocity: Vector2::zeros(),
            radius: 0.1,
        }];
        let i = inputs(0, p, goal, &from_right_even, &body, &open);
        let g = DeadlockBreaker::new().goal(&i);
        assert!((g.y.atan2(g.x) + KEEP_RIGHT_ANGLE).abs() < 1e-9, "{g:?}");
        // From the left: the other gives way, and so does this one,
        // keeping right (in front of it): the two share the avoidance.
        let g = sub_goal(&[crossing(0.6)]);
        assert!(-g.y.atan2(g.x) >= KEEP_RIGHT_ANGLE - 1e-9, "{g:?}");
        // Head-on counts whichever side it is a hair off.
        let oncoming = MovingBody {
            position: Vector2::new(1.0, 0.05),
            velocity: Vector2::new(-R, 0.0),
            radius: 0.1,
        };
        assert_ne!(sub_goal(&[oncoming]), goal);
    }

    /// A moving obstacle crossing at `at` towards +y, its keep-out
    /// (4 ticks of travel at 0.07 m/s, the inputs' `keep_out`) reaching
    /// 0.28 m ahead of it.
    fn crossing_obstacle(at: Vector2<f64>) -> MovingBody {
        MovingBody {
            position: at,
            velocity: Vector2::new(0.0, 0.07),
            radius: 0.25,
        }
    }

    #[test]
    fn of_two_crossing_robots_as_far_from_home_the_one_a_moving_obstacle_bars_gives_way() {
        let p = Vector2::zeros();
        let goal = Vector2::new(10.0, 0.0);
        let open = region(p, &[]);
        // Square across from the right, as far from home: a conflict
        // about 4 ticks on (the tests above).
        let other = MovingBody {
            position: Vector2::new(0.6, -0.6),
            velocity: Vector2::new(0.0, R),
            radius: 0.1,
        };
        let robots = moving(&[other], goal.norm());
        let sub_goal = |bodies: &[MovingBody]| {
            DeadlockBreaker::new().goal(&inputs(0, p, goal, &robots, bodies, &open))
        };
        // Free, both give way (keep right).
        assert!(turns_right(p, sub_goal(&[])));
        // An obstacle below the other's next step, its keep-out reaching
        // over it: that robot cannot keep its course, so this one stands
        // on. 0.3 m lower its keep-out falls short, and both give way.
        let under_other = other.position + Vector2::new(0.0, R - 0.5);
        assert!(barred(
            &inputs(0, p, goal, &[], &[crossing_obstacle(under_other)], &open),
            other.position,
            other.velocity,
            0.1
        ));
        assert_eq!(sub_goal(&[crossing_obstacle(under_other)]), goal);
        let short = crossing_obstacle(under_other - Vector2::new(0.0, 0.3));
        assert!(turns_right(p, sub_goal(&[short])));
        // An obstacle across this robot's next step home instead: this one
        // gives way, and the other stands on (it turns behind it, to the
        // right).
        let under_mine = [crossing_obstacle(Vector2::new(R, -0.5))];
        let g = sub_goal(&under_mine);
        assert!(turns_right(p, g), "{g:?}");
        let i = inputs(0, p, goal, &robots, &under_mine, &open);
        let run = Run::new(&i, goal, goal.norm()).unwrap();
        assert!(run.barred && run.right_of_way(&i, &robots[0]) == RightOfWay::Theirs);
        // Both barred: both give way again; standing bodies bar nothing.
        let both = [under_mine[0], crossing_obstacle(under_other)];
        let i = inputs(0, p, goal, &robots, &both, &open);
        let run = Run::new(&i, goal, goal.norm()).unwrap();
        assert_eq!(run.right_of_way(&i, &robots[0]), RightOfWay::Shared);
        let standing = MovingBody {
            velocity: Vector2::zeros(),
            ..crossing_obstacle(under_other)
        };
        assert!(turns_right(p, sub_goal(&[standing])));
        // A lead of more than two step radii decides as before.
        let nearer = moving(&[other], goal.norm() - PRIORITY_STEPS * R - 0.01);
        let i = inputs(0, p, goal, &nearer, &under_mine, &open);
        assert_eq!(DeadlockBreaker::new().goal(&i), goal);
    }

    /// The reach of [`barring_reach`] is sharp: a robot at the edge of the
    /// robots' sight, a tick along its course away from this one, is
    /// barred by an obstacle heading at that tick's end from just inside
    /// the reach, and not from just beyond.
    #[test]
    fn a_barring_obstacle_is_in_sight() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let p = Vector2::zeros();
        let open = region(p, &[]);
        for _ in 0..400 {
            let dt = rng.gen_range(0.05..3.0);
            let keep_out = rng.gen_range(0.0..6.0);
            let e = Extents {
                robot_radius: rng.gen_range(0.0..0.5),
                robot_speed: rng.gen_range(0.0..0.5),
                obstacle_radius: rng.gen_range(0.0..0.5),
                obstacle_safety: rng.gen_range(0.0..2.0),
                obstacle_speed: rng.gen_range(0.01..0.5),
            };
            let margin = 0.01;
            let reach = sight(R, dt, 0.1, margin, keep_out, &e);
            let away = Vector2::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)).normalize();
            // The longest tick along a course: home at full speed, or
            // the fastest robot's velocity.
            let tick = R.max(e.robot_speed * dt);
            let far = barring_reach(reach.robots, tick, margin, keep_out, &e);
            assert!(reach.obstacles >= far);
            let robot = MovingBody {
                position: away * reach.robots,
                velocity: away * (tick / dt),
                radius: e.robot_radius,
            };
            let i = DeadlockInputs {
                dt,
                keep_out,
                margin,
                ..inputs(0, p, Vector2::new(100.0, 0.0), &[], &[], &open)
            };
            for (scale, inside) in [(1.0 - 1e-7, true), (1.0 + 1e-7, false)] {
                let obstacle = [MovingBody {
                    position: away * far * scale,
                    velocity: -away * e.obstacle_speed,
                    radius: e.obstacle_radius,
                }];
                let i = DeadlockInputs {
                    bodies: &obstacle,
                    ..i
                };
                let robots = [MovingRobot {
                    course: robot,
                    to_go: 1.0,
                }];
                assert_eq!(
                    barred_course(&i, &robots[0]),
                    inside,
                    "{robot:?} {obstacle:?}"
                );
            }
        }
    }

    #[test]
    fn of_two_crossing_robots_the_one_with_farther_to_go_stands_on() {
        let p = Vector2::zeros();
        let goal = Vector2::new(10.0, 0.0);
        let open = region(p, &[]);
        let gives_way = |robot: MovingBody, to_go: f64| {
            let robots = moving(&[robot], to_go);
            DeadlockBreaker::new().goal(&inputs(0, p, goal, &robots, &[], &open)) != goal
        };
        // As in the test above: square across, contact about 4 ticks on.
        let crossing = |y: f64| MovingBody {
            position: Vector2::new(0.6, y),
            velocity: Vector2::new(0.0, -y.signum() * R),
            radius: 0.1,
        };
        let (from_right, from_left) = (crossing(-0.6), crossing(0.6));
        let lead = PRIORITY_STEPS * R;
        let mine = goal.norm();
        // Nearer home by more than the lead, from either side: it gives
        // way and this one stands on; within the lead, both give way.
        for other in [from_right, from_left] {
            assert!(!gives_way(other, mine - lead - 0.01));
            assert!(gives_way(other, mine - lead + 0.01));
            assert!(gives_way(other, mine + lead - 0.01));
            assert!(gives_way(other, mine + lead + 0.01));
        }
        // A robot no planner steers cannot give way.
        assert!(gives_way(from_left, lost(from_left).to_go));
        // Giving way to one that stands on: behind it, so to the right of
        // one from the right and to the left of one from the left; as far
        // from home, both keep right (the test above).
        let turn = |robot: MovingBody, to_go: f64| {
            let robots = moving(&[robot], to_go);
            let g = DeadlockBreaker::new().goal(&inputs(0, p, goal, &robots, &[], &open));
            g.y.atan2(g.x)
        };
        let stands_on = mine + lead + 0.01;
        assert!(turn(from_right, stands_on) <= -KEEP_RIGHT_ANGLE + 1e-9);
        let left = turn(from_left, stands_on);
        assert!(left >= KEEP_RIGHT_ANGLE - 1e-9, "{left}");
        // By the least angle in steps at which its run clears that robot.
        let robots = moving(&[from_left], stands_on);
        let clears = |angle: f64| {
            let aim = Rotation2::new(angle) * goal;
            let i = inputs(0, p, goal, &robots, &[], &open);
            let run = Run::new(&i, goal, goal.norm()).unwrap();
            !run.meets_crossing(&i, aim)
        };
        assert!(clears(left), "{left}");
        assert!(left < KEEP_RIGHT_ANGLE + 1e-9 || !clears(left - KEEP_RIGHT_STEP));
        assert!(turn(from_left, mine + lead - 0.01) <= -KEEP_RIGHT_ANGLE + 1e-9);
        // Met head-on, both keep right, whichever has farther to go.
        let oncoming = MovingBody {
            position: Vector2::new(1.0, 0.0),
            velocity: Vector2::new(-R, 0.0),
            radius: 0.1,
        };
        assert!(gives_way(oncoming, 0.0));
        assert!(gives_way(oncoming, mine + 1.0));
    }
}
