//! The view itself: the WebSocket server, fed from the world's stream.

use super::args::FoxgloveArgs;
use crate::attach::Attachment;
use anyhow::Context as _;
use foxglove::websocket::{Capability, ChannelView, Client, ServerListener};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, SinkId, WebSocketServer};
use iceoryx2::prelude::*;
use monitor::check::Observer;
use monitor::topics::{self, topic, Clock, Encoder, RunInfo};
use runtime::lifecycle::WorldWatch;
use runtime::signals;
use shared::run_dir::Outcome;
use shared::services::{self, node_names, Access, Ipc, WorldStateService};
use shared::{FleetName, Phase, WorldHeader, WorldView};
use std::collections::{BTreeMap, VecDeque};
use std::io::Write;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tracing::warn;

/// How long clients are given to take the last messages before the
/// server closes their connections.
const LINGER: Duration = Duration::from_millis(300);

/// How often the view checks that the world is alive.
const LOOK: Duration = Duration::from_millis(250);

/// Exit codes: 0 the run ended, 1 the server could not listen, no fleet
/// appeared or its world died, 2 bad arguments, 130/143 a signal.
pub fn run(args: FoxgloveArgs) -> anyhow::Result<i32> {
    let fleet = FleetName::new(&args.fleet)?;
    // Before the server starts its threads: they inherit the class.
    if let Err(e) = runtime::process::enter_idle_class() {
        warn!("cannot lower the Foxglove view's priority: {e}");
    }
    let server = Server::start(args.listen)?;
    println!(
        "fleet foxglove: fleet {fleet} at ws://{} (in Foxglove: Open connection, Foxglove WebSocket)",
        server.address
    );
    std::io::stdout().flush()?;
    let mut attachment = Attachment::new(&fleet, node_names::FOXGLOVE);
    let served = join_and_serve(&fleet, &args, &server, &mut attachment);
    drop(attachment);
    server.stop();
    let served = served?;
    println!(
        "fleet foxglove: {} states sent, {} ticks skipped, {} states rejected",
        served.sent, served.skipped, served.rejected
    );
    Ok(served.code)
}

/// The WebSocket server and a channel per topic.
struct Server {
    /// The channels' context: they close when it goes.
    _context: Arc<Context>,
    handle: foxglove::WebSocketServerHandle,
    address: SocketAddr,
    channels: BTreeMap<&'static str, Arc<RawChannel>>,
    /// `/fleet/run`, once the first state said which clock.
    run: Arc<RunLatch>,
}

impl Server {
    fn start(listen: SocketAddr) -> anyhow::Result<Self> {
        let context = Context::new();
        let mut channels = BTreeMap::new();
        for channel in topics::channels() {
            let raw = ChannelBuilder::new(channel.topic)
                .message_encoding(channel.message_encoding)
                .schema(channel.schema)
                .context(&context)
                .build_raw()
                .with_context(|| format!("cannot make the channel {}", channel.topic))?;
            channels.insert(channel.topic, raw);
        }
        let run = Arc::new(RunLatch {
            channel: channels[topic::RUN].clone(),
            state: Mutex::default(),
        });
        let handle = WebSocketServer::new()
            .name("fleet")
            .bind(listen.ip().to_string(), listen.port())
            .capabilities([Capability::Time])
            .listener(run.clone())
            .context(&context)
            .start_blocking()
            .with_context(|| format!("cannot serve Foxglove at {listen}"))?;
        let address = SocketAddr::new(listen.ip(), handle.port());
        Ok(Self {
            _context: context,
            handle,
            address,
            channels,
            run,
        })
    }

    fn log(&self, topic: &'static str, message: &[u8], at_ns: u64) {
        self.channels[topic].log_with_meta(
            message,
            PartialMetadata {
                log_time: Some(at_ns),
            },
        );
    }

    /// Gives clients [`LINGER`] to take what was sent, then closes.
    fn stop(self) {
        std::thread::sleep(LINGER);
        self.handle.stop().wait_blocking();
    }
}

/// `/fleet/run`, latched: every client subscribed to it gets it exactly
/// once, whether it subscribed before the message was known or after.
struct RunLatch {
    channel: Arc<RawChannel>,
    /// One lock for the message and the subscribers, so a client that
    /// subscribes while the message is set gets it from one side only.
    state: Mutex<Latched>,
}

#[derive(Default)]
struct Latched {
    /// The message and its time, once known.
    message: Option<(Vec<u8>, u64)>,
    /// The clients subscribed to it.
    subscribers: Vec<SinkId>,
}

impl RunLatch {
    fn set(&self, message: Vec<u8>, at_ns: u64) {
        let mut state = self.lock();
        for &sink in &state.subscribers {
            self.send(&message, at_ns, sink);
        }
        state.message = Some((message, at_ns));
    }

