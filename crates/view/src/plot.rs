//! `fleet plot RUN_DIR`: SVG figures of a finished run, drawn from the files
//! `fleet run` leaves in its run directory (trajectory.csv, scenario.toml,
//! report.json, latency.csv).
//!
//! Only plotters' SVG backend is used: it writes `<text>` elements and leaves
//! the glyphs to the viewer, so building and drawing need no font files and
//! no fontconfig. Its text extents are estimates, which is why label areas
//! are given generous fixed sizes below.

use anyhow::{bail, Context, Result};
use draw::{
    chart_on, colour, draw_legend, swatch, title_style, titled_canvas, LABEL_FONT, MARGIN,
    RIGHT_MARGIN, TITLE_FONT, WIDTH, X_LABEL_AREA, Y_LABEL_AREA,
};
use plotters::coord::combinators::{LogCoord, WithKeyPoints};
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use shared::run_dir::{self, LatencyRow, Report, RunDir};
use shared::scenario::{ObstacleSpec, Scenario};
use std::path::{Path, PathBuf};

type Plotter = fn(&RunData, &Path) -> Result<()>;

/// The figures, by file name, in the order they are drawn.
const FIGURES: [(&str, Plotter); 4] = [
    (run_dir::TRAJECTORIES_FIGURE, plot_trajectories),
    (run_dir::OBJECTIVE_FIGURE, plot_objective),
    (run_dir::DISTANCE_FIGURE, plot_distance),
    (run_dir::LATENCY_FIGURE, plot_latency),
];

/// Writes `trajectories.svg`, `objective.svg`, `distance.svg` and
/// `latency.svg` into `dir` and returns their paths, in that order.
pub fn plot_run(dir: &Path) -> Result<Vec<PathBuf>> {
    let data = RunData::load(dir)?;
    let mut written = Vec::new();
    for (name, draw) in FIGURES {
        let path = dir.join(name);
        draw(&data, &path).with_context(|| format!("cannot draw {}", path.display()))?;
        written.push(path);
    }
    Ok(written)
}

// ---------------------------------------------------------------------------
// Inputs

/// One row of trajectory.csv, as the plots use it.
#[derive(Debug, Clone, PartialEq)]
struct PathPoint {
    tick: u64,
    robot: usize,
    x: f64,
    y: f64,
    /// None when the robot had no plan that tick (arrived, or final tick).
    g: Option<f64>,
}

/// Everything the plots need, read and checked once.
struct RunData {
    scenario: Scenario,
    /// Rows sorted by (tick, robot).
    points: Vec<PathPoint>,
    /// The last tick recorded.
    last_tick: u64,
    report: Report,
    /// round_trip_us of each row of latency.csv.
    round_trips: Vec<f64>,
}

impl RunData {
    fn load(dir: &Path) -> Result<Self> {
        let run = RunDir::new(dir);
        let scenario_path = run.file(run_dir::SCENARIO);
        let scenario = run.scenario()?;
        let (rows, torn) = run.whole_trajectory(scenario.robots.len())?;
        run_dir::warn_torn(&run.file(run_dir::TRAJECTORY), torn);
        let mut points: Vec<PathPoint> = rows
            .into_iter()
            .map(|r| PathPoint {
                tick: r.tick,
                robot: r.robot as usize,
                x: r.x,
                y: r.y,
                g: r.terms.map(|t| t[0]),
            })
            .collect();
        points.sort_by_key(|s| (s.tick, s.robot));
        let last_tick = points.last().map_or(0, |s| s.tick);

        let report = run.report()?;
        // A report from another run would silently mislabel the figures.
        if report.robots != scenario.robots.len() {
            bail!(
                "{}: says {} robot(s) but {} has {}",
                run.file(run_dir::REPORT).display(),
                report.robots,
                scenario_path.display(),
                scenario.robots.len()
            );
        }
        let (rows, torn_at) = run_dir::read_whole_rows::<LatencyRow>(&run.file(run_dir::LATENCY))?;
        run_dir::warn_torn(&run.file(run_dir::LATENCY), torn_at);
        let round_trips = rows.iter().map(|r| r.round_trip_us).collect();
        Ok(Self {
            scenario,
            points,
            last_tick,
            report,
            round_trips,
        })
    }

    fn robots(&self) -> usize {
        self.scenario.robots.len()
    }

