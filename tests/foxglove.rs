//! The live Foxglove view, end to end: real fleets, the real `fleet
//! foxglove` process, and a Foxglove client of this file's own, written
//! from the protocol's specification (`foxglove.sdk.v1`: a JSON
//! `advertise`, a JSON `subscribe`, binary message frames), not from the
//! SDK's server. Every message it receives is checked against the schema
//! its channel advertised: JSON Schema validation for the project's
//! messages, decoding by the advertised protobuf descriptors for
//! `foxglove.SceneUpdate` (and those descriptors are the SDK's). Built only
//! with `--features foxglove-client` (`.ci/run` runs it).

mod common;

use base64::Engine;
use common::*;
use prost_reflect::{DescriptorPool, DynamicMessage, MessageDescriptor, ReflectMessage, Value};
use std::collections::{BTreeMap, HashMap};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// How long a test waits for a process that should end by itself.
const ENDS_WITHIN: Duration = Duration::from_secs(180);

/// The topics both the recording and the live view carry.
const TOPICS: [&str; 7] = [
    "/fleet/run",
    "/world/state",
    "/world/scene",
    "/planner/plans",
    "/monitor/findings",
    "/fleet/outcome",
    "/fleet/log",
];

/// Checks messages against a channel's advertised schema.
enum Checker {
    Json(jsonschema::Validator),
    Protobuf(MessageDescriptor),
}

impl Checker {
    /// From a schema as advertised: its name, encoding and bytes.
    fn new(name: &str, encoding: &str, schema: &[u8]) -> Self {
        match encoding {
            "jsonschema" => {
                let schema: serde_json::Value =
                    serde_json::from_slice(schema).expect("a JSON schema is JSON");
                Self::Json(jsonschema::validator_for(&schema).expect("a valid JSON schema"))
            }
            "protobuf" => {
                let pool = DescriptorPool::decode(schema).expect("a FileDescriptorSet");
                Self::Protobuf(
                    pool.get_message_by_name(name)
                        .unwrap_or_else(|| panic!("the descriptors define {name}")),
                )
            }
            other => panic!("schema encoding {other}"),
        }
    }

    /// The message, decoded, if it is one its schema allows: a JSON value,
    /// or a protobuf message.
    fn check(&self, topic: &str, payload: &[u8]) -> Decoded {
        match self {
            Self::Json(validator) => {
                let value: serde_json::Value = serde_json::from_slice(payload)
                    .unwrap_or_else(|e| panic!("{topic}: not JSON: {e}"));
                if let Err(e) = validator.validate(&value) {
                    panic!("{topic}: {value} does not fit its schema: {e}");
                }
                Decoded::Json(value)
            }
            Self::Protobuf(descriptor) => {
                let message = DynamicMessage::decode(descriptor.clone(), payload)
                    .unwrap_or_else(|e| panic!("{topic}: not a {}: {e}", descriptor.full_name()));
                Decoded::Protobuf(message)
            }
        }
    }
}

enum Decoded {
    Json(serde_json::Value),
    Protobuf(DynamicMessage),
}

/// An advertised channel.
struct Channel {
    topic: String,
    schema_name: String,
    schema_encoding: String,
    schema: Vec<u8>,
    checker: Checker,
}

/// A Foxglove WebSocket client.
struct Client {
    socket: WebSocket<MaybeTlsStream<TcpStream>>,
    channels: HashMap<u64, Channel>,
    /// Subscription id → channel id.
    subscriptions: HashMap<u32, u64>,
}

/// A message received: its topic, log time and payload, checked.
struct Received {
    topic: String,
    log_time: u64,
    decoded: Decoded,
}

impl Client {
    /// Connects to `address` (host:port), offering the protocol's
    /// subprotocol, and reads the server's channels.
    fn connect(address: &str) -> Self {
        let mut request = format!("ws://{address}").into_client_request().unwrap();
        request
            .headers_mut()
            .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
        let (socket, response) = tungstenite::connect(request).expect("connect to the view");
        assert_eq!(
            response.headers()["Sec-WebSocket-Protocol"],
            "foxglove.sdk.v1"
        );
        if let MaybeTlsStream::Plain(stream) = socket.get_ref() {
            stream
                .set_read_timeout(Some(Duration::from_secs(30)))
                .unwrap();
        }
        let mut client = Self {
            socket,
            channels: HashMap::new(),
            subscriptions: HashMap::new(),
        };
        let until = Instant::now() + Duration::from_secs(30);
        while client.channels.len() < TOPICS.len() {
            assert!(Instant::now() < until, "no advertise from the server");
            client.read().expect("the server's first messages");
        }
        client
    }

