//! Deadlock breaking for the safety layer.
//!
//! Buffered Voronoi cells make symmetric crossings freeze: two robots facing
//! each other each find the best point of their cell straight ahead, on the
//! shared boundary, and neither may cross it. A robot that has made almost
//! no progress towards its goal over a few ticks, while still far from it,
//! takes a detour: for a few ticks it plans towards its goal direction
//! turned to one side.
//!
//! - Among robots the side is always the right (the rule of the road).
//!   Every robot uses the same rule, so robots meeting head-on both swerve
//!   right and pass, and a ring of robots converging on one point turns
//!   into a roundabout.
//! - A robot pinned against obstacles (a wall between it and its goal, say)
//!   turns to the side with less obstacle ahead of it nearby, which is the
//!   way round the shorter end: the right-hand rule would send half the
//!   robots along a wall away from its door.
//!
//! The rule only reads the robot's own positions, so it is deterministic:
//! the same snapshots give the same detours. A restarted planner starts
//! with an empty history and needs a full window before it detects a stall.

use crate::safety::Body;
use nalgebra::{Rotation2, Vector2};
use std::collections::VecDeque;

// The four constants below were chosen by measurement on the benchmark
// suite (scenarios/bench), trying windows of 2-4 ticks, fractions 0.25-0.4,
// detours of 3-6 ticks and angles of 45-90 degrees. Every combination kept
// every run collision-free; what they change is how soon a jam dissolves.
// A short window matters most: a window of 4 ticks took the 128-robot
// swap 249 ticks, 2-3 ticks took it 172-194.

/// Ticks over which progress is judged.
const WINDOW: usize = 3;
/// Stalled: less than this fraction of the possible progress over the window.
const PROGRESS_FRACTION: f64 = 0.4;
/// Only robots farther than this many step radii from their goal can stall;
/// closer ones are finishing, and a detour would only delay them.
const FAR_STEPS: f64 = 2.0;
/// Ticks a detour lasts.
const DETOUR_TICKS: u32 = 4;
/// How far off the goal direction a detour heads.
const DETOUR_ANGLE: f64 = std::f64::consts::FRAC_PI_3;
/// Obstacles whose surface is within this many metres of the robot decide
/// the side of a detour.
const OBSTACLE_RANGE: f64 = 1.0;

/// One robot's progress history and current detour.
#[derive(Clone, Debug, Default)]
pub struct DeadlockBreaker {
    distances: VecDeque<f64>,
    last_tick: Option<u64>,
    detour_left: u32,
    /// Radians, negative for right: the turn of the current detour.
    detour_turn: f64,
    detours: u64,
}

impl DeadlockBreaker {
    pub fn new() -> Self {
        Self::default()
    }

    /// Detours taken so far.
    pub fn detours(&self) -> u64 {
        self.detours
    }

    /// Whether the robot is on a detour this tick (after [`Self::goal`]).
    pub fn on_detour(&self) -> bool {
        self.detour_left > 0
    }

    /// The point to plan towards at `tick`: the goal, or a detour sub-goal.
    /// Call once per planned tick, in tick order; `obstacles` are the
    /// obstacles of the snapshot (far ones are ignored).
    pub fn goal(
        &mut self,
        tick: u64,
        position: Vector2<f64>,
        goal: Vector2<f64>,
        step_radius: f64,
        obstacles: &[Body],
    ) -> Vector2<f64> {
        // A gap in the ticks (the robot held, or the planner restarted)
        // makes the history meaningless.
        if self.last_tick.is_some_and(|t| tick != t + 1) {
            self.distances.clear();
        }
        self.last_tick = Some(tick);
        let to_goal = goal - position;
        let distance = to_goal.norm();
        if !(distance.is_finite() && step_radius.is_finite() && step_radius > 0.0) {
            return goal;
        }
        if self.detour_left > 0 {
            self.detour_left -= 1;
            return position + Rotation2::new(self.detour_turn) * to_goal;
        }
        self.distances.push_back(distance);
        if self.distances.len() > WINDOW + 1 {
            self.distances.pop_front();
        }
        let stalled = self.distances.len() > WINDOW
            && distance > FAR_STEPS * step_radius
            && self.distances[0] - distance < PROGRESS_FRACTION * WINDOW as f64 * step_radius;
        if stalled {
            self.detours += 1;
            self.distances.clear();
            self.detour_left = DETOUR_TICKS - 1;
            self.detour_turn = if obstacle_weight(position, to_goal, obstacles) > 0.0 {
                -DETOUR_ANGLE // more obstacle on the left: go right
            } else if obstacle_weight(position, to_goal, obstacles) < 0.0 {
                DETOUR_ANGLE
            } else {
                -DETOUR_ANGLE // the rule of the road
            };
            return position + Rotation2::new(self.detour_turn) * to_goal;
        }
        goal
    }
}

