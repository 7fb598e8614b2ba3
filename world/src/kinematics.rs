//! How a robot follows its planned point within one tick.

use shared::scenario::Kinematics;

/// Pose and velocity of a robot body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub position: [f64; 2],
    pub heading: f64,
}

/// Limits of the tracking controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// m/s; `step_radius / dt`, so an aligned robot reaches its point in one tick.
    pub max_speed: f64,
    /// rad/s.
    pub max_turn_rate: f64,
}

/// Sub-steps per tick for the unicycle controller.
const SUBSTEPS: u32 = 20;

fn wrap_angle(a: f64) -> f64 {
    let mut a = (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI);
    a -= std::f64::consts::PI;
    a
}

/// Moves `pose` toward `target` for `dt` seconds.
///
/// The unicycle controller turns in place until it faces the target and only
/// then drives straight at it, with bounded speed and turn rate. So the body
/// never leaves the segment from its start to the target: any convex region
/// holding both endpoints holds the whole motion. It may end the tick short
/// of the target when it had to turn first.
pub fn follow(
    pose: Pose,
    target: [f64; 2],
    dt: f64,
    kinematics: Kinematics,
    limits: Limits,
) -> Pose {
    match kinematics {
        Kinematics::Point => {
            let dx = target[0] - pose.position[0];
            let dy = target[1] - pose.position[1];
            let heading = if dx.hypot(dy) > 1e-12 {
                dy.atan2(dx)
            } else {
                pose.heading
            };
            Pose {
                position: target,
                heading,
            }
        }
        Kinematics::Unicycle => {
            let h = dt / f64::from(SUBSTEPS);
            let mut p = pose;
            for _ in 0..SUBSTEPS {
                let dx = target[0] - p.position[0];
                let dy = target[1] - p.position[1];
                let dist = dx.hypot(dy);
                if dist < 1e-12 {
                    break;
                }
                let error = wrap_angle(dy.atan2(dx) - p.heading);
                let max_turn = limits.max_turn_rate * h;
                if error.abs() > 1e-9 {
                    let turn = error.clamp(-max_turn, max_turn);
                    p.heading = wrap_angle(p.heading + turn);
                    if (error - turn).abs() > 1e-9 {
                        continue; // still turning: no translation this sub-step
                    }
                    // Aligned exactly: drive along the true bearing.
                    p.heading = dy.atan2(dx);
                }
                let travel = (limits.max_speed * h).min(dist);
                p.position[0] += travel * dx / dist;
                p.position[1] += travel * dy / dist;
            }
            p
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const LIMITS: Limits = Limits {
        max_speed: 0.146,
        max_turn_rate: std::f64::consts::PI,
    };

    #[test]
    fn aligned_unicycle_reaches_a_point_one_step_away() {
        let p = Pose {
            position: [0.0, 0.0],
            heading: 0.0,
        };
        let q = follow(p, [0.146, 0.0], 1.0, Kinematics::Unicycle, LIMITS);
        assert!((q.position[0] - 0.146).abs() < 1e-9 && q.position[1].abs() < 1e-12);
    }

    #[test]
    fn unicycle_turns_before_driving_and_may_fall_short() {
        let p = Pose {
            position: [0.0, 0.0],
            heading: 0.0,
        };
        let q = follow(p, [0.0, 0.146], 1.0, Kinematics::Unicycle, LIMITS);
        // A quarter turn at pi rad/s takes half the tick; half the step is left.
        assert!((q.position[1] - 0.073).abs() < 0.0074, "{q:?}");
        assert!(q.position[0].abs() < 1e-12);
        assert!((q.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    }

    #[test]
    fn point_kinematics_jumps_to_the_target() {
        let p = Pose {
            position: [1.0, 1.0],
            heading: 0.0,
        };
        assert_eq!(
            follow(p, [1.1, 1.0], 1.0, Kinematics::Point, LIMITS).position,
            [1.1, 1.0]
        );
    }

    proptest! {
        /// The body stays on the segment from start to target, never beyond it.
        #[test]
        fn unicycle_stays_on_the_segment(
            x in -1.0..1.0f64, y in -1.0..1.0f64, heading in -3.0..3.0f64,
            angle in -std::f64::consts::PI..std::f64::consts::PI, reach in 0.0..0.146f64,
        ) {
            let start = [x, y];
            let target = [x + reach * angle.cos(), y + reach * angle.sin()];
            let q = follow(Pose { position: start, heading }, target, 1.0, Kinematics::Unicycle, LIMITS);
            let (ux, uy) = (target[0] - x, target[1] - y);
            let (vx, vy) = (q.position[0] - x, q.position[1] - y);
            let cross = ux * vy - uy * vx;
            prop_assert!(cross.abs() < 1e-9);
            let along = ux * vx + uy * vy;
            prop_assert!(along >= -1e-12 && along <= reach * reach + 1e-9);
        }
    }
}
