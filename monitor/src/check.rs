//! Per-tick checks over a stream of world states, with no I/O.

use hdrhistogram::Histogram;
use shared::args::HostGroup;
use shared::grid::GridError;
use shared::run_dir::{
    ContactEvent, ContactKind, HostLatency, HostLatencyRow, Latency, LatencyRow, Outage, Outcome,
    Percentiles, PlannerStop, Report, RobotLatencyRow, RobotReport, LOCAL_HOST,
};
use shared::{RobotState, RobotStatus, WorldHeader, WorldView, NO_TICK};

/// A robot that moved less than this over [`STALL_TICKS`] ticks, away from
/// its goal, is stalled.
const STALL_DISTANCE: f64 = 0.02;
const STALL_TICKS: u64 = 10;
/// Contact events kept verbatim in the report.
const EVENTS_KEPT: usize = 100;

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The largest, or infinite (every pair) where one is not a number.
fn widest<const N: usize>(reaches: [f64; N]) -> f64 {
    reaches.into_iter().fold(
        0.0,
        |w, r| if r.is_nan() { f64::INFINITY } else { w.max(r) },
    )
}

/// Keeps what a grid query found, or, if the grid could not be read (the
/// world's fault), every one of `count` bodies.
fn or_all(found: Result<(), GridError>, near: &mut Vec<u32>, count: usize) {
    if found.is_err() {
        near.clear();
        near.extend(0..count as u32);
    }
}

fn histogram() -> Histogram<u64> {
    // 1 ns .. 100 s at 3 significant figures: fixed memory, whatever the run length.
    Histogram::new_with_bounds(1, 100_000_000_000, 3).expect("static bounds are valid")
}

/// The latency of the robots planned on one host.
struct HostStats {
    name: String,
    robots: Vec<u32>,
    down: Histogram<u64>,
    compute: Histogram<u64>,
    up: Histogram<u64>,
    round_trip: Histogram<u64>,
}

impl HostStats {
    fn new(name: String, robots: Vec<u32>) -> Self {
        Self {
            name,
            robots,
            down: histogram(),
            compute: histogram(),
            up: histogram(),
            round_trip: histogram(),
        }
    }

    fn latency(&self) -> Latency {
        Latency {
            down: percentiles(&self.down),
            compute: percentiles(&self.compute),
            up: percentiles(&self.up),
            round_trip: percentiles(&self.round_trip),
        }
    }
}

fn percentiles(h: &Histogram<u64>) -> Percentiles {
    let us = |ns: u64| ns as f64 / 1000.0;
    if h.is_empty() {
        return Percentiles {
            p50: 0.0,
            p90: 0.0,
            p99: 0.0,
            p999: 0.0,
            max: 0.0,
        };
    }
    Percentiles {
        p50: us(h.value_at_quantile(0.5)),
        p90: us(h.value_at_quantile(0.9)),
        p99: us(h.value_at_quantile(0.99)),
        p999: us(h.value_at_quantile(0.999)),
        max: us(h.max()),
    }
}

/// Two bodies in contact or intruding: two robots (by id, the smaller
/// first), or a robot and an obstacle (by index). Ordered by robot, then
/// robots before obstacles: the order new contacts are reported in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Pair {
    Robots(u32, u32),
    Obstacle(u32, u32),
}

/// What one robot's planner did, for its entry in `per_robot`.
#[derive(Debug, Clone, Copy, Default)]
struct PlannerTrack {
    /// The world's counts, as of the last state seen.
    plans_missing: u32,
    plans_rejected: u32,
    plans_late: u32,
    stopped_ticks: u64,
    round_trip_sum_ns: u64,
    round_trip_count: u64,
    round_trip_max_ns: u64,
    /// The goal it heads for; a new one (`world.shuttle`) means it got
    /// there and turned round: one more leg.
    goal: [f64; 2],
    legs: u64,
    /// Made way after arriving: steps taken, and ticks away from its goal;
    /// where it stood in the last state, if arrived.
    make_way_moves: u64,
    ticks_away: u64,
    parked_at: Option<[f64; 2]>,
    /// The index in `stops` of its stop not yet answered.
    open_stop: Option<usize>,
}

struct StallTrack {
    anchor: [f64; 2],
    since: u64,
    stalled: bool,
}

