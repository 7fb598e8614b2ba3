//! Culling through the world's grids is exact: on random snapshots of 500
//! robots and some obstacles, every method decides the same point, to the
//! bit, whether it reads only the neighbours the grid gives or every body.

use planner::decide::{Decider, Decision, Method, Snapshot};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared::scenario::PlannerConfig;
use shared::world_state::WorldWriter;
use shared::{
    ObstacleState, PlannerAlgorithm, PlannerSettings, RobotState, RobotStatus, SafetyLayer,
    WorldHeader, WorldView,
};

const ROBOTS: usize = 500;
/// The fraction of full speed every robot keeps in a slow snapshot.
const SLOW: f64 = 0.3;

fn settings(
    rng: &mut ChaCha8Rng,
    algorithm: PlannerAlgorithm,
    safety: SafetyLayer,
) -> PlannerSettings {
    let mut s = PlannerConfig::default().settings(
        rng.gen(),
        [1.0, 0.5][rng.gen_range(0..2)],
        [0.0, 2.0, 5.0][rng.gen_range(0..3)],
    );
    s.weights = [0.4, 0.3, 0.3];
    s.orca_time_horizon = [2.0, 10.0][rng.gen_range(0..2)];
    s.algorithm = algorithm as u32;
    s.safety = safety as u32;
    s
}

/// A random fleet in a square of side `side`: mostly moving robots, some
/// holding, arrived or lost, at random speeds up to full; obstacles of
/// every size, static or moving, with and without a known course.
fn snapshot_parts(
    rng: &mut ChaCha8Rng,
    side: f64,
    dt: f64,
) -> (Vec<RobotState>, Vec<ObstacleState>) {
    let max_speed = 0.146 / dt;
    let point = |rng: &mut ChaCha8Rng| [rng.gen_range(0.0..side), rng.gen_range(0.0..side)];
    let robots = (0..ROBOTS as u32)
        .map(|id| {
            let status = match rng.gen_range(0..20) {
                0..=13 => RobotStatus::Moving,
                14..=15 => RobotStatus::Holding,
                16..=18 => RobotStatus::Arrived,
                _ => RobotStatus::PlannerLost,
            };
            let angle: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let speed = if status == RobotStatus::Moving {
                rng.gen_range(0.0..=max_speed)
            } else {
                0.0
            };
            RobotState {
                id,
                status: status as u32,
                position: point(rng),
                heading: angle,
                velocity: [speed * angle.cos(), speed * angle.sin()],
                goal: point(rng),
                radius: rng.gen_range(0.08..0.2),
                ..RobotState::EMPTY
            }
        })
        .collect();
    let obstacles = (0..rng.gen_range(0..300))
        .map(|_| {
            let radius = rng.gen_range(0.05..0.6);
            let moving = rng.gen_bool(0.4);
            let angle: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let speed = if moving { rng.gen_range(0.0..0.3) } else { 0.0 };
            ObstacleState {
                center: point(rng),
                radius,
                safety: radius + rng.gen_range(0.05..0.3),
                velocity: [speed * angle.cos(), speed * angle.sin()],
                course_time: match rng.gen_range(0..3) {
                    0 => f64::INFINITY,
                    1 => rng.gen_range(0.0..5.0),
                    _ => f64::NAN,
                },
            }
        })
        .collect();
    (robots, obstacles)
}

/// Puts robot 0 in the middle of the square, heading far, clears the
/// others out of its way (a crowd around it would decide for it), and
/// puts on its way a few bodies heading straight at it (robots at full
/// speed, obstacles some fast) from anywhere up to `far`: those just
/// inside what a module sees are where a reach too short would show.
/// With `slow`, the robots there move slowly but head home through robot
/// 0, so their way home, at full speed, is what reaches it. (Each
/// module's own tests hold its sight sharp; this holds the grids and
/// their use.)
fn add_probes(
    rng: &mut ChaCha8Rng,
    side: f64,
    dt: f64,
    far: f64,
    slow: bool,
    robots: &mut [RobotState],
    obstacles: &mut Vec<ObstacleState>,
) {
    let max_speed = 0.146 / dt;
    let me = &mut robots[0];
    me.status = RobotStatus::Moving as u32;
    me.position = [side / 2.0, side / 2.0];
    let angle: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let ahead = [angle.cos(), angle.sin()];
    let centre = me.position;
    me.goal = [centre[0] + ahead[0] * 50.0, centre[1] + ahead[1] * 50.0];
    let clear = |p: &mut [f64; 2], by: f64| {
        let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
        let d = dx.hypot(dy).max(1e-9);
        if d < by {
            *p = [p[0] + dx / d * by, p[1] + dy / d * by];
        }
    };
    robots[1..]
        .iter_mut()
        .for_each(|r| clear(&mut r.position, far));
    obstacles
        .iter_mut()
        .for_each(|o| clear(&mut o.center, 4.0 * far));
    let on_the_way = |rng: &mut ChaCha8Rng, far: f64| {
        let (d, sideways) = (rng.gen_range(0.2..far), rng.gen_range(-0.2..0.2));
        [
            centre[0] + ahead[0] * d - ahead[1] * sideways,
            centre[1] + ahead[1] * d + ahead[0] * sideways,
        ]
    };
    // Few: one conflict is enough to keep right, and the nearest of
    // several would hide the others.
    let count = rng.gen_range(1..=2);
    for robot in robots.iter_mut().skip(1).take(count) {
        robot.position = on_the_way(rng, far);
        let speed = if slow { SLOW * max_speed } else { max_speed };
        robot.velocity = [-ahead[0] * speed, -ahead[1] * speed];
        if slow {
            robot.goal = [centre[0] - ahead[0] * 50.0, centre[1] - ahead[1] * 50.0];
        }
        // The largest, so that it matters as far as the reach goes.
        robot.radius = 0.2;
        robot.status = RobotStatus::Moving as u32;
    }
    for _ in 0..rng.gen_range(0..=2) {
        let radius = 0.6;
        let speed = [0.3, 1.5][rng.gen_range(0..2)];
        obstacles.push(ObstacleState {
            // A fast obstacle's keep-out reaches far (turning around takes
            // time).
            center: on_the_way(rng, 4.0 * far),
            radius,
            safety: radius + 0.1,
            velocity: [-ahead[0] * speed, -ahead[1] * speed],
            course_time: f64::INFINITY,
        });
    }
}

