//! `run.mcap`: a run as robotics tools open it, and as the monitor can
//! check it again.
//!
//! The monitor records every world state it checks, in the order it
//! checked them, on the topics of [`crate::topics`] (which says what each
//! holds). Log and publish times are simulated time (tick × dt), so a
//! recording plays at the run's own pace and two recordings of one seed
//! line up. The file is written as `run.mcap.part` and renamed when it is
//! complete: a crash never leaves a torn `run.mcap` (the `.part` of a
//! crashed monitor still reads, up to its last whole chunk).

use crate::check::Observer;
use crate::topics::{self, topic, Encoder, OutcomeRecord, RunInfo, StateRecord};
use anyhow::{bail, Context, Result};
use shared::args::HostGroup;
use shared::run_dir::{Outcome, Report};
use shared::world_state::WorldWriter;
use shared::WorldView;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Writes `run.mcap` as the monitor checks states.
pub struct Recorder {
    writer: mcap::Writer<BufWriter<File>>,
    /// Channel id by topic.
    channels: BTreeMap<&'static str, u16>,
    part: PathBuf,
    path: PathBuf,
    sequence: u32,
    /// Simulated ns of the last state: the outcome is logged at it.
    last_ns: u64,
    dt: f64,
    encoder: Encoder,
}

impl Recorder {
    /// Starts `path` (as `path.part` until [`Recorder::finish`]).
    pub fn create(path: &Path, run: &RunInfo) -> Result<Self> {
        let part = part_path(path);
        let file = File::create(&part)
            .with_context(|| format!("cannot create the recording {}", part.display()))?;
        // lz4: JSON of a large fleet shrinks several times, and Foxglove
        // reads lz4 chunks.
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Lz4))
            .profile("")
            .create(BufWriter::new(file))
            .context("cannot start the recording")?;
        let mut channels = BTreeMap::new();
        for channel in topics::channels() {
            let schema = &channel.schema;
            let schema_id = writer.add_schema(&schema.name, &schema.encoding, &schema.data)?;
            let id = writer.add_channel(
                schema_id,
                channel.topic,
                channel.message_encoding,
                &BTreeMap::new(),
            )?;
            channels.insert(channel.topic, id);
        }
        let mut recorder = Self {
            writer,
            channels,
            part,
            path: path.to_path_buf(),
            sequence: 0,
            last_ns: 0,
            dt: 0.0,
            encoder: Encoder::default(),
        };
        let message = recorder.encoder.run(run)?.to_vec();
        recorder.write(topic::RUN, 0, &message)?;
        Ok(recorder)
    }

    fn write(&mut self, topic: &'static str, at_ns: u64, message: &[u8]) -> Result<()> {
        write_message(
            &mut self.writer,
            &self.part,
            &mut self.sequence,
            self.channels[topic],
            at_ns,
            message,
        )
    }

    /// Records a state the monitor has just checked, with its findings.
    pub fn record(&mut self, view: &WorldView, observer: &Observer) -> Result<()> {
        let h = view.header;
        let at_ns = sim_ns(h.sim_time);
        self.last_ns = at_ns;
        if h.tick > 0 && h.sim_time > 0.0 {
            self.dt = h.sim_time / h.tick as f64;
        }
        let Self {
            writer,
            channels,
            part,
            sequence,
            encoder,
            ..
        } = self;
        encoder.state(view, observer, at_ns, |topic, message| {
            write_message(writer, part, sequence, channels[topic], at_ns, message)
        })
    }

    /// Ends the recording with how the run ended and gives it its name.
    pub fn finish(mut self, outcome: Outcome) -> Result<PathBuf> {
        let at = self.last_ns + sim_ns(self.dt);
        let message = self.encoder.outcome(outcome)?.to_vec();
        self.write(topic::OUTCOME, at, &message)?;
        self.writer
            .finish()
            .context("cannot finish the recording")?;
        let mut file = self.writer.into_inner();
        std::io::Write::flush(&mut file)?;
        let file = file.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&self.part, &self.path).with_context(|| {
            format!(
                "cannot rename {} to {}",
                self.part.display(),
                self.path.display()
            )
        })?;
        Ok(self.path)
    }
}

