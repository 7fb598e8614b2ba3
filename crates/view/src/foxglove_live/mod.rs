//! `fleet foxglove`: a running fleet in Foxglove, live, through the
//! Foxglove SDK's WebSocket server.
//!
//! It is one more viewer of the world's state stream, as `fleet top` is
//! ([`crate::attach`]): it holds nothing up, since a full buffer gives
//! the world its oldest sample back instead of blocking it, and each
//! state is copied out and released before anything is done with it. It
//! runs in the idle scheduling class, its server's threads too, and in a
//! real-time run it sends each state half a tick after the world
//! published it, when the fleet is between ticks, so that neither it nor
//! its clients take CPU from planners in the middle of a round trip
//! (docs/notes/2026-12-24-foxglove-view.md has what that costs either
//! way). When it falls behind it skips ticks and counts them. It wakes on the world's tick event (every state is worth
//! showing) and on a timer that checks that the world is alive.
//!
//! The topics, messages and schemas are the recording's
//! ([`monitor::topics`]); `/monitor/findings` and the hops of
//! `/planner/plans` come from a monitor's checks run here on the states
//! this view sees (a skipped tick is unobserved, as the findings say).
//! `/fleet/run` goes to each client when it subscribes, so a client that
//! connects late has it too. Times are the run's wall clock in a
//! real-time run and simulated time (tick × dt) in lockstep; `/fleet/run`
//! says which (`clock`), and the server publishes it as its time.

mod args;
#[cfg(feature = "foxglove")]
mod serve;

pub use args::FoxgloveArgs;
#[cfg(feature = "foxglove")]
pub use serve::run;
