//! The hard safety layer: the step disk cut down to a convex region in
//! which no choice of this robot can collide with any choice of the others.
//!
//! Robots. Robot i keeps to its *buffered Voronoi cell*: for each other
//! robot j at distance L along the unit vector n (from i to j), the
//! half-plane `n·(x − p_i) <= L/2 − (r_i + r_j + m)/2`. Robot j's half-plane
//! is the mirror image, so whatever points the two pick, they are at least
//! `r_i + r_j + m` apart along n: the cells are disjoint by a slab that wide.
//! Every robot plans from the same snapshot, so no coordination is needed.
//! A robot that has arrived is no party to a cell: the world stops it for
//! good, so it would never take its half. The planner hands it over as a
//! static obstacle, and the whole gap to it is this robot's.
//!
//! The boundary moves with the pair. Any line both robots agree on keeps
//! them apart, and the snapshot gives both the same velocities (each one's
//! motion over the last tick), so the pair's line is the buffered bisector
//! of where the two will be if both keep their velocities for two more
//! ticks (the one planned and the next, as far as the obstacle keep-out
//! looks besides the turn): normal n along their predicted offset, robot
//! i's share of the gap along n half the predicted gap plus its own
//! predicted advance along n, clipped to [0, gap] so that each can still
//! stay where it is. Two robots meeting head-on at the same speed get the
//! plain bisector (their predicted offset only shrinks, or turns round,
//! which leaves no gap along it); a robot following another gets the room
//! its leader vacates, instead of half of the gap between them as it
//! stands, which made every stream (a ring circling the centre of a swap, a
//! file converging on a formation) close up at half speed. Where the
//! predicted line leaves no gap along it, the pair keeps the plain
//! bisector. A pair of which either robot is within reach of a moving
//! obstacle also keeps it, so that each keeps half of every gap to retreat
//! into: with the moving line a robot could give its retreat away.
//!
//! Obstacles. Obstacles do not cooperate, but the world announces each
//! one's course: its velocity v (speed s) and for how long it keeps it
//! (until its next waypoint; for ever on a straight line). Over a horizon
//! H = T + 3·dt the obstacle's centre stays within the segment it sweeps
//! along v while the course is known, widened by `s·(H − known)` for the
//! rest of the horizon, in which it may go anywhere within its speed.
//! The robot keeps to the half-plane tangent to that capsule inflated by
//! the obstacle's body R, its own radius and the margin, on the side that
//! faces the robot (the normal runs to the capsule's nearest point, so the
//! whole capsule is beyond the line). The horizon is this tick, the next
//! (so that the next tick starts safe again after the obstacle has moved),
//! T the time the robot may need to turn around (a unicycle cannot back
//! away at once), and one tick in hand for a robot that ended a tick short
//! of its target (it was turning) to finish its retreat. A static obstacle
//! needs only its body. In front of a moving obstacle the keep-out reaches
//! `s·H` ahead; beside and behind it, only the bodies: a robot passes
//! behind a crossing obstacle as close as it would pass a static one. This
//! is a guarantee only while the robot can flee and the course is kept: an
//! obstacle faster than the robot, or one that drives it into a corner, can
//! still reach it. Nothing a planner alone decides can promise more.
//!
//! The region always contains the robot's position (the disk centre)
//! except when a moving obstacle forces a retreat, so staying put is safe
//! with respect to every robot. A constraint the snapshot already violates
//! (bodies closer than the margin, say after a manual placement) is relaxed
//! to "do not get closer along n", which keeps the centre feasible.
//!
//! Motion between points. The region is convex and contains the start
//! point and the target, so it contains the segment between them. The world's
//! unicycle turns in place and then drives along that segment (see
//! `world::kinematics::follow`), and point kinematics jumps along it, so the
//! whole motion of the tick stays inside the region, at any instant, however
//! the two robots' timings differ.

use crate::optimizer::{Disk, Region};
use crate::sight::{Extents, Sight};
use nalgebra::Vector2;
use rand::Rng;

/// A body the robot must keep clear of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    pub center: Vector2<f64>,
    /// Body radius.
    pub radius: f64,
    /// m/s. An obstacle's velocity now, whose length bounds its speed; a
    /// robot's over the last tick (the world's, the same in every robot's
    /// snapshot), which moves the pair's boundary (see the module doc).
    pub velocity: Vector2<f64>,
    /// Seconds for which it keeps `velocity`: the time to its next
    /// waypoint, infinite for a straight line, 0 when unknown.
    pub course_time: f64,
}

impl Body {
    /// A body that does not move: a robot standing still or a static
    /// obstacle.
    pub fn still(center: Vector2<f64>, radius: f64) -> Self {
        Self {
            center,
            radius,
            velocity: Vector2::zeros(),
            course_time: 0.0,
        }
    }
}

/// Everything the safety layer depends on.
#[derive(Clone, Copy, Debug)]
pub struct SafetyInputs<'a> {
    pub position: Vector2<f64>,
    /// This robot's body radius.
    pub radius: f64,
    /// r, the step radius.
    pub step_radius: f64,
    /// This robot's velocity over the last tick, m/s.
    pub velocity: Vector2<f64>,
    /// The other robots (`course_time` ignored).
    pub robots: &'a [Body],
    /// Obstacles, static or moving.
    pub obstacles: &'a [Body],
    /// Seconds per tick.
    pub dt: f64,
    /// Clearance kept beyond the bodies, metres.
    pub margin: f64,
    /// Seconds the robot may need to turn before it can drive away.
    pub turn_around: f64,
}

/// Each cell is shrunk by this much more, so that two robots computing
/// mirror-image half-planes in floating point still get disjoint cells.
const ROUNDING_SLACK: f64 = 1e-9;

/// Ticks of a moving obstacle's travel kept in hand beyond the turn-around
/// time (see [`SafeRegion::new`]).
const LEAD_TICKS: f64 = 1.0;

/// Ticks ahead at which a pair's boundary is the bisector of the two
/// robots' predicted places.
const PAIR_LOOKAHEAD_TICKS: f64 = 2.0;