    /// The points of one robot, in tick order.
    fn path_of(&self, robot: usize) -> impl Iterator<Item = &PathPoint> {
        self.points.iter().filter(move |s| s.robot == robot)
    }

    /// Title prefix naming the run.
    fn name(&self) -> &str {
        &self.scenario.name
    }
}

// ---------------------------------------------------------------------------
// Drawing helpers

/// The trajectory figure's key panel.
const KEY_WIDTH: u32 = 230;
/// Points per circle: smooth at figure sizes, small in the SVG.
const CIRCLE_POINTS: usize = 48;

const OBSTACLE_BODY: RGBColor = RGBColor(150, 150, 150);
const OBSTACLE_SECURITY: RGBColor = RGBColor(90, 90, 90);

/// Legends with one entry per robot stop being readable past this many.
const MAX_LEGEND_ROBOTS: usize = 12;

/// A circle of radius `r` in data coordinates, closed (first point
/// repeated). plotters' `Circle` has a pixel radius, which would not scale
/// with the axes.
fn circle(c: (f64, f64), r: f64) -> Vec<(f64, f64)> {
    (0..=CIRCLE_POINTS)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / CIRCLE_POINTS as f64;
            (c.0 + r * a.cos(), c.1 + r * a.sin())
        })
        .collect()
}

/// Alternate segments of a closed circle: a dashed outline that scales with
/// the data, with a whole number of dashes so the pattern closes evenly.
fn dashed_circle(c: (f64, f64), r: f64) -> Vec<Vec<(f64, f64)>> {
    let pts = circle(c, r);
    pts.windows(2).step_by(2).map(<[_]>::to_vec).collect()
}

/// An axis-aligned box in data coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bounds {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Bounds {
    fn empty() -> Self {
        Self {
            x0: f64::INFINITY,
            x1: f64::NEG_INFINITY,
            y0: f64::INFINITY,
            y1: f64::NEG_INFINITY,
        }
    }

    /// Grows to hold a disc of radius `r` at `c`.
    fn add(&mut self, c: (f64, f64), r: f64) {
        self.x0 = self.x0.min(c.0 - r);
        self.x1 = self.x1.max(c.0 + r);
        self.y0 = self.y0.min(c.1 - r);
        self.y1 = self.y1.max(c.1 + r);
    }

    /// Pads by a fraction of the larger span, with a floor so a point-sized
    /// box still gets axes.
    fn padded(self, fraction: f64) -> Self {
        let pad = ((self.x1 - self.x0).max(self.y1 - self.y0) * fraction).max(0.1);
        Self {
            x0: self.x0 - pad,
            x1: self.x1 + pad,
            y0: self.y0 - pad,
            y1: self.y1 + pad,
        }
    }

    /// Widens one span, about its centre, so the box maps onto a `w` x `h`
    /// pixel area with the same metres per pixel on both axes.
    fn fit_equal_aspect(self, w: u32, h: u32) -> Self {
        let (xs, ys) = (self.x1 - self.x0, self.y1 - self.y0);
        let per_pixel = (xs / w as f64).max(ys / h as f64);
        let (cx, cy) = ((self.x0 + self.x1) / 2.0, (self.y0 + self.y1) / 2.0);
        let (hw, hh) = (per_pixel * w as f64 / 2.0, per_pixel * h as f64 / 2.0);
        Self {
            x0: cx - hw,
            x1: cx + hw,
            y0: cy - hh,
            y1: cy + hh,
        }
    }
}

/// A chart's plotting area in pixels for a drawing area of `area` pixels:
/// what ChartBuilder leaves after the margins and the left and bottom label
/// areas (see `chart_on`).
fn plotting_pixels(area: (u32, u32)) -> (u32, u32) {
    (
        area.0
            .saturating_sub(MARGIN + RIGHT_MARGIN + Y_LABEL_AREA)
            .max(1),
        area.1.saturating_sub(2 * MARGIN + X_LABEL_AREA).max(1),
    )
}

// ---------------------------------------------------------------------------
// trajectories.svg

/// How a key entry in the trajectory figure's side panel is drawn.
enum Key {
    Line(ShapeStyle),
    Dashed(ShapeStyle),
    Square(ShapeStyle),
    Cross(ShapeStyle),
    Ring(ShapeStyle),
}

