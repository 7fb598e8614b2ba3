//! The generator of `scenarios/bench/`: pure functions from a few numbers
//! to scenario TOML, so the benchmark files are reproducible and a unit test
//! can check that the committed files are exactly what this code writes.
//! `fleet suite --write-scenarios scenarios/bench` writes them.

use std::f64::consts::PI;
use std::fmt::Write as _;

/// Metres per tick, the paper's step radius and the scenario default.
const STEP: f64 = 0.146;
/// Body radius of every robot in the suite.
const ROBOT_RADIUS: f64 = 0.1;
/// Security radius minus body radius of every obstacle: the robot's body
/// (0.1 m) plus 0.05 m, as in the paper examples.
const SECURITY: f64 = 0.15;

/// Every benchmark scenario as (name, TOML text), in the suite's order.
pub fn all() -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = [8, 16, 32, 64, 128]
        .into_iter()
        .map(|n| (format!("circle-{n}"), circle(n)))
        .collect();
    out.push(("crossing-16".into(), crossing(16, 14, 16)));
    out.push(("crossing-32".into(), crossing(32, 48, 32)));
    out.push(("doorway".into(), doorway()));
    out.push(("moving-crossing".into(), moving_crossing()));
    out.push(("formation-6".into(), formation(6)));
    out.push(("dense-16".into(), field("dense", 16, 22, 116)));
    out.push(("dense-32".into(), field("dense", 32, 64, 132)));
    out.push(("lanes-20".into(), counterflow(20)));
    // Point kinematics, as ORCA assumes: the same scenarios, turning free.
    let point: Vec<(String, String)> = ["circle-8", "formation-6", "dense-16", "lanes-20"]
        .iter()
        .map(|name| {
            let text = &out.iter().find(|(n, _)| n == name).expect("listed above").1;
            point_kinematics(name, text)
        })
        .collect();
    out.extend(point);
    out
}

/// `text` (scenario `name`) with point kinematics, as `<name>-point`.
fn point_kinematics(name: &str, text: &str) -> (String, String) {
    let renamed = format!("{name}-point");
    let text = text
        .replace("kinematics = \"unicycle\"", "kinematics = \"point\"")
        .replace(
            &format!("name = \"{name}\""),
            &format!("name = \"{renamed}\""),
        );
    (renamed, text)
}

/// A tight formation: `n` robots on a circle of radius 2.5 m drive to the
/// corners of a regular polygon whose sides are 0.3 m, less than two body
/// widths (0.4 m), with four obstacles on the way in.
pub fn formation(n: usize) -> String {
    let side = 0.3;
    let ring = side / (2.0 * (PI / n as f64).sin());
    let comment = [
        format!("A tight formation: {n} robots on a circle of radius 2.5 m each drive to a"),
        format!(
            "corner of a regular {n}-gon of side {side} m (ring radius {} m), less",
            num(ring)
        ),
        "than two body widths apart, past four obstacles of radius 0.15 m at".into(),
        "radius 1.3 m between the robots' paths.".into(),
        "max_ticks: 3 × the straight path / 0.146 + 100.".into(),
    ];
    let mut s = header(
        &comment,
        &format!("formation-{n}"),
        6,
        generous_ticks(2.5 + ring),
    );
    for i in 0..n {
        let a = 2.0 * PI * i as f64 / n as f64;
        // The goal opposite the start: every path crosses the formation.
        let g = a + PI;
        robot(
            &mut s,
            rounded([2.5 * a.cos(), 2.5 * a.sin()]),
            rounded([ring * g.cos(), ring * g.sin()]),
        );
    }
    for k in 0..4 {
        let a = PI / 4.0 + k as f64 * PI / 2.0;
        obstacle(&mut s, rounded([1.3 * a.cos(), 1.3 * a.sin()]), 0.15);
    }
    s
}

