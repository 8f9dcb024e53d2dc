//! Planned coordination ([`Planned`], a [`Coordinator`]): each robot drives from stop to stop of
//! its route in the joint plan ([`crate::coord`]), and heads for its next stop only when the
//! schedule allows it (every robot planned near that stop before it has moved on) and parry's
//! distance query finds the disc at that stop clear of those robots' discs. The robots are
//! planned again when one leaves its route, and after every round of its [`Targets`].

use std::collections::VecDeque;
use std::sync::Arc;

use parry2d::query;
use parry2d::shape::Ball;

use super::coordinator::Coordinator;
use super::joint::{plan_from_on, PlanState};
use super::state::MissionState;
use super::tasks::{self, Targets};
use crate::coord::{shortcut, Coordination};
use crate::sim::controller::{dist, dist_to_path};
use crate::sim::geom_unit as unit;
use crate::sim::recorder::Recorder;
use crate::sim::{EventKind, MissionReport, YieldStatus};

/// Surface gap (metres) that parry must measure between a robot's disc at its next stop and the
/// disc of every robot scheduled there before it, on top of the schedule's order.
pub const CLEAR_GAP: f64 = 0.15;

/// Seconds a robot must stay farther than `sim.replan_deviation` from its route before the
/// robots are planned again.
pub const REPLAN_AFTER: f64 = 2.0;

/// Seconds a pending replan waits for every robot to stand at a stop before it plans anyway.
pub const REPLAN_WAIT: f64 = 10.0;

/// Memory bound of a replan's search, bytes (smaller than the first plan's: it runs inside a
/// control tick).
pub const REPLAN_MEMORY: usize = 32 << 20;

/// Memory bound of each search of a round that sends robots to frontier targets, bytes: such
/// rounds come every few seconds and are halved when they fail (`docs/exploration.md`), so a
/// search that would need more is cut short and fewer robots move instead.
pub const EXPLORE_MEMORY: usize = 8 << 20;

/// The state of a plan's execution.
struct Execution {
    coord: Arc<Coordination>,
    /// Per robot, the index of the last stop reached (the number of stops once it left).
    progress: Vec<u32>,
    /// Per robot, whether it was allowed to head for its next stop and has not reached it yet.
    going: Vec<bool>,
    /// Per robot going, the stop it heads for: the next, or a later one it drives straight to
    /// (`sim.shortcuts`, [`crate::coord::shortcut`]).
    target: Vec<u32>,
    /// Per robot, the stop its progress counts as to the robots that wait for it: its progress,
    /// or on a straight drive the farthest stop of the drive whose release fraction it has
    /// driven past ([`shortcut::Scratch::release_fractions`]). Never decreases within a plan.
    reached: Vec<u32>,
    /// Per robot on a straight drive, the drive's release fractions (empty once it was cut
    /// short: then only arrival counts).
    release: Vec<Vec<f64>>,
    /// Buffers of the straight drives' tests.
    scratch: shortcut::Scratch,
    /// Per robot, since when it has been off its route (see [`REPLAN_AFTER`]).
    off_route_since: Vec<Option<f64>>,
    /// Per robot, the indices of the stops of the victims it has not picked up yet, in order.
    pickup_stops: Vec<VecDeque<usize>>,
}

impl Execution {
    fn new(coord: Arc<Coordination>) -> Self {
        let n = coord.schedule.routes.len();
        let pickup_stops = (0..n)
            .map(|i| {
                // The leg advances at the first arrival at each victim's vertex in turn.
                let route = &coord.schedule.routes[i];
                let mut stops = VecDeque::new();
                let mut at = 0;
                for &v in &coord.victim_vertices[i] {
                    while at < route.len() && route[at].v != v {
                        at += 1;
                    }
                    stops.push_back(at.min(route.len().saturating_sub(1)));
                }
                stops
            })
            .collect();
        let scratch = coord.shortcut_scratch();
        Self {
            coord,
            progress: vec![0; n],
            going: vec![false; n],
            target: vec![0; n],
            reached: vec![0; n],
            release: (0..n)
                .map(|_| Vec::with_capacity(shortcut::MAX_STOPS + 2))
                .collect(),
            scratch,
            off_route_since: vec![None; n],
            pickup_stops,
        }
    }

    /// Whether robot `i` at stop `p` must still pick a victim up there.
    fn picking_up(&self, i: usize, p: usize) -> bool {
        self.pickup_stops[i].front() == Some(&p)
    }