/// Everything the monitor learns from the world states it sees.
pub struct Observer {
    robot_safety: f64,
    goal_tolerance: f64,
    last: Option<(u64, u64)>, // (tick, publish_ns)
    first: Option<(u64, u64)>,
    start: Vec<[f64; 2]>,
    goals: Vec<[f64; 2]>,
    position: Vec<[f64; 2]>,
    path_length: Vec<f64>,
    arrived_tick: Vec<Option<u64>>,
    stall: Vec<StallTrack>,
    /// Last tick's pairs in contact and intruding, sorted.
    contacts: Vec<Pair>,
    intrusions: Vec<Pair>,
    scratch_contacts: Vec<Pair>,
    scratch_intrusions: Vec<Pair>,
    near: Vec<u32>,
    pub robot_collisions: u64,
    pub obstacle_collisions: u64,
    pub safety_intrusions: u64,
    pub stalls: u64,
    pub min_robot_distance: Option<f64>,
    pub min_robot_clearance: Option<f64>,
    pub min_obstacle_clearance: Option<f64>,
    pub ticks_unobserved: u64,
    pub lost_planners: usize,
    header: WorldHeader,
    planners: Vec<PlannerTrack>,
    stops: Vec<PlannerStop>,
    outages: Vec<Outage>,
    /// Per robot: the index in `outages` of its open outage.
    open_outage: Vec<Option<usize>>,
    /// Per robot: the `lost_tick` of its last outage ([`NO_TICK`] before
    /// any). A new one is an outage even when the robot is no longer lost
    /// in the state that shows it: a planner replaced within a tick is
    /// declared lost and taken back before the next state goes out.
    lost_seen: Vec<u64>,
    events: Vec<ContactEvent>,
    down: Histogram<u64>,
    compute: Histogram<u64>,
    up: Histogram<u64>,
    round_trip: Histogram<u64>,
    last_round_trip_ns: u64,
    /// The previous tick's row of `latency.csv`, once this sample carried
    /// its latencies.
    pub tick_latency: Option<LatencyRow>,
    /// With joined hosts: `local` first, then one per host; empty for a
    /// fleet on one machine.
    hosts: Vec<HostStats>,
    /// Per robot, its index in `hosts`.
    host_of: Vec<usize>,
    /// The previous tick's rows of `latency-by-host.csv`, with `tick_latency`.
    pub tick_host_latency: Vec<HostLatencyRow>,
    /// The previous tick's rows of `latency-by-robot.csv`: one per plan.
    pub tick_robot_latency: Vec<RobotLatencyRow>,
    /// The contacts and the safety intrusions that began at the tick last
    /// observed, in order (the replay page marks each).
    pub tick_new_contacts: Vec<Pair>,
    pub tick_new_intrusions: Vec<Pair>,
}

impl Observer {
    /// `goal_tolerance` only sharpens stall detection near the goal.
    pub fn new(goal_tolerance: f64) -> Self {
        Self {
            robot_safety: 0.0,
            goal_tolerance,
            last: None,
            first: None,
            start: Vec::new(),
            goals: Vec::new(),
            position: Vec::new(),
            path_length: Vec::new(),
            arrived_tick: Vec::new(),
            stall: Vec::new(),
            contacts: Vec::new(),
            intrusions: Vec::new(),
            scratch_contacts: Vec::new(),
            scratch_intrusions: Vec::new(),
            near: Vec::new(),
            robot_collisions: 0,
            obstacle_collisions: 0,
            safety_intrusions: 0,
            stalls: 0,
            min_robot_distance: None,
            min_robot_clearance: None,
            min_obstacle_clearance: None,
            ticks_unobserved: 0,
            lost_planners: 0,
            header: WorldHeader::default(),
            planners: Vec::new(),
            stops: Vec::new(),
            outages: Vec::new(),
            open_outage: Vec::new(),
            lost_seen: Vec::new(),
            events: Vec::new(),
            down: histogram(),
            compute: histogram(),
            up: histogram(),
            round_trip: histogram(),
            last_round_trip_ns: 0,
            tick_latency: None,
            hosts: Vec::new(),
            host_of: Vec::new(),
            tick_host_latency: Vec::new(),
            tick_robot_latency: Vec::new(),
            tick_new_contacts: Vec::new(),
            tick_new_intrusions: Vec::new(),
        }
    }

    /// Splits latency by host: the robots of `groups` plan on joined hosts
    /// (named by [`HostGroup::label`]), the others here.
    pub fn with_hosts(mut self, groups: &[HostGroup]) -> Self {
        if groups.is_empty() {
            return self;
        }
        self.hosts = std::iter::once(HostStats::new(LOCAL_HOST.into(), Vec::new()))
            .chain(
                groups
                    .iter()
                    .enumerate()
                    .map(|(k, g)| HostStats::new(g.label(k), g.robots.0.clone())),
            )
            .collect();
        self
    }

    /// Where robot `i`'s planner runs.
    fn host_name(&self, i: usize) -> String {
        match self.host_of.get(i) {
            Some(&h) => self.hosts[h].name.clone(),
            None => LOCAL_HOST.into(),
        }
    }

    pub fn collisions(&self) -> u64 {
        self.robot_collisions + self.obstacle_collisions
    }

    pub fn robots(&self) -> usize {
        self.start.len()
    }

    pub fn arrived(&self) -> usize {
        self.arrived_tick.iter().filter(|t| t.is_some()).count()
    }

    /// The tick robot `robot` (by index) first arrived at, if it has.
    pub fn arrived_tick(&self, robot: usize) -> Option<u64> {
        self.arrived_tick.get(robot).copied().flatten()
    }

    pub fn last_tick(&self) -> Option<u64> {
        self.last.map(|(t, _)| t)
    }

