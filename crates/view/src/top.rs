//! `fleet top`: a live view of a running fleet, read from the world's
//! state stream.
//!
//! top is one more subscriber of the planners' stream, which the world
//! sizes for tools that join (history 1, so the current tick comes at
//! once; a shallow buffer with safe overflow; slack above the fleet). It
//! cannot hold the fleet up: a full buffer gives the world its oldest
//! sample back instead of blocking it, and top copies what it shows out of
//! each sample and releases it before doing anything else. It wakes on a
//! timer, which redraws and checks that the world is alive, and, with
//! `--json` only (which prints every tick), on the world's tick event too;
//! it never spins. The table needs no tick event: the two states its
//! buffer holds at a refresh are the newest two ticks, which is what a
//! round trip needs, so the world notifies one process fewer and top
//! wakes a few times a second, not at every tick. It runs in the idle
//! scheduling class ([`yield_to_the_fleet`]), so what it does on a tick
//! waits until the planners are done with theirs.
//!
//! It changes nothing in the fleet ([`crate::attach`]).

use crate::attach::Attachment;
use anyhow::Context;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use runtime::lifecycle::WorldWatch;
use runtime::signals;
use serde::Serialize;
use shared::services::{self, node_names, Access, Ipc, WorldStateService, WorldStateSubscriber};
use shared::{FleetName, Phase, RobotState, RobotStatus, WorldView};
use std::collections::VecDeque;
use std::io::{self, IsTerminal, Write};
use std::time::Duration;
use tracing::warn;

/// `fleet top`.
#[derive(clap::Args, Debug, Clone, PartialEq)]
pub struct TopArgs {
    /// Fleet name (as given to `fleet run --fleet`).
    #[arg(long)]
    pub fleet: String,
    /// Print one JSON object per world state received, a line each
    /// (flushed), instead of the table: for scripts. Keys: tick, sim_time,
    /// phase, ticks_per_s, arrived, robots_total, lost_planners,
    /// plans_missing, plans_rejected, plans_late, round_trip_us (the
    /// world's, for the previous tick), missed_ticks (ticks published
    /// since the previous line that top never saw), rejected_states, and
    /// robots: per robot id, status, distance_to_goal, g, round_trip_us,
    /// plans_missing, plans_rejected, plans_late, stopped. A number that
    /// is not known is null.
    #[arg(long)]
    pub json: bool,
    /// Milliseconds between refreshes: the table is redrawn with the
    /// newest state, and top checks that the world is still alive.
    #[arg(long, default_value_t = 250, value_parser = clap::value_parser!(u64).range(20..=60_000))]
    pub interval_ms: u64,
    /// How long to wait for the fleet to appear, in milliseconds.
    #[arg(long, default_value_t = 10_000)]
    pub connect_timeout_ms: u64,
}

/// Exit codes: 0 the run ended (finished or aborted; the last view is
/// printed) or stdout's reader left, 1 no fleet appeared or its world
/// died, 2 bad arguments, 130/143 a signal.
pub fn run(args: TopArgs) -> anyhow::Result<i32> {
    let fleet = FleetName::new(&args.fleet)?;
    yield_to_the_fleet();
    let mut attachment = Attachment::new(&fleet, node_names::TOP);
    let watched = join_and_watch(&fleet, &args, &mut attachment);
    drop(attachment);
    match watched {
        Err(e) if reader_gone(&e) => Ok(runtime::exit::OK),
        other => other,
    }
}

/// Puts top in SCHED_IDLE: a CPU runs it only when nothing else wants
/// that CPU. With `--json` top wakes on the same tick event as the
/// planners, and a 100-robot round trip keeps both cores of a small
/// machine busy: at normal priority its copy and its JSON would take CPU
/// time from planners in the middle of the round trip. A top that falls
/// behind skips ticks (its buffer overflows safely; `missed_ticks` says
/// how many); the fleet never waits for it. Unprivileged; if the kernel
/// refuses, top runs as it is.
fn yield_to_the_fleet() {
    // Top's only thread so far: the threads made later inherit the class.
    if let Err(e) = runtime::process::enter_idle_class() {
        warn!("cannot lower top's priority: {e}");
    }
}

