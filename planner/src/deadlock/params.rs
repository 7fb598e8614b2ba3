//! Deadlock breaking's knobs, with the defaults the benchmark suite runs
//! with (the scenario schema's, `[planner.deadlock]`).

use shared::scenario::{DeadlockConfig, DeadlockRule, MAX_KEEP_RIGHT_STEPS};
use shared::world_state::DeadlockSettings;
use std::f64::consts::{FRAC_PI_3, PI};
use thiserror::Error;

/// Every number of deadlock breaking's rules in one place, in the units a
/// scenario's `[planner.deadlock]` gives them; the rule numbers are the
/// module doc's. `Default` is the scenario schema's default.
///
/// Angles are in degrees. Each is turned into radians so that its default
/// gives, to the bit, the radians deadlock breaking used before it had
/// knobs: the keep-right angles as `degrees * PI / 180.0` (15° and 5°,
/// the expression they were written with), the detour's as π/3 scaled by
/// `degrees / 60` (60° gives `FRAC_PI_3`, the nearest double to π/3,
/// which `60.0 * PI / 180.0` misses by one unit in the last place). The
/// head-on test keeps a cosine instead of an angle: cos 135° computed
/// misses -1/√2 (`FRAC_1_SQRT_2`) by the last bit too.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeadlockParams {
    /// Ticks over which progress is judged: the straight run stalls, or a
    /// detour does (rule 1), over this many.
    pub window: u32,
    /// Stalled: progress below this fraction of what full steps would make
    /// over the window.
    pub progress_fraction: f64,
    /// Ticks a detour lasts (rule 2).
    pub detour_ticks: u32,
    /// Degrees off the goal direction a detour heads (rule 2).
    pub detour_degrees: f64,
    /// Ticks a robot wedged against another backs away (rule 2).
    pub retreat_ticks: u32,
    /// Metres from the robot within which a body's surface decides a
    /// detour's side (rule 2).
    pub body_range: f64,
    /// Ticks ahead within which a predicted contact with a moving robot is
    /// a conflict (rule 3).
    pub conflict_horizon_ticks: f64,
    /// Two robots meet head-on when the cosine of the angle between their
    /// velocities is at most this (rule 3).
    pub head_on_cos: f64,
    /// Degrees off the goal direction a robot giving way aims at least
    /// (rule 3).
    pub keep_right_degrees: f64,
    /// Degrees of each further turn while a crossing robot it gives way to
    /// is still in its way (rule 3).
    pub keep_right_step_degrees: f64,
    /// Further turns, at most (rule 3).
    pub keep_right_steps: u32,
    /// Step radii farther from its goal by which a crossing robot stands on
    /// (rule 3).
    pub priority_steps: f64,
    /// The rules turned off, a bit each ([`DeadlockRule::bit`]); bits of no
    /// rule turn nothing off.
    pub off: u32,
}

/// The scenario schema's defaults, so they are written down once.
impl Default for DeadlockParams {
    fn default() -> Self {
        Self::from(&DeadlockConfig::default().settings())
    }
}

/// The knobs a world publishes to its planners with each state.
impl From<&DeadlockSettings> for DeadlockParams {
    fn from(s: &DeadlockSettings) -> Self {
        Self {
            window: s.window,
            progress_fraction: s.progress_fraction,
            detour_ticks: s.detour_ticks,
            detour_degrees: s.detour_degrees,
            retreat_ticks: s.retreat_ticks,
            body_range: s.body_range,
            conflict_horizon_ticks: s.conflict_horizon_ticks,
            head_on_cos: s.head_on_cos,
            keep_right_degrees: s.keep_right_degrees,
            keep_right_step_degrees: s.keep_right_step_degrees,
            keep_right_steps: s.keep_right_steps,
            priority_steps: s.priority_steps,
            off: s.off,
        }
    }
}

/// The knobs of the settings a world publishes with each state.
impl From<&shared::PlannerSettings> for DeadlockParams {
    fn from(s: &shared::PlannerSettings) -> Self {
        Self::from(&s.deadlock)
    }
}

