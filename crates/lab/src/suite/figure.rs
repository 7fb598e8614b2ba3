//! `fleet suite --seeds --plot`: the suite's figure.

use crate::suite::row::Row;
use anyhow::Result;
use draw::{chart_on, colour, draw_legend, titled_canvas};
use plotters::prelude::*;
use std::path::Path;

/// `fleet suite --seeds --plot`: every run's makespan, per scenario, one
/// colour per planner, over the scenario's median makespan of all its
/// runs (so scenarios of 30 and 170 ticks share one axis). A run that did
/// not finish has no point.
pub fn draw(rows: &[Row], path: &Path) -> Result<()> {
    let mut scenarios: Vec<&str> = Vec::new();
    let mut planners: Vec<&str> = Vec::new();
    for r in rows {
        if !scenarios.contains(&r.scenario.as_str()) {
            scenarios.push(&r.scenario);
        }
        if !planners.contains(&r.planner) {
            planners.push(r.planner);
        }
    }
    let median_of = |scenario: &str| {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| r.scenario == scenario)
            .filter_map(|r| r.makespan_ticks)
            .map(|t| t as f64)
            .collect();
        stats::median(&v)
    };
    let points: Vec<(usize, f64, usize)> = rows
        .iter()
        .filter_map(|r| {
            let s = scenarios.iter().position(|s| *s == r.scenario)?;
            let p = planners.iter().position(|p| *p == r.planner)?;
            Some((s, r.makespan_ticks? as f64 / median_of(&r.scenario)?, p))
        })
        .collect();
    let top = points.iter().map(|p| p.1).fold(1.2, f64::max) * 1.05;
    let bottom = points.iter().map(|p| p.1).fold(0.9, f64::min) * 0.95;
    let (root, area) = titled_canvas(
        path,
        "makespan per seed, over the scenario's median (all planners)",
    )?;
    let names = scenarios.clone();
    let mut chart = chart_on(&area, -0.5..scenarios.len() as f64 - 0.5, bottom..top)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(scenarios.len() * 2 + 1)
        .x_label_formatter(&|x: &f64| {
            let k = x.round();
            if (x - k).abs() < 1e-6 && k >= 0.0 {
                names
                    .get(k as usize)
                    .map_or(String::new(), |n| n.to_string())
            } else {
                String::new()
            }
        })
        .y_desc("makespan / median")
        .draw()?;
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(-0.5, 1.0), (scenarios.len() as f64 - 0.5, 1.0)],
        BLACK.mix(0.4),
    )))?;
    let spread = 0.3 / planners.len().max(1) as f64;
    for (p, planner) in planners.iter().enumerate() {
        let colour = colour(p);
        let offset = (p as f64 - (planners.len() as f64 - 1.0) / 2.0) * spread;
        chart
            .draw_series(
                points
                    .iter()
                    .filter(|pt| pt.2 == p)
                    .map(|&(s, y, _)| Circle::new((s as f64 + offset, y), 4, colour.filled())),
            )?
            .label(*planner)
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, colour.filled()));
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    root.present()?;
    Ok(())
}
