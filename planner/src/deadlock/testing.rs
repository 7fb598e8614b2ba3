//! What the deadlock tests share: a robot's inputs, its safe region, and
//! robots held in place.

#![allow(dead_code)]

use super::*;
use crate::safety::{Body, SafeRegion, SafetyInputs};
use std::sync::LazyLock;

/// The default knobs, which the tests' inputs decide with.
pub(super) static D: LazyLock<DeadlockParams> = LazyLock::new(DeadlockParams::default);

pub(super) const R: f64 = 0.146;

/// The region of a robot at `position` with these robots around it.
pub(super) fn region(position: Vector2<f64>, robots: &[Body]) -> SafeRegion {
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
pub(super) fn blocker_ahead(position: Vector2<f64>) -> Body {
    Body::still(position + Vector2::new(0.25, 0.0), 0.1)
}

pub(super) fn inputs<'a>(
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
        params: *D,
    }
}

/// Moving robots as far from their goals as `to_go`, each on the one
/// course given.
pub(super) fn moving(bodies: &[MovingBody], to_go: f64) -> Vec<MovingRobot> {
    bodies
        .iter()
        .map(|&course| MovingRobot { course, to_go })
        .collect()
}

/// Where [`stuck`] robots head.
pub(super) const STUCK_GOAL: Vector2<f64> = Vector2::new(10.0, 0.0);

/// The sub-goals, tick by tick, of a blocked robot at the origin that
/// never moves, heading for [`STUCK_GOAL`], with a robot always just ahead
/// of it on its way.
pub(super) fn stuck(
    b: &mut DeadlockBreaker,
    ticks: u64,
    bodies: &[MovingBody],
) -> Vec<Vector2<f64>> {
    let (p, goal) = (Vector2::zeros(), STUCK_GOAL);
    let held = region(p, &[blocker_ahead(p)]);
    (0..ticks)
        .map(|t| b.goal(&inputs(t, p, goal, &[], bodies, &held)))
        .collect()
}

/// The lengths of the runs of detour ticks, in order.
pub(super) fn detour_runs(goals: &[Vector2<f64>]) -> Vec<u32> {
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
pub(super) fn turns_right(p: Vector2<f64>, sub_goal: Vector2<f64>) -> bool {
    let (to_goal, to_sub) = (STUCK_GOAL - p, sub_goal - p);
    to_goal.perp(&to_sub) < 0.0
}

/// A wall of posts at x = 0.3 from y = -0.5 up to y = 2, across the
/// way of a robot at the origin heading for +x: its short end is on
/// the robot's right.
pub(super) fn wall_right_of_the_way() -> Vec<MovingBody> {
    (0..11)
        .map(|k| MovingBody {
            position: Vector2::new(0.3, -0.5 + 0.25 * k as f64),
            velocity: Vector2::zeros(),
            radius: 0.15,
        })
        .collect()
}
