//! What every subcommand does.

/// A subcommand's arguments, run: the exit code it ends with (errors are
/// mapped to theirs by [`runtime::exit::code_of`]).
pub trait Execute {
    fn execute(self) -> anyhow::Result<i32>;
}