/// The trajectory figure's key, in its own panel beside the plot: with many
/// robots and obstacles there is no corner of the plot a legend would not
/// hide something in.
fn draw_key(area: &DrawingArea<SVGBackend<'_>, Shift>, entries: &[(String, Key)]) -> Result<()> {
    let font = ("sans-serif", 14)
        .into_font()
        .into_text_style(area)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (k, (label, key)) in entries.iter().enumerate() {
        let y = (MARGIN + 10 + 22 * k as u32) as i32;
        let (x0, x1) = (8, 30);
        match key {
            Key::Line(style) => area.draw(&PathElement::new(vec![(x0, y), (x1, y)], *style))?,
            Key::Dashed(style) => {
                for x in (x0..x1).step_by(8) {
                    area.draw(&PathElement::new(vec![(x, y), (x + 4, y)], *style))?;
                }
            }
            Key::Square(style) => {
                area.draw(&Rectangle::new([(x0 + 6, y - 5), (x0 + 16, y + 5)], *style))?
            }
            Key::Cross(style) => area.draw(&Cross::new((x0 + 11, y), 6, *style))?,
            Key::Ring(style) => area.draw(&Circle::new((x0 + 11, y), 8, *style))?,
        }
        area.draw(&Text::new(label.as_str(), (x1 + 8, y), font.clone()))?;
    }
    Ok(())
}

fn plot_trajectories(data: &RunData, path: &Path) -> Result<()> {
    let sc = &data.scenario;
    let elapsed = data.last_tick as f64 * sc.world.dt;
    // Moving obstacles are drawn where they start and where they end.
    let obstacle_end = |o: &ObstacleSpec| {
        (
            o.center[0] + o.velocity[0] * elapsed,
            o.center[1] + o.velocity[1] * elapsed,
        )
    };
    let moves = |o: &ObstacleSpec| o.velocity != [0.0, 0.0];

    let mut bounds = Bounds::empty();
    for (i, r) in sc.robots.iter().enumerate() {
        bounds.add((r.start[0], r.start[1]), r.radius);
        bounds.add((r.goal[0], r.goal[1]), r.radius);
        for s in data.path_of(i) {
            bounds.add((s.x, s.y), r.radius);
        }
    }
    for o in &sc.obstacles {
        let outer = o.safety.max(o.radius);
        bounds.add((o.center[0], o.center[1]), outer);
        bounds.add(obstacle_end(o), outer);
    }
    let bounds = bounds.padded(0.05);

    // Size the canvas to the data's shape, then fit the ranges exactly to
    // the plotting area the title left, so a metre is as long across as up.
    let (plot_w, _) = plotting_pixels((WIDTH - KEY_WIDTH, 0));
    let aspect = (bounds.y1 - bounds.y0) / (bounds.x1 - bounds.x0);
    let plot_h = (plot_w as f64 * aspect).clamp(360.0, 1100.0) as u32;
    let height = plot_h + 2 * MARGIN + X_LABEL_AREA + 2 * TITLE_FONT;

    let root = SVGBackend::new(path, (WIDTH, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let title = format!("{}: robot paths", data.name());
    let (plot_area, key_area) = root
        .titled(&title, title_style())?
        .split_horizontally(WIDTH - KEY_WIDTH);
    let (pw, ph) = plotting_pixels(plot_area.dim_in_pixel());
    let b = bounds.fit_equal_aspect(pw, ph);
    let mut chart = chart_on(&plot_area, b.x0..b.x1, b.y0..b.y1)?;
    debug_assert_eq!(chart.plotting_area().dim_in_pixel(), (pw, ph));
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", LABEL_FONT))
        .light_line_style(BLACK.mix(0.04))
        .draw()?;

    // Obstacles first, so paths are drawn over them.
    for o in &sc.obstacles {
        let mut places = vec![((o.center[0], o.center[1]), 1.0)];
        if moves(o) {
            places.push((obstacle_end(o), 0.35));
        }
        for (c, alpha) in &places {
            chart.draw_series(std::iter::once(Polygon::new(
                circle(*c, o.radius),
                OBSTACLE_BODY.mix(*alpha).filled(),
            )))?;
            chart.draw_series(
                dashed_circle(*c, o.safety)
                    .into_iter()
                    .map(|d| PathElement::new(d, OBSTACLE_SECURITY.mix(*alpha).stroke_width(1))),
            )?;
        }
        if moves(o) {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![places[0].0, places[1].0],
                OBSTACLE_SECURITY.mix(0.5).stroke_width(1),
            )))?;
        }
    }

    let n = data.robots();
    let mut key: Vec<(String, Key)> = Vec::new();
    // About ten bodies per path: enough to show spacing, few enough to read.
    let every = (data.last_tick / 10).max(1);
    for (i, spec) in sc.robots.iter().enumerate() {
        let colour = colour(i);
        let points: Vec<&PathPoint> = data.path_of(i).collect();
        for s in points
            .iter()
            .filter(|s| s.tick % every == 0 || s.tick == data.last_tick)
        {
            chart.draw_series(std::iter::once(PathElement::new(
                circle((s.x, s.y), spec.radius),
                colour.mix(0.45).stroke_width(1),
            )))?;
        }
        chart.draw_series(LineSeries::new(
            points.iter().map(|s| (s.x, s.y)),
            colour.stroke_width(2),
        ))?;
        let start = (spec.start[0], spec.start[1]);
        let goal = (spec.goal[0], spec.goal[1]);
        chart.draw_series(std::iter::once(
            EmptyElement::at(start) + Rectangle::new([(-5, -5), (5, 5)], colour.filled()),
        ))?;
        chart.draw_series(std::iter::once(Cross::new(goal, 6, colour.stroke_width(2))))?;
        if n <= MAX_LEGEND_ROBOTS {
            key.push((format!("robot {i}"), Key::Line(colour.stroke_width(2))));
        } else {
            // No room for a key entry per robot: name each at its start.
            chart.draw_series(std::iter::once(
                EmptyElement::at(start)
                    + Text::new(format!("{i}"), (7, -16), ("sans-serif", 13).into_font()),
            ))?;
        }
    }
    if n > MAX_LEGEND_ROBOTS {
        key.push((
            "robot path (id at start)".into(),
            Key::Line(BLACK.stroke_width(2)),
        ));
    }
    key.push(("start".into(), Key::Square(BLACK.filled())));
    key.push(("goal".into(), Key::Cross(BLACK.stroke_width(2))));
    let body = if every == 1 {
        "robot body, every tick".to_string()
    } else {
        format!("robot body, every {every} ticks")
    };
    key.push((body, Key::Ring(BLACK.mix(0.45).stroke_width(1))));
    if !sc.obstacles.is_empty() {
        key.push(("obstacle body".into(), Key::Square(OBSTACLE_BODY.filled())));
        key.push((
            "obstacle security radius".into(),
            Key::Dashed(OBSTACLE_SECURITY.stroke_width(1)),
        ));
    }
    if sc.obstacles.iter().any(moves) {
        key.push((
            "(pale: obstacle at the end)".into(),
            Key::Square(OBSTACLE_BODY.mix(0.35).filled()),
        ));
    }
    draw_key(&key_area, &key)?;
    root.present()?;
    Ok(())
}

