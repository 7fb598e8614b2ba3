//! Planners on another host (`--features remote`), across a real network
//! boundary: the joined host is a network namespace of its own, reached over
//! a veth pair with addresses of the test's own, and a mount namespace of
//! its own with private tmpfs on /dev/shm and /tmp/iceoryx2, so shared
//! memory cannot leak across and only the network carries data. Needs root
//! (CI is); a test that cannot make the namespaces fails and says why.
#![cfg(feature = "remote")]

mod common;

use common::*;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// A second host: a network namespace joined to this one by a veth pair.
/// Torn down on drop.
struct Host {
    netns: String,
    /// The veth end on this (the fleet's) side.
    near: String,
    /// This side's address and the joined host's.
    fleet_ip: String,
    join_ip: String,
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("cannot run ip (iproute2): {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

/// Whether a route of this machine other than the default one covers
/// `address` (an address of its own, or of a network it reaches directly).
fn routed(address: &str) -> bool {
    let out = Command::new("ip")
        .args([
            "-o", "route", "show", "table", "all", "to", "match", address,
        ])
        .output()
        .expect("cannot run ip (iproute2)");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .any(|route| !route.starts_with("default") && !route.contains(" default "))
}

impl Host {
    fn new() -> Self {
        static NEXT: AtomicU32 = AtomicU32::new(0);
        let n = NEXT.fetch_add(1, Ordering::SeqCst);
        let tag = format!("{}{n}", std::process::id() % 100_000);
        // A /30 of 198.18.0.0/15, the block reserved for testing network
        // equipment (RFC 2544), which no real network routes: from the pid
        // and the counter, so parallel tests and test processes do not
        // share addresses, and skipping any /30 this machine routes already.
        let mut subnet = (std::process::id() * 8 + n) % (1 << 15);
        let addr = |subnet: u32, k: u32| {
            let a = subnet * 4 + k;
            format!(
                "198.{}.{}.{}",
                18 + ((a >> 16) & 1),
                (a >> 8) & 255,
                a & 255
            )
        };
        let mut tried = 0;
        while routed(&addr(subnet, 1)) || routed(&addr(subnet, 2)) {
            tried += 1;
            assert!(
                tried < 64,
                "every /30 tried in 198.18.0.0/15 is in use here"
            );
            subnet = (subnet + 1) % (1 << 15);
        }
        let addr = |k: u32| addr(subnet, k);
        let host = Self {
            netns: format!("fleet-t{tag}"),
            near: format!("vf{tag}a"),
            fleet_ip: addr(1),
            join_ip: addr(2),
        };
        let far = format!("vf{tag}b");
        let setup = || -> Result<(), String> {
            ip(&["netns", "add", &host.netns])?;
            ip(&[
                "link", "add", &host.near, "type", "veth", "peer", "name", &far,
            ])?;
            ip(&["link", "set", &far, "netns", &host.netns])?;
            ip(&[
                "addr",
                "add",
                &format!("{}/30", host.fleet_ip),
                "dev",
                &host.near,
            ])?;
            ip(&["link", "set", &host.near, "up"])?;
            let n = &host.netns;
            ip(&[
                "-n",
                n,
                "addr",
                "add",
                &format!("{}/30", host.join_ip),
                "dev",
                &far,
            ])?;
            ip(&["-n", n, "link", "set", &far, "up"])?;
            ip(&["-n", n, "link", "set", "lo", "up"])?;
            Ok(())
        };
        if let Err(e) = setup() {
            drop(host);
            panic!(
                "cannot make the joined host's network namespace (needs root and iproute2): {e}"
            );
        }
        host
    }

    /// Where the fleet listens.
    fn endpoint(&self) -> String {
        format!("tcp/{}:7447", self.fleet_ip)
    }

    /// Starts `fleet join <endpoint> <args>` on the joined host, in its own
    /// mount namespace with private /dev/shm and /tmp/iceoryx2. The pid is
    /// the join's: `ip netns exec`, `unshare` and `sh` each exec the next.
    fn join(&self, args: &[&str], dir: &std::path::Path, log: &str) -> Guard {
        let script = "mount -t tmpfs tmpfs /dev/shm && \
             if [ -d /tmp/iceoryx2 ]; then mount -t tmpfs tmpfs /tmp/iceoryx2; fi && \
             exec \"$0\" \"$@\"";
        let child = Command::new("ip")
            .args(["netns", "exec", &self.netns])
            .args(["unshare", "--mount", "--propagation", "private"])
            .args(["sh", "-c", script, FLEET, "join", &self.endpoint()])
            .args(args)
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(dir.join(format!("{log}.stdout"))).unwrap())
            .stderr(std::fs::File::create(dir.join(format!("{log}.stderr"))).unwrap())
            .env("RUST_LOG", "warn")
            .spawn()
            .expect("start fleet join in the joined host's namespaces");
        Guard(Some(child))
    }

    /// Takes the link down (both ends lose their carrier) or up again.
    fn set_link(&self, up: bool) {
        ip(&["link", "set", &self.near, if up { "up" } else { "down" }]).unwrap();
    }
}

impl Drop for Host {
    fn drop(&mut self) {
        // Deleting the namespace deletes its veth end, and with it the pair.
        let _ = ip(&["netns", "del", &self.netns]);
        let _ = ip(&["link", "del", &self.near]);
    }
}

fn log(dir: &std::path::Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_default()
}

/// `fleet run SCENARIO --remote REMOTE --listen ENDPOINT --no-plot EXTRA`
/// in the background, as the fleet's host.
fn start_remote_fleet(
    fleet: &str,
    scenario: &str,
    remote: &str,
    endpoint: &str,
    extra: &[&str],
    dir: &std::path::Path,
) -> Background {
    let mut args = vec!["--remote", remote, "--listen", endpoint, "--no-plot"];
    args.extend_from_slice(extra);
    start_named_fleet(fleet, scenario, &args, dir)
}

/// A loopback endpoint of this test's own: an address of 127.0.0.0/8
/// (all of which is loopback) from the pid and a counter, which no other
/// process binds, on a fixed port. Checked free by binding it: a wildcard
/// listener on that port elsewhere would clash.
fn loopback_endpoint() -> String {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let n = std::process::id() * 16 + NEXT.fetch_add(1, Ordering::SeqCst);
    let address = format!(
        "127.{}.{}.{}:7557",
        100 + (n >> 15) % 100,
        (n >> 7) & 255,
        (n & 127) * 2 + 1
    );
    std::net::TcpListener::bind(&address)
        .unwrap_or_else(|e| panic!("the test's loopback endpoint {address} is taken: {e}"));
    format!("tcp/{address}")
}

/// Waits for the run, then its join (whose output is `<join_log>.stdout`
/// and `.stderr` in `join_dir`), to end; both must succeed. The run's
/// report.
fn both_succeed(
    run: &mut Background,
    join: &mut Guard,
    join_dir: &std::path::Path,
    join_log: &str,
) -> shared::run_dir::Report {
    let status = run.guard.wait(Duration::from_secs(120));
    let join_status = join.wait(Duration::from_secs(30));
    let run_dir = run.out.parent().expect("the run's temp dir");
    let join_err = log(join_dir, &format!("{join_log}.stderr"));
    assert!(
        status.success(),
        "run: {status:?}, {}\n{:#?}\njoin: {join_err}",
        log(run_dir, "fleet.stderr"),
        run.report()
    );
    assert!(join_status.success(), "join: {join_err}");
    run.report()
}

/// paper-4 with robots 3 and 4 planned on the joined host: every robot
/// arrives without collision, and the trajectory is byte for byte the one
/// of the same run all on one host.
#[test]
fn joined_planners_give_the_local_trajectory() {
    let tmp = tempfile::tempdir().unwrap();
    let local_dir = tmp.path().join("local");
    std::fs::create_dir_all(&local_dir).unwrap();
    let local = run_fleet("remote-ref", "paper-4", &["--seed", "7"], &local_dir);
    assert!(local.status.success(), "{}", local.stderr);

    let host = Host::new();
    let fleet = fleet_name("remote-4");
    let endpoint = host.endpoint();
    let mut run = start_remote_fleet(
        &fleet,
        "paper-4",
        "hostb=3,4",
        &endpoint,
        &["--seed", "7"],
        tmp.path(),
    );
    let mut join = host.join(
        &["--fleet", &fleet, "--robots", "3,4", "--host", "hostb"],
        tmp.path(),
        "join",
    );
    let r = both_succeed(&mut run, &mut join, tmp.path(), "join");
    assert!(r.all_arrived, "{r:#?}");
    assert_eq!(r.collisions, 0);
    assert_eq!(r.plans_missing, 0, "{r:#?}");
    let remote_rows = std::fs::read_to_string(run.out.join("trajectory.csv")).unwrap();
    assert_eq!(remote_rows, local.trajectory(), "trajectories differ");
    // Latency by host: each host's own robots, each with plans every tick.
    let hosts: Vec<(&str, &[u32])> = r
        .latency_by_host
        .iter()
        .map(|h| (h.host.as_str(), &h.robots[..]))
        .collect();
    assert_eq!(
        hosts,
        vec![("local", &[0, 1, 2][..]), ("hostb", &[3, 4][..])]
    );
    for h in &r.latency_by_host {
        assert!(h.latency_us.round_trip.p50 > 0.0, "{h:?}");
    }
    let rows = shared::run_dir::RunDir::new(&run.out)
        .latency_by_host()
        .unwrap();
    assert!(
        rows.iter()
            .any(|row| row.host == "hostb" && row.latency.plans == 2),
        "{rows:?}"
    );
    assert!(local.report().latency_by_host.is_empty());
    assert_nothing_left(&fleet, &pids_of(&run.out));
}

/// The link cut for 3 s in a real-time run: the joined robots' planners are
/// lost within the session lease, their robots hold, the outages are in the
/// report with the ticks they were detected and ended, and once the network
/// is back every robot arrives without collision.
#[test]
fn a_cut_link_is_an_outage_that_ends_when_the_network_returns() {
    let tmp = tempfile::tempdir().unwrap();
    let host = Host::new();
    let fleet = fleet_name("remote-cut");
    let endpoint = host.endpoint();
    let mut run = start_remote_fleet(
        &fleet,
        "crowd-20",
        "3,4",
        &endpoint,
        &["--rate", "10"],
        tmp.path(),
    );
    let mut join = host.join(&["--fleet", &fleet, "--robots", "3,4"], tmp.path(), "join");
    run.wait_for_ticks(10);
    // The ticks the world had closed when the link went down and when it
    // came back (trajectory.csv may lag the world, never lead it).
    let closed_at_cut = last_tick(&run.out);
    host.set_link(false);
    let cut_at = Instant::now();
    std::thread::sleep(Duration::from_secs(3));
    let closed_at_return = last_tick(&run.out);
    host.set_link(true);
    eprintln!(
        "link down for {:?}, ticks {closed_at_cut} to {closed_at_return}",
        cut_at.elapsed()
    );
    let r = both_succeed(&mut run, &mut join, tmp.path(), "join");
    assert!(r.all_arrived, "{r:#?}");
    assert_eq!(r.collisions, 0);
    let mut lost: Vec<(u32, &str)> = r
        .planner_outages
        .iter()
        .map(|o| (o.robot, o.host.as_str()))
        .collect();
    lost.sort_unstable();
    // An unnamed --remote group is `joined-1` in the reports.
    assert_eq!(
        lost,
        vec![(3, "joined-1"), (4, "joined-1")],
        "{:#?}",
        r.planner_outages
    );
    for o in &r.planner_outages {
        let back = o.restarted_tick.expect("the outage ended");
        // Lost after the cut, back only once the link was.
        assert!(o.detected_tick >= closed_at_cut, "{o:?}");
        assert!(back > closed_at_return, "{o:?}");
    }
    // The fleet's own planners kept their ticks: the world did not fall
    // behind its schedule and close ticks before their plans could come
    // (it once did, and 29% of them were late). On a loaded machine a few
    // may miss one.
    let local = r.per_robot.iter().filter(|p| p.id != 3 && p.id != 4);
    let late: u64 = local.map(|p| p.plans_late).sum();
    assert!(
        late * 20 < r.ticks * 18,
        "{late} late plans of the local robots in {} ticks",
        r.ticks
    );
    assert_nothing_left(&fleet, &pids_of(&run.out));
}

/// `fleet join` killed with SIGKILL: its robots are lost at the next
/// deadline and the rest of the fleet goes on; a new join takes them back.
#[test]
fn a_killed_join_loses_its_robots_and_a_new_one_takes_them_back() {
    let tmp = tempfile::tempdir().unwrap();
    let host = Host::new();
    let fleet = fleet_name("remote-kill");
    let endpoint = host.endpoint();
    let mut run = start_remote_fleet(
        &fleet,
        "crowd-20",
        "5",
        &endpoint,
        &["--rate", "10"],
        tmp.path(),
    );
    let mut first = host.join(&["--fleet", &fleet, "--robots", "5"], tmp.path(), "join1");
    run.wait_for_ticks(10);
    kill(first.id(), libc::SIGKILL);
    first.wait(Duration::from_secs(10));
    std::thread::sleep(Duration::from_secs(1));
    let mut second = host.join(&["--fleet", &fleet, "--robots", "5"], tmp.path(), "join2");
    let r = both_succeed(&mut run, &mut second, tmp.path(), "join2");
    assert!(r.all_arrived, "{r:#?}");
    assert_eq!(r.collisions, 0);
    assert_eq!(r.planner_outages.len(), 1, "{:#?}", r.planner_outages);
    let o = &r.planner_outages[0];
    assert_eq!(o.robot, 5);
    assert!(o.restarted_tick.is_some(), "{o:?}");
    assert_nothing_left(&fleet, &pids_of(&run.out));
}

/// `fleet bench --remote K --join-netns NS`, as the README measures it: K
/// robots of each size on a joined host in another network namespace, with
/// latency by host and the link's floor.
#[test]
fn the_bench_measures_joined_planners_and_the_link_floor() {
    let tmp = tempfile::tempdir().unwrap();
    let host = Host::new();
    let json = tmp.path().join("bench.json");
    let endpoint = host.endpoint();
    let mut bench = start(
        &[
            "bench",
            "--robots",
            "3",
            "--remote",
            "2",
            "--ticks",
            "30",
            "--listen",
            &endpoint,
            "--join-netns",
            &host.netns,
            "--json",
            json.to_str().unwrap(),
        ],
        tmp.path(),
    );
    let status = bench.wait(Duration::from_secs(120));
    assert!(status.success(), "{}", log(tmp.path(), "fleet.stderr"));
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let row = &rows[0];
    assert_eq!(row["remote_robots"], 2);
    let hosts = row["round_trip_by_host"].as_array().unwrap();
    let names: Vec<&str> = hosts.iter().map(|h| h["host"].as_str().unwrap()).collect();
    assert_eq!(names, ["local", "joined"]);
    assert_eq!(hosts[1]["robots"], 2);
    assert!(hosts[1]["round_trip_us"]["p50"].as_f64().unwrap() > 0.0);
    assert!(row["link_floor_round_trip_us"]["p50"].as_f64().unwrap() > 0.0);
    assert_eq!(row["deadline_misses"], 0);
}

/// The README's try-it-on-one-machine line: a join on the fleet's machine,
/// over loopback, in an iceoryx2 domain of its own (`--local-fleet`). An
/// unnamed `--remote` group takes whatever host joins it.
#[test]
fn a_join_can_share_the_fleets_machine() {
    let tmp = tempfile::tempdir().unwrap();
    let endpoint = loopback_endpoint();
    let fleet = fleet_name("remote-here");
    let local = format!("{fleet}-b");
    let mut run = start_remote_fleet(&fleet, "paper-4", "3,4", &endpoint, &[], tmp.path());
    let join_dir = tmp.path().join("join");
    std::fs::create_dir_all(&join_dir).unwrap();
    let mut join = start(
        &[
            "join",
            &endpoint,
            "--fleet",
            &fleet,
            "--robots",
            "3,4",
            "--local-fleet",
            &local,
        ],
        &join_dir,
    );
    let r = both_succeed(&mut run, &mut join, &join_dir, "fleet");
    assert!(r.all_arrived && r.collisions == 0, "{r:#?}");
    let hosts: Vec<&str> = r.latency_by_host.iter().map(|h| h.host.as_str()).collect();
    assert_eq!(hosts, ["local", "joined-1"]);
    let said = log(&join_dir, "fleet.stdout");
    assert!(said.contains(&format!("fleet {fleet} ended")), "{said}");
    assert_nothing_left(&fleet, &pids_of(&run.out));
    assert_nothing_left(&local, &[]);
}

/// The pids `fleet join` printed: its link's and its planners'.
fn join_pids(stdout: &str) -> Vec<u32> {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("joining fleet"))
        .unwrap_or_else(|| panic!("join printed no pids: {stdout}"));
    let link = line
        .split("link pid ")
        .nth(1)
        .and_then(|rest| rest.split(',').next())
        .and_then(|pid| pid.trim().parse().ok())
        .expect("the link's pid");
    let planners = line.split("planner pids ").nth(1).expect("planner pids");
    std::iter::once(link)
        .chain(
            planners
                .split_whitespace()
                .filter_map(|p| p.split(':').nth(1)?.parse().ok()),
        )
        .collect()
}

