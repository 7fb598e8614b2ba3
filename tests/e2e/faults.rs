//! End-to-end fault injection: planners killed, hung, lying or late; the
//! world, the monitor or the launcher dying; Ctrl-C and SIGTERM.

use crate::common::*;
use shared::run_dir::{Outage, Outcome, PlannerStop, Report};
use std::process::Command;
use std::time::Duration;

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn positions_of(run: &Run, robot: u32) -> Vec<(u64, f64, f64)> {
    run.rows()
        .into_iter()
        .filter(|r| r.robot == robot)
        .map(|r| (r.tick, r.x, r.y))
        .collect()
}

fn arrived(r: &Report, robot: usize) -> bool {
    r.per_robot[robot].arrived_tick.is_some()
}

/// Two planners killed and restarted 3 ticks later: every robot still
/// arrives, nothing collides, and the report shows both outages.
#[test]
fn killed_and_restarted_planners_rejoin() {
    let dir = tmp();
    let run = run_fleet(
        "kill-restart",
        "paper-4",
        &["--kill", "2@3", "--kill", "4@5", "--restart-after", "3"],
        dir.path(),
    );
    let r = run.report();
    assert!(run.status.success(), "{r:#?}\n{}", run.stderr);
    let outage = |robot, killed_tick, restarted_tick| Outage {
        robot,
        host: "local".into(),
        killed_tick,
        detected_tick: killed_tick,
        restarted_tick: Some(restarted_tick),
    };
    assert_eq!(r.planner_outages, vec![outage(2, 3, 6), outage(4, 5, 8)]);
    assert_eq!(r.collisions, 0);
}

/// Without restarts a killed planner's robot holds where it was; the others
/// arrive around it without touching it, and the run fails (exit 1).
#[test]
fn killed_planner_without_restart_holds() {
    let dir = tmp();
    let run = run_fleet(
        "kill-hold",
        "paper-4",
        &["--kill", "1@2", "--deadline-ms", "300", "--max-ticks", "20"],
        dir.path(),
    );
    let r = run.report();
    assert_eq!(run.status.code(), Some(1), "{r:#?}");
    assert_eq!(r.planner_outages[0].robot, 1);
    assert_eq!(r.planner_outages[0].restarted_tick, None);
    assert!(!arrived(&r, 1));
    for robot in [0, 2, 3, 4] {
        assert!(arrived(&r, robot), "robot {robot}: {r:#?}");
    }
    assert_eq!(r.collisions, 0);
    let held: Vec<_> = positions_of(&run, 1)
        .into_iter()
        .filter(|p| p.0 >= 2)
        .collect();
    assert!(held.len() > 5);
    assert!(
        held.iter().all(|p| p.1 == held[0].1 && p.2 == held[0].2),
        "robot 1 moved after its planner died"
    );
}

/// Six of twenty planners (30%) killed at random ticks and restarted: zero
/// collisions and every robot arrives.
#[test]
fn thirty_percent_random_kills_with_restarts() {
    let dir = tmp();
    let run = run_fleet(
        "kill-random",
        "crowd-20",
        &[
            "--kill-random",
            "6",
            "--restart-after",
            "3",
            "--deadline-ms",
            "300",
        ],
        dir.path(),
    );
    let r = run.report();
    assert!(run.status.success(), "{r:#?}\n{}", run.stderr);
    assert_eq!(r.planner_outages.len(), 6, "{r:#?}");
    assert!(r.planner_outages.iter().all(|o| o.restarted_tick.is_some()));
    assert_eq!(r.collisions, 0);
}

/// Same seed and same kill schedule, twice: identical trajectories.
#[test]
fn kill_schedules_are_reproducible() {
    let (a, b) = (tmp(), tmp());
    let args = ["--kill", "0@2", "--kill", "3@4", "--restart-after", "2"];
    let first = run_fleet("kill-det-a", "paper-4", &args, a.path());
    let second = run_fleet("kill-det-b", "paper-4", &args, b.path());
    assert!(first.status.success() && second.status.success());
    assert_eq!(first.trajectory(), second.trajectory());
}

/// A planner that crashes after 3 ticks is detected within the tick (the
/// deadline runs out) and reported as an outage.
#[test]
fn crashing_planner_is_detected_within_one_tick() {
    let dir = tmp();
    let run = run_fleet(
        "crash",
        "paper-4",
        &[
            "--planner-fault",
            "1:crash-at=3",
            "--deadline-ms",
            "300",
            "--max-ticks",
            "30",
        ],
        dir.path(),
    );
    let r = run.report();
    let outage = &r.planner_outages[0];
    assert_eq!(outage.robot, 1, "{r:#?}");
    assert_eq!(outage.detected_tick, 3);
    assert_eq!(r.collisions, 0);
    assert_eq!(run.status.code(), Some(1), "robot 1 cannot arrive");
}

