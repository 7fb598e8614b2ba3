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
    /// Plan well, but keep, every tick, 256 KiB of memory it has written
    /// and an open descriptor of a file of its own in /dev/shm under the
    /// fleet's prefix (which the launcher removes with the fleet's other
    /// files): a planner that leaks, for `fleet soak`'s growth check.
    Leak,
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
            "leak" => Self::Leak,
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
            Self::Leak => f.write_str("leak"),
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

/// What a leaking planner has kept so far ([`Fault::Leak`]).
#[derive(Debug, Default)]
pub struct Leaks {
    memory: Vec<Vec<u8>>,
    files: Vec<std::fs::File>,
}

/// Memory a leaking planner keeps per tick.
const LEAK_BYTES: usize = 256 * 1024;

impl Leaks {
    /// Under `fault` [`Fault::Leak`], keeps this tick's memory, file and
    /// descriptor; does nothing under any other. The file is
    /// `/dev/shm/<fleet prefix>leak-<robot>-<tick>`, so that the fleet's
    /// clean-up finds it.
    pub fn grow(
        &mut self,
        fault: Option<Fault>,
        fleet: &shared::FleetName,
        robot: u32,
        tick: u64,
    ) -> std::io::Result<()> {
        if fault != Some(Fault::Leak) {
            return Ok(());
        }
        // Written, not only allocated: untouched pages are not resident.
        self.memory
            .push(std::hint::black_box(vec![0xa5; LEAK_BYTES]));
        let path = format!("/dev/shm/{}leak-{robot}-{tick}", fleet.prefix());
        self.files.push(std::fs::File::create(path)?);
        Ok(())
    }

    /// Bytes of memory kept so far.
    pub fn bytes(&self) -> usize {
        self.memory.iter().map(Vec::len).sum()
    }
}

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
            ("leak", Fault::Leak),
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
        assert_eq!(spoilt(Fault::Leak), good, "a leaking planner plans well");
    }

    /// A leaking planner keeps what it leaks, a file in /dev/shm under the
    /// fleet's prefix among it; another fault keeps nothing.
    #[test]
    fn a_leak_keeps_memory_files_and_descriptors() {
        let fleet = shared::FleetName::new(&format!("leak-unit-{}", std::process::id())).unwrap();
        let mut other = Leaks::default();
        other.grow(Some(Fault::Hang), &fleet, 0, 1).unwrap();
        let mut leaks = Leaks::default();
        for tick in 0..3 {
            leaks.grow(Some(Fault::Leak), &fleet, 2, tick).unwrap();
        }
        let paths: Vec<String> = (0..3)
            .map(|t| format!("/dev/shm/{}leak-2-{t}", fleet.prefix()))
            .collect();
        let found = paths.iter().all(|p| std::path::Path::new(p).is_file());
        // Removed before anything is asserted: a failure leaves nothing.
        for p in &paths {
            let _ = std::fs::remove_file(p);
        }
        assert!(found, "{paths:?}");
        assert_eq!((other.bytes(), other.files.len()), (0, 0));
        assert_eq!(leaks.bytes(), 3 * LEAK_BYTES);
        assert_eq!(leaks.files.len(), 3);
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
