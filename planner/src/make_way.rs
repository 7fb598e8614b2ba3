//! Parked robots make way.
//!
//! A robot that has arrived stands at its goal, and the safety layer cuts
//! every other robot's cell at its body as at an obstacle's. Where its goal
//! lies in another robot's way (the last of a converging formation, whose
//! goal is beyond those already home; a colleague passing a station), that
//! robot can only go round, and where there is no room to go round it
//! stops. So:
//!
//! - **Asking.** A moving robot whose straight step home is outside its
//!   safe region asks the nearest arrived robot whose body lies on its way
//!   (within contact of the straight run over the next two steps) to make
//!   way ([`asked_of`]); its plan carries the ask, and the world passes it
//!   on in the next state.
//! - **Stepping aside.** An arrived robot that is asked plans towards the
//!   nearest point from which its body clears the asking robot's way home
//!   (the segment from where that robot is to its goal) by the two bodies
//!   and the margin, or the objective's robot safety distance if that is
//!   more, and a quarter step ([`aside`]): passing closer, the asking
//!   robot's objective would still steer it away. It steps there with EABC
//!   inside its own safe region, so the safety layer holds while it moves.
//! - **Waiting.** A robot that asks holds off its stall detour for up to
//!   [`WAIT_TICKS`] ticks in a row: the parked robot needs a tick to hear
//!   the ask and one to step aside, and a detour started meanwhile takes
//!   the robot round the parked ones after all. A parked robot that cannot
//!   move (boxed in) costs the asker those ticks and no more.
//! - **Returning.** It stays aside while the robot it made way for is still
//!   moving and that robot's way home still passes its goal; then it plans
//!   back to its goal. The world keeps asking its planner for plans while
//!   it is away from its goal, and counts it arrived once, the first time.
//!
//! Everything is read from the snapshots and the robot's own memory of whom
//! it made way for, so a lockstep run repeats. A restarted planner has
//! forgotten; it heads home, and is asked again if it is still in the way.

use crate::deadlock::MovingBody;
use crate::safety::nearest_on_sweep;
use nalgebra::Vector2;
use shared::world_state::{PlannerSettings, RobotState, RobotStatus};

/// Step radii of the straight run within which a parked body is in the way.
const AHEAD_STEPS: f64 = 2.0;
/// Step radii beyond contact by which a robot making way clears the way.
const SLACK_STEPS: f64 = 0.25;
/// Ticks in a row an asking robot holds off its stall detour.
pub const WAIT_TICKS: u32 = 3;

fn vector(v: [f64; 2]) -> Vector2<f64> {
    Vector2::new(v[0], v[1])
}

/// What a robot asks of the parked robots around it.
#[derive(Clone, Copy, Debug)]
pub struct Asking {
    pub position: Vector2<f64>,
    pub radius: f64,
    pub goal: Vector2<f64>,
    pub step_radius: f64,
    pub margin: f64,
}

/// The id of the arrived robot (among `parked`, by id and body) that a
/// robot whose straight step home is blocked (`blocked`) asks to make way:
/// the nearest whose body comes within contact of its straight run over
/// the next [`AHEAD_STEPS`] steps. `None` when the step is free or no
/// parked body is on the way.
pub fn asked_of(a: &Asking, blocked: bool, parked: &[(u32, MovingBody)]) -> Option<u32> {
    if !blocked {
        return None;
    }
    let to_goal = a.goal - a.position;
    let distance = to_goal.norm();
    if !(distance > 0.0 && distance.is_finite()) {
        return None;
    }
    let run_end = a.position + to_goal * ((AHEAD_STEPS * a.step_radius).min(distance) / distance);
    parked
        .iter()
        .filter(|(_, b)| {
            let nearest = nearest_on_sweep(a.position, run_end - a.position, b.position);
            (b.position - nearest).norm() < a.radius + b.radius + a.margin
        })
        .min_by(|x, y| {
            let d = |b: &MovingBody| (b.position - a.position).norm_squared();
            d(&x.1).total_cmp(&d(&y.1)).then(x.0.cmp(&y.0))
        })
        .map(|(id, _)| *id)
}

/// How far a parked robot's centre stands from another robot's way to
/// let it pass: the two bodies and the margin, or the objective's robot
/// safety distance (centre to centre) if that is more, and [`SLACK_STEPS`].
pub fn clearance(radius: f64, other: f64, s: &PlannerSettings) -> f64 {
    (radius + other + s.safety_margin).max(s.robot_safety) + SLACK_STEPS * s.step_radius
}

/// Where a parked robot with goal `home` stands `clear` of `other`'s way
/// home (its segment from position to goal): the nearest point to `home`
/// that far from it, on the side `home` is on (on the way's right if
/// `home` lies on it). `None` when `home` is already that clear.
pub fn aside(home: Vector2<f64>, other: &RobotState, clear: f64) -> Option<Vector2<f64>> {
    let (from, to) = (vector(other.position), vector(other.goal));
    let nearest = nearest_on_sweep(from, to - from, home);
    let off = home - nearest;
    if off.norm() >= clear {
        return None;
    }
    let side = if off.norm() > 1e-9 {
        off.normalize()
    } else {
        // On the way itself: step to its right.
        let along = to - from;
        if along.norm() > 1e-12 {
            Vector2::new(along.y, -along.x).normalize()
        } else {
            Vector2::new(0.0, -1.0)
        }
    };
    Some(nearest + side * clear)
}