/// A planner that hangs is never waited for longer than the deadline: its
/// robot holds each tick, the run reaches its end, the others arrive.
#[test]
fn hanging_planner_costs_one_deadline_per_tick() {
    let dir = tmp();
    let run = run_fleet(
        "hang",
        "paper-4",
        &[
            "--planner-fault",
            "1:hang",
            "--deadline-ms",
            "100",
            "--max-ticks",
            "25",
        ],
        dir.path(),
    );
    let r = run.report();
    assert_eq!(r.ticks, 25, "{r:#?}");
    // Robot 1's every tick; on a loaded machine other planners may miss a
    // 100 ms deadline too, which is theirs and not what this test is for.
    assert_eq!(r.per_robot[1].plans_missing, 25, "{r:#?}");
    assert!(r.planner_outages.is_empty(), "a live planner is not lost");
    assert!(!arrived(&r, 1));
    let p = positions_of(&run, 1);
    assert!(p.iter().all(|q| q.1 == p[0].1 && q.2 == p[0].2));
    assert_eq!(r.collisions, 0);
}

/// Robots 0, 1 and 2 of paper-4 get planners that send malformed plans
/// of the kinds `faults` names, through the real transport, every tick:
/// the world rejects every one and counts it against its robot, none of
/// the three moves, and the other two arrive around them.
fn malformed_plans_are_rejected_and_counted(test: &str, faults: [&str; 3]) {
    let dir = tmp();
    let faults: Vec<String> = faults
        .iter()
        .enumerate()
        .map(|(robot, kind)| format!("{robot}:{kind}"))
        .collect();
    let mut args: Vec<&str> = faults
        .iter()
        .flat_map(|f| ["--planner-fault", f.as_str()])
        .collect();
    args.extend([
        "--max-ticks",
        "20",
        // A tick waits for a good plan from each of the three until
        // its deadline: short ones keep the test short.
        "--deadline-ms",
        "200",
    ]);
    let run = run_fleet(test, "paper-4", &args, dir.path());
    let r = run.report();
    assert_eq!(r.ticks, 20, "{r:#?}");
    for (robot, fault) in faults.iter().enumerate() {
        let mine = &r.per_robot[robot];
        // No plan of theirs is ever taken, and each is counted: one a tick,
        // unless a loaded machine made the planner skip a tick now and then.
        assert_eq!(mine.plans_missing, r.ticks, "{fault}: {r:#?}");
        assert!(mine.plans_rejected >= r.ticks / 2, "{fault}: {r:#?}");
        let p = positions_of(&run, robot as u32);
        assert!(
            p.iter().all(|q| q.1 == p[0].1 && q.2 == p[0].2),
            "robot {robot} ({fault}) moved on a rejected plan"
        );
    }
    assert!(arrived(&r, 3) && arrived(&r, 4), "{r:#?}");
    assert_eq!(r.collisions, 0);
    assert_eq!(run.status.code(), Some(1), "three robots cannot arrive");
}

/// NaN targets, targets beyond the step radius, and plans in another
/// robot's name are all rejected and counted; those robots hold.
#[test]
fn garbage_plans_are_rejected_and_counted() {
    malformed_plans_are_rejected_and_counted("garbage", ["nan", "far", "wrong-id"]);
}

/// Plans with a good target but for another tick, with an infinite g
/// and a NaN g2, or with a negative g3 (every term is a distance or a
/// penalty) are all rejected and counted; those robots hold.
#[test]
fn plans_with_a_wrong_tick_or_bad_terms_are_rejected_and_counted() {
    malformed_plans_are_rejected_and_counted(
        "malformed",
        ["wrong-tick", "non-finite-terms", "negative-term"],
    );
}

/// A plan that arrives after its tick closed is refused as late.
#[test]
fn late_plans_are_refused() {
    let dir = tmp();
    let run = run_fleet(
        "late",
        "paper-4",
        &[
            "--planner-fault",
            "1:late-ms=250",
            "--deadline-ms",
            "100",
            "--max-ticks",
            "12",
        ],
        dir.path(),
    );
    let r = run.report();
    // It sleeps 250 ms per plan, so it answers every second or third tick
    // of 100 ms, always after that tick closed: every plan it sends is late.
    let slow = &r.per_robot[1];
    assert!(slow.plans_late >= 3, "{r:#?}");
    assert_eq!(slow.plans_late, slow.plans_rejected, "{r:#?}");
    assert_eq!(slow.plans_missing, 12, "{r:#?}");
    let p = positions_of(&run, 1);
    assert!(p.iter().all(|q| q.1 == p[0].1 && q.2 == p[0].2));
}