    /// Whether robot `i`, standing at stop `p`, stays for its victim there.
    fn stays_for_victim(&self, st: &MissionState<'_>, i: usize, p: usize) -> bool {
        self.picking_up(i, p) && st.robots[i].to_victim()
    }

    /// Position of stop `p` of robot `i`.
    fn stop(&self, i: usize, p: usize) -> [f64; 2] {
        self.coord.graph.point(self.coord.schedule.routes[i][p].v)
    }

    /// Robot `i` at `pos` on a straight drive not cut short: the drive's ends `a`, `b` and the
    /// dot product of `pos - a` with `b - a`; `None` on a drive to the next stop.
    fn on_drive(&self, i: usize, pos: [f64; 2]) -> Option<([f64; 2], [f64; 2], f64)> {
        if !self.going[i] || self.release[i].len() < 3 {
            return None;
        }
        let (a, b) = (
            self.stop(i, self.progress[i] as usize),
            self.stop(i, self.target[i] as usize),
        );
        let dot = (pos[0] - a[0]) * (b[0] - a[0]) + (pos[1] - a[1]) * (b[1] - a[1]);
        Some((a, b, dot))
    }

    /// Robot `i` on a straight drive at `pos`: the stops whose release fractions it has driven
    /// past count as reached to the others.
    fn pass_stops(&mut self, i: usize, pos: [f64; 2]) {
        let Some((a, b, dot)) = self.on_drive(i, pos) else {
            return;
        };
        let (ux, uy) = (b[0] - a[0], b[1] - a[1]);
        let along = dot / (ux * ux + uy * uy);
        let passed = self.release[i].iter().take_while(|&&f| f <= along).count();
        let at = (self.progress[i] as usize + passed.max(1) - 1) as u32;
        self.reached[i] = self.reached[i].max(at);
    }

    /// Robot `i` at `pos` on a straight drive (not cut short): the point it steers for, pure
    /// pursuit of the segment with a lookahead of one edge (so that a robot pushed off the
    /// segment steers back onto it, where the drive's tests and releases hold, instead of
    /// heading for the far end from where it was pushed to); `None` on a drive to the next stop.
    ///
    /// The point is where the lookahead circle around the robot meets the segment ahead, or,
    /// when the robot is farther off than the lookahead, its foot on the segment: it heads back
    /// across before along. (Aiming one edge ahead of the foot whatever the offset, a robot
    /// pushed 0.9 m off by a slip steered diagonally, with a component toward a robot standing
    /// beside the segment; the collision monitor held both face to face and the watchdog ended
    /// the mission: the lanes deadlock of rooms-s1001-n9, `tests/data/regressions`.)
    fn pursuit_point(&self, i: usize, pos: [f64; 2]) -> Option<[f64; 2]> {
        let (a, b, dot) = self.on_drive(i, pos)?;
        let (ux, uy) = (b[0] - a[0], b[1] - a[1]);
        let len = ux.hypot(uy);
        let foot = dot / len;
        let off = ((pos[0] - a[0]) * uy - (pos[1] - a[1]) * ux).abs() / len;
        let look = self.coord.graph.cell;
        let ahead = (look * look - off * off).max(0.0).sqrt();
        let t = ((foot + ahead) / len).clamp(0.0, 1.0);
        Some([a[0] + t * ux, a[1] + t * uy])
    }

    /// Arrival tolerance at a stop, metres.
    fn tolerance(&self) -> f64 {
        (0.6 * self.coord.graph.cell).min(0.3)
    }
}

/// Why the robots are planned again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Replan {
    /// A robot left its route.
    OffRoute(usize),
    /// A new round of targets (a drop, a victim found, a failure, a map change).
    Round,
}

/// Planned coordination: the joint plan's execution, its replans, and the rounds of `T` that
/// say where the robots go next.
pub(crate) struct Planned<T: Targets> {
    ex: Execution,
    targets: T,
    /// The robots are to be planned again since this time: no robot sets off for a new stop
    /// until every robot stands at one.
    replan_pending: Option<(Replan, f64)>,
    /// Replans that produced no plan in a row (each doubles the wait before the next).
    replan_failures: u32,
    /// No replan before this time.
    next_replan_at: f64,
    /// Scratch: which robots were under control when the tick's coordination began.
    was_active: Vec<bool>,
    /// What the report says of the coordination.
    stats: Stats,
}

