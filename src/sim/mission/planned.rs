//! Execution of the joint plan ([`crate::coord`]) in the mission: each robot drives from stop
//! to stop of its planned route, and heads for its next stop only when the schedule allows it
//! (every robot planned near that stop before it has moved on) and parry's distance query
//! finds the disc at that stop clear of those robots' discs.

use std::collections::VecDeque;
use std::sync::Arc;

use parry2d::query;
use parry2d::shape::Ball;

use super::super::controller::{dist, dist_to_path};
use super::super::recorder::Recorder;
use super::super::{EventKind, Phase, YieldStatus};
use super::{unit, Mission};
use crate::coord::{CoordError, Coordination, GoalInput, RobotInput};
use crate::scenario::{ModelKind, Plans, Scenario};
use crate::tasks::Trip;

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

/// The state of a plan's execution.
pub(crate) struct Execution {
    pub coord: Arc<Coordination>,
    /// Per robot, the index of the last stop reached (the number of stops once it left).
    pub progress: Vec<u32>,
    /// Per robot, whether it was allowed to head for its next stop and has not reached it yet.
    pub going: Vec<bool>,
    /// Per robot, since when it has been off its route (see [`REPLAN_AFTER`]).
    pub off_route_since: Vec<Option<f64>>,
    /// Per robot, the indices of the stops of the victims it has not picked up yet, in order.
    pub pickup_stops: Vec<VecDeque<usize>>,
    /// The robots are to be planned again since this time: no robot sets off for a new stop
    /// until every robot stands at one.
    pub replan_pending: Option<(Replan, f64)>,
    /// Replans that produced no plan in a row (each doubles the wait before the next).
    pub replan_failures: u32,
    /// No replan before this time.
    pub next_replan_at: f64,
}

impl Execution {
    pub fn new(coord: Arc<Coordination>) -> Self {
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
        Self {
            coord,
            progress: vec![0; n],
            going: vec![false; n],
            off_route_since: vec![None; n],
            pickup_stops,
            replan_pending: None,
            replan_failures: 0,
            next_replan_at: 0.0,
        }
    }

    /// Robot `i` picked up the next victim of its trip.
    pub fn picked_up(&mut self, i: usize) {
        self.pickup_stops[i].pop_front();
    }

    /// Whether robot `i` at stop `p` must still pick a victim up there.
    fn picking_up(&self, i: usize, p: usize) -> bool {
        self.pickup_stops[i].front() == Some(&p)
    }
}

/// Why the robots are planned again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Replan {
    /// A robot left its route.
    OffRoute(usize),
    /// A new round of assignment (a drop, a victim found, a failure, a map change).
    Round,
}

/// Plans the scenario's robots together from their starts on their first trips
/// ([`crate::tasks::initial_trips`]; see [`Coordination::plan`]).
pub fn plan_coordination(scn: &Scenario, plans: &Plans) -> Result<Coordination, CoordError> {
    plan_coordination_with(scn, plans, &crate::tasks::initial_trips(scn, plans))
}

/// Plans the scenario's robots together from their starts on the trips `trips`; a robot
/// without a trip drives to the exit of lowest cost.
pub fn plan_coordination_with(
    scn: &Scenario,
    plans: &Plans,
    trips: &[Option<Trip>],
) -> Result<Coordination, CoordError> {
    let states: Vec<RobotState> = scn
        .robots
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let (trip, exit) = crate::tasks::first_trip(scn, plans, trips, k);
            RobotState {
                position: Some(r.start),
                exit,
                trip,
            }
        })
        .collect();
    plan_from(scn, plans, &states, crate::coord::DEFAULT_MEMORY_BUDGET)
}

/// Where a robot stands for planning (`None`: it is outside), the victims it is still to pick
/// up and the exit it leaves by.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotState {
    /// Position, world metres.
    pub position: Option<[f64; 2]>,
    /// Victims (indices into the plans' victims) to pick up, in order.
    pub trip: Vec<usize>,
    /// Exit index.
    pub exit: usize,
}

