//! How far deadlock breaking sees: where a robot's or an obstacle's
//! centre can lie and still change a sub-goal.

use super::detour::clear_time;
use super::params::DeadlockParams;
use crate::sight::{Extents, Sight};

/// How far from the robot a centre can lie and still matter to deadlock
/// breaking with these knobs. A robot matters as a conflict (contact
/// within the horizon, on its velocity or on its way home at full speed,
/// [`courses`](super::courses)) or, arrived, as a body beside a detour;
/// an obstacle where it will be within the horizon and the time to move
/// aside by the clearance (see `side_weight` in `detour.rs`), and only
/// within `body_range` of its surface. Either also matters as a body under
/// the end of a step turned to give way (`give_way_angle`). A moving
/// obstacle matters as well where it bars a robot in sight, or this one,
/// from its course (the right of way of two robots about as far from home,
/// `barring_reach`). The other arguments are as in
/// [`DeadlockInputs`](super::DeadlockInputs).
pub fn sight(
    params: &DeadlockParams,
    step_radius: f64,
    dt: f64,
    radius: f64,
    margin: f64,
    keep_out: f64,
    e: &Extents,
) -> Sight {
    let near = conflict_sight(params, step_radius, dt, radius, margin, e);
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
pub(super) fn conflict_sight(
    params: &DeadlockParams,
    step_radius: f64,
    dt: f64,
    radius: f64,
    margin: f64,
    e: &Extents,
) -> Sight {
    let (range, horizon) = (params.body_range, params.conflict_horizon_ticks * dt);
    let speed = step_radius / dt;
    // The others' courses: their velocity, and home at full speed however
    // slowly they move now ([`courses`]; at the start, every robot stands).
    let closing = speed + e.robot_speed.max(speed);
    let conflict = radius + e.robot_radius + margin + closing * horizon;
    let clear_time = clear_time(radius, e.obstacle_radius, margin, speed);
    // Where a turned step could end on a body (give_way_angle).
    let step_end = step_radius + radius + margin;
    let robots = conflict
        .max(range + e.robot_radius)
        .max(step_end + e.robot_radius);
    let obstacles = (range + e.obstacle_radius + e.obstacle_speed * (horizon + clear_time))
        .max(step_end + e.obstacle_radius);
    Sight { robots, obstacles }
}

/// How far from the robot a moving obstacle's centre can lie and still
/// bar a robot in sight (its centre within `robots`) from a tick along
/// its course (at most `tick` long; [`barred_course`](super::give_way::barred_course)), or this robot
/// from its step home: the obstacle's body, its travel over the keep-out
/// horizon, the margin and the robot's body beyond the tick's end. Zero
/// where no obstacle moves.
pub(super) fn barring_reach(
    robots: f64,
    tick: f64,
    margin: f64,
    keep_out: f64,
    e: &Extents,
) -> f64 {
    if e.obstacle_speed > 0.0 {
        robots + tick + e.robot_radius + margin + e.obstacle_radius + e.obstacle_speed * keep_out
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::super::give_way::barred_course;
    use super::super::testing::*;
    use super::super::{courses, DeadlockBreaker, DeadlockInputs, MovingBody, MovingRobot};
    use super::*;
    use nalgebra::Vector2;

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
                for t in 0..=u64::from(D.window) {
                    sub_goal = b.goal(&DeadlockInputs {
                        dt,
                        ..inputs(t, p, goal, &[], &[body], &blocked)
                    });
                }
                assert_ne!(sub_goal, goal, "stalled, so detouring");
                sub_goal.y > 0.0
            };
            let range = D.body_range + e.robot_radius;
            let reach = conflict_sight(&D, R, dt, 0.1, 0.01, &e);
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
            let reach = sight(&D, R, dt, 0.1, margin, keep_out, &e);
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
}
