//! The stall detour: the detour a robot is on and how it ends (rule 1),
//! and the side a new one takes (rule 2).

use super::inputs::{Aim, DeadlockInputs};
use super::progress::Progress;
use crate::step::straight_step;
use nalgebra::Vector2;
use shared::scenario::DeadlockRule as Rule;

/// The detour a robot is on.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) enum Detour {
    /// Straight at the goal.
    #[default]
    None,
    /// On a detour: the goal direction turned by `turn` radians (negative
    /// to the right), for `left` more ticks after this one (at least one).
    Turning { turn: f64, left: u32 },
}

/// A detour a stalled robot starts (rule 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct NewDetour {
    /// Radians off the goal direction, negative to the right.
    pub(super) turn: f64,
    /// Ticks it lasts, this one included.
    pub(super) ticks: u32,
}

impl Detour {
    /// The detour that `new` starts: this tick is its first.
    pub(super) fn start(new: NewDetour) -> Self {
        match new.ticks.saturating_sub(1) {
            0 => Detour::None,
            left => Detour::Turning {
                turn: new.turn,
                left,
            },
        }
    }

    /// Rule 1: the aim of a robot on a detour, with its `progress`. `None`
    /// when there is no detour to follow, or the way is open again and the
    /// detour is over.
    pub(super) fn follow(
        &mut self,
        progress: &mut Progress,
        inputs: &DeadlockInputs,
    ) -> Option<Aim> {
        let Detour::Turning { turn, left } = *self else {
            return None;
        };
        if inputs.params.on(Rule::WayOpen) && way_open(inputs) {
            *self = Detour::None;
            progress.clear();
            return None;
        }
        *self = if left > 1 {
            Detour::Turning {
                turn,
                left: left - 1,
            }
        } else {
            // The straight run's window starts after the detour.
            progress.clear();
            Detour::None
        };
        Some(Aim::Turn(turn))
    }
}

/// Rule 2: a detour of `ticks` ticks off the goal direction `to_goal` to
/// the side with less body ahead ([`side_weight`]): left where more lies
/// on the right, otherwise (more on the left, or none) right, by the rule
/// of the road.
pub(super) fn to_side(inputs: &DeadlockInputs, to_goal: Vector2<f64>, ticks: u32) -> NewDetour {
    let weight = if inputs.params.on(Rule::DetourSide) {
        side_weight(inputs, to_goal)
    } else {
        0.0
    };
    let angle = inputs.params.detour_angle();
    NewDetour {
        turn: if weight < 0.0 { angle } else { -angle },
        ticks,
    }
}

/// Whether a full step (or the rest of the way) straight at the goal lies
/// in the safe region: the step the planner offers beside EABC's point
/// ([`straight_step`], a hair inside the step disk).
fn way_open(inputs: &DeadlockInputs) -> bool {
    straight_step(inputs.position, inputs.goal, inputs.step_radius)
        .is_some_and(|step| inputs.region.contains_point(step))
}

/// The time a robot (body `radius`, keeping `margin`) at `speed` needs to
/// move aside by its clearance from a body of radius `other`: how much
/// longer [`side_weight`] carries a moving obstacle on, and so how much
/// farther [`sight`](super::sight) reaches.
pub(super) fn clear_time(radius: f64, other: f64, margin: f64, speed: f64) -> f64 {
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
/// the body carried on for c / s is on the right. > 0: more on the left.
fn side_weight(inputs: &DeadlockInputs, to_goal: Vector2<f64>) -> f64 {
    let speed = inputs.step_radius / inputs.dt;
    let range = inputs.params.body_range;
    let horizon = inputs.params.conflict_horizon_ticks * inputs.dt;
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
        (ahead && surface < range).then(|| {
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
            sign * (range - surface.max(0.0))
        })
    });
    weighed.fold(0.0, |sum, w| sum + w)
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::super::{DeadlockBreaker, MovingBody};
    use nalgebra::Vector2;

    #[test]
    fn a_stalled_robot_detours_right_for_a_few_ticks_then_resumes() {
        let mut b = DeadlockBreaker::new();
        let goals = stuck(
            &mut b,
            u64::from(D.window) + u64::from(D.detour_ticks) + 1,
            &[],
        );
        let goal = Vector2::new(10.0, 0.0);
        let detour: Vec<usize> = (0..goals.len()).filter(|&t| goals[t] != goal).collect();
        assert_eq!(
            detour,
            (D.window as usize..D.window as usize + D.detour_ticks as usize).collect::<Vec<_>>()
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
    fn a_detour_ends_once_the_way_is_open() {
        let mut b = DeadlockBreaker::new();
        let goal = Vector2::new(10.0, 0.0);
        let p = Vector2::zeros();
        let blocked = region(p, &[blocker_ahead(p)]);
        for t in 0..=u64::from(D.window) {
            b.goal(&inputs(t, p, goal, &[], &[], &blocked));
        }
        assert!(b.on_detour());
        // The blocker has gone: the next tick heads for the goal again.
        let open = region(p, &[]);
        let t = u64::from(D.window) + 1;
        assert_eq!(b.goal(&inputs(t, p, goal, &[], &[], &open)), goal);
        assert!(!b.on_detour());
    }

    #[test]
    fn a_robot_pinned_on_a_wall_turns_towards_its_shorter_end() {
        let wall = wall_right_of_the_way();
        let goal = STUCK_GOAL;
        let detour = |bodies: &[MovingBody]| {
            let mut b = DeadlockBreaker::new();
            stuck(&mut b, u64::from(D.window) + 1, bodies)[D.window as usize]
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
            stuck(&mut b, u64::from(D.window) + 1, bodies)[D.window as usize]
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
            stuck(&mut b, u64::from(D.window) + 1, bodies)[D.window as usize]
        };
        assert!(detour(&closing(0.07)).y < 0.0, "behind: right");
        assert!(detour(&closing(0.0)).y > 0.0, "standing: left");
        // Where the robot reaches it, it has not crossed yet.
        let reach_time = ((0.45f64.hypot(0.2) - 0.2) / R).min(D.conflict_horizon_ticks);
        assert!(-0.2 + 0.07 * reach_time < 0.0);
    }
}
