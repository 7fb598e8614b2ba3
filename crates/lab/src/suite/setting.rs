//! `fleet suite --set KEY=VALUE`: one scenario key set in every run, so a
//! parameter (a deadlock-breaking constant, an EABC one, a weight) can be
//! swept without editing a file.

use shared::scenario::Scenario;
use std::fmt;
use std::str::FromStr;

/// A scenario key and the value every run of the suite gets for it.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// The key's path, table by table: `planner.deadlock.window`.
    pub key: Vec<String>,
    pub value: toml::Value,
}

impl FromStr for Setting {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (key, value) = s
            .split_once('=')
            .ok_or_else(|| format!("{s:?} is not KEY=VALUE (e.g. planner.deadlock.window=4)"))?;
        let key: Vec<String> = key.trim().split('.').map(str::to_string).collect();
        if key.iter().any(String::is_empty) {
            return Err(format!("{s:?}: the key has an empty part"));
        }
        let value = value.trim();
        // A TOML value (4, 0.5, [0.4, 0.3, 0.3], "bvc"); a bare word is a
        // string, so `planner.safety=none` needs no quotes.
        let value = toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.to_string()));
        Ok(Self { key, value })
    }
}

impl fmt::Display for Setting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.key.join("."), self.value)
    }
}

/// `scenario` with every setting applied, checked again as a scenario
/// (`origin` names it in errors): an unknown key or a bad value is an
/// error naming the field, as in a file.
pub fn apply(scenario: &Scenario, settings: &[Setting], origin: &str) -> anyhow::Result<Scenario> {
    if settings.is_empty() {
        return Ok(scenario.clone());
    }
    let mut table: toml::Table = toml::from_str(&scenario.to_toml())?;
    for setting in settings {
        let (last, tables) = setting.key.split_last().expect("a key has a part");
        let mut at = &mut table;
        for name in tables {
            let entry = at
                .entry(name.clone())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            at = entry.as_table_mut().ok_or_else(|| {
                anyhow::anyhow!("--set {setting}: `{name}` is not a table of the scenario")
            })?;
        }
        at.insert(last.clone(), setting.value.clone());
    }
    let text = toml::to_string(&table)?;
    Ok(Scenario::parse(&text, &format!("{origin} with --set"))?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> Scenario {
        Scenario::load("paper-4").unwrap()
    }

    #[test]
    fn a_setting_is_a_key_path_and_a_toml_value() {
        let s: Setting = "planner.step_radius=0.2".parse().unwrap();
        assert_eq!(s.key, ["planner", "step_radius"]);
        assert_eq!(s.value, toml::Value::Float(0.2));
        let s: Setting = "planner.safety = none".parse().unwrap();
        assert_eq!(s.value, toml::Value::String("none".into()));
        let s: Setting = "planner.weights=[0.4, 0.3, 0.3]".parse().unwrap();
        assert!(s.value.is_array());
        assert!("planner.step_radius".parse::<Setting>().is_err());
        assert!("planner..x=1".parse::<Setting>().is_err());
    }

    #[test]
    fn settings_change_only_their_keys() {
        let before = scenario();
        let settings =
            ["planner.step_radius=0.2", "world.max_ticks=7"].map(|s| s.parse::<Setting>().unwrap());
        let after = apply(&before, &settings, "paper-4").unwrap();
        assert_eq!(after.planner.step_radius, 0.2);
        assert_eq!(after.world.max_ticks, 7);
        let mut expected = before.clone();
        expected.planner.step_radius = 0.2;
        expected.world.max_ticks = 7;
        assert_eq!(after, expected);
        assert_eq!(apply(&before, &[], "paper-4").unwrap(), before);
    }

    #[test]
    fn a_bad_setting_names_the_field() {
        let unknown: Setting = "planner.step_radiuss=0.2".parse().unwrap();
        let e = apply(&scenario(), &[unknown], "paper-4").unwrap_err();
        assert!(format!("{e:#}").contains("step_radiuss"), "{e:#}");
        let bad: Setting = "planner.step_radius=-1".parse().unwrap();
        let e = apply(&scenario(), &[bad], "paper-4").unwrap_err();
        let text = format!("{e:#}");
        assert!(
            text.contains("planner.step_radius") && text.contains("--set"),
            "{text}"
        );
        let not_table: Setting = "name.x=1".parse().unwrap();
        assert!(apply(&scenario(), &[not_table], "paper-4").is_err());
    }
}