    /// Takes one world state.
    pub fn observe(&mut self, view: &WorldView) {
        let header = view.header;
        let robots = view.robots();
        let tick = header.tick;
        self.tick_latency = None;
        self.tick_host_latency.clear();
        self.tick_robot_latency.clear();
        self.tick_new_contacts.clear();
        self.tick_new_intrusions.clear();
        if let Some((last_tick, _)) = self.last {
            if tick <= last_tick {
                return; // a repeat (history) or out of order: already counted
            }
            self.ticks_unobserved += tick - last_tick - 1;
        }
        if self.start.is_empty() {
            self.start = robots.iter().map(|r| r.position).collect();
            self.goals = robots.iter().map(|r| r.goal).collect();
            self.position = self.start.clone();
            self.path_length = vec![0.0; robots.len()];
            self.arrived_tick = vec![None; robots.len()];
            self.open_outage = vec![None; robots.len()];
            self.planners = robots
                .iter()
                .map(|r| PlannerTrack {
                    goal: r.goal,
                    ..PlannerTrack::default()
                })
                .collect();
            self.lost_seen = vec![NO_TICK; robots.len()];
            if !self.hosts.is_empty() {
                let hosts = &mut self.hosts;
                self.host_of = robots
                    .iter()
                    .map(|r| {
                        let h = (1..hosts.len())
                            .find(|&h| hosts[h].robots.contains(&r.id))
                            .unwrap_or(0);
                        if h == 0 {
                            hosts[0].robots.push(r.id);
                        }
                        h
                    })
                    .collect();
            }
            self.stall = robots
                .iter()
                .map(|r| StallTrack {
                    anchor: r.position,
                    since: tick,
                    stalled: false,
                })
                .collect();
        }
        self.robot_safety = header.planner.robot_safety;
        self.header = *header;

        // Latency of the previous tick, carried in this sample.
        if let Some((last_tick, last_publish_ns)) = self.last {
            if last_tick + 1 == tick {
                let mut row = LatencyRow {
                    tick: last_tick,
                    plans: 0,
                    round_trip_us: header.previous_round_trip_ns as f64 / 1e3,
                    down_max_us: 0.0,
                    compute_max_us: 0.0,
                    up_max_us: 0.0,
                };
                self.tick_host_latency
                    .extend(self.hosts.iter().map(|h| HostLatencyRow {
                        host: h.name.clone(),
                        latency: LatencyRow {
                            round_trip_us: 0.0,
                            ..row
                        },
                    }));
                for (i, r) in robots.iter().enumerate() {
                    if r.plan_arrival_ns == 0 {
                        continue;
                    }
                    let down = r.plan_receive_ns.saturating_sub(last_publish_ns).max(1);
                    let compute = r
                        .plan_compute_end_ns
                        .saturating_sub(r.plan_receive_ns)
                        .max(1);
                    let up = r.plan_arrival_ns.saturating_sub(r.plan_send_ns).max(1);
                    let round_trip = r.plan_arrival_ns.saturating_sub(last_publish_ns);
                    let us = |ns: u64| ns as f64 / 1e3;
                    self.tick_robot_latency.push(RobotLatencyRow {
                        tick: last_tick,
                        robot: r.id,
                        down_us: us(down),
                        compute_us: us(compute),
                        up_us: us(up),
                        round_trip_us: us(round_trip),
                    });
                    if let Some(track) = self.planners.get_mut(i) {
                        track.round_trip_sum_ns += round_trip;
                        track.round_trip_count += 1;
                        track.round_trip_max_ns = track.round_trip_max_ns.max(round_trip);
                    }
                    let _ = self.down.record(down);
                    let _ = self.compute.record(compute);
                    let _ = self.up.record(up);
                    row.count_plan(down, compute, up);
                    if let Some(&h) = self.host_of.get(i) {
                        let stats = &mut self.hosts[h];
                        let _ = stats.down.record(down);
                        let _ = stats.compute.record(compute);
                        let _ = stats.up.record(up);
                        let host_row = &mut self.tick_host_latency[h].latency;
                        host_row.count_plan(down, compute, up);
                        // A host's round trip ends with its own last plan.
                        let round_trip = r.plan_arrival_ns.saturating_sub(last_publish_ns);
                        host_row.round_trip_us =
                            host_row.round_trip_us.max(round_trip as f64 / 1e3);
                    }
                }
                for (stats, row) in self.hosts.iter_mut().zip(&self.tick_host_latency) {
                    if row.latency.plans > 0 {
                        let _ = stats
                            .round_trip
                            .record((row.latency.round_trip_us * 1e3) as u64);
                    }
                }
                self.tick_latency = Some(row);
                if header.previous_round_trip_ns > 0 {
                    let _ = self.round_trip.record(header.previous_round_trip_ns);
                    self.last_round_trip_ns = header.previous_round_trip_ns;
                }
            }
        }
        self.last = Some((tick, header.publish_ns));
        self.first.get_or_insert((tick, header.publish_ns));

        self.lost_planners = 0;
        for (i, r) in robots.iter().enumerate().take(self.position.len()) {
            self.path_length[i] += dist(self.position[i], r.position);
            self.position[i] = r.position;
            let status = RobotStatus::from_wire(r.status);
            let new_loss = r.lost_tick != NO_TICK && r.lost_tick != self.lost_seen[i];
            if new_loss {
                if let Some(k) = self.open_outage[i].take() {
                    // Taken back and lost again between two states seen.
                    self.outages[k].restarted_tick = Some(r.lost_tick);
                }
                self.lost_seen[i] = r.lost_tick;
            }
            if status == Some(RobotStatus::PlannerLost) {
                self.lost_planners += 1;
            }
            if (status == Some(RobotStatus::PlannerLost) || new_loss)
                && self.open_outage[i].is_none()
            {
                self.open_outage[i] = Some(self.outages.len());
                let host = self.host_name(i);
                self.outages.push(Outage {
                    robot: r.id,
                    host,
                    killed_tick: r.killed_tick.min(r.lost_tick),
                    detected_tick: r.lost_tick,
                    restarted_tick: None,
                });
            }
            if status != Some(RobotStatus::PlannerLost) {
                if let Some(k) = self.open_outage[i].take() {
                    self.outages[k].restarted_tick = Some(tick);
                }
            }
            self.track_planner(i, r, tick);
            let track = &mut self.planners[i];
            if status == Some(RobotStatus::Arrived) {
                track.make_way_moves += u64::from(track.parked_at.is_some_and(|p| p != r.position));
                track.parked_at = Some(r.position);
            } else {
                track.parked_at = None;
            }
            track.ticks_away += u64::from(r.away != 0);
            let turned = r.goal != self.planners[i].goal;
            if turned {
                self.planners[i].goal = r.goal;
                self.planners[i].legs += 1;
            }
            if (status == Some(RobotStatus::Arrived) || turned) && self.arrived_tick[i].is_none() {
                self.arrived_tick[i] = Some(tick);
            }
            let s = &mut self.stall[i];
            if dist(s.anchor, r.position) >= STALL_DISTANCE || self.arrived_tick[i].is_some() {
                *s = StallTrack {
                    anchor: r.position,
                    since: tick,
                    stalled: false,
                };
            } else if !s.stalled
                && tick - s.since >= STALL_TICKS
                && dist(r.position, r.goal) > self.goal_tolerance
            {
                s.stalled = true;
                self.stalls += 1;
            }
        }

        self.check_pairs(view);
    }

