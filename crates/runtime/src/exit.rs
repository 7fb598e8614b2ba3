//! Exit codes, the same for every binary of the project (see the README).

use crate::lifecycle::{ClaimError, FleetInUse};
use shared::run_dir::RunDirError;
use shared::scenario::ScenarioError;
use shared::services::FleetNameError;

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
            // A BadInput given as context is found by downcasting; errors
            // with a source chain by walking it.
            let bad_input = e.downcast_ref::<BadInput>().is_some()
                || e.chain().any(|c| {
                    c.is::<ScenarioError>()
                        || c.is::<FleetNameError>()
                        || c.is::<BadInput>()
                        || c.is::<FleetInUse>()
                        || matches!(
                            c.downcast_ref::<RunDirError>(),
                            Some(RunDirError::Scenario(_))
                        )
                        || matches!(c.downcast_ref::<ClaimError>(), Some(ClaimError::InUse(_)))
                });
            if bad_input {
                BAD_INPUT
            } else {
                FAILED
            }
        }
    }
}

/// Replaces the default panic output (and any backtrace) with one line
/// that says what to do. A panic is a bug in this project, never the
/// user's fault, but it must not bury them in a backtrace either.
pub fn install_panic_hook(role: &'static str) {
    std::panic::set_hook(Box::new(move |info| {
        let place = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let what = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        eprintln!("error: internal error in {role}{place}: {what}\n  this is a bug; please report it with the command you ran");
    }));
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    /// Bad input is exit 2 however deep it sits: a scenario error inside
    /// a run-directory error (a bad scenario.toml beside a recording),
    /// under context, and BadInput given as context.
    #[test]
    fn bad_input_is_two_wherever_it_is() {
        let scenario = shared::scenario::Scenario::parse("name = 1", "s.toml").unwrap_err();
        let wrapped: anyhow::Result<i32> =
            Err(RunDirError::Scenario(scenario)).context("cannot read the run");
        assert_eq!(code_of(wrapped), BAD_INPUT);
        let context: anyhow::Result<i32> =
            Err(anyhow::anyhow!("boom")).context(BadInput("bad".into()));
        assert_eq!(code_of(context), BAD_INPUT);
        assert_eq!(code_of(Err(anyhow::anyhow!("disk full"))), FAILED);
        assert_eq!(code_of(Ok(OK)), OK);
    }
}