/// The makespan's factors as the execution goes (the report's `bound_s`, `plan_makespan_s`,
/// `replans`, `rounds`, `replan_time_s`, and each robot's `wait_s`).
#[derive(Debug, Clone, Default)]
struct Stats {
    /// The first joint plan's bound and makespan, in plan steps, and the graph's edge, metres.
    bound_steps: u32,
    makespan_steps: u32,
    critical_steps: Option<u32>,
    edge_m: f64,
    /// The first plan's graph: `"lanes"` or `"centres"`.
    graph: &'static str,
    /// Whether the first plan's steps were measured (at the first tick: where each robot
    /// leaves needs the exits).
    measured: bool,
    replans: u32,
    rounds: u32,
    pending_s: f64,
    wait_s: Vec<f64>,
}

impl<T: Targets> Planned<T> {
    /// Execution of the joint plan `coord`, with the rounds of `targets`.
    pub fn new(coord: Arc<Coordination>, targets: T) -> Self {
        let stats = Stats {
            bound_steps: coord.bound_steps,
            edge_m: coord.graph.cell,
            graph: if coord.on_lanes { "lanes" } else { "centres" },
            wait_s: vec![0.0; coord.schedule.routes.len()],
            ..Stats::default()
        };
        Self {
            stats,
            ex: Execution::new(coord),
            targets,
            replan_pending: None,
            replan_failures: 0,
            next_replan_at: 0.0,
            was_active: Vec::new(),
        }
    }
}

impl<T: Targets> Coordinator for Planned<T> {
    fn steer(
        &mut self,
        st: &mut MissionState<'_>,
        commands: &mut [[f64; 2]],
        rec: &mut dyn Recorder,
    ) {
        self.was_active.clear();
        self.was_active
            .extend(st.robots.iter().map(|r| r.coordinated()));
        for i in 0..st.robots.len() {
            if !st.robots[i].coordinated() {
                self.ex.progress[i] = self.ex.coord.schedule.routes[i].len() as u32;
                self.ex.reached[i] = self.ex.progress[i];
                self.ex.going[i] = false;
            }
        }
        if !self.stats.measured {
            self.measure_first_plan(st);
        }
        let tick = st.tick_seconds();
        if self.replan_pending.is_some() {
            self.stats.pending_s += tick;
        }
        for i in 0..st.robots.len() {
            if st.robots[i].coordinated() {
                let waiting_for = self.advance(st, i);
                commands[i] = self.command(st, i);
                self.set_status(st, rec, i, waiting_for);
                if self.held(st, i) {
                    self.stats.wait_s[i] += tick;
                }
            }
        }
        self.watch_routes(st, rec);
        // A robot that came in during this tick (it went back in, or was freed, by a round)
        // drives its new route from now. (Before the redesign it drove one tick on the policy
        // command of its last tick inside, which planned coordination never meant.)
        for i in 0..st.robots.len() {
            if st.robots[i].coordinated() && !self.was_active[i] {
                commands[i] = self.command(st, i);
            }
        }
    }

    fn picked_up(&mut self, k: usize) {
        self.ex.pickup_stops[k].pop_front();
    }

    fn joint_plan(&self) -> Option<&Coordination> {
        Some(&self.ex.coord)
    }

    fn fill_report(&self, st: &MissionState<'_>, report: &mut MissionReport) {
        let s = &self.stats;
        let step_s = s.edge_m / st.scn.sim.max_speed;
        let planned = s.makespan_steps as f64 * step_s;
        report.bound_s = Some(s.bound_steps as f64 * step_s);
        report.plan_graph = Some(s.graph.to_string());
        report.plan_makespan_s = Some(planned);
        report.plan_critical_s = s.critical_steps.map(|c| c as f64 * step_s);
        report.executed_over_planned = report
            .makespan_s
            .filter(|_| planned > 0.0)
            .map(|m| m / planned);
        report.replans = Some(s.replans);
        report.rounds = Some(s.rounds);
        report.replan_time_s = Some(s.pending_s);
        for (r, &w) in report.robots.iter_mut().zip(&s.wait_s) {
            r.wait_s = Some(w);
        }
    }
}