/// Opposing lane flows: `n / 2` robots drive east and `n / 2` west in the
/// same two lanes 0.6 m apart, five per lane and direction 0.6 m apart, so
/// the flows meet head on in the middle.
pub fn counterflow(n: usize) -> String {
    let per_lane = n / 4;
    let comment = [
        format!(
            "Opposing lane flows: {} robots drive east and {} west in the same two",
            n / 2,
            n / 2
        ),
        format!("lanes (y = ±0.3 m), {per_lane} per lane and direction, 0.6 m apart; each"),
        "travels 9 m and the flows meet head on around x = 0.".into(),
        "max_ticks: 3 × the straight path / 0.146 + 100.".into(),
    ];
    let mut s = header(&comment, &format!("lanes-{n}"), 20, generous_ticks(9.0));
    for &y in &lanes(2, 0.6) {
        for k in 0..per_lane {
            let x = -3.0 - 0.6 * k as f64;
            robot(&mut s, rounded([x, y]), rounded([x + 9.0, y]));
        }
        for k in 0..per_lane {
            let x = 3.0 + 0.6 * k as f64;
            robot(&mut s, rounded([x, y]), rounded([x - 9.0, y]));
        }
    }
    s
}

/// The large scenarios built into every binary (`fleet run circle-256`),
/// as (name, TOML text); written beside the suite's.
pub fn built_in() -> Vec<(String, String)> {
    let note = |name: &str| format!("# Built in: `fleet run {name}` runs it with no file.\n");
    let mut out: Vec<(String, String)> = [256, 512]
        .into_iter()
        .map(|n| {
            let name = format!("circle-{n}");
            let text = circle(n).replace(SUITE_NOTE, &note(&name));
            (name, text)
        })
        .collect();
    let name = "warehouse-1024".to_string();
    let text = warehouse(WAREHOUSE_SEED).replace(SUITE_NOTE, &note(&name));
    out.push((name, text));
    out
}

/// The radius of the circle an antipodal swap of `n` robots starts on.
pub fn circle_radius(n: usize) -> f64 {
    n as f64 * 0.05 + 1.0
}

/// A tick budget three times what the longest straight path needs, plus
/// 100: room for detours and waiting, still a bounded run.
fn generous_ticks(longest: f64) -> u64 {
    (3.0 * longest / STEP).ceil() as u64 + 100
}

/// A number as TOML writes it: rounded to a micrometre (so the files read
/// well and are stable), always with a decimal point, never `-0.0`.
fn num(x: f64) -> String {
    let r = (x * 1e6).round() / 1e6;
    let r = if r == 0.0 { 0.0 } else { r };
    let s = format!("{r}");
    if s.contains('.') {
        s
    } else {
        s + ".0"
    }
}

fn point(p: [f64; 2]) -> String {
    format!("[{}, {}]", num(p[0]), num(p[1]))
}

/// Rounds a point the way `num` writes it, so derived values (a goal as
/// the negated start) are exact in the file too.
fn rounded(p: [f64; 2]) -> [f64; 2] {
    // `+ 0.0` turns -0.0 into 0.0.
    p.map(|v| (v * 1e6).round() / 1e6 + 0.0)
}

/// The last line of a suite scenario's header.
const SUITE_NOTE: &str = "# `fleet suite` sets `planner.algorithm` per run.\n";

/// The header every file shares: its comment, name, seed, world, planner.
fn header(comment: &[String], name: &str, seed: u64, max_ticks: u64) -> String {
    let mut s = String::new();
    for line in comment {
        if line.is_empty() {
            s += "#\n";
        } else {
            let _ = writeln!(s, "# {line}");
        }
    }
    s += "#\n# Generated by `fleet suite --write-scenarios scenarios/bench`\n";
    s += "# (src/suite/scenarios.rs); change the generator, not this file.\n";
    s += SUITE_NOTE;
    let _ = write!(
        s,
        "name = \"{name}\"\nseed = {seed}\n\n[world]\ndt = 1.0\nmax_ticks = {max_ticks}\n\
         goal_tolerance = 0.1\nkinematics = \"unicycle\"\n\n[planner]\nsafety = \"bvc\"\n\
         step_radius = {}\n",
        num(STEP)
    );
    s
}