/// Waits for the fleet, making top's node, and shows it until its run
/// ends.
fn join_and_watch(
    fleet: &FleetName,
    args: &TopArgs,
    attachment: &mut Attachment,
) -> anyhow::Result<i32> {
    let timeout = Duration::from_millis(args.connect_timeout_ms);
    let service = match attachment.world_state(timeout) {
        Ok(Some(service)) => service,
        Ok(None) => return Ok(signals::stop_code()),
        Err(e) => return Err(e.into()),
    };
    let node = attachment
        .node()
        .expect("made before the service was opened");
    watch(node, fleet, &service, args)
}

/// Whether `e` is stdout's reader having gone (`fleet top --json | head`):
/// the end of the job, not a failure.
fn reader_gone(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<io::Error>()
            .is_some_and(|io| io.kind() == io::ErrorKind::BrokenPipe)
    })
}

/// Shows the fleet until its world says the run ended (exit 0), a signal
/// comes, or the world dies without saying so (an error).
fn watch(
    node: &Node<Ipc>,
    fleet: &FleetName,
    service: &WorldStateService,
    args: &TopArgs,
) -> anyhow::Result<i32> {
    let mut stream = Stream::new(
        service
            .subscriber_builder()
            .create()
            .context("cannot subscribe to the world state")?,
    );
    let ticks = args
        .json
        .then(|| listen_for_ticks(node, fleet))
        .transpose()?;
    let waitset = services::waitset().context("cannot create a WaitSet")?;
    let _signal_guard = signals::attach(&waitset).context("cannot watch for signals")?;
    let tick_guard = ticks
        .as_ref()
        .map(|ticks| waitset.attach_notification(ticks))
        .transpose()
        .context("cannot attach the tick listener")?;
    let refresh_guard = waitset
        .attach_interval(Duration::from_millis(args.interval_ms))
        .context("cannot attach the refresh timer")?;
    let mut world = WorldWatch::of_world_state(service);
    let mut view = View::new(fleet, args.json);
    loop {
        // Look before waiting: the service's history holds the current
        // tick, there before any event.
        stream.read_new(&mut view)?;
        if stream.ended() {
            view.finish(stream.latest())?;
            return Ok(runtime::exit::OK);
        }
        if signals::received().is_some() {
            view.finish(stream.latest())?;
            return Ok(signals::stop_code());
        }
        let mut refresh_due = false;
        waitset
            .wait_and_process_once(|id| {
                if let (Some(guard), Some(ticks)) = (&tick_guard, &ticks) {
                    if id.has_event_from(guard) {
                        let _ = ticks.try_wait(|_| {});
                    }
                }
                if id.has_event_from(&refresh_guard) {
                    refresh_due = true;
                }
                CallbackProgression::Continue
            })
            .context("waiting for the world failed")?;
        if refresh_due {
            if !world.alive(node) {
                // Its last state may have come with the timer.
                stream.read_new(&mut view)?;
                view.finish(stream.latest())?;
                if stream.ended() {
                    return Ok(runtime::exit::OK);
                }
                return Err(world_gone(fleet, stream.latest()));
            }
            view.refresh(stream.latest())?;
        }
    }
}

/// The world's tick event, for `--json`, which prints every tick.
fn listen_for_ticks(node: &Node<Ipc>, fleet: &FleetName) -> anyhow::Result<Listener<Ipc>> {
    services::world_tick(node, fleet, Access::Open)?
        .listener_builder()
        .create()
        .context("cannot listen for the fleet's ticks")
}

/// A world that died mid-run: what top saw of it last.
fn world_gone(fleet: &FleetName, latest: Option<&Frame>) -> anyhow::Error {
    let seen = latest.map_or("no state seen".into(), |f| {
        format!("last tick seen {}", f.tick)
    });
    anyhow::anyhow!("the world of fleet {fleet} is gone without saying the run ended ({seen})")
}

/// The world's stream as top reads it.
struct Stream {
    states: WorldStateSubscriber,
    frames: Frames,
    latest: Option<Frame>,
}

impl Stream {
    fn new(states: WorldStateSubscriber) -> Self {
        Self {
            states,
            frames: Frames::default(),
            latest: None,
        }
    }

    /// Takes every state that came since the last look, in order, and
    /// hands each to `view`.
    fn read_new(&mut self, view: &mut View) -> anyhow::Result<()> {
        while let Some(sample) = self
            .states
            .receive()
            .context("cannot receive a world state")?
        {
            let checked = WorldView::new(sample.user_header(), sample.payload())
                .map(|state| self.frames.frame(&state));
            // Everything shown is copied out: the world may have the
            // sample back now.
            drop(sample);
            match checked {
                Ok(frame) => {
                    view.frame(&frame)?;
                    self.latest = Some(frame);
                }
                Err(e) => self.frames.reject(&e),
            }
        }
        Ok(())
    }

