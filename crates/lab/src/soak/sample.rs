//! One look at a running fleet from outside: its processes through
//! `/proc`, its files in `/dev/shm` and `/tmp/iceoryx2`, its ticks and
//! round trips through the run directory the monitor keeps up to date.

use runtime::lifecycle::proc_kib;
use shared::run_dir::RunDir;
use std::path::Path;

/// One row of `soak.csv`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sample {
    /// Seconds since the run was started.
    pub t_s: f64,
    pub tick: u64,
    /// Over the time since the previous sample.
    pub ticks_per_s: f64,
    /// Over the ticks since the previous sample, µs.
    pub round_trip_p50_us: f64,
    pub round_trip_p99_us: f64,
    pub processes: u64,
    pub world_rss_kib: u64,
    pub monitor_rss_kib: u64,
    /// `fleet run` itself.
    pub launcher_rss_kib: u64,
    pub planner_rss_median_kib: u64,
    pub planner_rss_max_kib: u64,
    /// Every process of the fleet together, shared pages divided.
    pub total_pss_kib: u64,
    /// Descriptors open in all of them, and in each role (planners: the
    /// most any one has).
    pub open_files: u64,
    pub world_files: u64,
    pub monitor_files: u64,
    pub launcher_files: u64,
    pub planner_files_max: u64,
    /// Every file there, not only this fleet's: a leak by anything shows.
    pub dev_shm_files: u64,
    pub iceoryx2_files: u64,
    /// Outages so far and collisions so far (report.json's checkpoint).
    pub outages: u64,
    pub collisions: u64,
}

/// The columns of `soak.csv`, in order.
const COLUMNS: [&str; 21] = [
    "t_s",
    "tick",
    "ticks_per_s",
    "round_trip_p50_us",
    "round_trip_p99_us",
    "processes",
    "world_rss_kib",
    "monitor_rss_kib",
    "launcher_rss_kib",
    "planner_rss_median_kib",
    "planner_rss_max_kib",
    "total_pss_kib",
    "open_files",
    "world_files",
    "monitor_files",
    "launcher_files",
    "planner_files_max",
    "dev_shm_files",
    "iceoryx2_files",
    "outages",
    "collisions",
];

impl Sample {
    pub fn csv_header() -> String {
        COLUMNS.join(",") + "\n"
    }

    /// The value of column `name`.
    pub fn get(&self, name: &str) -> f64 {
        match name {
            "t_s" => self.t_s,
            "tick" => self.tick as f64,
            "ticks_per_s" => self.ticks_per_s,
            "round_trip_p50_us" => self.round_trip_p50_us,
            "round_trip_p99_us" => self.round_trip_p99_us,
            "processes" => self.processes as f64,
            "world_rss_kib" => self.world_rss_kib as f64,
            "monitor_rss_kib" => self.monitor_rss_kib as f64,
            "launcher_rss_kib" => self.launcher_rss_kib as f64,
            "planner_rss_median_kib" => self.planner_rss_median_kib as f64,
            "planner_rss_max_kib" => self.planner_rss_max_kib as f64,
            "total_pss_kib" => self.total_pss_kib as f64,
            "open_files" => self.open_files as f64,
            "world_files" => self.world_files as f64,
            "monitor_files" => self.monitor_files as f64,
            "launcher_files" => self.launcher_files as f64,
            "planner_files_max" => self.planner_files_max as f64,
            "dev_shm_files" => self.dev_shm_files as f64,
            "iceoryx2_files" => self.iceoryx2_files as f64,
            "outages" => self.outages as f64,
            "collisions" => self.collisions as f64,
            _ => panic!("no soak column {name}"),
        }
    }

    pub fn csv_row(&self) -> String {
        COLUMNS
            .iter()
            .map(|c| {
                let v = self.get(c);
                if v.fract() == 0.0 {
                    format!("{v:.0}")
                } else {
                    format!("{v:.3}")
                }
            })
            .collect::<Vec<_>>()
            .join(",")
            + "\n"
    }
}

/// Takes samples of the fleet under the `fleet run` process `launcher`.
pub struct Sampler {
    launcher: u32,
    run: RunDir,
    last: Option<(f64, u64)>,
    /// The last tick whose round trip a sample took (none before the
    /// first row).
    read_up_to: Option<u64>,
}

impl Sampler {
    pub fn new(launcher: u32, run: RunDir) -> Self {
        Self {
            launcher,
            run,
            last: None,
            read_up_to: None,
        }
    }

