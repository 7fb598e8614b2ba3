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

mod detour;
mod give_way;
mod sight;
#[cfg(test)]
mod testing;
mod wedge;

pub use give_way::{courses, lost};
pub use sight::sight;

use crate::safety::SafeRegion;
use detour::{side_weights, way_open};
use give_way::{conflict_side, give_way_angle};
use nalgebra::{Rotation2, Vector2};
use std::collections::VecDeque;
use wedge::wedged_against;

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

#[cfg(test)]
mod tests {
    use super::testing::*;
    use super::*;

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
    fn detours_that_do_not_help_grow_longer() {
        let mut b = DeadlockBreaker::new();
        let goals = blocked_on(&mut b, 200, sliding, &[]);
        let runs = detour_runs(&goals);
        let d = DETOUR_TICKS;
        assert_eq!(runs[..5], [d, 2 * d, 4 * d, 8 * d, 8 * d], "{runs:?}");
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
}