    /// Robot `i`'s fault counts and stops, from its state at `tick`.
    fn track_planner(&mut self, i: usize, r: &RobotState, tick: u64) {
        let track = &mut self.planners[i];
        track.plans_missing = r.plans_missing;
        track.plans_rejected = r.plans_rejected;
        track.plans_late = r.plans_late;
        if r.stopped != 0 {
            track.stopped_ticks += 1;
            if track.open_stop.is_none() {
                track.open_stop = Some(self.stops.len());
                self.stops.push(PlannerStop {
                    robot: r.id,
                    stopped_tick: tick,
                    continued_tick: None,
                    answered_tick: None,
                });
            }
        } else if let Some(k) = track.open_stop {
            let stop = &mut self.stops[k];
            let continued = *stop.continued_tick.get_or_insert(tick);
            // This state carries the plan accepted for the tick before.
            if r.plan_arrival_ns != 0 && tick > continued {
                stop.answered_tick = Some(tick - 1);
                track.open_stop = None;
            }
        }
    }

    /// Contacts, intrusions and the closest approaches of this tick. Only
    /// pairs that can count are looked at, found through the world's
    /// grids: those in contact or intruding (within the largest radii and
    /// security radius) and those closer than the closest so far (nothing
    /// farther can lower a minimum). Until there is a closest, every pair.
    /// The report is the same as from looking at every pair.
    fn check_pairs(&mut self, view: &WorldView) {
        let (robots, obstacles) = (view.robots(), view.obstacles());
        let e = &view.header.extents;
        let far = |m: Option<f64>| m.unwrap_or(f64::INFINITY);
        // No term for the closest distance: the pair of the closest
        // clearance is at most that plus two of the largest radii apart,
        // and the closest distance is no farther than that pair.
        let robot_reach = widest([
            2.0 * e.robot_radius,
            self.robot_safety,
            far(self.min_robot_clearance) + 2.0 * e.robot_radius,
        ]);
        let obstacle_reach = widest([
            e.robot_radius + e.obstacle_radius,
            e.obstacle_safety,
            far(self.min_obstacle_clearance) + e.robot_radius + e.obstacle_radius,
        ]);
        // Rounding in the grid's own arithmetic is covered by a hair more.
        let slack = |reach: f64| reach * (1.0 + 1e-9) + 1e-9;
        let mut contacts = std::mem::take(&mut self.scratch_contacts);
        let mut intrusions = std::mem::take(&mut self.scratch_intrusions);
        let mut near = std::mem::take(&mut self.near);
        contacts.clear();
        intrusions.clear();
        for (i, a) in robots.iter().enumerate() {
            near.clear();
            let found = view.robots_near(a.position, slack(robot_reach), &mut near);
            or_all(found, &mut near, robots.len());
            for b in near
                .iter()
                .filter(|&&j| j as usize > i)
                .map(|&j| &robots[j as usize])
            {
                let d = dist(a.position, b.position);
                self.min_robot_distance = Some(self.min_robot_distance.map_or(d, |m| m.min(d)));
                let clearance = d - a.radius - b.radius;
                self.min_robot_clearance = Some(
                    self.min_robot_clearance
                        .map_or(clearance, |m| m.min(clearance)),
                );
                let pair = Pair::Robots(a.id, b.id);
                if d < a.radius + b.radius {
                    contacts.push(pair);
                }
                if d < self.robot_safety {
                    intrusions.push(pair);
                }
            }
            near.clear();
            let found = view.obstacles_near(a.position, slack(obstacle_reach), &mut near);
            or_all(found, &mut near, obstacles.len());
            for &k in &near {
                let o = &obstacles[k as usize];
                let d = dist(a.position, o.center);
                let clearance = d - a.radius - o.radius;
                self.min_obstacle_clearance = Some(
                    self.min_obstacle_clearance
                        .map_or(clearance, |m| m.min(clearance)),
                );
                let pair = Pair::Obstacle(a.id, k);
                if clearance < 0.0 {
                    contacts.push(pair);
                }
                if d < o.safety {
                    intrusions.push(pair);
                }
            }
        }
        // Sorted, so that new contacts are reported in a fixed order.
        contacts.sort_unstable();
        intrusions.sort_unstable();
        let tick = view.header.tick;
        for pair in contacts
            .iter()
            .filter(|p| self.contacts.binary_search(p).is_err())
        {
            self.tick_new_contacts.push(*pair);
            let (kind, a, b, d) = match *pair {
                Pair::Robots(a, b) => {
                    self.robot_collisions += 1;
                    (
                        ContactKind::RobotRobot,
                        a,
                        b,
                        dist(robots[a as usize].position, robots[b as usize].position),
                    )
                }
                Pair::Obstacle(a, k) => {
                    self.obstacle_collisions += 1;
                    (
                        ContactKind::RobotObstacle,
                        a,
                        k,
                        dist(robots[a as usize].position, obstacles[k as usize].center),
                    )
                }
            };
            if self.events.len() < EVENTS_KEPT {
                self.events.push(ContactEvent {
                    tick,
                    kind,
                    a,
                    b,
                    distance: d,
                });
            }
        }
        self.tick_new_intrusions.extend(
            intrusions
                .iter()
                .filter(|p| self.intrusions.binary_search(p).is_err()),
        );
        self.safety_intrusions += self.tick_new_intrusions.len() as u64;
        // This tick's sets become the last; the last's buffers the scratch.
        self.scratch_contacts = std::mem::replace(&mut self.contacts, contacts);
        self.scratch_intrusions = std::mem::replace(&mut self.intrusions, intrusions);
        self.near = near;
    }

