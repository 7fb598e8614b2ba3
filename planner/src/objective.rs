//! The paper's hybrid planning objective (SPEC §1, paper eqs. 3-6):
//! `g = c1 g1 + c2 g2 + c3 g3`, goal distance plus penalties for entering
//! an obstacle's or another robot's security radius.

use crate::sight::{Extents, Sight};
use nalgebra::Vector2;

/// One obstacle as the objective sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleTerm {
    /// The obstacle's centre Obs_j.
    pub center: Vector2<f64>,
    /// dobs_j: distance from the centre to the security boundary (obstacle
    /// radius plus margin).
    pub safety: f64,
}

/// The weights c1, c2, c3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    /// c1, on the goal distance g1.
    pub goal: f64,
    /// c2, on the obstacle penalty g2.
    pub obstacle: f64,
    /// c3, on the robot penalty g3.
    pub robot: f64,
}

/// The objective and its three terms at one point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Terms {
    /// `c1 g1 + c2 g2 + c3 g3`.
    pub g: f64,
    /// Distance to the goal.
    pub g1: f64,
    /// Sum of obstacle penalties.
    pub g2: f64,
    /// Sum of robot penalties.
    pub g3: f64,
}

/// `pen(d, s) = 1/d - 1/s` when `d <= s`, else 0: zero outside the security
/// radius, `+inf` at the centre. A security radius that is not positive
/// penalises nothing (it would otherwise give `inf - inf`).
pub fn penalty(d: f64, s: f64) -> f64 {
    if s > 0.0 && d <= s {
        1.0 / d - 1.0 / s
    } else {
        0.0
    }
}

/// `c * term`, with a zero weight switching the term off even where the term
/// is infinite (so `0 * inf` never turns g into NaN).
fn weighted(c: f64, term: f64) -> f64 {
    if c == 0.0 {
        0.0
    } else {
        c * term
    }
}

/// The objective of one robot for one planning step.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanningObjective {
    goal: Vector2<f64>,
    weights: Weights,
    robot_safety: f64,
    obstacles: Vec<ObstacleTerm>,
    robots: Vec<Vector2<f64>>,
}

/// The objective with no terms and no weights: a buffer to renew.
impl Default for PlanningObjective {
    fn default() -> Self {
        let none = Weights {
            goal: 0.0,
            obstacle: 0.0,
            robot: 0.0,
        };
        Self::new(Vector2::zeros(), none, 0.0, &[], &[])
    }
}

/// How far from `position` a centre can lie and [`can_contribute`] still
/// keep it: its reach, with the allowance for rounding.
fn reach(radius: f64, safety: f64) -> f64 {
    (radius.max(0.0) + safety) * (1.0 + 1e-9) + 1e-12
}

/// How far from the robot a centre can lie and still be kept for the
/// objective over the disk of this `radius` (see [`can_contribute`]):
/// robots have security radius `robot_safety`, obstacles their own.
pub fn sight(radius: f64, robot_safety: f64, e: &Extents) -> Sight {
    Sight {
        robots: reach(radius, robot_safety),
        obstacles: reach(radius, e.obstacle_safety),
    }
}

/// Whether an item at `center` with security radius `safety` can penalise
/// some point of the disk `||X - position|| <= radius`. It cannot when its
/// centre is farther than `radius + safety`; the tolerance of 1e-9 relative
/// (plus 1e-12 absolute) keeps every item that rounding could bring inside,
/// so culling is exact: a culled item contributes exactly 0 at every point
/// of the disk, and dropping zero terms from a sum changes no bit of it.
pub fn can_contribute(
    position: Vector2<f64>,
    radius: f64,
    center: Vector2<f64>,
    safety: f64,
) -> bool {
    // NaN distances or reaches are kept: they are not provably harmless.
    let far = (center - position).norm() > reach(radius, safety);
    !far
}

impl PlanningObjective {
    /// The objective over every given robot and obstacle, culling nothing.
    pub fn new(
        goal: Vector2<f64>,
        weights: Weights,
        robot_safety: f64,
        others: &[Vector2<f64>],
        obstacles: &[ObstacleTerm],
    ) -> Self {
        Self {
            goal,
            weights,
            robot_safety,
            obstacles: obstacles.to_vec(),
            robots: others.to_vec(),
        }
    }

    /// Room for `robots` and `obstacles` in the lists.
    pub fn reserve(&mut self, robots: usize, obstacles: usize) {
        self.robots.reserve(robots);
        self.obstacles.reserve(obstacles);
    }

    /// [`Self::new`] in place, keeping the lists' buffers.
    pub fn renew(
        &mut self,
        goal: Vector2<f64>,
        weights: Weights,
        robot_safety: f64,
        others: &[Vector2<f64>],
        obstacles: &[ObstacleTerm],
    ) {
        (self.goal, self.weights, self.robot_safety) = (goal, weights, robot_safety);
        self.obstacles.clear();
        self.obstacles.extend_from_slice(obstacles);
        self.robots.clear();
        self.robots.extend_from_slice(others);
    }

