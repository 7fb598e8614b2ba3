//! Looking past obstacles ahead, for the safety layer's planner: where the
//! straight run at the goal crosses a standing obstacle's security circle
//! within [`LOOKAHEAD`] metres, the robot plans towards the nearer edge of
//! the circles in the way (the tangent to them) instead of at the goal.
//!
//! The paper's objective feels an obstacle only inside its security
//! radius, and each step looks one step ahead. So a robot drives straight
//! at an obstacle until it reaches the security circle and then turns
//! sharply to run along it: a longer way round than the tangent, and a
//! corner for which a unicycle turns in place (half a tick for 90°).
//! Aiming at the tangent from a metre away turns early and gently. EABC
//! still chooses the step, on
//! the paper's objective, inside the safe region; only the point it plans
//! towards moves.
//!
//! Only obstacles standing still count: a moving one's tangent moves with
//! it, and the safety layer keeps the robot out of its way. Arrived robots
//! are not looked past either: the paper's robot term has its own radius.
//!
//! `[planner.deadlock] off = ["lookahead"]` turns it off. On the held-out
//! seeds of the scene families that raises the random scenes' median
//! makespan against ORCA's from 0.99 to 1.01 (unicycle) and their worst
//! run (point) from 1.10 to 1.11, and the bottleneck's worst run (point)
//! from 1.43 to 1.46 (`docs/benchmarks.md`, the ablation).

use crate::sight::{Extents, Sight};
use nalgebra::{Rotation2, Vector2};
use std::f64::consts::FRAC_PI_2;

/// How far beyond its security circle an obstacle is looked past, metres.
/// Farther means reading obstacles beyond what deadlock breaking sees.
pub const LOOKAHEAD: f64 = 1.0;

/// A standing obstacle's security circle: the paper's obstacle term is
/// zero outside it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    pub center: Vector2<f64>,
    pub radius: f64,
}

/// How far from the robot an obstacle's centre can lie and still be
/// looked past: [`LOOKAHEAD`] beyond the largest security circle.
pub fn sight(e: &Extents) -> Sight {
    Sight {
        robots: 0.0,
        obstacles: LOOKAHEAD + e.obstacle_safety,
    }
}

/// The look past obstacles of one robot: its scratch list of the
/// directions the circles block, kept between ticks so that the tick path
/// does not allocate.
#[derive(Clone, Debug, Default)]
pub struct Lookahead {
    /// Each circle's arc of directions, as angles from the goal's (left
    /// positive).
    arcs: Vec<(f64, f64)>,
}

impl Lookahead {
    /// Room for the arcs of `obstacles` circles.
    pub fn reserve(&mut self, obstacles: usize) {
        self.arcs.reserve(obstacles);
    }

    /// The point to plan towards from `position`: `goal`, or `goal` turned
    /// about the robot to the nearer edge of the security circles that the
    /// straight run meets. A circle counts if its near side is within
    /// [`LOOKAHEAD`] and nearer than the goal. Circles whose directions
    /// overlap block together (the edge of one inside another's is no way
    /// through), so the turn is to the edge of the whole blocked arc, the
    /// nearer one (the right on an exact tie, the rule of the road). The
    /// goal is kept when it lies inside a circle that counts (there is
    /// nothing to go round) and when the edge is a quarter turn or more
    /// away (the way home is behind: that is for deadlock breaking, not
    /// for a look ahead).
    pub fn aim(
        &mut self,
        position: Vector2<f64>,
        goal: Vector2<f64>,
        circles: impl IntoIterator<Item = Circle>,
    ) -> Vector2<f64> {
        self.arcs.clear();
        aim(&mut self.arcs, position, goal, circles)
    }
}