/// `kill -9` of a planner by hand is noticed like a scheduled kill, a
/// second planner for a robot that has one is refused with a clear error,
/// and a planner started by hand for the lost robot rejoins.
#[test]
fn hand_kill_refusal_and_hand_restart() {
    let dir = tmp();
    let mut bg = start_fleet("hand", "crowd-20", &["--rate", "8"], dir.path());
    let pids = bg.wait_for_pids();
    // A tick planned by every robot: robot 0's planner is live.
    bg.wait_for_ticks(2);

    let second = Command::new(FLEET)
        .args(["planner", "--fleet", &bg.fleet, "--robot", "0"])
        .output()
        .unwrap();
    assert_eq!(second.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&second.stderr).contains("already has a live planner"),
        "{}",
        String::from_utf8_lossy(&second.stderr)
    );

    kill(pids.planners[&0], libc::SIGKILL);
    wait_all_dead(&[pids.planners[&0]], Duration::from_secs(30));
    let mut by_hand = start_planner_by_hand(&bg.fleet, 0, &dir.path().join("hand.log"));
    let status = bg.guard.wait(Duration::from_secs(60));
    let by_hand_status = by_hand.wait(Duration::from_secs(5));
    let r = bg.report();
    assert!(status.success(), "{r:#?}");
    assert!(
        by_hand_status.success(),
        "the planner started by hand ends well with its fleet: {by_hand_status:?}"
    );
    let outage = &r.planner_outages[0];
    assert_eq!(outage.robot, 0, "{r:#?}");
    assert!(outage.restarted_tick.is_some());
    assert!(arrived(&r, 0));
    assert_nothing_left(&bg.fleet, &pids_of(&bg.out));
}

/// `kill -9` of a planner by hand in a real-time run with
/// `--restart-after TICKS`, the README's walkthrough: the launcher starts
/// a successor within a tick or two, which cleans up its predecessor's
/// node before the world's dead-node check can see it, so the world must
/// tell the death from the change of the plan's publisher. The outage is
/// in report.json with its ticks, in order, and the run still ends well.
fn hand_kill_with_restart_is_an_outage(test: &str, after: &str) {
    let dir = tmp();
    let extra = ["--rate", "8", "--restart-after", after];
    let bg = start_fleet(test, "crowd-20", &extra, dir.path());
    let pids = bg.wait_for_pids();
    bg.wait_for_ticks(8);
    kill(pids.planners[&5], libc::SIGKILL);
    let mut bg = bg;
    let status = bg.guard.wait(Duration::from_secs(60));
    let r = bg.report();
    assert!(status.success(), "{r:#?}");
    assert_eq!(r.planner_outages.len(), 1, "{:#?}", r.planner_outages);
    let o = &r.planner_outages[0];
    assert_eq!(o.robot, 5);
    let back = o.restarted_tick.expect("restarted");
    assert!(
        (8..=back).contains(&o.killed_tick)
            && o.killed_tick <= o.detected_tick
            && o.detected_tick < back,
        "{o:#?}"
    );
    let restarted = pids_of(&bg.out);
    assert!(
        !restarted.contains(&pids.planners[&5]),
        "a new planner for robot 5"
    );
    assert!(r.all_arrived && r.collisions == 0, "{r:#?}");
    assert_nothing_left(&bg.fleet, &restarted);
}

#[test]
fn hand_kill_restarted_after_two_ticks_is_an_outage() {
    hand_kill_with_restart_is_an_outage("hand-restart-2", "2");
}

/// The quickest restart: the successor may plan the very next tick, with
/// no plan missing at all.
#[test]
fn hand_kill_restarted_after_one_tick_is_an_outage() {
    hand_kill_with_restart_is_an_outage("hand-restart-1", "1");
}

/// `--stop 3@10:5` and `--slow 2:300` on crowd-20 in lockstep, the issue's
/// case: robot 3's planner is SIGSTOPped for ticks 10 to 14, so its robot
/// holds (not lost: the process lives), and is taken back when it answers
/// at tick 15; its first answer, to tick 14, is late. Robot 2's planner
/// answers 300 ms late, inside lockstep's deadline: the fleet waits for it.
/// Every robot arrives, nothing collides, and both faults are in the
/// report per robot.
#[test]
fn a_stopped_and_a_slow_planner_in_lockstep() {
    let dir = tmp();
    // Every tick waits for the slow planner: 100 ms, well inside the
    // deadline, keeps the run short.
    let extra = ["--stop", "3@10:5", "--slow", "2:100"];
    let run = run_fleet("stop-slow", "crowd-20", &extra, dir.path());
    let r = run.report();
    assert!(run.status.success(), "{r:#?}\n{}", run.stderr);
    assert!(r.all_arrived && r.collisions == 0, "{r:#?}");
    assert_eq!(
        r.planner_stops,
        vec![PlannerStop {
            robot: 3,
            stopped_tick: 10,
            continued_tick: Some(15),
            answered_tick: Some(15),
        }]
    );
    assert!(
        r.planner_outages.is_empty(),
        "a stopped planner is not lost"
    );
    let (slow, stopped) = (&r.per_robot[2], &r.per_robot[3]);
    assert_eq!(
        (
            stopped.plans_missing,
            stopped.plans_late,
            stopped.stopped_ticks
        ),
        (5, 1, 5),
        "{stopped:#?}"
    );
    assert!(slow.round_trip_mean_us >= 100_000.0, "{slow:#?}");
    assert_eq!((slow.plans_missing, slow.plans_rejected), (0, 0));
    for other in r.per_robot.iter().filter(|p| p.id != 2 && p.id != 3) {
        assert_eq!((other.plans_missing, other.plans_rejected), (0, 0));
        // Faster than the slow one: the tick waited for it, they did not.
        assert!(other.round_trip_mean_us < 100_000.0, "{other:#?}");
    }
    let held: Vec<_> = positions_of(&run, 3)
        .into_iter()
        .filter(|p| (10..=15).contains(&p.0))
        .map(|p| (p.1, p.2))
        .collect();
    assert!(held.windows(2).all(|w| w[0] == w[1]), "{held:?}");
}

