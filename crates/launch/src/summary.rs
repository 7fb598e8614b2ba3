//! The short table printed at the end of a run, read back from report.json
//! so what a person sees is exactly what scripts read.

use shared::run_dir::RunDir;
use std::time::Duration;

pub fn print(run: &RunDir, elapsed: Duration) -> anyhow::Result<()> {
    let r = run.report()?;
    let num = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.3}"));
    let verdict = if r.passed() { "PASS" } else { "FAIL" };
    println!(
        "{verdict}  {}  ({:.1} s wall)",
        r.scenario,
        elapsed.as_secs_f64()
    );
    println!("  arrived           {}/{}", r.arrived, r.robots);
    println!(
        "  ticks             {} (makespan {})",
        r.ticks,
        r.makespan_ticks.map_or("-".to_string(), |t| t.to_string())
    );
    println!(
        "  collisions        {} (safety intrusions {})",
        r.collisions, r.safety_intrusions
    );
    println!("  min robot dist    {} m", num(r.min_robot_distance));
    println!("  min obstacle clr  {} m", num(r.min_obstacle_clearance));
    println!(
        "  plans missing     {} (rejected {}, late {})",
        r.plans_missing, r.plans_rejected, r.plans_late
    );
    let rt = r.latency_us.round_trip;
    println!(
        "  round trip        p50 {:.3} us, p99 {:.3} us, max {:.3} us",
        rt.p50, rt.p99, rt.max
    );
    for host in &r.latency_by_host {
        let rt = host.latency_us.round_trip;
        println!(
            "    on {:<13} p50 {:.3} us, p99 {:.3} us ({} robots)",
            host.host,
            rt.p50,
            rt.p99,
            host.robots.len()
        );
    }
    for o in &r.planner_outages {
        let host = if o.host == shared::run_dir::LOCAL_HOST {
            String::new()
        } else {
            format!(" on {}", o.host)
        };
        println!(
            "  outage            robot {}{host}: lost at tick {}, back {}",
            o.robot,
            o.detected_tick,
            o.restarted_tick
                .map_or("never".to_string(), |t| format!("at tick {t}"))
        );
    }
    for stop in &r.planner_stops {
        let tick = |t: Option<u64>| t.map_or("never".to_string(), |t| format!("at tick {t}"));
        println!(
            "  stopped           robot {}: at tick {}, continued {}, answered {}",
            stop.robot,
            stop.stopped_tick,
            tick(stop.continued_tick),
            tick(stop.answered_tick)
        );
    }
    // The robots whose planner misbehaved, by their own counts; a few
    // missing plans in a loaded real-time run are worth a line too, but a
    // thousand lines help no one.
    const SHOWN: usize = 16;
    let faulty: Vec<_> = r
        .per_robot
        .iter()
        .filter(|p| p.plans_missing + p.plans_rejected > 0)
        .collect();
    for robot in faulty.iter().take(SHOWN) {
        println!(
            "  robot {:<11} plans missing {}, rejected {} (late {}), round trip mean {:.0} us, max {:.0} us",
            robot.id,
            robot.plans_missing,
            robot.plans_rejected,
            robot.plans_late,
            robot.round_trip_mean_us,
            robot.round_trip_max_us
        );
    }
    if faulty.len() > SHOWN {
        println!(
            "  ... and {} more robots with missing or refused plans (per_robot in the report)",
            faulty.len() - SHOWN
        );
    }
    println!(
        "  report            {}",
        run.file(shared::run_dir::REPORT).display()
    );
    Ok(())
}
