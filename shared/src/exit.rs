//! Exit codes, the same for every binary of the project (see the README).

use crate::scenario::ScenarioError;
use crate::services::FleetNameError;

/// Every robot arrived and nothing collided.
pub const OK: i32 = 0;
/// A collision, a robot that did not arrive, or a failed process.
pub const FAILED: i32 = 1;
/// Bad input: a scenario, a flag, a fleet name.
pub const BAD_INPUT: i32 = 2;
/// Interrupted by SIGINT (Ctrl-C).
pub const INTERRUPTED: i32 = 130;
/// Stopped by SIGTERM.
pub const TERMINATED: i32 = 143;

/// Marks an error as the user's input being wrong (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// Maps a binary's result to its exit code, printing the error chain in
/// one place so no panic or backtrace reaches the user.
pub fn code_of(result: anyhow::Result<i32>) -> i32 {
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            let bad_input = e
                .chain()
                .any(|c| c.is::<ScenarioError>() || c.is::<FleetNameError>() || c.is::<BadInput>());
            if bad_input {
                BAD_INPUT
            } else {
                FAILED
            }
        }
    }
}
