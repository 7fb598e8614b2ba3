//! Deadlock breaking for the safety layer.
//!
//! Buffered Voronoi cells make symmetric crossings freeze: two robots facing
//! each other each find the best point of their cell straight ahead, on the
//! shared boundary, and neither may cross it. The rules below keep robots
//! moving; each only bends the point the robot plans towards (its
//! sub-goal), so EABC still chooses the step inside the safe region. At
//! every tick they are checked in this order, and the first that applies
//! decides ([`DeadlockBreaker::goal`] reads as this table):
//!
//! | # | rule              | applies when                  | plans towards          | in            |
//! |---|-------------------|-------------------------------|------------------------|---------------|
//! | 1 | follow the detour | on a detour, the way shut     | the detour's direction | `detour.rs`   |
//! | 2 | detour            | stalled                       | away, or a freer side  | `detour.rs`   |
//! | 3 | give way          | a conflict ahead              | right, or behind left  | `give_way.rs` |
//! | 4 | straight          | otherwise                     | the goal               |               |
//!
//! The names in code font are the knobs, [`DeadlockParams`], which a
//! scenario sets in `[planner.deadlock]`. `off` there turns rules, or parts
//! of them, off (`shared::scenario::DeadlockRule` names them); `fleet suite
//! --ablation` measures what each is worth on held-out scenes.
//!
//! Each rule, and each part that `off` names, stays because turning it
//! off worsens EABC's median or worst makespan against ORCA's on the
//! held-out seeds (1001-1100) of the seven scene families, both
//! kinematics (`fleet suite --family ... --ablation`; the table is in
//! `docs/benchmarks.md`). The figures below are with it off; with every
//! rule on, the mean of the families' median ratios is 1.009 and the worst
//! run 1.49.
//!
//! 1. **Follow the detour.** A robot on a detour plans towards its goal
//!    direction turned by the detour's angle for `detour_ticks`, or until
//!    a full step straight at the goal is inside the safe region, when it
//!    heads for its goal again at once (`way_open`: the mean 1.026, the
//!    worst run 1.71).
//! 2. **Detour.** A robot that has come less than `progress_fraction` of
//!    full steps closer to its goal over the last `window` ticks has
//!    *stalled*, and plans towards its goal direction turned
//!    `detour_degrees` to one side (`detour`: the worst run 2.27, and 2
//!    runs of 1400 with a robot that never arrives). Among robots the
//!    side is the right. A robot pinned against obstacles or parked
//!    robots (a wall between it and its goal, say) turns to the side with
//!    less of them ahead within `body_range`, the way round the shorter
//!    end: the right-hand rule would send half the robots along a wall
//!    away from its door (`detour_side`: the mean 1.025, the worst run
//!    6.9, 3.6% of runs with a robot that never arrives). A moving
//!    obstacle counts where it will be once the robot could have reached
//!    it and moved aside, so the detour passes behind it rather than
//!    racing it across the way. A stalled robot within a step of contact
//!    with a moving robot that has farther to go, while a standing body is
//!    within a step of its own body, backs straight away from that robot
//!    for `retreat_ticks` instead (`wedge.rs`): two robots crossing in a
//!    gap between obstacles hold each other there otherwise, and the one
//!    nearer home makes room for the one that sets the makespan
//!    (`back_away`: the formations' worst run, point kinematics, 1.37 to
//!    1.44, though the bottleneck's worst runs are lower without it).
//! 3. **Give way.** A robot whose straight run at its goal would bring it
//!    into contact with a moving robot within `conflict_horizon_ticks`
//!    (that robot keeping its velocity, or heading straight at its own
//!    goal: a robot keeping right for a tick turns its velocity away and
//!    back, where it heads does not; one whose planner is lost holds, so
//!    only its velocity counts) aims `keep_right_degrees` to the right of
//!    its goal, if it meets that robot head-on (`head_on_cos`) or gives
//!    way to it crossing (below; one whose planner is lost cannot give
//!    way). Two robots meeting head-on both keep right and pass, and a
//!    ring converging on one point turns into a roundabout before it jams:
//!    the rule of the road, applied before the cells force it. Of two
//!    robots crossing, the one with farther to go to its goal (by more
//!    than `priority_steps` step radii) stands on and the other gives way
//!    by keeping right, behind it: the one furthest from home is the one
//!    that sets the makespan. Both read the two distances from the same
//!    snapshot, so they agree. When they are about as far from home, both
//!    give way and keep right, sharing the avoidance (as ORCA shares it):
//!    one passes behind the other and the other in front. But where a
//!    moving obstacle's keep-out (the safety layer's) bars one of them
//!    from its next step home and the other is free on its course, the
//!    barred one gives way alone: it cannot go straight anyway, and
//!    sharing would put a second turn on the free one. A robot giving way
//!    to one that stands on and crosses from its left passes behind it by
//!    turning left instead: keeping right in front of it runs alongside
//!    it. The one giving way turns as far as it takes to clear the other
//!    (`keep_right_steps` further turns of `keep_right_step_degrees` at
//!    most), but not onto an obstacle or a parked robot. Robots that have
//!    arrived are not conflicts; they are parked bodies to go round (rule
//!    2). Off, `give_way` raises the mean to 1.107 (crossing's median
//!    1.06 to 1.23); `stand_on` the mean to 1.015 and the worst run to
//!    1.55; `turn_further` the mean to 1.043; `goal_course` (conflicts
//!    judged on where the other heads as well as on its velocity) the
//!    mean to 1.020; `pass_behind` the converging formations' worst run
//!    (unicycle) from 1.42 to 1.48 and traffic's (point) from 1.27 to
//!    1.35; `barred` traffic's worst runs from 1.47 to 1.52 and 1.27 to
//!    1.40.
//! 4. **Straight.** Otherwise the robot plans straight at its goal.
//!
//! The rules only read the snapshot and the robot's own history, so they
//! are deterministic: the same snapshots give the same sub-goals. A
//! restarted planner starts with an empty history and needs a full window
//! before it detects a stall. How far the rules see, and so which bodies a
//! planner must read, is [`sight`].