/// The same faults in real time at 10 Hz: robot 3 holds while stopped and
/// is taken back (it moves again); robot 2's plans, 300 ms late, are all
/// after their 100 ms tick and are refused and counted, so it never moves;
/// nothing collides. (How far the others get in 80 ticks depends on how
/// many of their plans make the tick on a loaded machine: not checked.)
#[test]
fn a_stopped_and_a_slow_planner_in_real_time() {
    let dir = tmp();
    let extra = [
        "--rate",
        "10",
        "--stop",
        "3@10:5",
        "--slow",
        "2:300",
        "--max-ticks",
        "80",
    ];
    let run = run_fleet("stop-slow-rt", "crowd-20", &extra, dir.path());
    let r = run.report();
    assert_eq!(run.status.code(), Some(1), "robot 2 cannot arrive");
    assert_eq!(r.collisions, 0, "{r:#?}");
    let stop = &r.planner_stops[..];
    assert!(
        matches!(stop, [PlannerStop { robot: 3, stopped_tick: 10, continued_tick: Some(15), answered_tick: Some(a) }] if *a >= 15),
        "{stop:#?}"
    );
    let (slow, stopped) = (&r.per_robot[2], &r.per_robot[3]);
    assert!(
        stopped.plans_missing >= 5 && stopped.stopped_ticks == 5,
        "{stopped:#?}"
    );
    let Some(answered) = stop[0].answered_tick else {
        unreachable!("matched above")
    };
    let after: Vec<_> = positions_of(&run, 3)
        .into_iter()
        .filter(|p| p.0 >= answered)
        .map(|p| (p.1, p.2))
        .collect();
    assert!(
        after.windows(2).any(|w| w[0] != w[1]),
        "robot 3 moves once taken back: {after:?}"
    );
    assert_eq!(slow.path_length, 0.0, "no plan of robot 2 was accepted");
    assert_eq!(slow.plans_missing, r.ticks);
    // One plan per 300 ms, each late: about one every third tick.
    assert!(slow.plans_late >= r.ticks / 4, "{slow:#?}");
    assert_eq!(slow.plans_late, slow.plans_rejected);
    assert!(r.per_robot[2].arrived_tick.is_none(), "{r:#?}");
}

/// A stop in lockstep is reproducible: the world waits for the continued
/// planner's late answer before it publishes the next tick, so the
/// planner's history is the same in every run.
#[test]
fn stop_schedules_are_reproducible() {
    let (dir_a, dir_b) = (tmp(), tmp());
    let extra = ["--stop", "2@3:3", "--stop", "4@1:2", "--deadline-ms", "200"];
    let a = run_fleet("stop-repro-a", "paper-4", &extra, dir_a.path());
    let b = run_fleet("stop-repro-b", "paper-4", &extra, dir_b.path());
    assert!(a.status.success(), "{}", a.stderr);
    assert_eq!(a.trajectory(), b.trajectory());
    let r = a.report();
    assert_eq!(r.planner_stops.len(), 2, "{:#?}", r.planner_stops);
    assert_eq!(r.per_robot[2].stopped_ticks, 3);
    assert_eq!(r.per_robot[4].stopped_ticks, 2);
}

