//! The link's floor: a ping-pong of world-state-sized frames between two
//! processes over a Zenoh session configured exactly as the fleet's link
//! ([`crate::session::session_config`]), with nothing else on it. What a planner on
//! a joined host adds to a round trip beyond this is the fleet's own cost
//! (two shared-memory hops per side and the planning).

use anyhow::Context;
use hdrhistogram::Histogram;
use runtime::signals;
use serde::{Deserialize, Serialize};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::qos::CongestionControl;
use zenoh::Wait;

/// `fleet link-floor`: one side of the link's floor.
#[derive(Debug, Clone, clap::Args)]
pub struct LinkFloorArgs {
    /// `ping` listens at the endpoint and measures; `pong` connects and
    /// answers.
    #[arg(long, value_enum)]
    pub side: crate::link::Side,
    #[arg(long)]
    pub endpoint: String,
    /// Bytes per frame (the fleet's world-state frame).
    #[arg(long, default_value_t = 4096)]
    pub bytes: usize,
    /// Round trips to measure (after as many to warm up).
    #[arg(long, default_value_t = 1000)]
    pub rounds: u64,
    /// Keys of this measurement, so two floors on one network do not mix.
    #[arg(long)]
    pub tag: String,
}

/// What the ping side prints, microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinkFloor {
    pub p50: f64,
    pub p99: f64,
}

/// How long one round trip may take before the floor gives up.
const ROUND_TIMEOUT: Duration = Duration::from_secs(5);

pub fn run(args: LinkFloorArgs) -> anyhow::Result<i32> {
    let ping = format!("floor/{}/ping", args.tag);
    let pong = format!("floor/{}/pong", args.tag);
    let fleet_side = args.side == crate::link::Side::Fleet;
    let session = if fleet_side {
        crate::session::open_session(std::slice::from_ref(&args.endpoint), &[])?
    } else {
        crate::session::open_session(&[], std::slice::from_ref(&args.endpoint))?
    };
    let (out_key, in_key) = if fleet_side {
        (ping, pong)
    } else {
        (pong, ping)
    };
    let out = session
        .declare_publisher(out_key)
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(anyhow::Error::from_boxed)
        .context("cannot publish")?;
    let (tx, rx) = mpsc::channel::<Vec<u8>>();
    let _in = session
        .declare_subscriber(in_key)
        .callback(move |s| {
            let _ = tx.send(s.payload().to_bytes().into_owned());
        })
        .wait()
        .map_err(anyhow::Error::from_boxed)
        .context("cannot subscribe")?;
    if !fleet_side {
        // Answer every frame until told to stop.
        while signals::received().is_none() {
            if let Ok(frame) = rx.recv_timeout(Duration::from_millis(100)) {
                out.put(frame)
                    .wait()
                    .map_err(anyhow::Error::from_boxed)
                    .context("cannot answer")?;
            }
        }
        return Ok(signals::stop_code());
    }
    // Until the other side answers, pings go unheard: keep sending one.
    let frame = vec![0xA5u8; args.bytes];
    let until = Instant::now() + Duration::from_secs(30);
    loop {
        out.put(frame.clone())
            .wait()
            .map_err(anyhow::Error::from_boxed)
            .context("cannot ping")?;
        if rx.recv_timeout(Duration::from_millis(100)).is_ok() {
            break;
        }
        anyhow::ensure!(Instant::now() < until, "no pong within 30 s");
        if let Some(signal) = signals::received() {
            return Ok(signals::exit_code(signal));
        }
    }
    while rx.try_recv().is_ok() {}
    let mut histogram = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3)?;
    for round in 0..2 * args.rounds {
        if let Some(signal) = signals::received() {
            return Ok(signals::exit_code(signal));
        }
        let sent = Instant::now();
        out.put(frame.clone())
            .wait()
            .map_err(anyhow::Error::from_boxed)
            .context("cannot ping")?;
        rx.recv_timeout(ROUND_TIMEOUT)
            .context("the pong side stopped answering")?;
        if round >= args.rounds {
            histogram.record(sent.elapsed().as_nanos() as u64)?;
        }
    }
    let us = |q: f64| histogram.value_at_quantile(q) as f64 / 1e3;
    let result = LinkFloor {
        p50: us(0.5),
        p99: us(0.99),
    };
    println!("{}", serde_json::to_string(&result)?);
    Ok(runtime::exit::OK)
}