    fn send(&self, message: &[u8], at_ns: u64, sink: SinkId) {
        let time = PartialMetadata {
            log_time: Some(at_ns),
        };
        self.channel
            .log_with_meta_to_sink(message, time, Some(sink));
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Latched> {
        // Nothing panics while holding it; a poisoned state is still whole.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl ServerListener for RunLatch {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let (true, Some(sink)) = (channel.topic() == topic::RUN, client.sink_id()) else {
            return;
        };
        let mut state = self.lock();
        if let Some((message, at_ns)) = &state.message {
            self.send(message, *at_ns, sink);
        }
        state.subscribers.push(sink);
    }

    fn on_unsubscribe(&self, client: Client, channel: ChannelView) {
        if channel.topic() == topic::RUN {
            let sink = client.sink_id();
            self.lock().subscribers.retain(|&s| Some(s) != sink);
        }
    }
}

/// What serving a fleet came to.
struct Served {
    code: i32,
    sent: u64,
    /// Ticks the world published that this view never saw.
    skipped: u64,
    /// World states not trusted (see [`WorldView::new`]).
    rejected: u64,
}

fn join_and_serve(
    fleet: &FleetName,
    args: &FoxgloveArgs,
    server: &Server,
    attachment: &mut Attachment,
) -> anyhow::Result<Served> {
    let timeout = Duration::from_millis(args.connect_timeout_ms);
    let feed = Feed::new(fleet, args);
    let service = match attachment.world_state(timeout) {
        Ok(Some(service)) => service,
        Ok(None) => return Ok(feed.ended(signals::stop_code())),
        Err(e) => return Err(e.into()),
    };
    let node = attachment
        .node()
        .expect("made before the service was opened");
    serve(node, fleet, &service, server, feed)
}

/// Sends every state that comes until the run ends, a signal comes, or
/// the world dies without saying so (an error).
fn serve(
    node: &Node<Ipc>,
    fleet: &FleetName,
    service: &WorldStateService,
    server: &Server,
    mut feed: Feed,
) -> anyhow::Result<Served> {
    let states = service
        .subscriber_builder()
        .create()
        .context("cannot subscribe to the world state")?;
    let ticks = services::world_tick(node, fleet, Access::Open)?
        .listener_builder()
        .create()
        .context("cannot listen for the fleet's ticks")?;
    let waitset = services::waitset().context("cannot create a WaitSet")?;
    let _signal_guard = signals::attach(&waitset).context("cannot watch for signals")?;
    let tick_guard = waitset
        .attach_notification(&ticks)
        .context("cannot attach the tick listener")?;
    let look_guard = waitset
        .attach_interval(LOOK)
        .context("cannot attach the liveness timer")?;
    let mut world = WorldWatch::of_world_state(service);
    let mut pending = Pending::default();
    let mut world_gone = false;
    loop {
        // Look before waiting: the service's history holds the current
        // tick, there before any event.
        while let Some(sample) = states.receive().context("cannot receive a world state")? {
            pending.push(sample.user_header(), sample.payload());
            // Everything sent is copied out: the world may have it back.
            drop(sample);
        }
        let wait = pending.send_due(&mut feed, server, world_gone)?;
        if let Some(outcome) = feed.outcome {
            server.log(topic::OUTCOME, feed.encoder.outcome(outcome)?, feed.last_ns);
            return Ok(feed.ended(runtime::exit::OK));
        }
        if world_gone {
            let seen = feed
                .last_tick
                .map_or("no state seen".into(), |t| format!("last tick seen {t}"));
            anyhow::bail!(
                "the world of fleet {fleet} is gone without saying the run ended ({seen})"
            );
        }
        if signals::received().is_some() {
            return Ok(feed.ended(signals::stop_code()));
        }
        let mut look_due = false;
        waitset
            .wait_and_process_once_with_timeout(
                |id| {
                    if id.has_event_from(&tick_guard) {
                        let _ = ticks.try_wait(|_| {});
                    }
                    if id.has_event_from(&look_guard) {
                        look_due = true;
                    }
                    CallbackProgression::Continue
                },
                wait,
            )
            .context("waiting for the world failed")?;
        // Its last state may have come with the timer: one more look.
        world_gone = look_due && !world.alive(node);
    }
}

/// States copied out of the stream and not yet sent. In a real-time run
/// a state is sent half a tick after the world published it: by then the
/// fleet is between ticks (its round trip is over), so neither the view
/// nor its clients take CPU from planners in the middle of one. In
/// lockstep, where a tick follows the last one at once, states go as they
/// come, whenever the idle scheduling class lets the view run.
#[derive(Default)]
struct Pending {
    states: VecDeque<(WorldHeader, Vec<u64>)>,
    /// Buffers of states sent, for the next ones.
    spare: Vec<Vec<u64>>,
    /// The last state's publish stamp, and the tick period it shows
    /// (CLOCK_MONOTONIC ns).
    last_publish: Option<(u64, u64)>,
    period_ns: Option<u64>,
}

/// At most this many states wait: a view further behind skips the oldest.
const MAX_PENDING: usize = 4;