/// Gives one body a field no world should publish (a place or speed not
/// finite, a radius not a number or negative): wherever it is, it may make
/// a module hold, so the planner must read every body to decide the same.
fn break_one(rng: &mut ChaCha8Rng, robots: &mut [RobotState], obstacles: &mut [ObstacleState]) {
    let bad = [f64::NAN, f64::INFINITY, -1.0][rng.gen_range(0..3)];
    let field = rng.gen_range(0..3);
    if obstacles.is_empty() || rng.gen_bool(0.5) {
        let robot = &mut robots[rng.gen_range(1..ROBOTS)];
        match field {
            0 => robot.position[1] = bad,
            1 => robot.velocity[0] = bad,
            _ => robot.radius = bad,
        }
    } else {
        let obstacle = &mut obstacles[rng.gen_range(0..obstacles.len())];
        match field {
            0 => obstacle.center[0] = bad,
            1 => obstacle.velocity[1] = bad,
            _ => obstacle.radius = bad,
        }
    }
}

fn same(a: &Decision, b: &Decision) -> bool {
    let bits = |d: &Decision| {
        [
            d.target.x, d.target.y, d.terms.g, d.terms.g1, d.terms.g2, d.terms.g3,
        ]
        .map(f64::to_bits)
    };
    bits(a) == bits(b) && a.evaluations == b.evaluations
}

/// One case: a snapshot for each method, its decisions through the grid
/// and over every body compared for a few robots, tick by tick. With
/// `slow`, every robot moves at a fraction of full speed, slower than its
/// way home would take it, as when a run starts (all stand).
fn check(rng: &mut ChaCha8Rng, dense: bool, broken: bool, slow: bool) -> Result<(), TestCaseError> {
    for (algorithm, safety, method) in Method::ALL {
        let s = settings(rng, algorithm, safety);
        let side = if dense { 8.0 } else { 25.0 };
        let (mut robots, mut obstacles) = snapshot_parts(rng, side, s.dt);
        if slow {
            for robot in &mut robots {
                robot.velocity = robot.velocity.map(|v| v * SLOW);
            }
        }
        // ORCA's horizon reaches farther than the other modules.
        let far = if method == Method::Orca { 7.0 } else { 3.0 };
        add_probes(rng, side, s.dt, far, slow, &mut robots, &mut obstacles);
        if broken {
            break_one(rng, &mut robots, &mut obstacles);
        }
        let mut header = WorldHeader {
            planner: s,
            ..WorldHeader::default()
        };
        // Cells as fine as the lists allow, so that the superset a
        // query returns is close to what the reach asks for.
        let min_cell = 0.01;
        let words = WorldWriter::default()
            .write(&mut header, &robots, &obstacles, min_cell)
            .to_vec();
        let view = WorldView::new(&header, &words).unwrap();
        // Robot 0 among its probes, and a few anywhere.
        for k in 0..4 {
            let me = &robots[if k == 0 { 0 } else { rng.gen_range(0..ROBOTS) }];
            let (mut full, mut culled) = (Decider::default(), Decider::default());
            // The same snapshot tick after tick: a robot that cannot
            // move stalls, and deadlock breaking's detours run too.
            for tick in 0..7 {
                let snapshot = |index| Snapshot {
                    tick,
                    settings: &s,
                    robots: &robots,
                    obstacles: &obstacles,
                    index,
                };
                let a = full.decide(method, &snapshot(None), me).unwrap();
                let b = culled.decide(method, &snapshot(Some(&view)), me).unwrap();
                prop_assert!(
                    same(&a, &b),
                    "{:?}, slow {}, robot {}, tick {}: {:?} against {:?}",
                    method,
                    slow,
                    me.id,
                    tick,
                    a,
                    b
                );
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn the_grid_changes_no_decision(
        seed in any::<u64>(),
        dense in any::<bool>(),
        broken in prop::bool::weighted(0.25),
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        check(&mut rng, dense, broken, false)?;
        check(&mut rng, dense, broken, true)?;
    }
}
