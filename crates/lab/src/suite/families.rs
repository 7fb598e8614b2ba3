//! Scenario families: kinds of scene, each drawn anew from a seed, so that
//! the planner is judged on scenes no one looked at while tuning it.
//! `fleet suite --family NAME --seeds A-B` runs one scene per seed; the
//! run's seed is the scene's seed too, so a (family, seed) names one run.
//!
//! Seeds [`TUNING_SEEDS`] are the ones to look at while designing a change;
//! [`HELD_OUT_SEEDS`] are the ones to report, measured only.

use crate::suite::scenarios::{
    generous_ticks, lanes, moving_obstacle, num, rounded, Draft, Motion, SplitMix64, ROBOT_RADIUS,
    SECURITY,
};
use std::f64::consts::PI;

/// Seeds to look at while designing a planning change.
pub const TUNING_SEEDS: std::ops::RangeInclusive<u32> = 1..=20;
/// Seeds to judge a planning change on: measured, never tuned against.
pub const HELD_OUT_SEEDS: std::ops::RangeInclusive<u32> = 1001..=1100;

/// A kind of scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// Robots converge from a wide ring onto goals on one or two small
    /// rings, arriving in any order, with or without obstacles on the way.
    Formation,
    /// Two groups swap ends through a corridor of random width and length.
    Corridor,
    /// Robots pass a wall through one gap, all one way or both ways.
    Bottleneck,
    /// Three or four groups from as many directions cross the middle.
    Crossing,
    /// Random starts and goals among random obstacles.
    Random,
    /// The antipodal circle swap with its starts jittered.
    Circle,
    /// Groups cross the middle while obstacles move through it.
    Traffic,
}

/// Every family, in the order the suite runs them.
pub const FAMILIES: [Family; 7] = [
    Family::Formation,
    Family::Corridor,
    Family::Bottleneck,
    Family::Crossing,
    Family::Random,
    Family::Circle,
    Family::Traffic,
];

impl Family {
    /// Its name on the command line and in rows (`-point` is added for
    /// point kinematics).
    pub fn name(self) -> &'static str {
        match self {
            Self::Formation => "formation",
            Self::Corridor => "corridor",
            Self::Bottleneck => "bottleneck",
            Self::Crossing => "crossing",
            Self::Random => "random",
            Self::Circle => "circle",
            Self::Traffic => "traffic",
        }
    }

    /// The family called `name`.
    pub fn named(name: &str) -> Option<Self> {
        FAMILIES.into_iter().find(|f| f.name() == name)
    }

    /// The scene of `seed`, unicycle robots, or point ones with `point`.
    pub fn scene(self, seed: u64, point: bool) -> Draft {
        let mut rng = SplitMix64(seed ^ FAMILY_SALT[self as usize]);
        let mut d = match self {
            Self::Formation => formation(&mut rng, seed),
            Self::Corridor => corridor(&mut rng, seed),
            Self::Bottleneck => bottleneck(&mut rng, seed),
            Self::Crossing => crossing(&mut rng, seed),
            Self::Random => random(&mut rng, seed),
            Self::Circle => circle(&mut rng, seed),
            Self::Traffic => traffic(&mut rng, seed),
        };
        d.scenario.name = self.name().to_string();
        if point {
            d = d.with_point_kinematics();
        }
        d
    }

    /// The name of its runs in rows: `corridor`, and `corridor-point` for
    /// point kinematics (as [`Draft::with_point_kinematics`] names them).
    pub fn run_name(self, point: bool) -> String {
        let suffix = if point { "-point" } else { "" };
        format!("{}{suffix}", self.name())
    }

    /// The scenario file of [`Family::scene`].
    pub fn text(self, seed: u64, point: bool) -> String {
        let note = format!(
            "# `fleet suite --family {} --seeds {seed}` draws it again.\n",
            self.name()
        );
        self.scene(seed, point)
            .text_by("# Drawn by crates/lab/src/suite/families.rs.\n", &note)
    }
}

