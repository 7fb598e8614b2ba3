//! ORCA (van den Berg, Guy, Lin & Manocha 2011), the second planner
//! decision: the robot takes the velocity nearest its preferred one among
//! those that keep it clear of every neighbour for `time_horizon` seconds,
//! sharing the avoidance half/half with other robots and taking all of it
//! against obstacles. The velocity obstacles and the linear program are
//! `dodgy_2d`'s; this module adapts units, precision and degenerate input.

use std::borrow::Cow;

use crate::sight::{Extents, Sight};
use dodgy_2d::{Agent, AvoidanceOptions, Vec2};
use nalgebra::Vector2;

/// Another body the robot must avoid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrcaNeighbour {
    /// Centre, metres.
    pub position: Vector2<f64>,
    /// m/s.
    pub velocity: Vector2<f64>,
    /// Body radius, metres.
    pub radius: f64,
    /// Whether it runs ORCA too and so takes half of the avoidance.
    pub cooperative: bool,
}

/// Everything one ORCA step depends on.
#[derive(Clone, Copy, Debug)]
pub struct OrcaRequest<'a> {
    /// The robot's centre, metres.
    pub position: Vector2<f64>,
    /// Its current velocity, m/s; ORCA's half-planes pass through it.
    pub velocity: Vector2<f64>,
    /// Its body radius, metres.
    pub radius: f64,
    /// Where it is heading.
    pub goal: Vector2<f64>,
    /// r: the step radius; max speed is step_radius / dt.
    pub step_radius: f64,
    /// The tick, seconds.
    pub dt: f64,
    /// seconds
    pub time_horizon: f64,
    /// other robots (cooperative = true, they share the avoidance half/half)
    /// and moving or static obstacles (cooperative = false: the robot takes
    /// full responsibility, as ORCA does for non-reciprocating agents)
    pub neighbours: &'a [OrcaNeighbour],
    /// extra clearance in metres added to the radius
    pub margin: f64,
    /// m/s added to the preferred velocity while the goal is more than a
    /// step away. Perfectly symmetric scenes (an antipodal circle) freeze
    /// ORCA; RVO2's own examples break the symmetry with a perturbation of
    /// 1e-4 of the preferred speed, and so do we (see the planner process).
    pub jitter: Vector2<f64>,
}

/// The step's answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrcaResult {
    /// The next reference point; `|target - position| <= step_radius`.
    pub target: Vector2<f64>,
    /// `(target - position) / dt`, m/s.
    pub velocity: Vector2<f64>,
}

/// dodgy_2d works in units of one step and one tick, so its time step is 1,
/// its speed limit 1 and its f32 numbers stay near 1 wherever the fleet is.
const TIME_STEP: f32 = 1.0;

/// A full-speed preferred velocity rounded to f32 can be a hair over 1;
/// without headroom dodgy_2d would renormalise it and the untouched-step
/// check below would miss. The exact limit is enforced again in f64.
const SPEED_HEADROOM: f32 = 1.0 + 1e-5;

/// Steps per tick that two exactly stacked bodies are pushed apart by (see
/// [`picks_random_normal`]).
const TIE_BREAK: f32 = 1e-3;

/// Plans one ORCA step. A pure function of `req`: the same request gives the
/// same result, bit for bit.
///
/// Only neighbours that could touch the robot within `time_horizon` are
/// passed to dodgy_2d: those whose gap is at most (max speed + their speed)
/// times the horizon. The horizon is read as between 1 and 10^6 ticks. Any
/// non-finite field, a non-positive `step_radius`, `dt` or `time_horizon`, a
/// negative radius, or a length beyond 10^6 steps makes the robot hold still.
pub fn orca_step(req: &OrcaRequest) -> OrcaResult {
    let target = plan(req).unwrap_or(req.position);
    let velocity = if target == req.position {
        Vector2::zeros()
    } else {
        (target - req.position) / req.dt
    };
    OrcaResult { target, velocity }
}

fn finite(v: Vector2<f64>) -> bool {
    v.x.is_finite() && v.y.is_finite()
}

/// What dodgy_2d is given, in steps and steps per tick, stays within this
/// so its f32 squares and products cannot overflow: an infinity there turns
/// into NaN in its linear program, and `f32::clamp` panics on NaN.
const LIMIT: f32 = 1e6;

/// Horizons are read as one tick at least, since a shorter one ignores
/// collisions within the step being planned, and as `LIMIT` ticks at most.
const HORIZON_TICKS: (f64, f64) = (1.0, 1e6);

