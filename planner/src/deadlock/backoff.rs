//! Backing off when detours fail: a detour that did not help makes the
//! next one longer, and one that ended pinned on a side that bodies chose
//! sends the next to the other side (rule 4).

use super::detour::{Chosen, Detour, NewDetour};
use super::params::DeadlockParams;
use shared::scenario::DeadlockRule;

/// The count of detours and of those in a row that failed.
#[derive(Clone, Debug, Default)]
pub(super) struct Backoff {
    /// Detours taken so far.
    detours: u64,
    /// Distance to the goal when the last detour started; `None` before
    /// the first.
    last_start: Option<f64>,
    /// Detours in a row that each started less than a step closer.
    failed: u32,
}

impl Backoff {
    /// Detours taken so far.
    pub(super) fn detours(&self) -> u64 {
        self.detours
    }

    /// Counts a detour that starts `distance` from the goal and says how
    /// many ticks it lasts: `detour_ticks`, doubled for each detour in a
    /// row that started less than a step (`step_radius`) closer than the
    /// one before it, at most `max_backoff` times. Knobs that validate
    /// never reach the saturation; it keeps others from panicking.
    pub(super) fn start(&mut self, distance: f64, step_radius: f64, p: &DeadlockParams) -> u32 {
        if self
            .last_start
            .is_some_and(|last| distance > last - step_radius)
        {
            self.failed = self.failed.saturating_add(1);
        } else {
            self.failed = 0;
        }
        self.detours += 1;
        self.last_start = Some(distance);
        let doublings = if p.on(DeadlockRule::Backoff) {
            self.failed.min(p.max_backoff).min(u32::BITS - 1)
        } else {
            0
        };
        p.detour_ticks.saturating_mul(1 << doublings)
    }
}

/// Rule 4: after a detour that ended pinned on a side that bodies chose
/// (`last`), a detour of `ticks` ticks to the mirror side.
pub(super) fn other_side(last: Detour, ticks: u32) -> Option<NewDetour> {
    match last {
        Detour::Blocked { turn } => Some(NewDetour {
            turn: -turn,
            ticks,
            chosen: Chosen::OtherSide,
        }),
        Detour::None | Detour::Turning { .. } => None,
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::super::DeadlockBreaker;
    use nalgebra::Vector2;

    #[test]
    fn detours_that_do_not_help_grow_longer() {
        let mut b = DeadlockBreaker::new();
        let goals = blocked_on(&mut b, 200, sliding, &[]);
        let runs = detour_runs(&goals);
        let d = D.detour_ticks;
        assert_eq!(runs[..5], [d, 2 * d, 4 * d, 8 * d, 8 * d], "{runs:?}");
    }

    /// Pinned on a wall, a robot turns towards the wall's short end; when
    /// that detour ends pinned, the next one takes the other side, and the
    /// sides go on alternating while every detour ends pinned.
    #[test]
    fn a_detour_pinned_by_obstacles_takes_the_other_side_next() {
        let wall = wall_right_of_the_way();
        let mut b = DeadlockBreaker::new();
        let goals = stuck(&mut b, 60, &wall);
        let p = Vector2::zeros();
        let mut sides = Vec::new();
        for (t, g) in goals.iter().enumerate() {
            if *g != STUCK_GOAL && (t == 0 || goals[t - 1] == STUCK_GOAL) {
                sides.push(turns_right(p, *g));
            }
        }
        // The first detour lasts less than a window, so it ends on time:
        // the second keeps its side.
        assert_eq!(sides[..5], [true, true, false, true, false], "{sides:?}");
    }
}