/// One message, logged and published at `at_ns`.
fn write_message(
    writer: &mut mcap::Writer<BufWriter<File>>,
    part: &Path,
    sequence: &mut u32,
    channel_id: u16,
    at_ns: u64,
    message: &[u8],
) -> Result<()> {
    *sequence += 1;
    let header = mcap::records::MessageHeader {
        channel_id,
        sequence: *sequence,
        log_time: at_ns,
        publish_time: at_ns,
    };
    writer
        .write_to_known_channel(&header, message)
        .with_context(|| format!("cannot write to the recording {}", part.display()))
}

/// Where a recording lives until it is whole.
pub fn part_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".part");
    PathBuf::from(name)
}

fn sim_ns(seconds: f64) -> u64 {
    (seconds.max(0.0) * 1e9).round() as u64
}

/// What a recording gives when checked again.
#[derive(Debug)]
pub struct Replayed {
    pub run: RunInfo,
    pub report: Report,
    /// World states read.
    pub states: u64,
    /// Whether the file ended before its outcome (a `.part` of a monitor
    /// that died): the report is then of what it holds, outcome as its
    /// last state said.
    pub torn: bool,
}

/// Checks a recording again: every state through a fresh monitor, in the
/// order the live monitor checked them.
pub fn replay(path: &Path) -> Result<Replayed> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let options = mcap::read::Options::IgnoreEndMagic.into();
    let stream = mcap::MessageStream::new_with_options(&bytes, options)
        .with_context(|| format!("{}: not an MCAP file", path.display()))?;
    let mut run: Option<RunInfo> = None;
    let mut observer: Option<Observer> = None;
    let mut writer = WorldWriter::default();
    let (mut states, mut outcome, mut last_phase, mut torn) = (0, None, None, false);
    for message in stream {
        let message = match message {
            Ok(m) => m,
            // A torn tail: what came before it stands.
            Err(_) => {
                torn = true;
                break;
            }
        };
        let at = || {
            format!(
                "{}: message {} on {}",
                path.display(),
                message.sequence,
                message.channel.topic
            )
        };
        match message.channel.topic.as_str() {
            topic::RUN => {
                let info: RunInfo = serde_json::from_slice(&message.data).with_context(at)?;
                let hosts = info
                    .hosts
                    .iter()
                    .map(|h| h.parse::<HostGroup>().map_err(anyhow::Error::msg))
                    .collect::<Result<Vec<_>>>()
                    .with_context(at)?;
                observer = Some(Observer::new(0.0).with_hosts(&hosts));
                run = Some(info);
            }
            topic::STATE => {
                let Some(observer) = observer.as_mut() else {
                    bail!("{}: a state before {}", at(), topic::RUN);
                };
                let record: StateRecord = serde_json::from_slice(&message.data).with_context(at)?;
                let (header, words) = record.restore(&mut writer).with_context(at)?;
                let view = WorldView::new(&header, &words).with_context(at)?;
                observer.observe(&view);
                last_phase = Some(view.phase);
                states += 1;
            }
            topic::OUTCOME => {
                let record: OutcomeRecord =
                    serde_json::from_slice(&message.data).with_context(at)?;
                outcome = Some(record.outcome);
            }
            _ => {}
        }
    }
    let (Some(run), Some(observer)) = (run, observer) else {
        bail!(
            "{}: no {} message: not a fleet recording",
            path.display(),
            topic::RUN
        );
    };
    torn |= outcome.is_none();
    let outcome = outcome
        .or(last_phase.and_then(Outcome::after))
        .unwrap_or(Outcome::Running);
    Ok(Replayed {
        report: observer.report(&run.scenario, &run.fleet, outcome),
        run,
        states,
        torn,
    })
}