    /// Subscribes to `topics`.
    fn subscribe(&mut self, topics: &[&str]) {
        let mut subscriptions = Vec::new();
        for topic in topics {
            let (&channel, _) = self
                .channels
                .iter()
                .find(|(_, c)| c.topic == *topic)
                .unwrap_or_else(|| panic!("{topic} is advertised"));
            let id = self.subscriptions.len() as u32 + 1;
            self.subscriptions.insert(id, channel);
            subscriptions.push(serde_json::json!({"id": id, "channelId": channel}));
        }
        let request = serde_json::json!({"op": "subscribe", "subscriptions": subscriptions});
        self.socket
            .send(Message::text(request.to_string()))
            .expect("send subscribe");
    }

    /// The next frame: a message of a subscription (`Some`), or `None` for
    /// anything else (server info, time, a status); `Err` once the server
    /// closed.
    fn read(&mut self) -> Result<Option<Received>, tungstenite::Error> {
        match self.socket.read()? {
            Message::Text(text) => {
                let value: serde_json::Value = serde_json::from_str(&text).unwrap();
                if value["op"] == "advertise" {
                    for c in value["channels"].as_array().unwrap() {
                        self.advertised(c);
                    }
                }
                Ok(None)
            }
            Message::Binary(frame) => {
                // Opcode 1: message data, subscription id (u32), log time
                // (u64), payload; little-endian.
                if frame[0] != 1 {
                    return Ok(None);
                }
                let subscription = u32::from_le_bytes(frame[1..5].try_into().unwrap());
                let log_time = u64::from_le_bytes(frame[5..13].try_into().unwrap());
                let channel = &self.channels[&self.subscriptions[&subscription]];
                Ok(Some(Received {
                    topic: channel.topic.clone(),
                    log_time,
                    decoded: channel.checker.check(&channel.topic, &frame[13..]),
                }))
            }
            _ => Ok(None),
        }
    }

    fn advertised(&mut self, c: &serde_json::Value) {
        let text = |key: &str| c[key].as_str().unwrap_or_default().to_string();
        let schema_encoding = text("schemaEncoding");
        // Binary schemas (protobuf's descriptors) come in base64.
        let schema = match schema_encoding.as_str() {
            "protobuf" => base64::engine::general_purpose::STANDARD
                .decode(text("schema"))
                .expect("a base64 schema"),
            _ => text("schema").into_bytes(),
        };
        let checker = Checker::new(&text("schemaName"), &schema_encoding, &schema);
        self.channels.insert(
            c["id"].as_u64().unwrap(),
            Channel {
                topic: text("topic"),
                schema_name: text("schemaName"),
                schema_encoding,
                schema,
                checker,
            },
        );
    }
}