    fn latest(&self) -> Option<&Frame> {
        self.latest.as_ref()
    }

    /// Whether the world said its last word: finished or aborted.
    fn ended(&self) -> bool {
        self.latest
            .as_ref()
            .is_some_and(|f| f.phase != Phase::Running)
    }
}

/// How far back ticks/s looks.
const RATE_WINDOW_NS: u64 = 1_000_000_000;

/// Turns checked world states into [`Frame`]s, remembering what a round
/// trip and the tick rate need from the states before.
#[derive(Debug, Default)]
struct Frames {
    /// The tick and publish stamp of the state seen last.
    previous: Option<(u64, u64)>,
    rate: TickRate,
    /// World states not trusted (see [`WorldView::new`]).
    rejected: u64,
}

impl Frames {
    fn frame(&mut self, state: &WorldView) -> Frame {
        let h = state.header;
        // A plan in this state answered the previous tick: its round trip
        // starts at that tick's publish, known only if top saw that tick
        // just before this one.
        let previous_publish_ns = self
            .previous
            .filter(|&(tick, _)| tick.checked_add(1) == Some(h.tick))
            .map(|(_, ns)| ns);
        let missed_ticks = self
            .previous
            .map_or(0, |(tick, _)| h.tick.saturating_sub(tick).saturating_sub(1));
        self.previous = Some((h.tick, h.publish_ns));
        let robots: Vec<RobotRow> = state
            .robots()
            .iter()
            .map(|r| RobotRow::of(r, previous_publish_ns))
            .collect();
        let count = |status| robots.iter().filter(|r| r.status == Some(status)).count();
        Frame {
            tick: h.tick,
            sim_time: h.sim_time,
            phase: state.phase,
            ticks_per_s: self.rate.push(h.tick, h.publish_ns),
            arrived: count(RobotStatus::Arrived),
            robots_total: robots.len(),
            lost_planners: count(RobotStatus::PlannerLost),
            plans_missing: h.plans_missing,
            plans_rejected: h.plans_rejected,
            plans_late: h.plans_late,
            // 0 is the world saying no plan was expected.
            round_trip_us: (h.previous_round_trip_ns > 0).then(|| us(h.previous_round_trip_ns)),
            missed_ticks,
            rejected_states: self.rejected,
            robots,
        }
    }

    /// Counts a state not trusted; the first is logged with why (all of
    /// them would scroll a terminal view away).
    fn reject(&mut self, why: &dyn std::fmt::Display) {
        self.rejected += 1;
        if self.rejected == 1 {
            warn!("ignored a world state: {why}");
        }
    }
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1e3
}

/// Ticks per second over the last [`RATE_WINDOW_NS`] of states seen,
/// measured on the world's publish stamps, so that top's own scheduling
/// does not skew it.
#[derive(Debug, Default)]
struct TickRate {
    seen: VecDeque<(u64, u64)>,
}

impl TickRate {
    /// Adds a state's tick and stamp; returns the rate, once two states
    /// are known.
    fn push(&mut self, tick: u64, publish_ns: u64) -> Option<f64> {
        // Never from a sound world; whatever it was, start over.
        if self
            .seen
            .back()
            .is_some_and(|&(t, ns)| tick <= t || publish_ns < ns)
        {
            self.seen.clear();
        }
        self.seen.push_back((tick, publish_ns));
        // Keep the newest state before the window, so that the span is
        // never less than the window once the run is that old.
        while self.seen.len() > 2 && publish_ns - self.seen[1].1 >= RATE_WINDOW_NS {
            self.seen.pop_front();
        }
        let (&(t0, ns0), &(t1, ns1)) = (self.seen.front()?, self.seen.back()?);
        (ns1 > ns0).then(|| (t1 - t0) as f64 * 1e9 / (ns1 - ns0) as f64)
    }
}

/// What top shows of one world state, copied out of the sample. It is
/// also the `--json` line, so scripts and the table never disagree.
#[derive(Debug, Clone, Serialize)]
struct Frame {
    tick: u64,
    sim_time: f64,
    #[serde(serialize_with = "phase_name")]
    phase: Phase,
    ticks_per_s: Option<f64>,
    arrived: usize,
    robots_total: usize,
    lost_planners: usize,
    plans_missing: u64,
    plans_rejected: u64,
    plans_late: u64,
    round_trip_us: Option<f64>,
    missed_ticks: u64,
    rejected_states: u64,
    robots: Vec<RobotRow>,
}

