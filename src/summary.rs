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
        "  plans missing     {} (rejected {})",
        r.plans_missing, r.plans_rejected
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
    println!(
        "  report            {}",
        run.file(shared::run_dir::REPORT).display()
    );
    Ok(())
}