/// The `ws://` address a process printed into `stdout`, once it has.
fn address_printed(stdout: &Path) -> String {
    let until = Instant::now() + Duration::from_secs(60);
    loop {
        let text = std::fs::read_to_string(stdout).unwrap_or_default();
        if let Some(at) = text.find("ws://") {
            let rest = &text[at + "ws://".len()..];
            return rest.split_whitespace().next().unwrap().to_string();
        }
        assert!(
            Instant::now() < until,
            "no ws:// address in {}: {text}",
            stdout.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A field of a protobuf message.
fn field(message: &DynamicMessage, name: &str) -> Value {
    message
        .get_field_by_name(name)
        .unwrap_or_else(|| panic!("{} has {name}", message.descriptor().full_name()))
        .into_owned()
}

fn messages(value: Value) -> Vec<DynamicMessage> {
    match value {
        Value::List(items) => items
            .into_iter()
            .map(|v| match v {
                Value::Message(m) => m,
                other => panic!("not a message: {other:?}"),
            })
            .collect(),
        other => panic!("not a list: {other:?}"),
    }
}

fn message(value: Value) -> DynamicMessage {
    match value {
        Value::Message(m) => m,
        other => panic!("not a message: {other:?}"),
    }
}

fn number(value: Value) -> f64 {
    value
        .as_f64()
        .unwrap_or_else(|| panic!("not a double: {value:?}"))
}

/// A scene's tick (the `robots` entity's metadata) and each robot's
/// position (the centre of its body, the first of its two discs).
fn scene_positions(scene: &DynamicMessage) -> (u64, Vec<[f64; 2]>) {
    let robots = messages(field(scene, "entities"))
        .into_iter()
        .find(|e| field(e, "id").as_str() == Some("robots"))
        .expect("a robots entity");
    let tick = messages(field(&robots, "metadata"))
        .iter()
        .find(|kv| field(kv, "key").as_str() == Some("tick"))
        .and_then(|kv| field(kv, "value").as_str()?.parse().ok())
        .expect("the robots entity says its tick");
    let positions = messages(field(&robots, "cylinders"))
        .iter()
        .step_by(2)
        .map(|body| {
            let position = message(field(&message(field(body, "pose")), "position"));
            [number(field(&position, "x")), number(field(&position, "y"))]
        })
        .collect();
    (tick, positions)
}

/// Every scene's robots are where trajectory.csv has them at its tick:
/// how many scenes were compared.
fn scenes_match_the_trajectory(scenes: &[&DynamicMessage], out: &Path) -> usize {
    let rows: BTreeMap<(u64, u32), [f64; 2]> = rows_of(out)
        .into_iter()
        .map(|r| ((r.tick, r.robot), [r.x, r.y]))
        .collect();
    for scene in scenes {
        let (tick, positions) = scene_positions(scene);
        for (robot, at) in positions.iter().enumerate() {
            let row = rows[&(tick, robot as u32)];
            assert!(
                (row[0] - at[0]).abs() < 1e-9 && (row[1] - at[1]).abs() < 1e-9,
                "tick {tick}, robot {robot}: the scene has {at:?}, trajectory.csv {row:?}"
            );
        }
    }
    scenes.len()
}

/// Every message of a recording fits the schema its channel declares, on
/// the same topics and with the same schemas as the live view's: how many
/// by topic.
fn recording_fits_its_schemas(path: &Path, live: &HashMap<u64, Channel>) -> BTreeMap<String, u64> {
    let bytes = std::fs::read(path).unwrap();
    let mut checkers: HashMap<u16, Checker> = HashMap::new();
    let mut count = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let channel = &message.channel;
        let schema = channel.schema.as_ref().expect("every channel has a schema");
        let same = live
            .values()
            .find(|c| c.topic == channel.topic)
            .unwrap_or_else(|| panic!("{} is a live topic too", channel.topic));
        assert_eq!(
            (&schema.name, &schema.encoding, &schema.data[..]),
            (&same.schema_name, &same.schema_encoding, &same.schema[..]),
            "{}: the recording's schema is the live view's",
            channel.topic
        );
        checkers
            .entry(channel.id)
            .or_insert_with(|| Checker::new(&schema.name, &schema.encoding, &schema.data))
            .check(&channel.topic, &message.data);
        *count.entry(channel.topic.clone()).or_default() += 1;
    }
    count
}

/// The text of a `foxglove.Log`.
fn log_line(message: &Received) -> String {
    match &message.decoded {
        Decoded::Protobuf(log) => field(log, "message").as_str().unwrap().to_string(),
        Decoded::Json(_) => unreachable!("the log is protobuf"),
    }
}

/// `fleet run --foxglove`: a client subscribed to every topic gets the
/// run as it happens: every message fits its schema, the scenes put the
/// robots where trajectory.csv has them, the log says when a planner was
/// killed and restarted, and the recording of the same run (same topics,
/// same schemas) still replays to the live report.
#[test]
fn a_client_watches_a_run_live() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = fleet_name("foxglove-run");
    let out = dir.path().join("run");
    let out_s = out.display().to_string();
    // Shuttling: 120 ticks at 10 Hz, whatever the robots' speed, time
    // for all of them to arrive with a planner killed, on a busy machine.
    let mut run = start(
        &[
            "run",
            "crowd-20",
            "--rate",
            "10",
            "--shuttle",
            "--max-ticks",
            "120",
            // Lost for a second: a view in the idle class on a busy
            // machine sees some state of it.
            "--restart-after",
            "10",
            "--foxglove",
            "127.0.0.1:0",
            "--record",
            "--no-plot",
            "--out",
            &out_s,
            "--fleet",
            &fleet,
        ],
        dir.path(),
    );
    let address = address_printed(&dir.path().join("fleet.stdout"));
    let mut client = Client::connect(&address);
    client.subscribe(&TOPICS);
    let mut received: Vec<Received> = Vec::new();
    // Robot 3's planner is killed by hand once the client sees the fleet,
    // so the view sees it lost, then restarted: the view joins when it
    // can, and on a busy machine that may be after a tick-scheduled kill.
    let mut killed = false;
    // Until the outcome, or the server closes.
    while let Ok(next) = client.read() {
        if let Some(message) = next {
            if !killed && message.topic == "/world/scene" {
                kill(wait_for_pids(&out, ENDS_WITHIN).planners[&3], libc::SIGKILL);
                killed = true;
            }
            let last = message.topic == "/fleet/outcome";
            received.push(message);
            if last {
                break;
            }
        }
    }
    let status = run.wait(ENDS_WITHIN);
    assert!(status.success(), "fleet run: {status}");
    let of = |topic: &'static str| received.iter().filter(move |m| m.topic == topic);

    // A real-time run is on the wall clock, and says so.
    let runs: Vec<&serde_json::Value> = of("/fleet/run")
        .map(|m| match &m.decoded {
            Decoded::Json(v) => v,
            Decoded::Protobuf(_) => unreachable!(),
        })
        .collect();
    assert_eq!(runs.len(), 1, "/fleet/run once");
    assert_eq!(runs[0]["clock"], "wall");
    assert_eq!(runs[0]["fleet"], fleet.as_str());
    assert_eq!(runs[0]["scenario"], "crowd-20");
    let now_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    for m in &received {
        assert!(
            m.log_time <= now_ns && now_ns - m.log_time < 600_000_000_000,
            "{} at {}: not the wall clock of the last minutes",
            m.topic,
            m.log_time
        );
    }

    let scenes: Vec<&DynamicMessage> = of("/world/scene")
        .map(|m| match &m.decoded {
            Decoded::Protobuf(scene) => scene,
            Decoded::Json(_) => unreachable!("the scene is protobuf"),
        })
        .collect();
    assert!(scenes.len() >= 20, "{} scenes", scenes.len());
    assert!(scenes_match_the_trajectory(&scenes, &out) >= 20);
    let plan_ticks: Vec<u64> = of("/planner/plans")
        .map(|m| match &m.decoded {
            Decoded::Json(v) => {
                assert_eq!(v["plans"].as_array().unwrap().len(), 20);
                v["tick"].as_u64().unwrap()
            }
            Decoded::Protobuf(_) => unreachable!(),
        })
        .collect();
    assert!(plan_ticks.len() >= 20, "{} plans", plan_ticks.len());
    assert!(plan_ticks.windows(2).all(|w| w[0] < w[1]), "{plan_ticks:?}");
    assert_eq!(of("/fleet/outcome").count(), 1);
    let report = report_of(&out, "");
    assert_eq!(plan_ticks.last(), Some(&report.ticks));

    // The scene's schema is the SDK's own.
    let scene_channel = client
        .channels
        .values()
        .find(|c| c.topic == "/world/scene")
        .unwrap();
    let sdk = <foxglove::messages::SceneUpdate as foxglove::Encode>::get_schema().unwrap();
    assert_eq!(scene_channel.schema_name, "foxglove.SceneUpdate");
    assert_eq!(scene_channel.schema_encoding, "protobuf");
    assert_eq!(scene_channel.schema, &sdk.data[..]);

    // The log: robot 3's planner lost, then back; the first arrival of
    // each robot that arrived after the first scene the client got, once.
    let log: Vec<String> = of("/fleet/log").map(log_line).collect();
    let at = |what: &str| log.iter().position(|l| l.ends_with(what));
    let (lost, back) = (at("robot 3: planner lost"), at("robot 3: planner back"));
    assert!(lost.is_some() && lost < back, "{log:#?}");
    let first_seen = scene_positions(scenes[0]).0;
    let mut arrivals = 0;
    for robot in &report.per_robot {
        let line = at(&format!("robot {}: arrived", robot.id));
        let arrived = robot.arrived_tick.expect("every robot arrives");
        assert!(line.is_some() || arrived <= first_seen, "{log:#?}");
        arrivals += usize::from(line.is_some());
    }
    assert_eq!(log.len(), 2 + arrivals, "{log:#?}");
    let recorded = recording_fits_its_schemas(&out.join("run.mcap"), &client.channels);
    let states = report.ticks + 1;
    let expected: BTreeMap<String, u64> = [
        ("/fleet/run", 1),
        ("/world/state", states),
        ("/world/scene", states),
        ("/planner/plans", states),
        ("/monitor/findings", states),
        ("/fleet/outcome", 1),
        ("/fleet/log", 22),
    ]
    .into_iter()
    .map(|(t, n)| (t.to_string(), n))
    .collect();
    assert_eq!(recorded, expected);
    let replay = Command::new(FLEET)
        .args(["replay", &out.join("run.mcap").display().to_string()])
        .stdout(Stdio::null())
        .output()
        .unwrap();
    assert!(
        replay.status.success(),
        "{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    let pids = shared::run_dir::RunDir::new(&out).pids().unwrap();
    assert!(pids.foxglove.is_some(), "pids.json has the view");
    assert_nothing_left(&fleet, &pids.all());
}

/// `fleet foxglove` attached to a fleet already running, by hand: a
/// client gets its scenes; the view, stopped with Ctrl-C, leaves, and the
/// fleet never noticed: no plan refused, no outage, every robot home, the
/// run on to its end. (Plans missed by a real-time deadline are not a
/// sign: a machine busy with other tests misses some, view or not; what
/// the view costs the fleet's latency and deadlines is measured in
/// docs/benchmarks.md, "The cost of watching".)
#[test]
fn a_view_attaches_and_detaches_unnoticed() {
    let dir = tempfile::tempdir().unwrap();
    let mut fleet = start_fleet(
        "foxglove-attach",
        "crowd-20",
        &["--rate", "10", "--shuttle", "--max-ticks", "120"],
        dir.path(),
    );
    let pids = fleet.wait_for_pids();
    let stdout = dir.path().join("view.stdout");
    let stderr = dir.path().join("view.stderr");
    let mut view = Guard(Some(
        Command::new(FLEET)
            .args([
                "foxglove",
                "--fleet",
                &fleet.fleet,
                "--listen",
                "127.0.0.1:0",
            ])
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&stdout).unwrap())
            .stderr(std::fs::File::create(&stderr).unwrap())
            .spawn()
            .unwrap(),
    ));
    let view_pid = view.id();
    let mut client = Client::connect(&address_printed(&stdout));
    client.subscribe(&["/world/scene", "/fleet/run"]);
    let mut scenes = 0;
    let mut run = None;
    while scenes < 10 || run.is_none() {
        if let Some(message) = client.read().expect("the view serves") {
            match message.decoded {
                Decoded::Protobuf(_) => scenes += 1,
                Decoded::Json(v) => run = Some(v),
            }
        }
    }
    // A client that joined mid-run still has the run.
    assert_eq!(run.unwrap()["fleet"], fleet.fleet.as_str());
    let seen_at = last_tick(&fleet.out);
    drop(client);
    wait_for_signal_handler(view_pid);
    kill(view_pid, libc::SIGINT);
    let status = view.wait(ENDS_WITHIN);
    let errors = std::fs::read_to_string(&stderr).unwrap();
    assert_eq!(status.code(), Some(130), "{errors}");
    let status = fleet.guard.wait(ENDS_WITHIN);
    assert!(status.success(), "fleet run: {status}");
    let report = fleet.report();
    assert_eq!(report.outcome, shared::run_dir::Outcome::Finished);
    assert!(report.ticks > seen_at, "the fleet went on after the view");
    assert_eq!(report.plans_rejected, 0);
    assert!(report.planner_outages.is_empty());
    let mut all = pids.all();
    all.push(view_pid);
    assert_nothing_left(&fleet.fleet, &all);
}