fn robot(s: &mut String, start: [f64; 2], goal: [f64; 2]) {
    let heading = (goal[1] - start[1]).atan2(goal[0] - start[0]);
    let _ = write!(
        s,
        "\n[[robots]]\nstart = {}\ngoal = {}\nheading = {}\nradius = {}\n",
        point(start),
        point(goal),
        num(heading),
        num(ROBOT_RADIUS)
    );
}

/// A static obstacle; its security radius is the body plus `SECURITY`.
fn obstacle(s: &mut String, center: [f64; 2], radius: f64) {
    let _ = write!(
        s,
        "\n[[obstacles]]\ncenter = {}\nradius = {}\nsafety = {}\n",
        point(center),
        num(radius),
        num(radius + SECURITY)
    );
}

/// Antipodal circle swap: `n` robots evenly on a circle of radius
/// n·0.05 + 1 m, each driving to the diametrically opposite point, so all
/// paths meet in the centre.
pub fn circle(n: usize) -> String {
    let r = circle_radius(n);
    let comment = [
        format!("Antipodal circle swap: {n} robots (radius 0.1 m) evenly on a circle"),
        format!(
            "of radius {n}·0.05 + 1 = {} m, robot i at angle 2πi/{n}, each",
            num(r)
        ),
        "heading for the diametrically opposite point, so every straight path".into(),
        "crosses the centre. max_ticks: 3 × diameter / 0.146 + 100.".into(),
    ];
    let mut s = header(&comment, &format!("circle-{n}"), 1, generous_ticks(2.0 * r));
    for i in 0..n {
        let a = 2.0 * PI * i as f64 / n as f64;
        let start = rounded([r * a.cos(), r * a.sin()]);
        robot(&mut s, start, rounded([-start[0], -start[1]]));
    }
    s
}

/// SplitMix64 (Steele et al. 2014): the field's random numbers. Written out
/// rather than taken from a crate so the committed files can never change
/// with a dependency's version.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * unit
    }
}

/// Lane offsets of `n` robots `spacing` apart, centred on 0.
fn lanes(n: usize, spacing: f64) -> Vec<f64> {
    (0..n)
        .map(|i| (i as f64 - (n as f64 - 1.0) / 2.0) * spacing)
        .collect()
}

/// Smallest gap between two obstacle bodies in a random field: two robot
/// bodies' width, so a robot fits between any two obstacles with room to
/// spare and security circles (body + 0.15 m) never overlap.
const FIELD_GAP: f64 = 0.4;

/// Up to `count` non-overlapping discs (centre, radius), radius in
/// [0.15, 0.3] m, inside the square |x|, |y| <= `half`, bodies at least
/// `FIELD_GAP` apart; drawn by rejection from `seed`.
fn random_field(seed: u64, count: usize, half: f64) -> Vec<([f64; 2], f64)> {
    let mut rng = SplitMix64(seed);
    let mut field: Vec<([f64; 2], f64)> = Vec::new();
    for _ in 0..100_000 {
        if field.len() == count {
            break;
        }
        let radius = (rng.uniform(0.15, 0.3) * 1e3).round() / 1e3;
        let c = [
            rng.uniform(-half + radius, half - radius),
            rng.uniform(-half + radius, half - radius),
        ];
        let c = [(c[0] * 1e3).round() / 1e3, (c[1] * 1e3).round() / 1e3];
        let clear = field
            .iter()
            .all(|(o, r)| (o[0] - c[0]).hypot(o[1] - c[1]) >= r + radius + FIELD_GAP);
        if clear {
            field.push((c, radius));
        }
    }
    assert_eq!(
        field.len(),
        count,
        "the field does not fit {count} obstacles"
    );
    field
}

