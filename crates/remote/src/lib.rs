//! Planners on other hosts (the `remote` feature of the launcher): the
//! network endpoint that carries a fleet's world states and plans over
//! Zenoh ([`link`]), and the link's latency floor ([`floor`]). `fleet
//! join`, which runs planners on another host, is the launcher's.
//!
//! Why Zenoh directly and not iceoryx2's own link (`iceoryx2-link` with its
//! Zenoh carrier): the link keeps a service it exports bridged, with its
//! publisher, whether or not any peer is there, so the world would see a
//! live planner on a host that has dropped off the network; it carries
//! events apart from samples, so a wake-up can overtake its sample; and it
//! mirrors services with default sizes the fleet's openers refuse. Here the
//! world-side endpoint holds a robot's plan publisher exactly while that
//! robot's planner is present on its host (a Zenoh liveliness token), so
//! the world's own rules for lost and rejoining planners apply unchanged,
//! and each side makes its wake-ups itself after the sample is in. What
//! crosses is defined in [`shared::remote`].
//!
//! The crate is empty without its `zenoh` feature (the launcher's `remote`
//! feature turns it on), so that building the workspace does not build
//! zenoh.

#![cfg(feature = "zenoh")]

pub mod floor;
pub mod link;
pub mod session;
mod wake;
