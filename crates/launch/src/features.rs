//! What a build of the launcher without its optional parts says when asked
//! for them.

use runtime::exit::BadInput;

/// The error of a remote command (`fleet join`, `--remote`, `fleet bench
/// --remote`) in a build without planners on other hosts.
pub fn no_remote() -> BadInput {
    BadInput(
        "this fleet was built without remote planners; build it with \
         `cargo build --release --features remote`"
            .into(),
    )
}

/// The error of `fleet foxglove` and `fleet run --foxglove` in a build
/// without the Foxglove view.
pub fn no_foxglove() -> BadInput {
    BadInput(
        "this fleet was built without the Foxglove view; build it with \
         `cargo build --release --features foxglove`"
            .into(),
    )
}