/// Mixed into the seed per family, so that seed 7 of two families are
/// unrelated draws.
const FAMILY_SALT: [u64; 7] = [
    0x1f0a_7d3c_55e1_0001,
    0x2c94_1b6e_03a7_0002,
    0x3b27_90c4_e81d_0003,
    0x4e6d_a215_7c3b_0004,
    0x5a81_3ef0_9d62_0005,
    0x6d3f_c7a8_14b9_0006,
    0x7b52_e09d_36c4_0007,
];

/// Closest two robot centres may start or end: two bodies and a margin.
const ROBOT_GAP: f64 = 2.0 * ROBOT_RADIUS + 0.15;

/// An integer in lo..=hi.
fn int(rng: &mut SplitMix64, lo: usize, hi: usize) -> usize {
    lo + (rng.uniform(0.0, (hi - lo + 1) as f64) as usize).min(hi - lo)
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Whether `p` is at least `gap` from every point of `taken`, and clear of
/// every obstacle's security circle by a body and a margin.
fn free(p: [f64; 2], gap: f64, taken: &[[f64; 2]], obstacles: &[([f64; 2], f64)]) -> bool {
    taken.iter().all(|&q| dist(p, q) >= gap)
        && obstacles
            .iter()
            .all(|&(c, r)| dist(p, c) >= r + SECURITY + ROBOT_RADIUS + 0.1)
}

/// A tick budget for a scene whose longest start-to-goal is `longest`,
/// with room for waiting in a crowd.
fn budget(longest: f64, robots: usize) -> u64 {
    generous_ticks(longest) + 10 * robots as u64
}

fn longest(d: &Draft) -> f64 {
    d.scenario
        .robots
        .iter()
        .map(|r| dist(r.start, r.goal))
        .fold(0.0, f64::max)
}

/// Converging formation: 4–8 robots start around a ring of radius
/// 2.2–3.2 m (each at its own radius, so they arrive in any order) and
/// drive to goals on a ring of radius 0.5–0.75 m, three of them (with six
/// robots or more, half the seeds) on a ring 0.3 m further in, so the last
/// robots pass those parked; half the seeds put 3–5 obstacles on the way.
fn formation(rng: &mut SplitMix64, seed: u64) -> Draft {
    let n = int(rng, 4, 8);
    let two_rings = n >= 6 && rng.uniform(0.0, 1.0) < 0.5;
    let outer = rng.uniform(0.5, 0.75);
    let inner = outer - rng.uniform(0.3, 0.35);
    let with_obstacles = rng.uniform(0.0, 1.0) < 0.5;
    let mut obstacles = Vec::new();
    if with_obstacles {
        for k in 0..int(rng, 3, 5) {
            let a = rng.uniform(0.0, 2.0 * PI) + k as f64;
            let r = rng.uniform(1.2, 1.7);
            let c = rounded([r * a.cos(), r * a.sin()]);
            let body = (rng.uniform(0.12, 0.2) * 1e3).round() / 1e3;
            if obstacles
                .iter()
                .all(|&(o, b): &([f64; 2], f64)| dist(o, c) >= b + body + 2.0 * SECURITY + 0.4)
            {
                obstacles.push((c, body));
            }
        }
    }
    let mut goals = Vec::new();
    let offset = rng.uniform(0.0, 2.0 * PI);
    // On two rings, every other goal is on the inner one: a robot bound for
    // the inside passes between the outer ring's robots.
    let inner_count = if two_rings { 3 } else { 0 };
    let outer_count = n - inner_count;
    for k in 0..outer_count {
        let a = offset + 2.0 * PI * k as f64 / outer_count as f64;
        goals.push(rounded([outer * a.cos(), outer * a.sin()]));
    }
    for k in 0..inner_count {
        let a = offset + PI / inner_count as f64 + 2.0 * PI * k as f64 / inner_count as f64;
        goals.push(rounded([inner * a.cos(), inner * a.sin()]));
    }
    let goals: Vec<[f64; 2]> = goals
        .into_iter()
        .fold(Vec::new(), |mut kept: Vec<[f64; 2]>, g| {
            if free(g, ROBOT_GAP, &kept, &[]) {
                kept.push(g);
            }
            kept
        });
    let mut starts = Vec::new();
    for _ in 0..10_000 {
        if starts.len() == goals.len() {
            break;
        }
        let a = rng.uniform(0.0, 2.0 * PI);
        let r = rng.uniform(2.2, 3.2);
        let p = rounded([r * a.cos(), r * a.sin()]);
        if free(p, 0.6, &starts, &obstacles) {
            starts.push(p);
        }
    }
    let comment = vec![
        format!(
            "Family `formation`, seed {seed}: {} robots from radius 2.2-3.2 m converge on",
            starts.len()
        ),
        format!(
            "goals on a ring of radius {}{}, with {} obstacles on the way.",
            num(outer),
            if inner_count > 0 {
                format!(" and {inner_count} on one of radius {}", num(inner))
            } else {
                String::new()
            },
            obstacles.len()
        ),
    ];
    let mut d = Draft::new(&comment, "formation", seed, 0);
    // Starts and goals pair up at random, so paths cross the formation.
    for (k, &g) in goals.iter().enumerate().take(starts.len()) {
        d.robot(starts[k], g);
    }
    for (c, r) in obstacles {
        d.obstacle(c, r);
    }
    d.scenario.world.max_ticks = budget(longest(&d), starts.len());
    d
}

/// A wall of touching discs from `a` to `b`, body radius `r`.
fn wall(d: &mut Draft, a: [f64; 2], b: [f64; 2], r: f64) {
    let n = (dist(a, b) / (1.5 * r)).ceil().max(1.0) as usize;
    for k in 0..=n {
        let t = k as f64 / n as f64;
        d.obstacle(
            rounded([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]),
            r,
        );
    }
}

/// Metres of a straight mover's path checked for clearance: farther than
/// any start or goal of a traffic scene.
const STRAIGHT_PATH: f64 = 100.0;

/// Width of a lane a robot passes through: its body and a margin each side.
const LANE: f64 = 2.0 * ROBOT_RADIUS + 0.1;

/// The body radius of wall discs.
const WALL: f64 = 0.1;

/// Corridor swap: two groups of 2–4 robots swap ends through a corridor of
/// clear width 0.9–1.6 m between security circles and length 2–4 m.
fn corridor(rng: &mut SplitMix64, seed: u64) -> Draft {
    let per_side = int(rng, 2, 4);
    let clear = rng.uniform(0.9, 1.6);
    let length = rng.uniform(2.0, 4.0);
    let y = clear / 2.0 + WALL + SECURITY;
    let comment = vec![
        format!("Family `corridor`, seed {seed}: {per_side} robots at each end swap through a"),
        format!(
            "corridor {} m long, {} m clear between its walls' security circles.",
            num(length),
            num(clear)
        ),
    ];
    let mut d = Draft::new(&comment, "corridor", seed, 0);
    let half = length / 2.0;
    for side in [-1.0, 1.0] {
        wall(&mut d, [-half, side * y], [half, side * y], WALL);
    }
    let rows = lanes(per_side.min(2), (clear - 0.3).clamp(0.0, 0.5));
    for k in 0..per_side {
        let lane = rows[k % rows.len()];
        let back = half + 0.8 + 0.6 * (k / rows.len()) as f64;
        d.robot(rounded([-back, lane]), rounded([back, lane]));
        d.robot(rounded([back, -lane]), rounded([-back, -lane]));
    }
    d.scenario.world.max_ticks = budget(longest(&d), 2 * per_side);
    d
}

/// Bottleneck: a wall across x = 0 with one gap of 0.7–1.3 m clear; 4–8
/// robots pass it, all west to east or half each way.
fn bottleneck(rng: &mut SplitMix64, seed: u64) -> Draft {
    let n = int(rng, 4, 8);
    let clear = rng.uniform(0.7, 1.3);
    let two_way = rng.uniform(0.0, 1.0) < 0.5;
    let edge = clear / 2.0 + WALL + SECURITY;
    let comment = vec![
        format!(
            "Family `bottleneck`, seed {seed}: {n} robots pass a wall at x = 0 through one gap"
        ),
        format!(
            "{} m clear, {}.",
            num(clear),
            if two_way {
                "half of them each way"
            } else {
                "all west to east"
            }
        ),
    ];
    let mut d = Draft::new(&comment, "bottleneck", seed, 0);
    wall(&mut d, [0.0, edge], [0.0, edge + 3.0], WALL);
    wall(&mut d, [0.0, -edge], [0.0, -edge - 3.0], WALL);
    let ys = lanes(n.div_ceil(2), 0.6);
    for k in 0..n {
        let east = !two_way || k % 2 == 0;
        let y = ys[(k / 2) % ys.len()];
        let x = 1.5 + 0.6 * (k % 2) as f64 + rng.uniform(0.0, 0.2);
        let (start, goal) = if east {
            ([-x, y], [x + 0.3, -y])
        } else {
            ([x, y + 0.3 * (k % 2) as f64], [-x - 0.3, -y])
        };
        d.robot(rounded(start), rounded(goal));
    }
    dedup_robots(&mut d);
    d.scenario.world.max_ticks = budget(longest(&d), n);
    d
}

/// Multi-way crossing: 3 or 4 groups of 2–4 robots, from directions evenly
/// spread (turned at random), each drive through the middle to the far side.
fn crossing(rng: &mut SplitMix64, seed: u64) -> Draft {
    let ways = int(rng, 3, 4);
    let per = int(rng, 2, 4);
    let turn = rng.uniform(0.0, 2.0 * PI);
    let reach = rng.uniform(2.5, 3.5);
    let comment = vec![
        format!(
            "Family `crossing`, seed {seed}: {ways} groups of {per} robots from {ways} directions"
        ),
        format!("cross the middle, {} m out each way.", num(reach)),
    ];
    let mut d = Draft::new(&comment, "crossing", seed, 0);
    cross(&mut d, ways, per, turn, reach);
    d.scenario.world.max_ticks = budget(longest(&d), ways * per);
    d
}

/// Groups of `per` robots, from `ways` directions evenly spread and turned
/// by `turn`, each driving `reach` out through the middle to as far the
/// other side, in lanes 0.5 m apart; robots on top of others are dropped.
fn cross(d: &mut Draft, ways: usize, per: usize, turn: f64, reach: f64) {
    let offsets = lanes(per, 0.5);
    for w in 0..ways {
        let a = turn + 2.0 * PI * w as f64 / ways as f64;
        let (u, v) = ([a.cos(), a.sin()], [-a.sin(), a.cos()]);
        for &o in &offsets {
            let at = |s: f64| rounded([s * u[0] + o * v[0], s * u[1] + o * v[1]]);
            d.robot(at(-reach), at(reach));
        }
    }
    dedup_robots(d);
}

/// Random: 6–14 robots with starts and goals drawn in a 6 m square among
/// 4–12 random obstacles.
fn random(rng: &mut SplitMix64, seed: u64) -> Draft {
    let n = int(rng, 6, 14);
    let count = int(rng, 4, 12);
    let half = 3.0;
    let mut obstacles: Vec<([f64; 2], f64)> = Vec::new();
    for _ in 0..10_000 {
        if obstacles.len() == count {
            break;
        }
        let r = (rng.uniform(0.15, 0.35) * 1e3).round() / 1e3;
        let c = rounded([rng.uniform(-half, half), rng.uniform(-half, half)]);
        if obstacles
            .iter()
            .all(|&(o, b)| dist(o, c) >= b + r + 2.0 * SECURITY + 0.4)
        {
            obstacles.push((c, r));
        }
    }
    let mut draw = |taken: &mut Vec<[f64; 2]>| {
        for _ in 0..10_000 {
            let p = rounded([
                rng.uniform(-half - 1.0, half + 1.0),
                rng.uniform(-half - 1.0, half + 1.0),
            ]);
            if free(p, 0.6, taken, &obstacles) {
                taken.push(p);
                return;
            }
        }
    };
    let (mut starts, mut goals) = (Vec::new(), Vec::new());
    for _ in 0..n {
        draw(&mut starts);
        draw(&mut goals);
    }
    let comment = vec![
        format!(
            "Family `random`, seed {seed}: {} robots with random starts and goals in an 8 m",
            starts.len().min(goals.len())
        ),
        format!("square among {} random obstacles.", obstacles.len()),
    ];
    let mut d = Draft::new(&comment, "random", seed, 0);
    for (&s, &g) in starts.iter().zip(&goals) {
        d.robot(s, g);
    }
    for (c, r) in obstacles {
        d.obstacle(c, r);
    }
    d.scenario.world.max_ticks = budget(longest(&d), d.scenario.robots.len());
    d
}

/// Circle swap with jitter: 6–16 robots evenly on a circle, each start
/// moved up to 0.15 m, each goal opposite its robot's place on the circle.
fn circle(rng: &mut SplitMix64, seed: u64) -> Draft {
    let n = int(rng, 6, 16);
    let r = crate::suite::scenarios::circle_radius(n);
    let comment = vec![
        format!(
            "Family `circle`, seed {seed}: {n} robots on a circle of radius {} m swap",
            num(r)
        ),
        "with the opposite point; each start jittered by up to 0.15 m.".into(),
    ];
    let mut d = Draft::new(&comment, "circle", seed, 0);
    for i in 0..n {
        let a = 2.0 * PI * i as f64 / n as f64;
        let on = [r * a.cos(), r * a.sin()];
        let (ja, jr) = (rng.uniform(0.0, 2.0 * PI), rng.uniform(0.0, 0.15));
        d.robot(
            rounded([on[0] + jr * ja.cos(), on[1] + jr * ja.sin()]),
            rounded([-on[0], -on[1]]),
        );
    }
    d.scenario.world.max_ticks = budget(longest(&d), n);
    d
}

/// The distance from `p` to the segment from `a` to `b`.
fn to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (ab, ap) = ([b[0] - a[0], b[1] - a[1]], [p[0] - a[0], p[1] - a[1]]);
    let length2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if length2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / length2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, [a[0] + t * ab[0], a[1] + t * ab[1]])
}

