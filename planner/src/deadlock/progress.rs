//! A robot's progress over the last window of ticks: whether its straight
//! run stalled, and (read by the detour) whether a detour did.

use super::{PROGRESS_FRACTION, WINDOW};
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

    /// Adds this tick to the history, keeping a window of it.
    pub(super) fn remember(&mut self, distance: f64, position: Vector2<f64>) {
        self.history.push_back((distance, position));
        if self.history.len() > WINDOW + 1 {
            self.history.pop_front();
        }
    }

    /// The distance to the goal and the position a window ago, once a
    /// whole window is in.
    pub(super) fn window_ago(&self) -> Option<(f64, Vector2<f64>)> {
        (self.history.len() > WINDOW).then(|| self.history[0])
    }

    /// Whether the straight run stalled: over the last window (it ends at
    /// `distance` from the goal) it came less than the stall fraction of
    /// full steps closer.
    pub(super) fn stalled(&self, distance: f64, step_radius: f64) -> bool {
        self.window_ago().is_some_and(|(then, _)| {
            then - distance < PROGRESS_FRACTION * WINDOW as f64 * step_radius
        })
    }
}
