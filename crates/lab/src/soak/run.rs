//! `fleet soak`: the run, sampled from outside until it ends.

use crate::soak::args::SoakArgs;
use crate::soak::sample::{Sample, Sampler};
use crate::soak::verdict::{judge, SoakReport};
use crate::soak::{figure, flows};
use anyhow::Context;
use launch::children::{self, Program};
use launch::RunArgs;
use runtime::exit::BadInput;
use shared::run_dir::RunDir;
use std::io::Write;
use std::time::{Duration, Instant};

pub fn run(args: SoakArgs) -> anyhow::Result<i32> {
    if !(args.minutes > 0.0 && args.minutes.is_finite()) {
        return Err(BadInput(format!(
            "--minutes {}: give a positive number",
            args.minutes
        ))
        .into());
    }
    if !(args.every_s >= 0.2 && args.every_s.is_finite()) {
        return Err(BadInput(format!("--every-s {}: at least 0.2 s", args.every_s)).into());
    }
    if args.robots == 0 || args.robots as usize > shared::MAX_ROBOTS {
        return Err(BadInput(format!(
            "--robots {}: 1..={}",
            args.robots,
            shared::MAX_ROBOTS
        ))
        .into());
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| launch::default_out_dir("soak"));
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let scenario = match &args.scenario {
        Some(s) => s.clone(),
        None => {
            let path = out.join("flows.toml");
            let text = format!(
                "# Written by `fleet soak`: {} robots in two opposing flows, shuttling.\n{}",
                args.robots,
                flows::scenario(args.robots).to_toml()
            );
            std::fs::write(&path, text)
                .with_context(|| format!("cannot write {}", path.display()))?;
            path.display().to_string()
        }
    };
    // Bad input is refused before anything starts, as `fleet run` would.
    let loaded = shared::scenario::Scenario::load(&scenario)?;
    let fleet = shared::FleetName::new(
        &args
            .fleet
            .clone()
            .unwrap_or_else(|| format!("soak-{}", std::process::id())),
    )?;
    let max_ticks = (args.minutes * 60.0 * args.rate).ceil() as u64;
    let run_dir = RunDir::new(out.join("run"));
    let run_args = RunArgs {
        out: Some(run_dir.path().to_path_buf()),
        rate: Some(args.rate),
        max_ticks: Some(max_ticks.max(1)),
        shuttle: true,
        chaos: (args.chaos > 0.0).then_some(args.chaos),
        restart_after: Some(args.restart_after),
        fleet: Some(fleet.to_string()),
        quiet: true,
        no_plot: true,
        planner_fault: args.planner_fault.clone(),
        ..RunArgs::new(&scenario)
    };
    println!(
        "soak: fleet {fleet}, {} ({} robots) at {} Hz for {} min ({max_ticks} ticks), chaos {} kills \
         per 100 ticks, a sample every {} s into {}",
        loaded.name,
        loaded.robots.len(),
        args.rate,
        args.minutes,
        args.chaos,
        args.every_s,
        out.display()
    );
    let log = out.join("run.log");
    let mut child = children::start(
        Program::Fleet("run"),
        &run_args.to_args(),
        children::Output::Log(log.clone()),
    )?;
    let mut sampler = Sampler::new(child.id(), run_dir.clone());
    let csv_path = out.join("soak.csv");
    let mut csv = std::fs::File::create(&csv_path)
        .with_context(|| format!("cannot create {}", csv_path.display()))?;
    csv.write_all(Sample::csv_header().as_bytes())?;
    let started = Instant::now();
    let every = Duration::from_secs_f64(args.every_s);
    let mut samples = Vec::new();
    let mut next = started + every;
    let mut ended = false;
    let (status, signal) = loop {
        let wait = next.saturating_duration_since(Instant::now());
        if let Some(status) = child.wait_unless_signalled(wait)? {
            break (status, runtime::signals::received());
        }
        if runtime::signals::received().is_some() {
            break child.wait_passing_signals(launch::timing::RUN_STOP)?;
        }
        if Instant::now() >= next {
            // Only the running fleet is sampled: once the run has ended,
            // its processes are leaving, and samples of that (a second's
            // worth is several in a short soak) would pull the late median
            // down and hide growth. A sample during which it ended is
            // dropped too; it may have seen part of the fleet gone.
            if !ended {
                let sample = sampler.take(started.elapsed().as_secs_f64());
                ended = sampler.run_ended();
                if !ended {
                    // One whole row per write: a crash leaves whole rows.
                    csv.write_all(sample.csv_row().as_bytes())?;
                    print_progress(&sample, max_ticks);
                    samples.push(sample);
                }
            }
            next += every;
        }
    };
    let report = run_dir.report().with_context(|| {
        format!(
            "the soak's run wrote no report (`fleet run` exited with {status}; see {})",
            log.display()
        )
    })?;
    let soak = judge(&args, &loaded, &samples, &report, status.code());
    let json = out.join("soak.json");
    shared::run_dir::write_json(&json, &soak)?;
    let svg = out.join("soak.svg");
    if let Err(e) = figure::draw(&samples, &soak, &svg) {
        eprintln!("warning: no soak plot: {e:#}");
    }
    print_table(&soak);
    println!(
        "  files             {} {} {}",
        csv_path.display(),
        json.display(),
        svg.display()
    );
    if let Some(signal) = signal {
        return Ok(runtime::signals::exit_code(signal));
    }
    Ok(if soak.passed {
        runtime::exit::OK
    } else {
        runtime::exit::FAILED
    })
}

fn print_progress(s: &Sample, max_ticks: u64) {
    println!(
        "  {:>6.0} s  tick {:>6}/{max_ticks}  {:>5.1} ticks/s  rt p50 {:>6.0} us p99 {:>6.0} us  \
         pss {:>7} KiB  files {:>4} (shm {}, iceoryx2 {})  outages {}",
        s.t_s,
        s.tick,
        s.ticks_per_s,
        s.round_trip_p50_us,
        s.round_trip_p99_us,
        s.total_pss_kib,
        s.open_files,
        s.dev_shm_files,
        s.iceoryx2_files,
        s.outages
    );
}

fn print_table(soak: &SoakReport) {
    println!(
        "{}  soak of {} ({} robots), {} samples, {} ticks, run {}: {} collisions, {} outages ({} not back), {} plans missing",
        if soak.passed { "PASS" } else { "FAIL" },
        soak.scenario,
        soak.robots,
        soak.samples,
        soak.ticks,
        soak.outcome,
        soak.collisions,
        soak.outages,
        soak.outages_not_back,
        soak.plans_missing
    );
    println!(
        "  {:<22} {:>12} {:>12} {:>12} {:>10}  verdict",
        "quantity", "early", "late", "max", "allowed"
    );
    for t in &soak.trends {
        println!(
            "  {:<22} {:>12.0} {:>12.0} {:>12.0} {:>10.0}  {}",
            t.name,
            t.early,
            t.late,
            t.max,
            t.allowed,
            if t.grew { "GREW" } else { "flat" }
        );
    }
}