/// Why a set of [`DeadlockParams`] was rejected by
/// [`DeadlockParams::validate`].
#[derive(Clone, Debug, Error, PartialEq)]
pub enum DeadlockParamsError {
    /// A number is infinite or not a number.
    #[error("{name} must be a finite number, got {value}")]
    NotFinite {
        /// The field.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A tick count (`window`, `detour_ticks`, `retreat_ticks`) is 0.
    #[error("{0} must be at least 1 tick")]
    NoTicks(&'static str),
    /// A distance, an angle or a horizon is negative.
    #[error("{name} must not be negative, got {value}")]
    Negative {
        /// The field.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// `progress_fraction` is not in (0, 1].
    #[error("progress_fraction must lie in (0, 1], got {0}")]
    ProgressFraction(f64),
    /// `detour_degrees` is not in (0, 180].
    #[error("detour_degrees must lie in (0, 180], got {0}")]
    DetourDegrees(f64),
    /// `head_on_cos` is not a cosine, in [-1, 1].
    #[error("head_on_cos must lie in [-1, 1], got {0}")]
    HeadOnCos(f64),
    /// `keep_right_steps` is over [`MAX_KEEP_RIGHT_STEPS`]: each further
    /// turn is checked against the robots in sight, every tick.
    #[error("keep_right_steps {0} is more than {MAX_KEEP_RIGHT_STEPS}")]
    KeepRightSteps(u32),
    /// The widest turn to give way, `keep_right_degrees` and
    /// `keep_right_steps` steps of `keep_right_step_degrees`, is over 180°.
    #[error("giving way turns up to {0} degrees, more than 180")]
    KeepRightTurn(f64),
}

impl DeadlockParams {
    /// Whether `rule` is on (not turned off by `[planner.deadlock] off`).
    pub fn on(&self, rule: DeadlockRule) -> bool {
        self.off & rule.bit() == 0
    }

    /// Checks the knobs; callers that take them from users should call
    /// this and report the error. The scenario's validation refuses the
    /// same values.
    pub fn validate(&self) -> Result<(), DeadlockParamsError> {
        use DeadlockParamsError as E;
        let numbers = [
            ("progress_fraction", self.progress_fraction),
            ("detour_degrees", self.detour_degrees),
            ("body_range", self.body_range),
            ("conflict_horizon_ticks", self.conflict_horizon_ticks),
            ("head_on_cos", self.head_on_cos),
            ("keep_right_degrees", self.keep_right_degrees),
            ("keep_right_step_degrees", self.keep_right_step_degrees),
            ("priority_steps", self.priority_steps),
        ];
        if let Some(&(name, value)) = numbers.iter().find(|(_, v)| !v.is_finite()) {
            return Err(E::NotFinite { name, value });
        }
        let counts = [
            ("window", self.window),
            ("detour_ticks", self.detour_ticks),
            ("retreat_ticks", self.retreat_ticks),
        ];
        if let Some(&(name, _)) = counts.iter().find(|(_, n)| *n == 0) {
            return Err(E::NoTicks(name));
        }
        let non_negative = [
            ("body_range", self.body_range),
            ("conflict_horizon_ticks", self.conflict_horizon_ticks),
            ("keep_right_degrees", self.keep_right_degrees),
            ("keep_right_step_degrees", self.keep_right_step_degrees),
            ("priority_steps", self.priority_steps),
        ];
        if let Some(&(name, value)) = non_negative.iter().find(|(_, v)| *v < 0.0) {
            return Err(E::Negative { name, value });
        }
        if !(self.progress_fraction > 0.0 && self.progress_fraction <= 1.0) {
            return Err(E::ProgressFraction(self.progress_fraction));
        }
        if !(self.detour_degrees > 0.0 && self.detour_degrees <= 180.0) {
            return Err(E::DetourDegrees(self.detour_degrees));
        }
        if !(-1.0..=1.0).contains(&self.head_on_cos) {
            return Err(E::HeadOnCos(self.head_on_cos));
        }
        if self.keep_right_steps > MAX_KEEP_RIGHT_STEPS {
            return Err(E::KeepRightSteps(self.keep_right_steps));
        }
        let most = self.keep_right_degrees
            + f64::from(self.keep_right_steps) * self.keep_right_step_degrees;
        if most > 180.0 {
            return Err(E::KeepRightTurn(most));
        }
        Ok(())
    }

    /// [`Self::detour_degrees`] in radians, scaled from π/3 (see the
    /// struct's doc).
    pub fn detour_angle(&self) -> f64 {
        FRAC_PI_3 * (self.detour_degrees / 60.0)
    }

    /// [`Self::keep_right_degrees`] in radians.
    pub fn keep_right_angle(&self) -> f64 {
        radians(self.keep_right_degrees)
    }

    /// [`Self::keep_right_step_degrees`] in radians.
    pub fn keep_right_step(&self) -> f64 {
        radians(self.keep_right_step_degrees)
    }
}

/// Degrees in radians, as the keep-right angles were written.
fn radians(degrees: f64) -> f64 {
    degrees * PI / 180.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::scenario::Scenario;
    use std::f64::consts::FRAC_1_SQRT_2;

    /// The defaults in their units, and every one the same to the bit as
    /// the number deadlock breaking used before it had knobs.
    #[test]
    fn defaults_are_the_tuned_values_to_the_bit() {
        let d = DeadlockParams::default();
        assert_eq!(d.validate(), Ok(()));
        assert_eq!((d.window, d.detour_ticks, d.retreat_ticks), (3, 4, 2));
        assert_eq!(d.keep_right_steps, 6);
        let bits = |v: f64| v.to_bits();
        assert_eq!(bits(d.progress_fraction), bits(0.4));
        assert_eq!(bits(d.body_range), bits(1.0));
        assert_eq!(bits(d.conflict_horizon_ticks), bits(5.0));
        assert_eq!(bits(d.priority_steps), bits(2.0));
        assert_eq!(bits(d.head_on_cos), bits(-FRAC_1_SQRT_2));
        assert_eq!(bits(d.detour_angle()), bits(FRAC_PI_3));
        assert_eq!(bits(d.keep_right_angle()), bits(15.0 * PI / 180.0));
        assert_eq!(bits(d.keep_right_step()), bits(5.0 * PI / 180.0));
        // Why the detour's angle is scaled from π/3, and why the head-on
        // test keeps a cosine: the plain conversions are a bit off.
        assert_ne!(bits(radians(60.0)), bits(FRAC_PI_3));
        let computed = radians(135.0).cos();
        assert_ne!(bits(computed), bits(-FRAC_1_SQRT_2));
        assert!((computed + FRAC_1_SQRT_2).abs() < 1e-15);
        // Both conversions are degrees to radians all the same.
        for degrees in [1.0, 30.0, 45.0, 90.0, 179.0] {
            let p = DeadlockParams {
                detour_degrees: degrees,
                keep_right_degrees: degrees,
                ..d
            };
            assert!((p.detour_angle() - degrees.to_radians()).abs() < 1e-15);
            assert!((p.keep_right_angle() - degrees.to_radians()).abs() < 1e-15);
        }
    }

    /// Every kind of bad knob is refused, each by its own error.
    #[test]
    fn each_bad_knob_is_refused() {
        use DeadlockParamsError as E;
        let d = DeadlockParams::default();
        let with = |f: fn(&mut DeadlockParams)| {
            let mut p = d;
            f(&mut p);
            p.validate()
        };
        // A change that breaks one knob, and the knob's name.
        type Break = fn(&mut DeadlockParams);
        let cases: [(Break, &str); 17] = [
            (|p| p.window = 0, "window"),
            (|p| p.progress_fraction = 0.0, "progress_fraction"),
            (|p| p.progress_fraction = 1.5, "progress_fraction"),
            (|p| p.progress_fraction = f64::NAN, "progress_fraction"),
            (|p| p.detour_ticks = 0, "detour_ticks"),
            (|p| p.detour_degrees = 0.0, "detour_degrees"),
            (|p| p.detour_degrees = 181.0, "detour_degrees"),
            (|p| p.retreat_ticks = 0, "retreat_ticks"),
            (|p| p.body_range = f64::INFINITY, "body_range"),
            (|p| p.body_range = -0.5, "body_range"),
            (
                |p| p.conflict_horizon_ticks = -5.0,
                "conflict_horizon_ticks",
            ),
            (|p| p.head_on_cos = -1.5, "head_on_cos"),
            (|p| p.keep_right_degrees = -15.0, "keep_right_degrees"),
            (
                |p| p.keep_right_step_degrees = -5.0,
                "keep_right_step_degrees",
            ),
            (|p| p.keep_right_steps = 34, "keep_right_steps"),
            (
                |p| (p.keep_right_steps, p.keep_right_step_degrees) = (181, 0.0),
                "keep_right_steps",
            ),
            (|p| p.priority_steps = -2.0, "priority_steps"),
        ];
        for (bad, key) in cases {
            let e = with(bad).expect_err(key);
            let named = match &e {
                E::NotFinite { name, .. } | E::Negative { name, .. } | E::NoTicks(name) => {
                    *name == key
                }
                E::ProgressFraction(_) => key == "progress_fraction",
                E::DetourDegrees(_) => key == "detour_degrees",
                E::HeadOnCos(_) => key == "head_on_cos",
                E::KeepRightSteps(_) | E::KeepRightTurn(_) => key == "keep_right_steps",
            };
            assert!(named, "{key}: {e}");
        }
        assert_eq!(
            with(|p| p.keep_right_steps = 33),
            Ok(()),
            "15 + 33 x 5 = 180 degrees is the widest turn"
        );
    }

    /// The scenario refuses what [`DeadlockParams::validate`] refuses, each
    /// with the key named: the two checks agree.
    #[test]
    fn the_scenario_refuses_the_same_knobs() {
        let base = "name = \"t\"\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\n";
        for (line, ok) in [
            ("window = 0", false),
            ("window = 1", true),
            ("progress_fraction = 1.0", true),
            ("progress_fraction = 1.01", false),
            ("detour_degrees = 180.0", true),
            ("detour_degrees = 180.5", false),
            ("head_on_cos = -1.0", true),
            ("head_on_cos = 1.1", false),
            ("keep_right_steps = 33", true),
            ("keep_right_steps = 34", false),
            ("body_range = 0.0", true),
            ("body_range = -0.1", false),
        ] {
            let text = format!("{base}[planner.deadlock]\n{line}\n");
            let parsed = Scenario::parse(&text, "t.toml");
            assert_eq!(parsed.is_ok(), ok, "{line}: {parsed:?}");
            let mut config = DeadlockConfig::default();
            let key = line.split(" = ").next().unwrap();
            let value = line.split(" = ").nth(1).unwrap();
            match key {
                "window" => config.window = value.parse().unwrap(),
                "keep_right_steps" => config.keep_right_steps = value.parse().unwrap(),
                "progress_fraction" => config.progress_fraction = value.parse().unwrap(),
                "detour_degrees" => config.detour_degrees = value.parse().unwrap(),
                "head_on_cos" => config.head_on_cos = value.parse().unwrap(),
                "body_range" => config.body_range = value.parse().unwrap(),
                _ => unreachable!("{key}"),
            }
            let params = DeadlockParams::from(&config.settings());
            assert_eq!(params.validate().is_ok(), ok, "{line}");
            if let Err(e) = parsed {
                let field = format!("planner.deadlock.{key}");
                assert_eq!(e.field.as_deref(), Some(field.as_str()), "{e}");
            }
        }
    }

    /// `[planner.deadlock]` goes through the scenario's TOML and back, onto
    /// the wire, and into the knobs a planner decides with.
    #[test]
    fn a_scenarios_knobs_reach_the_planner() {
        let text = "name = \"t\"\n[planner.deadlock]\nwindow = 5\ndetour_degrees = 45.0\n\
                    head_on_cos = -0.5\nkeep_right_steps = 2\n\
                    [[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\n";
        let scenario = Scenario::parse(text, "t.toml").unwrap();
        let again = Scenario::parse(&scenario.to_toml(), "again").unwrap();
        assert_eq!(again, scenario);
        let settings = again.planner.settings(1, 1.0, 0.0);
        let p = DeadlockParams::from(&settings);
        let expected = DeadlockParams {
            window: 5,
            detour_degrees: 45.0,
            head_on_cos: -0.5,
            keep_right_steps: 2,
            ..DeadlockParams::default()
        };
        assert_eq!(p, expected);
        assert_eq!(p.validate(), Ok(()));
        // Without the table, the defaults.
        let plain = Scenario::parse(
            "name = \"t\"\n[[robots]]\nstart = [0.0, 0.0]\ngoal = [1.0, 1.0]\n",
            "t.toml",
        )
        .unwrap();
        let settings = plain.planner.settings(1, 1.0, 0.0);
        assert_eq!(DeadlockParams::from(&settings), DeadlockParams::default());
    }
}