/// One robot's line.
#[derive(Debug, Clone, Serialize)]
struct RobotRow {
    id: u32,
    /// `None` for a value the world should never send.
    #[serde(serialize_with = "status_name")]
    status: Option<RobotStatus>,
    distance_to_goal: Option<f64>,
    /// The objective of the plan accepted for the previous tick.
    g: Option<f64>,
    /// The previous tick's publish to this robot's plan for it.
    round_trip_us: Option<f64>,
    plans_missing: u32,
    plans_rejected: u32,
    plans_late: u32,
    stopped: bool,
}

impl RobotRow {
    fn of(r: &RobotState, previous_publish_ns: Option<u64>) -> Self {
        let to_goal = (r.goal[0] - r.position[0]).hypot(r.goal[1] - r.position[1]);
        Self {
            id: r.id,
            status: RobotStatus::from_wire(r.status),
            distance_to_goal: Some(to_goal).filter(|d| d.is_finite()),
            g: Some(r.plan_terms[0]).filter(|g| g.is_finite()),
            // An arrival of 0 is no plan; one before the publish, a lie.
            round_trip_us: previous_publish_ns
                .filter(|&p| r.plan_arrival_ns != 0 && r.plan_arrival_ns >= p)
                .map(|p| us(r.plan_arrival_ns - p)),
            plans_missing: r.plans_missing,
            plans_rejected: r.plans_rejected,
            plans_late: r.plans_late,
            stopped: r.stopped != 0,
        }
    }

    /// Where it goes in the table: lost planners first, then robots
    /// holding, then the rest.
    fn tone(&self) -> Tone {
        match self.status {
            None | Some(RobotStatus::PlannerLost) => Tone::Alert,
            Some(RobotStatus::Holding) => Tone::Warn,
            _ if self.stopped => Tone::Warn,
            _ => Tone::Plain,
        }
    }
}

fn phase_name<S: serde::Serializer>(phase: &Phase, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(phase.name())
}

fn status_name<S: serde::Serializer>(
    status: &Option<RobotStatus>,
    s: S,
) -> Result<S::Ok, S::Error> {
    s.serialize_str(status_text(*status))
}

fn status_text(status: Option<RobotStatus>) -> &'static str {
    status.map_or("unknown", RobotStatus::name)
}

/// How a line of the table stands out on a terminal; the order of the
/// variants is the order of the robots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Tone {
    /// Red: a planner lost (or a status top does not know).
    Alert,
    /// Yellow: holding, or its planner stopped.
    Warn,
    Plain,
}

impl Tone {
    fn ansi(self) -> Option<&'static str> {
        match self {
            Self::Alert => Some("\x1b[31m"),
            Self::Warn => Some("\x1b[33m"),
            Self::Plain => None,
        }
    }
}

/// One line of the table.
#[derive(Debug, Clone, PartialEq)]
struct Line {
    text: String,
    tone: Tone,
}

impl Line {
    fn plain(text: String) -> Self {
        Self {
            text,
            tone: Tone::Plain,
        }
    }
}

/// The table of `frame`: its header, then the robots, lost planners and
/// holding robots first, then the rest by id. With `room`, at most that
/// many lines in all, the last saying how many robots did not fit.
fn table(fleet: &FleetName, frame: &Frame, room: Option<usize>) -> Vec<Line> {
    let mut lines = header(fleet, frame);
    let mut robots: Vec<&RobotRow> = frame.robots.iter().collect();
    robots.sort_by_key(|r| (r.tone(), r.id));
    let room_for_robots = room.map_or(robots.len(), |n| n.saturating_sub(HEADER_LINES).max(1));
    let shown = if robots.len() > room_for_robots {
        // One line goes to saying how many more there are.
        room_for_robots - 1
    } else {
        robots.len()
    };
    lines.extend(robots[..shown].iter().map(|r| robot_line(r)));
    if shown < robots.len() {
        lines.push(Line::plain(format!("… {} more", robots.len() - shown)));
    }
    lines
}

/// A number, or `none` when it is not known.
fn or(value: Option<f64>, none: &str, show: impl Fn(f64) -> String) -> String {
    value.map_or(none.to_string(), show)
}