/// `--chaos RATE --restart-after 2` on crowd-20: the kills fall where the
/// seeded schedule says, each on a robot still on its way is an outage
/// dated exactly (killed and detected at its tick, back two ticks later),
/// a kill of an arrived robot's planner changes nothing, and nothing
/// collides. In lockstep every robot arrives; in real time how far a robot
/// gets depends on how many of its plans make their tick on a loaded
/// machine, so there the exit code is only checked to match the report.
/// Returns trajectory.csv.
fn chaos_on_crowd_20(test: &str, extra: &[&str], realtime: bool) -> String {
    let dir = tmp();
    let mut args = vec!["--chaos", "20", "--restart-after", "2"];
    args.extend_from_slice(extra);
    let run = run_fleet(test, "crowd-20", &args, dir.path());
    let r = run.report();
    assert_eq!(r.collisions, 0, "{r:#?}");
    if realtime {
        let verdict = if r.passed() { 0 } else { 1 };
        assert_eq!(run.status.code(), Some(verdict), "{r:#?}\n{}", run.stderr);
    } else {
        assert!(run.status.success(), "{r:#?}\n{}", run.stderr);
        assert!(r.all_arrived, "{r:#?}");
    }
    let scenario = shared::scenario::Scenario::load("crowd-20").unwrap();
    let kills = shared::faults::chaos_kills(scenario.seed, 20, 20.0, scenario.world.max_ticks, 3);
    let expected: Vec<Outage> = kills
        .iter()
        .filter(|k| k.tick <= r.ticks)
        .filter(|k| {
            r.per_robot[k.robot as usize]
                .arrived_tick
                .is_none_or(|t| t > k.tick)
        })
        .map(|k| Outage {
            robot: k.robot,
            host: "local".into(),
            killed_tick: k.tick,
            detected_tick: k.tick,
            restarted_tick: Some(k.tick + 2),
        })
        .collect();
    assert!(expected.len() >= 3, "the schedule kills a few: {kills:?}");
    assert_eq!(r.planner_outages, expected);
    run.trajectory()
}

#[test]
fn chaos_in_lockstep_is_reproducible() {
    let a = chaos_on_crowd_20("chaos-a", &[], false);
    let b = chaos_on_crowd_20("chaos-b", &[], false);
    assert_eq!(a, b);
}

#[test]
fn chaos_in_real_time() {
    chaos_on_crowd_20("chaos-rt", &["--rate", "10"], true);
}

/// If the world of a `fleet run` dies, the whole fleet ends (exit 1), what
/// it published is on disk, and a fleet of the same name starts again
/// afterwards.
#[test]
fn world_death_ends_planners_and_monitor() {
    let dir = tmp();
    let mut bg = start_fleet("world-dies", "crowd-20", &["--rate", "5"], dir.path());
    let pids = bg.wait_for_pids();
    // It has published ticks, and recorded them.
    bg.wait_for_ticks(2);
    let mut others: Vec<u32> = pids.planners.values().copied().collect();
    others.push(pids.monitor);
    kill(pids.world, libc::SIGKILL);
    // They notice by themselves (see the test without a launcher below);
    // the launcher stops what is left once the monitor has reported.
    wait_all_dead(&others, Duration::from_secs(5));
    assert_eq!(bg.guard.wait(Duration::from_secs(10)).code(), Some(1));
    assert_world_loss_is_on_disk(&bg);
    let again = tmp();
    let fleet = bg.fleet.clone();
    let out = again.path().join("run");
    let mut g = start(
        &[
            "run",
            "paper-1",
            "--out",
            out.to_str().unwrap(),
            "--fleet",
            &fleet,
            "--quiet",
        ],
        again.path(),
    );
    assert!(
        g.wait(Duration::from_secs(60)).success(),
        "same fleet name after a crash"
    );
    assert_nothing_left(&fleet, &pids_of(&out));
}

/// After a `kill -9` of the world, what it published is on disk and
/// whole: trajectory.csv holds every tick up to the one it was collecting
/// (whole ticks, no torn row), latency.csv parses, and report.json says
/// what the monitor saw and that the world was lost.
fn assert_world_loss_is_on_disk(bg: &Background) {
    let r = bg.report();
    assert_eq!(r.outcome, Outcome::WorldLost, "{r:#?}");
    let last = assert_whole_ticks(&rows_of(&bg.out), 20);
    assert!(
        last + 1 >= r.ticks && last <= r.ticks,
        "trajectory ends at tick {last}, the monitor saw {}",
        r.ticks
    );
    let latency = shared::run_dir::RunDir::new(&bg.out).latency().unwrap();
    assert!(latency.iter().all(|row| row.tick < r.ticks));
}

/// `kill -9` of the world at several ticks: each time the files are whole
/// up to the kill.
#[test]
fn the_world_killed_at_any_tick_leaves_whole_files() {
    for tick in [1, 7, 16] {
        let dir = tmp();
        let mut bg = start_fleet(
            &format!("world-kill-{tick}"),
            "crowd-20",
            &["--rate", "20"],
            dir.path(),
        );
        let pids = bg.wait_for_pids();
        bg.wait_for_ticks(tick);
        kill(pids.world, libc::SIGKILL);
        assert_eq!(bg.guard.wait(Duration::from_secs(20)).code(), Some(1));
        assert_world_loss_is_on_disk(&bg);
        assert_nothing_left(&bg.fleet, &pids.all());
    }
}

