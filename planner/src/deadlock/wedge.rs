//! Backing away from a wedge (rule 2): a stalled robot held against a
//! standing body by a robot with farther to go makes room.

use super::detour::NewDetour;
use super::inputs::DeadlockInputs;
use nalgebra::Vector2;

/// Rule 2: for a stalled robot wedged against another ([`wedged_against`]),
/// a detour straight away from that robot, on the goal direction `to_goal`
/// (of length `distance`), for `retreat_ticks` or the `ticks` a detour
/// would last, if that is shorter.
pub(super) fn back_away(
    inputs: &DeadlockInputs,
    to_goal: Vector2<f64>,
    distance: f64,
    ticks: u32,
) -> Option<NewDetour> {
    let away = wedged_against(inputs, distance)?;
    Some(NewDetour {
        turn: to_goal.perp(&away).atan2(to_goal.dot(&away)),
        ticks: ticks.min(inputs.params.retreat_ticks),
    })
}

/// Whether this stalled robot is wedged against a moving robot and should
/// back away from it: the other is within a step of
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

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::super::{DeadlockBreaker, MovingBody};
    use super::*;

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
            let goals: Vec<_> = (0..=u64::from(D.window) + u64::from(D.retreat_ticks))
                .map(|t| b.goal(&inputs(t, p, STUCK_GOAL, &robots, bodies, &held)))
                .collect();
            goals[D.window as usize..].to_vec()
        };
        let mine = STUCK_GOAL.norm();
        // The other is farther from home: back straight away from it for
        // `retreat_ticks` ticks, then homewards again (keeping right of the
        // robot, which stands still in its way).
        let away = -other.position.normalize();
        let g = first_detour(mine + 0.01, &[obstacle]);
        for sub_goal in &g[..D.retreat_ticks as usize] {
            assert!((sub_goal.normalize() - away).norm() < 1e-9, "{g:?}");
        }
        let home = g[D.retreat_ticks as usize];
        assert!(home.y.atan2(home.x).abs() < D.detour_angle(), "{g:?}");
        // Nearer home, or with no standing body beside: the usual detour,
        // a fixed angle off the goal direction.
        for g in [
            first_detour(mine - 0.01, &[obstacle]),
            first_detour(mine + 0.01, &[]),
        ] {
            let angle = g[0].y.atan2(g[0].x).abs();
            assert!((angle - D.detour_angle()).abs() < 1e-9, "{g:?}");
        }
    }
}