fn aim(
    arcs: &mut Vec<(f64, f64)>,
    position: Vector2<f64>,
    goal: Vector2<f64>,
    circles: impl IntoIterator<Item = Circle>,
) -> Vector2<f64> {
    let to_goal = goal - position;
    let distance = to_goal.norm();
    if !(distance > 1e-9 && distance.is_finite()) {
        return goal;
    }
    let heading = to_goal.y.atan2(to_goal.x);
    for c in circles {
        let rel = c.center - position;
        let d = rel.norm();
        let near_side = d - c.radius;
        if !(near_side <= LOOKAHEAD && near_side <= distance) {
            continue;
        }
        // Only a circle within the look ahead keeps the goal: one farther
        // is beyond what the planner reads (`sight`), and a goal inside it
        // is no reason not to go round the circles in the way now.
        if (goal - c.center).norm() <= c.radius {
            return goal;
        }
        // Inside the circle, half of all directions lead deeper in.
        let half = if d <= c.radius {
            FRAC_PI_2
        } else {
            (c.radius / d).asin()
        };
        let middle = wrap(rel.y.atan2(rel.x) - heading);
        arcs.push((middle - half, middle + half));
    }
    let Some(mut blocked) = arcs.iter().copied().find(|&(lo, hi)| lo < 0.0 && hi > 0.0) else {
        return goal;
    };
    // Grow the blocked arc by every arc that overlaps it, to a fixed point.
    let mut grown = true;
    while grown {
        grown = false;
        for &(lo, hi) in arcs.iter() {
            let overlaps = lo <= blocked.1 && hi >= blocked.0;
            if overlaps && (lo < blocked.0 || hi > blocked.1) {
                blocked = (blocked.0.min(lo), blocked.1.max(hi));
                grown = true;
            }
        }
    }
    let turn = if blocked.1 < -blocked.0 {
        blocked.1
    } else {
        blocked.0
    };
    if turn.abs() >= FRAC_PI_2 {
        return goal;
    }
    position + Rotation2::new(turn) * to_goal
}