/// How much nearby obstacle lies ahead on the left minus on the right of
/// the goal direction, each obstacle weighted by its closeness.
fn obstacle_weight(position: Vector2<f64>, to_goal: Vector2<f64>, obstacles: &[Body]) -> f64 {
    obstacles
        .iter()
        .filter_map(|o| {
            let d = o.center - position;
            let surface = d.norm() - o.radius;
            let ahead = d.dot(&to_goal) > 0.0;
            (ahead && surface < OBSTACLE_RANGE).then(|| {
                let side = to_goal.x * d.y - to_goal.y * d.x; // > 0: left
                side.signum() * (OBSTACLE_RANGE - surface.max(0.0))
            })
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 0.146;

    #[test]
    fn a_robot_making_progress_keeps_its_goal() {
        let mut b = DeadlockBreaker::new();
        let goal = Vector2::new(10.0, 0.0);
        for t in 0..20 {
            let p = Vector2::new(t as f64 * R, 0.0);
            assert_eq!(b.goal(t, p, goal, R, &[]), goal);
        }
        assert_eq!(b.detours(), 0);
    }

    #[test]
    fn a_stalled_robot_detours_right_for_a_few_ticks_then_resumes() {
        let mut b = DeadlockBreaker::new();
        let goal = Vector2::new(10.0, 0.0);
        let p = Vector2::new(0.0, 0.0);
        let mut detour_ticks = 0;
        let mut first = None;
        for t in 0..(WINDOW as u64 + DETOUR_TICKS as u64 + 1) {
            let g = b.goal(t, p, goal, R, &[]);
            if g != goal {
                detour_ticks += 1;
                first.get_or_insert(t);
                // To the right of the goal direction: negative y here.
                assert!(g.y < 0.0 && g.x > 0.0, "{g:?}");
                assert!(((g - p).norm() - 10.0).abs() < 1e-9);
            }
        }
        assert_eq!(first, Some(WINDOW as u64));
        assert_eq!(detour_ticks, DETOUR_TICKS);
        assert_eq!(b.detours(), 1);
    }

    #[test]
    fn a_robot_near_its_goal_never_detours() {
        let mut b = DeadlockBreaker::new();
        let goal = Vector2::new(0.2, 0.0);
        for t in 0..20 {
            assert_eq!(b.goal(t, Vector2::zeros(), goal, R, &[]), goal);
        }
    }

    #[test]
    fn a_gap_in_ticks_restarts_the_window() {
        let mut b = DeadlockBreaker::new();
        let goal = Vector2::new(10.0, 0.0);
        let w = WINDOW as u64;
        // Without the gap tick w would detour; with it the window refills
        // from tick w + 1 and is full at tick 2w + 1.
        for t in (0..w).chain(w + 1..=2 * w) {
            assert_eq!(b.goal(t, Vector2::zeros(), goal, R, &[]), goal, "tick {t}");
        }
        assert_ne!(b.goal(2 * w + 1, Vector2::zeros(), goal, R, &[]), goal);
    }

    #[test]
    fn a_robot_pinned_on_a_wall_turns_towards_its_shorter_end() {
        // A wall of posts at x = 0.3 from y = -0.5 up to y = 2: the short end
        // is below, so the robot turns right (towards negative y).
        let wall: Vec<Body> = (0..11)
            .map(|k| Body {
                center: Vector2::new(0.3, -0.5 + 0.25 * k as f64),
                radius: 0.15,
                speed: 0.0,
            })
            .collect();
        let goal = Vector2::new(5.0, 0.0);
        let mut b = DeadlockBreaker::new();
        let mut detour = None;
        for t in 0..=WINDOW as u64 {
            let g = b.goal(t, Vector2::zeros(), goal, R, &wall);
            detour = (g != goal).then_some(g);
        }
        assert!(detour.unwrap().y < 0.0, "{detour:?}");
        // Mirrored, it turns left.
        let mirrored: Vec<Body> = wall
            .iter()
            .map(|o| Body {
                center: Vector2::new(o.center.x, -o.center.y),
                ..*o
            })
            .collect();
        let mut b = DeadlockBreaker::new();
        for t in 0..=WINDOW as u64 {
            let g = b.goal(t, Vector2::zeros(), goal, R, &mirrored);
            detour = (g != goal).then_some(g);
        }
        assert!(detour.unwrap().y > 0.0, "{detour:?}");
    }
}