impl<T: Targets> Planned<T> {
    /// The first joint plan's makespan and critical path, in plan steps, each robot's route
    /// taken to the stop where the execution sees it out: the first, after its last victim,
    /// within `sim.exit_radius` of its exit (a search's plan may go on around the exit vertex
    /// after that, which no robot drives).
    fn measure_first_plan(&mut self, st: &MissionState<'_>) {
        let ex = &self.ex;
        let ends: Vec<usize> = (0..ex.coord.schedule.routes.len())
            .map(|i| {
                let route = &ex.coord.schedule.routes[i];
                let Some(last) = route.len().checked_sub(1) else {
                    return 0;
                };
                let exit = st.scn.exits[st.robots[i].exit].position;
                let from = ex.pickup_stops[i].back().copied().unwrap_or(0);
                (from..route.len())
                    .find(|&k| dist(ex.stop(i, k), exit) <= st.scn.sim.exit_radius)
                    .unwrap_or(last)
            })
            .collect();
        let routes = &ex.coord.schedule.routes;
        self.stats.makespan_steps = (0..routes.len())
            .filter(|&i| !routes[i].is_empty())
            .map(|i| routes[i][ends[i]].t)
            .max()
            .unwrap_or(0);
        self.stats.critical_steps = ex.coord.schedule.critical_steps(&ends);
        self.stats.measured = true;
    }

    /// Whether robot `i` holds at a stop with its route not done and no victim to pick up
    /// there (what its `wait_s` counts).
    fn held(&self, st: &MissionState<'_>, i: usize) -> bool {
        let ex = &self.ex;
        let p = ex.progress[i] as usize;
        !ex.going[i] && p + 1 < ex.coord.schedule.routes[i].len() && !ex.stays_for_victim(st, i, p)
    }

    /// Robot `i` arrives at stops and sets off for the next ones (at most two stops a tick:
    /// arrive at one, set off for the next); returns the robot it waits for, if any.
    fn advance(&mut self, st: &mut MissionState<'_>, i: usize) -> Option<usize> {
        let ex = &mut self.ex;
        let route_len = ex.coord.schedule.routes[i].len();
        let tol = ex.tolerance();
        for _ in 0..2 {
            let p = ex.progress[i] as usize;
            if p + 1 >= route_len {
                ex.going[i] = false;
                break;
            }
            if !ex.going[i] {
                // Not on before the victim is picked up, nor while a replan waits.
                if ex.stays_for_victim(st, i, p) || self.replan_pending.is_some() {
                    break;
                }
                match blocker(st, ex, i, p + 1) {
                    Some(j) => return Some(j),
                    None => {
                        ex.going[i] = true;
                        let q = straight_to(st, ex, i, p);
                        ex.target[i] = q as u32;
                        ex.release[i].clear();
                        // The fractions are those of the drive `shortcut` found, which
                        // `straight_to` does not take when its way is not clear now: only a
                        // drive past stops has any. (Taken for a drive to `p + 1`, they
                        // released stops it had not passed, and the robots waiting for those
                        // drove into its way: the lanes deadlock of warehouse-s1003-n16.)
                        if q > p + 1 {
                            let fractions = ex.scratch.release_fractions();
                            debug_assert_eq!(fractions.len(), q - p + 1);
                            ex.release[i].extend_from_slice(fractions);
                        }
                    }
                }
            }
            ex.pass_stops(i, st.robots[i].pos);
            if dist(st.robots[i].pos, ex.stop(i, ex.target[i] as usize)) <= tol {
                ex.progress[i] = ex.target[i];
                ex.reached[i] = ex.reached[i].max(ex.progress[i]);
                ex.going[i] = false;
                st.last_progress = st.time();
            } else {
                break;
            }
        }
        None
    }

    /// The command that drives robot `i` to its next stop, or holds it at its current one.
    fn command(&self, st: &MissionState<'_>, i: usize) -> [f64; 2] {
        let ex = &self.ex;
        let route = &ex.coord.schedule.routes[i];
        let (target, full) = if ex.going[i] {
            let t = ex.target[i] as usize;
            let next_free =
                t + 1 < route.len() && !ex.picking_up(i, t) && blocker(st, ex, i, t + 1).is_none();
            (ex.stop(i, t), next_free)
        } else {
            (holding_point(st, ex, i), false)
        };
        let r = &st.robots[i];
        let speed = st.scn.sim.max_speed;
        let d = dist(r.pos, target);
        let s = if full {
            speed
        } else {
            speed.min(1.5 * d + 0.05)
        };
        let aim = ex.pursuit_point(i, r.pos).unwrap_or(target);
        let u = unit([aim[0] - r.pos[0], aim[1] - r.pos[1]]);
        let c = if d > 0.02 {
            [u[0] * s, u[1] * s]
        } else {
            [0.0, 0.0]
        };
        // Slip noise turns the command as it turns the policy's (a new cell, a new draw).
        if r.slip_turn != 0 {
            let t = r.slip_turn as f64;
            [-t * c[1], t * c[0]]
        } else {
            c
        }
    }

