//! The short table printed at the end of a run, read back from report.json
//! so what a person sees is exactly what scripts read.

use anyhow::Context;
use serde_json::Value;
use std::path::Path;
use std::time::Duration;

pub fn print(out: &Path, elapsed: Duration) -> anyhow::Result<()> {
    let path = out.join("report.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let r: Value =
        serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))?;
    let num = |v: &Value| v.as_f64().map_or("-".to_string(), |x| format!("{x:.3}"));
    let verdict = if r["all_arrived"] == Value::Bool(true) && r["collisions"] == 0 {
        "PASS"
    } else {
        "FAIL"
    };
    println!(
        "{verdict}  {}  ({:.1} s wall)",
        r["scenario"].as_str().unwrap_or("?"),
        elapsed.as_secs_f64()
    );
    println!("  arrived           {}/{}", r["arrived"], r["robots"]);
    println!(
        "  ticks             {} (makespan {})",
        r["ticks"], r["makespan_ticks"]
    );
    println!(
        "  collisions        {} (safety intrusions {})",
        r["collisions"], r["safety_intrusions"]
    );
    println!("  min robot dist    {} m", num(&r["min_robot_distance"]));
    println!(
        "  min obstacle clr  {} m",
        num(&r["min_obstacle_clearance"])
    );
    println!(
        "  plans missing     {} (rejected {})",
        r["plans_missing"], r["plans_rejected"]
    );
    let rt = &r["latency_us"]["round_trip"];
    println!(
        "  round trip        p50 {} us, p99 {} us, max {} us",
        num(&rt["p50"]),
        num(&rt["p99"]),
        num(&rt["max"])
    );
    println!("  report            {}", path.display());
    Ok(())
}