    /// Whether the run passed: every robot arrived and nothing collided.
    pub fn passed(&self) -> bool {
        !self.start.is_empty() && self.arrived() == self.robots() && self.collisions() == 0
    }

    pub fn status_line(&self) -> String {
        format!(
            "tick {:>4} | arrived {}/{} | min sep {} | round trip {:.0} us | lost planners {} | collisions {}",
            self.last_tick().unwrap_or(0),
            self.arrived(),
            self.robots(),
            self.min_robot_distance.map_or("-".to_string(), |d| format!("{d:.3} m")),
            self.last_round_trip_ns as f64 / 1000.0,
            self.lost_planners,
            self.collisions(),
        )
    }

    /// Ticks per second of wall time between the first and the last tick
    /// observed (0 with fewer than two).
    fn ticks_per_s(&self) -> f64 {
        match (self.first, self.last) {
            (Some((t0, ns0)), Some((t1, ns1))) if t1 > t0 && ns1 > ns0 => {
                (t1 - t0) as f64 / ((ns1 - ns0) as f64 / 1e9)
            }
            _ => 0.0,
        }
    }

    pub fn report(&self, scenario: &str, fleet: &str, outcome: Outcome) -> Report {
        let all_arrived = !self.start.is_empty() && self.arrived() == self.robots();
        Report {
            scenario: scenario.to_string(),
            fleet: fleet.to_string(),
            outcome,
            robots: self.robots(),
            ticks: self.last_tick().unwrap_or(0),
            all_arrived,
            arrived: self.arrived(),
            collisions: self.collisions(),
            robot_collisions: self.robot_collisions,
            obstacle_collisions: self.obstacle_collisions,
            safety_intrusions: self.safety_intrusions,
            min_robot_distance: self.min_robot_distance,
            min_robot_clearance: self.min_robot_clearance,
            min_obstacle_clearance: self.min_obstacle_clearance,
            makespan_ticks: if all_arrived {
                self.arrived_tick.iter().flatten().max().copied()
            } else {
                None
            },
            per_robot: (0..self.robots())
                .map(|i| {
                    let track = &self.planners[i];
                    RobotReport {
                        plans_missing: track.plans_missing.into(),
                        plans_rejected: track.plans_rejected.into(),
                        plans_late: track.plans_late.into(),
                        stopped_ticks: track.stopped_ticks,
                        round_trip_mean_us: match track.round_trip_count {
                            0 => 0.0,
                            n => track.round_trip_sum_ns as f64 / n as f64 / 1e3,
                        },
                        round_trip_max_us: track.round_trip_max_ns as f64 / 1e3,
                        legs: track.legs,
                        make_way_moves: track.make_way_moves,
                        ticks_away: track.ticks_away,
                        ..RobotReport::new(
                            i as u32,
                            self.arrived_tick[i],
                            self.path_length[i],
                            dist(self.start[i], self.goals[i]),
                        )
                    }
                })
                .collect(),
            plans_missing: self.header.plans_missing,
            plans_rejected: self.header.plans_rejected,
            plans_late: self.header.plans_late,
            stalls: self.stalls,
            ticks_unobserved: self.ticks_unobserved,
            ticks_per_s: self.ticks_per_s(),
            tick0_publish_ns: self.first.filter(|(t, _)| *t == 0).map(|(_, ns)| ns),
            latency_us: Latency {
                down: percentiles(&self.down),
                compute: percentiles(&self.compute),
                up: percentiles(&self.up),
                round_trip: percentiles(&self.round_trip),
            },
            latency_by_host: self
                .hosts
                .iter()
                .map(|h| HostLatency {
                    host: h.name.clone(),
                    robots: h.robots.clone(),
                    latency_us: h.latency(),
                })
                .collect(),
            planner_outages: self.outages.clone(),
            planner_stops: self.stops.clone(),
            collision_events: self.events.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::world_state::WorldWriter;
    use shared::{RobotState, NO_TICK};

    fn header(tick: u64, robots: u32) -> WorldHeader {
        WorldHeader {
            tick,
            robot_count: robots,
            publish_ns: 1_000 * tick,
            ..WorldHeader::default()
        }
    }

    fn body(positions: &[[f64; 2]], status: &[RobotStatus]) -> Vec<RobotState> {
        positions
            .iter()
            .enumerate()
            .map(|(i, p)| RobotState {
                id: i as u32,
                position: *p,
                goal: [9.0, 9.0],
                radius: 0.1,
                status: status[i] as u32,
                ..RobotState::EMPTY
            })
            .collect()
    }

    /// Lets `o` see `robots` at the tick of `header`, as a monitor sees a
    /// sample: laid out and read back.
    fn see(o: &mut Observer, header: &WorldHeader, robots: &[RobotState]) {
        let mut header = *header;
        let words = WorldWriter::default()
            .write(&mut header, robots, &[], 0.5)
            .to_vec();
        o.observe(&WorldView::new(&header, &words).unwrap());
    }

    #[test]
    fn a_contact_is_one_collision_however_long_it_lasts() {
        let mut o = Observer::new(0.1);
        let m = RobotStatus::Moving;
        let mut h = header(0, 2);
        h.planner.robot_safety = 0.25;
        see(&mut o, &h, &body(&[[0.0, 0.0], [1.0, 0.0]], &[m, m]));
        for t in 1..4 {
            let mut h = header(t, 2);
            h.planner.robot_safety = 0.25;
            see(&mut o, &h, &body(&[[0.0, 0.0], [0.15, 0.0]], &[m, m]));
        }
        assert_eq!(o.robot_collisions, 1);
        assert_eq!(o.safety_intrusions, 1);
        assert!((o.min_robot_distance.unwrap() - 0.15).abs() < 1e-12);
        assert!(!o.passed());
    }

    #[test]
    fn each_tick_yields_its_latency_row() {
        let mut o = Observer::new(0.1);
        let m = [RobotStatus::Moving];
        see(&mut o, &header(0, 1), &body(&[[0.0, 0.0]], &m));
        let mut b = body(&[[0.1, 0.0]], &m);
        b[0].plan_receive_ns = 300; // tick 0 was published at 0 ns
        b[0].plan_compute_end_ns = 500;
        b[0].plan_send_ns = 600;
        b[0].plan_arrival_ns = 1_000;
        let mut h = header(1, 1);
        h.previous_round_trip_ns = 1_000;
        see(&mut o, &h, &b);
        let row = o.tick_latency.expect("a row for tick 0");
        assert_eq!((row.tick, row.plans), (0, 1));
        assert_eq!(
            (
                row.down_max_us,
                row.compute_max_us,
                row.up_max_us,
                row.round_trip_us
            ),
            (0.3, 0.2, 0.4, 1.0)
        );
    }

    /// With a joined host, each host's row and distribution hold only its
    /// own robots; an outage names the host.
    #[test]
    fn latency_and_outages_are_split_by_host() {
        let mut o = Observer::new(0.1).with_hosts(&["b=1".parse().unwrap()]);
        let m = [RobotStatus::Moving; 2];
        see(&mut o, &header(0, 2), &body(&[[0.0, 0.0], [5.0, 0.0]], &m));
        let mut b = body(&[[0.1, 0.0], [5.1, 0.0]], &m);
        for (r, arrival) in b.iter_mut().zip([1_000, 3_000]) {
            r.plan_receive_ns = 300;
            r.plan_compute_end_ns = 500;
            r.plan_send_ns = 600;
            r.plan_arrival_ns = arrival;
        }
        let mut h = header(1, 2);
        h.previous_round_trip_ns = 3_000;
        see(&mut o, &h, &b);
        let rows: Vec<(String, u64, f64, f64)> = o
            .tick_host_latency
            .iter()
            .map(|r| {
                let l = &r.latency;
                (r.host.clone(), l.plans, l.round_trip_us, l.up_max_us)
            })
            .collect();
        assert_eq!(
            rows,
            vec![("local".into(), 1, 1.0, 0.4), ("b".into(), 1, 3.0, 2.4)]
        );
        let mut lost = body(&[[0.1, 0.0], [5.1, 0.0]], &m);
        lost[1].status = RobotStatus::PlannerLost as u32;
        lost[1].lost_tick = 2;
        lost[1].killed_tick = 2;
        see(&mut o, &header(2, 2), &lost);
        let report = o.report("s", "f", Outcome::Finished);
        let hosts: Vec<(&str, &[u32], f64)> = report
            .latency_by_host
            .iter()
            // The histograms keep three significant figures.
            .map(|h| {
                let max = h.latency_us.round_trip.max;
                (
                    h.host.as_str(),
                    &h.robots[..],
                    (max * 100.0).round() / 100.0,
                )
            })
            .collect();
        assert_eq!(hosts, vec![("local", &[0][..], 1.0), ("b", &[1][..], 3.0)]);
        assert_eq!(report.planner_outages[0].host, "b");
        // One machine: no split.
        assert!(Observer::new(0.1)
            .report("s", "f", Outcome::Finished)
            .latency_by_host
            .is_empty());
    }

    #[test]
    fn unobserved_ticks_are_counted() {
        let mut o = Observer::new(0.1);
        let m = [RobotStatus::Moving];
        see(&mut o, &header(0, 1), &body(&[[0.0, 0.0]], &m));
        see(&mut o, &header(4, 1), &body(&[[0.0, 0.0]], &m));
        assert_eq!(o.ticks_unobserved, 3);
    }

    #[test]
    fn outages_open_and_close_with_the_status() {
        let mut o = Observer::new(0.1);
        see(
            &mut o,
            &header(0, 1),
            &body(&[[0.0, 0.0]], &[RobotStatus::Moving]),
        );
        let mut lost = body(&[[0.0, 0.0]], &[RobotStatus::PlannerLost]);
        lost[0].killed_tick = 3;
        lost[0].lost_tick = 3;
        see(&mut o, &header(4, 1), &lost);
        see(&mut o, &header(5, 1), &lost);
        see(
            &mut o,
            &header(7, 1),
            &body(&[[0.0, 0.0]], &[RobotStatus::Holding]),
        );
        let r = o.report("s", "f", Outcome::Finished);
        assert_eq!(
            r.planner_outages,
            vec![Outage {
                robot: 0,
                host: "local".into(),
                killed_tick: 3,
                detected_tick: 3,
                restarted_tick: Some(7)
            }]
        );
        assert_eq!(NO_TICK, u64::MAX);
    }

    /// A planner replaced within a tick is lost and back before the next
    /// state goes out: the state shows only the new `lost_tick`. That is
    /// an outage too, over when it is seen; the next state keeps the same
    /// `lost_tick` and opens nothing, and a later loss is another outage.
    #[test]
    fn a_loss_seen_only_in_its_lost_tick_is_an_outage() {
        let mut o = Observer::new(0.1);
        let moving = |killed: u64, lost: u64| {
            let mut b = body(&[[0.0, 0.0]], &[RobotStatus::Holding]);
            b[0].killed_tick = killed;
            b[0].lost_tick = lost;
            b
        };
        see(&mut o, &header(0, 1), &moving(NO_TICK, NO_TICK));
        see(&mut o, &header(5, 1), &moving(4, 4));
        see(&mut o, &header(6, 1), &moving(4, 4));
        see(&mut o, &header(9, 1), &moving(8, 9));
        let r = o.report("s", "f", Outcome::Finished);
        let outage = |killed_tick, detected_tick, restarted| Outage {
            robot: 0,
            host: "local".into(),
            killed_tick,
            detected_tick,
            restarted_tick: Some(restarted),
        };
        assert_eq!(r.planner_outages, vec![outage(4, 4, 5), outage(8, 9, 9)]);
    }

    /// A stopped planner (`--stop 0@2:2`): stopped in the states of ticks 2
    /// and 3, continued at 4, whose plan is late; the plan for tick 4 is
    /// the first one accepted, seen in the state of tick 5. Its counts and
    /// round trips are the robot's own.
    #[test]
    fn a_stop_is_dated_and_each_robot_has_its_own_counts() {
        let mut o = Observer::new(0.1);
        for tick in 0..7u64 {
            let mut b = body(&[[0.0, 0.0], [1.0, 1.0]], &[RobotStatus::Moving; 2]);
            let stopped = (2..4).contains(&tick);
            b[0].stopped = u32::from(stopped);
            // The plan of the tick before came unless it was stopped then
            // (ticks 2, 3) or answered late (4); robot 1's always came,
            // 200 ns after its publish.
            let answered = tick > 0 && !(3..=5).contains(&tick);
            let before = 1_000 * tick.saturating_sub(1);
            b[0].plan_arrival_ns = if answered { before + 500 } else { 0 };
            b[1].plan_arrival_ns = if tick > 0 { before + 200 } else { 0 };
            b[0].plans_missing = tick.clamp(2, 4) as u32 - 2;
            b[0].plans_rejected = u32::from(tick >= 5);
            b[0].plans_late = u32::from(tick >= 5);
            see(&mut o, &header(tick, 2), &b);
        }
        let r = o.report("s", "f", Outcome::Finished);
        assert_eq!(
            r.planner_stops,
            vec![PlannerStop {
                robot: 0,
                stopped_tick: 2,
                continued_tick: Some(4),
                answered_tick: Some(5),
            }]
        );
        let (a, b) = (&r.per_robot[0], &r.per_robot[1]);
        assert_eq!(
            (
                a.plans_missing,
                a.plans_rejected,
                a.plans_late,
                a.stopped_ticks
            ),
            (2, 1, 1, 2)
        );
        assert_eq!(
            (
                b.plans_missing,
                b.plans_rejected,
                b.plans_late,
                b.stopped_ticks
            ),
            (0, 0, 0, 0)
        );
        assert_eq!((a.round_trip_mean_us, a.round_trip_max_us), (0.5, 0.5));
        assert_eq!((b.round_trip_mean_us, b.round_trip_max_us), (0.2, 0.2));
    }

    /// Looking only at the pairs the grids give reports exactly what
    /// looking at every pair does (a grid of one cell gives every pair):
    /// on a crowd wandering among obstacles, bumping and parting.
    mod through_the_grids {
        use super::*;
        use proptest::prelude::*;
        use shared::ObstacleState;

        fn obstacle(center: [f64; 2], radius: f64) -> ObstacleState {
            ObstacleState {
                center,
                radius,
                safety: radius + 0.1,
                velocity: [0.0; 2],
                course_time: f64::INFINITY,
            }
        }

        /// The closest clearance can shrink between bodies farther apart
        /// than any contact, intrusion or closest distance: big robots
        /// 1.5 m apart (clearance 0.5) beyond small ones 1 m apart
        /// (clearance 0.9); a robot closing in on a far obstacle.
        #[test]
        fn a_closing_pair_far_from_every_other_lowers_the_minimum() {
            let mut o = Observer::new(0.1);
            for (tick, gap) in [1.6, 1.5].into_iter().enumerate() {
                let mut robots = body(
                    &[
                        [0.0, 0.0],
                        [1.0, 0.0],
                        [0.0, 5.0],
                        [gap, 5.0],
                        [100.0, 100.0 + 20.0 * gap],
                    ],
                    &[RobotStatus::Moving; 5],
                );
                for (r, radius) in robots.iter_mut().zip([0.05, 0.05, 0.5, 0.5, 0.1]) {
                    r.radius = radius;
                }
                // The second obstacle spans the grid past the robot.
                let obstacles = [obstacle([100.0, 100.0], 0.1), obstacle([100.0, 200.0], 0.1)];
                let mut h = header(tick as u64, 5);
                h.planner.robot_safety = 0.25;
                let words = WorldWriter::default()
                    .write(&mut h, &robots, &obstacles, 0.05)
                    .to_vec();
                o.observe(&WorldView::new(&h, &words).unwrap());
            }
            assert!((o.min_robot_clearance.unwrap() - 0.5).abs() < 1e-12);
            assert!((o.min_obstacle_clearance.unwrap() - 29.8).abs() < 1e-12);
            assert!((o.min_robot_distance.unwrap() - 1.0).abs() < 1e-12);
        }

        /// One tick's robots and obstacles, from a walk of `steps`.
        fn crowd(start: &[[f64; 2]], steps: &[Vec<[f64; 2]>], tick: usize) -> Vec<RobotState> {
            let status = vec![RobotStatus::Moving; start.len()];
            let mut at = body(start, &status);
            for step in &steps[..tick] {
                for (r, s) in at.iter_mut().zip(step) {
                    r.position = [r.position[0] + s[0], r.position[1] + s[1]];
                }
            }
            for (i, r) in at.iter_mut().enumerate() {
                r.radius = 0.05 + 0.025 * (i % 19) as f64;
            }
            at
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(32))]

            #[test]
            fn the_report_is_that_of_every_pair(
                side in prop::sample::select(vec![5.0, 30.0]),
                start in prop::collection::vec([0.0..1.0f64, 0.0..1.0f64], 2..120),
                walk in prop::collection::vec(prop::collection::vec([-0.2..0.2f64, -0.2..0.2f64], 120), 30),
                places in prop::collection::vec(([0.0..5.0f64, 0.0..5.0f64], 0.05..0.6f64, 0.0..0.5f64), 0..30),
            ) {
                // Dense, bumping at once, or sparse, the closest approach
                // shrinking tick by tick.
                let start: Vec<[f64; 2]> = start.iter().map(|p| [p[0] * side, p[1] * side]).collect();
                let obstacles: Vec<ObstacleState> = places
                    .iter()
                    .map(|&(center, radius, extra)| ObstacleState {
                        center: [center[0] * side / 5.0, center[1] * side / 5.0],
                        radius,
                        safety: radius + extra,
                        velocity: [0.0; 2],
                        course_time: f64::INFINITY,
                    })
                    .collect();
                let (mut culled, mut every) = (Observer::new(0.1), Observer::new(0.1));
                for tick in 0..walk.len() {
                    let robots = crowd(&start, &walk, tick);
                    for (observer, min_cell) in [(&mut culled, 0.05), (&mut every, f64::MAX)] {
                        let mut h = header(tick as u64, robots.len() as u32);
                        h.planner.robot_safety = 0.25;
                        let words = WorldWriter::default()
                            .write(&mut h, &robots, &obstacles, min_cell)
                            .to_vec();
                        observer.observe(&WorldView::new(&h, &words).unwrap());
                    }
                }
                // A crowd this dense bumps: the contacts were compared too.
                if side == 5.0 && start.len() >= 60 {
                    prop_assert!(every.collisions() > 0 && every.safety_intrusions > 0);
                }
                                let a = culled.report("s", "f", Outcome::Finished);
                let b = every.report("s", "f", Outcome::Finished);
                prop_assert_eq!(a, b);
            }
        }
    }
}