    /// Robot `i` holds for `waiting_for`, or drives: the status, its events and its count.
    fn set_status(
        &self,
        st: &mut MissionState<'_>,
        rec: &mut dyn Recorder,
        i: usize,
        waiting_for: Option<usize>,
    ) {
        let status = match waiting_for {
            Some(j) => YieldStatus::Waiting(j),
            None => YieldStatus::Driving,
        };
        let before = st.robots[i].status();
        if status == before {
            return;
        }
        st.robots[i].set_status(status);
        match status {
            YieldStatus::Waiting(j) => {
                if !matches!(before, YieldStatus::Waiting(_)) {
                    st.robots[i].report.yield_events += 1;
                }
                let at = self.ex.stop(i, self.ex.progress[i] as usize);
                st.emit(
                    rec,
                    EventKind::Hold {
                        robot: i,
                        other: j,
                        at,
                    },
                );
            }
            _ => st.emit(rec, EventKind::Resume { robot: i }),
        }
    }

    /// Plans the robots again when one has been off its route (farther than
    /// `sim.replan_deviation` from the segment between its last stop and the stop it heads for)
    /// for [`REPLAN_AFTER`] seconds, or when a round is due.
    fn watch_routes(&mut self, st: &mut MissionState<'_>, rec: &mut dyn Recorder) {
        let off = self.off_route(st);
        let now = st.time();
        if st.round_due && now >= self.next_replan_at {
            // A round outranks a replan for a robot off its route (it plans every robot anyway).
            let since = self.replan_pending.map_or(now, |p| p.1);
            self.replan_pending = Some((Replan::Round, since));
            st.round_due = false;
            self.cut_drives_short(st);
        } else if self.replan_pending.is_none() {
            if let Some(i) = off {
                self.replan_pending = Some((Replan::OffRoute(i), now));
                self.cut_drives_short(st);
            }
        }
        // Plan once every other robot stands at a stop (then their stops are where they are),
        // or after REPLAN_WAIT at the latest.
        if let Some((why, since)) = self.replan_pending {
            let who = match why {
                Replan::OffRoute(i) => Some(i),
                Replan::Round => None,
            };
            let settled = (0..st.robots.len())
                .all(|k| Some(k) == who || !self.ex.going[k] || !st.robots[k].coordinated());
            if settled || now - since >= REPLAN_WAIT {
                self.replan_pending = None;
                self.replan(st, rec, why);
            }
        }
    }

    /// A replan is due: every robot driving straight past stops heads instead for the stop of
    /// its drive nearest to where it is among those not yet released to the others (those are
    /// its own until it reaches them, so it may stand at any of them), and so stands at a stop
    /// soon: a new plan starts every robot from a stop it stands on, and a drive of up to
    /// [`crate::coord::shortcut::MAX_LENGTH_M`] would outlast [`REPLAN_WAIT`]. No stop is
    /// released on the way there.
    fn cut_drives_short(&mut self, st: &MissionState<'_>) {
        let ex = &mut self.ex;
        for i in 0..st.robots.len() {
            let (p, t) = (ex.progress[i] as usize, ex.target[i] as usize);
            if !ex.going[i] || t <= p + 1 {
                continue;
            }
            let pos = st.robots[i].pos;
            let from = (p + 1).max(ex.reached[i] as usize);
            let nearest = (from..=t)
                .min_by(|&a, &b| dist(pos, ex.stop(i, a)).total_cmp(&dist(pos, ex.stop(i, b))))
                .unwrap_or(t);
            ex.target[i] = nearest as u32;
            ex.release[i].clear();
        }
    }

    /// The first robot that has been off its route for [`REPLAN_AFTER`] seconds, once a replan
    /// may be made.
    fn off_route(&mut self, st: &MissionState<'_>) -> Option<usize> {
        let ex = &mut self.ex;
        let mut off = None;
        for i in 0..st.robots.len() {
            if !st.robots[i].coordinated() {
                ex.off_route_since[i] = None;
                continue;
            }
            let route = &ex.coord.schedule.routes[i];
            let p = ex.progress[i] as usize;
            let a = ex.stop(i, p);
            let b = if ex.going[i] && p + 1 < route.len() {
                ex.stop(i, ex.target[i] as usize)
            } else {
                a
            };
            if dist_to_path(st.robots[i].pos, &[a, b]) <= st.scn.sim.replan_deviation {
                ex.off_route_since[i] = None;
                continue;
            }
            let since = *ex.off_route_since[i].get_or_insert(st.time());
            if off.is_none()
                && st.time() - since >= REPLAN_AFTER
                && st.time() >= self.next_replan_at
            {
                off = Some(i);
            }
        }
        off
    }