/// An angle in [-π, π).
fn wrap(a: f64) -> f64 {
    use std::f64::consts::PI;
    (a + PI).rem_euclid(2.0 * PI) - PI
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`Lookahead::aim`] with a fresh scratch list.
    fn aim(
        position: Vector2<f64>,
        goal: Vector2<f64>,
        circles: impl IntoIterator<Item = Circle>,
    ) -> Vector2<f64> {
        Lookahead::default().aim(position, goal, circles)
    }

    fn circle(x: f64, y: f64, radius: f64) -> Circle {
        Circle {
            center: Vector2::new(x, y),
            radius,
        }
    }

    /// The angle from the goal direction to the aim's, left > 0.
    fn turn(aim: Vector2<f64>, goal: Vector2<f64>) -> f64 {
        goal.perp(&aim).atan2(goal.dot(&aim))
    }

    const GOAL: Vector2<f64> = Vector2::new(5.0, 0.0);

    #[test]
    fn a_circle_across_the_way_is_passed_along_its_tangent() {
        // Centre 0.1 m left of the way, 0.8 m ahead: the right edge is nearer.
        let c = circle(0.8, 0.1, 0.3);
        let aim = aim(Vector2::zeros(), GOAL, [c]);
        let d = c.center.norm();
        let expected = 0.1f64.atan2(0.8) - (0.3 / d).asin();
        assert!((turn(aim, GOAL) - expected).abs() < 1e-12, "{aim:?}");
        assert!(expected < 0.0);
        // The aim keeps the goal's distance, and the ray along it only
        // touches the circle.
        assert!((aim.norm() - 5.0).abs() < 1e-12);
        let dir = aim / aim.norm();
        let miss = (c.center - dir * c.center.dot(&dir)).norm();
        assert!((miss - 0.3).abs() < 1e-12, "{miss}");
        // Mirrored, the left edge.
        let m = circle(0.8, -0.1, 0.3);
        let mirrored = Lookahead::default().aim(Vector2::zeros(), GOAL, [m]);
        assert!((turn(mirrored, GOAL) + expected).abs() < 1e-12);
    }

    #[test]
    fn dead_ahead_keeps_right() {
        let aim = aim(Vector2::zeros(), GOAL, [circle(0.8, 0.0, 0.3)]);
        assert!(turn(aim, GOAL) < -0.3, "{aim:?}");
    }

    #[test]
    fn circles_out_of_the_way_out_of_reach_or_past_the_goal_change_nothing() {
        let p = Vector2::zeros();
        // Beside the way.
        assert_eq!(aim(p, GOAL, [circle(0.8, 0.5, 0.3)]), GOAL);
        // Its near side just beyond the look ahead, and just within.
        let far = 0.3 + LOOKAHEAD + 1e-6;
        assert_eq!(aim(p, GOAL, [circle(far, 0.0, 0.3)]), GOAL);
        assert_ne!(aim(p, GOAL, [circle(far - 2e-6, 0.0, 0.3)]), GOAL);
        // The sight reaches exactly as far.
        let e = Extents {
            robot_radius: 0.1,
            robot_speed: 0.0,
            obstacle_radius: 0.1,
            obstacle_safety: 0.3,
            obstacle_speed: 0.0,
        };
        assert!(far - 2e-6 < sight(&e).obstacles && sight(&e).obstacles < far);
        // Behind the robot.
        assert_eq!(aim(p, GOAL, [circle(-0.8, 0.0, 0.3)]), GOAL);
        // Beyond a near goal.
        let near_goal = Vector2::new(0.4, 0.0);
        assert_eq!(aim(p, near_goal, [circle(0.8, 0.0, 0.3)]), near_goal);
        // Around the goal itself: nothing to go round.
        assert_eq!(aim(p, GOAL, [circle(5.1, 0.0, 0.3)]), GOAL);
        // Around a goal near enough to look past, with one in the way.
        let near_goal = Vector2::new(1.2, 0.0);
        let across = circle(0.5, 0.05, 0.2);
        assert_ne!(aim(p, near_goal, [across]), near_goal);
        assert_eq!(
            aim(p, near_goal, [across, circle(1.25, 0.0, 0.3)]),
            near_goal
        );
        // At the goal.
        assert_eq!(aim(GOAL, GOAL, [circle(5.5, 0.0, 0.3)]), GOAL);
    }

    /// A circle holding the goal but beyond the look ahead is beyond what
    /// the planner reads: it changes nothing, so the circle in the way is
    /// still passed along its tangent.
    #[test]
    fn a_far_circle_around_the_goal_changes_nothing() {
        let across = circle(0.8, 0.1, 0.3);
        let around_goal = circle(5.1, 0.0, 0.3);
        let alone = aim(Vector2::zeros(), GOAL, [across]);
        assert_ne!(alone, GOAL);
        assert_eq!(aim(Vector2::zeros(), GOAL, [around_goal, across]), alone);
        assert_eq!(aim(Vector2::zeros(), GOAL, [across, around_goal]), alone);
    }

    #[test]
    fn overlapping_circles_are_passed_at_the_edge_of_both() {
        // The right edge of the first lies inside the second's directions.
        let first = circle(0.8, 0.05, 0.3);
        let second = circle(0.9, -0.45, 0.3);
        let alone = turn(aim(Vector2::zeros(), GOAL, [first]), GOAL);
        let both = turn(aim(Vector2::zeros(), GOAL, [first, second]), GOAL);
        assert!(alone < 0.0, "{alone}");
        // The second blocks the right edge, so the left one is taken.
        let left_edge = 0.05f64.atan2(0.8) + (0.3 / first.center.norm()).asin();
        assert!((both - left_edge).abs() < 1e-12, "{both} {left_edge}");
    }

    #[test]
    fn inside_a_circle_the_robot_runs_along_it() {
        let goal = Vector2::new(0.0, 5.0);
        // The centre 0.1 m ahead and 0.1 m to the left, the robot inside.
        let c = circle(-0.1, 0.1, 0.3);
        let a = aim(Vector2::zeros(), goal, [c]);
        // The edge is square to the centre's direction, away from it.
        assert!((a / a.norm()).dot(&c.center).abs() < 1e-12, "{a:?}");
        assert!(turn(a, goal) < 0.0);
        // Dead ahead, the edge is a quarter turn away: the goal stays.
        assert_eq!(aim(Vector2::zeros(), goal, [circle(0.0, 0.1, 0.3)]), goal);
    }
}
