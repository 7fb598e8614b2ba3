//! `fleet bench --remote K`: the joined host of a bench run, and the link's
//! floor beside it.

use anyhow::Context;
use launch::children::{self, ChildGuard, Output};
use remote::floor::LinkFloor;
use shared::FleetName;
use std::time::Duration;

/// A loopback endpoint on a port free at this moment.
pub fn free_endpoint() -> anyhow::Result<String> {
    let probe = std::net::TcpListener::bind("127.0.0.1:0").context("cannot find a free port")?;
    Ok(format!("tcp/{}", probe.local_addr()?))
}

/// The command a joined side runs under: `ip netns exec NS`, or nothing.
fn wrapper(netns: Option<&str>) -> Vec<String> {
    netns.map_or(Vec::new(), |ns| {
        ["ip", "netns", "exec", ns].map(String::from).to_vec()
    })
}

/// Starts `fleet join` for robots `0..robots` of `fleet`, in an iceoryx2
/// domain of its own (and the network namespace `netns`, if given).
pub fn start_join(
    fleet: &FleetName,
    robots: u32,
    endpoint: &str,
    netns: Option<&str>,
) -> anyhow::Result<ChildGuard> {
    let args = [
        endpoint.to_string(),
        "--fleet".into(),
        fleet.to_string(),
        "--robots".into(),
        format!("0-{}", robots - 1),
        "--host".into(),
        "joined".into(),
        "--local-fleet".into(),
        format!("{fleet}-joined"),
        "--quiet".into(),
    ];
    children::start_under(&wrapper(netns), "join", &args, Output::Quiet)
}

/// The link's floor for frames of `bytes` between this side (listening at
/// `endpoint`) and a pong process where the join runs. `Err(signal)` when a
/// signal stopped it.
pub fn link_floor(
    endpoint: &str,
    netns: Option<&str>,
    bytes: usize,
    rounds: u64,
) -> anyhow::Result<Result<LinkFloor, i32>> {
    let tag = format!("{}", std::process::id());
    let common = |side: &str, endpoint: &str| {
        vec![
            "--side".to_string(),
            side.into(),
            "--endpoint".into(),
            endpoint.into(),
            "--bytes".into(),
            bytes.to_string(),
            "--rounds".into(),
            rounds.to_string(),
            "--tag".into(),
            tag.clone(),
        ]
    };
    let mut ping = children::start_under(
        &[],
        "link-floor",
        &common("fleet", endpoint),
        Output::Capture,
    )?;
    let mut stdout = ping.stdout().context("the link floor's stdout")?;
    let mut pong = children::start_under(
        &wrapper(netns),
        "link-floor",
        &common("join", endpoint),
        Output::Quiet,
    )?;
    let (status, signal) = ping.wait_passing_signals(Duration::from_secs(3))?;
    pong.signal(libc::SIGTERM)?;
    pong.wait_for(Duration::from_secs(3))?;
    if let Some(signal) = signal {
        return Ok(Err(signal));
    }
    let mut printed = String::new();
    std::io::Read::read_to_string(&mut stdout, &mut printed)?;
    anyhow::ensure!(status.success(), "the link floor failed ({status})");
    Ok(Ok(serde_json::from_str(printed.trim()).with_context(
        || format!("the link floor printed {printed:?}"),
    )?))
}