/// Lines above the robots: three of header, one of column names.
const HEADER_LINES: usize = 4;

/// The robots' columns, header and lines alike.
macro_rules! columns {
    ($($value:expr),* $(,)?) => {
        format!("{:>5} {:<12} {:>8} {:>9} {:>8} {:>7} {:>8} {:>5} {:>7}", $($value),*)
    };
}

fn header(fleet: &FleetName, frame: &Frame) -> Vec<Line> {
    [
        format!(
            "fleet {fleet}  tick {} ({})  sim {:.1} s  {} ticks/s",
            frame.tick,
            frame.phase.name(),
            frame.sim_time,
            or(frame.ticks_per_s, "-", |r| format!("{r:.1}")),
        ),
        format!(
            "arrived {}/{}  lost planners {}  round trip {}",
            frame.arrived,
            frame.robots_total,
            frame.lost_planners,
            or(frame.round_trip_us, "-", |t| format!("{t:.0} us")),
        ),
        format!(
            "plans missing {}  rejected {}  late {}  bad world states {}",
            frame.plans_missing, frame.plans_rejected, frame.plans_late, frame.rejected_states,
        ),
        columns!(
            "robot", "status", "to goal", "g", "rt us", "missing", "rejected", "late", "stopped"
        ),
    ]
    .into_iter()
    .map(Line::plain)
    .collect()
}

fn robot_line(r: &RobotRow) -> Line {
    let text = columns!(
        r.id,
        status_text(r.status),
        or(r.distance_to_goal, "", |d| format!("{d:.3}")),
        or(r.g, "", |g| format!("{g:.4}")),
        or(r.round_trip_us, "", |t| format!("{t:.0}")),
        r.plans_missing,
        r.plans_rejected,
        r.plans_late,
        if r.stopped { "yes" } else { "" },
    );
    Line {
        text: text.trim_end().to_string(),
        tone: r.tone(),
    }
}

/// The terminal's size: from the terminal itself, else `LINES` and
/// `COLUMNS`, else 24 by 80.
#[derive(Debug, Clone, Copy)]
struct Size {
    rows: usize,
    columns: usize,
}

fn terminal_size() -> Size {
    // SAFETY: a winsize is four integers; all zeroes is a valid one.
    let mut ws: libc::winsize = unsafe { std::mem::zeroed() };
    // SAFETY: TIOCGWINSZ writes at most one winsize, into `ws`.
    let asked = unsafe { libc::ioctl(libc::STDOUT_FILENO, libc::TIOCGWINSZ, &mut ws) };
    let from_env = |name: &str, default: usize| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse().ok())
            .filter(|&n: &usize| n > 0)
            .unwrap_or(default)
    };
    match asked {
        0 if ws.ws_row > 0 && ws.ws_col > 0 => Size {
            rows: ws.ws_row.into(),
            columns: ws.ws_col.into(),
        },
        _ => Size {
            rows: from_env("LINES", 24),
            columns: from_env("COLUMNS", 80),
        },
    }
}

/// Where the frames go.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// `--json`: a line per state.
    Json,
    /// A terminal: one table redrawn in place, as high as the terminal.
    Screen,
    /// A file or a pipe: the whole table at each refresh with a new tick,
    /// no escape codes.
    Plain,
}

/// top's output.
struct View {
    fleet: FleetName,
    mode: Mode,
    out: io::Stdout,
    /// The tick of the table shown last.
    shown: Option<u64>,
}

impl View {
    fn new(fleet: &FleetName, json: bool) -> Self {
        let out = io::stdout();
        let mode = if json {
            Mode::Json
        } else if out.is_terminal() {
            Mode::Screen
        } else {
            Mode::Plain
        };
        Self {
            fleet: fleet.clone(),
            mode,
            out,
            shown: None,
        }
    }

    /// Every state as it comes: a line of JSON, or the first table at
    /// once rather than at the first refresh.
    fn frame(&mut self, frame: &Frame) -> io::Result<()> {
        match self.mode {
            Mode::Json => {
                let mut line = serde_json::to_string(frame)?;
                line.push('\n');
                let mut out = self.out.lock();
                out.write_all(line.as_bytes())?;
                // Scripts read it as it comes, through a pipe.
                out.flush()
            }
            _ if self.shown.is_none() => self.refresh(Some(frame)),
            _ => Ok(()),
        }
    }