// ---------------------------------------------------------------------------
// objective.svg, distance.svg, latency.svg

/// The tick axis' range; never empty, so one-tick runs still get axes.
fn tick_range(data: &RunData) -> std::ops::Range<u64> {
    0..data.last_tick.max(1)
}

fn plot_objective(data: &RunData, path: &Path) -> Result<()> {
    let title = if data.robots() > MAX_LEGEND_ROBOTS {
        format!(
            "{}: objective g per tick (colours as in trajectories.svg)",
            data.name()
        )
    } else {
        format!("{}: objective g per tick", data.name())
    };
    let (root, area) = titled_canvas(path, &title)?;
    let g_max = data
        .points
        .iter()
        .filter_map(|s| s.g)
        .fold(0.0f64, f64::max);
    let g_min = data
        .points
        .iter()
        .filter_map(|s| s.g)
        .fold(0.0f64, f64::min);
    let top = if g_max > 0.0 { g_max * 1.05 } else { 1.0 };
    let mut chart = chart_on(&area, tick_range(data), g_min..top)?;
    chart
        .configure_mesh()
        .x_desc("time step (tick)")
        .y_desc("objective g (weighted cost)")
        .label_style(("sans-serif", LABEL_FONT))
        .draw()?;

    let n = data.robots();
    for i in 0..n {
        let colour = colour(i);
        // Break the line where the robot had no plan rather than bridge the
        // gap, so a planner outage shows.
        let mut runs: Vec<Vec<(u64, f64)>> = Vec::new();
        let mut last: Option<u64> = None;
        for s in data.path_of(i) {
            let Some(g) = s.g else {
                last = None;
                continue;
            };
            if last.is_none_or(|t| s.tick != t + 1) {
                runs.push(Vec::new());
            }
            if let Some(run) = runs.last_mut() {
                run.push((s.tick, g));
            }
            last = Some(s.tick);
        }
        for (k, run) in runs.into_iter().enumerate() {
            let line =
                chart.draw_series(LineSeries::new(run, colour.stroke_width(2)).point_size(2))?;
            if k == 0 && n <= MAX_LEGEND_ROBOTS {
                line.label(format!("robot {i}"))
                    .legend(swatch(colour.stroke_width(2)));
            }
        }
    }
    if n <= MAX_LEGEND_ROBOTS {
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    root.present()?;
    Ok(())
}

/// The closest pair of robots at one tick.
fn min_pair_distance(at_tick: &[&PathPoint]) -> Option<f64> {
    let mut best: Option<f64> = None;
    for (k, a) in at_tick.iter().enumerate() {
        for b in &at_tick[k + 1..] {
            let d = (a.x - b.x).hypot(a.y - b.y);
            best = Some(best.map_or(d, |m| m.min(d)));
        }
    }
    best
}

fn plot_distance(data: &RunData, path: &Path) -> Result<()> {
    let sc = &data.scenario;
    let mut series: Vec<(u64, f64)> = Vec::new();
    let mut k = 0;
    while k < data.points.len() {
        let tick = data.points[k].tick;
        let at: Vec<&PathPoint> = data.points[k..]
            .iter()
            .take_while(|s| s.tick == tick)
            .collect();
        k += at.len();
        if let Some(d) = min_pair_distance(&at) {
            series.push((tick, d));
        }
    }
    // Bodies touch when centres are closer than the two radii summed; the
    // smallest such sum over pairs is the two smallest radii.
    let mut radii: Vec<f64> = sc.robots.iter().map(|r| r.radius).collect();
    radii.sort_by(f64::total_cmp);
    let collision = radii.get(..2).map(|r| r[0] + r[1]);
    let safety = sc.planner.robot_safety;

    let closest = series.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1));
    let title = match (data.robots(), closest) {
        (0 | 1, _) => format!("{}: one robot: no distances", data.name()),
        (_, None) => format!("{}: closest robot pair: no data", data.name()),
        (_, Some((t, d))) => {
            format!(
                "{}: closest robot pair per tick (min {d:.3} m at tick {t})",
                data.name()
            )
        }
    };
    let (root, area) = titled_canvas(path, &title)?;
    let d_max = series
        .iter()
        .map(|p| p.1)
        .fold(safety.max(collision.unwrap_or(0.0)), f64::max);
    let mut chart = chart_on(&area, tick_range(data), 0.0..(d_max * 1.1).max(0.1))?;
    chart
        .configure_mesh()
        .x_desc("time step (tick)")
        .y_desc("min centre distance (m)")
        .label_style(("sans-serif", LABEL_FONT))
        .draw()?;
    let ticks = tick_range(data);
    let flat = |y: f64| vec![(ticks.start, y), (ticks.end, y)];
    if !series.is_empty() {
        chart
            .draw_series(LineSeries::new(series, BLUE.stroke_width(2)).point_size(2))?
            .label("closest pair")
            .legend(swatch(BLUE.stroke_width(2)));
    }
    let safety_style = RGBColor(230, 140, 0).stroke_width(2);
    chart
        .draw_series(DashedLineSeries::new(flat(safety), 8, 5, safety_style))?
        .label(format!("robot_safety ({safety} m)"))
        .legend(swatch(safety_style));
    if let Some(c) = collision {
        let collision_style = RED.stroke_width(2);
        chart
            .draw_series(DashedLineSeries::new(flat(c), 3, 3, collision_style))?
            .label(format!("collision ({c:.3} m)"))
            .legend(swatch(collision_style));
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    root.present()?;
    Ok(())
}