/// How long a robot has been asking parked robots to make way.
#[derive(Clone, Debug, Default)]
pub struct Patience {
    asking_ticks: u32,
}

impl Patience {
    /// Whether a robot that asks (`asked`, this tick) still waits for the
    /// way to be made: for its first [`WAIT_TICKS`] ticks of asking in a
    /// row.
    pub fn waits(&mut self, asked: Option<u32>) -> bool {
        if asked.is_none() {
            self.asking_ticks = 0;
            return false;
        }
        self.asking_ticks = self.asking_ticks.saturating_add(1);
        self.asking_ticks <= WAIT_TICKS
    }
}

/// An arrived robot's memory of whom it is making way for.
#[derive(Clone, Debug, Default)]
pub struct MakeWay {
    for_robot: Option<u32>,
}

impl MakeWay {
    /// The point arrived robot `me` plans towards this tick: aside of the
    /// way of the robot it makes way for while that robot still needs it,
    /// otherwise its goal. `robots` is the snapshot's robots, by id.
    pub fn aim(
        &mut self,
        robots: &[RobotState],
        me: &RobotState,
        s: &PlannerSettings,
    ) -> Vector2<f64> {
        let home = vector(me.goal);
        if me.way_asked_by != 0 {
            self.for_robot = Some(me.way_asked_by - 1);
        }
        let Some(k) = self.for_robot else {
            return home;
        };
        let other = robots
            .get(k as usize)
            .filter(|o| o.id == k && o.status != RobotStatus::Arrived as u32);
        match other.and_then(|o| aside(home, o, clearance(me.radius, o.radius, s))) {
            Some(point) => point,
            None => {
                self.for_robot = None;
                home
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decide::tests::robot;

    const R: f64 = 0.146;

    fn body(x: f64, y: f64) -> MovingBody {
        MovingBody {
            position: Vector2::new(x, y),
            velocity: Vector2::zeros(),
            radius: 0.1,
        }
    }

    fn asking() -> Asking {
        Asking {
            position: Vector2::zeros(),
            radius: 0.1,
            goal: Vector2::new(3.0, 0.0),
            step_radius: R,
            margin: 0.02,
        }
    }

    #[test]
    fn a_blocked_robot_asks_the_nearest_parked_robot_on_its_way() {
        let parked = [
            (4, body(0.35, 0.05)),
            (2, body(0.25, -0.1)),
            (7, body(0.3, 0.6)),
        ];
        assert_eq!(asked_of(&asking(), true, &parked), Some(2));
        assert_eq!(
            asked_of(&asking(), false, &parked),
            None,
            "a free step asks nothing"
        );
        // Off the way, or beyond two steps: not in the way.
        let beside = [(7, body(0.3, 0.6)), (8, body(1.0, 0.0))];
        assert_eq!(asked_of(&asking(), true, &beside), None);
    }

    #[test]
    fn an_asking_robot_waits_a_few_ticks_in_a_row() {
        let mut p = Patience::default();
        let waits: Vec<bool> = [Some(1), Some(2), Some(1), Some(1), None, Some(1)]
            .into_iter()
            .map(|a| p.waits(a))
            .collect();
        assert_eq!(waits, [true, true, true, false, false, true]);
    }

    #[test]
    fn a_robot_makes_way_as_little_as_it_takes_and_returns_when_passed() {
        let s = PlannerSettings {
            safety_margin: 0.02,
            robot_safety: 0.25,
            step_radius: R,
            ..PlannerSettings::default()
        };
        let clear = clearance(0.1, 0.1, &s);
        assert_eq!(clear, 0.25 + SLACK_STEPS * R, "the safety distance is more");
        let bodies = clearance(0.2, 0.1, &s);
        assert!((bodies - (0.32 + SLACK_STEPS * R)).abs() < 1e-12);
        let other = robot(0, [0.0, 0.0], [3.0, 0.0]);
        // Just left of the way: straight out to the left, to the clearance.
        let home = Vector2::new(1.0, 0.05);
        let point = aside(home, &other, clear).unwrap();
        assert!((point - Vector2::new(1.0, clear)).norm() < 1e-12, "{point}");
        // On the way: to its right. Clear already: stays.
        let on = aside(Vector2::new(1.0, 0.0), &other, clear).unwrap();
        assert!((on - Vector2::new(1.0, -clear)).norm() < 1e-12, "{on}");
        assert_eq!(aside(Vector2::new(1.0, 0.5), &other, clear), None);

        // Asked, it heads aside until the other has passed its goal.
        let mut me = robot(1, [1.0, 0.05], [1.0, 0.05]);
        me.status = RobotStatus::Arrived as u32;
        me.way_asked_by = 1;
        let mut m = MakeWay::default();
        let robots = |x: f64, me: RobotState| [robot(0, [x, 0.0], [3.0, 0.0]), me];
        assert_eq!(m.aim(&robots(0.0, me), &me, &s), point);
        me.way_asked_by = 0;
        assert_eq!(m.aim(&robots(0.8, me), &me, &s), point, "not passed yet");
        assert_eq!(m.aim(&robots(1.5, me), &me, &s), vector(me.goal));
        // Once home again it has forgotten the other.
        assert_eq!(m.aim(&robots(0.0, me), &me, &s), vector(me.goal));
    }
}