    /// The timer: the terminal is redrawn (its size may have changed), a
    /// plain table printed if there is a tick it has not shown.
    fn refresh(&mut self, latest: Option<&Frame>) -> io::Result<()> {
        match (self.mode, latest) {
            (Mode::Json, _) => Ok(()),
            (Mode::Screen, _) => self.draw(latest),
            (Mode::Plain, Some(frame)) if self.shown != Some(frame.tick) => self.print(frame),
            (Mode::Plain, _) => Ok(()),
        }
    }

    /// The last view, as top ends: left on the screen (the prompt comes
    /// below it), printed if a plain table has not shown it yet.
    fn finish(&mut self, latest: Option<&Frame>) -> io::Result<()> {
        self.refresh(latest)
    }

    /// Redraws the table in place: home, each line cleared to its end,
    /// the rest of the screen cleared, so nothing flickers. One line is
    /// left free, so the screen never scrolls.
    fn draw(&mut self, latest: Option<&Frame>) -> io::Result<()> {
        let size = terminal_size();
        let lines = match latest {
            Some(frame) => table(&self.fleet, frame, Some(size.rows.saturating_sub(1))),
            None => vec![Line::plain(format!(
                "fleet {}: waiting for the first world state",
                self.fleet
            ))],
        };
        let mut screen = String::from("\x1b[H");
        for line in lines {
            // Cut, not wrapped: a wrapped line would push the table down.
            let text: String = line.text.chars().take(size.columns).collect();
            match line.tone.ansi() {
                Some(colour) => screen += &format!("{colour}{text}\x1b[0m"),
                None => screen += &text,
            }
            screen += "\x1b[K\n";
        }
        screen += "\x1b[J";
        self.shown = latest.map(|f| f.tick);
        let mut out = self.out.lock();
        out.write_all(screen.as_bytes())?;
        out.flush()
    }

    fn print(&mut self, frame: &Frame) -> io::Result<()> {
        let mut text = String::new();
        for line in table(&self.fleet, frame, None) {
            text += &line.text;
            text += "\n";
        }
        text += "\n";
        self.shown = Some(frame.tick);
        let mut out = self.out.lock();
        out.write_all(text.as_bytes())?;
        out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use shared::world_state::WorldWriter;
    use shared::WorldHeader;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: TopArgs,
    }

    /// A robot of `id` at x = `id`, its goal 3 m up, with the plan that
    /// arrived at `arrival_ns` for the previous tick.
    fn robot(id: u32, status: RobotStatus, arrival_ns: u64) -> RobotState {
        RobotState {
            id,
            status: status as u32,
            position: [id as f64, 0.0],
            goal: [id as f64, 3.0],
            radius: 0.1,
            plan_arrival_ns: arrival_ns,
            plan_terms: [0.25, 0.0, 0.0, 0.0],
            ..RobotState::EMPTY
        }
    }

    /// The frame of a state of `robots` at `tick`, published at
    /// `publish_ns`.
    fn frame_of(frames: &mut Frames, tick: u64, publish_ns: u64, robots: &[RobotState]) -> Frame {
        let mut header = WorldHeader {
            tick,
            publish_ns,
            previous_round_trip_ns: 1_500_000,
            ..WorldHeader::default()
        };
        let words = WorldWriter::default()
            .write(&mut header, robots, &[], 0.5)
            .to_vec();
        frames.frame(&WorldView::new(&header, &words).unwrap())
    }

    #[test]
    fn arguments_have_their_defaults_and_bounds() {
        let args = Cli::try_parse_from(["top", "--fleet", "f"]).unwrap().args;
        assert_eq!(
            args,
            TopArgs {
                fleet: "f".into(),
                json: false,
                interval_ms: 250,
                connect_timeout_ms: 10_000,
            }
        );
        assert!(Cli::try_parse_from(["top", "--fleet", "f", "--interval-ms", "0"]).is_err());
        assert!(Cli::try_parse_from(["top"]).is_err(), "--fleet is required");
    }