fn plot_latency(data: &RunData, path: &Path) -> Result<()> {
    let mut rt = data.round_trips.clone();
    rt.sort_by(f64::total_cmp);
    let (Some(p50), Some(p99), Some(&max)) = (
        stats::quantile(&rt, 0.5),
        stats::quantile(&rt, 0.99),
        rt.last(),
    ) else {
        // Still write the figure, saying why it is blank; the report's
        // percentiles, when it has any, are the next best thing.
        let summary = data.report.latency_us.round_trip;
        let report = if summary.p50 > 0.0 {
            format!(
                " (report.json: p50 {:.0} µs, p99 {:.0} µs)",
                summary.p50, summary.p99
            )
        } else {
            String::new()
        };
        let title = format!(
            "{}: round trip: no data in latency.csv{report}",
            data.name()
        );
        let (root, area) = titled_canvas(path, &title)?;
        let mut chart = chart_on(&area, log_axis(1.0, 1000.0), 0.0..1.0)?;
        latency_mesh(&mut chart)?;
        root.present()?;
        return Ok(());
    };
    let title = format!(
        "{}: round trip per tick, n = {} (p50 {p50:.0} µs, p99 {p99:.0} µs, max {max:.0} µs)",
        data.name(),
        rt.len()
    );
    let (root, area) = titled_canvas(path, &title)?;
    // Log scale: round trips have a long tail (p99 is often 10x p50), which
    // a linear axis would squeeze the body of the distribution into.
    let lo = rt[0].max(0.1) / 1.5;
    let hi = (max * 1.5).max(lo * 10.0);
    let mut chart = chart_on(&area, log_axis(lo, hi), 0.0..1.02)?;
    latency_mesh(&mut chart)?;
    // Empirical CDF as a step line: the fraction of ticks at or below x.
    let n = rt.len() as f64;
    let mut steps = vec![(lo, 0.0)];
    for (i, v) in rt.iter().enumerate() {
        let v = v.max(lo);
        steps.push((v, i as f64 / n));
        steps.push((v, (i + 1) as f64 / n));
    }
    steps.push((hi, 1.0));
    chart
        .draw_series(LineSeries::new(steps, BLUE.stroke_width(2)))?
        .label("empirical CDF")
        .legend(swatch(BLUE.stroke_width(2)));
    for (name, v, colour) in [("p50", p50, RGBColor(0, 150, 0)), ("p99", p99, RED)] {
        let style = colour.stroke_width(1);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(v, 0.0), (v, 1.02)],
                6,
                4,
                style,
            ))?
            .label(format!("{name} ({v:.0} µs)"))
            .legend(swatch(style));
    }
    draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    root.present()?;
    Ok(())
}