/// Plans the scenario's robots together from `states` (one per robot, in scenario order).
pub fn plan_from(
    scn: &Scenario,
    plans: &Plans,
    states: &[RobotState],
    memory_budget: usize,
) -> Result<Coordination, CoordError> {
    let admissible = scn.admissible_mask();
    let sign = match scn.planner.model {
        ModelKind::Paper => -1.0,
        ModelKind::Shortest => 1.0,
    };
    // Only the goals of robots in the building are anchors of the graph (a rescued or buried
    // victim, or an exit a collapse closed, may stand on no admissible cell).
    let nv = plans.victims.len();
    let mut used: Vec<usize> = states
        .iter()
        .filter(|st| st.position.is_some())
        .flat_map(|st| st.trip.iter().copied().chain(std::iter::once(nv + st.exit)))
        .collect();
    used.sort_unstable();
    used.dedup();
    let slot = |g: usize| {
        used.binary_search(&g)
            .expect("every goal of a trip is listed")
    };
    let all: Vec<&crate::scenario::GoalPlan> =
        plans.victims.iter().chain(plans.exits.iter()).collect();
    let costs: Vec<Vec<f64>> = used
        .iter()
        .map(|&g| all[g].solution.values.iter().map(|v| sign * v).collect())
        .collect();
    let goals: Vec<GoalInput<'_>> = used
        .iter()
        .zip(&costs)
        .map(|(&g, c)| GoalInput {
            name: &all[g].name,
            position: all[g].position,
            cost: c,
        })
        .collect();
    let robots: Vec<RobotInput> = scn
        .robots
        .iter()
        .zip(states)
        .map(|(r, st)| RobotInput {
            name: r.name.clone(),
            position: st.position,
            radius: r.radius,
            victims: if st.position.is_some() {
                st.trip.iter().map(|&v| slot(v)).collect()
            } else {
                Vec::new()
            },
            exit: if st.position.is_some() {
                slot(nv + st.exit)
            } else {
                0
            },
            rank: scn
                .sim
                .priority
                .iter()
                .position(|n| n == &r.name)
                .unwrap_or(usize::MAX),
        })
        .collect();
    let cfg = crate::coord::CoordConfig {
        margin: scn.sim.coord_margin,
        memory_budget,
    };
    Coordination::plan(&scn.grid, &admissible, &goals, &robots, cfg)
}