/// Two crossing flows through a random obstacle field: `robots / 2` drive
/// west to east in lanes 0.5 m apart, as many south to north, and the lanes
/// cross over a square field of `obstacles` random discs (seeded by `seed`).
pub fn crossing(robots: usize, obstacles: usize, seed: u64) -> String {
    field("crossing", robots, obstacles, seed)
}

/// [`crossing`] under the name `<kind>-<robots>`: `dense-16` is the same
/// layout with a denser field.
pub fn field(kind: &str, robots: usize, obstacles: usize, seed: u64) -> String {
    let per_flow = robots / 2;
    let lane = lanes(per_flow, 0.5);
    let span = lane[per_flow - 1];
    // The field covers the crossing and 0.5 m more; starts and goals sit
    // 1.5 m beyond its edge.
    let field_half = span + 0.5;
    let reach = field_half + 1.5;
    let comment = [
        format!("Two crossing flows through a random obstacle field: {per_flow} robots drive"),
        format!(
            "west to east (x = -{0} to {0}) in lanes y = -{1} .. {1}, 0.5 m apart,",
            num(reach),
            num(span)
        ),
        format!(
            "and {per_flow} drive south to north in lanes x = -{0} .. {0}. In the",
            num(span)
        ),
        format!(
            "square |x|, |y| <= {} m lie {obstacles} circular obstacles, radius",
            num(field_half)
        ),
        format!("0.15-0.3 m, bodies at least {FIELD_GAP} m apart, drawn by rejection with"),
        format!("SplitMix64 seed {seed}; security radius = body + 0.15 m."),
        "max_ticks: 3 × the straight path / 0.146 + 100.".into(),
    ];
    let mut s = header(
        &comment,
        &format!("{kind}-{robots}"),
        seed,
        generous_ticks(2.0 * reach),
    );
    for &y in &lane {
        robot(&mut s, [-reach, y], [reach, y]);
    }
    for &x in &lane {
        robot(&mut s, [x, -reach], [x, reach]);
    }
    for (c, r) in random_field(seed, obstacles, field_half) {
        obstacle(&mut s, c, r);
    }
    s
}

/// The warehouse: `AISLES` aisles `AISLE_PITCH` apart, each with
/// `PER_AISLE` robots `ROBOT_PITCH` apart. Between two aisles a row of
/// shelves, `RACK_PITCH` apart, with a cross-aisle between any two: a grid
/// of aisles.
const AISLES: usize = 32;
const PER_AISLE: usize = 32;
const AISLE_PITCH: f64 = 3.5;
const ROBOT_PITCH: f64 = 2.5;
const RACK_PITCH: f64 = 5.0;
/// A shelf is one disc. Two side by side, their security circles
/// overlapping, were tried first: the notch where the circles meet is a
/// local minimum of the objective, and a fifth of the fleet ended in one
/// (the method is local; SPEC.md). A convex shelf has no notch.
const SHELF_RADIUS: f64 = 0.8;
/// No robot's goal is nearer its start than this.
const FAR: f64 = 20.0;
const WAREHOUSE_SEED: u64 = 1024;