/// A log axis over `lo..hi` labelled at 1-2-5 steps with a light line at
/// each integer multiple of a decade. plotters' own log key points crowd
/// together near each decade and print "10.0".
fn log_axis(lo: f64, hi: f64) -> WithKeyPoints<LogCoord<f64>> {
    let mut bold = Vec::new();
    let mut light = Vec::new();
    let mut decade = 10f64.powf(lo.log10().floor());
    while decade <= hi {
        for m in 1..10 {
            let v = decade * m as f64;
            if (lo..=hi).contains(&v) {
                if [1, 2, 5].contains(&m) {
                    bold.push(v);
                } else {
                    light.push(v);
                }
            }
        }
        decade *= 10.0;
    }
    (lo..hi)
        .log_scale()
        .with_key_points(bold)
        .with_light_points(light)
}

fn latency_mesh<X, Y>(chart: &mut ChartContext<'_, SVGBackend<'_>, Cartesian2d<X, Y>>) -> Result<()>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc("round trip (µs)")
        // The log axis' own labels print "10.0", "100.0"; µs need no decimals
        // past the first decade.
        .x_label_formatter(&|v| {
            if *v >= 10.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.1}")
            }
        })
        .y_desc("fraction of ticks ≤ x")
        .label_style(("sans-serif", LABEL_FONT))
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENARIO: &str = r#"
name = "tiny"
seed = 1

[world]
dt = 1.0
max_ticks = 10

[planner]
weights = [0.4, 0.3, 0.3]
robot_safety = 0.25

[[robots]]
start = [0.0, 0.0]
goal = [1.0, 1.0]
radius = 0.1

[[robots]]
start = [1.0, 0.0]
goal = [0.0, 1.0]
radius = 0.12