/// The distance between the segments `a`–`b` and `c`–`d`: zero where they
/// cross, else the least of each end's distance to the other segment.
fn between_segments(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> f64 {
    let side = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let crosses = side(a, b, c) * side(a, b, d) < 0.0 && side(c, d, a) * side(c, d, b) < 0.0;
    if crosses {
        return 0.0;
    }
    [
        to_segment(a, c, d),
        to_segment(b, c, d),
        to_segment(c, a, b),
        to_segment(d, a, b),
    ]
    .into_iter()
    .fold(f64::INFINITY, f64::min)
}

/// A moving obstacle's path in a traffic scene.
#[derive(Clone, Copy)]
struct MoverPath {
    from: [f64; 2],
    /// The far end of a shuttle; for a straight mover, a point far past
    /// every robot on its line.
    to: [f64; 2],
    radius: f64,
    speed: f64,
    shuttles: bool,
}

/// Traffic: 2–4 groups of 2–3 robots cross the middle from as many
/// directions (as in [`crossing`]) while 2–4 obstacles of radius
/// 0.15–0.25 m move through it at 0.04–0.1 m/s (slower than the robots):
/// two in three shuttle between two points, the others cross in a
/// straight line and go on for ever. No obstacle's path comes within its security
/// circle and a body of any start or goal, and between any two paths
/// there is a robot's lane beyond both security circles: the obstacles
/// cross the robots' ways, never their parking places, and two of them
/// never close in on a robot from both sides with nowhere for it to go
/// (no planner can keep clear of that; see `planner/src/safety.rs`).
fn traffic(rng: &mut SplitMix64, seed: u64) -> Draft {
    let ways = int(rng, 2, 4);
    let per = int(rng, 2, 3);
    let turn = rng.uniform(0.0, 2.0 * PI);
    let reach = rng.uniform(2.5, 3.5);
    let count = int(rng, 2, 4);
    let mut d = Draft::new(&[], "traffic", seed, 0);
    cross(&mut d, ways, per, turn, reach);
    let ends: Vec<[f64; 2]> = (d.scenario.robots.iter())
        .flat_map(|r| [r.start, r.goal])
        .collect();
    let mut paths: Vec<MoverPath> = Vec::new();
    for _ in 0..10_000 {
        if paths.len() == count {
            break;
        }
        let radius = (rng.uniform(0.15, 0.25) * 1e3).round() / 1e3;
        let (a, r) = (rng.uniform(0.0, 2.0 * PI), rng.uniform(0.0, reach - 1.2));
        let heading = rng.uniform(0.0, 2.0 * PI);
        let shuttles = rng.uniform(0.0, 1.0) < 2.0 / 3.0;
        let length = if shuttles {
            rng.uniform(1.5, 3.0)
        } else {
            STRAIGHT_PATH
        };
        let from = rounded([r * a.cos(), r * a.sin()]);
        let to = rounded([
            from[0] + length * heading.cos(),
            from[1] + length * heading.sin(),
        ]);
        let speed = (rng.uniform(0.04, 0.1) * 1e3).round() / 1e3;
        let clear_of_ends = (ends.iter())
            .all(|&p| to_segment(p, from, to) >= radius + SECURITY + ROBOT_RADIUS + 0.1);
        let clear_of_paths = (paths.iter()).all(|p| {
            between_segments(from, to, p.from, p.to) >= radius + p.radius + 2.0 * SECURITY + LANE
        });
        if clear_of_ends && clear_of_paths {
            paths.push(MoverPath {
                from,
                to,
                radius,
                speed,
                shuttles,
            });
        }
    }
    for &MoverPath {
        from,
        to,
        radius,
        speed,
        shuttles,
    } in &paths
    {
        let motion = if shuttles {
            Motion::Waypoints(vec![to, from], speed)
        } else {
            let heading = (to[1] - from[1]).atan2(to[0] - from[0]);
            Motion::Velocity([speed * heading.cos(), speed * heading.sin()])
        };
        moving_obstacle(&mut d, from, radius, &motion);
    }
    let straight = paths.iter().filter(|p| !p.shuttles).count();
    let comment = vec![
        format!(
            "Family `traffic`, seed {seed}: {ways} groups of {per} robots from {ways} directions"
        ),
        format!(
            "cross the middle, {} m out each way, while {} obstacles shuttle through it",
            num(reach),
            paths.len() - straight
        ),
        format!("and {straight} cross it in a straight line."),
    ];
    d.describe(&comment);
    let robots = d.scenario.robots.len();
    d.scenario.world.max_ticks = budget(longest(&d), robots);
    d
}

/// Drops every robot whose start or goal is within [`ROBOT_GAP`] of an
/// earlier robot's: a scene with no two robots on top of each other.
fn dedup_robots(d: &mut Draft) {
    let mut kept = Vec::new();
    for r in std::mem::take(&mut d.scenario.robots) {
        let clear = kept.iter().all(|k: &shared::scenario::RobotSpec| {
            dist(k.start, r.start) >= ROBOT_GAP && dist(k.goal, r.goal) >= ROBOT_GAP
        });
        if clear {
            kept.push(r);
        }
    }
    d.scenario.robots = kept;
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::scenario::{Kinematics, Scenario};

    /// Every family's scenes, over tuning seeds, parse as scenario files,
    /// hold at least three robots with no two starts or goals overlapping
    /// and none inside an obstacle's security circle, and are drawn the
    /// same every time from the same seed.
    #[test]
    fn every_family_draws_valid_scenes_again_from_their_seed() {
        for family in FAMILIES {
            for seed in TUNING_SEEDS.map(u64::from) {
                for point in [false, true] {
                    let text = family.text(seed, point);
                    assert_eq!(text, family.text(seed, point), "{family:?} {seed}");
                    let s = Scenario::parse(&text, "family")
                        .unwrap_or_else(|e| panic!("{family:?} seed {seed}: {e}\n{text}"));
                    assert_eq!(s.name, family.run_name(point));
                    assert_eq!(s.seed, seed);
                    let kinematics = if point {
                        Kinematics::Point
                    } else {
                        Kinematics::Unicycle
                    };
                    assert_eq!(s.world.kinematics, kinematics);
                    assert!(s.robots.len() >= 3, "{family:?} {seed}: {text}");
                    for (i, a) in s.robots.iter().enumerate() {
                        for b in &s.robots[i + 1..] {
                            assert!(dist(a.start, b.start) >= 2.0 * ROBOT_RADIUS, "{text}");
                            assert!(dist(a.goal, b.goal) >= 2.0 * ROBOT_RADIUS, "{text}");
                        }
                        for o in &s.obstacles {
                            for p in [a.start, a.goal] {
                                assert!(dist(p, o.center) > o.safety, "{family:?} {seed}: {text}");
                            }
                        }
                    }
                }
            }
        }
    }

    /// Traffic's obstacles all move, slower than the robots, along paths
    /// that keep clear of every start and goal and a lane apart from each
    /// other: a robot parked, or starting, is never in an obstacle's way.
    #[test]
    fn traffic_obstacles_move_clear_of_parking_places_and_of_each_other() {
        for seed in TUNING_SEEDS.map(u64::from) {
            let s = Family::Traffic.scene(seed, false).scenario;
            assert!(s.obstacles.len() >= 2, "seed {seed}");
            let path = |o: &shared::scenario::ObstacleSpec| {
                let v = o.velocity;
                let far = STRAIGHT_PATH / v[0].hypot(v[1]);
                match o.waypoints.first() {
                    Some(&to) => (o.center, to),
                    None => (
                        o.center,
                        [o.center[0] + far * v[0], o.center[1] + far * v[1]],
                    ),
                }
            };
            for (i, o) in s.obstacles.iter().enumerate() {
                let speed = if o.waypoints.is_empty() {
                    o.velocity[0].hypot(o.velocity[1])
                } else {
                    assert_eq!(o.waypoints, [o.waypoints[0], o.center], "seed {seed}");
                    o.speed
                };
                assert!(speed > 0.0 && speed < 0.146, "seed {seed}");
                let (a, b) = path(o);
                for r in &s.robots {
                    for p in [r.start, r.goal] {
                        assert!(to_segment(p, a, b) > o.safety + r.radius, "seed {seed}");
                    }
                }
                for other in &s.obstacles[i + 1..] {
                    let (c, d) = path(other);
                    let lane = o.safety + other.safety + LANE;
                    assert!(between_segments(a, b, c, d) >= lane, "seed {seed}");
                }
            }
        }
        let square = ([0.0, 0.0], [1.0, 0.0], [0.5, -1.0], [0.5, 1.0]);
        assert_eq!(
            between_segments(square.0, square.1, square.2, square.3),
            0.0
        );
        let apart = between_segments([0.0, 0.0], [1.0, 0.0], [2.0, 1.0], [2.0, -1.0]);
        assert!((apart - 1.0).abs() < 1e-12);
    }

    #[test]
    fn seeds_draw_different_scenes_and_families_are_named() {
        for family in FAMILIES {
            assert_ne!(family.text(1, false), family.text(2, false), "{family:?}");
            assert_eq!(Family::named(family.name()), Some(family));
        }
        assert_eq!(Family::named("nope"), None);
        assert!(TUNING_SEEDS.end() < HELD_OUT_SEEDS.start());
    }
}