/// How far from the robot a neighbour's centre can lie and still be kept
/// by [`orca_step`]: one that could not touch the robot within the
/// horizon, both at most at their speeds, is dropped there. The arguments
/// are as in [`OrcaRequest`].
pub fn sight(
    step_radius: f64,
    dt: f64,
    time_horizon: f64,
    radius: f64,
    margin: f64,
    e: &Extents,
) -> Sight {
    let horizon = (time_horizon / dt).clamp(HORIZON_TICKS.0, HORIZON_TICKS.1) * dt;
    let own = radius + margin + step_radius / dt * horizon;
    Sight {
        robots: own + e.robot_radius + e.robot_speed * horizon,
        obstacles: own + e.obstacle_radius + e.obstacle_speed * horizon,
    }
}

fn bounded(a: &Agent) -> bool {
    a.position.length() <= LIMIT && a.velocity.length() <= LIMIT && a.radius <= LIMIT
}

fn plan(req: &OrcaRequest) -> Option<Vector2<f64>> {
    let (s, dt) = (req.step_radius, req.dt);
    let radius = req.radius + req.margin;
    let to_goal = req.goal - req.position;
    let positive = |x: f64| x.is_finite() && x > 0.0;
    // A finite `to_goal` needs a finite position and goal.
    let valid = [s, dt, req.time_horizon, s / dt].into_iter().all(positive)
        && (0.0..f64::INFINITY).contains(&radius)
        && finite(to_goal)
        && finite(req.velocity);
    if !valid {
        return None;
    }
    // Relative to the robot and in steps: f32 keeps its precision near the
    // robot, where it matters, however far the fleet is from the origin.
    let to_unit = |v: Vector2<f64>| Vec2::new((v.x / s) as f32, (v.y / s) as f32);
    let speed_unit = |v: Vector2<f64>| to_unit(v * dt);
    let goal_distance = to_goal.x.hypot(to_goal.y);
    let reaches_goal = goal_distance <= s;
    // Metres per tick: full speed, or just enough to land on the goal.
    let preferred = to_goal * (s / goal_distance).min(1.0);
    let preferred = if reaches_goal || !finite(req.jitter) {
        preferred
    } else {
        preferred + req.jitter * dt
    };

    let me = Agent {
        position: Vec2::ZERO,
        velocity: speed_unit(req.velocity),
        radius: (radius / s) as f32,
        avoidance_responsibility: 1.0,
    };
    let ticks = (req.time_horizon / dt).clamp(HORIZON_TICKS.0, HORIZON_TICKS.1);
    let horizon = ticks * dt;
    let reach = s / dt * horizon;
    let mut others = Vec::with_capacity(req.neighbours.len());
    for n in req.neighbours {
        let sane = (0.0..f64::INFINITY).contains(&n.radius);
        if !(sane && finite(n.position) && finite(n.velocity)) {
            return None;
        }
        let offset = n.position - req.position;
        let gap = offset.x.hypot(offset.y) - radius - n.radius;
        if gap > reach + n.velocity.norm() * horizon {
            continue;
        }
        // Static and moving obstacles are agents with zero responsibility, so
        // dodgy_2d gives this robot all of it (1 / (1 + 0)). Circles stay
        // exact this way; dodgy_2d's polygon obstacles would need a
        // circumscribed polygon, one line per edge, and two code paths.
        let mut other = Agent {
            position: to_unit(offset),
            velocity: speed_unit(n.velocity),
            radius: (n.radius / s) as f32,
            avoidance_responsibility: if n.cooperative { 1.0 } else { 0.0 },
        };
        if picks_random_normal(&me, &other) {
            // Straight apart is what the random normal would have to guess.
            let rel = other.position - me.position;
            let away = (-rel).try_normalize().unwrap_or(Vec2::X);
            other.velocity = me.velocity - rel - away * TIE_BREAK;
        }
        if !bounded(&other) || picks_random_normal(&me, &other) {
            return None;
        }
        others.push(Cow::Owned(other));
    }
    if !bounded(&me) {
        return None;
    }
    let tau = ticks as f32;
    let options = AvoidanceOptions {
        obstacle_margin: 0.0,
        time_horizon: tau,
        obstacle_time_horizon: tau,
    };
    let preferred32 = to_unit(preferred);
    let v = me.compute_avoiding_velocity(
        &others,
        &[],
        preferred32,
        SPEED_HEADROOM,
        TIME_STEP,
        &options,
    );
    // An untouched preferred velocity is taken in f64, so a free robot makes
    // exactly its full step and lands exactly on its goal.
    let candidate = match (v == preferred32, reaches_goal) {
        (true, true) => req.goal,
        (true, false) => req.position + preferred,
        _ => req.position + Vector2::new(f64::from(v.x), f64::from(v.y)) * s,
    };
    clamp_to_step(req.position, candidate, s)
}

