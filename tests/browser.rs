//! The replay page in a real browser: headless Chromium, driven over the
//! DevTools protocol. Built only with `--features browser` (`.ci/run`
//! installs Debian's chromium and runs it); the README's test command
//! leaves it out so that a machine without a browser runs everything else.
//!
//! Chromium is found at $CHROMIUM or /usr/bin/chromium. Without it these
//! tests fail: with the feature on, a missing browser is not a pass.

mod common;

use serde_json::{json, Value};
use std::net::TcpStream;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// A headless Chromium of this test's own (its own profile directory and
/// process group), closed and killed, group and all, on drop.
struct Browser {
    child: Child,
    _profile: tempfile::TempDir,
    socket: WebSocket<MaybeTlsStream<TcpStream>>,
    session: String,
    next_id: u64,
    /// Exceptions and console errors the page reported.
    errors: Vec<String>,
    loaded: bool,
}

fn chromium() -> PathBuf {
    let path =
        std::env::var_os("CHROMIUM").map_or_else(|| "/usr/bin/chromium".into(), PathBuf::from);
    assert!(
        path.exists(),
        "no browser at {} (set CHROMIUM; .ci/run installs Debian's chromium)",
        path.display()
    );
    path
}

impl Browser {
    fn launch() -> Self {
        let profile = tempfile::tempdir().unwrap();
        // The flags keep Chromium off the network: it is only to open a
        // file, and this machine's network is closed.
        let child = Command::new(chromium())
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--window-size=1400,900",
                "--remote-debugging-port=0",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg("about:blank")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .process_group(0)
            .spawn()
            .expect("chromium starts");
        // Chromium writes the port it chose once it listens.
        let port_file = profile.path().join("DevToolsActivePort");
        let until = Instant::now() + Duration::from_secs(60);
        let endpoint = loop {
            if let Ok(text) = std::fs::read_to_string(&port_file) {
                let mut lines = text.lines();
                if let (Some(port), Some(path)) = (lines.next(), lines.next()) {
                    break format!("ws://127.0.0.1:{port}{path}");
                }
            }
            assert!(
                Instant::now() < until,
                "chromium did not open its debugging port"
            );
            std::thread::sleep(Duration::from_millis(50));
        };
        let (socket, _) = tungstenite::connect(&endpoint).expect("connect to chromium");
        if let MaybeTlsStream::Plain(stream) = socket.get_ref() {
            stream
                .set_read_timeout(Some(Duration::from_secs(120)))
                .unwrap();
        }
        let mut browser = Self {
            child,
            _profile: profile,
            socket,
            session: String::new(),
            next_id: 0,
            errors: Vec::new(),
            loaded: false,
        };
        let target = browser.call("Target.createTarget", json!({"url": "about:blank"}));
        let target_id = target["targetId"].as_str().unwrap().to_string();
        let attached = browser.call(
            "Target.attachToTarget",
            json!({"targetId": target_id, "flatten": true}),
        );
        browser.session = attached["sessionId"].as_str().unwrap().to_string();
        browser.call("Runtime.enable", json!({}));
        browser.call("Page.enable", json!({}));
        browser
    }

    /// Sends one command (to the page once attached) and returns its result,
    /// noting the events that come meanwhile.
    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let mut command = json!({"id": id, "method": method, "params": params});
        if !self.session.is_empty() {
            command["sessionId"] = json!(self.session);
        }
        self.socket
            .send(Message::text(command.to_string()))
            .expect("send to chromium");
        loop {
            let message = self.next_message();
            if message["id"] == id {
                if let Some(error) = message.get("error") {
                    panic!("{method}: {error}");
                }
                return message["result"].clone();
            }
            self.note(&message);
        }
    }

    fn next_message(&mut self) -> Value {
        loop {
            match self.socket.read().expect("chromium answers") {
                Message::Text(text) => return serde_json::from_str(&text).unwrap(),
                Message::Close(_) => panic!("chromium closed the connection"),
                _ => continue,
            }
        }
    }

    fn note(&mut self, event: &Value) {
        let params = &event["params"];
        match event["method"].as_str() {
            Some("Runtime.exceptionThrown") => {
                self.errors.push(params["exceptionDetails"].to_string())
            }
            Some("Runtime.consoleAPICalled") if params["type"] == "error" => {
                self.errors.push(params["args"].to_string())
            }
            Some("Page.loadEventFired") => self.loaded = true,
            _ => {}
        }
    }

    fn open(&mut self, page: &Path) {
        self.loaded = false;
        let url = format!("file://{}", page.canonicalize().unwrap().display());
        let navigated = self.call("Page.navigate", json!({"url": url}));
        assert!(navigated.get("errorText").is_none(), "{navigated}");
        while !self.loaded {
            let event = self.next_message();
            self.note(&event);
        }
    }

    /// The value of a JavaScript expression (a promise is awaited).
    fn eval(&mut self, expression: &str) -> Value {
        let result = self.call(
            "Runtime.evaluate",
            json!({"expression": expression, "awaitPromise": true, "returnByValue": true}),
        );
        if let Some(details) = result.get("exceptionDetails") {
            panic!("{expression}: {details}");
        }
        result["result"]["value"].clone()
    }

    /// Neither the page's own error hook nor the protocol saw an error.
    fn assert_no_errors(&mut self) {
        let hooked = self.eval("window.__replayErrors");
        assert_eq!(hooked, json!([]), "the page reported errors");
        assert!(self.errors.is_empty(), "script errors: {:?}", self.errors);
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.socket.send(Message::text(
            json!({"id": 0, "method": "Browser.close"}).to_string(),
        ));
        // The whole group: Chromium's renderer and helper processes too.
        let group = self.child.id() as i32;
        let until = Instant::now() + Duration::from_secs(5);
        while self.child.try_wait().ok().flatten().is_none() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(50));
        }
        unsafe { libc::kill(-group, libc::SIGKILL) };
        let _ = self.child.wait();
    }
}

