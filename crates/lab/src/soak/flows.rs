//! The soak's default scenario.

use shared::scenario::{ObstacleSpec, PlannerConfig, RobotSpec, Scenario, WorldConfig};
use std::f64::consts::FRAC_PI_2;

/// Two flows of `robots` robots (half up, half down, on lanes 0.5 m apart)
/// through a row of obstacles 5 m long: every leg meets the other flow.
/// The robots shuttle (`fleet run --max-ticks` sets how long).
pub fn scenario(robots: u32) -> Scenario {
    let robot = |i: u32| {
        let x = f64::from(i / 2) + 0.5 * f64::from(i % 2);
        let (from, to, heading) = if i.is_multiple_of(2) {
            (0.0, 5.0, FRAC_PI_2)
        } else {
            (5.0, 0.0, -FRAC_PI_2)
        };
        RobotSpec {
            heading,
            ..RobotSpec::new([x, from], [x, to])
        }
    };
    Scenario {
        name: format!("flows-{robots}"),
        seed: 1,
        world: WorldConfig {
            max_ticks: 100,
            shuttle: true,
            ..WorldConfig::default()
        },
        planner: PlannerConfig {
            weights: [0.4, 0.3, 0.3],
            ..PlannerConfig::default()
        },
        robots: (0..robots).map(robot).collect(),
        // An obstacle in every third upward lane, as in crowd-20.
        obstacles: (2..robots.div_ceil(2))
            .step_by(3)
            .map(|lane| ObstacleSpec::standing([f64::from(lane), 2.5], 0.15, 0.3))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scenario is one `fleet run` accepts, with every robot's lane
    /// crossing the other flow.
    #[test]
    fn the_flows_are_a_valid_scenario() {
        let s = scenario(10);
        let again = Scenario::parse(&s.to_toml(), "flows").unwrap();
        assert_eq!(again, s);
        assert_eq!(s.robots.len(), 10);
        assert!(s.world.shuttle);
        assert!(s.robots.iter().all(|r| r.start[0] == r.goal[0]));
        assert_eq!(s.obstacles.len(), 1);
    }
}