/// What a user gets wrong: an address that is not one (a usage error),
/// one already taken (an error that says so; `fleet run` goes on without
/// its view) and a fleet that is not there.
#[test]
fn bad_addresses_and_missing_fleets_are_clear_errors() {
    let run = |args: &[&str]| {
        let output = Command::new(FLEET).args(args).output().unwrap();
        (
            output.status.code(),
            String::from_utf8_lossy(&output.stderr).into_owned(),
        )
    };
    let (code, errors) = run(&["foxglove", "--fleet", "x", "--listen", "localhost"]);
    assert_eq!(code, Some(2), "{errors}");
    assert!(errors.contains("--listen"), "{errors}");
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let address = taken.local_addr().unwrap().to_string();
    let (code, errors) = run(&["foxglove", "--fleet", "x", "--listen", &address]);
    assert_eq!(code, Some(1), "{errors}");
    assert!(errors.contains(&address), "{errors}");
    // A run whose view cannot listen says so, and goes on without it.
    let dir = tempfile::tempdir().unwrap();
    let fleet = fleet_name("foxglove-taken");
    let out = dir.path().join("run");
    let (code, errors) = run(&[
        "run",
        "paper-4",
        "--foxglove",
        &address,
        "--no-plot",
        "--out",
        &out.display().to_string(),
        "--fleet",
        &fleet,
    ]);
    assert_eq!(code, Some(0), "{errors}");
    assert!(
        errors.contains(&address) && errors.contains("the run goes on without it"),
        "{errors}"
    );
    assert_nothing_left(
        &fleet,
        &shared::run_dir::RunDir::new(&out).pids().unwrap().all(),
    );
    let fleet = fleet_name("foxglove-none");
    let (code, errors) = run(&[
        "foxglove",
        "--fleet",
        &fleet,
        "--listen",
        "127.0.0.1:0",
        "--connect-timeout-ms",
        "300",
    ]);
    assert_eq!(code, Some(1), "{errors}");
    assert!(errors.contains(&fleet), "{errors}");
}

