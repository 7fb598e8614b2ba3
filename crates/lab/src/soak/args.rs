//! `fleet soak`'s arguments.

use std::path::PathBuf;

/// `fleet soak`.
#[derive(Debug, Clone, clap::Args)]
pub struct SoakArgs {
    /// Scenario (a .toml path or a built-in name); its robots shuttle
    /// between start and goal for the whole run. Default: two opposing
    /// flows of --robots robots through a row of obstacles.
    pub scenario: Option<String>,
    /// Robots of the default scenario.
    #[arg(long, default_value_t = 100, conflicts_with = "scenario")]
    pub robots: u32,
    /// How long the run lasts, in minutes of wall time.
    #[arg(long, default_value_t = 30.0)]
    pub minutes: f64,
    /// Tick rate in Hz.
    #[arg(long, default_value_t = 10.0, value_parser = shared::args::tick_rate)]
    pub rate: f64,
    /// Planner kills per 100 ticks (`fleet run --chaos`); 0 for none.
    #[arg(long, default_value_t = 2.0, value_parser = shared::args::chaos_rate)]
    pub chaos: f64,
    /// Ticks before a killed planner is restarted.
    #[arg(long, default_value_t = 2)]
    pub restart_after: u64,
    /// Seconds between samples.
    #[arg(long, default_value_t = 10.0)]
    pub every_s: f64,
    /// Directory for soak.csv, soak.json, soak.svg and the run (`run/`);
    /// default runs/soak-<time>.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Fleet name (default soak-<pid>).
    #[arg(long)]
    pub fleet: Option<String>,
    /// Test fixture: `fleet run --planner-fault ROBOT:FAULT` for the run
    /// (e.g. 0:leak, a planner that leaks memory, descriptors and files
    /// every tick), so that a test can give the soak real growth to find.
    #[arg(long, value_name = "ROBOT:FAULT", hide = true)]
    pub planner_fault: Vec<launch::PlannerFault>,
}