    /// Plans every robot in the building again: each from its last stop (the stops reached form
    /// a configuration the schedule keeps valid), the robot that left its route from where it
    /// is when that is admissible and clear of the others. A round first gives the free robots
    /// new trips ([`Targets::round`]), sending robots outside back in where their exit is
    /// clear, and frees the trapped robots a change let out. When no plan comes out the current
    /// one goes on (it stays valid) and the robots keep their trips; the replan is tried again
    /// later, backing off.
    fn replan(&mut self, st: &mut MissionState<'_>, rec: &mut dyn Recorder, why: Replan) {
        let margin = self.ex.coord.margin;
        let n = st.robots.len();
        // A round also frees the trapped robots that can reach an exit again (if a joint plan
        // takes them): they count as in the building for it, from the stop they were trapped at.
        let mut freeing = if why == Replan::Round {
            tasks::freeable(st)
        } else {
            Vec::new()
        };
        let mut in_play: Vec<bool> = (0..n)
            .map(|k| st.robots[k].coordinated() || freeing.iter().any(|f| f.0 == k))
            .collect();
        let mut states = self.stands(st, &freeing);
        if st.explore.is_some() {
            super::explore::snap_stands(st, &mut states, margin);
        }
        if let Replan::OffRoute(who) = why {
            self.plan_where_it_is(st, &mut states, who, margin);
        }
        let mut reenter = Vec::new();
        if why == Replan::Round {
            tasks::check_reachability(st, rec, &states, &mut in_play, &mut freeing);
            tasks::prune_trips(st, &mut states, &in_play);
            for k in 0..n {
                if st.robots[k].state == super::robot::RobotState::Failed {
                    states[k].position = None;
                }
            }
            reenter = self.targets.round(st, &mut states, &in_play, margin);
        }
        if states.iter().all(|s| s.position.is_none()) {
            self.commit(st, rec, &states, &reenter, &freeing);
            return;
        }
        let exploring = states.iter().any(|s| s.target.is_some());
        let budget = if exploring {
            EXPLORE_MEMORY
        } else {
            REPLAN_MEMORY
        };
        let mut planned = plan_from_on(&st.building.floor(), st.scn, &st.plans, &states, budget);
        let movers: Vec<usize> = (0..n)
            .filter(|&k| states[k].target.is_some() && states[k].target != states[k].position)
            .collect();
        if planned.is_ok() && why == Replan::Round {
            self.targets.planned(st);
        }
        if planned.is_err() && why == Replan::Round && !movers.is_empty() {
            // The exploring robots' targets admit no joint plan (a search over budget in a
            // crowd, mostly). Fewer of them move: the first half keep their targets and the
            // others wait where they stand, halving until a plan comes out or every explorer
            // waits (where it stands is always a place of its in a valid plan's end).
            // The sets of targets tried that admitted no plan, smallest first (the first
            // mover's alone, when every explorer ends up waiting): the exploration blames the
            // smallest with a frontier target in it. Blaming every target of the round gave up
            // eleven at once on a 16-robot warehouse floor (`generate warehouse --seed 32
            // --robots 16 --explore`, nearest strategy), three rounds later every one of them,
            // and the mission ended with four victims not found in aisles no robot was sent
            // into again.
            let full = states.clone();
            let mut failing = vec![full.clone()];
            let mut keep = movers.len() / 2;
            loop {
                let mut trial = full.clone();
                for &k in &movers[keep..] {
                    trial[k].target = trial[k].position;
                }
                planned = plan_from_on(&st.building.floor(), st.scn, &st.plans, &trial, budget);
                if planned.is_ok() || keep == 0 {
                    states = trial;
                    break;
                }
                failing.push(trial);
                keep /= 2;
            }
            if keep == 0 {
                failing.reverse();
                self.targets.failed(st, &failing);
            } else {
                self.targets.deferred(st);
            }
        }
        let planned = planned.or_else(|e| {
            if why != Replan::Round {
                return Err(e);
            }
            // The round's trips admit no joint plan (two robots in a dead end, each needing
            // the other out of the way first, or a search over budget). Fall back to every
            // robot in the building going out by its best exit with what it carries: the
            // victims left wait for the rounds that follow each robot's exit, which send
            // robots back in. Without this the robots stood still behind the failed plan
            // until the watchdog called a deadlock (found on generated dead-end floors).
            states = self.everyone_out(st, &in_play, &freeing);
            reenter.clear();
            plan_from_on(
                &st.building.floor(),
                st.scn,
                &st.plans,
                &states,
                REPLAN_MEMORY,
            )
        });
        match planned {
            Ok(c) => {
                match why {
                    Replan::OffRoute(_) => self.stats.replans += 1,
                    Replan::Round => self.stats.rounds += 1,
                }
                self.commit(st, rec, &states, &reenter, &freeing);
                self.ex = Execution::new(Arc::new(c));
                self.drive_on(st, rec, why);
                self.replan_failures = 0;
            }
            Err(_) => {
                // The current plan goes on (it stays valid); try again later, backing off.
                self.replan_failures += 1;
                self.next_replan_at =
                    st.time() + REPLAN_AFTER * f64::powi(2.0, self.replan_failures.min(6) as i32);
                match why {
                    Replan::OffRoute(who) => self.ex.off_route_since[who] = None,
                    Replan::Round => st.round_due = true,
                }
            }
        }
    }

