//! Fault-injection schedules, as given on the command line and handed from
//! the launcher to the world: `ROBOT@TICK` means "SIGKILL robot ROBOT's
//! planner just before tick TICK is published".

use std::fmt;
use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Kill {
    pub robot: u32,
    pub tick: u64,
}

impl FromStr for Kill {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (robot, tick) = s
            .split_once('@')
            .ok_or_else(|| format!("{s:?} is not ROBOT@TICK, e.g. 2@3"))?;
        let robot = robot
            .trim()
            .parse()
            .map_err(|_| format!("{robot:?} in {s:?} is not a robot id"))?;
        let tick = tick
            .trim()
            .parse()
            .map_err(|_| format!("{tick:?} in {s:?} is not a tick"))?;
        Ok(Kill { robot, tick })
    }
}

impl fmt::Display for Kill {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}@{}", self.robot, self.tick)
    }
}

/// `count` kills of distinct robots at ticks in `1..=last_tick`, drawn from
/// `seed`: the same seed gives the same schedule.
pub fn random_kills(seed: u64, robots: u32, count: u32, last_tick: u64) -> Vec<Kill> {
    let mut state = seed ^ 0x6b69_6c6c_2d72_6e64; // "kill-rnd"
    let mut next = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        crate::seed::step_seed(state, 0, 0)
    };
    let mut pool: Vec<u32> = (0..robots).collect();
    let mut kills = Vec::new();
    for _ in 0..count.min(robots) {
        let robot = pool.swap_remove((next() % pool.len() as u64) as usize);
        let tick = 1 + next() % last_tick.max(1);
        kills.push(Kill { robot, tick });
    }
    kills.sort_by_key(|k| (k.tick, k.robot));
    kills
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_robot_at_tick() {
        assert_eq!("2@3".parse(), Ok(Kill { robot: 2, tick: 3 }));
        assert!("2".parse::<Kill>().is_err());
        assert!("x@3".parse::<Kill>().is_err());
        assert_eq!(Kill { robot: 4, tick: 5 }.to_string(), "4@5");
    }

    #[test]
    fn random_kills_are_seeded_distinct_and_in_range() {
        let a = random_kills(9, 20, 6, 30);
        assert_eq!(a, random_kills(9, 20, 6, 30));
        assert_ne!(a, random_kills(10, 20, 6, 30));
        assert_eq!(a.len(), 6);
        let mut robots: Vec<u32> = a.iter().map(|k| k.robot).collect();
        robots.dedup();
        robots.sort();
        robots.dedup();
        assert_eq!(robots.len(), 6);
        assert!(a.iter().all(|k| k.robot < 20 && (1..=30).contains(&k.tick)));
        assert_eq!(
            random_kills(1, 3, 10, 5).len(),
            3,
            "never more kills than robots"
        );
    }
}
