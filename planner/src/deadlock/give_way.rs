//! Giving way ahead of a conflict (rule 3): keeping right, or passing
//! behind a robot that stands on; and the courses of the others that a
//! conflict is judged on.

use super::inputs::{DeadlockInputs, MovingBody, MovingRobot};
use crate::safety::nearest_on_sweep;
use nalgebra::{Rotation2, Vector2};
use shared::scenario::DeadlockRule as Rule;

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

/// Rule 3: how far off the goal direction `to_goal` (of length `distance`)
/// a robot in conflict aims, in radians, positive to the left
/// ([`conflict_side`], [`give_way_angle`]); `None`: no conflict.
pub(super) fn turn(inputs: &DeadlockInputs, to_goal: Vector2<f64>, distance: f64) -> Option<f64> {
    let side = conflict_side(inputs, to_goal, distance)?;
    Some(give_way_angle(inputs, to_goal, distance, side))
}

/// Whether this robot should give way, and to which side: driving at
/// full speed straight at its goal (`to_goal`, of length `distance`) would
/// bring it into contact with a moving robot within the conflict horizon,
/// if that robot kept its course, and that robot is met head-on or is one
/// this robot gives way to when crossing. Of two robots crossing, the one
/// with farther to go to its goal (by more than `priority_steps` step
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
            let behind = inputs.params.on(Rule::PassBehind) && way == RightOfWay::Theirs;
            first_crossing = Some((t, behind && from_left));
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
pub(super) fn barred(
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
pub(super) fn barred_course(inputs: &DeadlockInputs, robot: &MovingRobot) -> bool {
    let o = &robot.course;
    barred(inputs, o.position, o.velocity, o.radius)
}

/// Of two robots crossing, which stands on ([`Run::right_of_way`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum RightOfWay {
    /// This robot stands on; the other gives way.
    Mine,
    /// The other stands on; this robot gives way alone.
    Theirs,
    /// Both give way.
    Shared,
}

/// A robot's straight run at its goal, as [`conflict_side`] and
/// [`Run::meets_crossing`] judge the others against it.
pub(super) struct Run {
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
    /// Head-on: the cosine of the angle between two velocities at most
    /// this.
    head_on_cos: f64,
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
            horizon: (inputs.params.conflict_horizon_ticks * inputs.dt).min(distance / speed),
            distance,
            priority: inputs.params.priority_steps * inputs.step_radius,
            head_on_cos: inputs.params.head_on_cos,
            barred: barred(inputs, inputs.position, home, inputs.radius),
        })
    }

    fn head_on(&self, robot: &MovingRobot) -> bool {
        let v = robot.course.velocity;
        v.dot(&self.preferred) <= self.head_on_cos * v.norm() * self.speed
    }

    /// Which of this robot and `robot`, crossing, stands on. The one
    /// farther from home by more than the lead; about as far from home,
    /// the one free to go on while a moving obstacle bars the other (this
    /// one on its next step home, the other on its course,
    /// [`barred_course`]); otherwise neither, and both give way.
    fn right_of_way(&self, inputs: &DeadlockInputs, robot: &MovingRobot) -> RightOfWay {
        let p = &inputs.params;
        if p.on(Rule::StandOn) {
            if self.distance > robot.to_go + self.priority {
                return RightOfWay::Mine;
            }
            if robot.to_go > self.distance + self.priority {
                return RightOfWay::Theirs;
            }
        }
        if robot.to_go.is_nan() || !p.on(Rule::Barred) {
            return RightOfWay::Shared; // no distance to compare, or not weighed
        }
        match (self.barred, barred_course(inputs, robot)) {
            (false, true) => RightOfWay::Mine,
            (true, false) => RightOfWay::Theirs,
            _ => RightOfWay::Shared,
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
/// positive to the left: `keep_right_degrees` to `side`, or further in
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
    // One run for every turn weighed: its right of way reads the bodies.
    let run = Run::new(inputs, to_goal, distance);
    let meets = |aim: Vector2<f64>| run.as_ref().is_some_and(|r| r.meets_crossing(inputs, aim));
    let p = &inputs.params;
    let (least, step) = (p.keep_right_angle(), p.keep_right_step());
    let (mut angle, mut aim) = (least, turned(least));
    let further = if p.on(Rule::TurnFurther) {
        p.keep_right_steps
    } else {
        0
    };
    for _ in 0..further {
        if !meets(aim) {
            break;
        }
        let next = angle + step;
        let next_aim = turned(next);
        if on_body(next_aim) {
            break;
        }
        (angle, aim) = (next, next_aim);
    }
    sign * angle
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::super::DeadlockBreaker;
    use super::*;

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
        assert!((angle + D.keep_right_angle()).abs() < 1e-9, "{g:?}");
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
        let most = D.keep_right_angle() + f64::from(D.keep_right_steps) * D.keep_right_step();
        assert!(angle > D.keep_right_angle() && angle < most, "{angle}");
        let meets = |angle: f64| {
            let aim = Rotation2::new(-angle) * goal;
            let i = inputs(0, p, goal, &from_right_even, &[], &open);
            let run = Run::new(&i, goal, goal.norm()).unwrap();
            run.meets_crossing(&i, aim)
        };
        assert!(
            !meets(angle) && meets(angle - D.keep_right_step()),
            "{angle}"
        );
        // A body where the next step of the turn would end holds it at the
        // least angle: turning into bodies wedges robots among them.
        let next =
            Rotation2::new(-(D.keep_right_angle() + D.keep_right_step())) * Vector2::new(R, 0.0);
        let body = [MovingBody {
            position: next + Vector2::new(0.0, -0.15),
            velocity: Vector2::zeros(),
            radius: 0.1,
        }];
        let i = inputs(0, p, goal, &from_right_even, &body, &open);
        let g = DeadlockBreaker::new().goal(&i);
        assert!(
            (g.y.atan2(g.x) + D.keep_right_angle()).abs() < 1e-9,
            "{g:?}"
        );
        // From the left: the other gives way, and so does this one,
        // keeping right (in front of it): the two share the avoidance.
        let g = sub_goal(&[crossing(0.6)]);
        assert!(-g.y.atan2(g.x) >= D.keep_right_angle() - 1e-9, "{g:?}");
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
        let nearer = moving(&[other], goal.norm() - D.priority_steps * R - 0.01);
        let i = inputs(0, p, goal, &nearer, &under_mine, &open);
        assert_eq!(DeadlockBreaker::new().goal(&i), goal);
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
        let lead = D.priority_steps * R;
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
        assert!(turn(from_right, stands_on) <= -D.keep_right_angle() + 1e-9);
        let left = turn(from_left, stands_on);
        assert!(left >= D.keep_right_angle() - 1e-9, "{left}");
        // By the least angle in steps at which its run clears that robot.
        let robots = moving(&[from_left], stands_on);
        let clears = |angle: f64| {
            let aim = Rotation2::new(angle) * goal;
            let i = inputs(0, p, goal, &robots, &[], &open);
            let run = Run::new(&i, goal, goal.norm()).unwrap();
            !run.meets_crossing(&i, aim)
        };
        assert!(clears(left), "{left}");
        assert!(left < D.keep_right_angle() + 1e-9 || !clears(left - D.keep_right_step()));
        assert!(turn(from_left, mine + lead - 0.01) <= -D.keep_right_angle() + 1e-9);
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
