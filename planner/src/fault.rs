//! Test fixtures: a planner that misbehaves on purpose (`--fault`, hidden),
//! so end-to-end tests can check what the world and the monitor make of a
//! planner that crashes, hangs, lies or answers late.

use shared::Plan;
use std::fmt;
use std::time::Duration;

/// Ways a planner can go wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// Abort the process (no cleanup) when asked for a plan at this tick.
    CrashAt(u64),
    /// Exit in order, with exit code 1, when asked for a plan at this
    /// tick: a planner that gives up on an error of its own.
    ExitAt(u64),
    /// Never answer, but stay alive.
    Hang,
    /// Answer with NaN targets.
    Nan,
    /// Answer with a target beyond the step radius.
    Far,
    /// Answer on our service in another robot's name.
    WrongId,
    /// Answer for a tick far ahead of the one asked for (never one the
    /// world could have open by the time the plan arrives).
    WrongTick,
    /// Answer with a good target but an infinite g and a NaN g2.
    NonFiniteTerms,
    /// Answer with a good target but a negative g3: every term is a
    /// distance or a penalty, never below 0.
    NegativeTerm,
    /// Answer this many milliseconds late.
    LateMs(u64),
}

impl std::str::FromStr for Fault {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (kind, value) = s.split_once('=').unwrap_or((s, ""));
        let number = || {
            value
                .parse::<u64>()
                .map_err(|_| format!("{kind} needs a number: {kind}=N"))
        };
        Ok(match kind {
            "crash-at" => Self::CrashAt(number()?),
            "exit-at" => Self::ExitAt(number()?),
            "hang" => Self::Hang,
            "nan" => Self::Nan,
            "far" => Self::Far,
            "wrong-id" => Self::WrongId,
            "wrong-tick" => Self::WrongTick,
            "non-finite-terms" => Self::NonFiniteTerms,
            "negative-term" => Self::NegativeTerm,
            "late-ms" => Self::LateMs(number()?),
            _ => return Err(format!("unknown fault {s:?}")),
        })
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::CrashAt(t) => write!(f, "crash-at={t}"),
            Self::ExitAt(t) => write!(f, "exit-at={t}"),
            Self::Hang => f.write_str("hang"),
            Self::Nan => f.write_str("nan"),
            Self::Far => f.write_str("far"),
            Self::WrongId => f.write_str("wrong-id"),
            Self::WrongTick => f.write_str("wrong-tick"),
            Self::NonFiniteTerms => f.write_str("non-finite-terms"),
            Self::NegativeTerm => f.write_str("negative-term"),
            Self::LateMs(ms) => write!(f, "late-ms={ms}"),
        }
    }
}

/// What a faulty planner does when asked for a plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnTick {
    Plan,
    /// Stay silent this tick.
    Skip,
    /// Die now, leaving everything as it is.
    Crash,
    /// Leave now, in order, as failed.
    Exit,
}

/// What `fault` makes of the request to plan tick `tick`.
pub fn on_tick(fault: Option<Fault>, tick: u64) -> OnTick {
    match fault {
        Some(Fault::CrashAt(t)) if tick >= t => OnTick::Crash,
        Some(Fault::ExitAt(t)) if tick >= t => OnTick::Exit,
        Some(Fault::Hang) => OnTick::Skip,
        _ => OnTick::Plan,
    }
}

/// Spoils a plan the way `fault` says, before it is sent (a late planner
/// sleeps here). `position` and `step_radius` are the robot's.
pub fn spoil(fault: Option<Fault>, plan: &mut Plan, position: [f64; 2], step_radius: f64) {
    match fault {
        Some(Fault::Nan) => plan.target = [f64::NAN, f64::NAN],
        Some(Fault::Far) => plan.target = [position[0] + 10.0 * step_radius, position[1]],
        Some(Fault::WrongId) => plan.robot_id += 1,
        Some(Fault::WrongTick) => plan.tick += WRONG_TICK_AHEAD,
        Some(Fault::NonFiniteTerms) => (plan.g, plan.g2) = (f64::INFINITY, f64::NAN),
        Some(Fault::NegativeTerm) => plan.g3 = -1.0,
        Some(Fault::LateMs(ms)) => std::thread::sleep(Duration::from_millis(ms)),
        _ => {}
    }
}

/// How far ahead of the asked-for tick a `wrong-tick` plan says it is:
/// more than any run lasts, so it is wrong for whatever tick is open when
/// it arrives, however late that is.
const WRONG_TICK_AHEAD: u64 = 1 << 40;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_parse_and_print_back() {
        for (text, fault) in [
            ("crash-at=3", Fault::CrashAt(3)),
            ("exit-at=4", Fault::ExitAt(4)),
            ("late-ms=250", Fault::LateMs(250)),
            ("hang", Fault::Hang),
            ("nan", Fault::Nan),
            ("far", Fault::Far),
            ("wrong-id", Fault::WrongId),
            ("wrong-tick", Fault::WrongTick),
            ("non-finite-terms", Fault::NonFiniteTerms),
            ("negative-term", Fault::NegativeTerm),
        ] {
            assert_eq!(text.parse(), Ok(fault));
            assert_eq!(fault.to_string(), text);
        }
        assert!("crash-at".parse::<Fault>().is_err());
        assert!("explode".parse::<Fault>().is_err());
    }

    /// Each malformed kind spoils exactly the field it names and leaves
    /// the rest of a good plan as it was.
    #[test]
    fn malformed_plans_spoil_their_field() {
        let good = Plan {
            g: 1.0,
            g1: 2.0,
            g2: 0.5,
            g3: 0.25,
            ..Plan::to(3, 7, [1.0, 2.0])
        };
        let spoilt = |fault| {
            let mut plan = good;
            spoil(Some(fault), &mut plan, [1.0, 2.0], 0.1);
            plan
        };
        assert_eq!(
            spoilt(Fault::WrongTick),
            Plan {
                tick: 7 + WRONG_TICK_AHEAD,
                ..good
            }
        );
        let p = spoilt(Fault::NonFiniteTerms);
        assert!(p.g.is_infinite() && p.g2.is_nan());
        assert_eq!((p.tick, p.target, p.g1, p.g3), (7, good.target, 2.0, 0.25));
        assert_eq!(spoilt(Fault::NegativeTerm), Plan { g3: -1.0, ..good });
    }

    #[test]
    fn a_crash_waits_for_its_tick() {
        assert_eq!(on_tick(Some(Fault::CrashAt(3)), 2), OnTick::Plan);
        assert_eq!(on_tick(Some(Fault::CrashAt(3)), 3), OnTick::Crash);
        assert_eq!(on_tick(Some(Fault::ExitAt(3)), 2), OnTick::Plan);
        assert_eq!(on_tick(Some(Fault::ExitAt(3)), 4), OnTick::Exit);
        assert_eq!(on_tick(Some(Fault::Hang), 0), OnTick::Skip);
        assert_eq!(on_tick(None, 0), OnTick::Plan);
    }
}