/// How far from the robot a centre can lie and still cut its region: a
/// robot's cut beyond this misses the step disk, and so does an
/// obstacle's, whose keep-out reaches `radius + speed * horizon` from its
/// centre; [`push_cut`] drops them, so leaving them out changes nothing.
/// The arguments are as in [`SafetyInputs`].
pub fn sight(
    step_radius: f64,
    radius: f64,
    margin: f64,
    dt: f64,
    turn_around: f64,
    e: &Extents,
) -> Sight {
    let horizon = obstacle_horizon(dt, turn_around);
    let robots = robot_reach(
        step_radius,
        radius + e.robot_radius + margin,
        e.robot_speed,
        e.robot_speed,
        dt,
    ) + 2.0 * ROUNDING_SLACK;
    let obstacle = |radius: f64| {
        obstacle_reach(
            step_radius,
            radius,
            margin,
            e.obstacle_radius,
            e.obstacle_speed,
            horizon,
        )
    };
    let mut obstacles = obstacle(radius) + ROUNDING_SLACK;
    if e.obstacle_speed > 0.0 {
        // Whether a neighbour's pair keeps the plain bisector depends on
        // the moving obstacles within reach of that neighbour.
        obstacles = obstacles.max(robots + obstacle(e.robot_radius));
    }
    Sight { robots, obstacles }
}

/// How far from a robot (body `radius`, keeping `margin`) an obstacle's
/// centre can lie and still reach into its step disk within `horizon`
/// seconds: what cuts the disk, and what makes a pair keep the plain
/// bisector.
fn obstacle_reach(
    step_radius: f64,
    radius: f64,
    margin: f64,
    obstacle_radius: f64,
    obstacle_speed: f64,
    horizon: f64,
) -> f64 {
    step_radius + radius + margin + obstacle_radius + obstacle_speed * horizon
}

/// How far a moving obstacle's keep-out reaches ahead of it: the horizon
/// of [`SafeRegion::new`], seconds.
pub fn obstacle_horizon(dt: f64, turn_around: f64) -> f64 {
    (2.0 + LEAD_TICKS) * dt.max(0.0) + turn_around.max(0.0)
}

/// The farthest centre distance at which another robot's cut can reach the
/// step disk (radius r): `bodies` is both radii plus the margin, `mine` and
/// `theirs` the two speeds. Over the lookahead t the moving boundary's
/// share is at least `(L − |Δv|·t − bodies)/2 − mine·t` and its gap at
/// least `L − 2|Δv|·t − bodies`, with `|Δv| <= mine + theirs`; both must
/// reach r for the cut to miss the disk. Still robots need `2r + bodies`.
pub fn robot_reach(r: f64, bodies: f64, mine: f64, theirs: f64, dt: f64) -> f64 {
    let t = PAIR_LOOKAHEAD_TICKS * dt.max(0.0);
    let (a, b) = (mine * t, theirs * t);
    bodies + (2.0 * r + 3.0 * a + b).max(r + 2.0 * (a + b))
}

/// `normal · (x − centre) <= offset`, with a unit normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfPlane {
    pub normal: Vector2<f64>,
    pub offset: f64,
}

impl HalfPlane {
    fn holds(&self, relative: Vector2<f64>) -> bool {
        self.normal.dot(&relative) <= self.offset
    }
}

/// The step disk intersected with half-planes, with an interior anchor
/// point towards which stray trials are projected.
#[derive(Clone, Debug, PartialEq)]
pub struct SafeRegion {
    disk: Disk,
    center: Vector2<f64>,
    planes: Vec<HalfPlane>,
    anchor: Vector2<f64>,
}

/// The region {origin}: a buffer to rebuild in place.
impl Default for SafeRegion {
    fn default() -> Self {
        Self::disk(Disk::new([0.0, 0.0], 0.0).expect("the origin is a disk"))
    }
}

impl SafeRegion {
    /// The plain step disk: no constraints (the paper's region).
    pub fn disk(disk: Disk) -> Self {
        let c = disk.center();
        let center = Vector2::new(c[0], c[1]);
        Self {
            disk,
            center,
            planes: Vec::new(),
            anchor: center,
        }
    }

    /// The safe region of one robot in this snapshot. A non-finite input
    /// gives the region {position} (hold), which is always safe from robots.
    pub fn new(inputs: &SafetyInputs) -> Self {
        let mut region = Self::default();
        region.rebuild(inputs);
        region
    }