    /// Whether the run is over: report.json says it ended, or the world
    /// of pids.json is gone. The fleet is being stopped then, its
    /// processes leaving one by one: what a sample sees is not the run.
    pub fn run_ended(&self) -> bool {
        let ended = self
            .run
            .report()
            .is_ok_and(|r| r.outcome != shared::run_dir::Outcome::Running);
        let world_gone = self
            .run
            .pids()
            .is_ok_and(|p| !runtime::lifecycle::pid_alive(p.world as i32));
        ended || world_gone
    }

    pub fn take(&mut self, t_s: f64) -> Sample {
        let mut s = Sample {
            t_s,
            ..Sample::default()
        };
        let mut planners = Vec::new();
        // Who is who, from the launcher's own account (rewritten on every
        // restart), not from process names: a role started as `fleet
        // world` is named `fleet` too. Before pids.json, the launcher alone.
        let pids = self.run.pids().ok();
        let roles =
            std::iter::once((self.launcher, Role::Launcher)).chain(pids.iter().flat_map(|p| {
                [(p.world, Role::World), (p.monitor, Role::Monitor)]
                    .into_iter()
                    .chain(p.link.map(|l| (l, Role::Other)))
                    .chain(p.planners.values().map(|&q| (q, Role::Planner)))
            }));
        for (pid, role) in roles {
            let Some(rss) = proc_kib(pid, "status", "VmRSS:") else {
                continue; // gone meanwhile
            };
            s.processes += 1;
            s.total_pss_kib += proc_kib(pid, "smaps_rollup", "Pss:").unwrap_or(0);
            let files =
                std::fs::read_dir(format!("/proc/{pid}/fd")).map_or(0, |d| d.count() as u64);
            s.open_files += files;
            match role {
                Role::World => (s.world_rss_kib, s.world_files) = (rss, files),
                Role::Monitor => (s.monitor_rss_kib, s.monitor_files) = (rss, files),
                Role::Planner => {
                    planners.push(rss);
                    s.planner_files_max = s.planner_files_max.max(files);
                }
                Role::Launcher => (s.launcher_rss_kib, s.launcher_files) = (rss, files),
                Role::Other => {}
            }
        }
        let rss: Vec<f64> = planners.iter().map(|&kib| kib as f64).collect();
        s.planner_rss_median_kib = stats::median(&rss).map_or(0, |kib| kib.round() as u64);
        s.planner_rss_max_kib = planners.iter().copied().max().unwrap_or(0);
        s.dev_shm_files = count_files(Path::new("/dev/shm"));
        s.iceoryx2_files = count_files(Path::new("/tmp/iceoryx2"));
        if let Ok(report) = self.run.report() {
            s.outages = report.planner_outages.len() as u64;
            s.collisions = report.collisions;
        }
        // The ticks since the last sample, from the monitor's latency.csv
        // (a row per tick): earlier samples took every row up to
        // `read_up_to`.
        let since = self.read_up_to;
        let mut round_trips: Vec<f64> = Vec::new();
        // The monitor appends as this reads: a torn last row is left out,
        // not taken for an unreadable file.
        let latency = self.run.file(shared::run_dir::LATENCY);
        if let Ok((rows, _)) =
            shared::run_dir::read_whole_rows::<shared::run_dir::LatencyRow>(&latency)
        {
            for row in rows.iter().filter(|r| since.is_none_or(|t| r.tick > t)) {
                round_trips.push(row.round_trip_us);
                self.read_up_to = self.read_up_to.max(Some(row.tick));
            }
        }
        let tick = self.read_up_to.unwrap_or(0);
        round_trips.sort_by(f64::total_cmp);
        let at = |q: f64| stats::quantile(&round_trips, q).unwrap_or(0.0);
        s.round_trip_p50_us = at(0.5);
        s.round_trip_p99_us = at(0.99);
        s.tick = tick;
        s.ticks_per_s = match self.last {
            Some((t0, tick0)) if t_s > t0 => (tick - tick0) as f64 / (t_s - t0),
            _ => tick as f64 / t_s.max(1e-9),
        };
        self.last = Some((t_s, tick));
        s
    }
}

/// What a process of the fleet is, for its columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Launcher,
    World,
    Monitor,
    Planner,
    /// The link of a fleet with joined hosts: counted in the totals only.
    Other,
}

