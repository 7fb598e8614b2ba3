//! Fault-injection schedules, as given on the command line and handed from
//! the launcher to the world: `ROBOT@TICK` means "SIGKILL robot ROBOT's
//! planner just before tick TICK is published", `ROBOT@TICK:TICKS` "SIGSTOP
//! it just before tick TICK and SIGCONT it just before tick TICK + TICKS",
//! and `ROBOT:MS` "its planner answers MS milliseconds late every tick".

use std::fmt;
use std::str::FromStr;

/// The robot id `text` at the head of the argument `whole`.
pub fn robot_id(text: &str, whole: &str) -> Result<u32, String> {
    text.trim()
        .parse()
        .map_err(|_| format!("{text:?} in {whole:?} is not a robot id"))
}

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
        let robot = robot_id(robot, s)?;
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

/// `--stop ROBOT@TICK:TICKS`: robot ROBOT's planner is stopped (SIGSTOP)
/// for the ticks `TICK..TICK + TICKS`, a planner that hangs and comes back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Stop {
    pub robot: u32,
    pub tick: u64,
    pub ticks: u64,
}

impl Stop {
    /// The tick before which the planner is continued (SIGCONT).
    pub fn until(&self) -> u64 {
        self.tick + self.ticks
    }
}

impl FromStr for Stop {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let shape = || format!("{s:?} is not ROBOT@TICK:TICKS, e.g. 3@10:5");
        let (at, ticks) = s.rsplit_once(':').ok_or_else(shape)?;
        let Kill { robot, tick } = at.parse().map_err(|_| shape())?;
        let ticks = match ticks.trim().parse() {
            Ok(t) if t > 0 => t,
            _ => {
                return Err(format!(
                    "{ticks:?} in {s:?} is not a number of ticks (1 or more)"
                ))
            }
        };
        Ok(Stop { robot, tick, ticks })
    }
}

impl fmt::Display for Stop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}@{}:{}", self.robot, self.tick, self.ticks)
    }
}

/// `--slow ROBOT:MS`: robot ROBOT's planner answers MS milliseconds late
/// every tick, a planner on a loaded machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Slow {
    pub robot: u32,
    pub ms: u64,
}

impl FromStr for Slow {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (robot, ms) = s
            .split_once(':')
            .ok_or_else(|| format!("{s:?} is not ROBOT:MS, e.g. 2:300"))?;
        Ok(Slow {
            robot: robot_id(robot, s)?,
            ms: ms
                .trim()
                .parse()
                .map_err(|_| format!("{ms:?} in {s:?} is not a number of milliseconds"))?,
        })
    }
}

impl fmt::Display for Slow {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.robot, self.ms)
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

/// `--chaos RATE`: kills at RATE per 100 ticks on average over ticks
/// `1..=last_tick`, drawn from `seed` (the same seed gives the same
/// schedule). Each tick has RATE/100 kills on average, its whole part for
/// sure and one more with the probability of its fraction. A robot is
/// never killed again within `spacing` ticks of its last kill, so its
/// restarted planner is back first; a tick with no such robot left kills
/// fewer.
pub fn chaos_kills(seed: u64, robots: u32, rate: f64, last_tick: u64, spacing: u64) -> Vec<Kill> {
    let per_tick = rate.max(0.0) / 100.0;
    let (whole, fraction) = (per_tick.floor() as u64, per_tick.fract());
    let mut last_killed = vec![None::<u64>; robots as usize];
    let mut kills = Vec::new();
    for tick in 1..=last_tick {
        let draw = |k: u32| crate::seed::step_seed(seed ^ 0x6368_616f_732d_6b6c, k, tick); // "chaos-kl"
                                                                                           // 53 random bits as a number in [0, 1).
        let unit = |bits: u64| (bits >> 11) as f64 / (1u64 << 53) as f64;
        let count = whole + u64::from(unit(draw(u32::MAX)) < fraction);
        for k in 0..count {
            let ready: Vec<u32> = (0..robots)
                .filter(|&r| last_killed[r as usize].is_none_or(|t| tick >= t + spacing))
                .collect();
            if ready.is_empty() {
                break;
            }
            let robot = ready[(draw(k as u32) % ready.len() as u64) as usize];
            last_killed[robot as usize] = Some(tick);
            kills.push(Kill { robot, tick });
        }
    }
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
    fn chaos_kills_come_at_their_rate_seeded_and_spaced() {
        let a = chaos_kills(7, 100, 2.0, 18_000, 3);
        assert_eq!(a, chaos_kills(7, 100, 2.0, 18_000, 3));
        assert_ne!(a, chaos_kills(8, 100, 2.0, 18_000, 3));
        // 360 expected; the binomial's standard deviation is about 19.
        assert!((300..=420).contains(&a.len()), "{}", a.len());
        assert!(a.windows(2).all(|w| w[0].tick <= w[1].tick));
        assert!(a
            .iter()
            .all(|k| k.robot < 100 && (1..=18_000).contains(&k.tick)));
        for robot in 0..100 {
            let ticks: Vec<u64> = a
                .iter()
                .filter(|k| k.robot == robot)
                .map(|k| k.tick)
                .collect();
            assert!(
                ticks.windows(2).all(|w| w[1] >= w[0] + 3),
                "{robot}: {ticks:?}"
            );
        }
        // More than one a tick: the whole part for sure.
        let dense = chaos_kills(1, 50, 250.0, 10, 1);
        assert!(dense.len() >= 20, "{}", dense.len());
        // Spacing wins over the rate when there are too few robots.
        assert_eq!(chaos_kills(1, 2, 300.0, 1, 5).len(), 2);
        assert!(chaos_kills(1, 10, 0.0, 1000, 1).is_empty());
    }

    #[test]
    fn parses_stops_and_slow_planners() {
        let stop: Stop = "3@10:5".parse().unwrap();
        assert_eq!(
            stop,
            Stop {
                robot: 3,
                tick: 10,
                ticks: 5
            }
        );
        assert_eq!(stop.until(), 15);
        assert_eq!(stop.to_string(), "3@10:5");
        for bad in ["3@10", "3:5", "3@10:0", "3@10:x", "x@10:5"] {
            assert!(bad.parse::<Stop>().is_err(), "{bad}");
        }
        assert_eq!("2:300".parse(), Ok(Slow { robot: 2, ms: 300 }));
        assert_eq!(Slow { robot: 2, ms: 300 }.to_string(), "2:300");
        for bad in ["2", "2:x", "x:300"] {
            assert!(bad.parse::<Slow>().is_err(), "{bad}");
        }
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