    /// [`Self::new`] in place, keeping the cuts' buffer: a planner builds
    /// one region a tick, and once the buffer has room for its neighbours
    /// this allocates nothing (but for a cornered robot's loosening, which
    /// tries copies of the region).
    pub fn rebuild(&mut self, inputs: &SafetyInputs) {
        let p = inputs.position;
        let r = if inputs.step_radius.is_finite() && inputs.step_radius > 0.0 {
            inputs.step_radius
        } else {
            0.0
        };
        let mut planes = std::mem::take(&mut self.planes);
        planes.clear();
        let hold = |planes: Vec<HalfPlane>, at: Vector2<f64>| {
            let disk = Disk::new([at.x, at.y], 0.0).expect("a finite point");
            Self {
                planes,
                ..Self::disk(disk)
            }
        };
        let Ok(disk) = Disk::new([p.x, p.y], r) else {
            *self = hold(planes, Vector2::zeros());
            return;
        };
        let finite_vector = |v: Vector2<f64>| v.x.is_finite() && v.y.is_finite();
        let finite =
            |b: &Body| finite_vector(b.center) && b.radius.is_finite() && finite_vector(b.velocity);
        if !(inputs.radius.is_finite()
            && inputs.margin.is_finite()
            && inputs.turn_around.is_finite()
            && inputs.dt.is_finite()
            && finite_vector(inputs.velocity)
            && inputs.robots.iter().all(finite)
            && inputs.obstacles.iter().all(finite))
        {
            *self = hold(planes, p);
            return;
        }
        let horizon = obstacle_horizon(inputs.dt, inputs.turn_around);
        // Whether a moving obstacle may reach into the step disk of a robot
        // at `q`: the same answer in every robot's planner, since each
        // sees every obstacle near its neighbours (see `sight`). Among
        // static obstacles alone no robot is, and none is scanned for.
        let any_moving = inputs
            .obstacles
            .iter()
            .any(|b| b.velocity != Vector2::zeros());
        let threatened = |q: Vector2<f64>, radius: f64| {
            any_moving
                && inputs.obstacles.iter().any(|b| {
                    let speed = b.velocity.norm();
                    speed > 0.0
                        && (b.center - q).norm()
                            < obstacle_reach(r, radius, inputs.margin, b.radius, speed, horizon)
                })
        };
        let here_threatened = threatened(p, inputs.radius);
        // Hard for robots: the centre always satisfies these.
        for o in inputs.robots {
            let d = o.center - p;
            let l = d.norm();
            if l < 1e-12 {
                continue; // coincident: no direction to keep to; cannot happen in a valid world
            }
            let moving = !(here_threatened || threatened(o.center, o.radius));
            let (normal, share) = robot_boundary(inputs, o, d, l, moving);
            push_cut(&mut planes, normal, (share - ROUNDING_SLACK).max(0.0), r);
        }
        let hard = planes.len();
        // Obstacles: the end point clears everywhere the obstacle can be
        // within the horizon (see the module doc). The cut is tangent at
        // the nearest point. Any line that keeps the whole inflated
        // capsule beyond it would be as safe.
        for o in inputs.obstacles {
            let speed = o.velocity.norm();
            let horizon = if speed == 0.0 { 0.0 } else { horizon };
            // The announced course for as long as it holds (a NaN or
            // negative time is no course), then anywhere within its speed.
            let known = o.course_time.max(0.0).min(horizon);
            let sweep = o.velocity * known;
            let sweep2 = sweep.norm_squared();
            let keep = o.radius + speed * (horizon - known) + inputs.radius + inputs.margin;
            let d = nearest_on_sweep(o.center, sweep, p) - p;
            let l = d.norm();
            let (normal, distance) = if l >= 1e-12 {
                (d / l, l)
            } else if sweep2 > 0.0 {
                // On the obstacle's path: step off it to the right.
                (Vector2::new(-sweep.y, sweep.x) / sweep2.sqrt(), 0.0)
            } else {
                continue; // coincident: cannot happen in a valid world
            };
            push_cut(&mut planes, normal, distance - keep - ROUNDING_SLACK, r);
        }
        *self = Self {
            disk,
            center: p,
            planes,
            anchor: p,
        };
        if !self.contains_point(p) {
            match self.retreat_point() {
                Some(a) => self.anchor = a,
                None => self.least_violation(hard),
            }
        }
    }