    /// Where every robot stands for a new plan: its last stop (a robot outside: nowhere), a
    /// robot being freed at the stop it was trapped at (the current plan has no route for it).
    fn stands(&self, st: &MissionState<'_>, freeing: &[(usize, usize)]) -> Vec<PlanState> {
        (0..st.robots.len())
            .map(|k| {
                let r = &st.robots[k];
                match freeing.iter().find(|f| f.0 == k) {
                    Some(&(_, exit)) => PlanState {
                        position: r.trapped_at().or(Some(r.pos)),
                        trip: r.trip.clone(),
                        exit,
                        target: None,
                    },
                    None => PlanState {
                        position: r.coordinated().then(|| self.stop_point(st, k)),
                        trip: r.trip.clone(),
                        exit: r.exit,
                        target: r.explore_target,
                    },
                }
            })
            .collect()
    }

    /// The robot `who` that left its route is planned from where it is, when that is admissible
    /// and clear of the others' stops.
    fn plan_where_it_is(
        &self,
        st: &MissionState<'_>,
        states: &mut [PlanState],
        who: usize,
        margin: f64,
    ) {
        let here = st.robots[who].pos;
        let clear = states.iter().enumerate().all(|(k, s)| {
            k == who
                || s.position.is_none_or(|q| {
                    dist(q, here) >= st.robots[who].radius + st.robots[k].radius + margin
                })
        });
        if clear && st.nav().admissible(st.nav().cell_at(here)) {
            states[who].position = Some(here);
        }
    }

    /// The trips of a plan that came out go to the robots: the freed robots drive on, the
    /// others take their trips, robots outside go back in.
    fn commit(
        &self,
        st: &mut MissionState<'_>,
        rec: &mut dyn Recorder,
        states: &[PlanState],
        reenter: &[(usize, usize)],
        freeing: &[(usize, usize)],
    ) {
        tasks::free_robots_trapped(st, freeing);
        tasks::commit_trips(st, rec, states, reenter);
        tasks::announce_freed(st, rec, freeing);
    }

    /// After a new plan: every robot under control drives (those that held resume).
    fn drive_on(&self, st: &mut MissionState<'_>, rec: &mut dyn Recorder, why: Replan) {
        let mut resumed = Vec::new();
        for (k, r) in st.robots.iter_mut().enumerate() {
            if r.coordinated() && r.status() != YieldStatus::Driving {
                r.set_status(YieldStatus::Driving);
                resumed.push(k);
            }
        }
        if let Replan::OffRoute(who) = why {
            st.emit(rec, EventKind::Replanned { robot: who });
        }
        rec.plan(&self.ex.coord);
        for k in resumed {
            st.emit(rec, EventKind::Resume { robot: k });
        }
    }

    /// Where robot `k` stands for a new plan: its last stop.
    fn stop_point(&self, st: &MissionState<'_>, k: usize) -> [f64; 2] {
        let route = &self.ex.coord.schedule.routes[k];
        match route.get(self.ex.progress[k] as usize) {
            Some(s) => self.ex.coord.graph.point(s.v),
            None => st.robots[k].pos,
        }
    }

    /// Every robot in the building from its last stop, with no victim to pick up, to the usable
    /// exit of lowest cost from there (its own when none is reachable; the robots outside stay
    /// out). The fallback of a round whose trips admit no joint plan.
    fn everyone_out(
        &self,
        st: &MissionState<'_>,
        in_play: &[bool],
        freeing: &[(usize, usize)],
    ) -> Vec<PlanState> {
        (0..st.robots.len())
            .map(|k| {
                let r = &st.robots[k];
                let own = freeing.iter().find(|f| f.0 == k).map_or(r.exit, |f| f.1);
                let position = in_play[k].then(|| self.stop_point(st, k));
                let exit = position
                    .and_then(|p| st.best_exit_from(st.nav().cell_at(p)))
                    .unwrap_or(own);
                PlanState {
                    position,
                    trip: Vec::new(),
                    exit,
                    target: None,
                }
            })
            .collect()
    }
}

