//! `fleet foxglove`'s arguments, in every build (one without the view
//! parses them to say so). `fleet run --foxglove` starts the view with
//! these flags (`launch::fleet`).

use std::net::SocketAddr;

/// `fleet foxglove`.
#[derive(clap::Args, Debug, Clone, PartialEq)]
pub struct FoxgloveArgs {
    /// Fleet name (as given to `fleet run --fleet`).
    #[arg(long)]
    pub fleet: String,
    /// Where the WebSocket server listens, HOST:PORT; port 0 takes a free
    /// one. The address is printed once the server listens.
    #[arg(long, value_name = "ADDR", default_value = shared::args::FOXGLOVE_LISTEN)]
    pub listen: SocketAddr,
    /// The scenario's name, for `/fleet/run` (`fleet run` gives it).
    #[arg(long, hide = true)]
    pub scenario_name: Option<String>,
    /// How long to wait for the fleet to appear, in milliseconds.
    #[arg(long, default_value_t = 10_000)]
    pub connect_timeout_ms: u64,
}