/// dodgy_2d 0.5's collision branch picks `rand::random()` as the normal when
/// the relative velocity is exactly the one that stacks the two centres
/// after one tick; that would break determinism. This mirrors its test with
/// the same f32 operations, so it is exact.
fn picks_random_normal(me: &Agent, other: &Agent) -> bool {
    let rel = other.position - me.position;
    let sum = me.radius + other.radius;
    if rel.length_squared() > sum * sum {
        return false;
    }
    let recip = ((me.velocity - other.velocity) - rel / TIME_STEP).length_recip();
    !(recip.is_finite() && recip > 0.0)
}

/// Brings `target` within `s` of `position` as the world measures it
/// (`hypot` of the difference), since the f32 answer and the f64 sum can
/// both round past the step radius.
fn clamp_to_step(position: Vector2<f64>, target: Vector2<f64>, s: f64) -> Option<Vector2<f64>> {
    let mut target = target;
    for _ in 0..4 {
        let offset = target - position;
        let distance = offset.x.hypot(offset.y);
        if distance <= s {
            return Some(target);
        }
        if !distance.is_finite() {
            return None;
        }
        target = position + offset * (s / distance * (1.0 - 1e-12));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const R: f64 = 0.5;
    const S: f64 = 0.5;
    const DT: f64 = 0.1;

    type V = Vector2<f64>;

    fn v2(x: f64, y: f64) -> V {
        Vector2::new(x, y)
    }

    fn request<'a>(position: V, velocity: V, goal: V, n: &'a [OrcaNeighbour]) -> OrcaRequest<'a> {
        let (radius, step_radius, dt, time_horizon, margin) = (R, S, DT, 2.0, 0.02);
        OrcaRequest {
            position,
            velocity,
            radius,
            goal,
            step_radius,
            dt,
            time_horizon,
            neighbours: n,
            margin,
            jitter: V::zeros(),
        }
    }

    fn body(position: V, velocity: V, radius: f64, cooperative: bool) -> OrcaNeighbour {
        OrcaNeighbour {
            position,
            velocity,
            radius,
            cooperative,
        }
    }

    #[test]
    fn free_robot_takes_a_full_step_to_its_goal() {
        let r = orca_step(&request(v2(1.0, 2.0), v2(0.0, 0.0), v2(1.0, 12.0), &[]));
        assert_eq!((r.target, r.velocity), (v2(1.0, 2.5), v2(0.0, S / DT)));
    }

    /// The sight is sharp: a neighbour heading straight at the robot,
    /// which heads straight at it at full speed, just inside the sight
    /// changes the step; just beyond, it is dropped. (Inside by a thousandth:
    /// dodgy_2d works in f32.)
    #[test]
    fn the_sight_is_where_neighbours_start_to_count() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let goal = v2(1000.0, 0.0);
        let velocity = v2(S / DT, 0.0);
        for _ in 0..300 {
            let time_horizon = rng.gen_range(0.01..20.0);
            // The largest of each, and so the probes'.
            let e = Extents {
                robot_radius: rng.gen_range(0.0..1.0),
                robot_speed: rng.gen_range(0.0..10.0),
                obstacle_radius: rng.gen_range(0.0..1.0),
                obstacle_safety: rng.gen_range(0.0..2.0),
                obstacle_speed: rng.gen_range(0.0..10.0),
            };
            let base = request(V::zeros(), velocity, goal, &[]);
            let free = orca_step(&OrcaRequest {
                time_horizon,
                ..base
            });
            assert_eq!(free.target, v2(S, 0.0));
            let reach = sight(S, DT, time_horizon, R, base.margin, &e);
            for (scale, inside) in [(1.0 - 1e-3, true), (1.0 + 1e-7, false)] {
                let robot = (reach.robots, e.robot_speed, e.robot_radius, true);
                let obstacle = (reach.obstacles, e.obstacle_speed, e.obstacle_radius, false);
                for (d, speed, radius, cooperative) in [robot, obstacle] {
                    let n = [body(
                        v2(d * scale, 0.0),
                        v2(-speed, 0.0),
                        radius,
                        cooperative,
                    )];
                    let step = orca_step(&OrcaRequest {
                        time_horizon,
                        neighbours: &n,
                        ..base
                    });
                    assert_eq!(
                        step.target != free.target,
                        inside,
                        "{:?}, {time_horizon}",
                        n[0]
                    );
                }
            }
        }
    }

    #[test]
    fn stops_exactly_at_a_goal_closer_than_a_step() {
        let goal = v2(0.3, -0.1);
        let r = orca_step(&request(v2(0.0, 0.0), v2(0.0, 0.0), goal, &[]));
        assert_eq!(r.target, goal);
        let r = orca_step(&request(goal, r.velocity, goal, &[]));
        assert_eq!((r.target, r.velocity), (goal, v2(0.0, 0.0)));
    }

    #[test]
    fn head_on_robots_pass_without_overlap() {
        let (ga, gb) = (v2(4.0, 0.0), v2(-4.0, 0.0));
        let (mut a, mut b) = ((gb, v2(0.0, 0.0)), (ga, v2(0.0, 0.0)));
        for _ in 0..40 {
            // Both plan from the same snapshot, then both move.
            let ra = orca_step(&request(a.0, a.1, ga, &[body(b.0, b.1, R, true)]));
            let rb = orca_step(&request(b.0, b.1, gb, &[body(a.0, a.1, R, true)]));
            (a, b) = ((ra.target, ra.velocity), (rb.target, rb.velocity));
            assert!((a.0 - b.0).norm() >= 2.0 * R, "overlap: {a:?} {b:?}");
        }
        assert_eq!((a.0, b.0), (ga, gb));
    }

    /// ORCA is local: dead ahead, the obstacle's half-plane faces the
    /// preferred velocity and the robot stops short (safely); a little off
    /// axis it slides round and arrives.
    #[test]
    fn robot_avoids_a_static_obstacle() {
        let goal = v2(8.0, 0.0);
        for (y, arrives) in [(0.0, false), (0.2, true), (-0.05, true)] {
            let (centre, radius) = (v2(4.0, y), 1.0);
            let obstacle = [body(centre, v2(0.0, 0.0), radius, false)];
            let (mut p, mut v) = (v2(0.0, 0.0), v2(0.0, 0.0));
            for _ in 0..60 {
                let r = orca_step(&request(p, v, goal, &obstacle));
                (p, v) = (r.target, r.velocity);
                assert!((p - centre).norm() >= R + radius, "collision at {p:?}");
            }
            assert_eq!(p == goal, arrives, "offset {y}: ended at {p:?}");
        }
    }

    #[test]
    fn same_request_same_bits() {
        // The second neighbour sits exactly where dodgy_2d would draw a
        // random normal; the third is stacked on the robot.
        let n = [
            body(v2(1.5, 0.7), v2(-3.0, 0.2), R, true),
            body(v2(0.5, 0.0), v2(-5.0, 0.0), R, true),
            body(v2(0.0, 0.0), v2(0.0, 0.0), 0.3, false),
        ];
        let req = request(v2(0.0, 0.0), v2(0.0, 0.0), v2(5.0, 0.0), &n);
        let bits = |r: OrcaResult| [r.target, r.velocity].map(|v| v.map(f64::to_bits));
        let first = orca_step(&req);
        for _ in 0..50 {
            assert_eq!(bits(orca_step(&req)), bits(first));
        }
        assert_ne!(first.target, req.position, "stacked bodies should separate");
    }

    /// Mostly sensible numbers, so the planning path runs, mixed with every
    /// kind of bad one.
    fn num(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
        let bad = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -1.0,
            1e-300,
            1e300,
            -1e300,
            3e38,
        ];
        prop_oneof![30 => lo..hi, 2 => prop::sample::select(bad.to_vec()), 1 => any::<f64>()]
    }

    fn vec2() -> impl Strategy<Value = V> {
        (num(-5.0, 5.0), num(-5.0, 5.0)).prop_map(|(x, y)| v2(x, y))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        #[test]
        fn target_is_always_within_the_step_radius(
            (p, v, goal) in (vec2(), vec2(), vec2()),
            (radius, step_radius, dt) in (num(0.0, 1.0), num(0.01, 2.0), num(0.01, 1.0)),
            (time_horizon, margin) in (num(0.01, 5.0), num(0.0, 0.5)),
            n in prop::collection::vec((vec2(), vec2(), num(0.0, 2.0), any::<bool>()), 0..5),
        ) {
            let n: Vec<_> = n.into_iter().map(|(p, v, r, c)| body(p, v, r, c)).collect();
            let base = request(p, v, goal, &n);
            let r = orca_step(&OrcaRequest { radius, step_radius, dt, time_horizon, margin, ..base });
            if finite(p) && step_radius >= 0.0 {
                let d = r.target - p;
                prop_assert!(d.x.hypot(d.y) <= step_radius, "{r:?}");
                prop_assert!(finite(r.target) && finite(r.velocity), "{r:?}");
            }
        }
    }
}