/// Regular files under `dir`, however deep (0 if it does not exist).
fn count_files(dir: &Path) -> u64 {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    entries
        .flatten()
        .map(|e| match e.file_type() {
            Ok(t) if t.is_dir() => count_files(&e.path()),
            Ok(_) => 1,
            Err(_) => 0,
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_has_every_column_in_order() {
        let s = Sample {
            t_s: 10.5,
            tick: 100,
            world_rss_kib: 7,
            ..Sample::default()
        };
        let header = Sample::csv_header();
        let row = s.csv_row();
        assert_eq!(header.split(',').count(), row.split(',').count());
        assert!(row.starts_with("10.500,100,"), "{row}");
        assert_eq!(s.get("world_rss_kib"), 7.0);
    }

    /// Each sample's round trips are those of the ticks since the last
    /// one, each tick once: the first takes tick 0, the next not the tick
    /// the previous one ended on.
    #[test]
    fn a_sample_reads_each_ticks_round_trip_once() {
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::new(dir.path().to_path_buf());
        let latency = run.file(shared::run_dir::LATENCY);
        let rows = |ticks: std::ops::Range<u64>, us: &dyn Fn(u64) -> u64| {
            ticks
                .map(|t| format!("{t},1,{},1,1,1\n", us(t)))
                .collect::<String>()
        };
        let header = "tick,plans,round_trip_us,down_max_us,compute_max_us,up_max_us\n";
        let mut sampler = Sampler::new(std::process::id(), run);
        // Before the monitor's first row: nothing yet, and tick 0 is still
        // to come.
        assert_eq!(sampler.take(0.5).tick, 0);
        std::fs::write(&latency, header.to_owned() + &rows(0..5, &|t| t + 1)).unwrap();
        let first = sampler.take(1.0);
        // Round trips 1..=5: the median is the third.
        assert_eq!((first.tick, first.round_trip_p50_us), (4, 3.0));
        let mut more = std::fs::read_to_string(&latency).unwrap();
        more += &rows(5..7, &|t| (t - 4) * 100);
        std::fs::write(&latency, more).unwrap();
        let second = sampler.take(2.0);
        // Ticks 5 and 6 only (100 and 200 µs), not tick 4 again; the p50
        // of two by nearest rank is the lower.
        assert_eq!((second.tick, second.round_trip_p50_us), (6, 100.0));
        assert_eq!(second.round_trip_p99_us, 200.0);
        assert_eq!(second.ticks_per_s, 2.0);
    }

    /// A run is over once its report says so or its world is gone; before
    /// pids.json and report.json, and while both say it runs, it is not.
    #[test]
    fn a_run_ends_with_its_report_or_its_world() {
        use shared::run_dir::{Outcome, Pids, Report};
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::new(dir.path().to_path_buf());
        let sampler = Sampler::new(std::process::id(), run.clone());
        assert!(!sampler.run_ended(), "nothing written yet");
        let me = std::process::id();
        let pids = |world| Pids {
            world,
            monitor: me,
            planners: [(0, me)].into(),
            link: None,
            foxglove: None,
        };
        run.write_pids(&pids(me)).unwrap();
        let report = |outcome| Report::nothing_seen("s", "f", outcome);
        run.write_report(&report(Outcome::Running)).unwrap();
        assert!(!sampler.run_ended(), "a live world, a running report");
        run.write_report(&report(Outcome::Finished)).unwrap();
        assert!(sampler.run_ended(), "the report says it finished");
        run.write_report(&report(Outcome::Running)).unwrap();
        // A child that has exited and been reaped: its pid is free.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let gone = child.id();
        child.wait().unwrap();
        run.write_pids(&pids(gone)).unwrap();
        assert!(sampler.run_ended(), "the world is gone");
    }

    #[test]
    fn before_pids_json_the_launcher_alone_is_sampled_and_files_count() {
        let dir = tempfile::tempdir().unwrap();
        let me = std::process::id();
        let s = Sampler::new(me, RunDir::new(dir.path().join("run"))).take(1.0);
        assert_eq!(s.processes, 1);
        assert!(s.launcher_rss_kib > 0 && s.launcher_files > 0);
        std::fs::create_dir(dir.path().join("a")).unwrap();
        std::fs::write(dir.path().join("a/x"), "").unwrap();
        std::fs::write(dir.path().join("y"), "").unwrap();
        assert_eq!(count_files(dir.path()), 2);
        assert_eq!(count_files(&dir.path().join("none")), 0);
    }
}
