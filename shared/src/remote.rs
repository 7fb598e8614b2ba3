//! What crosses the network when planners run on other hosts (`fleet run
//! --remote`, `fleet join`): the key names and the bytes of each frame.
//!
//! Only three things cross: world states (fleet → joined hosts), plans
//! (joined host → fleet) and presence (who is there). Wake-up events do not
//! cross: over the network an event can overtake its sample, so each side
//! makes its own wake-up, locally, after the sample it announces is in its
//! own shared memory. A frame is the sample's bytes as they lie in shared
//! memory: both sides must run the same build of this contract, which
//! [`CONTRACT`] names and the world's presence key carries.
//!
//! Presence is a liveliness token per side: the fleet's host holds one that
//! also says how big the fleet is (a joined host sizes its own services
//! from it before any state has been published), and a joined host holds
//! one per robot whose planner is alive there. A token goes when its
//! holder goes: at once when a process ends, within the session lease when
//! the network is cut.

use crate::services::Capacity;
use crate::world_state::WorldHeader;
use crate::{FleetName, Plan};
use std::mem::size_of;

/// The contract both sides must share: this crate's version (the world
/// key adds the sizes of the two frames' fixed parts).
pub const CONTRACT: &str = concat!("v", env!("CARGO_PKG_VERSION"));

/// Why bytes from the network are not a frame.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum FrameError {
    #[error("a world-state frame of {0} bytes is not a header plus whole words")]
    StateShape(usize),
    #[error("a world-state frame of {words} words is larger than this fleet's {capacity}")]
    StateTooLarge { words: usize, capacity: usize },
    #[error("a plan frame of {0} bytes is not one plan ({plan} bytes)", plan = size_of::<Plan>())]
    PlanShape(usize),
    #[error("a plan for robot {got} came on robot {key}'s key")]
    PlanRobot { key: u32, got: u32 },
}

/// A host's name as it goes into keys and reports: 1 to 48 letters,
/// digits, '-' or '_'.
pub fn check_host(name: &str) -> Result<(), String> {
    let ok = (1..=48).contains(&name.len())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(())
    } else {
        Err(format!(
            "host name {name:?} must be 1 to 48 letters, digits, '-' or '_'"
        ))
    }
}

/// The key names of one fleet.
#[derive(Debug, Clone)]
pub struct Keys {
    root: String,
}

impl Keys {
    pub fn new(fleet: &FleetName) -> Self {
        Self {
            root: format!("fleet/{}", fleet.as_str()),
        }
    }

    /// World states, fleet → joined hosts.
    pub fn state(&self) -> String {
        format!("{}/state", self.root)
    }

    /// Robot `robot`'s plans from host `host` → fleet. The host is in the
    /// key so that the fleet takes a robot's plans from the one host that
    /// holds it, not from a second one started by mistake.
    pub fn plan(&self, robot: u32, host: &str) -> String {
        format!("{}/plan/{robot}/{host}", self.root)
    }

    pub fn all_plans(&self) -> String {
        format!("{}/plan/**", self.root)
    }

    /// The fleet host's presence token, with the fleet's size.
    pub fn world(&self, capacity: Capacity) -> String {
        format!(
            "{}/world/{CONTRACT}/{}/{}/{}/{}",
            self.root,
            size_of::<WorldHeader>(),
            size_of::<Plan>(),
            capacity.robots,
            capacity.obstacles
        )
    }

    pub fn any_world(&self) -> String {
        format!("{}/world/**", self.root)
    }

    /// The presence token of robot `robot`'s planner on host `host`.
    pub fn planner(&self, robot: u32, host: &str) -> String {
        format!("{}/planner/{robot}/{host}", self.root)
    }

    pub fn any_planner(&self) -> String {
        format!("{}/planner/**", self.root)
    }

    /// The fleet's size from its world token; an error names what differs
    /// when the other side runs another build.
    pub fn parse_world(&self, key: &str) -> Result<Capacity, String> {
        let rest = key
            .strip_prefix(&format!("{}/world/", self.root))
            .ok_or_else(|| format!("{key} is not this fleet's world key"))?;
        let parts: Vec<&str> = rest.split('/').collect();
        let [contract, header, plan, robots, obstacles] = parts[..] else {
            return Err(format!("{key} is not a world key of this build"));
        };
        let ours = (
            CONTRACT.to_string(),
            size_of::<WorldHeader>().to_string(),
            size_of::<Plan>().to_string(),
        );
        if (contract.to_string(), header.to_string(), plan.to_string()) != ours {
            return Err(format!(
                "the fleet's host runs contract {contract} (header {header} B, plan {plan} B), \
                 this host {} (header {} B, plan {} B): run the same build on both",
                ours.0, ours.1, ours.2
            ));
        }
        let number = |s: &str| {
            s.parse::<usize>()
                .map_err(|_| format!("{key}: bad size {s}"))
        };
        Ok(Capacity {
            robots: number(robots)?,
            obstacles: number(obstacles)?,
        })
    }

    /// `(robot, host)` of a planner token.
    pub fn parse_planner(&self, key: &str) -> Option<(u32, String)> {
        let rest = key.strip_prefix(&format!("{}/planner/", self.root))?;
        let (robot, host) = rest.split_once('/')?;
        Some((robot.parse().ok()?, host.to_string()))
    }

    /// `(robot, host)` of a plan key.
    pub fn parse_plan(&self, key: &str) -> Option<(u32, String)> {
        let rest = key.strip_prefix(&format!("{}/plan/", self.root))?;
        let (robot, host) = rest.split_once('/')?;
        Some((robot.parse().ok()?, host.to_string()))
    }
}