fn wait_for_join_pids(dir: &std::path::Path, log_name: &str, count: usize) -> Vec<u32> {
    let until = Instant::now() + Duration::from_secs(30);
    loop {
        let text = log(dir, log_name);
        if text.lines().any(|l| l.starts_with("joining fleet")) {
            let pids = join_pids(&text);
            assert_eq!(pids.len(), count, "{text}");
            return pids;
        }
        assert!(Instant::now() < until, "join printed no pids");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A joined planner killed by hand, with `fleet join --restart-after 2`:
/// the world records the outage (lost and back, host named) and every robot
/// arrives. The restart is quick enough that the robot's presence on the
/// link may never lapse; the world still sees the new publisher of the
/// robot's plans (it failed with `planner_outages: []` before it did).
#[test]
fn a_joined_planner_killed_by_hand_is_restarted_by_its_join() {
    let tmp = tempfile::tempdir().unwrap();
    let host = Host::new();
    let fleet = fleet_name("remote-restart");
    let endpoint = host.endpoint();
    let mut run = start_remote_fleet(
        &fleet,
        "crowd-20",
        "b=6,7",
        &endpoint,
        &["--rate", "10"],
        tmp.path(),
    );
    let mut join = host.join(
        &[
            "--fleet",
            &fleet,
            "--robots",
            "6,7",
            "--host",
            "b",
            "--restart-after",
            "2",
        ],
        tmp.path(),
        "join",
    );
    let pids = wait_for_join_pids(tmp.path(), "join.stdout", 3);
    run.wait_for_ticks(8);
    kill(pids[1], libc::SIGKILL); // robot 6's planner
    let r = both_succeed(&mut run, &mut join, tmp.path(), "join");
    assert!(log(tmp.path(), "join.stdout").contains("planner 6 restarted"));
    assert!(r.all_arrived && r.collisions == 0, "{r:#?}");
    assert_eq!(r.planner_outages.len(), 1, "{:#?}", r.planner_outages);
    let o = &r.planner_outages[0];
    assert_eq!((o.robot, o.host.as_str()), (6, "b"));
    assert!(
        o.restarted_tick.is_some_and(|t| t > o.detected_tick),
        "{o:?}"
    );
    assert_nothing_left(&fleet, &pids_of(&run.out));
}

/// Ctrl-C to `fleet join`: it stops its link and planners and exits 130;
/// the fleet goes on without them and is stopped in turn.
#[test]
fn ctrl_c_stops_a_join_and_all_it_started() {
    let tmp = tempfile::tempdir().unwrap();
    let endpoint = loopback_endpoint();
    let fleet = fleet_name("remote-ctrlc");
    let local = format!("{fleet}-b");
    let mut run = start_remote_fleet(
        &fleet,
        "crowd-20",
        "5",
        &endpoint,
        &["--rate", "10"],
        tmp.path(),
    );
    let join_dir = tmp.path().join("join");
    std::fs::create_dir_all(&join_dir).unwrap();
    let mut join = start(
        &[
            "join",
            &endpoint,
            "--fleet",
            &fleet,
            "--robots",
            "5",
            "--local-fleet",
            &local,
        ],
        &join_dir,
    );
    let pids = wait_for_join_pids(&join_dir, "fleet.stdout", 2);
    run.wait_for_ticks(5);
    wait_for_signal_handler(join.id());
    kill(join.id(), libc::SIGINT);
    let status = join.wait(Duration::from_secs(10));
    assert_eq!(
        status.code(),
        Some(130),
        "{}",
        log(&join_dir, "fleet.stderr")
    );
    wait_all_dead(&pids, Duration::from_secs(5));
    assert_nothing_left(&local, &pids);
    run.wait_for_ticks(20);
    kill(run.guard.id(), libc::SIGINT);
    assert_eq!(run.guard.wait(Duration::from_secs(10)).code(), Some(130));
    let r = run.report();
    assert_eq!(r.planner_outages.len(), 1, "{:#?}", r.planner_outages);
    assert_eq!(r.planner_outages[0].robot, 5);
    assert_nothing_left(&fleet, &pids_of(&run.out));
}
