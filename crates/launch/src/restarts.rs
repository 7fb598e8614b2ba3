//! The planner restarts `fleet run --restart-after` owes: when a planner
//! dies, when to start its successor.

/// The planner restarts the launcher owes.
pub struct Restarts {
    pub after: Option<u64>,
    /// Scheduled kills not yet seen to happen.
    pub scheduled: Vec<shared::faults::Kill>,
    /// (robot, tick at which it must be back).
    pub due: Vec<(usize, u64)>,
}

impl Restarts {
    /// Restarts `after` ticks (none without), for a run whose world kills
    /// planners on `scheduled`.
    pub fn new(after: Option<u64>, scheduled: &[shared::faults::Kill]) -> Self {
        Self {
            after,
            scheduled: scheduled.to_vec(),
            due: Vec::new(),
        }
    }

    /// A planner died. A scheduled kill is restarted on the world's schedule
    /// (a lockstep world holds that tick for it); any other death `after`
    /// ticks from the last tick seen.
    pub fn planner_died(&mut self, robot: usize, latest: Option<u64>) {
        let Some(after) = self.after else { return };
        let tick_now = latest.unwrap_or(0);
        let scheduled = self
            .scheduled
            .iter()
            .position(|k| k.robot as usize == robot && k.tick <= tick_now + 1);
        let back_at = match scheduled {
            Some(i) => self.scheduled.remove(i).tick + after,
            None => tick_now + after,
        };
        self.due.push((robot, back_at));
    }

    /// Robots whose planner must start now: one tick early, so it has
    /// joined when the world publishes the tick it is due back at.
    pub fn take_due(&mut self, latest: Option<u64>) -> Vec<usize> {
        let Some(tick) = latest else {
            return Vec::new();
        };
        let (now, later): (Vec<_>, Vec<_>) = self.due.iter().partition(|(_, at)| tick + 1 >= *at);
        self.due = later;
        now.into_iter().map(|(r, _)| r).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::faults::Kill;

    #[test]
    fn scheduled_kills_restart_on_schedule_others_after_the_tick_seen() {
        let mut r = Restarts {
            after: Some(3),
            scheduled: vec![Kill { robot: 2, tick: 5 }],
            due: Vec::new(),
        };
        r.planner_died(2, Some(4)); // the world killed it before publishing 5
        r.planner_died(1, Some(6)); // killed by hand
        assert_eq!(r.due, vec![(2, 8), (1, 9)]);
        assert!(r.take_due(Some(6)).is_empty());
        assert_eq!(r.take_due(Some(7)), vec![2], "started one tick early");
        assert_eq!(r.take_due(Some(8)), vec![1]);
        assert!(r.due.is_empty());
    }

    #[test]
    fn without_restart_after_nothing_restarts() {
        let mut r = Restarts {
            after: None,
            scheduled: vec![],
            due: Vec::new(),
        };
        r.planner_died(0, Some(3));
        assert!(r.take_due(Some(100)).is_empty());
    }
}
