//! Every planner outage is recorded, however it began and however it
//! ended, in lockstep and in real time: one test per combination.
//!
//! Robot 2 of crowd-20 loses its planner at tick 8:
//! - began: a scheduled kill (`--kill 2@8`), a `kill -9` by hand, a crash
//!   (the planner aborts), or an exit (the planner leaves in order, code 1);
//! - ended: restarted by `--restart-after 2`, a planner started by hand,
//!   or never (the robot holds to `--max-ticks`).
//!
//! Lockstep runs are slowed to about 25 ticks/s by a late planner on robot
//! 0 (`--slow 0:40`, inside the deadline), so a kill by hand lands near the
//! tick it is meant for; real time runs at 10 Hz.

use crate::common::*;
use shared::run_dir::Outage;
use std::time::Duration;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Began {
    Scheduled,
    Hand,
    Crash,
    Exit,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ended {
    Restart,
    ByHand,
    Never,
}

/// The tick robot 2's planner is lost at.
const AT: u64 = 8;

fn outage_case(test: &str, began: Began, ended: Ended, realtime: bool) {
    let dir = tempfile::tempdir().unwrap();
    let mut extra: Vec<String> = if realtime {
        vec!["--rate".into(), "10".into()]
    } else {
        vec!["--slow".into(), "0:40".into()]
    };
    match began {
        Began::Scheduled => extra.extend(["--kill".into(), format!("2@{AT}")]),
        Began::Crash => extra.extend(["--planner-fault".into(), format!("2:crash-at={AT}")]),
        Began::Exit => extra.extend(["--planner-fault".into(), format!("2:exit-at={AT}")]),
        Began::Hand => {}
    }
    match ended {
        Ended::Restart => extra.extend(["--restart-after".into(), "2".into()]),
        Ended::ByHand => {}
        // In lockstep the others arrive by tick 38; after that, a tick with
        // no plan to wait for lasts its whole deadline (so that a planner
        // started by hand has time to join), so the run stops soon after.
        // In real time a loaded machine makes plans late and robots hold,
        // so the run gets more ticks.
        Ended::Never => extra.extend([
            "--max-ticks".into(),
            if realtime { "60" } else { "45" }.into(),
        ]),
    }
    let extra: Vec<&str> = extra.iter().map(String::as_str).collect();
    let mut bg = start_fleet(test, "crowd-20", &extra, dir.path());
    let pids = bg.wait_for_pids();
    let first = pids.planners[&2];
    // The ticks the world had closed before the kill by hand and once the
    // planner was gone: the outage must be dated between them.
    let mut hand_kill_window = None;
    if began == Began::Hand {
        bg.wait_for_ticks(AT);
        let before = last_tick(&bg.out);
        kill(first, libc::SIGKILL);
        wait_all_dead(&[first], Duration::from_secs(30));
        hand_kill_window = Some((before, last_tick(&bg.out)));
    }
    let mut by_hand = None;
    if ended == Ended::ByHand {
        // Late enough that the world has noticed the loss, wherever the
        // planner went.
        bg.wait_for_ticks(AT + 4);
        by_hand = Some(start_planner_by_hand(
            &bg.fleet,
            2,
            &dir.path().join("by-hand.log"),
        ));
    }
    let status = bg.guard.wait(Duration::from_secs(90));
    let mut planner_pids = pids_of(&bg.out);
    if let Some(mut guard) = by_hand {
        planner_pids.push(guard.id());
        let by_hand_status = guard.wait(Duration::from_secs(10));
        assert!(
            by_hand_status.success(),
            "the planner started by hand ends well with its fleet: {by_hand_status:?}, {}",
            std::fs::read_to_string(dir.path().join("by-hand.log")).unwrap_or_default()
        );
    }
    let r = bg.report();
    let context = format!("{began:?} / {ended:?} / realtime {realtime}: {r:#?}");
    assert_eq!(r.collisions, 0, "{context}");
    let [Outage {
        robot: 2,
        killed_tick,
        detected_tick,
        restarted_tick,
        ..
    }] = r.planner_outages[..]
    else {
        panic!("one outage of robot 2: {context}");
    };
    // The world's own faults are dated exactly; a kill by hand is dated by
    // the first tick it missed: after the last tick closed before the kill,
    // and at the latest the one opened after the planner was seen gone
    // (trajectory.csv may lag the world by a tick).
    if let Some((before, gone)) = hand_kill_window {
        assert!((before..=gone + 2).contains(&killed_tick), "{context}");
        assert!(
            (killed_tick..=killed_tick + 1).contains(&detected_tick),
            "{context}"
        );
    } else {
        assert_eq!((killed_tick, detected_tick), (AT, AT), "{context}");
    }
    match ended {
        Ended::Never => {
            assert_eq!(restarted_tick, None, "{context}");
            assert_eq!(status.code(), Some(1), "robot 2 cannot arrive: {context}");
            assert!(r.per_robot[2].arrived_tick.is_none(), "{context}");
            if realtime {
                // The others go round it, unless the machine's load cost
                // them plans: then the report shows which plans they lost.
                for other in r.per_robot.iter().filter(|o| o.id != 2) {
                    assert!(
                        other.arrived_tick.is_some() || other.plans_missing > 0,
                        "robot {} neither arrived nor lost a plan: {context}",
                        other.id
                    );
                }
            } else {
                assert_eq!(r.arrived, 19, "the others go round it: {context}");
            }
        }
        Ended::Restart | Ended::ByHand => {
            let back = restarted_tick.expect("back");
            assert!(back > detected_tick, "{context}");
            if ended == Ended::Restart {
                if began == Began::Scheduled && !realtime {
                    assert_eq!(back, AT + 2, "on the world's schedule: {context}");
                } else if began == Began::Scheduled {
                    // The launcher starts the successor a tick early, and
                    // the real-time world does not wait for it: back on
                    // schedule unless the start took over a tick.
                    assert!((AT + 2..=AT + 4).contains(&back), "{context}");
                } else {
                    // A death the world did not cause: two ticks after the
                    // launcher reaps it. In lockstep the world holds each
                    // tick without robot 2's plan for its whole deadline,
                    // so the launcher is in time within a tick or two; in
                    // real time a loaded machine may delay its reaping by
                    // a second (10 ticks). The bound catches a restart
                    // that waits on something else or never comes.
                    let reaping = if realtime { 10 } else { 2 };
                    assert!(back <= detected_tick + 2 + reaping, "{context}");
                }
            }
            assert!(status.success() && r.all_arrived, "{context}");
        }
    }
    assert_nothing_left(&bg.fleet, &planner_pids);
}

macro_rules! outage_cases {
    ($($name:ident: $began:ident, $ended:ident, $realtime:expr;)*) => {
        $(
            #[test]
            fn $name() {
                outage_case(
                    &stringify!($name).replace('_', "-"),
                    Began::$began,
                    Ended::$ended,
                    $realtime,
                );
            }
        )*
    };
}

outage_cases! {
    scheduled_restarted_lockstep: Scheduled, Restart, false;
    scheduled_by_hand_lockstep: Scheduled, ByHand, false;
    scheduled_never_lockstep: Scheduled, Never, false;
    hand_restarted_lockstep: Hand, Restart, false;
    hand_by_hand_lockstep: Hand, ByHand, false;
    hand_never_lockstep: Hand, Never, false;
    crash_restarted_lockstep: Crash, Restart, false;
    crash_by_hand_lockstep: Crash, ByHand, false;
    crash_never_lockstep: Crash, Never, false;
    exit_restarted_lockstep: Exit, Restart, false;
    exit_by_hand_lockstep: Exit, ByHand, false;
    exit_never_lockstep: Exit, Never, false;
    scheduled_restarted_realtime: Scheduled, Restart, true;
    scheduled_by_hand_realtime: Scheduled, ByHand, true;
    scheduled_never_realtime: Scheduled, Never, true;
    hand_restarted_realtime: Hand, Restart, true;
    hand_by_hand_realtime: Hand, ByHand, true;
    hand_never_realtime: Hand, Never, true;
    crash_restarted_realtime: Crash, Restart, true;
    crash_by_hand_realtime: Crash, ByHand, true;
    crash_never_realtime: Crash, Never, true;
    exit_restarted_realtime: Exit, Restart, true;
    exit_by_hand_realtime: Exit, ByHand, true;
    exit_never_realtime: Exit, Never, true;
}