/// The README walkthrough's Foxglove step, as written (this test's binary
/// is the build its first command makes): the run it shows, with
/// `--foxglove` on the default address, where a client finds the robots
/// moving; Ctrl-C then ends the run and its view, leaving nothing.
#[test]
fn the_readmes_foxglove_step_works_as_written() {
    let commands = commands_of("Walkthrough");
    assert_eq!(commands[6], "cargo build --release --features foxglove");
    let dir = tempfile::tempdir().unwrap();
    let fleet = fleet_name("foxglove-readme");
    let stdout = dir.path().join("run.stdout");
    let mut run = Guard(Some(
        Command::new("sh")
            .args([
                "-c",
                &format!("exec {} --out run", as_run(&commands[7], &fleet)),
            ])
            .current_dir(dir.path())
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&stdout).unwrap())
            .stderr(std::fs::File::create(dir.path().join("run.stderr")).unwrap())
            .spawn()
            .unwrap(),
    ));
    assert_eq!(address_printed(&stdout), "127.0.0.1:8765");
    let mut client = Client::connect("127.0.0.1:8765");
    client.subscribe(&["/world/scene"]);
    let mut ticks = Vec::new();
    while ticks.len() < 3 {
        if let Some(message) = client.read().expect("the view serves") {
            let Decoded::Protobuf(scene) = message.decoded else {
                unreachable!("the scene is protobuf")
            };
            let (tick, positions) = scene_positions(&scene);
            assert_eq!(positions.len(), 20);
            ticks.push(tick);
        }
    }
    assert!(ticks.windows(2).all(|w| w[0] < w[1]), "{ticks:?}");
    let out = dir.path().join("run");
    let pids = wait_for_pids(&out, Duration::from_secs(30));
    wait_for_signal_handler(run.id());
    kill(run.id(), libc::SIGINT);
    assert_eq!(run.wait(ENDS_WITHIN).code(), Some(130));
    assert_nothing_left(&fleet, &pids.all());
}