mod detour;
mod give_way;
mod inputs;
mod params;
mod progress;
mod sight;
#[cfg(test)]
mod testing;
mod wedge;

pub use give_way::{courses, lost};
pub use inputs::{DeadlockInputs, MovingBody, MovingRobot};
pub use params::{DeadlockParams, DeadlockParamsError};
pub use sight::sight;

use detour::Detour;
use inputs::Aim;
use nalgebra::{Rotation2, Vector2};
use progress::Progress;
use shared::scenario::DeadlockRule as Rule;

/// One robot's progress history and current detour.
#[derive(Clone, Debug, Default)]
pub struct DeadlockBreaker {
    /// Of the straight run while not on a detour (whether it stalls), of
    /// the detour while on one (whether it stalls in turn).
    progress: Progress,
    last_tick: Option<u64>,
    detour: Detour,
    /// Detours taken so far.
    detours: u64,
}

impl DeadlockBreaker {
    pub fn new() -> Self {
        Self::default()
    }

    /// Room for the history of a window of `p`'s, so that no tick
    /// allocates.
    pub fn reserve(&mut self, p: &DeadlockParams) {
        self.progress.reserve(p);
    }

    /// Detours taken so far.
    pub fn detours(&self) -> u64 {
        self.detours
    }

    /// Whether the detour goes on next tick (after [`Self::goal`]).
    pub fn on_detour(&self) -> bool {
        matches!(self.detour, Detour::Turning { .. })
    }

    /// Starts the stall window afresh: the robot waits for a parked robot
    /// to make way (`make_way.rs`), so standing still is no stall yet.
    pub fn hold_off_stall(&mut self) {
        self.progress.clear();
    }

    /// The point to plan towards: the goal, or a sub-goal beside it. Call
    /// once per planned tick, in tick order.
    pub fn goal(&mut self, inputs: &DeadlockInputs) -> Vector2<f64> {
        let DeadlockInputs {
            tick,
            position,
            goal,
            step_radius,
            ..
        } = *inputs;
        // A gap in the ticks (the robot held, or the planner restarted)
        // makes the history meaningless.
        if self.last_tick.is_some_and(|t| tick != t + 1) {
            self.progress.clear();
        }
        self.last_tick = Some(tick);
        let to_goal = goal - position;
        let distance = to_goal.norm();
        if !(distance.is_finite() && step_radius.is_finite() && step_radius > 0.0) {
            return goal;
        }
        match self.aim(inputs, to_goal, distance) {
            Aim::Goal => goal,
            Aim::Turn(angle) => position + Rotation2::new(angle) * to_goal,
        }
    }