    /// The same objective restricted exactly to the disk of `radius` around
    /// `position`: items that cannot reach the disk are dropped (see
    /// [`can_contribute`]); on the disk the values are bit-identical to
    /// [`PlanningObjective::new`]'s.
    pub fn culled(
        position: Vector2<f64>,
        radius: f64,
        goal: Vector2<f64>,
        weights: Weights,
        robot_safety: f64,
        others: &[Vector2<f64>],
        obstacles: &[ObstacleTerm],
    ) -> Self {
        let mut objective = Self::default();
        objective.reculled(
            position,
            radius,
            goal,
            weights,
            robot_safety,
            others,
            obstacles,
        );
        objective
    }

    /// [`Self::culled`] in place, keeping the lists' buffers (a planner
    /// builds one objective a tick and allocates nothing for it).
    #[allow(clippy::too_many_arguments)]
    pub fn reculled(
        &mut self,
        position: Vector2<f64>,
        radius: f64,
        goal: Vector2<f64>,
        weights: Weights,
        robot_safety: f64,
        others: &[Vector2<f64>],
        obstacles: &[ObstacleTerm],
    ) {
        (self.goal, self.weights, self.robot_safety) = (goal, weights, robot_safety);
        self.obstacles.clear();
        self.obstacles.extend(
            obstacles
                .iter()
                .filter(|o| can_contribute(position, radius, o.center, o.safety))
                .copied(),
        );
        self.robots.clear();
        self.robots.extend(
            others
                .iter()
                .filter(|&&c| can_contribute(position, radius, c, robot_safety))
                .copied(),
        );
    }

    /// The goal of the distance term g1.
    pub fn goal(&self) -> Vector2<f64> {
        self.goal
    }

    /// The weights c1, c2, c3.
    pub fn weights(&self) -> Weights {
        self.weights
    }

    /// drobot, the security radius around every other robot.
    pub fn robot_safety(&self) -> f64 {
        self.robot_safety
    }

    /// Obstacles still considered.
    pub fn obstacles(&self) -> &[ObstacleTerm] {
        &self.obstacles
    }

    /// Other robots still considered.
    pub fn robots(&self) -> &[Vector2<f64>] {
        &self.robots
    }

    /// g and its terms at `x`.
    pub fn terms(&self, x: Vector2<f64>) -> Terms {
        let g1 = (x - self.goal).norm();
        let g2 = self
            .obstacles
            .iter()
            .fold(0.0, |acc, o| acc + penalty((x - o.center).norm(), o.safety));
        let g3 = self.robots.iter().fold(0.0, |acc, &c| {
            acc + penalty((x - c).norm(), self.robot_safety)
        });
        let w = self.weights;
        Terms {
            g: weighted(w.goal, g1) + weighted(w.obstacle, g2) + weighted(w.robot, g3),
            g1,
            g2,
            g3,
        }
    }