/// 1024 robots in the aisles of a warehouse, each sent to another robot's
/// cell at least `FAR` away (a seeded permutation, so no two share a goal).
pub fn warehouse(seed: u64) -> String {
    let robots = AISLES * PER_AISLE;
    let cells: Vec<[f64; 2]> = (0..AISLES)
        .flat_map(|a| (0..PER_AISLE).map(move |c| [c as f64 * ROBOT_PITCH, a as f64 * AISLE_PITCH]))
        .collect();
    let goals = far_permutation(&cells, FAR, seed);
    let length = (PER_AISLE - 1) as f64 * ROBOT_PITCH;
    let racks_per_row = (length / RACK_PITCH).ceil() as usize;
    let mut shelves = Vec::new();
    for row in 0..AISLES - 1 {
        let y = (row as f64 + 0.5) * AISLE_PITCH;
        for k in 0..racks_per_row {
            shelves.push([(k as f64 + 0.5) * RACK_PITCH - ROBOT_PITCH / 2.0, y]);
        }
    }
    let longest = cells
        .iter()
        .zip(&goals)
        .map(|(s, &g)| (cells[g][0] - s[0]).hypot(cells[g][1] - s[1]))
        .fold(0.0, f64::max);
    let comment = [
        format!("A warehouse: {robots} robots in {AISLES} aisles {AISLE_PITCH} m apart, {PER_AISLE} per aisle"),
                format!("{ROBOT_PITCH} m apart. Between two aisles a row of shelves every {RACK_PITCH} m, discs of"),
                format!("radius {SHELF_RADIUS} m ({} shelves); between shelves, cross-aisles.", shelves.len()),
        format!("Each robot's goal is another robot's cell at least {FAR} m away: a"),
        format!("permutation drawn with SplitMix64 seed {seed}."),
        "max_ticks: 3 × the longest straight path / 0.146 + 100.".into(),
    ];
    let mut s = header(&comment, "warehouse-1024", seed, generous_ticks(longest));
    for (start, &goal) in cells.iter().zip(&goals) {
        robot(&mut s, *start, cells[goal]);
    }
    for c in shelves {
        obstacle(&mut s, c, SHELF_RADIUS);
    }
    s
}

/// A permutation of `cells` sending each cell to one at least `far` away:
/// a shuffle, then each near pair mended by a swap that keeps both far.
fn far_permutation(cells: &[[f64; 2]], far: f64, seed: u64) -> Vec<usize> {
    let mut rng = SplitMix64(seed);
    let n = cells.len();
    let mut goal: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        goal.swap(i, j);
    }
    let is_far =
        |a: usize, b: usize| (cells[a][0] - cells[b][0]).hypot(cells[a][1] - cells[b][1]) >= far;
    for i in 0..n {
        let mut tries = 0;
        while !is_far(i, goal[i]) {
            let j = (rng.next_u64() % n as u64) as usize;
            if is_far(i, goal[j]) && is_far(j, goal[i]) {
                goal.swap(i, j);
            }
            tries += 1;
            assert!(tries < 100_000, "no far goal for cell {i}");
        }
    }
    goal
}

/// Body radius of a doorway wall post.
const POST_RADIUS: f64 = 0.15;
/// Surface-to-surface width of the door: under three robot diameters.
const DOOR: f64 = 0.55;

/// A wall of overlapping posts along x = 0 with one door in the middle;
/// eight robots west of it, each with its mirror image east of it as goal.
pub fn doorway() -> String {
    // Posts 0.28 m apart overlap (radius 0.15): the wall has no other gap.
    let spacing = 0.28;
    let first = DOOR / 2.0 + POST_RADIUS;
    let wall_end = 3.5;
    let per_side = ((wall_end - first) / spacing).floor() as usize + 1;
    let columns = [-1.5, -2.1];
    let rows = lanes(4, 0.6);
    let robots = columns.len() * rows.len();
    let longest = 2.0 * 2.1;
    // The door passes one robot at a time: 25 ticks more per robot.
    let max_ticks = generous_ticks(longest) + 25 * robots as u64;
    let last = first + (per_side - 1) as f64 * spacing;
    let comment = [
        format!(
            "A narrow doorway: a wall of {} overlapping posts (radius {}) along x = 0,",
            2 * per_side,
            num(POST_RADIUS)
        ),
        format!(
            "|y| from {} to {} m, with one door {DOOR} m wide (surface to surface)",
            num(first),
            num(last)
        ),
        format!("at y = 0. {robots} robots in two columns (x = -1.5, -2.1; y = -0.9 .. 0.9,"),
        "0.6 m apart) west of the wall; each goal is the start mirrored in the wall.".into(),
        "max_ticks: 3 × the straight path / 0.146 + 100, plus 25 per robot for".into(),
        "the queue at the door.".into(),
    ];
    let mut s = header(&comment, "doorway", 1, max_ticks);
    for &x in &columns {
        for &y in &rows {
            robot(&mut s, [x, y], [-x, y]);
        }
    }
    for k in 0..per_side {
        let y = first + k as f64 * spacing;
        obstacle(&mut s, [0.0, y], POST_RADIUS);
        obstacle(&mut s, [0.0, -y], POST_RADIUS);
    }
    s
}