/// The bytes of a plain-old-data value as it lies in memory.
fn bytes_of<T: Copy>(value: &T) -> &[u8] {
    // SAFETY: `T` is one of this contract's repr(C) structs of integers and
    // floats without padding (checked in the tests below), so every byte
    // is initialised.
    unsafe { std::slice::from_raw_parts((value as *const T).cast::<u8>(), size_of::<T>()) }
}

/// A world state as one frame: the header, then the payload's words.
pub fn encode_state(header: &WorldHeader, words: &[u64], out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(bytes_of(header));
    for w in words {
        out.extend_from_slice(&w.to_ne_bytes());
    }
}

/// A world-state frame's header and the number of payload words, checked
/// against the fleet's size. The payload is `frame[size_of::<WorldHeader>()..]`;
/// what it says is checked by every planner, as for a local world.
pub fn decode_state(frame: &[u8], capacity: Capacity) -> Result<(WorldHeader, usize), FrameError> {
    let head = size_of::<WorldHeader>();
    if frame.len() < head || !(frame.len() - head).is_multiple_of(8) {
        return Err(FrameError::StateShape(frame.len()));
    }
    let words = (frame.len() - head) / 8;
    if words > capacity.state_words() {
        return Err(FrameError::StateTooLarge {
            words,
            capacity: capacity.state_words(),
        });
    }
    // SAFETY: `head` bytes are there, and every bit pattern is a valid
    // WorldHeader (integers and floats only).
    let header = unsafe { std::ptr::read_unaligned(frame.as_ptr().cast::<WorldHeader>()) };
    Ok((header, words))
}

/// Payload word `i` of a world-state frame checked by [`decode_state`].
pub fn state_word(frame: &[u8], i: usize) -> u64 {
    let at = size_of::<WorldHeader>() + 8 * i;
    u64::from_ne_bytes(frame[at..at + 8].try_into().expect("eight bytes"))
}

pub fn encode_plan(plan: &Plan) -> Vec<u8> {
    bytes_of(plan).to_vec()
}

/// A plan frame that came on robot `robot`'s key.
pub fn decode_plan(frame: &[u8], robot: u32) -> Result<Plan, FrameError> {
    if frame.len() != size_of::<Plan>() {
        return Err(FrameError::PlanShape(frame.len()));
    }
    // SAFETY: the length is checked, and every bit pattern is a valid Plan.
    let plan = unsafe { std::ptr::read_unaligned(frame.as_ptr().cast::<Plan>()) };
    if plan.robot_id != robot {
        return Err(FrameError::PlanRobot {
            key: robot,
            got: plan.robot_id,
        });
    }
    Ok(plan)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridShape;
    use crate::world_state::{DeadlockSettings, Extents, PlannerSettings};

    /// No padding: every byte of a frame is a byte of a field.
    #[test]
    fn frames_have_no_padding() {
        let grid = 3 * 8 + 2 * 4;
        let extents = 5 * 8;
        let deadlock = 8 * 8 + 6 * 4;
        let planner = 3 * 8 + 4 * 8 + 4 * 4 + 8 + 4 * 8 + 2 * 4 + deadlock;
        assert_eq!(size_of::<GridShape>(), grid);
        assert_eq!(size_of::<DeadlockSettings>(), deadlock);
        assert_eq!(size_of::<Extents>(), extents);
        assert_eq!(size_of::<PlannerSettings>(), planner);
        assert_eq!(
            size_of::<WorldHeader>(),
            3 * 8 + 4 * 4 + 2 * grid + extents + planner + 4 * 8
        );
        assert_eq!(size_of::<Plan>(), 2 * 4 + 8 + 2 * 8 + 4 * 8 + 5 * 8);
    }

    #[test]
    fn frames_round_trip_and_bad_ones_are_refused() {
        let capacity = Capacity {
            robots: 4,
            obstacles: 1,
        };
        let header = WorldHeader {
            tick: 7,
            robot_count: 4,
            ..WorldHeader::default()
        };
        let mut frame = Vec::new();
        encode_state(&header, &[1, 2, 3], &mut frame);
        let (back, words) = decode_state(&frame, capacity).unwrap();
        assert_eq!((back, words), (header, 3));
        assert_eq!(state_word(&frame, 2), 3);
        assert_eq!(
            decode_state(&frame[..frame.len() - 1], capacity),
            Err(FrameError::StateShape(frame.len() - 1))
        );
        encode_state(&header, &vec![0; capacity.state_words() + 1], &mut frame);
        assert!(matches!(
            decode_state(&frame, capacity),
            Err(FrameError::StateTooLarge { .. })
        ));

        let plan = Plan::to(3, 9, [1.0, 2.0]);
        assert_eq!(decode_plan(&encode_plan(&plan), 3), Ok(plan));
        assert_eq!(
            decode_plan(&encode_plan(&plan), 2),
            Err(FrameError::PlanRobot { key: 2, got: 3 })
        );
        assert_eq!(decode_plan(&[0; 5], 3), Err(FrameError::PlanShape(5)));
    }

    #[test]
    fn keys_round_trip() {
        let keys = Keys::new(&FleetName::new("f-1").unwrap());
        let capacity = Capacity {
            robots: 20,
            obstacles: 3,
        };
        assert_eq!(keys.parse_world(&keys.world(capacity)), Ok(capacity));
        let other = keys.world(capacity).replace(CONTRACT, "v0.0.0");
        assert!(keys.parse_world(&other).unwrap_err().contains("same build"));
        assert_eq!(
            keys.parse_planner(&keys.planner(4, "hostb")),
            Some((4, "hostb".to_string()))
        );
        assert_eq!(
            keys.parse_plan(&keys.plan(12, "b")),
            Some((12, "b".to_string()))
        );
        assert_eq!(keys.parse_plan("fleet/f-1/plan/x/b"), None);
    }
}