    /// g at `x`. The penalty sums are skipped when their weight is 0; the
    /// result equals `terms(x).g`.
    #[inline]
    pub fn value(&self, x: Vector2<f64>) -> f64 {
        let w = self.weights;
        let mut g = weighted(w.goal, (x - self.goal).norm());
        if w.obstacle != 0.0 {
            let mut g2 = 0.0;
            for o in &self.obstacles {
                g2 += penalty((x - o.center).norm(), o.safety);
            }
            g += w.obstacle * g2;
        }
        if w.robot != 0.0 {
            let mut g3 = 0.0;
            for &c in &self.robots {
                g3 += penalty((x - c).norm(), self.robot_safety);
            }
            g += w.robot * g3;
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const W: Weights = Weights {
        goal: 0.4,
        obstacle: 0.3,
        robot: 0.3,
    };

    #[test]
    fn penalty_is_zero_outside_and_grows_inside() {
        assert_eq!(penalty(0.31, 0.3), 0.0);
        assert_eq!(penalty(5.0, 0.3), 0.0);
        assert_eq!(penalty(0.3, 0.3), 0.0); // continuous at the boundary
        assert!(penalty(0.2, 0.3) > 0.0);
        assert!(penalty(0.1, 0.3) > penalty(0.2, 0.3));
        assert_eq!(penalty(0.0, 0.3), f64::INFINITY);
        assert_eq!(penalty(0.0, 0.0), 0.0);
        assert!((penalty(0.25, 0.5) - 2.0).abs() < 1e-15);
    }

    /// The sight is where culling starts: a centre just inside is kept,
    /// one just beyond is not; robots by the robots' security radius,
    /// obstacles by the largest of theirs.
    #[test]
    fn the_sight_is_where_items_stop_counting() {
        let position = Vector2::new(3.0, -4.0);
        for (radius, robot_safety, obstacle_safety) in [
            (0.146, 0.3, 0.7),
            (0.0, 0.25, 0.05),
            (1.0, 0.0, 0.4),
            (0.5, 2.5, 1.0),
        ] {
            let extents = Extents {
                obstacle_safety,
                obstacle_radius: obstacle_safety / 2.0,
                ..Extents::default()
            };
            let sight = sight(radius, robot_safety, &extents);
            for angle in [0.0, 1.0, 2.5, 4.0] {
                let toward = Vector2::new(f64::cos(angle), f64::sin(angle));
                for (scale, kept) in [(1.0 - 1e-9, true), (1.0 + 1e-9, false)] {
                    let at = |d: f64| position + toward * d * scale;
                    let robot = can_contribute(position, radius, at(sight.robots), robot_safety);
                    assert_eq!(robot, kept);
                    let obstacle =
                        can_contribute(position, radius, at(sight.obstacles), obstacle_safety);
                    assert_eq!(obstacle, kept);
                }
            }
        }
    }

    #[test]
    fn each_term_is_zero_outside_its_own_radius() {
        let obs = [ObstacleTerm {
            center: Vector2::new(1.0, 0.0),
            safety: 0.35,
        }];
        let robots = [Vector2::new(0.0, 1.0)];
        let o = PlanningObjective::new(Vector2::new(2.0, 2.0), W, 0.25, &robots, &obs);
        // 0.3 from the obstacle (inside 0.35), ~1.04 from the robot.
        let near_obs = o.terms(Vector2::new(0.7, 0.0));
        assert!(near_obs.g2 > 0.0 && near_obs.g3 == 0.0);
        // 0.2 from the robot (inside 0.25), ~1.2 from the obstacle.
        let near_robot = o.terms(Vector2::new(0.0, 0.8));
        assert!(near_robot.g2 == 0.0 && near_robot.g3 > 0.0);
        let far = o.terms(Vector2::new(-1.0, -1.0));
        assert_eq!((far.g2, far.g3), (0.0, 0.0));
        assert_eq!(far.g, 0.4 * far.g1);
        assert_eq!(far.g1, (Vector2::new(-3.0, -3.0) as Vector2<f64>).norm());
    }

    #[test]
    fn zero_weight_hides_an_infinite_term() {
        let obs = [ObstacleTerm {
            center: Vector2::new(0.0, 0.0),
            safety: 0.3,
        }];
        let w = Weights {
            goal: 1.0,
            obstacle: 0.0,
            robot: 0.0,
        };
        let o = PlanningObjective::new(Vector2::new(1.0, 0.0), w, 0.25, &[], &obs);
        let t = o.terms(Vector2::new(0.0, 0.0));
        assert_eq!(t.g2, f64::INFINITY);
        assert_eq!(t.g, 1.0);
        assert_eq!(o.value(Vector2::new(0.0, 0.0)), 1.0);
    }

    #[test]
    fn culling_keeps_exactly_the_items_that_can_reach_the_disk() {
        let p = Vector2::new(0.0, 0.0);
        let obs = [
            ObstacleTerm {
                center: Vector2::new(0.40, 0.0),
                safety: 0.25,
            }, // reach 0.396 < 0.40: culled
            ObstacleTerm {
                center: Vector2::new(0.39, 0.0),
                safety: 0.25,
            }, // kept
        ];
        let robots = [Vector2::new(0.0, 0.5), Vector2::new(0.0, 0.3)];
        let o = PlanningObjective::culled(p, 0.146, Vector2::new(1.0, 1.0), W, 0.25, &robots, &obs);
        assert_eq!(o.obstacles(), &obs[1..]);
        assert_eq!(o.robots(), &robots[1..]);
    }

    proptest! {
        /// Culling changes no value and no term, to the bit, anywhere on the disk.
        #[test]
        fn culling_changes_no_result(
            px in -3.0..3.0f64, py in -3.0..3.0f64,
            r in 0.0..0.5f64,
            items in proptest::collection::vec((-4.0..4.0f64, -4.0..4.0f64, 0.0..1.0f64), 0..30),
            rs in 0.0..0.6f64,
            probe in proptest::collection::vec((0.0..1.0f64, 0.0..std::f64::consts::TAU), 1..20),
        ) {
            let p = Vector2::new(px, py);
            let obs: Vec<ObstacleTerm> = items.iter().map(|&(x, y, s)| ObstacleTerm { center: Vector2::new(x, y), safety: s }).collect();
            let robots: Vec<Vector2<f64>> = items.iter().map(|&(x, y, _)| Vector2::new(y, x)).collect();
            let goal = Vector2::new(2.0, -1.0);
            let full = PlanningObjective::new(goal, W, rs, &robots, &obs);
            let cull = PlanningObjective::culled(p, r, goal, W, rs, &robots, &obs);
            for &(rho, t) in &probe {
                // Include points on the boundary circle itself.
                let rho = if rho > 0.9 { 1.0 } else { rho };
                let x = p + Vector2::new(t.cos(), t.sin()) * (rho * r);
                prop_assert_eq!(full.terms(x), cull.terms(x));
                prop_assert_eq!(full.value(x).to_bits(), cull.value(x).to_bits());
                prop_assert_eq!(full.value(x).to_bits(), full.terms(x).g.to_bits());
            }
        }
    }
}