/// Where robot `i` holds while it may not go on: its victim's or its exit's exact position at
/// those stops (so the pick-up and the exit happen whatever their radius), else its stop.
fn holding_point(st: &MissionState<'_>, ex: &Execution, i: usize) -> [f64; 2] {
    let route = &ex.coord.schedule.routes[i];
    let p = ex.progress[i] as usize;
    let r = &st.robots[i];
    if ex.picking_up(i, p) && r.to_victim() && !r.trip.is_empty() {
        // The goal of its plan: the victim itself, or the admissible point within the pick-up
        // radius that stands for a victim found beside a wall.
        st.plans.victims[r.trip[0]].position
    } else if p + 1 >= route.len() && !r.to_victim() && r.explore_target.is_none() {
        st.scn.exits[r.exit].position
    } else {
        ex.stop(i, p)
    }
}

/// The stop robot `i`, at stop `p` and free to head for `p + 1`, heads for: the farthest it
/// may drive straight to ([`Coordination::shortcut`]) when the way there is also clear of
/// every other robot's disc by [`CLEAR_GAP`] now, else `p + 1`.
fn straight_to(st: &MissionState<'_>, ex: &mut Execution, i: usize, p: usize) -> usize {
    if ex.coord.shortcuts.is_none() {
        return p + 1;
    }
    let mut scratch = std::mem::take(&mut ex.scratch);
    let exit = st.scn.exits[st.robots[i].exit].position;
    let exit_radius = st.scn.sim.exit_radius;
    let q = {
        let ex = &*ex;
        ex.coord
            .shortcut(st.building.floor().grid, i, p, &mut scratch, |k| {
                // Never past a victim to pick up nor past the exit it may leave by.
                !ex.picking_up(i, k - 1)
                    && dist(ex.stop(i, k - 1), exit) > exit_radius
                    && blocker(st, ex, i, k).is_none()
            })
    };
    ex.scratch = scratch;
    if q > p + 1 && !way_clear(st, i, ex.stop(i, p), ex.stop(i, q)) {
        return p + 1;
    }
    q
}

/// Whether the disc of robot `i` swept from `a` to `b` (a capsule) keeps [`CLEAR_GAP`] from the
/// disc of every other robot under control.
fn way_clear(st: &MissionState<'_>, i: usize, a: [f64; 2], b: [f64; 2]) -> bool {
    let v = |p: [f64; 2]| parry2d::math::Vector::new(p[0] as f32, p[1] as f32);
    let way = parry2d::shape::Capsule::new(v(a), v(b), st.robots[i].radius as f32);
    let origin = parry2d::math::Pose::from_translation(v([0.0, 0.0]));
    st.robots.iter().enumerate().all(|(j, rj)| {
        if j == i || !rj.coordinated() {
            return true;
        }
        let at = parry2d::math::Pose::from_translation(v(rj.pos));
        query::distance(&origin, &way, &at, &Ball::new(rj.radius as f32))
            .map_or(true, |d| d.distance as f64 >= CLEAR_GAP)
    })
}

/// The first robot that robot `i` must still wait for before heading for stop `k`.
fn blocker(st: &MissionState<'_>, ex: &Execution, i: usize, k: usize) -> Option<usize> {
    let sched = &ex.coord.schedule;
    let deps = sched.deps[i].get(k)?;
    let q = ex.stop(i, k);
    for &(j, need) in deps {
        let j = j as usize;
        if ex.reached[j] < need {
            return Some(j);
        }
        let rj = &st.robots[j];
        if !rj.coordinated() {
            continue;
        }
        let pa = parry2d::math::Pose::from_translation(parry2d::math::Vector::new(
            q[0] as f32,
            q[1] as f32,
        ));
        let pb = parry2d::math::Pose::from_translation(parry2d::math::Vector::new(
            rj.pos[0] as f32,
            rj.pos[1] as f32,
        ));
        let gap = query::distance(
            &pa,
            &Ball::new(st.robots[i].radius as f32),
            &pb,
            &Ball::new(rj.radius as f32),
        )
        .map_or(f64::INFINITY, |d| d.distance as f64);
        if gap < CLEAR_GAP {
            return Some(j);
        }
    }
    None
}