impl Pending {
    fn push(&mut self, header: &WorldHeader, words: &[u64]) {
        if let Some((tick, publish)) = self.last_publish {
            if header.tick == tick + 1 && header.publish_ns > publish {
                self.period_ns = Some(header.publish_ns - publish);
            }
        }
        self.last_publish = Some((header.tick, header.publish_ns));
        let mut buffer = self.spare.pop().unwrap_or_default();
        buffer.clear();
        buffer.extend_from_slice(words);
        self.states.push_back((*header, buffer));
        while self.states.len() > MAX_PENDING {
            let (_, old) = self.states.pop_front().expect("not empty");
            self.spare.push(old);
        }
    }

    /// Sends every state that is due (all of them when `all`), and says
    /// how long to wait for the next one to be.
    fn send_due(
        &mut self,
        feed: &mut Feed,
        server: &Server,
        all: bool,
    ) -> anyhow::Result<Duration> {
        while let Some((header, _)) = self.states.front() {
            let due = self.due_ns(header);
            let now = shared::clock::monotonic_ns();
            if !all && due > now {
                return Ok(Duration::from_nanos(due - now).min(LOOK));
            }
            let (header, words) = self.states.pop_front().expect("not empty");
            feed.state(&header, &words, server)?;
            self.spare.push(words);
        }
        Ok(LOOK)
    }

    /// When a state is to be sent: half a tick after its publish in real
    /// time (a run's last state at once), at once in lockstep.
    fn due_ns(&self, header: &WorldHeader) -> u64 {
        match (
            header.realtime != 0,
            header.phase == Phase::Running as u32,
            self.period_ns,
        ) {
            (true, true, Some(period)) => header.publish_ns.saturating_add(period / 2),
            _ => 0,
        }
    }
}

/// Turns world states into the topics' messages, with a monitor's checks
/// of them.
struct Feed {
    observer: Observer,
    encoder: Encoder,
    run: RunInfo,
    /// The first state's clock, and for the wall clock the offset from
    /// CLOCK_MONOTONIC (publish stamps) to the Unix epoch.
    clock: Option<(Clock, i128)>,
    last_tick: Option<u64>,
    last_ns: u64,
    /// How the run ended, once a state said so.
    outcome: Option<Outcome>,
    sent: u64,
    skipped: u64,
    rejected: u64,
}

impl Feed {
    fn new(fleet: &FleetName, args: &FoxgloveArgs) -> Self {
        Self {
            observer: Observer::new(0.0),
            encoder: Encoder::default(),
            run: RunInfo {
                format: topics::FORMAT,
                scenario: args.scenario_name.clone().unwrap_or_default(),
                fleet: fleet.to_string(),
                hosts: Vec::new(),
                clock: None,
            },
            clock: None,
            last_tick: None,
            last_ns: 0,
            outcome: None,
            sent: 0,
            skipped: 0,
            rejected: 0,
        }
    }

    fn state(
        &mut self,
        header: &WorldHeader,
        words: &[u64],
        server: &Server,
    ) -> anyhow::Result<()> {
        let view = match WorldView::new(header, words) {
            Ok(view) => view,
            Err(e) => {
                self.rejected += 1;
                warn!("a world state rejected: {e}");
                // Its tick was published and seen, not skipped (if the
                // stamp itself is to be believed).
                if self.last_tick.is_none_or(|t| header.tick > t) {
                    self.last_tick = Some(header.tick);
                }
                return Ok(());
            }
        };
        let h = view.header;
        if let Some(last) = self.last_tick {
            self.skipped += h.tick.saturating_sub(last + 1);
        }
        self.last_tick = Some(h.tick);
        let (clock, offset) = *self.clock.get_or_insert_with(|| {
            if h.realtime != 0 {
                (Clock::Wall, wall_offset_ns())
            } else {
                (Clock::Simulated, 0)
            }
        });
        let at_ns = match clock {
            Clock::Wall => (h.publish_ns as i128 + offset).max(0) as u64,
            Clock::Simulated => (h.sim_time.max(0.0) * 1e9).round() as u64,
        };
        self.last_ns = at_ns;
        if self.run.clock.is_none() {
            self.run.clock = Some(clock);
            println!("fleet foxglove: times are {}", clock.describe());
            server.run.set(self.encoder.run(&self.run)?.to_vec(), at_ns);
        }
        self.observer.observe(&view);
        self.encoder
            .state(&view, &self.observer, at_ns, |topic, message| {
                server.log(topic, message, at_ns);
                Ok(())
            })?;
        server.handle.broadcast_time(at_ns);
        self.sent += 1;
        self.outcome = Outcome::after(view.phase);
        Ok(())
    }

    fn ended(self, code: i32) -> Served {
        Served {
            code,
            sent: self.sent,
            skipped: self.skipped,
            rejected: self.rejected,
        }
    }
}

/// Unix-epoch ns less CLOCK_MONOTONIC ns, now.
fn wall_offset_ns() -> i128 {
    let wall = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i128);
    wall - shared::clock::monotonic_ns() as i128
}