/// The page of a real paper-4 run, stepped to three ticks, draws every
/// robot where trajectory.csv has it: the page's positions are the file's,
/// and the canvas pixel at each robot's centre is not the background.
#[test]
fn the_replay_page_draws_the_robots_where_trajectory_csv_has_them() {
    let dir = tempfile::tempdir().unwrap();
    let run = common::run_fleet("browser-paper4", "paper-4", &[], dir.path());
    assert!(run.status.success(), "{}", run.stderr);
    let rows = run.rows();
    let last = rows.iter().map(|r| r.tick).max().unwrap();
    let mut browser = Browser::launch();
    browser.open(&run.out.join("replay.html"));
    assert_eq!(browser.eval("window.replay.ready"), json!(true));
    assert_eq!(browser.eval("window.replay.frames"), json!(last + 1));
    // The background, far from every robot: a corner of the arena.
    let background = browser.eval(PIXEL_AT_CORNER);
    for tick in [0, last / 2, last] {
        let drawn = browser.eval(&format!(
            "(window.replay.seek({tick}), window.replay.drawn())"
        ));
        assert_eq!(drawn["tick"], json!(tick));
        let robots = drawn["robots"].as_array().unwrap();
        let here: Vec<_> = rows.iter().filter(|r| r.tick == tick).collect();
        assert_eq!(robots.len(), here.len(), "tick {tick}");
        for (shown, row) in robots.iter().zip(&here) {
            assert_eq!(shown["id"], json!(row.robot));
            let (x, y) = (shown["x"].as_f64().unwrap(), shown["y"].as_f64().unwrap());
            // The page carries f32: a few parts in 10^7.
            assert!(
                (x - row.x).abs() < 1e-5 && (y - row.y).abs() < 1e-5,
                "tick {tick} robot {}: page ({x}, {y}), trajectory.csv ({}, {})",
                row.robot,
                row.x,
                row.y
            );
            let pixel = browser.eval(&format!("({PIXEL_AT})({}, {})", row.x, row.y));
            assert_ne!(
                pixel, background,
                "tick {tick}: nothing drawn at robot {}",
                row.robot
            );
        }
    }
    assert_eq!(browser.eval("window.replay.select(2)"), json!(true));
    assert_eq!(browser.eval("window.replay.state().selected"), json!(2));
    browser.assert_no_errors();
}

/// The RGBA of the main canvas at a world point.
const PIXEL_AT: &str = "function (x, y) {
    const canvas = document.getElementById('cv');
    const [px, py] = window.replay.toCanvas(x, y);
    const scale = canvas.width / canvas.clientWidth;
    const data = canvas.getContext('2d')
        .getImageData(Math.round(px * scale), Math.round(py * scale), 1, 1).data;
    return Array.from(data);
}";
const PIXEL_AT_CORNER: &str = "(() => {
    const canvas = document.getElementById('cv');
    const data = canvas.getContext('2d').getImageData(2, 2, 1, 1).data;
    return Array.from(data);
})()";

/// A 1000-tick run of 128 robots makes a page under 10 MB that plays in
/// the browser without an error. Its frame rate, by the page's own frame
/// timer, is printed for the record (speed is measured, not asserted).
#[test]
fn a_long_run_of_128_robots_makes_a_small_page_that_plays() {
    let dir = tempfile::tempdir().unwrap();
    let run = common::run_fleet(
        "browser-c128",
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/scenarios/bench/circle-128.toml"
        ),
        &["--shuttle", "--max-ticks", "1000", "--no-plot"],
        dir.path(),
    );
    let report = run.report();
    assert_eq!(report.ticks, 1000, "{}", run.stderr);
    let page = dir.path().join("c128.html");
    let o = Command::new(common::FLEET)
        .args([
            "replay",
            run.out.to_str().unwrap(),
            "--out",
            page.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let size = std::fs::metadata(&page).unwrap().len();
    assert!(size < 10 << 20, "the page is {size} bytes");
    let mut browser = Browser::launch();
    browser.open(&page);
    assert_eq!(browser.eval("window.replay.frames"), json!(1001));
    let fps = browser.eval("window.replay.measureFps(3000)");
    println!("replay of 128 robots x 1000 ticks: {size} bytes, {fps}");
    assert!(fps["frames"].as_u64().unwrap() > 0, "{fps}");
    assert_ne!(
        browser.eval("window.replay.state().tick"),
        json!(0),
        "it played"
    );
    browser.assert_no_errors();
}