impl Mission<'_> {
    /// Where robot `i` holds while it may not go on: its victim's or its exit's exact position
    /// at those stops (so the pick-up and the exit happen whatever their radius), else its stop.
    fn holding_point(&self, ex: &Execution, i: usize) -> [f64; 2] {
        let route = &ex.coord.schedule.routes[i];
        let p = ex.progress[i] as usize;
        let r = &self.robots[i];
        if ex.picking_up(i, p) && r.phase == Phase::ToVictim && !r.trip.is_empty() {
            // The goal of its plan: the victim itself, or the admissible point within the pick-up
            // radius that stands for a victim found beside a wall.
            self.plans.victims[r.trip[0]].position
        } else if p + 1 >= route.len() && r.phase == Phase::ToExit {
            self.scn.exits[r.exit].position
        } else {
            ex.coord.graph.point(route[p].v)
        }
    }

    /// Arrival tolerance at a stop, metres.
    fn stop_tolerance(&self, ex: &Execution) -> f64 {
        (0.6 * ex.coord.graph.cell).min(0.3)
    }

    /// The first robot that robot `i` must still wait for before heading for stop `k`.
    fn blocker(&self, ex: &Execution, i: usize, k: usize) -> Option<usize> {
        let sched = &ex.coord.schedule;
        let deps = sched.deps[i].get(k)?;
        let q = ex.coord.graph.point(sched.routes[i][k].v);
        for &(j, need) in deps {
            let j = j as usize;
            if ex.progress[j] < need {
                return Some(j);
            }
            let rj = &self.robots[j];
            if !rj.phase.active() {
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
                &Ball::new(self.robots[i].radius as f32),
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

    /// One control tick of plan execution: arrivals, permissions, and the commands that drive
    /// each robot to its next stop or hold it at its current one.
    pub(super) fn execute_plan(&mut self, rec: &mut dyn Recorder, commands: &mut [[f64; 2]]) {
        let Some(mut ex) = self.execution.take() else {
            return;
        };
        let n = self.robots.len();
        let tol = self.stop_tolerance(&ex);
        let speed = self.scn.sim.max_speed;
        for i in 0..n {
            let len = ex.coord.schedule.routes[i].len() as u32;
            if !self.robots[i].phase.active() {
                ex.progress[i] = len;
                ex.going[i] = false;
            }
        }
        for i in 0..n {
            if !self.robots[i].phase.active() {
                continue;
            }
            let route_len = ex.coord.schedule.routes[i].len();
            let mut waiting_for = None;
            // At most two stops a tick: arrive at one, set off for the next.
            for _ in 0..2 {
                let p = ex.progress[i] as usize;
                if p + 1 >= route_len {
                    ex.going[i] = false;
                    break;
                }
                if !ex.going[i] {
                    // Not on before the victim is picked up, nor while a replan waits.
                    let picking_up = ex.picking_up(i, p) && self.robots[i].phase == Phase::ToVictim;
                    if picking_up || ex.replan_pending.is_some() {
                        break;
                    }
                    match self.blocker(&ex, i, p + 1) {
                        Some(j) => {
                            waiting_for = Some(j);
                            break;
                        }
                        None => ex.going[i] = true,
                    }
                }
                let q = ex.coord.graph.point(ex.coord.schedule.routes[i][p + 1].v);
                if dist(self.robots[i].pos, q) <= tol {
                    ex.progress[i] += 1;
                    ex.going[i] = false;
                    self.last_progress = self.time;
                } else {
                    break;
                }
            }
            let p = ex.progress[i] as usize;
            let route = &ex.coord.schedule.routes[i];
            let (target, full) = if ex.going[i] {
                let next_free = p + 2 < route.len()
                    && !ex.picking_up(i, p + 1)
                    && self.blocker(&ex, i, p + 2).is_none();
                (ex.coord.graph.point(route[p + 1].v), next_free)
            } else {
                (self.holding_point(&ex, i), false)
            };
            let r = &self.robots[i];
            let d = dist(r.pos, target);
            let s = if full {
                speed
            } else {
                speed.min(1.5 * d + 0.05)
            };
            let u = unit([target[0] - r.pos[0], target[1] - r.pos[1]]);
            let mut c = if d > 0.02 {
                [u[0] * s, u[1] * s]
            } else {
                [0.0, 0.0]
            };
            // Slip noise turns the command as it turns the policy's (a new cell, a new draw).
            if r.slip_turn != 0 {
                let t = r.slip_turn as f64;
                c = [-t * c[1], t * c[0]];
            }
            commands[i] = c;
            let status = match waiting_for {
                Some(j) => YieldStatus::Waiting(j),
                None => YieldStatus::Driving,
            };
            let before = self.robots[i].status;
            if status != before {
                self.robots[i].status = status;
                match status {
                    YieldStatus::Waiting(j) => {
                        if !matches!(before, YieldStatus::Waiting(_)) {
                            self.robots[i].report.yield_events += 1;
                        }
                        let at = ex.coord.graph.point(route[p].v);
                        self.emit(
                            rec,
                            EventKind::Hold {
                                robot: i,
                                other: j,
                                at,
                            },
                        );
                    }
                    _ => self.emit(rec, EventKind::Resume { robot: i }),
                }
            }
        }
        self.watch_routes(rec, &mut ex);
        self.execution = Some(ex);
    }

    /// Plans the robots again when one has been off its route (farther than
    /// `sim.replan_deviation` from the segment between its last stop and the stop it heads for)
    /// for [`REPLAN_AFTER`] seconds.
    fn watch_routes(&mut self, rec: &mut dyn Recorder, ex: &mut Execution) {
        let mut off = None;
        for i in 0..self.robots.len() {
            if !self.robots[i].phase.active() {
                ex.off_route_since[i] = None;
                continue;
            }
            let route = &ex.coord.schedule.routes[i];
            let p = ex.progress[i] as usize;
            let a = ex.coord.graph.point(route[p].v);
            let b = if ex.going[i] && p + 1 < route.len() {
                ex.coord.graph.point(route[p + 1].v)
            } else {
                a
            };
            if dist_to_path(self.robots[i].pos, &[a, b]) <= self.scn.sim.replan_deviation {
                ex.off_route_since[i] = None;
                continue;
            }
            let since = *ex.off_route_since[i].get_or_insert(self.time);
            if off.is_none() && self.time - since >= REPLAN_AFTER && self.time >= ex.next_replan_at
            {
                off = Some(i);
            }
        }
        if self.round_due && self.time >= ex.next_replan_at {
            // A round outranks a replan for a robot off its route (it plans every robot anyway).
            let since = ex.replan_pending.map_or(self.time, |p| p.1);
            ex.replan_pending = Some((Replan::Round, since));
            self.round_due = false;
        } else if ex.replan_pending.is_none() {
            if let Some(i) = off {
                ex.replan_pending = Some((Replan::OffRoute(i), self.time));
            }
        }
        // Plan once every other robot stands at a stop (then their stops are where they are),
        // or after REPLAN_WAIT at the latest.
        if let Some((why, since)) = ex.replan_pending {
            let who = match why {
                Replan::OffRoute(i) => Some(i),
                Replan::Round => None,
            };
            let settled = (0..self.robots.len())
                .all(|k| Some(k) == who || !ex.going[k] || !self.robots[k].phase.active());
            if settled || self.time - since >= REPLAN_WAIT {
                ex.replan_pending = None;
                self.replan(rec, ex, why);
            }
        }
    }

    /// Where robot `k` stands for a new plan: its last stop.
    fn stop_point(&self, ex: &Execution, k: usize) -> [f64; 2] {
        let route = &ex.coord.schedule.routes[k];
        match route.get(ex.progress[k] as usize) {
            Some(s) => ex.coord.graph.point(s.v),
            None => self.robots[k].pos,
        }
    }

    /// Every robot in the building from its last stop, with no victim to pick up, to the usable
    /// exit of lowest cost from there (its own when none is reachable; the robots outside stay
    /// out). The fallback of a round whose trips admit no joint plan.
    fn everyone_out(&self, ex: &Execution) -> Vec<RobotState> {
        (0..self.robots.len())
            .map(|k| {
                let r = &self.robots[k];
                let position = r.phase.active().then(|| self.stop_point(ex, k));
                let exit = position
                    .and_then(|p| self.best_exit_from(self.prep.nav.cell_at(p)))
                    .unwrap_or(r.exit);
                RobotState {
                    position,
                    trip: Vec::new(),
                    exit,
                }
            })
            .collect()
    }

    /// Plans every robot in the building again: each from its last stop (the stops reached form a
    /// configuration the schedule keeps valid), the robot that left its route from where it is
    /// when that is admissible and clear of the others. A round first gives the free robots new
    /// trips ([`crate::tasks`]), sending robots outside back in where their exit is clear. When
    /// no plan comes out the current one goes on (it stays valid) and the robots keep their
    /// trips; the replan is tried again later, backing off.
    fn replan(&mut self, rec: &mut dyn Recorder, ex: &mut Execution, why: Replan) {
        let margin = ex.coord.margin;
        let n = self.robots.len();
        // A round first lets trapped robots that a change freed drive on (undone below when no
        // joint plan takes them).
        let revived = if why == Replan::Round {
            self.revive_trapped()
        } else {
            Vec::new()
        };
        let mut states: Vec<RobotState> = (0..n)
            .map(|k| {
                let r = &self.robots[k];
                RobotState {
                    position: r.phase.active().then(|| self.stop_point(ex, k)),
                    trip: r.trip.clone(),
                    exit: r.exit,
                }
            })
            .collect();
        // A freed robot is planned from the stop it was trapped at (the current plan has no
        // route for it).
        for &k in &revived {
            states[k].position = self.robots[k].trapped_at.or(Some(self.robots[k].pos));
        }
        if let Replan::OffRoute(who) = why {
            let here = self.robots[who].pos;
            let clear = states.iter().enumerate().all(|(k, s)| {
                k == who
                    || s.position.is_none_or(|q| {
                        dist(q, here) >= self.robots[who].radius + self.robots[k].radius + margin
                    })
            });
            if clear && self.prep.nav.admissible(self.prep.nav.cell_at(here)) {
                states[who].position = Some(here);
            }
        }
        let mut reenter = Vec::new();
        if why == Replan::Round {
            self.check_reachability(rec, &states);
            self.prune_trips(&mut states);
            for k in 0..n {
                if self.robots[k].phase == Phase::Failed {
                    states[k].position = None;
                }
            }
            reenter = self.round(&mut states, margin);
        }
        if states.iter().all(|s| s.position.is_none()) {
            self.commit_trips(rec, &states, &reenter);
            self.confirm_revived(rec, &revived);
            return;
        }
        let planned = plan_from(&self.scn, &self.plans, &states, REPLAN_MEMORY).or_else(|e| {
            if why != Replan::Round {
                return Err(e);
            }
            // The round's trips admit no joint plan (two robots in a dead end, each needing
            // the other out of the way first, or a search over budget). Fall back to every
            // robot in the building going out by its best exit with what it carries: the
            // victims left wait for the rounds that follow each robot's exit, which send
            // robots back in. Without this the robots stood still behind the failed plan
            // until the watchdog called a deadlock (found on generated dead-end floors).
            states = self.everyone_out(ex);
            reenter.clear();
            plan_from(&self.scn, &self.plans, &states, REPLAN_MEMORY)
        });
        match planned {
            Ok(c) => {
                self.commit_trips(rec, &states, &reenter);
                self.confirm_revived(rec, &revived);
                *ex = Execution::new(Arc::new(c));
                let mut resumed = Vec::new();
                for (k, r) in self.robots.iter_mut().enumerate() {
                    if r.phase.active() && r.status != YieldStatus::Driving {
                        r.status = YieldStatus::Driving;
                        resumed.push(k);
                    }
                }
                if let Replan::OffRoute(who) = why {
                    self.emit(rec, EventKind::Replanned { robot: who });
                }
                rec.plan(&ex.coord);
                for k in resumed {
                    self.emit(rec, EventKind::Resume { robot: k });
                }
                ex.replan_failures = 0;
            }
            Err(_) => {
                // The current plan goes on (it stays valid); try again later, backing off.
                ex.replan_failures += 1;
                ex.next_replan_at =
                    self.time + REPLAN_AFTER * f64::powi(2.0, ex.replan_failures.min(6) as i32);
                match why {
                    Replan::OffRoute(who) => ex.off_route_since[who] = None,
                    Replan::Round => self.round_due = true,
                }
                self.undo_revived(&revived);
            }
        }
    }
}
