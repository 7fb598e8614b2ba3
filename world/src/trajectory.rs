//! `trajectory.csv`: one row per robot per tick, the position at the tick
//! and the objective terms of the plan made at that tick (empty if none).

use shared::RobotState;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

pub const HEADER: &str = "tick,robot,x,y,theta,g,g1,g2,g3";

pub struct TrajectoryWriter {
    out: BufWriter<File>,
}

fn cell(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

impl TrajectoryWriter {
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let mut out = BufWriter::new(File::create(path)?);
        writeln!(out, "{HEADER}")?;
        Ok(Self { out })
    }

    /// Writes tick `tick`: `robots` are the states published at that tick,
    /// `terms[i]` the g, g1, g2, g3 of robot i's plan for it (NaN if none).
    pub fn write_tick(
        &mut self,
        tick: u64,
        robots: &[RobotState],
        terms: &[[f64; 4]],
    ) -> std::io::Result<()> {
        for (r, t) in robots.iter().zip(terms) {
            writeln!(
                self.out,
                "{tick},{},{},{},{},{},{},{},{}",
                r.id,
                r.position[0],
                r.position[1],
                r.heading,
                cell(t[0]),
                cell(t[1]),
                cell(t[2]),
                cell(t[3])
            )?;
        }
        Ok(())
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}