/// If the monitor dies, the fleet carries on to the end without a
/// verdict (exit 1); report.json is the monitor's last, marked
/// monitor-lost, and latency.csv is whole.
#[test]
fn monitor_death_does_not_stop_the_fleet() {
    let dir = tmp();
    let mut bg = start_fleet("monitor-dies", "crowd-20", &["--rate", "20"], dir.path());
    let pids = bg.wait_for_pids();
    // Kill it once it has brought report.json up to date with what it saw.
    let until = std::time::Instant::now() + Duration::from_secs(30);
    while shared::run_dir::RunDir::new(&bg.out)
        .report()
        .map_or(true, |r| r.outcome != Outcome::Running || r.ticks < 5)
    {
        assert!(
            std::time::Instant::now() < until,
            "no checkpoint of report.json"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    kill(pids.monitor, libc::SIGKILL);
    let status = bg.guard.wait(Duration::from_secs(60));
    assert_eq!(status.code(), Some(1), "no verdict without a monitor");
    let stderr = std::fs::read_to_string(dir.path().join("fleet.stderr")).unwrap();
    assert!(stderr.contains("the monitor died"), "{stderr}");
    let r = bg.report();
    assert_eq!(r.outcome, Outcome::MonitorLost, "{r:#?}");
    assert!(r.ticks >= 5 && r.robots == 20, "what it saw: {r:#?}");
    let last = assert_whole_ticks(&rows_of(&bg.out), 20);
    assert!(last > r.ticks, "the world ran on to tick {last}");
    shared::run_dir::RunDir::new(&bg.out).latency().unwrap();
    assert_nothing_left(&bg.fleet, &pids_of(&bg.out));
}

/// SIGKILL to the launcher takes its children with it.
#[test]
fn launcher_death_leaves_no_orphan() {
    let dir = tmp();
    let mut bg = start_fleet("launcher-dies", "crowd-20", &["--rate", "5"], dir.path());
    bg.wait_for_pids();
    // The fleet runs: every child started and the world ticks.
    bg.wait_for_ticks(1);
    kill(bg.guard.id(), libc::SIGKILL);
    bg.guard.wait(Duration::from_secs(5));
    wait_all_dead(&pids_of(&bg.out), Duration::from_secs(3));
    // The same fleet name starts and cleans up after it.
    let again = tmp();
    let out = again.path().join("run");
    let mut g = start(
        &[
            "run",
            "paper-1",
            "--out",
            out.to_str().unwrap(),
            "--fleet",
            &bg.fleet,
            "--quiet",
        ],
        again.path(),
    );
    assert!(g.wait(Duration::from_secs(60)).success());
    assert_nothing_left(&bg.fleet, &pids_of(&out));
}

/// How long a signalled process and the processes it took with it may
/// take to be gone. The processes themselves need tens of milliseconds
/// (the test prints what it measured); the limit is for a machine busy
/// with the rest of the suite.
const STOP_LIMIT: Duration = Duration::from_secs(5);

/// Sends `signal` to `guard`'s process and waits until it and every one
/// of `pids` are gone. Returns its exit code and the time that took.
fn stop(guard: &mut Guard, signal: i32, pids: &[u32], what: &str) -> (Option<i32>, Duration) {
    let started = std::time::Instant::now();
    kill(guard.id(), signal);
    let status = guard.wait(STOP_LIMIT);
    wait_all_dead(pids, STOP_LIMIT.saturating_sub(started.elapsed()));
    let took = started.elapsed();
    eprintln!(
        "{what}: stopped by signal {signal} in {} ms",
        took.as_millis()
    );
    (status.code(), took)
}

/// A signal to a running crowd: right after every process is spawned
/// (`ticks` None), while planners and the monitor wait for the world and
/// the world for them, or once the fleet has reached tick `ticks`. Every
/// process ends at once (the launcher once took 2.6 s during start-up,
/// waiting for a monitor that waited for a world already gone), the exit
/// code says which signal, the report says the run was aborted, the
/// trajectory is whole and repeats no tick, nothing is left behind.
fn stopped_by(signal: i32, code: i32, test: &str, ticks: Option<u64>) {
    let dir = tmp();
    let mut bg = start_fleet(test, "crowd-20", &["--rate", "5"], dir.path());
    bg.wait_for_pids();
    if let Some(ticks) = ticks {
        bg.wait_for_ticks(ticks);
        // Mid-run the fleet's files are there: "nothing left" below is
        // the lookup finding none of them any more.
        wait_for_fleet_files(&bg.fleet);
    }
    let pids = pids_of(&bg.out);
    let stage = if ticks.is_some() {
        "a fleet mid-run"
    } else {
        "a fleet starting up"
    };
    let (status, _) = stop(&mut bg.guard, signal, &pids, stage);
    assert_eq!(status, Some(code));
    let r = bg.report();
    assert_eq!(r.outcome, Outcome::Aborted, "{r:#?}");
    let run = shared::run_dir::RunDir::new(&bg.out);
    if let Some(ticks) = ticks {
        let rows = rows_of(&bg.out);
        assert!(r.ticks >= ticks, "{r:#?}");
        let last = assert_whole_ticks(&rows, 20);
        // The world records the tick it stops in; a signal between a step
        // and the next publish makes that one tick past what the monitor,
        // stopped at the same moment, saw.
        assert!(
            last == r.ticks || last == r.ticks + 1,
            "{last} against {}",
            r.ticks
        );
    } else if run.file(shared::run_dir::TRAJECTORY).exists() {
        // A world stopped before it got going wrote none; one that got
        // further wrote whole ticks, if any.
        let rows = rows_of(&bg.out);
        if !rows.is_empty() {
            assert_whole_ticks(&rows, 20);
        }
    }
    assert_nothing_left(&bg.fleet, &pids);
}

#[test]
fn ctrl_c_shuts_down_cleanly() {
    stopped_by(libc::SIGINT, 130, "sigint", Some(3));
}

#[test]
fn sigterm_shuts_down_cleanly() {
    stopped_by(libc::SIGTERM, 143, "sigterm", Some(3));
}

#[test]
fn ctrl_c_right_after_launch_leaves_nothing() {
    stopped_by(libc::SIGINT, 130, "sigint-start", None);
}

#[test]
fn sigterm_right_after_launch_leaves_nothing() {
    stopped_by(libc::SIGTERM, 143, "sigterm-start", None);
}

/// Processes started by hand that wait for what never comes (planners
/// and a monitor without a world, a world without planners) stop at once
/// on SIGINT or SIGTERM with that signal's exit code; the monitor still
/// writes a report, of nothing, saying the run was aborted.
#[test]
fn processes_waiting_for_each_other_stop_at_once() {
    let dir = tmp();
    let fleet = fleet_name("waiting");
    let out = dir.path().to_str().unwrap();
    let mut planners: Vec<Guard> = (0..3)
        .map(|i| {
            start_role(
                env!("CARGO_BIN_EXE_planner"),
                &["--fleet", &fleet, "--robot", &i.to_string()],
            )
        })
        .collect();
    let mut monitor = start_role(
        env!("CARGO_BIN_EXE_monitor"),
        &["--fleet", &fleet, "--out", out],
    );
    let lonely = fleet_name("lonely");
    let mut world = start_role(
        env!("CARGO_BIN_EXE_world"),
        &["--fleet", &lonely, "--scenario", "paper-4"],
    );
    // Every one of them waiting, its handler in place: processes started by
    // hand do not start with the signals blocked as the launcher's do.
    for p in planners.iter().chain([&monitor, &world]) {
        wait_for_signal_handler(p.id());
    }
    // While they wait, their nodes (and the world's services) are there
    // for the lookup of what is left to find.
    wait_for_fleet_files(&fleet);
    wait_for_fleet_files(&lonely);
    std::thread::sleep(Duration::from_millis(100));
    for (k, p) in planners.iter_mut().enumerate() {
        let (signal, code) = if k % 2 == 0 {
            (libc::SIGINT, 130)
        } else {
            (libc::SIGTERM, 143)
        };
        assert_eq!(
            stop(p, signal, &[], "a planner waiting for its world").0,
            Some(code)
        );
    }
    assert_eq!(
        stop(
            &mut monitor,
            libc::SIGINT,
            &[],
            "a monitor waiting for its world"
        )
        .0,
        Some(130)
    );
    assert_eq!(report_of(dir.path(), "").outcome, Outcome::Aborted);
    assert_eq!(
        stop(
            &mut world,
            libc::SIGTERM,
            &[],
            "a world waiting for its planners"
        )
        .0,
        Some(143)
    );
    for name in [&fleet, &lonely] {
        // Clean exits leave iceoryx2's management file only.
        assert_only_management_file_left(name);
        runtime::lifecycle::reset_stale_fleet(&shared::FleetName::new(name).unwrap()).unwrap();
        assert_nothing_left(name, &[]);
    }
}

/// SIGTERM to the world alone: it publishes its last state as aborted
/// and exits 143, and its planners, started by hand, leave with the
/// interrupted code (130), not 0: the run did not finish.
#[test]
fn planners_of_an_aborted_world_exit_interrupted() {
    let dir = tmp();
    let fleet = fleet_name("aborted");
    let out = dir.path().to_str().unwrap();
    let mut world = start_role(
        env!("CARGO_BIN_EXE_world"),
        &[
            "--fleet",
            &fleet,
            "--scenario",
            "paper-4",
            "--rate",
            "5",
            "--out",
            out,
        ],
    );
    let mut planners: Vec<Guard> = (0..5)
        .map(|i| {
            start_role(
                env!("CARGO_BIN_EXE_planner"),
                &["--fleet", &fleet, "--robot", &i.to_string()],
            )
        })
        .collect();
    wait_for_ticks(dir.path(), 1);
    kill(world.id(), libc::SIGTERM);
    assert_eq!(world.wait(STOP_LIMIT).code(), Some(143));
    for p in &mut planners {
        assert_eq!(p.wait(STOP_LIMIT).code(), Some(130));
    }
    runtime::lifecycle::reset_stale_fleet(&shared::FleetName::new(&fleet).unwrap()).unwrap();
    assert_nothing_left(&fleet, &[]);
}

/// `kill -9` of a world started by hand, with no launcher to stop the
/// rest: its planners and monitor notice by themselves (they look about
/// every 400 ms) and leave, the planners with exit 1, the monitor with a
/// report of what it saw, outcome world-lost.
#[test]
fn planners_and_monitor_notice_a_dead_world_by_themselves() {
    let dir = tmp();
    let fleet = fleet_name("orphans");
    let out = dir.path().to_str().unwrap();
    let mut world = start_role(
        env!("CARGO_BIN_EXE_world"),
        &[
            "--fleet",
            &fleet,
            "--scenario",
            "paper-4",
            "--rate",
            "5",
            "--out",
            out,
            "--expect-monitor",
        ],
    );
    let mut monitor = start_role(
        env!("CARGO_BIN_EXE_monitor"),
        &["--fleet", &fleet, "--out", out],
    );
    let mut planners: Vec<Guard> = (0..5)
        .map(|i| {
            start_role(
                env!("CARGO_BIN_EXE_planner"),
                &["--fleet", &fleet, "--robot", &i.to_string()],
            )
        })
        .collect();
    wait_for_ticks(dir.path(), 1);
    kill(world.id(), libc::SIGKILL);
    world.wait(STOP_LIMIT);
    let started = std::time::Instant::now();
    for p in &mut planners {
        assert_eq!(p.wait(STOP_LIMIT).code(), Some(1));
    }
    assert_eq!(monitor.wait(STOP_LIMIT).code(), Some(1));
    eprintln!(
        "planners and monitor left {} ms after the world died",
        started.elapsed().as_millis()
    );
    assert_eq!(report_of(dir.path(), "").outcome, Outcome::WorldLost);
    runtime::lifecycle::reset_stale_fleet(&shared::FleetName::new(&fleet).unwrap()).unwrap();
    assert_nothing_left(&fleet, &[]);
}

/// Twenty rounds of "start a fleet, kill -9 every process" leave nothing
/// that blocks the next run, and nothing at all once a run ends normally.
#[test]
fn twenty_rounds_of_kill_minus_nine() {
    let dir = tmp();
    let fleet = fleet_name("kill9");
    let mut after_first = None;
    for round in 0..20 {
        let out = dir.path().join(format!("r{round}"));
        std::fs::create_dir_all(&out).unwrap();
        let mut g = start(
            &[
                "run",
                "paper-4",
                "--out",
                out.to_str().unwrap(),
                "--fleet",
                &fleet,
                "--quiet",
                "--rate",
                "5",
            ],
            &out,
        );
        let bg = Background {
            guard: Guard(None),
            out: out.clone(),
            fleet: fleet.clone(),
        };
        bg.wait_for_pids();
        if round == 0 {
            // What the rounds count below is what this lookup finds: a
            // running fleet's files.
            wait_for_fleet_files(&fleet);
        }
        std::thread::sleep(Duration::from_millis(250));
        let mut pids = pids_of(&out);
        pids.push(g.id());
        for pid in &pids {
            kill(*pid, libc::SIGKILL);
        }
        g.wait(Duration::from_secs(5));
        wait_all_dead(&pids, Duration::from_secs(3));
        // How much a kill leaves depends on how far start-up had got, so
        // the count varies from round to round; what must not happen is
        // accumulation (each round's world removes the previous round's
        // dead resources). Without cleanup, 20 rounds would leave ~20x.
        let files = leftovers(&fleet).len();
        let first = *after_first.get_or_insert(files);
        assert!(
            files <= 2 * first.max(1),
            "round {round}: {files} files left, {first} after the first round: leftovers accumulate"
        );
    }
    let out = dir.path().join("clean");
    let mut g = start(
        &[
            "run",
            "paper-1",
            "--out",
            out.to_str().unwrap(),
            "--fleet",
            &fleet,
            "--quiet",
        ],
        dir.path(),
    );
    let status = g.wait(Duration::from_secs(60));
    let stderr = std::fs::read_to_string(dir.path().join("fleet.stderr")).unwrap_or_default();
    assert!(status.success(), "{status:?}: {stderr}");
    assert_nothing_left(&fleet, &pids_of(&out));
}

/// A fleet name in use by live processes is refused (exit 2) and the
/// running fleet is left alone; only a name nothing uses is cleared.
#[test]
fn a_running_fleet_name_is_refused() {
    let dir = tmp();
    let mut bg = start_fleet("in-use", "paper-4", &["--rate", "10"], dir.path());
    bg.wait_for_pids();
    let second = Command::new(FLEET)
        .args([
            "run",
            "paper-1",
            "--fleet",
            &bg.fleet,
            "--out",
            dir.path().join("second").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("already running"), "{stderr}");
    assert!(
        bg.guard.wait(Duration::from_secs(60)).success(),
        "the first fleet was disturbed"
    );
    assert_nothing_left(&bg.fleet, &pids_of(&bg.out));
}
