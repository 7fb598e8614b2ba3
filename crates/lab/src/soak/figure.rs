//! `soak.svg`: the soak's figure.

use crate::soak::sample::Sample;
use crate::soak::verdict::SoakReport;
use anyhow::Result;
use draw::{chart_on, draw_legend, swatch, title_style, LABEL_FONT, WIDTH};
use plotters::prelude::*;
use std::path::Path;

/// `soak.svg`: each watched quantity of a soak against time, one panel per
/// unit, so growth shows as a slope.
pub fn draw(samples: &[Sample], soak: &SoakReport, path: &Path) -> Result<()> {
    type Series<'a> = (&'a str, &'a str, RGBColor);
    let panels: [(&str, f64, &[Series]); 6] = [
        (
            "RSS (MiB)",
            1024.0,
            &[
                ("world", "world_rss_kib", BLUE),
                ("monitor", "monitor_rss_kib", RGBColor(0, 150, 0)),
                ("launcher", "launcher_rss_kib", RGBColor(120, 120, 120)),
                ("planner max", "planner_rss_max_kib", RED),
                (
                    "planner median",
                    "planner_rss_median_kib",
                    RGBColor(200, 120, 0),
                ),
            ],
        ),
        (
            "PSS of the whole fleet (MiB)",
            1024.0,
            &[("total", "total_pss_kib", BLUE)],
        ),
        (
            "files",
            1.0,
            &[
                ("all descriptors", "open_files", BLUE),
                ("world's", "world_files", RGBColor(120, 0, 160)),
                ("/dev/shm", "dev_shm_files", RED),
                ("/tmp/iceoryx2", "iceoryx2_files", RGBColor(0, 150, 0)),
            ],
        ),
        ("ticks/s", 1.0, &[("ticks/s", "ticks_per_s", BLUE)]),
        (
            "round trip (µs)",
            1.0,
            &[
                ("p50", "round_trip_p50_us", BLUE),
                ("p99", "round_trip_p99_us", RED),
            ],
        ),
        (
            "planner outages so far",
            1.0,
            &[("outages", "outages", BLUE)],
        ),
    ];
    let root = SVGBackend::new(path, (WIDTH * 2, 3 * 330)).into_drawing_area();
    root.fill(&WHITE)?;
    let title = format!(
        "{}: {} robots at {} Hz, chaos {} per 100 ticks: {} ticks, {} outages, {} collisions",
        soak.scenario,
        soak.robots,
        soak.rate_hz,
        soak.chaos,
        soak.ticks,
        soak.outages,
        soak.collisions
    );
    let area = root.titled(&title, title_style())?;
    let t_max = samples.last().map_or(1.0, |s| s.t_s).max(1.0) / 60.0;
    for (cell, (name, per, series)) in area.split_evenly((3, 2)).iter().zip(panels) {
        let values = |column: &str| -> Vec<(f64, f64)> {
            samples
                .iter()
                .map(|s| (s.t_s / 60.0, s.get(column) / per))
                .collect()
        };
        let top = series
            .iter()
            .flat_map(|(_, column, _)| values(column))
            .map(|(_, v)| v)
            .fold(0.0, f64::max);
        let cell = cell.titled(name, ("sans-serif", LABEL_FONT + 2))?;
        let mut chart = chart_on(&cell, 0.0..t_max, 0.0..(top * 1.15).max(1e-9))?;
        chart
            .configure_mesh()
            .x_desc("minutes")
            .label_style(("sans-serif", LABEL_FONT))
            .draw()?;
        for &(label, column, colour) in series {
            chart
                .draw_series(LineSeries::new(values(column), colour.stroke_width(2)))?
                .label(label)
                .legend(swatch(colour.stroke_width(2)));
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    }
    root.present()?;
    Ok(())
}