    /// The rules of the module doc, in its order: the first that applies
    /// decides. `to_goal` is the way to the goal, `distance` its length.
    fn aim(&mut self, inputs: &DeadlockInputs, to_goal: Vector2<f64>, distance: f64) -> Aim {
        let (p, r) = (&inputs.params, inputs.step_radius);
        // 1. Follow the detour; past its end (the way open), go on below.
        if let Some(aim) = self.detour.follow(&mut self.progress, inputs) {
            return aim;
        }
        self.progress.remember(distance, inputs.position, p);
        // 2. Stalled: a new detour.
        if p.on(Rule::Detour) && self.progress.stalled(distance, r, p) {
            self.detours += 1;
            self.progress.clear();
            let ticks = p.detour_ticks;
            let new = (p.on(Rule::BackAway))
                .then(|| wedge::back_away(inputs, to_goal, distance, ticks))
                .flatten()
                .unwrap_or_else(|| detour::to_side(inputs, to_goal, ticks));
            self.detour = Detour::start(new);
            return Aim::Turn(new.turn);
        }
        // 3. Give way; 4. otherwise straight at the goal.
        (p.on(Rule::GiveWay))
            .then(|| give_way::turn(inputs, to_goal, distance))
            .flatten()
            .map_or(Aim::Goal, Aim::Turn)
    }
}

#[cfg(test)]
mod tests {
    use super::testing::*;
    use super::*;
    use crate::sight::Extents;

    #[test]
    fn a_robot_making_progress_keeps_its_goal() {
        let mut b = DeadlockBreaker::new();
        let goal = Vector2::new(10.0, 0.0);
        for t in 0..20 {
            let p = Vector2::new(t as f64 * R, 0.0);
            let open = region(p, &[]);
            assert_eq!(b.goal(&inputs(t, p, goal, &[], &[], &open)), goal);
        }
        assert_eq!(b.detours(), 0);
    }

    /// The knobs are read: a longer window makes a stalled robot detour a
    /// tick later, a wider least turn gives way further, a shorter horizon
    /// sees no conflict, and a wider range for bodies sees farther.
    #[test]
    fn the_knobs_change_the_decision() {
        let (p, goal) = (Vector2::zeros(), STUCK_GOAL);
        let blocked = region(p, &[blocker_ahead(p)]);
        let first_detour = |params: DeadlockParams| {
            let mut b = DeadlockBreaker::new();
            (0..10).find(|&t| {
                let i = inputs(t, p, goal, &[], &[], &blocked);
                b.goal(&DeadlockInputs { params, ..i }) != goal
            })
        };
        assert_eq!(first_detour(*D), Some(3));
        assert_eq!(first_detour(DeadlockParams { window: 4, ..*D }), Some(4));

        let open = region(p, &[]);
        let oncoming = moving(
            &[MovingBody {
                position: Vector2::new(1.0, 0.0),
                velocity: Vector2::new(-R, 0.0),
                radius: 0.1,
            }],
            goal.norm(),
        );
        let angle = |params: DeadlockParams| {
            let i = inputs(0, p, goal, &oncoming, &[], &open);
            let g = DeadlockBreaker::new().goal(&DeadlockInputs { params, ..i });
            g.y.atan2(g.x)
        };
        assert!((angle(*D) + 15f64.to_radians()).abs() < 1e-9);
        let wider = DeadlockParams {
            keep_right_degrees: 25.0,
            ..*D
        };
        assert!((angle(wider) + 25f64.to_radians()).abs() < 1e-9);
        let short = DeadlockParams {
            conflict_horizon_ticks: 1.0,
            ..*D
        };
        assert_eq!(angle(short), 0.0, "contact is about 3 ticks away");

        let e = Extents {
            robot_radius: 0.1,
            robot_speed: 0.0,
            obstacle_radius: 0.2,
            obstacle_safety: 0.3,
            obstacle_speed: 0.0,
        };
        let near = sight(&D, R, 1.0, 0.1, 0.01, 3.0, &e);
        let far = sight(
            &DeadlockParams {
                body_range: 2.0,
                ..*D
            },
            R,
            1.0,
            0.1,
            0.01,
            3.0,
            &e,
        );
        assert!(far.obstacles > near.obstacles, "{near:?} {far:?}");
    }

    #[test]
    fn a_gap_in_ticks_restarts_the_window() {
        let mut b = DeadlockBreaker::new();
        let goal = Vector2::new(10.0, 0.0);
        let p = Vector2::zeros();
        let blocked = region(p, &[blocker_ahead(p)]);
        let w = u64::from(D.window);
        // Without the gap tick w would detour; with it the window refills
        // from tick w + 1 and is full at tick 2w + 1.
        for t in (0..w).chain(w + 1..=2 * w) {
            let g = b.goal(&inputs(t, p, goal, &[], &[], &blocked));
            assert_eq!(g, goal, "tick {t}");
        }
        assert_ne!(
            b.goal(&inputs(2 * w + 1, p, goal, &[], &[], &blocked)),
            goal
        );
    }
}