/// A moving obstacle: either a constant velocity or a waypoint loop.
enum Motion {
    Velocity([f64; 2]),
    Waypoints(Vec<[f64; 2]>, f64),
}

fn moving_obstacle(s: &mut String, center: [f64; 2], radius: f64, motion: &Motion) {
    obstacle(s, center, radius);
    match motion {
        Motion::Velocity(v) => {
            let _ = writeln!(s, "velocity = {}", point(*v));
        }
        Motion::Waypoints(points, speed) => {
            let list: Vec<String> = points.iter().map(|p| point(*p)).collect();
            let _ = writeln!(
                s,
                "waypoints = [{}]\nspeed = {}",
                list.join(", "),
                num(*speed)
            );
        }
    }
}

/// Two crossing flows of six robots with four obstacles moving through
/// the crossing, all slower than the robots (0.146 m/s).
pub fn moving_crossing() -> String {
    let lane = lanes(6, 0.6);
    let reach = 3.5;
    // Paths chosen so the obstacles never meet each other: the shuttles
    // use disjoint segments, the straight movers pass them far apart in
    // time.
    let movers = [
        // Shuttles across the west-east flow, between two south-north lanes.
        (
            [-1.2, -1.8],
            0.2,
            Motion::Waypoints(vec![[-1.2, 0.3], [-1.2, -1.8]], 0.08),
        ),
        // Shuttles across the south-north flow, between two west-east lanes.
        (
            [1.8, 1.2],
            0.2,
            Motion::Waypoints(vec![[-0.6, 1.2], [1.8, 1.2]], 0.1),
        ),
        // Diagonally through the centre, south-west to north-east.
        ([-2.6, -2.6], 0.25, Motion::Velocity([0.05, 0.05])),
        // West across the south-north flow just after its start.
        ([2.0, -2.3], 0.25, Motion::Velocity([-0.07, 0.0])),
    ];
    let comment = [
        "A crossing with moving obstacles (paper remark a): 6 robots drive west".into(),
        format!(
            "to east (x = -{0} to {0}) in lanes y = -1.5 .. 1.5, 0.6 m apart, and",
            num(reach)
        ),
        "6 drive south to north in lanes x = -1.5 .. 1.5. Four obstacles move".into(),
        "through the crossing slower than the robots (0.146 m/s): two shuttle".into(),
        "between waypoints (0.08 and 0.1 m/s), two move in straight lines".into(),
        "(0.071 and 0.07 m/s). max_ticks: 3 × the straight path / 0.146 + 100.".into(),
    ];
    let mut s = header(&comment, "moving-crossing", 1, generous_ticks(2.0 * reach));
    for &y in &lane {
        robot(&mut s, [-reach, y], [reach, y]);
    }
    for &x in &lane {
        robot(&mut s, [x, -reach], [x, reach]);
    }
    for (center, radius, motion) in &movers {
        moving_obstacle(&mut s, *center, *radius, motion);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::scenario::{Safety, Scenario};

    fn parse(name: &str, text: &str) -> Scenario {
        Scenario::parse(text, name).unwrap_or_else(|e| panic!("{name}: {e}"))
    }

    #[test]
    fn the_committed_files_are_what_the_generator_writes() {
        let generated = all();
        let names: Vec<&str> = generated.iter().map(|(n, _)| n.as_str()).collect();
        let committed: Vec<&str> = crate::suite::catalogue::SCENARIOS
            .iter()
            .map(|(n, _)| *n)
            .collect();
        assert_eq!(names, committed);
        for ((name, text), (_, file)) in generated.iter().zip(crate::suite::catalogue::SCENARIOS) {
            assert!(
                text == file,
                "scenarios/bench/{name}.toml differs from the generator; \
                 run `fleet suite --write-scenarios scenarios/bench`"
            );
        }
    }

    #[test]
    fn the_built_in_files_are_what_the_generator_writes() {
        for (name, text) in built_in() {
            let file = shared::scenario::builtin(&name)
                .unwrap_or_else(|| panic!("{name} is not built in"));
            assert!(
                text == file,
                "scenarios/bench/{name}.toml differs from the generator; \
                 run `fleet suite --write-scenarios scenarios/bench`"
            );
            assert_eq!(parse(&name, &text).name, name);
        }
    }

    /// 1024 robots, every goal another robot's start at least `FAR` away,
    /// no two goals the same, every body clear of every shelf's security
    /// circle, and no two shelves' security circles touching (so shelves
    /// are convex one by one).
    #[test]
    fn the_warehouse_follows_its_description() {
        let s = parse("warehouse-1024", &warehouse(WAREHOUSE_SEED));
        assert_eq!(s.robots.len(), 1024);
        assert!(s.obstacles.len() <= shared::world_state::MAX_OBSTACLES);
        let starts: Vec<[f64; 2]> = s.robots.iter().map(|r| r.start).collect();
        let mut goals: Vec<usize> = s
            .robots
            .iter()
            .map(|r| {
                starts
                    .iter()
                    .position(|p| *p == r.goal)
                    .expect("a goal is a start")
            })
            .collect();
        for (i, &g) in goals.iter().enumerate() {
            let d = (starts[g][0] - starts[i][0]).hypot(starts[g][1] - starts[i][1]);
            assert!(d >= FAR, "robot {i}'s goal is {d} m away");
        }
        goals.sort_unstable();
        goals.dedup();
        assert_eq!(goals.len(), 1024, "no two robots share a goal");
        for (k, o) in s.obstacles.iter().enumerate() {
            for p in &starts {
                let d = (o.center[0] - p[0]).hypot(o.center[1] - p[1]);
                assert!(d > o.safety + ROBOT_RADIUS, "a robot starts at shelf {k}");
            }
            for q in &s.obstacles[k + 1..] {
                let d = (o.center[0] - q.center[0]).hypot(o.center[1] - q.center[1]);
                assert!(d > o.safety + q.safety, "shelves {k} and another touch");
            }
        }
    }

    #[test]
    fn every_scenario_is_valid_and_uses_the_safety_layer() {
        for (name, text) in all() {
            let s = parse(&name, &text);
            assert_eq!(s.name, name);
            assert_eq!(s.planner.safety, Safety::Bvc, "{name}");
            assert!(text.contains("safety = \"bvc\""), "{name}: written out");
            assert!(
                !text.lines().any(|l| l.starts_with("algorithm")),
                "{name}: the suite sets it"
            );
            assert!(s.obstacles.len() <= 64, "{name}");
            for o in &s.obstacles {
                assert!((o.safety - o.radius - SECURITY).abs() < 1e-9, "{name}");
            }
            assert!(text.starts_with("# "), "{name}: a header comment");
        }
    }

    #[test]
    fn circles_follow_the_spec() {
        for n in [8, 16, 32, 64, 128] {
            let name = format!("circle-{n}");
            let s = parse(&name, &circle(n));
            let r = n as f64 * 0.05 + 1.0;
            assert_eq!(s.robots.len(), n);
            assert!(s.obstacles.is_empty());
            assert_eq!(s.planner.step_radius, 0.146);
            let straight = (2.0 * r / 0.146).ceil() as u64;
            assert!(
                s.world.max_ticks >= 3 * straight + 90 && s.world.max_ticks <= 3 * straight + 110,
                "{name}: max_ticks {}",
                s.world.max_ticks
            );
            for (i, robot) in s.robots.iter().enumerate() {
                assert_eq!(robot.radius, 0.1);
                let [x, y] = robot.start;
                assert!(
                    (x.hypot(y) - r).abs() < 1e-5,
                    "{name} robot {i} off the circle"
                );
                let a = 2.0 * PI * i as f64 / n as f64;
                assert!((x - r * a.cos()).abs() < 1e-5 && (y - r * a.sin()).abs() < 1e-5);
                assert_eq!(robot.goal, [-x, -y], "{name} robot {i}: goal opposite");
                let facing = (-y).atan2(-x);
                let turn = (robot.heading - facing + PI).rem_euclid(2.0 * PI) - PI;
                assert!(turn.abs() < 1e-5, "{name} robot {i} faces its goal");
            }
        }
    }

    #[test]
    fn crossing_fields_are_clear_and_bodies_apart() {
        for (robots, obstacles) in [(16, 14), (32, 48)] {
            let name = format!("crossing-{robots}");
            let s = parse(&name, &crossing(robots, obstacles, robots as u64));
            assert_eq!(s.robots.len(), robots);
            assert_eq!(s.obstacles.len(), obstacles);
            for (i, a) in s.obstacles.iter().enumerate() {
                assert!((0.15..=0.3).contains(&a.radius), "{name}");
                for b in &s.obstacles[i + 1..] {
                    let d = (a.center[0] - b.center[0]).hypot(a.center[1] - b.center[1]);
                    assert!(d >= a.radius + b.radius + FIELD_GAP - 1e-9, "{name}");
                }
                for r in &s.robots {
                    for p in [r.start, r.goal] {
                        let d = (a.center[0] - p[0]).hypot(a.center[1] - p[1]);
                        assert!(
                            d > a.safety + 1.0,
                            "{name}: a start or goal near an obstacle"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_doorway_wall_has_one_gap() {
        let s = parse("doorway", &doorway());
        let mut posts: Vec<f64> = s.obstacles.iter().map(|o| o.center[1]).collect();
        posts.sort_by(f64::total_cmp);
        let gaps: Vec<f64> = posts
            .windows(2)
            .map(|w| w[1] - w[0] - 2.0 * POST_RADIUS)
            .collect();
        let open: Vec<&f64> = gaps.iter().filter(|g| **g > 0.0).collect();
        assert_eq!(open.len(), 1, "one door: {gaps:?}");
        assert!((open[0] - DOOR).abs() < 1e-9);
        assert!(s.obstacles.iter().all(|o| o.center[0] == 0.0));
        assert!(s.robots.iter().all(|r| r.start[0] < 0.0 && r.goal[0] > 0.0));
    }

    #[test]
    fn moving_obstacles_are_slower_than_robots() {
        let s = parse("moving-crossing", &moving_crossing());
        assert!((2..=4).contains(&s.obstacles.len()));
        assert!(s.obstacles.iter().any(|o| !o.waypoints.is_empty()));
        assert!(s.obstacles.iter().any(|o| o.velocity != [0.0, 0.0]));
        for o in &s.obstacles {
            let speed = if o.waypoints.is_empty() {
                o.velocity[0].hypot(o.velocity[1])
            } else {
                o.speed
            };
            assert!(speed > 0.0 && speed < 0.146, "{o:?}");
        }
    }

    #[test]
    fn numbers_are_written_as_toml_floats() {
        assert_eq!(num(1.0), "1.0");
        assert_eq!(num(-0.0000001), "0.0");
        assert_eq!(num(0.146), "0.146");
        assert_eq!(num(-1.23456789), "-1.234568");
    }
}
