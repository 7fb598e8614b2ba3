//! The Zenoh session both ends of a link open: peers that talk only to
//! the endpoints they are given.

use anyhow::Context;

/// How long the other side may be silent before its session, and with it
/// every presence token it held, is dropped: the time it takes to notice a
/// cut link. Keep-alives go four times a lease.
pub const LEASE_MS: u64 = 1000;

/// A Zenoh peer that talks only to the endpoints it is given: no multicast
/// scouting and no connections to peers it hears of, so nothing else on
/// the network joins or is joined.
pub fn session_config(listen: &[String], connect: &[String]) -> anyhow::Result<zenoh::Config> {
    let list =
        |endpoints: &[String]| serde_json::to_string(endpoints).expect("a list of strings is JSON");
    let mut config = zenoh::Config::default();
    let settings = [
        ("mode", "\"peer\"".to_string()),
        ("scouting/multicast/enabled", "false".into()),
        // Gossip runs only over connections already made; with nothing to
        // connect to automatically it finds no one new (and zenoh warns
        // when it is off).
        (
            "scouting/gossip/autoconnect",
            "{router: [], peer: [], client: []}".into(),
        ),
        ("listen/endpoints", list(listen)),
        ("connect/endpoints", list(connect)),
        // A joined host keeps trying to reach the fleet's host, quickly:
        // after a cut, planning resumes within a few hundred ms of the
        // network coming back.
        ("connect/timeout_ms", "-1".into()),
        ("connect/exit_on_failure", "false".into()),
        (
            "connect/retry",
            "{period_init_ms: 100, period_max_ms: 500, period_increase_factor: 1.5}".into(),
        ),
        ("transport/link/tx/lease", LEASE_MS.to_string()),
        ("transport/link/tx/keep_alive", "4".into()),
    ];
    for (key, value) in settings {
        config
            .insert_json5(key, &value)
            .map_err(anyhow::Error::from_boxed)
            .with_context(|| format!("cannot set zenoh's {key} to {value}"))?;
    }
    Ok(config)
}

/// Opens a Zenoh session; a bad endpoint (`tcp/ADDR:PORT`) or an address
/// that cannot be listened on is bad input.
pub fn open_session(listen: &[String], connect: &[String]) -> anyhow::Result<zenoh::Session> {
    use zenoh::Wait;
    let config = session_config(listen, connect)?;
    zenoh::open(config)
        .wait()
        .map_err(anyhow::Error::from_boxed)
        .with_context(|| {
            runtime::exit::BadInput(format!(
                "cannot open the network endpoint (listen {listen:?}, connect {connect:?})"
            ))
        })
}