    /// Cornered: no point of the disk clears every moving obstacle as far
    /// as wanted (say, between two of them). Loosen all obstacle cuts by the
    /// same, smallest amount that leaves a point, found by bisection, so the
    /// robot goes where the worst shortfall is least instead of freezing.
    /// At the largest amount every obstacle cut passes through the centre
    /// ("do not get closer"), which the centre satisfies, so there is always
    /// an answer. Robot cuts are never loosened.
    fn least_violation(&mut self, hard: usize) {
        let worst = self.planes[hard..]
            .iter()
            .map(|h| -h.offset)
            .fold(0.0, f64::max);
        let loosened = |amount: f64| {
            let mut r = self.clone();
            for h in &mut r.planes[hard..] {
                h.offset += amount;
            }
            r
        };
        let (mut lo, mut hi) = (0.0, worst);
        // 20 halvings resolve the loosening to a millionth of the worst
        // shortfall, far below any body size.
        for _ in 0..20 {
            let mid = 0.5 * (lo + hi);
            if loosened(mid).retreat_point().is_some() {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let mut best = loosened(hi);
        if let Some(a) = best.retreat_point() {
            best.anchor = a;
        } else {
            // Rounding at the top of the range: every obstacle cut through
            // the centre.
            best = loosened(worst);
            for h in &mut best.planes[hard..] {
                h.offset = h.offset.max(0.0);
            }
            best.anchor = best.center;
        }
        *self = best;
    }

    /// Room for `cuts` half-planes, so that [`Self::rebuild`] allocates
    /// nothing.
    pub fn reserve(&mut self, cuts: usize) {
        self.planes.reserve(cuts);
    }

    /// The centre of the step disk (the robot's position).
    pub fn center(&self) -> Vector2<f64> {
        self.center
    }

    /// The radius of the step disk.
    pub fn radius(&self) -> f64 {
        self.disk.radius()
    }

    /// The half-planes that cut the disk, relative to [`Self::center`].
    pub fn planes(&self) -> &[HalfPlane] {
        &self.planes
    }

    /// A point of the region: the centre, or where a retreat leads.
    pub fn anchor(&self) -> Vector2<f64> {
        self.anchor
    }

    /// Whether `x` lies in the region.
    pub fn contains_point(&self, x: Vector2<f64>) -> bool {
        let rel = x - self.center;
        rel.norm() <= self.disk.radius() && self.planes.iter().all(|h| h.holds(rel))
    }

    /// The point of the region nearest the centre, when the centre is not
    /// in it; `None` if the region is empty. In the plane the nearest point
    /// of a convex polygon is the foot of the perpendicular on one edge's
    /// line or a vertex, so trying every line and every pair of lines is
    /// exact; with a handful of cuts this is cheaper than a QP solver.
    fn retreat_point(&self) -> Option<Vector2<f64>> {
        // Aim a hair inside each line so that rounding keeps the point in.
        let inner = |h: &HalfPlane| h.offset - 1e-12;
        let mut best: Option<Vector2<f64>> = None;
        let mut consider = |y: Vector2<f64>| {
            let x = self.center + y;
            if self.contains_point(x) && best.is_none_or(|b| (b - self.center).norm() > y.norm()) {
                best = Some(x);
            }
        };
        for (i, a) in self.planes.iter().enumerate() {
            consider(a.normal * inner(a));
            for b in &self.planes[i + 1..] {
                let det = a.normal.x * b.normal.y - a.normal.y * b.normal.x;
                if det.abs() > 1e-12 {
                    let (p, q) = (inner(a), inner(b));
                    consider(Vector2::new(
                        (p * b.normal.y - q * a.normal.y) / det,
                        (a.normal.x * q - b.normal.x * p) / det,
                    ));
                }
            }
        }
        best
    }

    /// Largest s in [0, 1] with `anchor + s (x − anchor)` in the region.
    fn reach(&self, x: Vector2<f64>) -> f64 {
        let a = self.anchor - self.center;
        let d = x - self.anchor;
        let mut s: f64 = 1.0;
        // Disk: |a + s d| <= r, with |a| <= r.
        let (dd, ad) = (d.dot(&d), a.dot(&d));
        let rr = self.disk.radius() * self.disk.radius();
        if dd > 0.0 && (a + d).norm_squared() > rr {
            let c = a.norm_squared() - rr; // <= 0
            let root = (ad * ad - dd * c).max(0.0).sqrt();
            s = s.min(((-ad + root) / dd).max(0.0));
        }
        for h in &self.planes {
            let rate = h.normal.dot(&d);
            if rate > 0.0 {
                s = s.min(((h.offset - h.normal.dot(&a)) / rate).max(0.0));
            }
        }
        s
    }
}

/// The point of the segment that `start` sweeps along `sweep` nearest to
/// `point`: where a moving obstacle's path over the horizon comes closest
/// to it. The start itself for a sweep of no length.
pub(crate) fn nearest_on_sweep(
    start: Vector2<f64>,
    sweep: Vector2<f64>,
    point: Vector2<f64>,
) -> Vector2<f64> {
    let sweep2 = sweep.norm_squared();
    let along = if sweep2 > 0.0 {
        ((point - start).dot(&sweep) / sweep2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    start + sweep * along
}

/// The boundary of robot i's cell towards robot `o` at offset `d` (from i
/// to o, of length `l`): the unit normal from i towards o and how far i's
/// centre may go along it. With `moving`, the line moves with the pair (see
/// the module doc); otherwise, or where the moved line leaves no gap, it is
/// the plain buffered bisector. The two robots of a pair compute the same
/// line: the offsets are exact negations of each other, and so are the
/// normals.
fn robot_boundary(
    inputs: &SafetyInputs,
    o: &Body,
    d: Vector2<f64>,
    l: f64,
    moving: bool,
) -> (Vector2<f64>, f64) {
    let bodies = inputs.radius + o.radius + inputs.margin;
    if moving {
        let lookahead = PAIR_LOOKAHEAD_TICKS * inputs.dt;
        let ahead = d + (o.velocity - inputs.velocity) * lookahead;
        let apart = ahead.norm();
        if apart > 1e-12 {
            let n = ahead / apart;
            let gap = n.dot(&d) - bodies;
            if gap > 0.0 {
                let share = (apart - bodies) / 2.0 + n.dot(&inputs.velocity) * lookahead;
                return (n, share.clamp(0.0, gap));
            }
        }
    }
    (d / l, l / 2.0 - bodies / 2.0)
}

/// Keeps a cut only if it reaches into the disk of radius `r`: a half-plane
/// whose boundary lies beyond the disk changes nothing (exact culling).
fn push_cut(planes: &mut Vec<HalfPlane>, normal: Vector2<f64>, offset: f64, r: f64) {
    if offset < r {
        planes.push(HalfPlane { normal, offset });
    }
}

impl Region for SafeRegion {
    fn dim(&self) -> usize {
        2
    }

    fn contains(&self, x: &[f64]) -> bool {
        x.len() == 2 && self.contains_point(Vector2::new(x[0], x[1]))
    }

    /// Open point "trial outside the region" (issue 7): move it towards the
    /// anchor until it is inside, along the line the bee was heading on.
    /// This is the disk's own radial projection when nothing cuts the disk,
    /// and exact in the sense that the result is on the region's boundary;
    /// it is not the Euclidean projection, which needs a small QP per trial.
    fn project(&self, x: &mut [f64]) {
        if self.planes.is_empty() && self.anchor == self.center {
            return self.disk.project(x);
        }
        let v = Vector2::new(x[0], x[1]);
        if self.contains_point(v) {
            return;
        }
        let mut out = self.anchor;
        if v.x.is_finite() && v.y.is_finite() {
            let mut s = self.reach(v);
            // The closed form is rounded; shrink until really inside.
            for _ in 0..64 {
                let candidate = self.anchor + (v - self.anchor) * s;
                if self.contains_point(candidate) {
                    out = candidate;
                    break;
                }
                s *= 1.0 - 1.0 / 1024.0;
            }
        }
        x[0] = out.x;
        x[1] = out.y;
    }

    /// The disk's law (the paper's eq. 2); a draw that falls outside is
    /// drawn again a few times, then projected, so that points are not all
    /// piled on the cut boundaries.
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) {
        if self.planes.is_empty() && self.anchor == self.center {
            return self.disk.sample(rng, out);
        }
        for _ in 0..4 {
            self.disk.sample(rng, out);
            if self.contains(out) {
                return;
            }
        }
        self.project(out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn robot(x: f64, y: f64) -> Body {
        Body::still(Vector2::new(x, y), 0.1)
    }

    fn inputs<'a>(p: Vector2<f64>, robots: &'a [Body], obstacles: &'a [Body]) -> SafetyInputs<'a> {
        SafetyInputs {
            position: p,
            radius: 0.1,
            step_radius: 0.146,
            robots,
            obstacles,
            dt: 1.0,
            margin: 0.01,
            turn_around: 0.0,
            velocity: Vector2::zeros(),
        }
    }

    #[test]
    fn two_facing_robots_get_disjoint_cells_a_body_apart() {
        let a = Vector2::new(0.0, 0.0);
        let b = Vector2::new(0.3, 0.0);
        let ra = SafeRegion::new(&inputs(a, &[robot(b.x, b.y)], &[]));
        let rb = SafeRegion::new(&inputs(b, &[robot(a.x, a.y)], &[]));
        // Each may go at most (0.3 - 0.21) / 2 = 0.045 towards the other.
        assert!(ra.contains_point(Vector2::new(0.0449, 0.0)));
        assert!(!ra.contains_point(Vector2::new(0.0451, 0.0)));
        assert!(rb.contains_point(Vector2::new(0.3 - 0.0449, 0.0)));
        assert!(!rb.contains_point(Vector2::new(0.3 - 0.0451, 0.0)));
        // Moving away or sideways is free.
        assert!(ra.contains_point(Vector2::new(-0.146, 0.0)));
        assert!(ra.contains_point(Vector2::new(0.0, 0.146)));
    }

    fn moving(x: f64, y: f64, vx: f64, vy: f64) -> Body {
        Body {
            velocity: Vector2::new(vx, vy),
            ..robot(x, y)
        }
    }

    /// The regions of two robots given their velocities, each from its own
    /// side, with these obstacles around.
    fn pair(a: Body, b: Body, obstacles: &[Body]) -> (SafeRegion, SafeRegion) {
        let of = |me: Body, other: Body| {
            SafeRegion::new(&SafetyInputs {
                velocity: me.velocity,
                ..inputs(me.center, &[other], obstacles)
            })
        };
        (of(a, b), of(b, a))
    }

    #[test]
    fn a_follower_gets_the_room_its_leader_vacates() {
        // Both at full speed towards +x, 0.3 apart: the leader will be
        // well ahead, so the follower may close the whole gap of 0.09 and
        // the leader may not come back at all.
        let full = 0.146;
        let (follower, leader) = pair(
            moving(0.0, 0.0, full, 0.0),
            moving(0.3, 0.0, full, 0.0),
            &[],
        );
        assert!(follower.contains_point(Vector2::new(0.0899, 0.0)));
        assert!(!follower.contains_point(Vector2::new(0.0901, 0.0)));
        assert!(leader.contains_point(Vector2::new(0.3, 0.0)));
        assert!(!leader.contains_point(Vector2::new(0.2999, 0.0)));
        // Head-on at the same speed: the plain bisector, 0.045 each.
        let (a, b) = pair(
            moving(0.0, 0.0, full, 0.0),
            moving(0.3, 0.0, -full, 0.0),
            &[],
        );
        assert!(a.contains_point(Vector2::new(0.0449, 0.0)));
        assert!(!a.contains_point(Vector2::new(0.0451, 0.0)));
        assert!(b.contains_point(Vector2::new(0.3 - 0.0449, 0.0)));
        assert!(!b.contains_point(Vector2::new(0.3 - 0.0451, 0.0)));
    }

    #[test]
    fn a_crossing_pair_tilts_its_boundary_towards_where_they_will_be() {
        // b crosses a's way from the right, 0.3 ahead: in two ticks the
        // two will be offset along (0.3, 0.292), and the boundary's normal
        // turns with that offset, so a keeps its room to pass behind b.
        let (a, b) = pair(
            moving(0.0, 0.0, 0.0, 0.0),
            moving(0.3, 0.0, 0.0, 0.146),
            &[],
        );
        let normal = a.planes()[0].normal;
        let expected = Vector2::new(0.3, 0.292).normalize();
        assert!((normal - expected).norm() < 1e-12, "{normal:?}");
        assert!((b.planes()[0].normal + expected).norm() < 1e-12);
        // Their shares add up to the gap along that normal.
        let gap = expected.dot(&Vector2::new(0.3, 0.0)) - 0.21;
        let shares = a.planes()[0].offset + b.planes()[0].offset;
        assert!((shares - gap).abs() < 1e-8, "{shares} against {gap}");
    }

    #[test]
    fn near_a_moving_obstacle_a_pair_keeps_the_plain_bisector() {
        let full = 0.146;
        // Within reach: 0.6 < 0.146 + 0.1 + 0.01 + 0.1 + 0.1 * 3 (the
        // step, both bodies, the margin and three ticks of its travel).
        let drifting = Body {
            center: Vector2::new(0.0, 0.6),
            radius: 0.1,
            velocity: Vector2::new(0.0, -0.1),
            course_time: f64::INFINITY,
        };
        let standing = Body::still(drifting.center, drifting.radius);
        let follower = moving(0.0, 0.0, full, 0.0);
        let leader = moving(0.3, 0.0, full, 0.0);
        let (calm, _) = pair(follower, leader, &[standing]);
        let (threatened, _) = pair(follower, leader, &[drifting]);
        assert!(calm.contains_point(Vector2::new(0.0899, 0.0)));
        assert!(threatened.contains_point(Vector2::new(0.0449, 0.0)));
        assert!(!threatened.contains_point(Vector2::new(0.0451, 0.0)));
        // Within reach of the leader only: the same for both robots.
        let near_leader = Body {
            center: Vector2::new(0.45, 0.6),
            ..drifting
        };
        let (f, l) = pair(follower, leader, &[near_leader]);
        assert!(!f.contains_point(Vector2::new(0.0451, 0.0)));
        assert!(l.contains_point(Vector2::new(0.3 - 0.0449, 0.0)));
    }

    #[test]
    fn far_items_do_not_cut_the_disk() {
        let p = Vector2::new(1.0, 1.0);
        let region = SafeRegion::new(&inputs(p, &[robot(5.0, 1.0)], &[robot(1.0, -3.0)]));
        assert!(region.planes().is_empty());
        assert_eq!(
            region,
            SafeRegion::disk(Disk::new([1.0, 1.0], 0.146).unwrap())
        );
    }

    /// The sight is sharp: a body just inside cuts the disk, placed at
    /// worst (an obstacle heading straight at the robot, whatever it
    /// announces of its course), and one just beyond never does. A shorter
    /// sight would lose cuts; a longer one would only read more.
    #[test]
    fn the_sight_is_where_cuts_begin() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..500 {
            let p = Vector2::new(rng.gen_range(-50.0..50.0), rng.gen_range(-50.0..50.0));
            let angle: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let toward = Vector2::new(angle.cos(), angle.sin());
            // The largest of each, and so the probes': all different, so
            // that a sight reading the wrong one shows.
            let extents = Extents {
                robot_radius: rng.gen_range(0.0..0.8),
                robot_speed: [0.0, rng.gen_range(0.01..2.0)][rng.gen_range(0..2)],
                obstacle_radius: rng.gen_range(0.0..0.8),
                obstacle_safety: rng.gen_range(0.0..2.0),
                obstacle_speed: [0.0, rng.gen_range(0.01..2.0)][rng.gen_range(0..2)],
            };
            let course_time =
                [f64::INFINITY, 0.0, f64::NAN, rng.gen_range(0.0..4.0)][rng.gen_range(0..4)];
            let inputs = SafetyInputs {
                position: p,
                radius: rng.gen_range(0.0..0.4),
                step_radius: rng.gen_range(0.01..0.6),
                robots: &[],
                obstacles: &[],
                dt: rng.gen_range(0.05..2.0),
                margin: rng.gen_range(0.0..0.1),
                turn_around: [0.0, rng.gen_range(0.0..3.0)][rng.gen_range(0..2)],
                velocity: Vector2::zeros(),
            };
            let cuts = |robots: &[Body], obstacles: &[Body]| {
                let region = SafeRegion::new(&SafetyInputs {
                    robots,
                    obstacles,
                    ..inputs
                });
                region.planes().len()
            };
            let i = &inputs;
            let reach = sight(
                i.step_radius,
                i.radius,
                i.margin,
                i.dt,
                i.turn_around,
                &extents,
            );
            // An obstacle's own cut reaches this far; the sight goes
            // farther where obstacles move, to the obstacles near the
            // robots it sees (they decide whether a pair's boundary moves).
            let horizon = obstacle_horizon(i.dt, i.turn_around);
            let own = i.step_radius + i.radius + i.margin;
            let cut = own + extents.obstacle_radius + extents.obstacle_speed * horizon;
            let threat = i.step_radius + extents.robot_radius + i.margin;
            if extents.obstacle_speed > 0.0 {
                assert!(reach.obstacles >= reach.robots + threat + cut - own - 1e-9);
            }
            // Closer than the rounding slack: it too is part of the sight.
            for (scale, expected) in [(1.0 - 1e-10, 1), (1.0 + 1e-10, 0)] {
                let at = |d: f64| p + toward * d * scale;
                if extents.robot_speed == 0.0 {
                    let robot = Body::still(at(reach.robots), extents.robot_radius);
                    assert_eq!(cuts(&[robot], &[]), expected, "{inputs:?} {robot:?}");
                }
                let obstacle = Body {
                    center: at(cut + ROUNDING_SLACK),
                    radius: extents.obstacle_radius,
                    velocity: -toward * extents.obstacle_speed,
                    course_time,
                };
                assert_eq!(cuts(&[], &[obstacle]), expected, "{inputs:?} {obstacle:?}");
            }
            // Moving robots: whatever the two velocities within the
            // extents, one just beyond the sight never cuts.
            let within = |rng: &mut ChaCha8Rng| {
                let a: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
                Vector2::new(a.cos(), a.sin()) * extents.robot_speed * rng.gen_range(0.0..=1.0)
            };
            for _ in 0..8 {
                let robot = Body {
                    velocity: within(&mut rng),
                    ..Body::still(
                        p + toward * reach.robots * (1.0 + 1e-10),
                        extents.robot_radius,
                    )
                };
                let region = SafeRegion::new(&SafetyInputs {
                    velocity: within(&mut rng),
                    robots: &[robot],
                    ..inputs
                });
                assert!(region.planes().is_empty(), "{inputs:?} {robot:?}");
            }
        }
    }

    #[test]
    fn an_obstacle_keeps_the_body_off_its_body_with_the_margin() {
        let p = Vector2::new(0.0, 0.0);
        let obstacle = Body::still(Vector2::new(0.4, 0.0), 0.2);
        let region = SafeRegion::new(&inputs(p, &[], &[obstacle]));
        // The robot's centre may come to 0.4 - 0.2 - 0.1 - 0.01 = 0.09.
        assert!(region.contains_point(Vector2::new(0.0899, 0.0)));
        assert!(!region.contains_point(Vector2::new(0.0901, 0.0)));
        assert!(region.contains_point(Vector2::new(0.0, 0.146)));
    }

    #[test]
    fn a_moving_obstacle_too_close_forces_a_retreat() {
        let p = Vector2::new(0.0, 0.0);
        // 0.1 m/s, no turning time: the end point must clear
        // 0.2 (body) + 2 * 0.1 (this tick and the next) + 0.1 (one tick in
        // hand) + 0.1 (robot) + 0.01 (margin) = 0.61.
        let obstacle = Body {
            center: Vector2::new(0.55, 0.0),
            radius: 0.2,
            velocity: Vector2::new(-0.1, 0.0),
            course_time: 0.0,
        };
        let region = SafeRegion::new(&inputs(p, &[], &[obstacle]));
        assert!(!region.contains_point(p));
        let a = region.anchor();
        assert!(region.contains_point(a));
        assert!(a.x < -0.0599 && a.x > -0.0601 && a.y.abs() < 1e-9, "{a:?}");
        let mut x = [0.1, 0.0];
        region.project(&mut x);
        assert!(region.contains(&x));
    }

    #[test]
    fn a_known_course_keeps_robots_off_the_obstacles_path_only() {
        // 0.1 m/s along +x for ever; the horizon is 3 ticks (no turning
        // time here), so the path ahead is the segment to (0.3, 0), and
        // the bodies need 0.2 + 0.1 + 0.01 = 0.31 from it.
        let obstacle = Body {
            center: Vector2::zeros(),
            radius: 0.2,
            velocity: Vector2::new(0.1, 0.0),
            course_time: f64::INFINITY,
        };
        let cut_at = |p: Vector2<f64>, o: Body, towards: Vector2<f64>| {
            let region = SafeRegion::new(&inputs(p, &[], &[o]));
            assert!(region.contains_point(p));
            // The farthest point of the region along `towards` from p
            // (projection stops within 1/1024 of the step of the edge).
            let mut x = [p.x + towards.x, p.y + towards.y];
            region.project(&mut x);
            Vector2::new(x[0], x[1])
        };
        // Behind it, as close as to a static obstacle.
        let behind = cut_at(Vector2::new(-0.45, 0.0), obstacle, Vector2::new(0.146, 0.0));
        assert!((behind.x + 0.31).abs() < 2e-4, "{behind:?}");
        // In front, clear of where it will be 3 ticks on.
        let ahead = cut_at(Vector2::new(0.75, 0.0), obstacle, Vector2::new(-0.146, 0.0));
        assert!((ahead.x - 0.61).abs() < 2e-4, "{ahead:?}");
        // Beside its path, clear of the path.
        let beside = cut_at(
            Vector2::new(0.15, -0.45),
            obstacle,
            Vector2::new(0.0, 0.146),
        );
        assert!((beside.y + 0.31).abs() < 2e-4, "{beside:?}");
        // No course known: 0.2 + 3 x 0.1 + 0.11 = 0.61 all round.
        let unknown = Body {
            course_time: f64::NAN,
            ..obstacle
        };
        let behind = cut_at(Vector2::new(-0.75, 0.0), unknown, Vector2::new(0.146, 0.0));
        assert!((behind.x + 0.61).abs() < 2e-4, "{behind:?}");
        // A course that ends after 1 s (a waypoint): the path to (0.1, 0),
        // then anywhere within 2 x 0.1 m: 0.51 from that path.
        let turning = Body {
            course_time: 1.0,
            ..obstacle
        };
        let ahead = cut_at(Vector2::new(0.75, 0.0), turning, Vector2::new(-0.146, 0.0));
        assert!((ahead.x - 0.61).abs() < 2e-4, "{ahead:?}");
        let behind = cut_at(Vector2::new(-0.65, 0.0), turning, Vector2::new(0.146, 0.0));
        assert!((behind.x + 0.51).abs() < 2e-4, "{behind:?}");
    }

    #[test]
    fn a_cornered_robot_backs_off_as_far_as_the_others_let_it() {
        let p = Vector2::new(0.0, 0.0);
        let obstacle = Body {
            center: Vector2::new(0.55, 0.0),
            radius: 0.2,
            velocity: Vector2::new(-0.1, 0.0),
            course_time: 0.0,
        };
        // Robots behind and on both sides leave 0.005 m of the retreat.
        let around = [robot(-0.22, 0.0), robot(-0.1, 0.215), robot(-0.1, -0.215)];
        let region = SafeRegion::new(&inputs(p, &around, &[obstacle]));
        let a = region.anchor();
        assert!(region.contains_point(a));
        assert!(a.x < -0.0049 && a.x > -0.0051, "{a:?}");
        assert!(!region.contains_point(p));
        assert!(!region.contains_point(Vector2::new(0.01, 0.0)));
    }

    #[test]
    fn stray_trials_are_projected_inside_and_samples_are_inside() {
        let p = Vector2::new(0.2, -0.4);
        let robots = [robot(0.45, -0.4), robot(0.2, -0.15), robot(0.0, -0.6)];
        let obstacles = [Body::still(Vector2::new(0.0, -0.1), 0.05)];
        let region = SafeRegion::new(&inputs(p, &robots, &obstacles));
        assert!(region.planes().len() >= 3);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..2000 {
            let mut x = [
                p.x + rng.gen_range(-1.0..1.0),
                p.y + rng.gen_range(-1.0..1.0),
            ];
            region.project(&mut x);
            assert!(region.contains(&x), "{x:?}");
            region.sample(&mut rng, &mut x);
            assert!(region.contains(&x), "{x:?}");
        }
        let mut nan = [f64::NAN, 1.0];
        region.project(&mut nan);
        assert_eq!(nan, [p.x, p.y]);
    }

    #[test]
    fn non_finite_inputs_give_the_hold_region() {
        let p = Vector2::new(1.0, 2.0);
        let robots = [robot(f64::NAN, 0.0)];
        let region = SafeRegion::new(&inputs(p, &robots, &[]));
        assert!(region.contains_point(p));
        assert!(!region.contains_point(p + Vector2::new(1e-6, 0.0)));
    }

    /// Shortest distance between the segments [a0, a1] and [b0, b1].
    fn segment_distance(
        a0: Vector2<f64>,
        a1: Vector2<f64>,
        b0: Vector2<f64>,
        b1: Vector2<f64>,
    ) -> f64 {
        let point_segment = |p: Vector2<f64>, s0: Vector2<f64>, s1: Vector2<f64>| {
            let d = s1 - s0;
            let t = if d.norm_squared() > 0.0 {
                ((p - s0).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (p - (s0 + d * t)).norm()
        };
        let cross = |u: Vector2<f64>, v: Vector2<f64>| u.x * v.y - u.y * v.x;
        let (da, db) = (a1 - a0, b1 - b0);
        let denom = cross(da, db);
        if denom.abs() > 1e-15 {
            let t = cross(b0 - a0, db) / denom;
            let u = cross(b0 - a0, da) / denom;
            if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u) {
                return 0.0;
            }
        }
        point_segment(a0, b0, b1)
            .min(point_segment(a1, b0, b1))
            .min(point_segment(b0, a0, a1))
            .min(point_segment(b1, a0, a1))
    }

    use crate::objective::{ObstacleTerm, Weights};
    use crate::{plan_step, EabcParams, StepRequest};
    use proptest::prelude::{prop_assert, proptest, ProptestConfig};

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(96))]

        /// A robot outside every moving obstacle's keep-out: whatever point
        /// of its region it drives to, the motion stays clear (bodies plus
        /// margin) of everywhere each obstacle can be during the tick: its
        /// announced path while the course lasts, anywhere within its speed
        /// after.
        #[test]
        fn a_ticks_motion_clears_moving_obstacles(
            start in (0.0..std::f64::consts::TAU, 0.3..0.9f64),
            obstacles in proptest::collection::vec(
                (-1.5..1.5f64, -1.5..1.5f64, 0.05..0.3f64, -0.1..0.1f64, -0.1..0.1f64, 0..4u8),
                1..5,
            ),
            turn_around in 0.0..1.5f64,
            seed: u64,
        ) {
            let courses = [0.0, 0.4, 2.5, f64::INFINITY];
            let obstacles: Vec<Body> = obstacles
                .iter()
                .map(|&(x, y, radius, vx, vy, k)| Body {
                    center: Vector2::new(x, y),
                    radius,
                    velocity: Vector2::new(vx, vy),
                    course_time: courses[k as usize],
                })
                .collect();
            // Near the first obstacle, where its cut matters.
            let p = obstacles[0].center + Vector2::new(start.0.cos(), start.0.sin()) * start.1;
            let region = SafeRegion::new(&SafetyInputs {
                turn_around,
                ..inputs(p, &[], &obstacles)
            });
            proptest::prop_assume!(region.contains_point(p));
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            for _ in 0..64 {
                let mut x = [p.x + rng.gen_range(-0.3..0.3), p.y + rng.gen_range(-0.3..0.3)];
                region.project(&mut x);
                let x = Vector2::new(x[0], x[1]);
                for (k, o) in obstacles.iter().enumerate() {
                    let known = o.course_time.min(1.0);
                    let end = o.center + o.velocity * known;
                    let need = o.radius + 0.1 + 0.01 + o.velocity.norm() * (1.0 - known);
                    let clear = segment_distance(p, x, o.center, end);
                    prop_assert!(clear >= need - 1e-9, "obstacle {k}: {clear} < {need}");
                }
            }
        }

        /// Every robot of a random snapshot plans its step at once, with the
        /// safety layer: whatever each chose, the chosen points are at least
        /// the sum of the radii (plus the margin) apart, the whole straight
        /// motions are too (the unicycle drives along them), and every point
        /// and motion clears every obstacle body by the margin. Starts are
        /// drawn with bodies clear but not always the margin: such a pair
        /// must not get closer.
        #[test]
        fn simultaneous_steps_never_collide(
            starts in proptest::collection::vec((-1.2..1.2f64, -1.2..1.2f64, 0.05..0.2f64), 2..14),
            obstacles in proptest::collection::vec((-1.5..1.5f64, -1.5..1.5f64, 0.05..0.3f64), 0..5),
            goals in proptest::collection::vec((-3.0..3.0f64, -3.0..3.0f64), 14),
            velocities in proptest::collection::vec((-0.146..0.146f64, -0.146..0.146f64), 14),
            c in (0.05..1.0f64, 0.0..1.0f64, 0.0..1.0f64),
            seed: u64,
        ) {
            // Keep the bodies of a valid world: drop whatever overlaps.
            // Their velocities (the last tick's) are any: they move the
            // pairs' boundaries, never their separation.
            let mut robots: Vec<Body> = Vec::new();
            let obstacles: Vec<Body> = obstacles
                .iter()
                .map(|&(x, y, r)| Body::still(Vector2::new(x, y), r))
                .collect();
            for (&(x, y, radius), &(vx, vy)) in starts.iter().zip(&velocities) {
                let b = Body {
                    velocity: Vector2::new(vx, vy),
                    ..Body::still(Vector2::new(x, y), radius)
                };
                let clear = robots.iter().all(|o| (o.center - b.center).norm() >= o.radius + b.radius)
                    && obstacles.iter().all(|o| (o.center - b.center).norm() >= o.radius + b.radius);
                if clear {
                    robots.push(b);
                }
            }
            let terms: Vec<ObstacleTerm> = obstacles
                .iter()
                .map(|o| ObstacleTerm { center: o.center, safety: o.radius + 0.15 })
                .collect();
            let sum = c.0 + c.1 + c.2;
            let params = EabcParams { generations: 10, ..EabcParams::default() };
            let margin = 0.01;
            let targets: Vec<Vector2<f64>> = robots
                .iter()
                .enumerate()
                .map(|(i, me)| {
                    let others: Vec<Body> = robots.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, b)| *b).collect();
                    let centres: Vec<Vector2<f64>> = others.iter().map(|b| b.center).collect();
                    let region = SafeRegion::new(&SafetyInputs {
                        position: me.center,
                        radius: me.radius,
                        step_radius: 0.146,
                        velocity: me.velocity,
                        robots: &others,
                        obstacles: &obstacles,
                        dt: 1.0,
                        margin,
                        turn_around: 1.0,
                    });
                    let step = plan_step(&StepRequest {
                        position: me.center,
                        goal: Vector2::new(goals[i].0, goals[i].1),
                        others: &centres,
                        obstacles: &terms,
                        weights: Weights { goal: c.0 / sum, obstacle: c.1 / sum, robot: c.2 / sum },
                        robot_safety: 0.25,
                        step_radius: 0.146,
                        params: &params,
                        seed: seed.wrapping_add(i as u64),
                        safe_region: Some(&region),
                    });
                    assert!(region.contains_point(step.target));
                    step.target
                })
                .collect();
            for (i, a) in robots.iter().enumerate() {
                prop_assert!((targets[i] - a.center).norm() <= 0.146 + 1e-12);
                // A pair that starts inside the margin (bodies clear) may
                // not get closer; every other pair keeps the margin.
                for (j, b) in robots.iter().enumerate().skip(i + 1) {
                    let need = (a.radius + b.radius + margin).min((a.center - b.center).norm());
                    let apart = (targets[i] - targets[j]).norm();
                    prop_assert!(apart >= need - 1e-9, "robots {i} and {j}: {apart} < {need}");
                    let swept = segment_distance(a.center, targets[i], b.center, targets[j]);
                    prop_assert!(swept >= need - 1e-9, "motions of {i} and {j}: {swept} < {need}");
                }
                for (k, o) in obstacles.iter().enumerate() {
                    let need = (a.radius + o.radius + margin).min((a.center - o.center).norm());
                    let clear = segment_distance(a.center, targets[i], o.center, o.center);
                    prop_assert!(clear >= need - 1e-9, "robot {i} and obstacle {k}: {clear} < {need}");
                }
            }
        }
    }
}