[[obstacles]]
center = [0.5, 0.5]
radius = 0.1
safety = 0.25
velocity = [0.01, 0.0]
"#;

    fn trajectory() -> String {
        let mut t = String::from("tick,robot,x,y,theta,g,g1,g2,g3\n");
        for tick in 0..=4u32 {
            let s = tick as f64 / 4.0;
            // The final tick has no plan: empty g cells, as the world writes.
            let g = |d: f64| {
                if tick == 4 {
                    ",,,".to_string()
                } else {
                    format!("{},{d},0,0", 0.4 * d)
                }
            };
            t += &format!("{tick},0,{s},{},0.78,{}\n", s * 0.9, g(1.4 * (1.0 - s)));
            t += &format!("{tick},1,{},{s},2.3,{}\n", 1.0 - s, g(1.4 * (1.0 - s)));
        }
        t
    }

    /// A report of `robots` robots whose round trip p50 / p99 are given.
    fn report(robots: usize, p50: f64, p99: f64) -> String {
        let mut r = Report::nothing_seen("tiny", "t", run_dir::Outcome::Finished);
        r.robots = robots;
        r.latency_us.round_trip.p50 = p50;
        r.latency_us.round_trip.p99 = p99;
        serde_json::to_string(&r).unwrap()
    }

    const LATENCY: &str = "tick,plans,round_trip_us,down_max_us,compute_max_us,up_max_us\n\
        0,2,45.5,10,20,5\n1,2,38.0,9,19,5\n2,2,310.0,200,20,5\n3,2,41.0,10,20,5\n";

    fn run_dir(files: &[(&str, &str)]) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        for (name, text) in files {
            std::fs::write(dir.path().join(name), text).unwrap();
        }
        dir
    }

    fn full_run_dir() -> tempfile::TempDir {
        let t = trajectory();
        run_dir(&[
            ("scenario.toml", SCENARIO),
            ("trajectory.csv", &t),
            ("report.json", &report(2, 40.0, 300.0)),
            ("latency.csv", LATENCY),
        ])
    }

    fn svg(path: &Path) -> String {
        let text = std::fs::read_to_string(path).unwrap();
        assert!(text.contains("<svg"), "{} is not SVG", path.display());
        assert!(
            text.trim_end().ends_with("</svg>"),
            "{} is cut short",
            path.display()
        );
        text
    }

    #[test]
    fn writes_four_labelled_svgs() {
        let dir = full_run_dir();
        let written = plot_run(dir.path()).unwrap();
        let names: Vec<_> = written
            .iter()
            .map(|p| p.file_name().unwrap().to_str().unwrap())
            .collect();
        assert_eq!(
            names,
            [
                "trajectories.svg",
                "objective.svg",
                "distance.svg",
                "latency.svg"
            ]
        );
        for p in &written {
            assert_eq!(p.parent(), Some(dir.path()));
        }

        let traj = svg(&written[0]);
        for label in [
            "x (m)",
            "y (m)",
            "robot 0",
            "robot 1",
            "start",
            "goal",
            "tiny: robot paths",
        ] {
            assert!(traj.contains(label), "trajectories.svg lacks {label:?}");
        }
        // The obstacle body is drawn as a filled polygon.
        assert!(traj.contains("<polygon"));

        let obj = svg(&written[1]);
        for label in ["time step (tick)", "objective g", "robot 1"] {
            assert!(obj.contains(label), "objective.svg lacks {label:?}");
        }

        let dist = svg(&written[2]);
        for label in [
            "time step (tick)",
            "min centre distance (m)",
            "robot_safety",
            "collision",
        ] {
            assert!(dist.contains(label), "distance.svg lacks {label:?}");
        }
        // Radii 0.1 and 0.12 touch at 0.22 m.
        assert!(dist.contains("collision (0.220 m)"));

        let lat = svg(&written[3]);
        for label in ["round trip (µs)", "n = 4", "p99"] {
            assert!(lat.contains(label), "latency.svg lacks {label:?}");
        }
    }

    #[test]
    fn one_robot_and_no_latency_rows_still_plot() {
        let scenario = SCENARIO.split("[[robots]]").collect::<Vec<_>>();
        // Keep the first robot and the obstacle.
        let one = format!(
            "{}[[robots]]{}[[obstacles]]{}",
            scenario[0],
            scenario[1],
            SCENARIO.split("[[obstacles]]").nth(1).unwrap()
        );
        let traj: String = trajectory()
            .lines()
            .filter(|l| !l.contains(",1,"))
            .map(|l| format!("{l}\n"))
            .collect();
        let dir = run_dir(&[
            ("scenario.toml", &one),
            ("trajectory.csv", &traj),
            ("report.json", &report(1, 40.0, 300.0)),
            (
                "latency.csv",
                "tick,plans,round_trip_us,down_max_us,compute_max_us,up_max_us\n",
            ),
        ]);
        let written = plot_run(dir.path()).unwrap();
        assert!(svg(&written[2]).contains("one robot: no distances"));
        let lat = svg(&written[3]);
        assert!(lat.contains("no data"));
        assert!(lat.contains("p50 40 µs"));
    }

    #[test]
    fn errors_name_the_file() {
        let t = trajectory();
        let report = report(2, 40.0, 300.0);
        let full = [
            ("scenario.toml", SCENARIO),
            ("trajectory.csv", t.as_str()),
            ("report.json", report.as_str()),
            ("latency.csv", LATENCY),
        ];
        for missing in [
            "scenario.toml",
            "trajectory.csv",
            "report.json",
            "latency.csv",
        ] {
            let files: Vec<_> = full.iter().copied().filter(|f| f.0 != missing).collect();
            let dir = run_dir(&files);
            let err = format!("{:#}", plot_run(dir.path()).err().unwrap());
            assert!(err.contains(missing), "{err}");
        }

        let garbled = t.replacen("0.25,", "zero.25,", 1);
        let dir = run_dir(&[
            ("scenario.toml", SCENARIO),
            ("trajectory.csv", &garbled),
            ("report.json", &report),
            ("latency.csv", LATENCY),
        ]);
        let err = format!("{:#}", plot_run(dir.path()).err().unwrap());
        assert!(
            err.contains("trajectory.csv:4") && err.contains("zero.25"),
            "{err}"
        );

        let dir = run_dir(&[
            ("scenario.toml", SCENARIO),
            ("trajectory.csv", &t),
            ("report.json", "{not json"),
            ("latency.csv", LATENCY),
        ]);
        let err = format!("{:#}", plot_run(dir.path()).err().unwrap());
        assert!(err.contains("report.json"), "{err}");

        let dir = run_dir(&[
            ("scenario.toml", SCENARIO),
            ("trajectory.csv", &t),
            ("report.json", &report),
            ("latency.csv", "tick,plans\n"),
        ]);
        let err = format!("{:#}", plot_run(dir.path()).err().unwrap());
        assert!(
            err.contains("latency.csv:1") && err.contains("round_trip_us"),
            "{err}"
        );
    }

    #[test]
    fn equal_aspect_keeps_metres_per_pixel() {
        let b = Bounds {
            x0: 0.0,
            x1: 4.0,
            y0: 0.0,
            y1: 1.0,
        }
        .fit_equal_aspect(800, 400);
        let per_x = (b.x1 - b.x0) / 800.0;
        let per_y = (b.y1 - b.y0) / 400.0;
        assert!((per_x - per_y).abs() < 1e-12);
        // The data still fits, centred.
        assert!(b.x0 <= 0.0 && b.x1 >= 4.0 && b.y0 <= 0.0 && b.y1 >= 1.0);
        assert!(((b.y0 + b.y1) / 2.0 - 0.5).abs() < 1e-12);
    }

    #[test]
    fn circles_are_in_data_coordinates() {
        let c = circle((1.0, 2.0), 0.5);
        assert_eq!(c.len(), CIRCLE_POINTS + 1);
        let (first, last) = (c[0], c[CIRCLE_POINTS]);
        assert!((first.0 - last.0).abs() < 1e-12 && (first.1 - last.1).abs() < 1e-12);
        for (x, y) in &c {
            assert!(((x - 1.0).hypot(y - 2.0) - 0.5).abs() < 1e-12);
        }
        assert_eq!(dashed_circle((0.0, 0.0), 1.0).len(), CIRCLE_POINTS / 2);
    }

    #[test]
    fn palette_colours_are_distinct() {
        let colours: Vec<_> = (0..40).map(colour).map(|c| (c.0, c.1, c.2)).collect();
        let mut unique = colours.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), colours.len());
    }
}
