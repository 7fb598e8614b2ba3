//! Command-line values that several binaries take, parsed the same way
//! everywhere (clap value parsers: a bad value is a usage error, exit 2).

/// Where `fleet foxglove` (and `fleet run --foxglove`) listens unless
/// told: Foxglove's own default port, on loopback.
pub const FOXGLOVE_LISTEN: &str = "127.0.0.1:8765";

/// The slowest and fastest tick rates: below, a tick would outlast any
/// run; above, a tick is shorter than one wake-up of a planner.
pub const RATE_RANGE: std::ops::RangeInclusive<f64> = 0.001..=100_000.0;

/// A tick rate in Hz, within [`RATE_RANGE`].
/// `--chaos RATE`: kills per 100 ticks, a finite number from 0 up.
pub fn chaos_rate(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(rate) if rate.is_finite() && rate >= 0.0 => Ok(rate),
        _ => Err(format!(
            "{text:?} is not a rate of kills per 100 ticks (a number from 0 up, e.g. 2)"
        )),
    }
}

pub fn tick_rate(text: &str) -> Result<f64, String> {
    let hz: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("{text:?} is not a number of Hz"))?;
    if RATE_RANGE.contains(&hz) {
        Ok(hz)
    } else {
        Err(format!(
            "the rate must be between {} and {} Hz, got {text}",
            RATE_RANGE.start(),
            RATE_RANGE.end()
        ))
    }
}

/// Robot ids given on a command line as `3,4` or `0-2,7`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RobotList(pub Vec<u32>);

impl std::str::FromStr for RobotList {
    type Err = String;
    fn from_str(text: &str) -> Result<Self, String> {
        robot_list(text).map(Self)
    }
}

impl std::fmt::Display for RobotList {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ids: Vec<String> = self.0.iter().map(u32::to_string).collect();
        f.write_str(&ids.join(","))
    }
}

/// The robots of one joined host, `[NAME=]ROBOTS` (`hostb=3,4` or `3,4`):
/// how `fleet run --remote` says which robots plan elsewhere, and how the
/// monitor splits latency by host.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HostGroup {
    /// The host's name; a group without one takes any host that joins it.
    pub name: Option<String>,
    pub robots: RobotList,
}

impl HostGroup {
    /// The name reports give the group: its own, or `joined-K` (K from 1,
    /// its place among the run's groups).
    pub fn label(&self, k: usize) -> String {
        self.name
            .clone()
            .unwrap_or_else(|| format!("joined-{}", k + 1))
    }
}

impl std::str::FromStr for HostGroup {
    type Err = String;
    fn from_str(text: &str) -> Result<Self, String> {
        let (name, robots) = match text.split_once('=') {
            Some((name, robots)) => {
                crate::remote::check_host(name)?;
                (Some(name.to_string()), robots)
            }
            None => (None, text),
        };
        Ok(Self {
            name,
            robots: robots.parse()?,
        })
    }
}

impl std::fmt::Display for HostGroup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.name {
            Some(name) => write!(f, "{name}={}", self.robots),
            None => write!(f, "{}", self.robots),
        }
    }
}

/// A list of robot ids, `3,4` or `0-2,7`: sorted, each once.
pub fn robot_list(text: &str) -> Result<Vec<u32>, String> {
    let mut robots = Vec::new();
    for part in text.split(',').map(str::trim) {
        let id = |s: &str| {
            s.trim()
                .parse::<u32>()
                .map_err(|_| format!("{s:?} in {text:?} is not a robot id"))
        };
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (id(a)?, id(b)?);
                if a > b {
                    return Err(format!("{part:?} in {text:?} is an empty range"));
                }
                robots.extend(a..=b);
            }
            None => robots.push(id(part)?),
        }
    }
    robots.sort_unstable();
    robots.dedup();
    Ok(robots)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_lists_take_ids_and_ranges() {
        assert_eq!(robot_list("3,4"), Ok(vec![3, 4]));
        assert_eq!(robot_list("7, 0-2,1"), Ok(vec![0, 1, 2, 7]));
        for bad in ["", "a", "3,", "4-2", "-1"] {
            assert!(robot_list(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn host_groups_round_trip() {
        for text in ["hostb=3,4", "0-2"] {
            let group: HostGroup = text.parse().unwrap();
            assert_eq!(group.to_string().parse::<HostGroup>(), Ok(group));
        }
        assert_eq!("3,4".parse::<HostGroup>().unwrap().label(1), "joined-2");
        assert!("bad name=3".parse::<HostGroup>().is_err());
    }

    #[test]
    fn rates_must_be_positive_and_finite() {
        assert_eq!(tick_rate("10"), Ok(10.0));
        assert_eq!(tick_rate("0.5"), Ok(0.5));
        for bad in ["0", "-1", "1e-300", "inf", "NaN", "fast", ""] {
            assert!(tick_rate(bad).is_err(), "{bad}");
        }
    }
}
