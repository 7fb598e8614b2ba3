//! A robot's progress over the last window of ticks: whether its straight
//! run stalled, and (read by the detour) whether a detour did.

use super::params::DeadlockParams;
use nalgebra::Vector2;
use std::collections::VecDeque;

/// Distances to the goal and positions, newest last, over at most a
/// window.
#[derive(Clone, Debug, Default)]
pub(super) struct Progress {
    history: VecDeque<(f64, Vector2<f64>)>,
}

impl Progress {
    /// Forgets the history: a new window starts.
    pub(super) fn clear(&mut self) {
        self.history.clear();
    }

    /// Room for a whole window, so that [`Self::remember`] allocates
    /// nothing.
    pub(super) fn reserve(&mut self, p: &DeadlockParams) {
        self.history.reserve(p.window as usize + 2);
    }

    /// Adds this tick to the history, keeping a window of it.
    pub(super) fn remember(&mut self, distance: f64, position: Vector2<f64>, p: &DeadlockParams) {
        self.history.push_back((distance, position));
        if self.history.len() > p.window as usize + 1 {
            self.history.pop_front();
        }
    }

    /// The distance to the goal and the position a window ago, once a
    /// whole window is in.
    pub(super) fn window_ago(&self, p: &DeadlockParams) -> Option<(f64, Vector2<f64>)> {
        (self.history.len() > p.window as usize).then(|| self.history[0])
    }

    /// Whether the straight run stalled: over the last window (it ends at
    /// `distance` from the goal) it came less than the stall fraction of
    /// full steps closer.
    pub(super) fn stalled(&self, distance: f64, step_radius: f64, p: &DeadlockParams) -> bool {
        self.window_ago(p).is_some_and(|(then, _)| {
            then - distance < p.progress_fraction * f64::from(p.window) * step_radius
        })
    }
}