    /// A round trip runs from the previous tick's publish to the plan's
    /// arrival: known only when that tick was the one seen just before,
    /// and missed ticks are counted.
    #[test]
    fn round_trips_need_consecutive_ticks() {
        let mut frames = Frames::default();
        let first = frame_of(
            &mut frames,
            7,
            1_000_000,
            &[robot(0, RobotStatus::Moving, 0)],
        );
        assert_eq!(first.robots[0].round_trip_us, None, "nothing seen before");
        assert_eq!(first.missed_ticks, 0);
        let next = frame_of(
            &mut frames,
            8,
            2_000_000,
            &[robot(0, RobotStatus::Moving, 1_700_000)],
        );
        assert_eq!(next.robots[0].round_trip_us, Some(700.0));
        assert_eq!(next.round_trip_us, Some(1500.0));
        let after_a_gap = frame_of(
            &mut frames,
            11,
            5_000_000,
            &[robot(0, RobotStatus::Moving, 4_700_000)],
        );
        assert_eq!(after_a_gap.robots[0].round_trip_us, None);
        assert_eq!(after_a_gap.missed_ticks, 2);
    }

    /// The JSON line has the documented keys; what is not known is null.
    #[test]
    fn a_json_line_says_null_for_what_is_not_known() {
        let mut frames = Frames::default();
        let mut lost = robot(1, RobotStatus::PlannerLost, 0);
        lost.plan_terms[0] = f64::NAN;
        let frame = frame_of(
            &mut frames,
            3,
            10,
            &[robot(0, RobotStatus::Arrived, 0), lost],
        );
        let json: serde_json::Value = serde_json::to_value(&frame).unwrap();
        assert_eq!(json["phase"], "running");
        assert_eq!(json["arrived"], 1);
        assert_eq!(json["lost_planners"], 1);
        assert_eq!(json["robots_total"], 2);
        assert_eq!(json["ticks_per_s"], serde_json::Value::Null);
        let lost = &json["robots"][1];
        assert_eq!(lost["status"], "planner-lost");
        assert_eq!(lost["g"], serde_json::Value::Null);
        assert_eq!(lost["distance_to_goal"], 3.0);
        assert_eq!(lost["stopped"], false);
        let keys: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        for key in [
            "tick",
            "sim_time",
            "ticks_per_s",
            "plans_missing",
            "plans_rejected",
            "plans_late",
            "round_trip_us",
            "missed_ticks",
            "robots",
        ] {
            assert!(keys.contains(&key), "{key} missing from {keys:?}");
        }
    }

    /// Ticks/s over about the last second of publish stamps.
    #[test]
    fn the_tick_rate_looks_at_the_last_second() {
        let mut rate = TickRate::default();
        assert_eq!(rate.push(0, 0), None);
        // 10 Hz for 3 s, then 20 Hz for 2 s.
        let mut last = None;
        for tick in 1..=30 {
            last = rate.push(tick, tick * 100_000_000);
        }
        assert!((last.unwrap() - 10.0).abs() < 1e-9, "{last:?}");
        for k in 1..=40 {
            last = rate.push(30 + k, 3_000_000_000 + k * 50_000_000);
        }
        assert!((last.unwrap() - 20.0).abs() < 1e-9, "{last:?}");
        assert!(rate.seen.len() <= 22, "{}", rate.seen.len());
    }

    /// Lost planners first, then holding robots, then the rest by id; a
    /// table cut to fit says how many robots it left out.
    #[test]
    fn the_table_shows_trouble_first_and_fits() {
        let fleet = FleetName::new("demo").unwrap();
        let mut frames = Frames::default();
        let robots: Vec<RobotState> = (0..10)
            .map(|i| match i {
                4 => robot(i, RobotStatus::Holding, 0),
                7 => robot(i, RobotStatus::PlannerLost, 0),
                _ => robot(i, RobotStatus::Moving, 0),
            })
            .collect();
        let frame = frame_of(&mut frames, 5, 10, &robots);
        let whole = table(&fleet, &frame, None);
        assert_eq!(whole.len(), HEADER_LINES + 10);
        assert!(whole[0].text.starts_with("fleet demo  tick 5 (running)"));
        let ids: Vec<&str> = whole[HEADER_LINES..]
            .iter()
            .map(|l| l.text.split_whitespace().next().unwrap())
            .collect();
        assert_eq!(ids, ["7", "4", "0", "1", "2", "3", "5", "6", "8", "9"]);
        assert_eq!(whole[HEADER_LINES].tone, Tone::Alert);
        assert_eq!(whole[HEADER_LINES + 1].tone, Tone::Warn);
        assert!(whole.iter().all(|l| !l.text.contains('\x1b')));
        let cut = table(&fleet, &frame, Some(HEADER_LINES + 4));
        assert_eq!(cut.len(), HEADER_LINES + 4);
        assert_eq!(cut.last().unwrap().text, "… 7 more");
    }
}
